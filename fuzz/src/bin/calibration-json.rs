//! AFL++ binary of the `calibration-json` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("calibration-json");
}
