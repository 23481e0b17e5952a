//! AFL++ binary of the `openfast-outb` fuzz target (`gearscope::io::fuzz_entry`).
fn main() {
    gearscope_fuzz::fuzz_target("openfast-outb");
}
