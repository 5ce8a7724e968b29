//! `stlc run` and `stlc demos`: check the task, then hand over to the Python learning
//! module, `python -m stlc.learn run|demos ARGS...`, with the arguments exactly as given.
//!
//! The interpreter is `$STLC_PYTHON` when set, else `python3` / `python` next to the
//! running `stlc` (it is installed into `.venv/bin`), else `python3` on `PATH`. Before
//! handing over, a short probe makes sure it can import `stlc` and has `stlc.learn`, so
//! a missing or wrong environment gets a clear message instead of a traceback. On Unix
//! the interpreter replaces this process (exec), so Ctrl-C and `kill` reach Python
//! directly and its exit code is the command's.

use std::ffi::{OsStr, OsString};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::console::errln;

pub const EXIT_USAGE: u8 = 2;

/// How to install what is missing.
const FIX: &str = "`pip install './python[learn]'` (from a checkout) installs the stlc \
                   Python package with its learning extra and this command into the \
                   active virtualenv; `make quickstart` does it into .venv (run \
                   .venv/bin/stlc); or set STLC_PYTHON to a Python that has the stlc module";

/// Run by the interpreter before handing over: exit 3 when `stlc` cannot be imported,
/// 4 when it has no `stlc.learn` entry point, with the reason on stderr.
const PROBE: &str = r#"
import sys
try:
    import stlc
except BaseException as e:
    sys.stderr.write(f"{type(e).__name__}: {e}")
    sys.exit(3)
import importlib.util
try:
    found = importlib.util.find_spec("stlc.learn.__main__") is not None
except BaseException as e:
    sys.stderr.write(f"{type(e).__name__}: {e}")
    sys.exit(4)
if not found:
    sys.stderr.write("stlc at " + str(getattr(stlc, "__file__", "?")) + " has no stlc.learn module")
    sys.exit(4)
"#;

/// An interpreter to try, and how it was found (for messages).
struct Python {
    program: OsString,
    how: String,
}

/// The interpreter, or a message naming everything tried.
fn find_python() -> Result<Python, String> {
    if let Some(p) = std::env::var_os("STLC_PYTHON").filter(|p| !p.is_empty()) {
        let how = format!("`{}` (from STLC_PYTHON)", Path::new(&p).display());
        return Ok(Python { program: p, how });
    }
    let mut tried = vec!["STLC_PYTHON (not set)".to_string()];
    if let Some(dir) = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf))
    {
        for name in ["python3", "python"] {
            let p = dir.join(name);
            if is_executable(&p) {
                let how = format!("`{}` (next to stlc)", p.display());
                return Ok(Python {
                    program: p.into_os_string(),
                    how,
                });
            }
            tried.push(format!("{} (not found)", p.display()));
        }
    }
    match search_path("python3") {
        Some(p) => {
            let how = format!("`{}` (python3 on PATH)", p.display());
            Ok(Python {
                program: p.into_os_string(),
                how,
            })
        }
        None => {
            tried.push("python3 on PATH (not found)".into());
            Err(format!(
                "no Python interpreter found to run the learning module\n  tried: {}",
                tried.join(", ")
            ))
        }
    }
}

fn is_executable(p: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        std::fs::metadata(p).is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o111 != 0)
    }
    #[cfg(not(unix))]
    {
        p.is_file() || p.with_extension("exe").is_file()
    }
}

fn search_path(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path)
        .map(|dir| dir.join(name))
        .find(|p| is_executable(p))
}

/// Checks that `py` runs and can import `stlc` and `stlc.learn`.
fn probe(py: &Python) -> Result<(), String> {
    let out = Command::new(&py.program)
        .args(["-c", PROBE])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .output()
        .map_err(|e| format!("cannot run the Python interpreter {}: {e}", py.how))?;
    let why = String::from_utf8_lossy(&out.stderr).trim().to_string();
    let last = why.lines().last().unwrap_or("").to_string();
    match out.status.code() {
        Some(0) => Ok(()),
        Some(3) => Err(format!("{} cannot import the stlc module: {last}", py.how)),
        Some(4) => Err(format!(
            "the stlc module of {} has no learning module (stlc.learn): {last}",
            py.how
        )),
        _ => Err(format!(
            "the Python interpreter {} failed ({}){}",
            py.how,
            out.status,
            if last.is_empty() {
                String::new()
            } else {
                format!(": {last}")
            }
        )),
    }
}

/// Hands over to `python -m stlc.learn <command> <args>`; returns only on failure (on
/// Unix) or with the interpreter's exit code (elsewhere).
pub fn hand_over(command: &str, args: &[OsString]) -> u8 {
    let py = match find_python().and_then(|py| probe(&py).map(|()| py)) {
        Ok(py) => py,
        Err(e) => {
            errln!("error: {e}\n  = help: {FIX}");
            return EXIT_USAGE;
        }
    };
    let mut cmd = Command::new(&py.program);
    cmd.args([
        OsStr::new("-m"),
        OsStr::new("stlc.learn"),
        OsStr::new(command),
    ])
    .args(args);
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        let e = cmd.exec();
        errln!(
            "error: cannot run the Python interpreter {}: {e}\n  = help: {FIX}",
            py.how
        );
        EXIT_USAGE
    }
    #[cfg(not(unix))]
    {
        match cmd.status() {
            Ok(s) => s.code().map_or(1, |c| u8::try_from(c).unwrap_or(1)),
            Err(e) => {
                errln!(
                    "error: cannot run the Python interpreter {}: {e}\n  = help: {FIX}",
                    py.how
                );
                EXIT_USAGE
            }
        }
    }
}

/// The arguments after the subcommand, exactly as given.
pub fn original_args(command: &str) -> Vec<OsString> {
    let args: Vec<OsString> = std::env::args_os().skip(1).collect();
    match args.iter().position(|a| a == command) {
        Some(i) => args[i + 1..].to_vec(),
        None => Vec::new(),
    }
}

/// Every `--set X` / `--set=X` among the arguments (up to a `--`), wherever it stands:
/// flags unknown to stlc may come before it.
pub fn set_values(args: &[OsString]) -> Vec<String> {
    let mut out = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let a = a.to_string_lossy();
        if a == "--" {
            break;
        }
        if a == "--set" {
            if let Some(v) = it.next() {
                out.push(v.to_string_lossy().into_owned());
            }
        } else if let Some(v) = a.strip_prefix("--set=") {
            out.push(v.to_string());
        }
    }
    out
}
