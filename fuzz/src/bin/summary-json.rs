//! AFL++ binary of the `summary-json` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("summary-json");
}
