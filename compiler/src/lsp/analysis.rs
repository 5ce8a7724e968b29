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
        let file = g::parse_file(src).tree;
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
