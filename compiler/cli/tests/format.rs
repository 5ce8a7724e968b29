//! The formatter (`stlc fmt` and the language server's formatting): idempotent, keeps
//! every comment and the meaning. Meaning: `stlc show --format json` of the task before
//! and after is the same; for files with errors, `stlc check` gives the same codes and
//! messages.

use std::path::{Path, PathBuf};
use std::process::Command;

use stlc_compiler::format::{format_source, FormatError};
use stlc_compiler::{check_source, show};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn task_files(dir: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(repo().join(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "task"))
        .collect();
    v.sort();
    v
}

fn comments(src: &str) -> Vec<String> {
    // Every `//` outside a string, to the end of its line.
    let mut out = Vec::new();
    for line in src.lines() {
        let mut in_str = false;
        let b = line.as_bytes();
        for i in 0..b.len() {
            match b[i] {
                b'"' => in_str = !in_str,
                b'/' if !in_str && b.get(i + 1) == Some(&b'/') => {
                    out.push(line[i..].trim_end().to_string());
                    break;
                }
                _ => {}
            }
        }
    }
    out
}

#[test]
fn every_task_formats_idempotently_and_means_the_same() {
    let tasks = task_files("tasks");
    assert!(tasks.len() >= 5);
    for path in tasks {
        let src = std::fs::read_to_string(&path).unwrap();
        let once = format_source(&src).unwrap();
        let twice = format_source(&once).unwrap();
        assert_eq!(once, twice, "{}: not idempotent", path.display());
        assert_eq!(
            comments(&src),
            comments(&once),
            "{}: comments",
            path.display()
        );
        let dir = path.parent();
        let before = check_source(&src, dir);
        let after = check_source(&once, dir);
        let (Some(a), Some(b)) = (before.task, after.task) else {
            panic!("{}: the paper's tasks check clean", path.display());
        };
        assert_eq!(show::json(&a), show::json(&b), "{}", path.display());
    }
}

#[test]
fn fixtures_format_without_changing_their_diagnostics() {
    let mut formatted = 0;
    for path in task_files("tests/fixtures/diagnostics") {
        let src = std::fs::read_to_string(&path).unwrap();
        let dir = path.parent();
        let once = match format_source(&src) {
            Ok(o) => o,
            Err(FormatError::Syntax(_)) => {
                // Left alone: the file has syntax errors.
                assert!(check_source(&src, dir)
                    .diagnostics
                    .iter()
                    .any(|d| d.code.as_str() <= "E0006"));
                continue;
            }
            Err(e) => panic!("{}: {e}", path.display()),
        };
        formatted += 1;
        assert_eq!(
            format_source(&once).unwrap(),
            once,
            "{}: not idempotent",
            path.display()
        );
        assert_eq!(
            comments(&src),
            comments(&once),
            "{}: comments",
            path.display()
        );
        let before = check_source(&src, dir);
        let after = check_source(&once, dir);
        let key = |o: &stlc_compiler::CheckOutput| {
            o.diagnostics
                .iter()
                .map(|d| {
                    (
                        d.code,
                        d.message.clone(),
                        d.label.clone(),
                        d.notes.clone(),
                        d.hints.clone(),
                    )
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&before), key(&after), "{}", path.display());
        if let (Some(a), Some(b)) = (&before.task, &after.task) {
            assert_eq!(show::json(a), show::json(b), "{}", path.display());
        }
    }
    assert!(formatted >= 40, "only {formatted} fixtures formatted");
}

fn stlc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_stlc"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn stlc_fmt_rewrites_checks_and_refuses_syntax_errors() {
    let dir = std::env::temp_dir().join(format!("stlc-fmt-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let messy = dir.join("messy.task");
    let src = std::fs::read_to_string(repo().join("tasks/door.task")).unwrap();
    let src = src.replace("  spec reach = ", "spec   reach=");
    std::fs::write(&messy, &src).unwrap();
    let path = messy.to_str().unwrap();

    let out = stlc(&["fmt", "--check", path]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("would be reformatted"));
    assert_eq!(
        std::fs::read_to_string(&messy).unwrap(),
        src,
        "--check changes nothing"
    );

    let out = stlc(&["fmt", path]);
    assert_eq!(out.status.code(), Some(0), "{out:?}");
    let formatted = std::fs::read_to_string(&messy).unwrap();
    assert_eq!(formatted, format_source(&src).unwrap());
    assert!(formatted.contains("\n  spec reach = eventually"));
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(leftovers.len(), 1, "no temporary file left: {leftovers:?}");
    assert_eq!(stlc(&["fmt", "--check", path]).status.code(), Some(0));

    let broken = dir.join("broken.task");
    std::fs::write(&broken, "task t { spec = }\n").unwrap();
    let out = stlc(&["fmt", broken.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("syntax error"));
    assert_eq!(
        std::fs::read_to_string(&broken).unwrap(),
        "task t { spec = }\n",
        "untouched"
    );

    assert_eq!(
        stlc(&["fmt", dir.join("missing.task").to_str().unwrap()])
            .status
            .code(),
        Some(2)
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// A small deterministic generator (xorshift), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n as u64) as usize
    }
}

/// `src` with random whitespace, line breaks and comments added between its tokens.
fn perturb(src: &str, rng: &mut Rng) -> String {
    const EXTRA: &[&str] = &[
        "",
        "",
        "",
        " ",
        "  ",
        "\t",
        "\n",
        "\n\n\n",
        "\r\n",
        " // note φ ≤ 1\n",
        "\n// own line\n",
    ];
    let (tokens, _) = stlc_grammar::lexer::lex(src);
    let mut out = String::new();
    let mut prev = 0;
    for (s, _, e) in tokens {
        out.push_str(&src[prev..s]);
        out.push_str(EXTRA[rng.below(EXTRA.len())]);
        out.push_str(&src[s..e]);
        prev = e;
    }
    out.push_str(&src[prev..]);
    out
}

#[test]
fn whitespace_and_comment_noise_formats_to_the_same_meaning() {
    let mut rng = Rng(0x0ddb_a11c_0ffe_e123);
    for path in task_files("tasks") {
        let src = std::fs::read_to_string(&path).unwrap();
        let dir = path.parent();
        // The meaning, without the specs' source text (which holds the added noise).
        let meaning = |t: &stlc_compiler::hir::Task| {
            let mut j = show::json(t);
            for spec in j["specs"].as_array_mut().unwrap() {
                spec.as_object_mut().unwrap().remove("source");
            }
            j
        };
        let want = meaning(&check_source(&src, dir).task.unwrap());
        for _ in 0..150 {
            let noisy = perturb(&src, &mut rng);
            let once = format_source(&noisy)
                .unwrap_or_else(|e| panic!("{}: {e}\n{noisy}", path.display()));
            assert_eq!(
                format_source(&once).unwrap(),
                once,
                "not idempotent:\n{noisy}"
            );
            assert_eq!(comments(&noisy), comments(&once), "comments:\n{noisy}");
            let task = check_source(&once, dir).task.expect("still checks");
            assert_eq!(meaning(&task), want, "{}", path.display());
            assert!(!once.contains(" \n") && once.ends_with('\n') && !once.ends_with("\n\n"));
        }
    }
}
