//! An index of a (possibly partial) syntax tree: the declarations of signals and specs,
//! every use of their names, the keys of blocks and option lists, `obs.FIELD` accesses
//! and function calls, each with its span. Hovers, go to definition, references and the
//! outline all read it.

use stlc_grammar::{self as g, BlockKind, Expr, ExprKind, Item, Span, Value};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DeclKind {
    Signal,
    Spec,
}

/// A `signal` or `spec` declaration.
#[derive(Debug, Clone)]
pub struct Decl {
    pub kind: DeclKind,
    pub name: String,
    pub name_span: Span,
    /// The whole declaration.
    pub span: Span,
    /// The written type of a signal.
    pub ty: Option<String>,
    /// The binding of a signal, the formula of a spec.
    pub body: Span,
}

/// A use of a signal or spec name inside an expression.
#[derive(Debug, Clone)]
pub struct NameRef {
    pub name: String,
    pub span: Span,
    /// The declaration it resolves to (by name; signals and specs share a namespace).
    pub decl: Option<usize>,
    /// The declaration whose expression contains it.
    pub owner: usize,
}

/// Where a key is written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KeyOwner {
    Block(BlockKind),
    EnvOptions,
    SpecAttrs,
}

#[derive(Debug, Clone)]
pub struct KeyRef {
    pub owner: KeyOwner,
    pub name: String,
    pub span: Span,
}

/// `obs.FIELD`.
#[derive(Debug, Clone)]
pub struct FieldRef {
    pub name: String,
    pub span: Span,
}

#[derive(Debug, Clone)]
pub struct CallRef {
    pub name: String,
    pub span: Span,
}

/// The environment declaration as written.
#[derive(Debug, Clone)]
pub struct EnvRef {
    pub kind: String,
    pub kind_span: Span,
    pub id: Option<(String, Span)>,
    pub span: Span,
}

#[derive(Debug, Clone, Default)]
pub struct Index {
    pub task: Option<(String, Span, Span)>,
    pub decls: Vec<Decl>,
    pub refs: Vec<NameRef>,
    pub keys: Vec<KeyRef>,
    pub fields: Vec<FieldRef>,
    pub calls: Vec<CallRef>,
    pub env: Option<EnvRef>,
    /// Blocks by keyword span and whole span.
    pub blocks: Vec<(BlockKind, Span, Span)>,
    /// The first declaration of each name.
    by_name: std::collections::HashMap<String, usize>,
}

/// What is under the cursor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    Decl(usize),
    Ref(usize),
    Key(usize),
    Field(usize),
    Call(usize),
    EnvKind,
    EnvId,
}

fn contains(span: Span, offset: usize) -> bool {
    (span.start as usize) <= offset && offset <= (span.end as usize)
}

impl Index {
    /// Indexes the first task of a file (the checker ignores the others too).
    pub fn new(file: &g::File) -> Index {
        let mut ix = Index::default();
        let Some(task) = file.tasks.first() else {
            return ix;
        };
        ix.task = Some((task.name.name.clone(), task.name.span, task.span));
        for item in &task.items {
            match item {
                Item::Signal(s) => ix.decls.push(Decl {
                    kind: DeclKind::Signal,
                    name: s.name.name.clone(),
                    name_span: s.name.span,
                    span: s.span,
                    ty: Some(s.ty.name.name.clone()),
                    body: s.value.span,
                }),
                Item::Spec(s) => ix.decls.push(Decl {
                    kind: DeclKind::Spec,
                    name: s.name.name.clone(),
                    name_span: s.name.span,
                    span: s.span,
                    ty: None,
                    body: s.body.span,
                }),
                Item::Env(e) => {
                    if ix.env.is_none() {
                        ix.env = Some(EnvRef {
                            kind: e.kind.name.clone(),
                            kind_span: e.kind.span,
                            id: e.id.as_ref().map(|i| (i.value.clone(), i.span)),
                            span: e.span,
                        });
                    }
                    ix.entries(KeyOwner::EnvOptions, &e.options);
                }
                Item::Block(b) => {
                    ix.blocks.push((b.kind, b.keyword, b.span));
                    ix.entries(KeyOwner::Block(b.kind), &b.entries);
                }
                Item::Error(_) => {}
            }
        }
        // Uses, resolved against every declaration (the first of a name wins).
        for (i, d) in ix.decls.iter().enumerate() {
            ix.by_name.entry(d.name.clone()).or_insert(i);
        }
        let mut owner = 0;
        for item in &task.items {
            match item {
                Item::Signal(s) => {
                    ix.expr(&s.value, owner);
                    owner += 1;
                }
                Item::Spec(s) => {
                    ix.entries(KeyOwner::SpecAttrs, &s.attrs);
                    ix.expr(&s.body, owner);
                    owner += 1;
                }
                _ => {}
            }
        }
        ix
    }

    fn entries(&mut self, owner: KeyOwner, entries: &[g::Entry]) {
        for e in entries {
            self.keys.push(KeyRef {
                owner,
                name: e.key.name.clone(),
                span: e.key.span,
            });
            // Values hold no names to resolve, but `inputs = [obs.a]` has fields.
            let exprs: Vec<&Expr> = match &e.value {
                Value::Expr(x) => vec![x],
                Value::List(xs, _) => xs.iter().collect(),
            };
            for x in exprs {
                self.value_fields(x);
            }
        }
    }

    fn value_fields(&mut self, e: &Expr) {
        if let ExprKind::Field(base, f) = &e.kind {
            if matches!(&base.kind, ExprKind::Name(n) if n.name == "obs") {
                self.fields.push(FieldRef {
                    name: f.name.clone(),
                    span: f.span,
                });
            }
        }
    }

    fn expr(&mut self, e: &Expr, owner: usize) {
        match &e.kind {
            ExprKind::Name(n) => {
                let decl = self.decl_named(&n.name);
                self.refs.push(NameRef {
                    name: n.name.clone(),
                    span: n.span,
                    decl,
                    owner,
                });
            }
            ExprKind::Field(base, f) if matches!(&base.kind, ExprKind::Name(n) if n.name == "obs") =>
            {
                self.fields.push(FieldRef {
                    name: f.name.clone(),
                    span: f.span,
                });
            }
            ExprKind::Call(f, args) => {
                self.calls.push(CallRef {
                    name: f.name.clone(),
                    span: f.span,
                });
                for a in args {
                    self.expr(a, owner);
                }
            }
            kind => kind.for_each_child(|c| self.expr(c, owner)),
        }
    }

    pub fn decl_named(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// The innermost indexed thing at `offset` (a cursor right after a name counts).
    pub fn at(&self, offset: usize) -> Option<Target> {
        if let Some(i) = self
            .decls
            .iter()
            .position(|d| contains(d.name_span, offset))
        {
            return Some(Target::Decl(i));
        }
        if let Some(i) = self.refs.iter().position(|r| contains(r.span, offset)) {
            return Some(Target::Ref(i));
        }
        if let Some(i) = self.fields.iter().position(|r| contains(r.span, offset)) {
            return Some(Target::Field(i));
        }
        if let Some(i) = self.calls.iter().position(|r| contains(r.span, offset)) {
            return Some(Target::Call(i));
        }
        if let Some(i) = self.keys.iter().position(|r| contains(r.span, offset)) {
            return Some(Target::Key(i));
        }
        if let Some(env) = &self.env {
            if contains(env.kind_span, offset) {
                return Some(Target::EnvKind);
            }
            if env.id.as_ref().is_some_and(|(_, s)| contains(*s, offset)) {
                return Some(Target::EnvId);
            }
        }
        None
    }

    /// The declaration a target names, if it is a signal or spec.
    pub fn decl_of(&self, t: Target) -> Option<usize> {
        match t {
            Target::Decl(i) => Some(i),
            Target::Ref(i) => self.refs[i].decl,
            _ => None,
        }
    }

    /// Every use of declaration `decl`.
    pub fn uses_of(&self, decl: usize) -> impl Iterator<Item = &NameRef> {
        self.refs.iter().filter(move |r| r.decl == Some(decl))
    }

    /// The `obs.FIELD` accesses inside a span (a signal's binding).
    pub fn fields_in(&self, span: Span) -> impl Iterator<Item = &FieldRef> {
        self.fields
            .iter()
            .filter(move |f| f.span.start >= span.start && f.span.end <= span.end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indexes_declarations_and_uses() {
        let src = "task t {\n  env panda_gym \"PandaReach-v3\"\n  signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)\n  spec reach = eventually (d <= 0.2)\n  spec both = reach && always (d < 1)\n  learn { algo = sac, timesteps = 10 }\n}\n";
        let ix = Index::new(&g::parse_file(src).tree);
        assert_eq!(ix.decls.len(), 3);
        assert_eq!(ix.fields.len(), 2);
        assert_eq!(ix.calls.len(), 1);
        let d = ix.decl_named("d").unwrap();
        assert_eq!(ix.uses_of(d).count(), 2);
        let reach = ix.decl_named("reach").unwrap();
        assert_eq!(ix.uses_of(reach).count(), 1);
        assert_eq!(ix.keys.len(), 2);
        let at = src.find("reach &&").unwrap() + 2;
        assert_eq!(ix.decl_of(ix.at(at).unwrap()), Some(reach));
    }
}
