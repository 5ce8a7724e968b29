//! Everything the server knows about one version of a document: the diagnostics of
//! `stlc check`, the (possibly partial) syntax tree and its index, and the environment
//! schema as far as the `env` declaration can be read.

use std::path::Path;

use stlc_grammar as g;

use crate::check::{check_source, CheckOutput};
use crate::diagnostic::Sink;
use crate::envs::{self, EnvSchema};
use crate::hir;

use super::index::Index;

#[derive(Debug)]
pub struct Analysis {
    pub check: CheckOutput,
    pub file: g::File,
    pub index: Index,
    /// The declared environment, built even when the rest of the file has errors.
    pub env: Option<EnvSchema>,
}

impl Analysis {
    pub fn new(src: &str, base_dir: Option<&Path>) -> Analysis {
        let check = check_source(src, base_dir);
        let file = tolerant_parse(src);
        let index = Index::new(&file);
        let env = env_schema(&file);
        Analysis {
            check,
            file,
            index,
            env,
        }
    }

    /// The checked task, when the file checks without errors.
    pub fn task(&self) -> Option<&hir::Task> {
        self.check.task.as_ref()
    }
}

/// The syntax tree for hovers and navigation. A file being typed often lacks its closing
/// brackets (`task t { ... spec s = always (d <` at the end), and then the parser has no
/// task to give back; parsing again with the missing closers appended recovers the
/// declarations before the cursor. The spans all lie in the original text.
pub fn tolerant_parse(src: &str) -> g::File {
    let parsed = g::parse_file(src);
    let eof = parsed
        .errors
        .iter()
        .any(|e| matches!(e, g::SyntaxError::UnexpectedEof { .. }));
    if !parsed.tree.tasks.is_empty() && !eof {
        return parsed.tree;
    }
    let (tokens, _) = g::lexer::lex(src);
    let mut open = Vec::new();
    for (_, t, _) in &tokens {
        match t {
            g::Tok::LBrace => open.push('}'),
            g::Tok::LParen => open.push(')'),
            g::Tok::LBracket => open.push(']'),
            g::Tok::RBrace | g::Tok::RParen | g::Tok::RBracket => {
                open.pop();
            }
            _ => {}
        }
    }
    if open.is_empty() {
        return parsed.tree;
    }
    let mut repaired = String::with_capacity(src.len() + open.len() + 1);
    repaired.push_str(src);
    repaired.push('\n');
    repaired.extend(open.iter().rev());
    let again = g::parse_file(&repaired);
    if again.tree.tasks.len() >= parsed.tree.tasks.len() {
        again.tree
    } else {
        parsed.tree
    }
}

/// The schema of the first task's `env` declaration, when its kind and id are known.
/// Invalid options are ignored (their diagnostics come from the checker).
pub fn env_schema(file: &g::File) -> Option<EnvSchema> {
    let task = file.tasks.first()?;
    let env = task.items.iter().find_map(|i| match i {
        g::Item::Env(e) => Some(e),
        _ => None,
    })?;
    let family = envs::family(&env.kind.name)?;
    let id = env.id.as_ref()?;
    if !family.ids.contains(&id.value.as_str()) {
        return None;
    }
    let mut sink = Sink::default();
    let settings = crate::config::check_entries(&env.options, family.options, "", &mut sink);
    let lookup = |k: &str| settings.get(k).map(|s| s.value.clone());
    Some((family.build)(&id.value, &lookup))
}
