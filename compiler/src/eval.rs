//! `stlc eval`: robustness of a task's specs, or of an ad-hoc formula, on a trace file.

use std::path::Path;

use serde_json::json;
use stlc_compiler::{check_path, compile_formula, ir, render, show, tracefile, SourceFile};
use stlc_runtime::{evaluate, normalize, Trace};

const EXIT_ERRORS: u8 = 1;
const EXIT_USAGE: u8 = 2;

/// JSON has no infinities: they are written as the strings "inf" / "-inf".
fn num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        json!(v)
    } else if v.is_nan() {
        json!("nan")
    } else if v > 0.0 {
        json!("inf")
    } else {
        json!("-inf")
    }
}

pub fn run(
    task: Option<&Path>,
    formula: Option<&str>,
    trace_path: &Path,
    all: bool,
    dt: Option<f64>,
    as_json: bool,
) -> u8 {
    let data = match tracefile::read(trace_path) {
        Ok(d) => d,
        Err(e @ tracefile::TraceFileError::Io(..)) => {
            eprintln!("error: {e}");
            return EXIT_USAGE;
        }
        Err(e) => {
            eprintln!("error: {e}");
            return EXIT_ERRORS;
        }
    };
    if let Some(dt) = dt {
        if !(dt.is_finite() && dt > 0.0) {
            eprintln!("error: --dt must be a positive number of seconds, found {dt}");
            return EXIT_USAGE;
        }
    }
    let (program, specs) = match (task, formula) {
        (_, Some(f)) => {
            let signals = data.signals();
            match compile_formula(f, &signals, dt) {
                Ok(adhoc) => (ir::lower_formula(&adhoc, true), None),
                Err(diags) => {
                    let file = SourceFile::new("<formula>", f);
                    eprint!("{}", render::render_plain(&file, &diags));
                    return EXIT_ERRORS;
                }
            }
        }
        (Some(path), None) => {
            let (file, out) = match check_path(path) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return EXIT_USAGE;
                }
            };
            let Some(task) = out.task else {
                eprint!("{}", render::render_plain(&file, &out.diagnostics));
                eprintln!("{}: does not check", file.name);
                return EXIT_ERRORS;
            };
            (ir::lower_task(&task, true), Some(task))
        }
        (None, None) => {
            eprintln!("error: give a task file or --formula");
            return EXIT_USAGE;
        }
    };
    let len = data.columns.first().map_or(0, |c| c.values.len());
    let trace = if program.inputs.is_empty() {
        Ok(Trace::empty_columns(len))
    } else {
        Trace::from_lookup(&program, |name| data.column(name))
    };
    let trace = match trace {
        Ok(t) if t.is_empty() => {
            eprintln!("error: `{}` has no samples", trace_path.display());
            return EXIT_ERRORS;
        }
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {}: {e}", trace_path.display());
            return EXIT_ERRORS;
        }
    };
    let signals = evaluate(&program, &trace);
    match specs {
        None => {
            let s = &signals[0];
            if as_json {
                let mut doc =
                    json!({ "formula": formula, "samples": s.len(), "robustness": num(s[0]) });
                if all {
                    doc["signal"] = s.iter().map(|v| num(*v)).collect();
                }
                println!("{doc}");
            } else if all {
                for (t, v) in s.iter().enumerate() {
                    println!("{t}\t{}", show::num(*v));
                }
            } else {
                println!("{}", show::num(s[0]));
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
                    .map(|(name, raw, norm, s)| {
                        let mut o = json!({ "spec": name, "robustness": num(*raw), "normalized": num(*norm) });
                        if all {
                            o["signal"] = s.iter().map(|v| num(*v)).collect();
                        }
                        o
                    })
                    .collect();
                println!(
                    "{}",
                    json!({ "task": task.name, "samples": trace.len(), "specs": specs })
                );
            } else {
                let width = rows.iter().map(|r| r.0.len()).max().unwrap_or(4).max(4);
                println!(
                    "{:width$}  {:>14}  {:>14}",
                    "spec",
                    "robustness",
                    format!("normalised ±{}", task.learn.delta)
                );
                for (name, raw, norm, s) in &rows {
                    println!("{name:width$}  {:>14}  {:>14.6}", show::num(*raw), norm);
                    if all {
                        for (t, v) in s.iter().enumerate() {
                            println!("  {t}\t{}", show::num(*v));
                        }
                    }
                }
            }
        }
    }
    0
}
