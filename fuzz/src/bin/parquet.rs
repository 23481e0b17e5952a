//! AFL++ binary of the `parquet` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("parquet");
}
