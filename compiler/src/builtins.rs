//! The built-in functions of formulas and terms, in one table.
//!
//! The checker (names, arity, where a call may stand, the list in "unknown function"),
//! completion and hover all read this table, so adding a function is one row here plus
//! its typing rule, a `match` arm on [`Builtin`] in `check::expr` that the compiler
//! insists on.

/// Which built-in a table row is; the checker's per-function typing matches on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Builtin {
    Abs,
    Min,
    Max,
    Norm,
    Dot,
    FirstTime,
}

/// How many arguments a function takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Arity {
    Exactly(usize),
    AtLeast(usize),
}

impl Arity {
    pub fn accepts(self, n: usize) -> bool {
        match self {
            Arity::Exactly(k) => n == k,
            Arity::AtLeast(k) => n >= k,
        }
    }
}

/// Where a call may stand.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Allowed {
    /// Signal bindings and specs.
    Anywhere,
    /// Specs only: the function looks at the whole trace, not at one sample.
    SpecsOnly,
}

/// One row of the table.
#[derive(Debug)]
pub struct Function {
    pub builtin: Builtin,
    pub name: &'static str,
    /// Shown by hover and completion.
    pub signature: &'static str,
    pub doc: &'static str,
    pub arity: Arity,
    /// The arguments as the arity error names them: "`dot` takes two vectors, found 1".
    pub arguments: &'static str,
    pub allowed: Allowed,
    /// A call on plain numbers is itself a plain number, so it may mix with times as a
    /// count of samples (`min(first_time(φ), 2 * 25)`).
    pub constant_of_constants: bool,
}

pub const FUNCTIONS: &[Function] = &[
    Function {
        builtin: Builtin::Abs,
        name: "abs",
        signature: "abs(x) -> scalar | time",
        doc: "Absolute value of a scalar or a time.",
        arity: Arity::Exactly(1),
        arguments: "one argument",
        allowed: Allowed::Anywhere,
        constant_of_constants: true,
    },
    Function {
        builtin: Builtin::Min,
        name: "min",
        signature: "min(x, y, ...) -> scalar | time",
        doc: "Smallest of two or more scalars (or times and plain numbers).",
        arity: Arity::AtLeast(2),
        arguments: "at least two arguments",
        allowed: Allowed::Anywhere,
        constant_of_constants: true,
    },
    Function {
        builtin: Builtin::Max,
        name: "max",
        signature: "max(x, y, ...) -> scalar | time",
        doc: "Largest of two or more scalars (or times and plain numbers).",
        arity: Arity::AtLeast(2),
        arguments: "at least two arguments",
        allowed: Allowed::Anywhere,
        constant_of_constants: true,
    },
    Function {
        builtin: Builtin::Norm,
        name: "norm",
        signature: "norm(v: vecN) -> scalar",
        doc: "Euclidean norm of a vector; on a scalar it is `abs`.",
        arity: Arity::Exactly(1),
        arguments: "one vector",
        allowed: Allowed::Anywhere,
        constant_of_constants: false,
    },
    Function {
        builtin: Builtin::Dot,
        name: "dot",
        signature: "dot(u: vecN, v: vecN) -> scalar",
        doc: "Dot product of two vectors of the same width.",
        arity: Arity::Exactly(2),
        arguments: "two vectors",
        allowed: Allowed::Anywhere,
        constant_of_constants: false,
    },
    Function {
        builtin: Builtin::FirstTime,
        name: "first_time",
        signature: "first_time(φ) -> time",
        doc: "The first sample at which φ holds (ρ ≥ 0), +∞ when it never does; a constant of the trajectory. Only in specs.",
        arity: Arity::Exactly(1),
        arguments: "one formula",
        allowed: Allowed::SpecsOnly,
        constant_of_constants: false,
    },
];

/// The row of a built-in function.
pub fn lookup(name: &str) -> Option<&'static Function> {
    FUNCTIONS.iter().find(|f| f.name == name)
}

/// The names, in table order.
pub fn names() -> impl Iterator<Item = &'static str> {
    FUNCTIONS.iter().map(|f| f.name)
}

/// The names as a sentence ends them: "abs, min, max, norm, dot and first_time".
pub fn names_text() -> String {
    let names: Vec<&str> = names().collect();
    match names.split_last() {
        Some((last, rest)) if !rest.is_empty() => format!("{} and {last}", rest.join(", ")),
        Some((last, _)) => last.to_string(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Code;

    /// A call of each built-in that checks in a spec over `x: scalar`, `v: vec3`. The
    /// match has no wildcard, so a new builtin does not compile until it has one. (The
    /// language server's tests, `compiler/lsp/tests/builtins.rs`, check that completion
    /// and hover cover the same table.)
    pub(crate) fn valid_call(b: Builtin) -> &'static str {
        match b {
            Builtin::Abs => "abs(x)",
            Builtin::Min => "min(x, 1)",
            Builtin::Max => "max(x, 1, 2)",
            Builtin::Norm => "norm(v)",
            Builtin::Dot => "dot(v, v)",
            Builtin::FirstTime => "first_time(x > 0)",
        }
    }

    const HEAD: &str = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal x: scalar = obs.achieved_goal[0]\n  signal v: vec3 = obs.achieved_goal\n";

    /// The errors about the expressions (the task has no `demos`/`reward`/`learn`).
    fn codes(src: &str) -> Vec<Code> {
        crate::check_source(src, None)
            .diagnostics
            .iter()
            .filter(|d| d.severity == crate::Severity::Error && d.code != Code::MissingSection)
            .map(|d| d.code)
            .collect()
    }

    #[test]
    fn names_are_unique_and_listed() {
        let mut seen: Vec<&str> = names().collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), FUNCTIONS.len());
        assert_eq!(names_text(), "abs, min, max, norm, dot and first_time");
        for f in FUNCTIONS {
            assert!(f.signature.starts_with(&format!("{}(", f.name)), "{f:?}");
            assert!(
                Code::UnknownFunction
                    .explanation()
                    .contains(&format!("`{}`", f.name)),
                "`stlc explain E0025` does not name `{}`",
                f.name
            );
        }
    }

    /// The checker accepts exactly the table's names, with the table's arity and places.
    #[test]
    fn checker_covers_the_table() {
        for f in FUNCTIONS {
            let call = valid_call(f.builtin);
            let src = format!("{HEAD}  spec s = always ({call} <= 5)\n}}");
            assert_eq!(codes(&src), vec![], "{src}");
            // One argument too few (or, for an exact arity, one too many).
            let n = match f.arity {
                Arity::Exactly(k) => k + 1,
                Arity::AtLeast(k) => k - 1,
            };
            let args = vec!["x"; n].join(", ");
            let src = format!("{HEAD}  spec s = always ({}({args}) <= 5)\n}}", f.name);
            let out = crate::check_source(&src, None);
            let d = out
                .diagnostics
                .iter()
                .find(|d| d.code == Code::Arity)
                .unwrap_or_else(|| panic!("no arity error for {src}"));
            assert_eq!(
                d.message,
                format!("`{}` takes {}, found {n}", f.name, f.arguments)
            );
            let src = format!("{HEAD}  signal y: scalar = {call}\n  spec s = always (y <= 5)\n}}");
            let c = codes(&src);
            match f.allowed {
                Allowed::Anywhere => assert_eq!(c, vec![], "{src}"),
                Allowed::SpecsOnly => assert!(c.contains(&Code::SignalType), "{src}: {c:?}"),
            }
        }
        let src = format!("{HEAD}  spec s = always (sqrt(x) <= 5)\n}}");
        let out = crate::check_source(&src, None);
        let d = out
            .diagnostics
            .iter()
            .find(|d| d.code == Code::UnknownFunction)
            .expect("unknown function");
        assert!(d
            .notes
            .iter()
            .any(|n| n == &format!("the functions are {}", names_text())));
    }
}
