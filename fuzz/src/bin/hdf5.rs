//! AFL++ binary of the `hdf5` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("hdf5");
}
