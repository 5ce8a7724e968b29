//! The stlc compiler front end: checking `.task` files and ad-hoc formulas, with
//! diagnostics for every mistake. One front end serves the CLI (`stlc-cli`), the
//! language server (`stlc-lsp`) and the Python module, each a crate of its own over
//! this library (docs/architecture.md).

pub mod bindings;
pub mod builtins;
pub mod check;
pub mod cli_args;
pub mod codes;
pub mod config;
pub mod diagnostic;
pub mod envs;
pub mod explain;
pub mod format;
pub mod formula;
pub mod hir;
pub mod ir;
pub mod overrides;
pub mod render;
pub mod severity;
pub mod show;
pub mod source;
pub mod suggest;
pub mod syntax_errors;
pub mod types;

use std::path::Path;

pub use check::{check_file_source, check_source, check_source_with, CheckOutput};
pub use codes::Code;
pub use diagnostic::{Diagnostic, Label, Severity};
pub use formula::{compile_formula, AdHocFormula};
pub use overrides::Overrides;
pub use source::SourceFile;

/// Largest source the front end can represent: spans are `u32`.
pub const MAX_SOURCE_BYTES: usize = u32::MAX as usize;

/// Largest task file read from disk or stdin. Far beyond any hand-written or generated
/// task (the 10 000-line benchmark file is 0.5 MB), and small enough that `stlc check
/// /dev/zero` or a stray multi-gigabyte file is refused after reading at most this much,
/// instead of exhausting memory.
pub const MAX_TASK_FILE_BYTES: usize = 256 << 20;

/// Why a task file could not be read (exit code 2 territory, not a diagnostic).
#[derive(Debug)]
pub enum LoadError {
    Io(std::path::PathBuf, std::io::Error),
    NotUtf8(std::path::PathBuf),
    TooLarge(std::path::PathBuf),
}

impl std::fmt::Display for LoadError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LoadError::Io(p, e) => write!(f, "cannot read `{}`: {e}", p.display()),
            LoadError::NotUtf8(p) => write!(f, "cannot read `{}`: not UTF-8 text", p.display()),
            LoadError::TooLarge(p) => write!(
                f,
                "cannot read `{}`: larger than {} MiB, the limit for a task file",
                p.display(),
                MAX_TASK_FILE_BYTES >> 20
            ),
        }
    }
}

impl std::error::Error for LoadError {}

/// Reads at most `limit` bytes of `reader`; `None` when there is more. Never allocates
/// more than the limit, whatever the source (a pipe, `/dev/zero`, a huge file).
pub fn read_bounded(reader: impl std::io::Read, limit: usize) -> std::io::Result<Option<Vec<u8>>> {
    let mut bytes = Vec::new();
    std::io::Read::read_to_end(&mut reader.take(limit as u64 + 1), &mut bytes)?;
    Ok((bytes.len() <= limit).then_some(bytes))
}

/// Reads task text from any reader (a file, stdin), as [`load`] does.
pub fn read_task_text(
    reader: impl std::io::Read,
    name: &std::path::Path,
) -> Result<String, LoadError> {
    let bytes = read_bounded(reader, MAX_TASK_FILE_BYTES)
        .map_err(|e| LoadError::Io(name.to_path_buf(), e))?
        .ok_or_else(|| LoadError::TooLarge(name.to_path_buf()))?;
    String::from_utf8(bytes).map_err(|_| LoadError::NotUtf8(name.to_path_buf()))
}

/// Reads a task file.
pub fn load(path: &Path) -> Result<SourceFile, LoadError> {
    let io = |e| LoadError::Io(path.to_path_buf(), e);
    let file = std::fs::File::open(path).map_err(io)?;
    let meta = file.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory",
        )));
    }
    if meta.is_file() && meta.len() > MAX_TASK_FILE_BYTES as u64 {
        return Err(LoadError::TooLarge(path.to_path_buf()));
    }
    let text = read_task_text(file, path)?;
    Ok(SourceFile::new(path.display().to_string(), text))
}

/// Reads and checks a task file; relative paths inside resolve against its folder.
pub fn check_path(path: &Path) -> Result<(SourceFile, CheckOutput), LoadError> {
    check_path_with(path, &Overrides::default())
}

/// [`check_path`] with `block.key=value` overrides (see [`overrides`]).
pub fn check_path_with(
    path: &Path,
    overrides: &Overrides,
) -> Result<(SourceFile, CheckOutput), LoadError> {
    let file = load(path)?;
    let out = check_file_source(&file.text, path, overrides);
    Ok((file, out))
}

/// The folder relative paths in a task file resolve against (`.` for a bare file name).
pub fn task_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}
