//! AFL++ binary of the `openfast-out` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("openfast-out");
}
