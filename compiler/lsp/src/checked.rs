//! The checked form of each spec, for hovers, even while other parts of the file have
//! errors. It comes from the compiler's own check ([`stlc_compiler::check::Partial`]): a spec
//! whose own formula (or an earlier spec it uses) has an error has no checked form.

use stlc_compiler::check::CheckOutput;
use stlc_compiler::show;

/// A spec as checked: the formula fully parenthesised with intervals in samples, and its
/// normalisation scale.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedSpec {
    pub name: String,
    pub formula: String,
    pub scale: f64,
    pub scale_inferred: bool,
}

/// Every spec of the first task, in order; `None` for those that do not check.
pub fn specs(check: &CheckOutput) -> Vec<Option<CheckedSpec>> {
    let p = &check.partial;
    let names = show::Names {
        signals: p.signals.iter().map(|s| s.name.as_str()).collect(),
        fields: p.env.as_ref().map_or(vec![], |e| {
            e.fields.iter().map(|f| f.name.as_str()).collect()
        }),
    };
    p.specs
        .iter()
        .map(|(name, spec)| {
            spec.as_ref().map(|s| CheckedSpec {
                name: name.clone(),
                formula: show::formula(&s.formula, &names),
                scale: s.scale,
                scale_inferred: s.scale_inferred,
            })
        })
        .collect()
}

/// The checked form of the spec named `name`.
pub fn spec(check: &CheckOutput, name: &str) -> Option<CheckedSpec> {
    specs(check).into_iter().flatten().find(|s| s.name == name)
}

#[cfg(test)]
mod tests {
    use super::*;
    use stlc_compiler::check::check_source;

    #[test]
    fn specs_check_despite_errors_elsewhere() {
        let src = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desird_goal)\n  spec reach = eventually[0, 2s] (d <= 0.2)\n  spec both = reach && always (d < 1)\n  spec bad = always (d + 1)\n  learn { algo = nope }\n}\n";
        let s = specs(&check_source(src, None));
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

    #[test]
    fn specs_check_in_a_file_cut_off_mid_spec() {
        let src = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)\n  spec reach = eventually (d <= 0.2)\n  spec later = always (d <";
        let s = specs(&check_source(src, None));
        assert_eq!(s[0].as_ref().unwrap().formula, "eventually (d <= 0.2)");
    }
}
