//! AFL++ binary of the `checkpoint-jsonl` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("checkpoint-jsonl");
}
