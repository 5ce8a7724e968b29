//! Everything the server knows about one version of a document: the diagnostics of
//! `stlc check`, the (possibly partial) syntax tree and its index, and the environment
//! schema as far as the `env` declaration can be read.

use std::path::Path;

use stlc_grammar as g;

use stlc_compiler::check::{check_source, CheckOutput};
use stlc_compiler::envs::EnvSchema;
use stlc_compiler::hir;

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
    /// One pass of the compiler's checker, as `stlc check` runs it: its diagnostics, the
    /// tree it read (completed at the end of input when the text stops early) and the
    /// parts of the task that checked. The server has no front end of its own.
    pub fn new(src: &str, base_dir: Option<&Path>) -> Analysis {
        let mut check = check_source(src, base_dir);
        let file = std::mem::take(&mut check.tree);
        let index = Index::new(&file);
        let env = check.partial.env.clone();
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
