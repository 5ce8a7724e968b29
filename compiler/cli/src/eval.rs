//! `stlc eval`: robustness of a task's specs, or of an ad-hoc formula, on a trace file.

use std::path::Path;

use serde_json::json;
use stlc_compiler::explain::{self, TimeBase};
use stlc_compiler::{check_path, compile_formula, ir, render, show, types::Ty, SourceFile};

use crate::console::{err, errln, out, outln};
use stlc_cli::tracefile;
use stlc_runtime::{evaluate, normalize, Clock, Trace};

const EXIT_ERRORS: u8 = 1;
const EXIT_USAGE: u8 = 2;

use show::num_json as num;

/// Why `stlc eval` stopped: its exit code, a one-line message and, for a formula or task
/// that does not check, the diagnostics. With `--format json` it is printed as JSON on
/// stdout (`{"error": ..., "diagnostics": [...]}`), otherwise as text on stderr.
struct Failure {
    code: u8,
    message: String,
    diagnostics: Option<Box<(SourceFile, Vec<stlc_compiler::Diagnostic>)>>,
}

impl Failure {
    /// A failure with a message only: `EXIT_USAGE` (bad arguments, unreadable files) or
    /// `EXIT_ERRORS` (a trace or formula that is wrong).
    fn new(code: u8, message: impl Into<String>) -> Failure {
        Failure {
            code,
            message: message.into(),
            diagnostics: None,
        }
    }

    fn report(self, as_json: bool) -> u8 {
        if as_json {
            let diagnostics: Vec<_> = self
                .diagnostics
                .iter()
                .flat_map(|b| b.1.iter().map(|d| render::diagnostic_json(&b.0, d)))
                .collect();
            outln!(
                "{}",
                json!({ "error": self.message, "diagnostics": diagnostics })
            );
        } else {
            if let Some(b) = &self.diagnostics {
                err!("{}", render::render_plain(&b.0, &b.1));
            }
            errln!("error: {}", self.message);
        }
        self.code
    }
}

/// What `stlc eval` was asked to do.
pub struct Request<'a> {
    pub task: Option<&'a Path>,
    pub formula: Option<&'a str>,
    pub trace: &'a Path,
    /// The whole robustness signal, not only the value at t = 0.
    pub all: bool,
    /// Seconds per sample, for durations in an ad-hoc formula.
    pub dt: Option<f64>,
    /// The critical predicate and sample of each spec.
    pub explain: bool,
    pub as_json: bool,
}

pub fn run(r: &Request<'_>) -> u8 {
    match evaluate_trace(r) {
        Ok(()) => 0,
        Err(f) => f.report(r.as_json),
    }
}

fn evaluate_trace(r: &Request<'_>) -> Result<(), Failure> {
    let &Request {
        task,
        formula,
        trace: trace_path,
        all,
        dt,
        explain,
        as_json,
    } = r;
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Failure::new(
                EXIT_USAGE,
                format!("--dt must be a positive number of seconds, found {dt}"),
            ));
        }
    }
    let data = match tracefile::read(trace_path) {
        Ok(d) => d,
        Err(e @ tracefile::TraceFileError::Io(..)) => {
            return Err(Failure::new(EXIT_USAGE, e.to_string()))
        }
        Err(e) => return Err(Failure::new(EXIT_ERRORS, e.to_string())),
    };
    let (program, specs) = match (task, formula) {
        (_, Some(f)) => {
            data.check_vectors()
                .map_err(|m| Failure::new(EXIT_ERRORS, format!("{}: {m}", trace_path.display())))?;
            let signals = data.signals();
            match compile_formula(f, &signals, dt) {
                Ok(adhoc) => (ir::lower_formula(&adhoc, true), None),
                Err(diags) => {
                    return Err(Failure {
                        code: EXIT_ERRORS,
                        message: "the formula does not check".into(),
                        diagnostics: Some(Box::new((SourceFile::new("<formula>", f), diags))),
                    })
                }
            }
        }
        (Some(path), None) => {
            let (file, out) =
                check_path(path).map_err(|e| Failure::new(EXIT_USAGE, e.to_string()))?;
            let Some(task) = out.task else {
                return Err(Failure {
                    code: EXIT_ERRORS,
                    message: format!("{}: does not check", file.name),
                    diagnostics: Some(Box::new((file, out.diagnostics))),
                });
            };
            (ir::lower_task(&task, true), Some(task))
        }
        (None, None) => return Err(Failure::new(EXIT_USAGE, "give a task file or --formula")),
    };
    if let Some(task) = &specs {
        // Only the signals the specs read must be in the trace, each with its declared
        // shape (a wider vector is an error, never truncated).
        let declared: Vec<(String, Ty)> = task
            .signals
            .iter()
            .filter(|s| program.inputs.iter().any(|i| i.signal == s.name))
            .map(|s| (s.name.clone(), s.ty))
            .collect();
        data.check_shapes(&declared)
            .map_err(|m| Failure::new(EXIT_ERRORS, format!("{}: {m}", trace_path.display())))?;
    }
    let len = data.columns.first().map_or(0, |c| c.values.len());
    let trace = if program.inputs.is_empty() {
        Ok(Trace::empty_columns(len))
    } else {
        Trace::from_lookup(&program, |name| data.column(name))
    };
    let trace = match trace {
        Ok(t) if t.is_empty() => {
            return Err(Failure::new(
                EXIT_ERRORS,
                format!("`{}` has no samples", trace_path.display()),
            ))
        }
        Ok(t) => t,
        Err(e) => {
            return Err(Failure::new(
                EXIT_ERRORS,
                format!("{}: {e}", trace_path.display()),
            ))
        }
    };
    let signals = evaluate(&program, &trace);
    // Sample k is at k·dt: --dt, else the environment's sample period.
    let period = dt.or_else(|| specs.as_ref().and_then(|t| t.env.schema.sample_period));
    let explanations = if explain {
        let clock = Clock::Samples(trace.len());
        let (found, nodes) = stlc_runtime::explain(&program, &trace, &clock)
            .map_err(|e| Failure::new(EXIT_ERRORS, format!("{}: {e}", trace_path.display())))?;
        let base = TimeBase::Period(period);
        Some(
            found
                .iter()
                .map(|e| {
                    (
                        explain::json(&program, &nodes, e, base),
                        explain::text(&program, &nodes, e, base),
                    )
                })
                .collect::<Vec<_>>(),
        )
    } else {
        None
    };
    let explanation = |k: usize| explanations.as_ref().map(|x| &x[k]);
    match specs {
        None => {
            let s = &signals[0];
            if as_json {
                let mut doc =
                    json!({ "formula": formula, "samples": s.len(), "robustness": num(s[0]) });
                if all {
                    doc["signal"] = s.iter().map(|v| num(*v)).collect();
                }
                if let Some((j, _)) = explanation(0) {
                    doc["explanation"] = j.clone();
                }
                outln!("{doc}");
            } else {
                if all {
                    for (t, v) in s.iter().enumerate() {
                        outln!("{t}\t{}", show::num(*v));
                    }
                } else {
                    outln!("{}", show::num(s[0]));
                }
                if let Some((_, text)) = explanation(0) {
                    out!("{text}");
                }
            }
        }
        Some(task) => {
            let rows: Vec<(String, f64, f64, &Vec<f64>)> = task
                .specs
                .iter()
                .zip(&signals)
                .map(|(spec, s)| {
                    let raw = s[0];
                    (
                        spec.name.clone(),
                        raw,
                        normalize(raw, spec.scale, task.learn.delta, task.learn.normalize),
                        s,
                    )
                })
                .collect();
            if as_json {
                let specs: Vec<_> = rows
                    .iter()
                    .enumerate()
                    .map(|(k, (name, raw, norm, s))| {
                        let mut o = json!({ "spec": name, "robustness": num(*raw), "normalized": num(*norm) });
                        if all {
                            o["signal"] = s.iter().map(|v| num(*v)).collect();
                        }
                        if let Some((j, _)) = explanation(k) {
                            o["explanation"] = j.clone();
                        }
                        o
                    })
                    .collect();
                outln!(
                    "{}",
                    json!({ "task": task.name, "samples": trace.len(), "specs": specs })
                );
            } else {
                let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(4).max(4);
                outln!(
                    "{:width$}  {:>14}  {:>14}",
                    "spec",
                    "robustness",
                    format!("normalised ±{}", task.learn.delta)
                );
                for (name, raw, norm, s) in &rows {
                    outln!("{name:width$}  {:>14}  {:>14.6}", show::num(*raw), norm);
                    if all {
                        for (t, v) in s.iter().enumerate() {
                            outln!("  {t}\t{}", show::num(*v));
                        }
                    }
                }
                if let Some(x) = &explanations {
                    outln!();
                    for (_, text) in x {
                        out!("{text}");
                    }
                }
            }
        }
    }
    Ok(())
}
