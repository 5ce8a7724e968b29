//! Quick fixes: the compiler's "did you mean" suggestions as edits
//! ([`stlc_compiler::diagnostic::Suggestion`]), for `textDocument/codeAction`.

use stlc_compiler::diagnostic::Diagnostic;
use stlc_grammar::Span;

/// One applicable fix: replace `edit` (byte offsets) with `replacement`; `diagnostic`
/// is the index of the diagnostic it fixes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct QuickFix {
    pub diagnostic: usize,
    pub edit: Span,
    pub name: String,
    pub replacement: String,
}

impl QuickFix {
    /// The title the editor shows in its light-bulb menu.
    pub fn title(&self) -> String {
        format!("Replace `{}` with `{}`", self.name, self.replacement)
    }
}

/// The fixes of the diagnostics whose span touches `start..=end` (a cursor or a
/// selection), in the diagnostics' order. A suggestion whose name is no longer under its
/// span (the text changed since the check) gives nothing rather than a wrong edit.
pub fn fixes(diags: &[Diagnostic], text: &str, start: usize, end: usize) -> Vec<QuickFix> {
    let mut out = Vec::new();
    for (i, d) in diags.iter().enumerate() {
        for s in &d.suggestions {
            let (a, b) = (s.span.start as usize, s.span.end as usize);
            if a > end || b < start {
                continue;
            }
            if let Some(at) = find_name(text, a, b, &s.name) {
                out.push(QuickFix {
                    diagnostic: i,
                    edit: Span::new(at, at + s.name.len()),
                    name: s.name.clone(),
                    replacement: s.replacement.clone(),
                });
            }
        }
    }
    out
}

/// Where `name` is written in `text[start..end]` as a whole word (not inside a longer
/// identifier): `median` in `merge(median)`, `PandaReach-v2` in `"PandaReach-v2"`.
fn find_name(text: &str, start: usize, end: usize, name: &str) -> Option<usize> {
    let hay = text.get(start..end.min(text.len()))?;
    if name.is_empty() {
        return None;
    }
    let word = |c: char| c.is_alphanumeric() || c == '_';
    hay.match_indices(name).map(|(i, _)| start + i).find(|&at| {
        let before = text[..at].chars().next_back();
        let after = text[at + name.len()..].chars().next();
        !before.is_some_and(word) && !after.is_some_and(word)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use stlc_compiler::check::check_source;

    fn fixed(src: &str, at: &str) -> Vec<String> {
        let diags = check_source(src, None).diagnostics;
        let off = src.find(at).expect("marker in source");
        fixes(&diags, src, off, off)
            .into_iter()
            .map(|f| {
                let mut s = src.to_string();
                s.replace_range(f.edit.start as usize..f.edit.end as usize, &f.replacement);
                s
            })
            .collect()
    }

    const TASK: &str = "task t {\n  env panda_gym \"PandaReach-v2\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desird_goal)\n  spec reach = eventually (dd <= 0.2)\n  demos { source = expert, count = 5 }\n  reward { model = mlp[200, 200], range = 1.0 }\n  learn { algo = sacc, timesteps = 2e5, frontier = merge(median), gama = 0.9 }\n}\n";

    #[test]
    fn each_suggestion_replaces_only_the_misspelt_name() {
        let one = |at: &str, from: &str, to: &str| {
            let got = fixed(TASK, at);
            assert_eq!(got, vec![TASK.replacen(from, to, 1)], "at {at}");
        };
        one("PandaReach-v2", "PandaReach-v2", "PandaReach-v3");
        one("sacc", "sacc", "sac");
        one("merge(median)", "merge(median)", "merge(mean)");
        one("gama", "gama", "gamma");
    }

    #[test]
    fn no_fix_away_from_a_suggestion_or_once_the_text_changed() {
        assert!(fixed(TASK, "task t").is_empty());
        let diags = check_source(TASK, None).diagnostics;
        let off = TASK.find("sacc").unwrap();
        let edited = TASK.replacen("sacc", "ppo ", 1);
        assert!(fixes(&diags, &edited, off, off).is_empty());
    }

    #[test]
    fn a_name_inside_a_longer_word_is_not_the_name() {
        assert_eq!(find_name("xab ab", 0, 6, "ab"), Some(4));
        assert_eq!(find_name("abc", 0, 3, "ab"), None);
    }
}
