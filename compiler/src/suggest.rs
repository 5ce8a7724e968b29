//! "Did you mean" suggestions.

/// Optimal string alignment distance (Levenshtein plus adjacent swaps, each substring
/// edited at most once), so `hnige` → `hinge` costs one edit. `strsim::osa_distance` is
/// this metric; `strsim::damerau_levenshtein` is the unrestricted one, which would rank a
/// few candidates differently from what the hints have always said.
pub fn edit_distance(a: &str, b: &str) -> usize {
    strsim::osa_distance(a, b)
}

/// The closest candidate, if it is close enough to be a plausible typo: within a third
/// of the name's length (at least one edit), or equal ignoring case and `_`/`-`.
pub fn closest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let squash = |s: &str| -> String {
        s.chars()
            .filter(|c| *c != '_' && *c != '-')
            .flat_map(char::to_lowercase)
            .collect()
    };
    let target = squash(name);
    let limit = (name.chars().count() / 3).max(1);
    let mut best: Option<(usize, &str)> = None;
    for c in candidates {
        if c == name {
            continue;
        }
        let d = if squash(c) == target {
            0
        } else {
            edit_distance(&name.to_lowercase(), &c.to_lowercase())
        };
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

/// `did you mean `x`?` as a hint line.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    closest(name, candidates).map(|c| format!("did you mean `{c}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances() {
        assert_eq!(edit_distance("hinge", "hnige"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        // Restricted swaps: OSA gives 3 here where unrestricted Damerau–Levenshtein gives 2.
        assert_eq!(edit_distance("ab", "bca"), 3);
        // Characters, not bytes.
        assert_eq!(edit_distance("φ_dist", "ψ_dist"), 1);
    }

    #[test]
    fn suggestions() {
        let c = ["hinge_qpos", "handle_qpos", "handle_pos"];
        assert_eq!(closest("hinge_qpoz", c), Some("hinge_qpos"));
        assert_eq!(closest("zzz", c), None);
        assert_eq!(
            closest("PandaReach-V3", ["PandaReach-v3"]),
            Some("PandaReach-v3")
        );
    }
}
