//! The checked form of each spec, for hovers, even while other parts of the file have
//! errors: the specs are checked one by one with the compiler's expression checker
//! against the declared environment and signal types, as `stlc check` checks them.
//! A spec whose own formula (or an earlier spec it uses) has an error has no checked
//! form.

use std::collections::HashMap;

use stlc_grammar::{self as g, Item};

use crate::check::expr::{Mode, Scope, SignalEntry};
use crate::check::spec_scale;
use crate::config::{self, SPEC_ATTRS};
use crate::diagnostic::Sink;
use crate::envs::EnvSchema;
use crate::hir;
use crate::show;
use crate::types::Ty;

/// A spec as checked: the formula fully parenthesised with intervals in samples, and its
/// normalisation scale.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedSpec {
    pub name: String,
    pub formula: String,
    pub scale: f64,
    pub scale_inferred: bool,
}

/// Checks every spec of the first task; `None` for those that do not check.
pub fn specs(file: &g::File, env: Option<&EnvSchema>) -> Vec<Option<CheckedSpec>> {
    let Some(task) = file.tasks.first() else {
        return vec![];
    };
    let mut seen = std::collections::HashSet::new();
    let mut signals: Vec<SignalEntry> = Vec::new();
    let mut specs: Vec<&g::SpecDecl> = Vec::new();
    for item in &task.items {
        match item {
            Item::Signal(s) if seen.insert(s.name.name.clone()) => signals.push(SignalEntry {
                name: s.name.name.clone(),
                ty: match Ty::parse(&s.ty.name.name) {
                    Some(Ty::Time) | None => Ty::Error,
                    Some(t) => t,
                },
                span: s.name.span,
            }),
            Item::Spec(s) if seen.insert(s.name.name.clone()) => specs.push(s),
            _ => {}
        }
    }
    let signal_ids: HashMap<String, usize> = signals
        .iter()
        .enumerate()
        .map(|(i, s)| (s.name.clone(), i))
        .collect();
    let names: Vec<String> = specs.iter().map(|s| s.name.name.clone()).collect();
    let field_names: Vec<&str> = env.map_or(vec![], |e| {
        e.fields.iter().map(|f| f.name.as_str()).collect()
    });
    let printing = show::Names {
        signals: signals.iter().map(|s| s.name.as_str()).collect(),
        fields: field_names,
    };
    let mut done: Vec<hir::Spec> = Vec::new();
    let mut spec_ids: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::new();
    let mut used = vec![false; signals.len()];
    for (k, s) in specs.iter().enumerate() {
        let mut sink = Sink::default();
        let formula = {
            let mut scope = Scope {
                env,
                signals: &signals,
                signal_ids: &signal_ids,
                spec_ids: &spec_ids,
                specs: &done,
                later_specs: &names[k..],
                mode: Mode::Spec,
                sample_period: env.and_then(|e| e.sample_period),
                used: &mut used,
                sink: &mut sink,
            };
            scope.formula(&s.body)
        };
        let Some(formula) = formula.filter(|_| !sink.has_errors()) else {
            out.push(None);
            continue;
        };
        let mut attr_sink = Sink::default();
        let attrs = config::check_entries(&s.attrs, SPEC_ATTRS, "spec attributes", &mut attr_sink);
        let (scale, inferred) = spec_scale(&attrs, &formula);
        out.push(Some(CheckedSpec {
            name: s.name.name.clone(),
            formula: show::formula(&formula, &printing),
            scale,
            scale_inferred: inferred,
        }));
        spec_ids.insert(s.name.name.clone(), done.len());
        done.push(hir::Spec {
            name: s.name.name.clone(),
            formula,
            scale,
            scale_inferred: inferred,
            source: String::new(),
        });
    }
    out
}

/// The checked form of the spec named `name`.
pub fn spec(file: &g::File, env: Option<&EnvSchema>, name: &str) -> Option<CheckedSpec> {
    specs(file, env)
        .into_iter()
        .flatten()
        .find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn specs_check_despite_errors_elsewhere() {
        let src = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desird_goal)\n  spec reach = eventually[0, 2s] (d <= 0.2)\n  spec both = reach && always (d < 1)\n  spec bad = always (d + 1)\n  learn { algo = nope }\n}\n";
        let file = g::parse_file(src).tree;
        let env = crate::lsp::analysis::env_schema(&file);
        let s = specs(&file, env.as_ref());
        assert_eq!(s.len(), 3);
        let reach = s[0].as_ref().unwrap();
        assert_eq!(reach.formula, "eventually[0, 50] (d <= 0.2)");
        assert_eq!((reach.scale, reach.scale_inferred), (0.2, true));
        assert_eq!(
            s[1].as_ref().unwrap().formula,
            "(eventually[0, 50] (d <= 0.2)) && (always (d < 1))"
        );
        assert!(s[2].is_none());
    }
}
