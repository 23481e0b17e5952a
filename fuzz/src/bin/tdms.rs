//! AFL++ binary of the `tdms` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("tdms");
}
