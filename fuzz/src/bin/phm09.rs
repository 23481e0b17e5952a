//! AFL++ binary of the `phm09` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("phm09");
}
