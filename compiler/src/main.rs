//! The `stlc` command line.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use codespan_reporting::term::termcolor::{ColorChoice, StandardStream};
use serde_json::json;

use stlc_compiler::{check_path, codes::Code, envs, render, show, Severity};

mod eval;

#[derive(Parser)]
#[command(
    name = "stlc",
    version,
    about = "Compiler and runtime for STL task files"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
enum Format {
    Human,
    Json,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
enum Emit {
    /// The optimised program, one node per line.
    Ir,
}

#[derive(Copy, Clone, PartialEq, Eq, ValueEnum)]
enum Color {
    Auto,
    Always,
    Never,
}

#[derive(Subcommand)]
enum Command {
    /// Check task files and report every mistake.
    Check {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
        #[arg(long, value_enum, default_value_t = Color::Auto)]
        color: Color,
        /// Also print the optimised IR of each task that checks.
        #[arg(long, value_enum)]
        emit: Option<Emit>,
    },
    /// Evaluate robustness on a trace (CSV with a header row, or .npz): each spec of a
    /// task, or an ad-hoc formula with --formula.
    Eval {
        /// The task whose specs to evaluate (omit with --formula).
        task: Option<PathBuf>,
        /// An ad-hoc formula over the trace's signals, e.g. 'always[0,10](x > 0.1)'.
        #[arg(long, conflicts_with = "task")]
        formula: Option<String>,
        #[arg(long)]
        trace: PathBuf,
        /// Print the whole robustness signal, not only the value at t = 0.
        #[arg(long)]
        all: bool,
        /// Seconds per sample, for durations in an ad-hoc formula.
        #[arg(long)]
        dt: Option<f64>,
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
    /// Print what a task means: env schema, signals, specs in samples, resolved settings.
    Show {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = Format::Human)]
        format: Format,
    },
    /// Explain a diagnostic code (`stlc explain E0023`), list all codes, or list the
    /// built-in environments (`stlc explain envs`).
    Explain { code: Option<String> },
    /// Run the language server on stdin/stdout (for editors).
    Lsp {
        /// Accepted for editor clients that pass it; stdio is the only transport.
        #[arg(long)]
        stdio: bool,
    },
    /// Format task files in place (`-` formats stdin to stdout).
    Fmt {
        #[arg(required = true)]
        files: Vec<PathBuf>,
        /// Change nothing; exit 1 if a file would be reformatted.
        #[arg(long)]
        check: bool,
    },
}

const EXIT_CLEAN: u8 = 0;
const EXIT_ERRORS: u8 = 1;
const EXIT_USAGE: u8 = 2;

fn main() -> ExitCode {
    let cli = Cli::parse();
    ExitCode::from(match cli.command {
        Command::Check {
            files,
            format,
            color,
            emit,
        } => check(&files, format, color, emit),
        Command::Eval {
            task,
            formula,
            trace,
            all,
            dt,
            format,
        } => eval::run(
            task.as_deref(),
            formula.as_deref(),
            &trace,
            all,
            dt,
            format == Format::Json,
        ),
        Command::Show { file, format } => show_task(&file, format),
        Command::Explain { code } => explain(code.as_deref()),
        Command::Lsp { stdio: _ } => stlc_compiler::lsp::run_stdio(),
        Command::Fmt { files, check } => fmt(&files, check),
    })
}

fn color_choice(color: Color) -> ColorChoice {
    match color {
        Color::Always => ColorChoice::Always,
        Color::Never => ColorChoice::Never,
        Color::Auto => {
            if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
                ColorChoice::Auto
            } else {
                ColorChoice::Never
            }
        }
    }
}

fn check(files: &[PathBuf], format: Format, color: Color, emit: Option<Emit>) -> u8 {
    let mut stderr = StandardStream::stderr(color_choice(color));
    let mut all = Vec::new();
    let (mut errors, mut warnings, mut io_failed) = (0usize, 0usize, false);
    for path in files {
        let (file, out) = match check_path(path) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("error: {e}");
                io_failed = true;
                continue;
            }
        };
        let e = out
            .diagnostics
            .iter()
            .filter(|d| d.severity == Severity::Error)
            .count();
        let w = out.diagnostics.len() - e;
        errors += e;
        warnings += w;
        match format {
            Format::Human => {
                render::render_to(&mut stderr, &file, &out.diagnostics);
                if e == 0 {
                    let extra = if w > 0 {
                        format!(" ({w} warning{})", plural(w))
                    } else {
                        String::new()
                    };
                    println!("{}: ok{extra}", file.name);
                    if let (Some(Emit::Ir), Some(task)) = (emit, &out.task) {
                        print!("{}", stlc_compiler::ir::lower_task(task, true));
                    }
                } else {
                    eprintln!(
                        "{}: {e} error{}{}",
                        file.name,
                        plural(e),
                        if w > 0 {
                            format!(", {w} warning{}", plural(w))
                        } else {
                            String::new()
                        }
                    );
                }
            }
            Format::Json => all.extend(
                out.diagnostics
                    .iter()
                    .map(|d| render::diagnostic_json(&file, d)),
            ),
        }
    }
    if format == Format::Json {
        let doc = json!({ "diagnostics": all, "errors": errors, "warnings": warnings });
        println!("{}", serde_json::to_string_pretty(&doc).unwrap_or_default());
    }
    if io_failed {
        EXIT_USAGE
    } else if errors > 0 {
        EXIT_ERRORS
    } else {
        EXIT_CLEAN
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

fn show_task(path: &Path, format: Format) -> u8 {
    let (file, out) = match check_path(path) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_USAGE;
        }
    };
    let mut stderr = StandardStream::stderr(color_choice(Color::Auto));
    render::render_to(&mut stderr, &file, &out.diagnostics);
    let Some(task) = out.task else {
        eprintln!("{}: does not check; fix the errors above", file.name);
        return EXIT_ERRORS;
    };
    match format {
        Format::Human => print!("{}", show::text(&task)),
        Format::Json => println!(
            "{}",
            serde_json::to_string_pretty(&show::json(&task)).unwrap_or_default()
        ),
    }
    EXIT_CLEAN
}

fn explain(code: Option<&str>) -> u8 {
    match code {
        None => {
            for c in Code::ALL {
                println!("{c}  {}", c.title());
            }
            EXIT_CLEAN
        }
        Some("envs") => {
            for f in envs::families() {
                println!("{}: {}", f.kind, f.doc);
                for id in f.ids {
                    println!("  \"{id}\"");
                }
                for o in f.options {
                    println!(
                        "    option {} = {} (default {}): {}",
                        o.name,
                        o.kind.describe(),
                        o.default,
                        o.doc
                    );
                }
            }
            EXIT_CLEAN
        }
        Some(s) => match Code::parse(s) {
            Some(c) => {
                println!("{c}: {}\n\n{}", c.title(), c.explanation());
                EXIT_CLEAN
            }
            None => {
                eprintln!("error: no diagnostic code `{s}`; `stlc explain` lists them");
                EXIT_USAGE
            }
        },
    }
}

/// `stlc fmt`: 0 when every file is (or already was) formatted, 1 when a file has
/// syntax errors or (with `--check`) would change, 2 when a file cannot be read or
/// written.
fn fmt(files: &[PathBuf], check: bool) -> u8 {
    use stlc_compiler::format::format_source;
    let mut code = EXIT_CLEAN;
    let mut worst = |c: u8| code = code.max(c);
    for path in files {
        if path.as_os_str() == "-" {
            let mut src = String::new();
            if let Err(e) = std::io::Read::read_to_string(&mut std::io::stdin(), &mut src) {
                eprintln!("error: cannot read stdin: {e}");
                worst(EXIT_USAGE);
                continue;
            }
            match format_source(&src) {
                Ok(out) => {
                    if check && out != src {
                        eprintln!("<stdin>: would be reformatted");
                        worst(EXIT_ERRORS);
                    } else if !check {
                        print!("{out}");
                    }
                }
                Err(e) => {
                    if !check {
                        print!("{src}");
                    }
                    eprintln!("<stdin>: {e}");
                    worst(EXIT_ERRORS);
                }
            }
            continue;
        }
        let file = match stlc_compiler::load(path) {
            Ok(f) => f,
            Err(e) => {
                eprintln!("error: {e}");
                worst(EXIT_USAGE);
                continue;
            }
        };
        let out = match format_source(&file.text) {
            Ok(out) => out,
            Err(e) => {
                eprintln!("{}: {e}", file.name);
                worst(EXIT_ERRORS);
                continue;
            }
        };
        if out == file.text {
            continue;
        }
        if check {
            eprintln!("{}: would be reformatted", file.name);
            worst(EXIT_ERRORS);
            continue;
        }
        match write_atomically(path, &out) {
            Ok(()) => println!("{}: formatted", file.name),
            Err(e) => {
                eprintln!("error: cannot write `{}`: {e}", file.name);
                worst(EXIT_USAGE);
            }
        }
    }
    code
}

/// Writes `text` to a temporary file next to `path`, then renames it over `path`, so a
/// crash leaves the old or the new file, never half of one. Keeps the permissions.
fn write_atomically(path: &Path, text: &str) -> std::io::Result<()> {
    use std::io::Write;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.stlc-fmt.{}.tmp", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        if let Ok(meta) = std::fs::metadata(path) {
            std::fs::set_permissions(&tmp, meta.permissions())?;
        }
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
