use stlc_grammar::*;

fn formula(src: &str) -> Expr {
    let p = parse_formula(src);
    assert!(p.errors.is_empty(), "{src}: {:?}", p.errors);
    p.tree.expect("tree")
}

#[test]
fn precedence() {
    let e = formula("a > 0 && b < 1 || !c -> always[0,10] x >= 2 * y + 1");
    let ExprKind::Binary(BinaryOp::Implies, lhs, rhs) = e.kind else {
        panic!("{e:?}")
    };
    assert!(matches!(lhs.kind, ExprKind::Logic(LogicOp::Or, _)));
    let ExprKind::Temporal(TemporalOp::Always, Some(_), body) = rhs.kind else {
        panic!()
    };
    assert!(matches!(body.kind, ExprKind::Binary(BinaryOp::Ge, _, _)));
}

#[test]
fn long_conjunction_is_flat() {
    let src = (0..5000)
        .map(|i| format!("x > {i}"))
        .collect::<Vec<_>>()
        .join(" && ");
    let e = formula(&src);
    let ExprKind::Logic(LogicOp::And, args) = e.kind else {
        panic!()
    };
    assert_eq!(args.len(), 5000);
}

#[test]
fn deep_parens_collapse() {
    let src = format!("{}x{}", "(".repeat(20_000), ")".repeat(20_000));
    let p = parse_formula(&src);
    assert!(p.errors.is_empty());
    assert!(matches!(p.tree.unwrap().kind, ExprKind::TooDeep));
}

#[test]
fn until_interval_and_units() {
    let e = formula("(x > 0) until[0, 2.5s] (y > 0.5)");
    let ExprKind::TemporalBinary(TemporalBinOp::Until, Some(i), _, _) = e.kind else {
        panic!()
    };
    assert_eq!(i.hi.value, BoundValue::Time(2.5, TimeUnit::Seconds));
    let e = formula("eventually[3, inf) p");
    let ExprKind::Temporal(_, Some(i), _) = e.kind else {
        panic!()
    };
    assert!(i.open_hi && i.hi.value == BoundValue::Inf);
}

#[test]
fn file_with_errors_recovers() {
    let src = r#"
task t {
  env robosuite "Door" { horizon = 500 control_freq = 20, }
  signal a: scalar = obs.x +
  spec s1 = eventually (a >= 0.3)
  spec s2 = always (a <<= 1)
  learn { gamma = = 0.9, lr = 1e-3 }
}
"#;
    let p = parse_file(src);
    assert_eq!(p.tree.tasks.len(), 1);
    let items = &p.tree.tasks[0].items;
    assert_eq!(items.len(), 5, "{items:#?}");
    assert_eq!(p.errors.len(), 3, "{:#?}", p.errors);
    let Item::Block(b) = &items[4] else { panic!() };
    assert_eq!(b.entries.len(), 1);
    assert_eq!(b.entries[0].key.name, "lr");
}

#[test]
fn node_sizes() {
    eprintln!(
        "Expr {} ExprKind {} Item {} Interval {} Ident {} Entry {} Value {}",
        std::mem::size_of::<Expr>(),
        std::mem::size_of::<ExprKind>(),
        std::mem::size_of::<Item>(),
        std::mem::size_of::<Interval>(),
        std::mem::size_of::<Ident>(),
        std::mem::size_of::<Entry>(),
        std::mem::size_of::<Value>()
    );
}
