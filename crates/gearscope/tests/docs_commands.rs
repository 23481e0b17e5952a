//! The runnable examples of the documentation still run: every fenced block
//! whose info string is `sh runnable` in README.md and docs/*.md is run with
//! `sh -e` in a fresh temporary directory, a leading `gearscope` word of a
//! line replaced by the binary under test (`CARGO_BIN_EXE_gearscope`).
//!
//! Mark only quick, self-contained blocks (no input files of the reader's, a
//! few seconds each): the test fails when a block exits with an error or
//! takes longer than [`LIMIT`].

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// Longest a block may take. The blocks marked take a few seconds; the
/// margin is for a loaded CI machine.
const LIMIT: Duration = Duration::from_secs(60);

/// One runnable block: where it is and its lines.
struct Block {
    file: PathBuf,
    line: usize,
    text: String,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The `sh runnable` blocks of one Markdown file.
fn blocks_of(file: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    let mut out = Vec::new();
    let mut current: Option<Block> = None;
    for (i, line) in text.lines().enumerate() {
        let fence = line.trim_start();
        match current.as_mut() {
            None => {
                if let Some(info) = fence.strip_prefix("```") {
                    let words: Vec<&str> = info.split_whitespace().collect();
                    if words.first() == Some(&"sh") && words.contains(&"runnable") {
                        current = Some(Block {
                            file: file.to_path_buf(),
                            line: i + 1,
                            text: String::new(),
                        });
                    }
                }
            }
            Some(b) => {
                if fence.starts_with("```") {
                    out.push(current.take().unwrap());
                } else {
                    b.text.push_str(line);
                    b.text.push('\n');
                }
            }
        }
    }
    assert!(
        current.is_none(),
        "{}: an unclosed runnable block",
        file.display()
    );
    out
}

/// The block with each leading `gearscope` word replaced by `bin`.
fn substitute(text: &str, bin: &str) -> String {
    text.lines()
        .map(|l| {
            let indent = &l[..l.len() - l.trim_start().len()];
            match l.trim_start().strip_prefix("gearscope ") {
                Some(rest) => format!("{indent}'{bin}' {rest}\n"),
                None => format!("{l}\n"),
            }
        })
        .collect()
}

fn all_blocks() -> Vec<Block> {
    let root = root();
    let mut files = vec![root.join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .expect("docs/")
        .map(|e| e.expect("a docs entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    files.extend(docs);
    files.iter().flat_map(|f| blocks_of(f)).collect()
}

#[test]
fn the_parser_finds_only_runnable_sh_blocks() {
    let dir = tempfile::tempdir().unwrap();
    let md = dir.path().join("x.md");
    std::fs::write(
        &md,
        "text\n```sh\nnot this\n```\n```sh runnable\ngearscope simulate --out a.csv\n  gearscope detect a.csv\necho gearscope\n```\n```python runnable\nno\n```\n",
    )
    .unwrap();
    let b = blocks_of(&md);
    assert_eq!(b.len(), 1);
    assert_eq!(b[0].line, 5);
    assert_eq!(
        substitute(&b[0].text, "/bin/g"),
        "'/bin/g' simulate --out a.csv\n  '/bin/g' detect a.csv\necho gearscope\n"
    );
}

#[test]
fn runnable_documentation_blocks_run() {
    let bin = env!("CARGO_BIN_EXE_gearscope");
    let blocks = all_blocks();
    assert!(
        !blocks.is_empty(),
        "no `sh runnable` block in README.md or docs/*.md"
    );
    for b in &blocks {
        let dir = tempfile::tempdir().unwrap();
        let script = substitute(&b.text, bin);
        let start = Instant::now();
        let out = Command::new("sh")
            .arg("-e")
            .arg("-c")
            .arg(&script)
            .current_dir(dir.path())
            .output()
            .expect("running sh");
        let took = start.elapsed();
        let at = format!("{}:{}", b.file.display(), b.line);
        assert!(
            out.status.success(),
            "the block at {at} failed ({}):\n{}\nstdout:\n{}\nstderr:\n{}",
            out.status,
            b.text,
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(
            took < LIMIT,
            "the block at {at} took {took:?}, more than {LIMIT:?}: mark only quick blocks runnable"
        );
        eprintln!("{at}: ok in {:.1} s", took.as_secs_f64());
    }
}
