//! AFL++ binary of the `torque-csv` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("torque-csv");
}
