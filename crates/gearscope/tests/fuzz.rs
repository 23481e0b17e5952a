//! Structure-aware fuzzing of every parser gearscope has (issue 27), on
//! stable Rust with `proptest`'s generators.
//!
//! Each target takes bytes and runs one parser (and what the command does
//! with its result right after: column selection, the protocol a
//! calibration implies). Its inputs are drawn from three sources:
//! arbitrary bytes, mutations of valid seed files that the test makes
//! (bit flips, interesting bytes and integers at random offsets, inserted
//! format tokens, deletions, truncations, duplicated chunks), and a
//! generator that builds the format's structure with arbitrary fields (an
//! NPY header with any dtype, order and shape; a WAV header with any format
//! tag, channel count and bit depth; text grids of numbers, names, quotes
//! and comments; calibration JSON with any leaf replaced). A target passes
//! when nothing panics, no execution takes longer than [`SLOW`], and every
//! error is one sentence: one line, no control characters, at most
//! `fuzz_entry::MAX_MESSAGE` (600) characters beyond the file's path.
//!
//! `GEARSCOPE_FUZZ_SECONDS` (default 0.3) is each target's time budget and
//! `GEARSCOPE_FUZZ_SEED` (default 27) the seed; `scripts/fuzz.sh` runs the
//! targets for longer and prints the executions and crashes per target. A
//! failing input is shrunk and written to `CARGO_TARGET_TMPDIR/fuzz-crashes/`;
//! the `regression_*` tests below keep every crash found so far.

use std::cell::{Cell, RefCell};
use std::io::Write as _;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Once;
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, RngAlgorithm, TestRng, TestRunner};

/// An execution slower than this counts as a crash (a hang, or an
/// allocation sized by a damaged header); inputs are at most a few KiB.
const SLOW: Duration = Duration::from_secs(2);

// ---------------------------------------------------------------- harness

thread_local! {
    static FUZZING: Cell<bool> = const { Cell::new(false) };
    static LAST_PANIC: RefCell<String> = const { RefCell::new(String::new()) };
}

/// A panic hook that is silent inside a fuzz execution (the panic is
/// recorded and reported with its input) and the default one elsewhere.
fn install_hook() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if FUZZING.with(Cell::get) {
                let at = info
                    .location()
                    .map(|l| format!(" at {}:{}", l.file(), l.line()))
                    .unwrap_or_default();
                let msg = info
                    .payload()
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| info.payload().downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                LAST_PANIC.with(|p| *p.borrow_mut() = format!("panic{at}: {msg}"));
            } else {
                default(info);
            }
        }));
    });
}

/// Checks that an error message is one sentence (the check the AFL
/// binaries make too).
fn one_sentence(msg: &str, path: &Path) -> Result<(), String> {
    gearscope::io::fuzz_entry::one_sentence(msg, path)
}

/// One execution: `Err` describes a crash (a panic or a bad message).
fn execute(target: &Target, bytes: &[u8], scratch: &Path) -> Result<(), String> {
    FUZZING.with(|f| f.set(true));
    let t0 = Instant::now();
    let outcome = catch_unwind(AssertUnwindSafe(|| (target.run)(bytes, scratch)));
    let took = t0.elapsed();
    FUZZING.with(|f| f.set(false));
    if took > SLOW {
        return Err(format!(
            "slow: one execution took {:.1} s",
            took.as_secs_f64()
        ));
    }
    match outcome {
        Ok(Ok(())) => Ok(()),
        Ok(Err((msg, path))) => one_sentence(&msg, &path),
        Err(_) => Err(LAST_PANIC.with(|p| p.borrow().clone())),
    }
}

/// What one target's run found.
struct Report {
    executions: u64,
    crashes: Vec<(Vec<u8>, String)>,
}

fn budget() -> Duration {
    let s = std::env::var("GEARSCOPE_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(0.3);
    Duration::from_secs_f64(s.max(0.0))
}

fn seed() -> u64 {
    std::env::var("GEARSCOPE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(27)
}

/// Runs `target` for the time budget (at least 200 executions); shrinks and
/// saves each distinct crash.
fn fuzz(target: &Target) -> Report {
    install_hook();
    let scratch = tempfile::tempdir().unwrap();
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed().to_le_bytes());
    key[8..8 + target.name.len().min(24)]
        .copy_from_slice(&target.name.as_bytes()[..target.name.len().min(24)]);
    let mut runner = TestRunner::new_with_rng(
        Config::default(),
        TestRng::from_seed(RngAlgorithm::ChaCha, &key),
    );
    let strategy = (target.inputs)();
    let start = Instant::now();
    let budget = budget();
    let mut report = Report {
        executions: 0,
        crashes: Vec::new(),
    };
    // an abort (an allocation failure, a stack overflow) ends the process
    // before anything can be reported: scripts/fuzz.sh keeps each input on
    // disk while it runs, so such an input survives as last-input.bin
    let keep = std::env::var_os("GEARSCOPE_FUZZ_KEEP_INPUT").is_some();
    let last = crash_dir(target.name).join("last-input.bin");
    if keep {
        let _ = std::fs::create_dir_all(crash_dir(target.name));
    }
    while start.elapsed() < budget || report.executions < 200 {
        let mut tree = strategy.new_tree(&mut runner).unwrap();
        report.executions += 1;
        if keep {
            let _ = std::fs::write(&last, tree.current());
        }
        let Err(first) = execute(target, &tree.current(), scratch.path()) else {
            continue;
        };
        // shrink: simplify while it still fails
        let mut smallest = (tree.current(), first);
        for _ in 0..2000 {
            if !tree.simplify() {
                break;
            }
            report.executions += 1;
            match execute(target, &tree.current(), scratch.path()) {
                Err(why) => smallest = (tree.current(), why),
                Ok(()) => {
                    if !tree.complicate() {
                        break;
                    }
                }
            }
        }
        if !report
            .crashes
            .iter()
            .any(|(_, w)| same_crash(w, &smallest.1))
        {
            save_crash(target.name, &smallest.0);
            report.crashes.push(smallest);
        }
        if report.crashes.len() >= 5 {
            break;
        }
    }
    if keep {
        let _ = std::fs::remove_file(&last);
    }
    eprintln!(
        "fuzz {}: {} executions, {} crashes in {:.1} s (seed {})",
        target.name,
        report.executions,
        report.crashes.len(),
        start.elapsed().as_secs_f64(),
        seed()
    );
    report
}

/// Two crashes are the same when they panic at the same place (or give the
/// same kind of bad message).
fn same_crash(a: &str, b: &str) -> bool {
    let key = |s: &str| s.split(':').take(3).collect::<Vec<_>>().join(":");
    key(a) == key(b)
}

fn crash_dir(target: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("fuzz-crashes")
        .join(target)
}

fn save_crash(target: &str, bytes: &[u8]) {
    let dir = crash_dir(target);
    if std::fs::create_dir_all(&dir).is_ok() {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for &b in bytes {
            h = (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3);
        }
        let _ = std::fs::write(dir.join(format!("crash-{h:016x}.bin")), bytes);
    }
}

fn assert_no_crash(target: &Target) {
    let report = fuzz(target);
    if !report.crashes.is_empty() {
        let list: Vec<String> = report
            .crashes
            .iter()
            .map(|(b, why)| format!("  {why}\n  input ({} bytes): {:?}", b.len(), escape(b)))
            .collect();
        panic!(
            "fuzz target {} crashed {} times in {} executions:\n{}",
            target.name,
            report.crashes.len(),
            report.executions,
            list.join("\n")
        );
    }
}

fn escape(b: &[u8]) -> String {
    let s: String = b
        .iter()
        .take(600)
        .flat_map(|&c| std::ascii::escape_default(c))
        .map(char::from)
        .collect();
    if b.len() > 600 {
        format!("{s}…")
    } else {
        s
    }
}

/// A parser under test: `Ok` for accepted input, `Err((message, path))` for a
/// rejection (the message is checked to be one sentence).
type Run = fn(&[u8], &Path) -> Result<(), (String, PathBuf)>;

struct Target {
    name: &'static str,
    run: Run,
    inputs: fn() -> BoxedStrategy<Vec<u8>>,
}

// ---------------------------------------------------------------- mutations

/// One edit of a seed file.
#[derive(Debug, Clone)]
enum Mutation {
    Flip(prop::sample::Index, u8),
    Set(prop::sample::Index, u8),
    Insert(prop::sample::Index, Vec<u8>),
    Delete(prop::sample::Index, usize),
    Truncate(prop::sample::Index),
    Int(prop::sample::Index, u8, i64),
    Duplicate(prop::sample::Index, usize),
}

const INTERESTING_BYTES: &[u8] = &[
    0, 1, 0x7f, 0x80, 0xff, b'\n', b'\r', b',', b';', b'"', b'#', b' ', b'\t', b'-', b'.', b'e',
    b'(', b')', b'\'', b'{', b'}', b'[', b']', b':',
];

const INTERESTING_INTS: &[i64] = &[
    0,
    1,
    2,
    -1,
    3,
    4,
    7,
    8,
    16,
    24,
    32,
    64,
    255,
    256,
    0x7fff,
    0x8000,
    0xffff,
    0x7fff_ffff,
    -0x8000_0000,
    0xffff_ffff,
    i64::MAX,
    i64::MIN,
];

fn mutation(tokens: &'static [&'static str]) -> impl Strategy<Value = Mutation> {
    let byte = prop_oneof![prop::sample::select(INTERESTING_BYTES), any::<u8>()];
    let insert = prop_oneof![
        prop::sample::select(tokens).prop_map(|t| t.as_bytes().to_vec()),
        prop::collection::vec(any::<u8>(), 1..16),
    ];
    let int = prop_oneof![prop::sample::select(INTERESTING_INTS), any::<i64>()];
    prop_oneof![
        (any::<prop::sample::Index>(), 0u8..8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<prop::sample::Index>(), byte).prop_map(|(i, b)| Mutation::Set(i, b)),
        (any::<prop::sample::Index>(), insert).prop_map(|(i, t)| Mutation::Insert(i, t)),
        (any::<prop::sample::Index>(), 1usize..64).prop_map(|(i, n)| Mutation::Delete(i, n)),
        any::<prop::sample::Index>().prop_map(Mutation::Truncate),
        (
            any::<prop::sample::Index>(),
            prop::sample::select(&[1u8, 2, 4, 8][..]),
            int
        )
            .prop_map(|(i, w, v)| Mutation::Int(i, w, v)),
        (any::<prop::sample::Index>(), 1usize..256).prop_map(|(i, n)| Mutation::Duplicate(i, n)),
    ]
}

fn apply(mut b: Vec<u8>, edits: &[Mutation]) -> Vec<u8> {
    for m in edits {
        let pos = |i: &prop::sample::Index, len: usize| if len == 0 { 0 } else { i.index(len) };
        match m {
            Mutation::Flip(i, bit) if !b.is_empty() => {
                let p = pos(i, b.len());
                b[p] ^= 1 << bit;
            }
            Mutation::Set(i, v) if !b.is_empty() => {
                let p = pos(i, b.len());
                b[p] = *v;
            }
            Mutation::Insert(i, t) => {
                let p = pos(i, b.len() + 1);
                b.splice(p..p, t.iter().copied());
            }
            Mutation::Delete(i, n) if !b.is_empty() => {
                let p = pos(i, b.len());
                let e = (p + n).min(b.len());
                b.drain(p..e);
            }
            Mutation::Truncate(i) => {
                let p = pos(i, b.len() + 1);
                b.truncate(p);
            }
            Mutation::Int(i, w, v) => {
                let w = usize::from(*w);
                if b.len() >= w {
                    let p = pos(i, b.len() - w + 1);
                    b[p..p + w].copy_from_slice(&v.to_le_bytes()[..w]);
                }
            }
            Mutation::Duplicate(i, n) if !b.is_empty() => {
                let p = pos(i, b.len());
                let e = (p + n).min(b.len());
                let chunk: Vec<u8> = b[p..e].to_vec();
                b.splice(e..e, chunk);
            }
            _ => {}
        }
    }
    b
}

/// Arbitrary bytes, mutated seeds, and the format's own generator.
fn inputs(
    seeds: Vec<Vec<u8>>,
    tokens: &'static [&'static str],
    structured: BoxedStrategy<Vec<u8>>,
) -> BoxedStrategy<Vec<u8>> {
    let mutated = (
        prop::sample::select(seeds),
        prop::collection::vec(mutation(tokens), 1..8),
    )
        .prop_map(|(s, m)| apply(s, &m));
    let structured_mutated = (
        structured.clone(),
        prop::collection::vec(mutation(tokens), 0..4),
    )
        .prop_map(|(s, m)| apply(s, &m));
    prop_oneof![
        1 => prop::collection::vec(any::<u8>(), 0..512),
        4 => mutated,
        3 => structured,
        2 => structured_mutated,
    ]
    .boxed()
}

// ---------------------------------------------------------------- seeds

/// A gear-like signal of `n` samples, with `t` and `angle_deg`.
fn signal(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..n).map(|k| k as f64 * 0.5).collect();
    let a: Vec<f64> = (0..n).map(|k| k as f64 * 0.9).collect();
    let acc: Vec<f64> = (0..n)
        .map(|k| (k as f64 / 4.0).sin() + if k % 40 == 0 { 0.3 } else { 0.0 })
        .collect();
    (t, a, acc)
}

/// Seed files written by gearscope's own writers (and by hand) in `dir`.
fn table_seeds() -> Vec<Vec<u8>> {
    let dir = tempfile::tempdir().unwrap();
    let (t, a, acc) = signal(24);
    let p = |n: &str| dir.path().join(n);
    gearscope::io::write_csv(p("s.csv"), &["t", "angle_deg", "acc"], &[&t, &a, &acc]).unwrap();
    gearscope::io::write_npy_1d(p("s1.npy"), &acc).unwrap();
    let flat: Vec<f64> = (0..24).flat_map(|i| [t[i], a[i], acc[i]]).collect();
    gearscope::io::write_npy_2d(p("s2.npy"), 24, 3, &flat).unwrap();
    gearscope::io::write_npy_columns(p("s3.npy"), &["t", "angle_deg", "acc"], &[&t, &a, &acc])
        .unwrap();
    let mut seeds: Vec<Vec<u8>> = ["s.csv", "s1.npy", "s2.npy", "s3.npy"]
        .iter()
        .map(|n| std::fs::read(p(n)).unwrap())
        .collect();
    let text: String = std::iter::once("# t acc\n".to_string())
        .chain((0..24).map(|i| format!("{} {}\n", t[i], acc[i])))
        .collect();
    seeds.push(text.into_bytes());
    let semi: String = std::iter::once("t;acc\n".to_string())
        .chain((0..24).map(|i| format!("{};{}\n", t[i], acc[i]).replace('.', ",")))
        .collect();
    seeds.push(semi.into_bytes());
    seeds.push(wav_bytes(1, 16, 1, &acc));
    seeds.push(wav_bytes(2, 24, 1, &acc));
    seeds.push(wav_bytes(1, 32, 3, &acc));
    seeds
}

/// A WAV file by hand: `channels`, `bits`, format tag `tag` (1 PCM, 3 float).
fn wav_bytes(channels: u16, bits: u16, tag: u16, x: &[f64]) -> Vec<u8> {
    let bps = usize::from(bits).div_ceil(8);
    let mut data = Vec::new();
    for &v in x {
        for _ in 0..channels {
            if tag == 3 {
                data.extend_from_slice(&(v as f32).to_le_bytes());
            } else {
                let q = (v * 0.4 * 2f64.powi(i32::from(bits) - 1)) as i64;
                data.extend_from_slice(&q.to_le_bytes()[..bps]);
            }
        }
    }
    wav_raw(tag, channels, 8000, bits, None, None, &data)
}

/// A RIFF/WAVE container with arbitrary fields (`None`: the consistent value).
fn wav_raw(
    tag: u16,
    channels: u16,
    rate: u32,
    bits: u16,
    block_align: Option<u16>,
    data_len: Option<u32>,
    data: &[u8],
) -> Vec<u8> {
    let ba = block_align.unwrap_or(channels.wrapping_mul(bits.div_ceil(8)));
    let mut v = Vec::new();
    v.extend_from_slice(b"RIFF");
    v.extend_from_slice(&((36 + data.len()) as u32).to_le_bytes());
    v.extend_from_slice(b"WAVEfmt ");
    v.extend_from_slice(&16u32.to_le_bytes());
    v.extend_from_slice(&tag.to_le_bytes());
    v.extend_from_slice(&channels.to_le_bytes());
    v.extend_from_slice(&rate.to_le_bytes());
    v.extend_from_slice(&rate.wrapping_mul(u32::from(ba)).to_le_bytes());
    v.extend_from_slice(&ba.to_le_bytes());
    v.extend_from_slice(&bits.to_le_bytes());
    v.extend_from_slice(b"data");
    v.extend_from_slice(&data_len.unwrap_or(data.len() as u32).to_le_bytes());
    v.extend_from_slice(data);
    v
}

/// An NPY file with an arbitrary header dictionary text and data.
fn npy_raw(version: u8, header: &str, data: &[u8]) -> Vec<u8> {
    let mut v = b"\x93NUMPY".to_vec();
    v.push(version);
    v.push(0);
    let pre = if version == 1 { 10 } else { 12 };
    let mut h = header.to_string();
    while !(pre + h.len() + 1).is_multiple_of(64) {
        h.push(' ');
    }
    h.push('\n');
    if version == 1 {
        v.extend_from_slice(&(h.len() as u16).to_le_bytes());
    } else {
        v.extend_from_slice(&(h.len() as u32).to_le_bytes());
    }
    v.extend_from_slice(h.as_bytes());
    v.extend_from_slice(data);
    v
}

fn gzip(bytes: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(bytes).unwrap();
    e.finish().unwrap()
}

// ---------------------------------------------------------------- generators

const TEXT_TOKENS: &[&str] = &[
    ",",
    ";",
    "\"",
    "\"\"",
    "#",
    "# t acc\n",
    "\n",
    "\r\n",
    "\r",
    "\t",
    " ",
    "nan",
    "NaN",
    "inf",
    "-inf",
    "1e308",
    "1e999",
    "-0",
    "0x10",
    "1,5",
    "\u{feff}",
    "é",
    "\u{0}",
    "t",
    "acc",
    "angle_deg",
    "time",
    "1.0",
    "-2.5e-3",
];

const NPY_TOKENS: &[&str] = &[
    "'descr': '<f8'",
    "'descr': '|O'",
    "'descr': [('a', '<f8'), ('b', '>i2')]",
    "'fortran_order': True",
    "'shape': (18446744073709551615,)",
    "'shape': (0,)",
    "'shape': (3, 0, 5)",
    "(4294967296, 4294967296)",
    "{",
    "}",
    ",",
    "'",
];

const WAV_TOKENS: &[&str] = &[
    "RIFF",
    "WAVE",
    "fmt ",
    "data",
    "LIST",
    "fact",
    "\u{0}\u{0}\u{0}\u{0}",
];

fn cell() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => any::<f64>().prop_map(|v| v.to_string()),
        2 => (-1000i64..1000).prop_map(|v| v.to_string()),
        1 => prop::sample::select(&["t", "acc", "angle_deg", "time", "x", ""][..]).prop_map(String::from),
        1 => prop::sample::select(&["nan", "inf", "-inf", "1e999", "\"1.5\"", "\"a,b\"", "\"x\ny\"", "1,5", "--1", "1e", "."][..]).prop_map(String::from),
        1 => "[ -~]{0,12}",
    ]
}

fn text_structured() -> BoxedStrategy<Vec<u8>> {
    (
        prop::sample::select(&[",", ";", " ", "\t", "  ", ", "][..]),
        prop::sample::select(&["\n", "\r\n"][..]),
        prop::collection::vec(prop::collection::vec(cell(), 1..5), 0..24),
        prop::option::of(prop::collection::vec("[a-z_]{1,9}", 1..5)),
        prop::collection::vec("# [ -~]{0,20}", 0..3),
        any::<bool>(),
    )
        .prop_map(|(d, nl, rows, header, comments, bom)| {
            let mut s = String::new();
            if bom {
                s.push('\u{feff}');
            }
            for c in comments {
                s.push_str(&c);
                s.push_str(nl);
            }
            if let Some(h) = header {
                s.push_str(&h.join(d));
                s.push_str(nl);
            }
            for r in rows {
                s.push_str(&r.join(d));
                s.push_str(nl);
            }
            s.into_bytes()
        })
        .boxed()
}

fn npy_structured() -> BoxedStrategy<Vec<u8>> {
    let descr = prop::sample::select(
        &[
            "'<f8'",
            "'>f8'",
            "'<f4'",
            "'>f4'",
            "'<i8'",
            "'>i2'",
            "'|i1'",
            "'|u1'",
            "'<u4'",
            "'<u8'",
            "'<f2'",
            "'<c16'",
            "'|b1'",
            "'<U3'",
            "'|S4'",
            "'|O'",
            "'<M8[s]'",
            "'<V8'",
            "[('t', '<f8'), ('acc', '<f8')]",
            "[('a', '>i4'), ('b', '<f4')]",
            "[('a', '<f8'), ('a', '<f8')]",
            "[('x', [('y', '<f8')])]",
            "[('x', '<f8', (2,))]",
            "[]",
            "'zz'",
        ][..],
    );
    let dim = prop_oneof![
        4 => 0u64..40,
        1 => Just(u64::MAX),
        1 => Just(1u64 << 32),
        1 => any::<u64>(),
    ];
    (
        prop::sample::select(&[1u8, 2, 3][..]),
        descr,
        any::<bool>(),
        prop::collection::vec(dim, 0..4),
        prop::collection::vec(any::<u8>(), 0..400),
        any::<bool>(),
    )
        .prop_map(|(version, descr, fortran, shape, data, trailing_comma)| {
            let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
            let shape = match (dims.len(), trailing_comma) {
                (1, _) => format!("({},)", dims[0]),
                (_, true) => format!("({},)", dims.join(", ")),
                _ => format!("({})", dims.join(", ")),
            };
            let header = format!(
                "{{'descr': {descr}, 'fortran_order': {}, 'shape': {shape}, }}",
                if fortran { "True" } else { "False" }
            );
            npy_raw(version, &header, &data)
        })
        .boxed()
}

fn wav_structured() -> BoxedStrategy<Vec<u8>> {
    (
        prop::sample::select(&[1u16, 3, 0xfffe, 0, 2, 6, 7][..]),
        prop_oneof![0u16..9, any::<u16>()],
        prop_oneof![Just(8000u32), Just(0), any::<u32>()],
        prop_oneof![
            prop::sample::select(&[0u16, 1, 4, 8, 12, 16, 20, 24, 32, 48, 64][..]),
            any::<u16>()
        ],
        prop::option::of(any::<u16>()),
        prop::option::of(any::<u32>()),
        prop::collection::vec(any::<u8>(), 0..300),
    )
        .prop_map(|(tag, ch, rate, bits, ba, dl, data)| wav_raw(tag, ch, rate, bits, ba, dl, &data))
        .boxed()
}

// ---------------------------------------------------------------- targets

/// The shared entry point of target `name` (`gearscope::io::fuzz_entry`,
/// which the AFL binaries of `fuzz/` call too).
fn entry(name: &str, b: &[u8], scratch: &Path) -> Result<(), (String, PathBuf)> {
    gearscope::io::fuzz_entry::run(name, b, scratch).map_err(|r| (r.message, r.path))
}

fn run_text(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("text", b, s)
}

fn run_npy(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("npy", b, s)
}

fn run_wav(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("wav", b, s)
}

fn run_gzip(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("gzip", b, s)
}

fn run_openfast_text(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("openfast-out", b, s)
}

fn run_openfast_binary(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("openfast-outb", b, s)
}

fn run_torque_csv(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("torque-csv", b, s)
}

fn run_calibration(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("calibration-json", b, s)
}

fn run_detect_summary(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("summary-json", b, s)
}

fn run_checkpoint(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("checkpoint-jsonl", b, s)
}

// ------------------------------------------------ seeds of the other formats

/// Seed files: OpenFAST text, OpenFAST binary (the four formats), torque CSV.
type TorqueSeeds = (Vec<Vec<u8>>, Vec<Vec<u8>>, Vec<Vec<u8>>);

fn torque_seeds() -> TorqueSeeds {
    use gearsim::torque::{write_openfast_binary, write_openfast_text, OutbFormat};
    let dir = tempfile::tempdir().unwrap();
    let time: Vec<f64> = (0..30).map(|k| k as f64 * 0.05).collect();
    let tq: Vec<f64> = (0..30).map(|k| 40.0 + (k as f64 * 0.3).sin()).collect();
    let ws: Vec<f64> = (0..30).map(|k| 8.0 + 0.1 * k as f64).collect();
    let chans = vec![tq.clone(), ws.clone()];
    let names = ["HSShftTq", "Wind1VelX"];
    let units = ["(kN-m)", "(m/s)"];
    let mut bin = Vec::new();
    for (i, f) in [
        OutbFormat::WithTime,
        OutbFormat::WithoutTime,
        OutbFormat::NoCompressWithoutTime,
        OutbFormat::ChanLenIn,
    ]
    .into_iter()
    .enumerate()
    {
        let p = dir.path().join(format!("t{i}.outb"));
        write_openfast_binary(&p, f, &time, &names, &units, &chans).unwrap();
        bin.push(std::fs::read(&p).unwrap());
    }
    let p = dir.path().join("t.out");
    write_openfast_text(&p, &time, &names, &units, &chans).unwrap();
    let text = vec![std::fs::read(&p).unwrap()];
    let csv: String = std::iter::once("Time,HSShftTq\n".to_string())
        .chain((0..30).map(|k| format!("{},{}\n", time[k], tq[k])))
        .collect();
    (text, bin, vec![csv.into_bytes()])
}

fn calibration_seed() -> serde_json::Value {
    let cal = gearscope::detection::builtin::builtin_calibrations().unwrap();
    serde_json::to_value(&cal[0]).unwrap()
}

/// A JSON value with some leaves replaced, keys removed or values nested.
fn json_structured(seed: serde_json::Value) -> BoxedStrategy<Vec<u8>> {
    let leaf = prop_oneof![
        Just(serde_json::Value::Null),
        any::<i64>().prop_map(serde_json::Value::from),
        any::<f64>().prop_map(|v| serde_json::Number::from_f64(v)
            .map(serde_json::Value::Number)
            .unwrap_or(serde_json::Value::Null)),
        Just(serde_json::json!(1e308)),
        Just(serde_json::json!(u64::MAX)),
        Just(serde_json::json!(-1)),
        Just(serde_json::json!(0)),
        "[ -~]{0,8}".prop_map(serde_json::Value::from),
        Just(serde_json::json!([])),
        Just(serde_json::json!({})),
        Just(serde_json::json!(true)),
    ];
    (
        prop::collection::vec((any::<prop::sample::Index>(), leaf, 0u8..3), 1..6),
        any::<bool>(),
    )
        .prop_map(move |(edits, pretty)| {
            let mut v = seed.clone();
            for (i, new, how) in edits {
                let mut paths = Vec::new();
                collect_paths(&v, &mut Vec::new(), &mut paths);
                if paths.is_empty() {
                    break;
                }
                let path = &paths[i.index(paths.len())];
                edit_json(&mut v, path, new, how);
            }
            if pretty {
                serde_json::to_vec_pretty(&v).unwrap()
            } else {
                serde_json::to_vec(&v).unwrap()
            }
        })
        .boxed()
}

#[derive(Clone, Debug)]
enum Step {
    Key(String),
    Idx(usize),
}

fn collect_paths(v: &serde_json::Value, at: &mut Vec<Step>, out: &mut Vec<Vec<Step>>) {
    out.push(at.clone());
    match v {
        serde_json::Value::Object(m) => {
            for (k, c) in m {
                at.push(Step::Key(k.clone()));
                collect_paths(c, at, out);
                at.pop();
            }
        }
        serde_json::Value::Array(a) => {
            for (i, c) in a.iter().enumerate().take(4) {
                at.push(Step::Idx(i));
                collect_paths(c, at, out);
                at.pop();
            }
        }
        _ => {}
    }
}

/// `how`: 0 replace, 1 remove (from its parent), 2 wrap in an array.
fn edit_json(v: &mut serde_json::Value, path: &[Step], new: serde_json::Value, how: u8) {
    let Some((last, parent)) = path.split_last() else {
        *v = new;
        return;
    };
    let mut p = v;
    for s in parent {
        p = match (s, p) {
            (Step::Key(k), serde_json::Value::Object(m)) => m.get_mut(k).unwrap(),
            (Step::Idx(i), serde_json::Value::Array(a)) => &mut a[*i],
            _ => return,
        };
    }
    match (last, p) {
        (Step::Key(k), serde_json::Value::Object(m)) => match how {
            1 => {
                m.remove(k);
            }
            2 => {
                let old = m[k].take();
                m[k] = serde_json::json!([old]);
            }
            _ => {
                m[k] = new;
            }
        },
        (Step::Idx(i), serde_json::Value::Array(a)) => match how {
            1 => {
                a.remove(*i);
            }
            _ => a[*i] = new,
        },
        _ => {}
    }
}

fn detect_summary_seed() -> serde_json::Value {
    let cal = calibration_seed();
    serde_json::json!({
        "command": "detect",
        "input": {"path": "r.csv"},
        "windows": [
            {"window": 0, "start": 0, "damage_index": 3.5, "configuration": cal["configuration"]},
            {"window": 1, "start": 2000, "damage_index": null, "verdict_reason": "no events",
             "configuration": cal["configuration"]},
        ],
    })
}

const JSON_TOKENS: &[&str] = &[
    "{",
    "}",
    "[",
    "]",
    ",",
    ":",
    "\"",
    "null",
    "true",
    "1e999",
    "-",
    "\\u0000",
    "\\ud800",
    "\"configuration\"",
    "\"samples\"",
    "\"threshold\"",
    "NaN",
];

// ------------------------------------------------ seeds of the new formats

/// A MAT level 5 header (116 bytes of text, subsystem offset, version, endian).
fn mat5_header(big: bool) -> Vec<u8> {
    let mut h = b"MATLAB 5.0 MAT-file, written by the gearscope fuzz tests".to_vec();
    h.resize(116, b' ');
    h.extend_from_slice(&[0u8; 8]);
    if big {
        h.extend_from_slice(&0x0100u16.to_be_bytes());
        h.extend_from_slice(b"MI");
    } else {
        h.extend_from_slice(&0x0100u16.to_le_bytes());
        h.extend_from_slice(b"IM");
    }
    h
}

/// A MAT level 5 `miMATRIX` element with arbitrary fields: class, dims, name,
/// data element type and declared size (`None`: the consistent size).
#[allow(clippy::too_many_arguments)]
fn mat5_matrix(
    big: bool,
    class: u32,
    dims: &[i32],
    name: &[u8],
    data_type: u32,
    data: &[u8],
    data_size: Option<u32>,
    matrix_size: Option<u32>,
) -> Vec<u8> {
    let w = |b: &mut Vec<u8>, v: u32| {
        if big {
            b.extend_from_slice(&v.to_be_bytes())
        } else {
            b.extend_from_slice(&v.to_le_bytes())
        }
    };
    let pad = |b: &mut Vec<u8>| {
        while b.len() % 8 != 0 {
            b.push(0)
        }
    };
    let mut body = Vec::new();
    w(&mut body, 6); // miUINT32 array flags
    w(&mut body, 8);
    w(&mut body, class);
    w(&mut body, 0);
    w(&mut body, 5); // miINT32 dimensions
    w(&mut body, 4 * dims.len() as u32);
    for &d in dims {
        w(&mut body, d as u32);
    }
    pad(&mut body);
    w(&mut body, 1); // miINT8 name
    w(&mut body, name.len() as u32);
    body.extend_from_slice(name);
    pad(&mut body);
    w(&mut body, data_type);
    w(&mut body, data_size.unwrap_or(data.len() as u32));
    body.extend_from_slice(data);
    pad(&mut body);
    let mut out = Vec::new();
    w(&mut out, 14); // miMATRIX
    w(&mut out, matrix_size.unwrap_or(body.len() as u32));
    out.extend_from_slice(&body);
    out
}

/// The values `x` as a MAT data element's bytes, in the byte order.
fn mat5_doubles(big: bool, x: &[f64]) -> Vec<u8> {
    x.iter()
        .flat_map(|v| {
            if big {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        })
        .collect()
}

/// An element wrapped as `miCOMPRESSED` (what `-v7` and `savemat(do_compression=True)` write).
fn mat5_compressed(big: bool, element: &[u8]) -> Vec<u8> {
    let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::fast());
    e.write_all(element).unwrap();
    let z = e.finish().unwrap();
    let mut out = Vec::new();
    for v in [15u32, z.len() as u32] {
        out.extend_from_slice(&if big {
            v.to_be_bytes()
        } else {
            v.to_le_bytes()
        });
    }
    out.extend_from_slice(&z);
    out
}

/// MAT level 5 seeds: little- and big-endian, uncompressed and compressed,
/// a column vector, a matrix, a rate scalar next to a signal, int16 data.
fn mat_seeds() -> Vec<Vec<u8>> {
    let (t, _, acc) = signal(24);
    let mut seeds = Vec::new();
    for big in [false, true] {
        let sig = mat5_matrix(
            big,
            6,
            &[24, 1],
            b"acc",
            9,
            &mat5_doubles(big, &acc),
            None,
            None,
        );
        let both: Vec<f64> = t.iter().chain(&acc).copied().collect();
        let two = mat5_matrix(
            big,
            6,
            &[24, 2],
            b"x",
            9,
            &mat5_doubles(big, &both),
            None,
            None,
        );
        let fs = mat5_matrix(
            big,
            6,
            &[1, 1],
            b"fs",
            9,
            &mat5_doubles(big, &[2.0]),
            None,
            None,
        );
        let ints: Vec<u8> = acc
            .iter()
            .flat_map(|v| {
                let q = (v * 1000.0) as i16;
                if big {
                    q.to_be_bytes()
                } else {
                    q.to_le_bytes()
                }
            })
            .collect();
        let i16m = mat5_matrix(big, 10, &[1, 24], b"acc16", 3, &ints, None, None);
        let h = mat5_header(big);
        seeds.push([h.clone(), sig.clone()].concat());
        seeds.push([h.clone(), two.clone(), fs.clone()].concat());
        seeds.push([h.clone(), mat5_compressed(big, &sig)].concat());
        seeds.push(
            [
                h.clone(),
                mat5_compressed(big, &two),
                mat5_compressed(big, &fs),
                i16m,
            ]
            .concat(),
        );
    }
    seeds
}

const MAT_TOKENS: &[&str] = &[
    "MATLAB 5.0 MAT-file",
    "IM",
    "MI",
    "\u{e}\u{0}\u{0}\u{0}",
    "\u{f}\u{0}\u{0}\u{0}",
    "\u{6}\u{0}\u{0}\u{0}\u{8}\u{0}\u{0}\u{0}",
    "\u{5}\u{0}\u{0}\u{0}",
    "\u{9}\u{0}\u{0}\u{0}",
    "\u{78}\u{1}",
    "\u{78}\u{9c}",
    "\u{ff}\u{ff}\u{ff}\u{7f}",
];

/// A MAT level 5 file of generated matrices: any class, dimension count and
/// sizes, name, data type and declared sizes, compressed or not.
fn mat_structured() -> BoxedStrategy<Vec<u8>> {
    let dim = prop_oneof![
        4 => 0i32..30,
        1 => Just(-1i32),
        1 => Just(i32::MAX),
        1 => any::<i32>(),
    ];
    let size = prop_oneof![
        4 => Just(None),
        1 => Just(Some(u32::MAX)),
        1 => Just(Some(0u32)),
        1 => any::<u32>().prop_map(Some),
    ];
    let matrix = (
        prop_oneof![4 => Just(6u32), 1 => 0u32..20, 1 => any::<u32>()],
        prop::collection::vec(dim, 0..5),
        prop_oneof![
            Just(b"acc".to_vec()),
            Just(b"fs".to_vec()),
            Just(Vec::new()),
            prop::collection::vec(any::<u8>(), 0..12)
        ],
        prop_oneof![4 => Just(9u32), 2 => 1u32..20, 1 => any::<u32>()],
        prop::collection::vec(any::<u8>(), 0..256),
        size.clone(),
        size,
        any::<bool>(),
    );
    (any::<bool>(), prop::collection::vec(matrix, 1..4))
        .prop_map(|(big, ms)| {
            let mut out = mat5_header(big);
            for (class, dims, name, ty, data, ds, ms, compress) in ms {
                let m = mat5_matrix(big, class, &dims, &name, ty, &data, ds, ms);
                if compress {
                    out.extend(mat5_compressed(big, &m));
                } else {
                    out.extend(m);
                }
            }
            out
        })
        .boxed()
}

/// A TDMS object's property (name, type code, value bytes).
type TdmsProperty = (String, u32, Vec<u8>);

/// A TDMS object: path, raw data index (`None`: no data, 0xFFFFFFFF), properties.
type TdmsObject = (String, Option<(u32, u32, u64)>, Vec<TdmsProperty>);

fn tdms_string(b: &mut Vec<u8>, s: &[u8]) {
    b.extend_from_slice(&(s.len() as u32).to_le_bytes());
    b.extend_from_slice(s);
}

/// A TDMS segment by hand (little-endian, version 4713): lead-in, metadata
/// with `objects`, raw data `data`. `offsets` overrides the lead-in's next
/// segment and raw data offsets.
fn tdms_segment(
    toc: u32,
    objects: &[TdmsObject],
    data: &[u8],
    offsets: Option<(u64, u64)>,
) -> Vec<u8> {
    let mut meta = Vec::new();
    meta.extend_from_slice(&(objects.len() as u32).to_le_bytes());
    for (path, index, props) in objects {
        tdms_string(&mut meta, path.as_bytes());
        match index {
            None => meta.extend_from_slice(&0xffff_ffffu32.to_le_bytes()),
            Some((ty, dim, n)) => {
                meta.extend_from_slice(&20u32.to_le_bytes());
                meta.extend_from_slice(&ty.to_le_bytes());
                meta.extend_from_slice(&dim.to_le_bytes());
                meta.extend_from_slice(&n.to_le_bytes());
            }
        }
        meta.extend_from_slice(&(props.len() as u32).to_le_bytes());
        for (name, ty, value) in props {
            tdms_string(&mut meta, name.as_bytes());
            meta.extend_from_slice(&ty.to_le_bytes());
            meta.extend_from_slice(value);
        }
    }
    let (next, raw) = offsets.unwrap_or(((meta.len() + data.len()) as u64, meta.len() as u64));
    let mut out = b"TDSm".to_vec();
    out.extend_from_slice(&toc.to_le_bytes());
    out.extend_from_slice(&4713u32.to_le_bytes());
    out.extend_from_slice(&next.to_le_bytes());
    out.extend_from_slice(&raw.to_le_bytes());
    out.extend_from_slice(&meta);
    out.extend_from_slice(data);
    out
}

/// kTocMetaData | kTocNewObjList | kTocRawData.
const TOC_ALL: u32 = (1 << 1) | (1 << 2) | (1 << 3);

/// TDMS seeds: one double channel with `wf_increment`, two channels (double
/// and int16) in two segments, a string property on the root.
fn tdms_seeds() -> Vec<Vec<u8>> {
    let (_, _, acc) = signal(24);
    let inc = (
        "wf_increment".to_string(),
        10u32,
        0.5f64.to_le_bytes().to_vec(),
    );
    let mut name = Vec::new();
    tdms_string(&mut name, b"gearscope");
    let root = (
        "/".to_string(),
        None,
        vec![("name".to_string(), 0x20u32, name)],
    );
    let group = ("/'g'".to_string(), None, vec![]);
    let data: Vec<u8> = acc.iter().flat_map(|v| v.to_le_bytes()).collect();
    let one = tdms_segment(
        TOC_ALL,
        &[
            root.clone(),
            group.clone(),
            ("/'g'/'acc'".into(), Some((10, 1, 24)), vec![inc.clone()]),
        ],
        &data,
        None,
    );
    let ints: Vec<u8> = acc
        .iter()
        .flat_map(|v| ((v * 1000.0) as i16).to_le_bytes())
        .collect();
    let mut both = data[..96].to_vec();
    both.extend_from_slice(&ints[..24]);
    let objects = [
        root,
        group,
        ("/'g'/'acc'".into(), Some((10, 1, 12)), vec![inc]),
        ("/'g'/'n'".into(), Some((2, 1, 12)), vec![]),
    ];
    let mut two = tdms_segment(TOC_ALL, &objects, &both, None);
    let mut rest = data[96..].to_vec();
    rest.extend_from_slice(&ints[24..]);
    two.extend(tdms_segment(TOC_ALL, &objects[2..], &rest, None));
    vec![one, two]
}

const TDMS_TOKENS: &[&str] = &[
    "TDSm",
    "\u{e}\u{0}\u{0}\u{0}",
    "\u{69}\u{12}\u{0}\u{0}",
    "\u{14}\u{0}\u{0}\u{0}",
    "\u{ff}\u{ff}\u{ff}\u{ff}",
    "/'g'/'acc'",
    "wf_increment",
    "\u{a}\u{0}\u{0}\u{0}",
    "\u{20}\u{0}\u{0}\u{0}",
];

/// TDMS segments with arbitrary ToC flags, offsets, object counts, raw
/// data indices (type, dimension, count) and properties.
fn tdms_structured() -> BoxedStrategy<Vec<u8>> {
    let count = prop_oneof![
        4 => 0u64..64,
        1 => Just(u64::MAX),
        1 => Just(1u64 << 32),
        1 => any::<u64>(),
    ];
    let index = prop::option::of((
        prop_oneof![
            prop::sample::select(
                &[
                    1u32,
                    2,
                    3,
                    4,
                    5,
                    6,
                    7,
                    8,
                    9,
                    10,
                    0x20,
                    0x21,
                    0x44,
                    0xffff_ffff
                ][..]
            ),
            any::<u32>()
        ],
        prop_oneof![4 => Just(1u32), 1 => any::<u32>()],
        count,
    ));
    let prop_ = (
        prop::sample::select(&["wf_increment", "name", "wf_start_offset", ""][..])
            .prop_map(String::from),
        prop::sample::select(&[10u32, 9, 3, 0x20, 0x21, 0x44, 0, 0xffff_ffff][..]),
        prop::collection::vec(any::<u8>(), 0..16),
    );
    let object = (
        prop::sample::select(
            &[
                "/",
                "/'g'",
                "/'g'/'acc'",
                "/'g'/'b'",
                "/'g'/'acc''",
                "",
                "/'x",
            ][..],
        )
        .prop_map(String::from),
        index,
        prop::collection::vec(prop_, 0..3),
    );
    let segment = (
        prop_oneof![4 => Just(TOC_ALL), 1 => any::<u32>()],
        prop::collection::vec(object, 0..5),
        prop::collection::vec(any::<u8>(), 0..256),
        prop::option::of((any::<u64>(), any::<u64>())),
    );
    prop::collection::vec(segment, 1..3)
        .prop_map(|segs| {
            segs.iter()
                .flat_map(|(toc, objs, data, offs)| tdms_segment(*toc, objs, data, *offs))
                .collect()
        })
        .boxed()
}

/// A Parquet file written by the `parquet` crate: `t` and `acc` doubles
/// (one or two row groups), an INT32 and an optional column with nulls.
fn parquet_file(schema: &str, groups: &[Vec<ParquetColumn>]) -> Vec<u8> {
    use parquet::data_type::{DoubleType, Int32Type};
    use parquet::file::properties::WriterProperties;
    use parquet::file::writer::SerializedFileWriter;
    let schema = std::sync::Arc::new(parquet::schema::parser::parse_message_type(schema).unwrap());
    let props = std::sync::Arc::new(WriterProperties::builder().build());
    let mut buf = Vec::new();
    let mut w = SerializedFileWriter::new(&mut buf, schema, props).unwrap();
    for g in groups {
        let mut rg = w.next_row_group().unwrap();
        for c in g {
            let mut col = rg.next_column().unwrap().unwrap();
            match c {
                ParquetColumn::F64(v, def) => {
                    col.typed::<DoubleType>()
                        .write_batch(v, def.as_deref(), None)
                        .unwrap();
                }
                ParquetColumn::I32(v) => {
                    col.typed::<Int32Type>().write_batch(v, None, None).unwrap();
                }
            }
            col.close().unwrap();
        }
        rg.close().unwrap();
    }
    w.close().unwrap();
    buf
}

enum ParquetColumn {
    F64(Vec<f64>, Option<Vec<i16>>),
    I32(Vec<i32>),
}

fn parquet_seeds() -> Vec<Vec<u8>> {
    let (t, _, acc) = signal(24);
    let one = parquet_file(
        "message s { required double t; required double acc; }",
        &[vec![
            ParquetColumn::F64(t.clone(), None),
            ParquetColumn::F64(acc.clone(), None),
        ]],
    );
    let two = parquet_file(
        "message s { required double acc; required int32 n; }",
        &[
            vec![
                ParquetColumn::F64(acc[..12].to_vec(), None),
                ParquetColumn::I32((0..12).collect()),
            ],
            vec![
                ParquetColumn::F64(acc[12..].to_vec(), None),
                ParquetColumn::I32((12..24).collect()),
            ],
        ],
    );
    let def: Vec<i16> = (0..24).map(|k| i16::from(k % 5 != 3)).collect();
    let present: Vec<f64> = acc
        .iter()
        .zip(&def)
        .filter(|(_, &d)| d == 1)
        .map(|(v, _)| *v)
        .collect();
    let nulls = parquet_file(
        "message s { required double t; optional double acc; }",
        &[vec![
            ParquetColumn::F64(t, None),
            ParquetColumn::F64(present, Some(def)),
        ]],
    );
    vec![one, two, nulls]
}

const PARQUET_TOKENS: &[&str] = &[
    "PAR1",
    "\u{0}\u{0}\u{0}\u{0}PAR1",
    "\u{ff}\u{ff}\u{ff}\u{7f}PAR1",
    "\u{15}",
    "\u{19}\u{1c}",
    "\u{16}\u{0}",
    "acc",
];

/// A valid Parquet file with its footer (Thrift metadata) or a page header
/// region overwritten with arbitrary integers, and the footer length
/// replaced.
fn parquet_structured() -> BoxedStrategy<Vec<u8>> {
    (
        prop::sample::select(parquet_seeds()),
        prop::collection::vec(
            (
                any::<prop::sample::Index>(),
                prop::sample::select(INTERESTING_INTS),
                prop::sample::select(&[1usize, 2, 4][..]),
            ),
            1..4,
        ),
        prop::option::of(prop_oneof![Just(0u32), Just(u32::MAX), any::<u32>()]),
        any::<bool>(),
    )
        .prop_map(|(mut b, edits, footer_len, in_footer)| {
            let n = b.len();
            let flen = u32::from_le_bytes(b[n - 8..n - 4].try_into().unwrap()) as usize;
            let (lo, hi) = if in_footer {
                (n - 8 - flen, n - 8)
            } else {
                (4, n - 8 - flen)
            };
            for (i, v, w) in edits {
                if hi > lo + w {
                    let p = lo + i.index(hi - lo - w);
                    b[p..p + w].copy_from_slice(&v.to_le_bytes()[..w]);
                }
            }
            if let Some(f) = footer_len {
                b[n - 8..n - 4].copy_from_slice(&f.to_le_bytes());
            }
            b
        })
        .boxed()
}

/// A dataset of [`hdf5_file`]: name, shape, element type, raw
/// little-endian data, and an optional `MATLAB_class` string attribute.
struct H5Dataset {
    name: &'static str,
    dims: Vec<u64>,
    /// `true`: IEEE float64; `false`: signed 16-bit integers.
    float: bool,
    data: Vec<u8>,
    matlab_class: Option<&'static str>,
}

/// An HDF5 message of a version 1 object header: type, size (padded to 8),
/// flags, 3 reserved bytes, then the data padded to 8 bytes.
fn h5_message(out: &mut Vec<u8>, kind: u16, data: &[u8]) {
    let padded = data.len().div_ceil(8) * 8;
    out.extend_from_slice(&kind.to_le_bytes());
    out.extend_from_slice(&(padded as u16).to_le_bytes());
    out.extend_from_slice(&[0, 0, 0, 0]);
    out.extend_from_slice(data);
    out.resize(out.len() + padded - data.len(), 0);
}

/// A version 1 object header: version 1, reserved, message count,
/// reference count 1, size of the messages, 4 bytes of alignment padding.
fn h5_object_header(count: usize, messages: &[u8]) -> Vec<u8> {
    let mut h = vec![1u8, 0];
    h.extend_from_slice(&(count as u16).to_le_bytes());
    h.extend_from_slice(&1u32.to_le_bytes());
    h.extend_from_slice(&(messages.len() as u32).to_le_bytes());
    h.extend_from_slice(&0u32.to_le_bytes());
    h.extend_from_slice(messages);
    h
}

/// A dataspace message (version 1): rank, no maximum dimensions, the sizes.
fn h5_dataspace(dims: &[u64]) -> Vec<u8> {
    let mut d = vec![1u8, dims.len() as u8, 0, 0, 0, 0, 0, 0];
    for &n in dims {
        d.extend_from_slice(&n.to_le_bytes());
    }
    d
}

/// The smallest valid HDF5 file that holds `datasets`, written by hand (no
/// Rust crate writes HDF5 without libhdf5), as h5py's `libver='earliest'`
/// would lay it out but without a symbol-table B-tree: offsets and lengths
/// of 8 bytes, little-endian.
///
/// 1. at 0, the **superblock, version 0** (96 bytes): signature; versions 0;
///    offset and length sizes 8; group K values 4 and 16; no flags; base
///    address 0, no free-space or driver block (all ones), the end-of-file
///    address; the root group's symbol-table entry (no name, the root object
///    header's address, cache type 0: no cached B-tree, so the root is read
///    from its object header).
/// 2. at 96, the **root group's object header** (version 1) with one *link*
///    message (type 6, version 1, a hard link: name, address) per dataset,
///    the "new-style" compact group HDF5 1.8 writes.
/// 3. per dataset, an **object header** with a *dataspace* message (type 1,
///    version 1), a *datatype* message (type 3: IEEE float64, or a signed
///    16-bit fixed-point), a *data layout* message (type 8, version 3,
///    contiguous: address and size of the data), and optionally an
///    *attribute* message (type 12, version 1: `MATLAB_class`, a scalar
///    null-terminated ASCII string).
/// 4. the datasets' raw data, contiguous, one after the other.
fn hdf5_file(datasets: &[H5Dataset]) -> Vec<u8> {
    const SUPERBLOCK: usize = 96;
    // the datasets' object headers, with the data addresses filled in later
    let datatype = |float: bool| -> Vec<u8> {
        if float {
            // class 1, version 1; mantissa normalised (bits 4-5 = 2), sign bit 63
            let mut d = (0x11u32 | (0x3f20 << 8)).to_le_bytes().to_vec();
            d.extend_from_slice(&8u32.to_le_bytes());
            d.extend_from_slice(&0u16.to_le_bytes()); // bit offset
            d.extend_from_slice(&64u16.to_le_bytes()); // precision
            d.extend_from_slice(&[52, 11, 0, 52]); // exponent, mantissa location and size
            d.extend_from_slice(&1023u32.to_le_bytes()); // exponent bias
            d
        } else {
            // class 0, version 1, signed (bit 3)
            let mut d = (0x10u32 | (0x08 << 8)).to_le_bytes().to_vec();
            d.extend_from_slice(&2u32.to_le_bytes());
            d.extend_from_slice(&0u16.to_le_bytes());
            d.extend_from_slice(&16u16.to_le_bytes());
            d
        }
    };
    let header_of = |ds: &H5Dataset, data_address: u64| -> Vec<u8> {
        let mut m = Vec::new();
        h5_message(&mut m, 1, &h5_dataspace(&ds.dims));
        h5_message(&mut m, 3, &datatype(ds.float));
        let mut layout = vec![3u8, 1];
        layout.extend_from_slice(&data_address.to_le_bytes());
        layout.extend_from_slice(&(ds.data.len() as u64).to_le_bytes());
        h5_message(&mut m, 8, &layout);
        let mut count = 3;
        if let Some(class) = ds.matlab_class {
            let name = b"MATLAB_class\0";
            let mut a = vec![1u8, 0];
            a.extend_from_slice(&(name.len() as u16).to_le_bytes());
            a.extend_from_slice(&8u16.to_le_bytes()); // datatype size
            a.extend_from_slice(&8u16.to_le_bytes()); // dataspace size
            a.extend_from_slice(name);
            a.resize(8 + name.len().div_ceil(8) * 8, 0);
            // a string (class 3, version 1), null-terminated ASCII
            a.extend_from_slice(&0x13u32.to_le_bytes());
            a.extend_from_slice(&(class.len() as u32).to_le_bytes());
            a.extend_from_slice(&h5_dataspace(&[])); // scalar
            a.extend_from_slice(class.as_bytes());
            h5_message(&mut m, 12, &a);
            count += 1;
        }
        h5_object_header(count, &m)
    };
    // the root group: one link per dataset, to addresses known once the
    // root header's own size is (it does not depend on the addresses)
    let root_with = |addresses: &[u64]| -> Vec<u8> {
        let mut m = Vec::new();
        for (ds, &a) in datasets.iter().zip(addresses) {
            let mut l = vec![1u8, 0, ds.name.len() as u8];
            l.extend_from_slice(ds.name.as_bytes());
            l.extend_from_slice(&a.to_le_bytes());
            h5_message(&mut m, 6, &l);
        }
        h5_object_header(datasets.len(), &m)
    };
    let root_len = root_with(&vec![0; datasets.len()]).len();
    let headers_len: Vec<usize> = datasets.iter().map(|d| header_of(d, 0).len()).collect();
    let mut at = (SUPERBLOCK + root_len) as u64;
    let mut header_at = Vec::new();
    for l in &headers_len {
        header_at.push(at);
        at += *l as u64;
    }
    let mut data_at = Vec::new();
    for d in datasets {
        data_at.push(at);
        at += d.data.len() as u64;
    }
    let eof = at;
    let mut f = b"\x89HDF\r\n\x1a\n".to_vec();
    f.extend_from_slice(&[0, 0, 0, 0, 0, 8, 8, 0]);
    f.extend_from_slice(&4u16.to_le_bytes());
    f.extend_from_slice(&16u16.to_le_bytes());
    f.extend_from_slice(&0u32.to_le_bytes());
    for a in [0u64, u64::MAX, eof, u64::MAX] {
        f.extend_from_slice(&a.to_le_bytes());
    }
    f.extend_from_slice(&0u64.to_le_bytes()); // link name offset
    f.extend_from_slice(&(SUPERBLOCK as u64).to_le_bytes()); // root object header
    f.extend_from_slice(&[0u8; 24]); // cache type 0, reserved, scratch pad
    assert_eq!(f.len(), SUPERBLOCK);
    f.extend(root_with(&header_at));
    for (d, &a) in datasets.iter().zip(&data_at) {
        f.extend(header_of(d, a));
    }
    for d in datasets {
        f.extend_from_slice(&d.data);
    }
    assert_eq!(f.len() as u64, eof);
    f
}

/// HDF5 seeds: a float64 vector `acc`; a 2 x 24 matrix `x` (MATLAB's
/// layout of a 24 x 2 variable) with `MATLAB_class` "double" and a scalar
/// `fs`; an int16 vector; the first behind MATLAB v7.3's 512-byte user block.
fn hdf5_seeds() -> Vec<Vec<u8>> {
    let (t, _, acc) = signal(24);
    let f64s = |x: &[f64]| -> Vec<u8> { x.iter().flat_map(|v| v.to_le_bytes()).collect() };
    let vector = hdf5_file(&[H5Dataset {
        name: "acc",
        dims: vec![24],
        float: true,
        data: f64s(&acc),
        matlab_class: None,
    }]);
    let both: Vec<f64> = t.iter().chain(&acc).copied().collect();
    let matrix = hdf5_file(&[
        H5Dataset {
            name: "x",
            dims: vec![2, 24],
            float: true,
            data: f64s(&both),
            matlab_class: Some("double"),
        },
        H5Dataset {
            name: "fs",
            dims: vec![1, 1],
            float: true,
            data: f64s(&[2.0]),
            matlab_class: Some("double"),
        },
    ]);
    let ints = hdf5_file(&[H5Dataset {
        name: "acc16",
        dims: vec![24],
        float: false,
        data: acc
            .iter()
            .flat_map(|v| ((v * 1000.0) as i16).to_le_bytes())
            .collect(),
        matlab_class: Some("int16"),
    }]);
    let mut mat73 = b"MATLAB 7.3 MAT-file, written by the gearscope fuzz tests".to_vec();
    mat73.resize(512, 0);
    // a user block shifts every address: the base address stays 0 in
    // h5py's files, so the reader must find the superblock at 512 and
    // take addresses relative to it
    mat73.extend_from_slice(&vector);
    vec![vector, matrix, ints, mat73]
}

/// The HDF5 signature, then a superblock (version 0 to 3) with arbitrary
/// sizes and addresses, then arbitrary bytes; `user_block` puts it at 512
/// as MATLAB v7.3 does.
fn hdf5_structured() -> BoxedStrategy<Vec<u8>> {
    let addr = prop_oneof![
        3 => 0u64..600,
        1 => Just(u64::MAX),
        1 => any::<u64>(),
    ];
    (
        any::<bool>(),
        prop_oneof![3 => 0u8..4, 1 => any::<u8>()],
        prop_oneof![3 => Just(8u8), 1 => prop::sample::select(&[0u8, 1, 2, 4, 16, 255][..])],
        prop_oneof![3 => Just(8u8), 1 => prop::sample::select(&[0u8, 1, 2, 4, 16, 255][..])],
        prop::collection::vec(addr, 4..6),
        prop::collection::vec(any::<u8>(), 0..400),
    )
        .prop_map(|(user_block, version, so, sl, addrs, rest)| {
            let mut b = Vec::new();
            if user_block {
                b.extend_from_slice(b"MATLAB 7.3 MAT-file, written by the gearscope fuzz tests");
                b.resize(512, 0);
            }
            b.extend_from_slice(b"\x89HDF\r\n\x1a\n");
            b.push(version);
            if version < 2 {
                // free space, root group symbol table, reserved, shared header versions
                b.extend_from_slice(&[0, 0, 0, 0]);
                b.extend_from_slice(&[so, sl, 0]);
                b.extend_from_slice(&4u16.to_le_bytes()); // group leaf node K
                b.extend_from_slice(&16u16.to_le_bytes()); // group internal node K
                b.extend_from_slice(&0u32.to_le_bytes()); // file consistency flags
            } else {
                b.extend_from_slice(&[so, sl, 0]);
            }
            for a in addrs {
                b.extend_from_slice(&a.to_le_bytes());
            }
            b.extend_from_slice(&rest);
            b
        })
        .boxed()
}

const HDF5_TOKENS: &[&str] = &[
    "\u{89}HDF\r\n\u{1a}\n",
    "OHDR",
    "TREE",
    "HEAP",
    "SNOD",
    "FRHP",
    "BTHD",
    "\u{ff}\u{ff}\u{ff}\u{ff}\u{ff}\u{ff}\u{ff}\u{ff}",
    "MATLAB_class",
];

/// PHM 2009 seeds: three whitespace columns, with and without the header,
/// tab- and space-separated (and two wrong layouts the mutations repair).
fn phm09_seeds() -> Vec<Vec<u8>> {
    let (_, a, acc) = signal(24);
    let rows = |sep: &str| -> String {
        (0..24)
            .map(|k| {
                format!(
                    "{}{sep}{}{sep}{}\n",
                    acc[k],
                    -acc[k] * 0.5,
                    if k % 6 == 0 { 5.0 } else { a[k] * 0.0 }
                )
            })
            .collect()
    };
    vec![
        rows(" ").into_bytes(),
        rows("\t").into_bytes(),
        format!("acc1 acc2 tach\n{}", rows(" ")).into_bytes(),
        rows(",").into_bytes(),
        (0..24)
            .map(|k| format!("{} {}\n", acc[k], acc[k]))
            .collect::<String>()
            .into_bytes(),
    ]
}

fn run_mat(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("mat", b, s)
}

fn run_hdf5(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("hdf5", b, s)
}

fn run_tdms(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("tdms", b, s)
}

fn run_parquet(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("parquet", b, s)
}

fn run_phm09(b: &[u8], s: &Path) -> Result<(), (String, PathBuf)> {
    entry("phm09", b, s)
}

// ---------------------------------------------------------------- the tests

fn text_target() -> Target {
    Target {
        name: "text",
        run: run_text,
        inputs: || inputs(table_seeds(), TEXT_TOKENS, text_structured()),
    }
}

#[test]
fn fuzz_csv_and_text() {
    assert_no_crash(&text_target());
}

#[test]
fn fuzz_npy() {
    assert_no_crash(&Target {
        name: "npy",
        run: run_npy,
        inputs: || inputs(table_seeds(), NPY_TOKENS, npy_structured()),
    });
}

#[test]
fn fuzz_wav() {
    assert_no_crash(&Target {
        name: "wav",
        run: run_wav,
        inputs: || inputs(table_seeds(), WAV_TOKENS, wav_structured()),
    });
}

#[test]
fn fuzz_gzip() {
    assert_no_crash(&Target {
        name: "gzip",
        run: run_gzip,
        inputs: || {
            let seeds: Vec<Vec<u8>> = table_seeds().iter().map(|s| gzip(s)).collect();
            // structure: a compressed generated file, sometimes two members
            let structured = (
                prop_oneof![text_structured(), npy_structured(), wav_structured()],
                any::<bool>(),
            )
                .prop_map(|(b, twice)| {
                    let mut z = gzip(&b);
                    if twice {
                        z.extend(gzip(&b));
                    }
                    z
                })
                .boxed();
            inputs(seeds, &["\u{1f}\u{8b}", "\u{0}"], structured)
        },
    });
}

#[test]
fn fuzz_openfast_text() {
    assert_no_crash(&Target {
        name: "openfast-out",
        run: run_openfast_text,
        inputs: || {
            let (text, _, _) = torque_seeds();
            inputs(text, TEXT_TOKENS, text_structured())
        },
    });
}

#[test]
fn fuzz_openfast_binary() {
    assert_no_crash(&Target {
        name: "openfast-outb",
        run: run_openfast_binary,
        inputs: || {
            let (_, bin, _) = torque_seeds();
            let seeds = bin.clone();
            // structure: a valid file's header integers replaced
            let structured = (
                prop::sample::select(bin),
                prop::collection::vec((0usize..64, prop::sample::select(INTERESTING_INTS)), 1..4),
            )
                .prop_map(|(mut b, edits)| {
                    for (off, v) in edits {
                        let off = off * 2;
                        if off + 4 <= b.len() {
                            b[off..off + 4].copy_from_slice(&(v as i32).to_le_bytes());
                        }
                    }
                    b
                })
                .boxed();
            inputs(
                seeds,
                &["\u{0}\u{0}", "\u{ff}\u{ff}\u{ff}\u{7f}"],
                structured,
            )
        },
    });
}

#[test]
fn fuzz_torque_csv() {
    assert_no_crash(&Target {
        name: "torque-csv",
        run: run_torque_csv,
        inputs: || {
            let (_, _, csv) = torque_seeds();
            inputs(csv, TEXT_TOKENS, text_structured())
        },
    });
}

#[test]
fn fuzz_calibration_json() {
    assert_no_crash(&Target {
        name: "calibration-json",
        run: run_calibration,
        inputs: || {
            let seed = calibration_seed();
            let seeds = vec![
                serde_json::to_vec_pretty(&seed).unwrap(),
                serde_json::to_vec(&seed).unwrap(),
            ];
            inputs(seeds, JSON_TOKENS, json_structured(seed))
        },
    });
}

#[test]
fn fuzz_detect_summary_json() {
    assert_no_crash(&Target {
        name: "summary-json",
        run: run_detect_summary,
        inputs: || {
            let seed = detect_summary_seed();
            let seeds = vec![serde_json::to_vec_pretty(&seed).unwrap()];
            inputs(seeds, JSON_TOKENS, json_structured(seed))
        },
    });
}

#[test]
fn fuzz_evaluate_checkpoint() {
    assert_no_crash(&Target {
        name: "checkpoint-jsonl",
        run: run_checkpoint,
        inputs: || {
            let line = serde_json::json!({"fingerprint": "fp", "outcome": {"seed": 1}});
            let mut two = serde_json::to_vec(&line).unwrap();
            two.push(b'\n');
            two.extend(serde_json::to_vec(&line).unwrap());
            inputs(vec![two], JSON_TOKENS, json_structured(line))
        },
    });
}

#[test]
fn fuzz_mat() {
    assert_no_crash(&Target {
        name: "mat",
        run: run_mat,
        inputs: || inputs(mat_seeds(), MAT_TOKENS, mat_structured()),
    });
}

#[test]
fn fuzz_hdf5() {
    assert_no_crash(&Target {
        name: "hdf5",
        run: run_hdf5,
        inputs: || {
            // the hand-made valid files, and a few generated superblocks
            let mut runner = TestRunner::deterministic();
            let s = hdf5_structured();
            let mut seeds = hdf5_seeds();
            seeds.extend((0..4).map(|_| s.new_tree(&mut runner).unwrap().current()));
            inputs(seeds, HDF5_TOKENS, hdf5_structured())
        },
    });
}

#[test]
fn fuzz_tdms() {
    assert_no_crash(&Target {
        name: "tdms",
        run: run_tdms,
        inputs: || inputs(tdms_seeds(), TDMS_TOKENS, tdms_structured()),
    });
}

#[test]
fn fuzz_parquet() {
    assert_no_crash(&Target {
        name: "parquet",
        run: run_parquet,
        inputs: || inputs(parquet_seeds(), PARQUET_TOKENS, parquet_structured()),
    });
}

#[test]
fn fuzz_phm09() {
    assert_no_crash(&Target {
        name: "phm09",
        run: run_phm09,
        inputs: || inputs(phm09_seeds(), TEXT_TOKENS, text_structured()),
    });
}

/// The seed files of target `name` (the ones its `fuzz_*` test mutates)
/// and a few inputs of its structure generator, for the AFL++ corpus.
fn corpus(name: &str) -> Vec<Vec<u8>> {
    let (text, bin, csv) = torque_seeds();
    let cal = calibration_seed();
    let summary = detect_summary_seed();
    let line = serde_json::json!({"fingerprint": "fp", "outcome": {"seed": 1}});
    let (mut seeds, structured): (Vec<Vec<u8>>, Option<BoxedStrategy<Vec<u8>>>) = match name {
        "text" => (table_seeds(), Some(text_structured())),
        "npy" => (table_seeds(), Some(npy_structured())),
        "wav" => (table_seeds(), Some(wav_structured())),
        "gzip" => (table_seeds().iter().map(|s| gzip(s)).collect(), None),
        "openfast-out" => (text, None),
        "openfast-outb" => (bin, None),
        "torque-csv" => (csv, None),
        "calibration-json" => (
            vec![
                serde_json::to_vec_pretty(&cal).unwrap(),
                serde_json::to_vec(&cal).unwrap(),
            ],
            Some(json_structured(cal)),
        ),
        "summary-json" => (
            vec![serde_json::to_vec_pretty(&summary).unwrap()],
            Some(json_structured(summary)),
        ),
        "checkpoint-jsonl" => {
            let mut two = serde_json::to_vec(&line).unwrap();
            two.push(b'\n');
            two.extend(serde_json::to_vec(&line).unwrap());
            (vec![two], None)
        }
        "mat" => (mat_seeds(), Some(mat_structured())),
        "hdf5" => (hdf5_seeds(), Some(hdf5_structured())),
        "tdms" => (tdms_seeds(), Some(tdms_structured())),
        "parquet" => (parquet_seeds(), Some(parquet_structured())),
        "phm09" => (phm09_seeds(), None),
        other => panic!("no fuzz target {other}"),
    };
    if let Some(st) = structured {
        let mut runner = TestRunner::deterministic();
        seeds.extend((0..4).map(|_| st.new_tree(&mut runner).unwrap().current()));
    }
    seeds
}

/// The AFL++ seed corpus (`scripts/fuzz_afl.sh`): every target's seeds run
/// through the shared entry point without a crash, a defect or a slow
/// execution, and the valid files among them are accepted. With
/// `GEARSCOPE_AFL_SEEDS=DIR` they are written to `DIR/TARGET/`.
#[test]
fn afl_seed_corpus_runs_clean() {
    install_hook();
    let scratch = tempfile::tempdir().unwrap();
    let dir = std::env::var_os("GEARSCOPE_AFL_SEEDS").map(PathBuf::from);
    for &name in gearscope::io::fuzz_entry::TARGETS {
        let seeds = corpus(name);
        assert!(!seeds.is_empty(), "{name}");
        let target = Target {
            name,
            run: |_, _| Ok(()),
            inputs: || unreachable!(),
        };
        let mut accepted = 0;
        for (i, s) in seeds.iter().enumerate() {
            let t = Target {
                run: match name {
                    "text" => run_text,
                    "npy" => run_npy,
                    "wav" => run_wav,
                    "gzip" => run_gzip,
                    "openfast-out" => run_openfast_text,
                    "openfast-outb" => run_openfast_binary,
                    "torque-csv" => run_torque_csv,
                    "calibration-json" => run_calibration,
                    "summary-json" => run_detect_summary,
                    "checkpoint-jsonl" => run_checkpoint,
                    "mat" => run_mat,
                    "hdf5" => run_hdf5,
                    "tdms" => run_tdms,
                    "parquet" => run_parquet,
                    _ => run_phm09,
                },
                ..target
            };
            if let Err(why) = execute(&t, s, scratch.path()) {
                panic!("{name} seed {i}: {why}");
            }
            if (t.run)(s, scratch.path()).is_ok() {
                accepted += 1;
            }
            if let Some(d) = &dir {
                let d = d.join(name);
                std::fs::create_dir_all(&d).unwrap();
                std::fs::write(d.join(format!("seed-{i:02}.bin")), s).unwrap();
            }
        }
        // at least one valid file per target (the wrong layouts of phm09
        // and the other formats' files among the table seeds are rejected)
        assert!(accepted >= 1, "{name}: no seed is accepted");
    }
}

/// The new formats' seeds are valid files: each reads as its format.
#[test]
fn the_new_formats_seeds_are_read() {
    let scratch = tempfile::tempdir().unwrap();
    for (run, seeds) in [
        (run_mat as Run, mat_seeds()),
        (run_tdms, tdms_seeds()),
        (run_parquet, parquet_seeds()),
        (run_phm09, phm09_seeds()[..3].to_vec()),
        (run_hdf5, hdf5_seeds()),
    ] {
        for (i, s) in seeds.iter().enumerate() {
            run(s, scratch.path()).unwrap_or_else(|e| panic!("seed {i}: {}", e.0));
        }
    }
    let t = gearscope::io::parse_table(Path::new("x.tdms"), tdms_seeds()[1].clone()).unwrap();
    assert_eq!(t.len(), 24);
    assert_eq!(t.sample_rate, Some(2.0));
    let t = gearscope::io::parse_table(Path::new("x.mat"), mat_seeds()[3].clone()).unwrap();
    assert_eq!(t.len(), 24);
    // the hand-made HDF5 files read as what they hold
    let (t, _, acc) = signal(24);
    let h5 = hdf5_seeds();
    for i in [0, 3] {
        let sig = gearscope::io::parse_table(Path::new("x.h5"), h5[i].clone())
            .unwrap()
            .into_signal(None)
            .unwrap();
        assert_eq!(sig.values, acc, "seed {i}");
    }
    let m = gearscope::io::parse_table(Path::new("x.mat"), h5[1].clone()).unwrap();
    assert_eq!(m.sample_rate, Some(2.0));
    let sel = "x/1".parse::<gearscope::io::ColumnSel>().unwrap();
    assert_eq!(m.clone().into_signal(Some(&sel)).unwrap().values, acc);
    let sel = "x/0".parse::<gearscope::io::ColumnSel>().unwrap();
    assert_eq!(m.into_signal(Some(&sel)).unwrap().values, t);
    let sig = gearscope::io::parse_table(Path::new("x.h5"), h5[2].clone())
        .unwrap()
        .into_signal(None)
        .unwrap();
    assert_eq!(sig.values[1], f64::from((acc[1] * 1000.0) as i16));
}

/// The harness finds what it must: a target that panics on a byte the
/// mutations insert, and one whose message has two lines, both fail.
#[test]
fn the_harness_reports_panics_and_multi_line_messages() {
    fn panics(b: &[u8], _: &Path) -> Result<(), (String, PathBuf)> {
        assert!(!b.contains(&b';'), "a semicolon");
        Ok(())
    }
    fn two_lines(b: &[u8], _: &Path) -> Result<(), (String, PathBuf)> {
        if b.contains(&b'\n') {
            return Err(("first line\nsecond line".into(), PathBuf::from("x")));
        }
        Ok(())
    }
    for (run, expected) in [
        (panics as Run, "a semicolon"),
        (two_lines, "control character"),
    ] {
        let report = fuzz(&Target {
            name: "self-check",
            run,
            inputs: || inputs(table_seeds(), TEXT_TOKENS, text_structured()),
        });
        assert!(!report.crashes.is_empty());
        assert!(
            report.crashes[0].1.contains(expected),
            "{}",
            report.crashes[0].1
        );
    }
}

// ---------------------------------------------------------------- regressions
// Every crash the targets found, kept as a test (input and what it must give).

/// The message of a target's rejection of `bytes`, checked to be one sentence.
fn rejection(run: Run, bytes: &[u8]) -> String {
    let scratch = tempfile::tempdir().unwrap();
    let t0 = Instant::now();
    let (msg, path) = run(bytes, scratch.path()).expect_err("the input must be rejected");
    assert!(t0.elapsed() < Duration::from_secs(1), "{:?}", t0.elapsed());
    one_sentence(&msg, &path).unwrap();
    msg
}

/// text: a quoted cell with tabs and a newline was quoted raw, so the
/// message spanned lines; now control characters are escaped.
#[test]
fn regression_text_cell_with_control_characters() {
    let msg = rejection(run_text, b"a,b\n\"x\ty\nz\",1\n");
    assert_eq!(
        msg,
        "x.csv, line 2, column \"a\" (index 0): \"x\\ty\\nz\" is not a number"
    );
}

/// text: a 300-digit cell made a 400-character message; cells are cut at 40
/// characters.
#[test]
fn regression_text_long_cell() {
    let long = format!("a\n-0.{}1 2\n", "0".repeat(300));
    let msg = rejection(run_text, long.as_bytes());
    assert_eq!(
        msg,
        format!(
            "x.csv, line 2, column \"a\" (index 0): \"-0.{}…\" is not a number",
            "0".repeat(37)
        )
    );
}

/// npy: npyz's header parse error is several lines (a caret diagram); the
/// message keeps its first line.
#[test]
fn regression_npy_header_syntax_error() {
    let bytes = npy_raw(
        1,
        "{'descr': '<f8', 'fortran_order': False, #shape': (2,), }",
        &[0; 16],
    );
    let msg = rejection(run_npy, &bytes);
    assert!(
        msg.starts_with(
            "x.npy is not a readable NPY file: bad header (could not parse Python expression"
        ),
        "{msg}"
    );
}

/// OpenFAST text: a units cell holding DEL (0x7f) was shown raw.
#[test]
fn regression_openfast_text_control_character() {
    let text = "header\n\nTime\tHSShftTq\n(s)\t(kN-m)\n0.0\t4\u{7f}0\n";
    let msg = rejection(run_openfast_text, text.as_bytes());
    assert!(
        msg.ends_with("line 5 has a value '4\\u{7f}0' that is not a number"),
        "{msg}"
    );
}

/// torque CSV: a value with NUL bytes, and a 400-digit value.
#[test]
fn regression_torque_csv_values() {
    let msg = rejection(run_torque_csv, b"Time,HSShftTq\n0,40\n0.05,40.\0\x002\n");
    assert!(
        msg.ends_with("line 3 has a value '40.\\u{0}\\u{0}2' that is not a number"),
        "{msg}"
    );
    let long = format!("Time,HSShftTq\n0,4{}x\n", "0".repeat(400));
    let msg = rejection(run_torque_csv, long.as_bytes());
    assert!(
        msg.ends_with(&format!(
            "a value '4{}…' that is not a number",
            "0".repeat(39)
        )),
        "{msg}"
    );
}

/// OpenFAST binary: a channel count of 2³¹ − 1 in a 600-byte file made the
/// reader allocate 16 GiB of scale factors (one execution took a minute);
/// counts are now checked against the file's size first. Channel names with
/// NUL bytes were shown raw.
#[test]
fn regression_openfast_binary_header_counts_and_names() {
    let (_, bin, _) = torque_seeds();
    // format 3 (float64 channels): id, channel count, step count at bytes 0, 2, 6
    let mut b = bin[2].clone();
    assert_eq!(i16::from_le_bytes([b[0], b[1]]), 3);
    b[2..6].copy_from_slice(&i32::MAX.to_le_bytes());
    let msg = rejection(run_openfast_binary, &b);
    assert!(
        msg.ends_with(&format!(
            "the file is truncated or damaged: its header claims {} channels, more than its {} bytes can describe",
            i32::MAX,
            b.len()
        )),
        "{msg}"
    );
    // a time-step count that overflows the size computation
    let mut b = bin[0].clone();
    b[6..10].copy_from_slice(&i32::MAX.to_le_bytes());
    let msg = rejection(run_openfast_binary, &b);
    assert!(msg.contains("but its header announces"), "{msg}");
    // a NUL in the torque channel's name
    let mut b = bin[2].clone();
    let at = b.windows(8).position(|w| w == b"HSShftTq").unwrap();
    b[at] = 0;
    b[at + 1] = 0;
    let msg = rejection(run_openfast_binary, &b);
    assert!(
        msg.contains("(channels: \\u{0}\\u{0}ShftTq, Wind1VelX)"),
        "{msg}"
    );
}

/// npy: a shape whose product overflows 64 bits (2³² × 2³²) made npyz count
/// 0 records, and the reader then sized its columns from the shape: a
/// 32 GiB allocation that aborted the process. The shape is now checked
/// against the values read; a structured array's record count likewise.
#[test]
fn regression_npy_shape_product_overflows() {
    let bytes = npy_raw(
        1,
        "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
        &[],
    );
    let msg = rejection(run_npy, &bytes);
    assert_eq!(
        msg,
        "x.npy is not a readable NPY file: its shape [4294967296, 4294967296] is too large (its non-zero dimensions multiply beyond 2^64)"
    );
    let bytes = npy_raw(
        1,
        "{'descr': [('t', '<f8'), ('acc', '<f8')], 'fortran_order': False, 'shape': (4294967296, 4294967296), }",
        &[],
    );
    let msg = rejection(run_npy, &bytes);
    assert!(msg.contains("is too large"), "{msg}");
    // a zero dimension makes the product 0, but npyz's strides (C order:
    // from the last axis) still multiply 2^32 by 2^32
    let bytes = npy_raw(
        1,
        "{'descr': '<f8', 'fortran_order': False, 'shape': (0, 4294967296, 4294967296), }",
        &[],
    );
    let msg = rejection(run_npy, &bytes);
    assert!(msg.contains("is too large"), "{msg}");
    let bytes = npy_raw(
        1,
        "{'descr': [('t', '<f8'), ('acc', '<f8')], 'fortran_order': False, 'shape': (2305843009213693952,), }",
        &[],
    );
    let msg = rejection(run_npy, &bytes);
    assert!(msg.contains("more records than any file holds"), "{msg}");
}

/// npy: the AFL++ build (every crate with overflow checks, as in a debug
/// build) panicked inside npyz on the shapes above, before gearscope's own
/// check: npyz multiplies the dimensions unchecked, which a release build
/// wraps. Two of the proptest seeds crashed it (the AFL++ dry run of `npy`).
#[test]
fn regression_npy_shape_overflow_is_refused_before_npyz() {
    for shape in [
        "(4294967296, 4294967296)",
        "(0, 4294967296, 4294967296)",
        "[4294967296, 4294967297]",
    ] {
        for version in [1, 2, 3] {
            let header = format!("{{'descr': '<f8', 'fortran_order': True, 'shape': {shape}, }}");
            let msg = rejection(run_npy, &npy_raw(version, &header, &[0; 8]));
            assert!(msg.contains("is too large"), "{shape} v{version}: {msg}");
        }
    }
    // a repeated key: npyz keeps the last one, and so does the check
    let header = "{'descr': '<f8', 'fortran_order': False, 'shape': (4294967296, 4294967296), 'shape': (2,), }";
    run_npy(
        &npy_raw(1, header, &[0; 16]),
        tempfile::tempdir().unwrap().path(),
    )
    .unwrap();
}

/// npy: a header opening many `{` (AFL++, `npy` and `text`, 4 and 5 hangs
/// in 60 s each; the `text` ones were NPY files too) ran for minutes:
/// npyz's header parser, `py_literal`'s PEG grammar, parses a nested value
/// again for each alternative of each bracket around it when it fails,
/// three times per `{`, so 14 took 36 s and 16 took 424 s in a release
/// build. The header's nesting is now bounded before npyz reads it (and its
/// length, by NumPy's own 10 000 bytes).
#[test]
fn regression_npy_header_nesting() {
    let found: String = [
        "934e554d5059010088007b7b7b7b7b7b7b7b7b7b7b7b7b7b7b7b7b7b7b276465736372273a20273c6638272c2027666f",
        "727472616e5f6f72646572273a2046616c73652c20277368617065273a202832342c20292c207d202020202020202020",
        "202020202020202020202020202020202020202020202020202001202020202020202020202020202020202020202020",
        "200a333333333333d33f7715f3d4eeaacf3ff0054b74e8aede3f0d8fbf16fccfe53fee0c098f54edea3f8c4111fe145e",
        "ee3f8b6d2c9b7aebef404682b118d07cef3f46b4d1eaf618ed3fa9e3d0c2f9e5e83fb1cacf0daf26e33ffb83c139226d",
        "d83f5bd5b66d381010101010101010101010101010ed47efbf60e4f8ce101010101010101010c23f8ca46424adb2bbbf",
        "1f62ba7e3b73d6bf210675f63a4ae2bfae1edcddb937e8bf7083fbb8c0a3ecbf8040c73d101010101010101034faefbf",
        "3399e0f581afeebfa38dd500407cebbf57b00a4ec993e6bf2f36e37bd243e0bf",
    ]
    .concat();
    let found: Vec<u8> = (0..found.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&found[i..i + 2], 16).unwrap())
        .collect();
    for run in [run_npy as Run, run_text] {
        let msg = rejection(run, &found);
        assert!(msg.contains("nests brackets too deeply"), "{msg}");
    }
    // deep lists and sets, balanced or not, and braces after a string
    // that holds a quote inside `\N{...}` (the parser reads on past it)
    for header in [
        format!("{}'descr': '<f8', 'shape': (24, ), }}", "{".repeat(16)),
        format!("{{'descr': {}'<f8'{}, }}", "[".repeat(24), "]".repeat(24)),
        format!(
            "{{'descr': '<f8', 'n': '\\N{{'}}', 'x': {}1{}, }}",
            "{".repeat(16),
            "}".repeat(16)
        ),
        format!(
            "{{'descr': '<f8', 'n': '\\\r\n', 'x': {}, }}",
            "{".repeat(16)
        ),
    ] {
        let msg = rejection(run_npy, &npy_raw(1, &header, &[0; 8]));
        assert!(
            msg.contains("nests brackets too deeply"),
            "{header:?}: {msg}"
        );
    }
    // the most nesting allowed, `{[[` (3·2·2 = 12), failing after a
    // 10 000-byte header: still quick (`rejection` allows 1 s)
    let header = format!("{{[[{}", "1,".repeat(4_960));
    let msg = rejection(run_npy, &npy_raw(2, &header, &[]));
    assert!(msg.contains("bad header"), "{msg}");
    // a header longer than NumPy reads
    let header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }}{}",
        " ".repeat(10_000)
    );
    let msg = rejection(run_npy, &npy_raw(2, &header, &[0; 16]));
    assert!(
        msg.contains("more than the 10000 NumPy itself reads"),
        "{msg}"
    );
    // brackets inside strings do not count: a field named with 24 of them
    let scratch = tempfile::tempdir().unwrap();
    let name = "{[".repeat(12);
    let header = format!(
        "{{'descr': [('t', '<f8'), ('{name}', '<f8')], 'fortran_order': False, 'shape': (3,), }}"
    );
    let data: Vec<u8> = (0..6).flat_map(|k| f64::from(k).to_le_bytes()).collect();
    run_npy(&npy_raw(1, &header, &data), scratch.path()).unwrap();
    // a nested structured dtype gets past the bound to the reader's own
    // message
    let header = "{'descr': [('t', '<f8'), ('a', [('b', '<f8', (2,))])], 'fortran_order': False, 'shape': (3,), }";
    let msg = rejection(run_npy, &npy_raw(1, header, &[0; 72]));
    assert!(
        msg.contains("every field must be a float or integer scalar"),
        "{msg}"
    );
}

/// calibration JSON: `max_level` 18446744073709551615 in the configuration
/// went unclamped through PyDMD's cap (compared as a negative i64) and the
/// memory check collected 2⁶⁴ level widths: a capacity-overflow panic
/// (`FUZZ_SECONDS=30 scripts/fuzz.sh`, seed 27). Now clamped like any deep
/// level, with the usual warning at run time.
#[test]
fn regression_calibration_huge_max_level() {
    let mut v = calibration_seed();
    v["configuration"]["max_level"] = serde_json::json!(u64::MAX);
    let scratch = tempfile::tempdir().unwrap();
    run_calibration(&serde_json::to_vec(&v).unwrap(), scratch.path()).unwrap();
}

/// calibration-json: a list of healthy indices replaced by one long string
/// (seed 31, 5 s) gave a 1,753-character message, serde quoting the whole
/// value; the reason is now cut to its start and its position.
#[test]
fn regression_calibration_long_string_value() {
    let mut v = calibration_seed();
    let long: Vec<String> = (0..200).map(|i| format!("{}.123456789", 80 + i)).collect();
    v["healthy_indices"] = serde_json::json!(long.join(","));
    let msg = rejection(run_calibration, &serde_json::to_vec(&v).unwrap());
    assert!(
        msg.contains("is not a calibration file (invalid type"),
        "{msg}"
    );
    assert!(msg.contains("at line 1 column"), "{msg}");
}

/// parquet: the first full test run after `batch` and the formats were
/// merged (seed 27, 0.3 s) found two inputs on which the `parquet` crate
/// panics instead of returning an error: a column chunk whose offset is
/// negative (an assert in `ColumnChunkMetaData::byte_range`) and a
/// dictionary-encoded page without a dictionary page (an `expect` in its
/// decoder). Column chunks are now checked against the file's size and a
/// panic inside the crate is caught (`io::quietly`).
#[test]
fn regression_parquet_reader_panics() {
    let negative: String = [
        "5041523115041580031580034c153015001200000000000000000000000000000000e03f000000000000f03f00000000",
        "0000f83f0000000000000040000000000000044000000000000008400000a94221c60c40000000000000104000000000",
        "000012400000000000001440000000000000164000000000000018400000000000001a400000000000001c4000000000",
        "00001e400000000000002040000000000000214000000000000022400000000000002340000000000000244000000000",
        "00002540000000000000264000000000000027401500152215222c1530151015061506000005072088418a3928a9c59a",
        "7b30ca49abbd15041580031580034c15301500120000333333333333d33f7715f3d4eeaacf3ff0054b74e8aede3f0d8f",
        "bf16fccfe53fee0c098f54edea3f8c4111fe145eee3f8b6d2c9b7aebef3f4682b118d07cef3f46b4d1eaf618ed3fa9e3",
        "d0c2f9e5e83fb1cacf0daf26e33ffb83c139226dd83f5bd5b66d3810c23f8ca46424adb2bbbf1f62ba7e3b73d6bf2106",
        "75f63a4ae2bfae1edcddb937e8bf7083fbb8c0a3ecbf8040c73ded47efbf60e4f8de34faefbf3399e0f581afeebfa38d",
        "d530647cebbf57b00a4ec993e6bf2f36e37bd243e0bf1500152215222c1530151015061506000005072088418a3928a9",
        "c59a7b30ca49abbd19120219180800000000000000001918080000000000002740150219160039160000191202191808",
        "60e4f8de34faefbf1918088b6d2c9b7aebef3f150219160039160000191c16a803154416000000191c168c0715441600",
        "00001502193c480173150400150a250018017400150a25001803616363001630191c192c26001c150a19250010191801",
        "741500163016e40316e40326a80326081c360028080000000000002740180800000000000000001111160000192c1504",
        "1500150200150015101502000016d808151616d00715440026001c150a192500101918036163631500163016e40316ff",
        "03268c0726ec031c360028088b6d2c9b7aebef3f180860e4f8de34faefbf1111160000192c1504150015020015001510",
        "1502000016ee08151616940815440016c8071630260816c8071400002819706172717565742d72732076657273696f6e",
        "2036302e322e30192c2c00002c000000fe00000050415231",
    ]
    .concat();
    let no_dictionary: String = [
        "50415231150415c00115c0014c15181500120000333333333333d33f7715f3d4eeaacf3ff0054b74e8aede3f0d8fbf16",
        "fccfe53fee0c098f54edea3f8c4111fe145eee3f8b6d2c9b7aebef3f4682b118d07cef3f46b4d1eaf618ed3fa9e3d0c2",
        "f9e5e83fb1cacf0daf26e33ffb83c139226dd83f1500151415142c1518151015061506000004051032547698ba000015",
        "04156015604c151815001200000000000001000000020000000300000004000000050000000600000007000000080000",
        "00090000000a0000000b0000001500151415142c1518151015061506000004051032547698ba0000150415c00115c001",
        "4c151815001200005bd5b66d3810c23f8ca46424adb2bbbf1f62ba7e3b73d6bf210675f63a4ae2bfae1edcddb937e8bf",
        "7083fbb8c0a3ecbf8040c73ded47efbf60e4f8de34faefbf3399e0f581afeebfa38dd530647cebbf57b00a4ec993e6bf",
        "2f36e37bd243e0bf1500151415142c1518151015061506000004051032547698ba00001502156015604c151815001200",
        "000c0000000d0000000e0000000f00000010000000110000001200000013000000140000001500000016000000170000",
        "001500151415142c1518151015061506000004051032547698ba00001912021918087715f3d4eeaacf3f1918088b6d2c",
        "9b7aebef3f150219160039160000191202191804000000001918040b00000015021916000019120219180860e4f8de34",
        "faefbf1918085bd5b66d3810c23f1502191600391600001912021918040c00000019180417000000150219160000191c",
        "16e801153616000000191c169a03153616000000191c16b005153616000000191c16e2061536160000001502193c4801",
        "73150400150a25001803616363001502250018016e001630192c192c26001c150a192500101918036163631500161816",
        "960216960226e80126081c360028088b6d2c9b7aebef3f18087715f3d4eeaacf3f1111160000192c1504150015020015",
        "0015101502000016fc08151616980715440026001c1502192500101918016e1500161816b20116b201269a03269e021c",
        "18040b000000180400000000160028040b000000180400000000111100192c1504150015020015001510150200001692",
        "09151616dc07152e0016c8031618260816c803140000192c26001c150a19250010191803616363150016181696021696",
        "0226b00526d0031c360028085bd5b66d3810c23f180860e4f8de34faefbf1111160000192c1504150015020015001510",
        "1502000016a8091516168a0815440026001c1502192500101918016e1500161816b20116b20126e20626e6051c180417",
        "00000018040c000000160028041700000018040c000000111100192c15041500150200150015101502000016be091516",
        "16ce08152e0016c803161826d00316c8031402002819706172717565742d72732076657273696f6e2036302e322e3019",
        "2c2c00001c000000be01000050415231",
    ]
    .concat();
    for hex in [negative, no_dictionary] {
        let bytes: Vec<u8> = (0..hex.len())
            .step_by(2)
            .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
            .collect();
        let msg = rejection(run_parquet, &bytes);
        assert!(
            msg.contains("claims bytes") || msg.contains("stopped on damaged data"),
            "{msg}"
        );
    }
}

/// mat: a compressed matrix whose sub-element declared 4294967295 bytes made
/// matfile reserve vectors of that size before reading (7 GiB resident, the
/// first 50-s run of `mat`, seed 27, killed); sub-element sizes are now
/// checked against their matrix, and a compressed matrix's size against
/// what it inflates to.
#[test]
fn regression_mat_sub_element_size_beyond_the_file() {
    let (_, _, acc) = signal(24);
    let mut m = mat5_matrix(
        false,
        6,
        &[24, 1],
        b"acc",
        9,
        &mat5_doubles(false, &acc),
        Some(u32::MAX),
        None,
    );
    let msg = rejection(run_mat, &[mat5_header(false), m.clone()].concat());
    assert!(
        msg.contains("holds a sub-element that declares 4294967295 bytes"),
        "{msg}"
    );
    let msg = rejection(
        run_mat,
        &[mat5_header(false), mat5_compressed(false, &m)].concat(),
    );
    assert!(
        msg.contains("holds a sub-element that declares 4294967295 bytes"),
        "{msg}"
    );
    // the matrix's own size larger than what the compressed element holds
    m[4..8].copy_from_slice(&u32::MAX.to_le_bytes());
    let msg = rejection(
        run_mat,
        &[mat5_header(false), mat5_compressed(false, &m)].concat(),
    );
    assert!(
        msg.contains("declares a matrix of 4294967295 bytes but inflates to"),
        "{msg}"
    );
    // the input the run found (753 bytes)
    let found: String = [
        "4d41544c414220352e30204d41542d66696c652c207772697474656e20627920746865206765617273636f7065206675",
        "7a7a20746573747320202020202020202020202020202020202020202020202020202020202020202020202020202020",
        "202020202020202020202020202020202020202000000000000000000001494d0f00000073000000780101680097ff0e",
        "000000600000000600000008000000060000000000000005000000040000000b00000000000000010000000000000009",
        "0000002e0000000917ed9444a93f0ee01cc1e791cd88b1096387a8e113454204ce3efd874c9428854fadc32ba9fb51f4",
        "9d7f5bbad40000709c17f40f000000ab000000780101a0005fff0e000000980000000600000008000000000000000000",
        "00000500000010000000160000000b000000ffffffff080000000100000009000000d9ab4cf58665579aef0000000000",
        "000011000000ffffffffcf836f9b14cc1458add3212f05f11824bee00e3158252d5f976ba136373df0963882364065e7",
        "ab9ad9a3905f3d88f622148ea6ffc94e7398cf84bba0c1d76cfae09196f307fcddf4d9bbb29600000000d75636c10f00",
        "00003b0100007801013001cffe0e000000ffffffff060000000800000037ffd72e000000000500000000000000010000",
        "0000000000a980576e00000000cb062743c7e457c244ec0cc19c41585a6dd9c5b7d4c38bea4b04db1af0977de3dadbb6",
        "4c2294f0449e6e962fc728135d0aea58de3aa31aa0147b284bfdc5c00213863b115387f797bec5d9fd3078152d5f75f2",
        "445aa9dd9fef295991b8b42adb1ba5e11aca592c3a0a0fd2e3e159e99f895404075ce8dbd87d9a7800e77ed956cd656c",
        "620ab1864c0746fe92d02b64284457273216ea3e6298812c8338b54d1ac8e64d854de7de984abd6417ff7a1a8fa66533",
        "0675ceb89273b83dec3b676b62976318533748ef1c1fbcc5ef082a187030f4214edc9b95bb5199aeb350aa5213bcfccd",
        "9bfc80adbcc10bb66d1d12d39a86c14487adce7e6fe924394800000000f00f841d",
    ]
    .concat();
    let found: Vec<u8> = (0..found.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&found[i..i + 2], 16).unwrap())
        .collect();
    rejection(run_mat, &found);
}

/// The bytes of a hex dump split into lines (an input a fuzzer found).
fn unhex(lines: &[&str]) -> Vec<u8> {
    let h = lines.concat();
    (0..h.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&h[i..i + 2], 16).unwrap())
        .collect()
}

/// mat: matfile multiplies a numeric matrix's dimensions as i32 (12 AFL++
/// crashes in 60 s, `attempt to multiply with overflow`; a release build
/// wraps). And dimensions [-1, -1] over one element, which matfile reads as
/// [2^64 - 1, 2^64 - 1], made the element count's product wrap to 1 in a
/// release build too: a capacity-overflow panic building the columns
/// (found reading the AFL++ crash). Negative dimensions and ones that
/// multiply beyond i32 are refused before matfile; the element count's
/// product is checked.
#[test]
fn regression_mat_dimensions_beyond_i32() {
    let found = unhex(&[
        "4d41544c414209392c31095342542e666f71632d096c70776c6a636709666e097a7963096e66616b6a64697062096169",
        "7668096b62786b7909090909090909090909090909090909090909090909090909090909090909090909090909090909",
        "0909090909090909090909090909090909090909010101010000000001004d490000000e000000f80000000600000008",
        "0000000600000000000000050000000801010018010101000000000100000003656466000000000000010007000000c0",
        "3fac3839353932393db0d591ab8c0a7a3ea1d1976d4a1a8f3f9ab08309c0f00a3b959258f02013913e915e0b810e42f3",
        "3f909475e42c6ef440907caf07cefd424092078995aecb413d979a86bdaf9cd63a9c24d00ab0b5ce3da76c2a37befc84",
        "40bd0f3675c9aa5ec0c4cdd22364dbf3c0a973407cc56400c09d504089721926c09732c6a2a301d1c093dcbfc784fc67",
        "c09048923bb83c01c0908539a1879b5fc091d0fe8a9fe637c0947c6331aaf2dcc099ecb64e0dcf48c09f41ad7d9c342b",
    ]);
    let msg = rejection(run_mat, &found);
    assert!(msg.contains("which multiply beyond 2^31 - 1"), "{msg}");
    for (dims, says) in [
        (&[-1, -1][..], "declares a negative dimension ([-1, -1])"),
        (&[-1, -1, 1], "declares a negative dimension"),
        (
            &[65536, 65537],
            "declares the dimensions [65536, 65537], which multiply beyond 2^31 - 1",
        ),
        // matfile multiplies from the first: 2^20 · 2^20 overflows before the 0
        (&[1 << 20, 1 << 20, 0], "which multiply beyond"),
    ] {
        for big in [false, true] {
            let m = mat5_matrix(
                big,
                6,
                dims,
                b"acc",
                9,
                &mat5_doubles(big, &[1.0]),
                None,
                None,
            );
            for file in [
                [mat5_header(big), m.clone()].concat(),
                [mat5_header(big), mat5_compressed(big, &m)].concat(),
            ] {
                let msg = rejection(run_mat, &file);
                assert!(msg.contains(says), "{dims:?} big {big}: {msg}");
            }
        }
    }
    // a zero first: the product is 0 whatever follows, as matfile finds
    let m = mat5_matrix(false, 6, &[0, 1 << 20, 1 << 20], b"acc", 9, &[], None, None);
    let msg = rejection(run_mat, &[mat5_header(false), m].concat());
    assert!(!msg.contains("multiply beyond"), "{msg}");
}

/// tdms: tdms-rs allocates each length it reads (object path, raw data
/// index, property name and string) before reading it: a damaged length
/// was up to 4 GiB for a 344-byte file (AFL++, 11 crashes in 60 s under a
/// 2 GiB limit), and it adds and multiplies offsets and value counts
/// unchecked (1 crash: `attempt to multiply with overflow`). The segments
/// are walked first: the file is cut before a segment whose length runs
/// past its end (where tdms-rs stopped anyway, after the allocation), and a
/// segment whose offsets overflow is refused. (Without a memory limit a
/// 4 GiB zeroed allocation succeeds lazily, so the found input passes
/// unfixed too; under `ulimit -v 2097152`, AFL++'s `-m 2048`, it aborted.)
#[test]
fn regression_tdms_lengths_beyond_the_file() {
    let scratch = tempfile::tempdir().unwrap();
    let found = unhex(&[
        "5444536d0e000000691200003c010000000000007c0000000000000003000001000000002fffffffff01000000040000",
        "006e616d6520000000090000006765617273636f7065040000002f276727ffffffff000000000a0000002f2767272f27",
        "61636327140000000a000000010000001800000000000000010000000c00000077665f696e6372656d656e740a000000",
        "000000000000e03f333333333333d33f7715f3d4eeaacf3ff0054b74e8aede3f0d8fbf16fccfe53fee0c098f54edea3f",
        "8c4111fe145eee3f8b6d2c9b7aebef3f4682b118d07cef3f46b4d1eaf618ed3fa9e3d0c2f9e5e83fb1cacf0daf26e33f",
        "fb83c139226dd83f5bd5b66d3810c23f8ca46424adb2bbbf1f62ba7e3b73d6bf210675f63a4ae2bfae1edcddb937e8bf",
        "7083fbb8c0a3ecbf8040c73ded47efbf60e4f8de34faefbf3399e0f581afeebfa38dd530647cebbf57b00a4ec993e6bf",
        "2f36e37bd243e0bf",
    ]);
    let t0 = Instant::now();
    if let Err((msg, path)) = run_tdms(&found, scratch.path()) {
        one_sentence(&msg, &path).unwrap();
    }
    assert!(t0.elapsed() < Duration::from_secs(1));
    let found = unhex(&[
        "5444536d0e000000691200003c010000000000007c0000000000000003000000010000002fffffffff01000000040000",
        "006e616d6520000000090000006765617273636f7065040000002f276727ffffffff000000000a0000002f2767272f27",
        "61636327130100000a000000010041414141414141414141414141414141414141414141414141414141414141414141",
        "414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141",
        "414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141",
        "414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141",
        "414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141414141",
        "414141414141414141414141414141414141414141414141414141414100001701000000000000010000000c00000077",
        "665f696e6372656d656e740a000000000000000000e03f333333333333d33f7715f3d4eeaacf3ff0054b74e8aede3f0d",
        "8fbf16fccfe53fee0c098f54edea3f8c4111fe145eee3f8b6d2c9b7aebef3f4682b118d07cef3f46b4d1eaf618ed3fa9",
        "e3d0c2f9e5e83fb1cacf0daf26e33ffb83c139226dd83f5bd5b66d3810c23f8ca46424adb2bbbf1f62ba7e3b73d6bf21",
        "0675f63a4ae2bfae1edcddb937e8bf7083fbb8c0a3ecbf8040c73ded47efbf60e4f8de34faefbf3399e0f581afeebfa3",
        "8dd530647cebbf57b00a4ec993e6bf2f36e37bd243e0bf",
    ]);
    let msg = rejection(run_tdms, &found);
    assert!(msg.contains("places data beyond 2^64 bytes"), "{msg}");
    // a damaged length in a second segment: the first one is read as
    // before (tdms-rs drops the segment it cannot finish)
    let one = tdms_seeds().remove(0);
    let read = |b: &[u8]| gearscope::io::parse_table(Path::new("x.tdms"), b.to_vec());
    let want = read(&one).unwrap();
    for damaged in [
        // an object path of 2^32 - 16 bytes
        [
            &b"TDSm\x0e\x00\x00\x00\x69\x12\x00\x00"[..],
            &[0xff; 16],
            &[1, 0, 0, 0],
            &[0xf0, 0xff, 0xff, 0xff],
        ]
        .concat(),
        // a string property of 2^32 - 1 bytes
        {
            let mut s = tdms_segment(
                TOC_ALL,
                &[("/'g'/'acc'".into(), Some((10, 1, 0)), vec![])],
                &[],
                Some((u64::MAX, 0)),
            );
            s.truncate(s.len() - 4); // the property count
            s.extend_from_slice(&1u32.to_le_bytes());
            tdms_string(&mut s, b"x");
            s.extend_from_slice(&32u32.to_le_bytes());
            s.extend_from_slice(&u32::MAX.to_le_bytes());
            s
        },
        // cut inside its lead-in
        b"TDSm\x0e\x00".to_vec(),
    ] {
        let file = [one.clone(), damaged.clone()].concat();
        let t0 = Instant::now();
        let got = read(&file).unwrap();
        assert!(t0.elapsed() < Duration::from_secs(1));
        assert_eq!(got.names, want.names);
        assert_eq!(got.columns, want.columns);
    }
    // offsets that overflow: a value count's bytes (2^62 doubles), two
    // channels' data together (2^63 bytes each), the raw data offset, the
    // next segment's offset
    let ch = |name: &str, ty: u32, n: u64| (name.to_string(), Some((ty, 1u32, n)), vec![]);
    for seg in [
        tdms_segment(TOC_ALL, &[ch("/'g'/'acc'", 10, u64::MAX / 4)], &[], None),
        tdms_segment(
            TOC_ALL,
            &[ch("/'g'/'a'", 5, 1 << 63), ch("/'g'/'b'", 5, 1 << 63)],
            &[],
            None,
        ),
        tdms_segment(
            TOC_ALL,
            &[ch("/'g'/'acc'", 10, 1)],
            &[],
            Some((u64::MAX, u64::MAX - 8)),
        ),
        tdms_segment(TOC_ALL, &[], &[], Some((u64::MAX - 1, 0))),
    ] {
        let msg = rejection(run_tdms, &[one.clone(), seg].concat());
        assert!(msg.contains("places data beyond 2^64 bytes"), "{msg}");
    }
}

/// parquet: the `parquet` crate sized a dictionary by its page header's
/// value count before decoding it, 3.8 GB for a 1046-byte file (AFL++, an
/// abort under a 2 GiB limit). A dictionary page is now checked against
/// its bytes before the column reader sees it.
#[test]
fn regression_parquet_dictionary_count() {
    let found = unhex(&[
        "50415231150415c00115c0014c1582828282828282828282828282828282828282828282821815001200003333333333",
        "33d33f7715f3d4eeaacf3ff0054b74e8aede3f0d8fbf16fccfe53fee0c098f54edea3f8c4111fe145eee3f8b6d2c9b7a",
        "ebef3f4682b118d07cef3f46b4d1eaf618ed3fa9e3d0c2f9e5e83fb1cacf0daf26e33ffb83c139226dd83f1500151415",
        "142c1518151015061506000004051032547698ba00001504156015604c15181500120000000000000100000002000000",
        "030000000400000005000000060000090000000a0000000b0000001500151415142c1518151015061506000004051032",
        "547698ba0000150415c00115c0014c151815001200005bd5b66d3810c23f8ca46424adb2bbbf1f62ba7e3b73d6bf2106",
        "75f63a4ae2bfae1edcddb937e8bf7083fbb8c0a3ecbf8040c73ded47efbf60e4f8de34faefbf3399e0f581afeebfa38d",
        "d530647cebbf57b00a4ec993e6bf2f36e37bd243e0bf1500151415142c1518151015061506000004051032547698ba00",
        "001504156015604c151815001200000c0000000d0000000e0000000f0000001000000011000000120000001300000014",
        "0000001500000016000000170000001500151415142c1518151015061506000004051032547618087715f3d4eeaadf3f",
        "1918088b6d2c021916000019120219180860e4f8de34faefbf1918085bd5b66d3810c23f150219160039160000191202",
        "1918040c00000019180417000000150219160000191c16e801153616000000191c169a03153616000000191c16b00515",
        "3616000000191c16e2061536160000001502193c480173150400150a25001803616363001502250018016e001630192c",
        "192c26001c150a192500101918036163631500161816960216960226e80126081c360028088b6d2c9b7aebef3f180877",
        "15f3d4eeaacf3f1111160000192c15041500150200150015101502000016fc08151616980715440026001c1502192500",
        "101918016e1500161816b20116b201269a03269e021c18040b000000180400000000160028040b000000180400000000",
        "111100192c150415001502001500151015020000169209151616dc07152e0016c8031618260816c803140000192c2600",
        "1c150a192500101918036163631500161816960216960226b00526d0031c360028085bd5b66d3810c23f180860e4f8de",
        "34faefbf1111160000192c15041500150200150015101502000016a8091516168a0815440026001c1502192500101918",
        "016e1500161816b20116b20126e20626e6051c18041700000018040c000000160028041700000018040c000000111100",
        "192c15041500150200150015101502000016be09151616ce08152e0016c803161826d00316c803140200281970617271",
        "7565742d72732076657273696f6e2036302e322e30192c2c00001c000000be01000050415231",
    ]);
    let msg = rejection(run_parquet, &found);
    assert!(msg.contains("its dictionary page declares"), "{msg}");
}

/// hdf5: hdf5-reader reads a chunked dataset's missing chunks as the fill
/// value, so a dimension damaged from 24 to 402653208 in a 4075-byte file
/// written by h5py (AFL++, `hdf5`: one 3.2 GB allocation, four reads of 2 s
/// to over 2 minutes) was a read of gigabytes of fill values. A dimension
/// beyond the dataspace's maximum is refused, and so is a dataset of more
/// than 8 GiB as numbers (the gzip limit), before the data is read.
#[test]
fn regression_hdf5_dimensions_beyond_the_maximum() {
    use std::io::Read as _;
    let mut found = Vec::new();
    flate2::read::GzDecoder::new(
        &unhex(&[
        "1f8b08000000000002ff636018052319747ab8b8f172497181391c1c0c2c0c0210092608f51f0a5ef3a3f261fa13a034",
        "2394ee80d22b9860e28c603909a8b820d47c74752141aeae20d5ffd100cc1e031608cd311a65231278b83a0680e80828",
        "1f9a4a194e30a1aa4b4c4e46498f1e14dacbc8c006318b11c687a46446468880043469c3d23733d0652019010e581682",
        "b89415987241e24ccc4c608ddc0c0a603e23dc5c0e704e49494dcb492c4965802677a028c4646626a60a5688100f2277",
        "8240065de321d8cfdf8511ec5a0850601e4d9be4005079c7088c46f4f24e0187fa15bc105a9901910890c1095e543e4c",
        "9e6934a847c1281805a360148c82210b2ae292137e9c2b985fa83a59fdb3d8b3e567aecfac9eb973c6e11959928c3102",
        "6cbb2be21825189effef6598f27fd1bfa37f79fe36fdd1ff23f9c7e9cfb23ff67f59feed33e2cf0000ecb683a6eb0f00",
        "00",
        ])[..],
    )
    .read_to_end(&mut found)
    .unwrap();
    assert_eq!(found.len(), 4075);
    let msg = rejection(run_hdf5, &found);
    assert!(
        msg.contains("has the dimensions [402653208] beyond its maximum dimensions [24]"),
        "{msg}"
    );
    // hand-written files (no maximum dimensions): the size as numbers,
    // also where the dimensions' product overflows
    for (dims, says) in [
        (vec![1u64 << 31], "(17179869184 bytes), more than a file of"),
        (
            vec![1 << 32, 1 << 32],
            "(beyond 2^64 bytes), more than a file of",
        ),
        (
            vec![u64::MAX, u64::MAX],
            "(beyond 2^64 bytes), more than a file of",
        ),
    ] {
        let file = hdf5_file(&[H5Dataset {
            name: "acc",
            dims: dims.clone(),
            float: true,
            data: vec![0; 192],
            matlab_class: None,
        }]);
        let msg = rejection(run_hdf5, &file);
        assert!(msg.contains(says), "{dims:?}: {msg}");
    }
}

/// hdf5 (AFL++'s second runs, 300 s a target): a 131-byte file (found by
/// the `tdms` target, which reads whatever the extension says) whose
/// contiguous layout has dimensions that hdf5-reader multiplies unchecked,
/// a panic in a build with overflow checks (this test's); and a 350-byte
/// file declaring 16.8 million values that no chunk holds, a 2-s read of fill
/// values (a hang at AFL++'s limit). Now the panic is one sentence, and a
/// dataset needing more than deflate's 1032 times the file's bytes is
/// refused before it is read.
#[test]
fn regression_hdf5_layout_overflow_and_unwritten_chunks() {
    let overflow = unhex(&[
        "894844460d0a1a0a016f0a016a04000076010101c6010d1dd5dd63010000002f266e2558000000dd0000400000000000",
        "1b0000000000000000000000000000010101010000000000000000000100000000010008002700647801000105010000",
        "6a0f01616c01050000010d02aa02aa00efff1c00e5760a02aa0000010000007a000000",
    ]);
    assert_eq!(overflow.len(), 131);
    let msg = rejection(run_hdf5, &overflow);
    // with overflow checks (a debug build, which has them in its
    // dependencies too) hdf5-reader panics and the panic is the error;
    // without them (release) the wrapped size leaves a file without numeric
    // datasets
    let says = if cfg!(debug_assertions) {
        "hdf5-reader failed on it (attempt to multiply with overflow; the file is damaged)"
    } else {
        "holds no numeric vector"
    };
    assert!(msg.contains(says), "{msg}");
    let unwritten = unhex(&[
        "894844460d0a1a0a00000101000808011b010f0101010101010101010101010100000000000101010101010101010101",
        "010101010101010101010101010100006000000000000000000101010101090101010101010101010101010101010100",
        "01000001000101001800000000010100060010000001e0010100056163633034880000000000000001011b0000010101",
        "880000000101000001001000000000000101000000000000000001010000000003001000010100001007010002000000",
        "000010000101000008001800010101000301200101010101010100000000000000000000000000ffffff300000010001",
        "00010a17170117015245595a43415b666f637778010101010c0101011a0101010001010101010101746f6f3035010101",
        "2d008801a000d61d511ccb1c9a1ca81cf21c0d1c531d7e00f201eb00dd81ba821382fd83010101010101010101010101",
        "01012b8306834483d9833b821b81",
    ]);
    assert_eq!(unwritten.len(), 350);
    let msg = rejection(run_hdf5, &unwritten);
    assert!(
        msg.contains("more than a file of 350 bytes holds even compressed"),
        "{msg}"
    );
}
