//! AFL++ binary of the `npy` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("npy");
}
