//! AFL++ binary of the `wav` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("wav");
}
