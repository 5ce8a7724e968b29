//! Go to definition, find references and document highlights for signals and specs.
//! Signals and specs share one namespace, so a name resolves to the first declaration
//! that has it, the one `stlc check` keeps.

use stlc_grammar::Span;

use super::index::{Index, Target};

/// The declaration of the signal or spec named at `offset`: its name's span.
pub fn definition(ix: &Index, offset: usize) -> Option<Span> {
    let d = ix.decl_of(ix.at(offset)?)?;
    Some(ix.decls[d].name_span)
}

/// Every use of the signal or spec named at `offset`, in source order, with its
/// declaration first when `include_declaration`.
pub fn references(ix: &Index, offset: usize, include_declaration: bool) -> Vec<Span> {
    let Some(d) = ix.at(offset).and_then(|t| ix.decl_of(t)) else {
        return vec![];
    };
    let mut out = Vec::new();
    if include_declaration {
        out.push(ix.decls[d].name_span);
    }
    let mut uses: Vec<Span> = ix.uses_of(d).map(|r| r.span).collect();
    uses.sort();
    out.extend(uses);
    out
}

/// Whether the cursor is on a signal or spec name (a declaration or a use).
pub fn on_name(ix: &Index, offset: usize) -> Option<(Span, usize)> {
    match ix.at(offset)? {
        Target::Decl(i) => Some((ix.decls[i].name_span, i)),
        Target::Ref(i) => ix.refs[i].decl.map(|d| (ix.refs[i].span, d)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn definition_and_references() {
        let src = "task t {\n  signal d: scalar = obs.x\n  spec a = eventually (d < 1)\n  spec b = a && always (d > 0)\n}\n";
        let ix = Index::new(&stlc_grammar::parse_file(src).tree);
        let use_of_d = src.rfind("d > 0").unwrap();
        let def = definition(&ix, use_of_d).unwrap();
        assert_eq!(&src[def.range()], "d");
        assert_eq!(def.start as usize, src.find("d:").unwrap());
        let refs = references(&ix, def.start as usize, true);
        assert_eq!(refs.len(), 3);
        assert_eq!(references(&ix, use_of_d, false).len(), 2);
        assert!(definition(&ix, src.find("eventually").unwrap()).is_none());
    }
}
