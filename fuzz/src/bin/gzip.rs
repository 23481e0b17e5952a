//! AFL++ binary of the `gzip` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("gzip");
}
