//! AFL++ binary of the `mat` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("mat");
}
