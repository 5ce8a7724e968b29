//! The outline: the task, its environment, signals, specs and blocks with their keys.

use stlc_grammar::{self as g, Item, Span, Value};

/// One outline entry, independent of the protocol types.
#[derive(Debug, Clone, PartialEq)]
pub struct Symbol {
    pub name: String,
    pub detail: Option<String>,
    pub kind: SymbolKind,
    /// The whole declaration.
    pub span: Span,
    /// The name.
    pub selection: Span,
    pub children: Vec<Symbol>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SymbolKind {
    Task,
    Env,
    Signal,
    Spec,
    Block,
    Key,
}

fn text(src: &str, span: Span) -> String {
    let t = src.get(span.range()).unwrap_or("").trim();
    // One line in the outline.
    let t: String = t.split_whitespace().collect::<Vec<_>>().join(" ");
    if t.chars().count() > 80 {
        let cut: String = t.chars().take(79).collect();
        format!("{cut}…")
    } else {
        t
    }
}

fn keys(src: &str, entries: &[g::Entry]) -> Vec<Symbol> {
    entries
        .iter()
        .map(|e| Symbol {
            name: e.key.name.clone(),
            detail: Some(text(
                src,
                match &e.value {
                    Value::Expr(x) => x.span,
                    Value::List(_, s) => *s,
                },
            )),
            kind: SymbolKind::Key,
            span: e.span,
            selection: e.key.span,
            children: vec![],
        })
        .collect()
}

pub fn outline(file: &g::File, src: &str) -> Vec<Symbol> {
    file.tasks
        .iter()
        .map(|t| {
            let children = t
                .items
                .iter()
                .filter_map(|item| {
                    Some(match item {
                        Item::Env(e) => Symbol {
                            name: format!(
                                "env {}{}",
                                e.kind.name,
                                e.id.as_ref()
                                    .map(|i| format!(" \"{}\"", i.value))
                                    .unwrap_or_default()
                            ),
                            detail: None,
                            kind: SymbolKind::Env,
                            span: e.span,
                            selection: e.kind.span,
                            children: keys(src, &e.options),
                        },
                        Item::Signal(s) => Symbol {
                            name: s.name.name.clone(),
                            detail: Some(format!(
                                "{} = {}",
                                s.ty.name.name,
                                text(src, s.value.span)
                            )),
                            kind: SymbolKind::Signal,
                            span: s.span,
                            selection: s.name.span,
                            children: vec![],
                        },
                        Item::Spec(s) => Symbol {
                            name: s.name.name.clone(),
                            detail: Some(text(src, s.body.span)),
                            kind: SymbolKind::Spec,
                            span: s.span,
                            selection: s.name.span,
                            children: vec![],
                        },
                        Item::Block(b) => Symbol {
                            name: b.kind.keyword().to_string(),
                            detail: None,
                            kind: SymbolKind::Block,
                            span: b.span,
                            selection: b.keyword,
                            children: keys(src, &b.entries),
                        },
                        Item::Error(_) => return None,
                    })
                })
                .collect();
            Symbol {
                name: t.name.name.clone(),
                detail: Some("task".to_string()),
                kind: SymbolKind::Task,
                span: t.span,
                selection: t.name.span,
                children,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_of_a_task() {
        let src = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../tasks/door.task"
        ))
        .unwrap();
        let o = outline(&g::parse_file(&src).tree, &src);
        assert_eq!(o.len(), 1);
        let names: Vec<_> = o[0].children.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "env robosuite \"Door\"",
                "hinge",
                "to_handle",
                "handle",
                "open",
                "reach",
                "turn",
                "demos",
                "reward",
                "learn"
            ]
        );
        let learn = o[0].children.iter().find(|c| c.name == "learn").unwrap();
        assert!(learn.children.iter().any(|k| k.name == "gamma"));
    }
}
