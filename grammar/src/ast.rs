//! The abstract syntax tree, with a span on every node.
//!
//! The tree is what was written, not what it means: names are unresolved, numbers keep
//! their text, and formulas and terms share one expression type (the checker tells them
//! apart, so `spec s = x + 1` gets a type error instead of a baffling syntax error).
//! Parse errors leave [`ExprKind::Error`] / [`Item::Error`] nodes behind so that the rest
//! of the file is still checked.

use crate::span::Span;

/// Deepest nesting of expressions the parser accepts. The tree is walked recursively
/// (checker, lowering, formatter), so an unbounded depth could overflow the stack; no
/// hand-written formula comes near this.
pub const MAX_NESTING: u32 = 256;

#[derive(Debug, Clone, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq, Default)]
pub struct File {
    pub tasks: Vec<Task>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub name: Ident,
    pub items: Vec<Item>,
    /// `task name { ... }`, keyword to closing brace.
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    Env(Box<EnvDecl>),
    Signal(Box<SignalDecl>),
    Spec(Box<SpecDecl>),
    Block(Box<Block>),
    /// A declaration that did not parse; its tokens were skipped.
    Error(Span),
}

impl Item {
    pub fn span(&self) -> Span {
        match self {
            Item::Env(e) => e.span,
            Item::Signal(s) => s.span,
            Item::Spec(s) => s.span,
            Item::Block(b) => b.span,
            Item::Error(s) => *s,
        }
    }
}

/// `env robosuite "Door" { robots = "Panda", horizon = 500 }`
#[derive(Debug, Clone, PartialEq)]
pub struct EnvDecl {
    pub kind: Ident,
    pub id: Option<StrLit>,
    pub options: Vec<Entry>,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct StrLit {
    /// Without the quotes.
    pub value: String,
    pub span: Span,
}

/// `signal d: scalar = norm(obs.achieved_goal - obs.desired_goal)`
#[derive(Debug, Clone, PartialEq)]
pub struct SignalDecl {
    pub name: Ident,
    pub ty: TypeExpr,
    pub value: Expr,
    pub span: Span,
}

/// A written type: `scalar`, `bool`, `vec3`.
#[derive(Debug, Clone, PartialEq)]
pub struct TypeExpr {
    pub name: Ident,
}

/// `spec reach (scale = 0.2) = eventually (d <= 0.2)`
#[derive(Debug, Clone, PartialEq)]
pub struct SpecDecl {
    pub name: Ident,
    pub attrs: Vec<Entry>,
    pub body: Expr,
    pub span: Span,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BlockKind {
    Demos,
    Reward,
    Learn,
}

impl BlockKind {
    pub const ALL: [BlockKind; 3] = [BlockKind::Demos, BlockKind::Reward, BlockKind::Learn];

    pub fn keyword(self) -> &'static str {
        match self {
            BlockKind::Demos => "demos",
            BlockKind::Reward => "reward",
            BlockKind::Learn => "learn",
        }
    }
}

/// `learn { algo = tqc, gamma = 0.97 }`
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub kind: BlockKind,
    pub keyword: Span,
    pub entries: Vec<Entry>,
    pub span: Span,
}

/// `key = value` inside a block or an option list.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    pub key: Ident,
    pub value: Value,
    pub span: Span,
}

/// The right-hand side of an entry: an expression, or a list `[256, 256]`.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    Expr(Expr),
    List(Vec<Expr>, Span),
}

impl Value {
    pub fn span(&self) -> Span {
        match self {
            Value::Expr(e) => e.span,
            Value::List(_, s) => *s,
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
    /// Nesting depth, parentheses included; see [`MAX_NESTING`].
    pub depth: u32,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TimeUnit {
    Seconds,
    Millis,
}

impl TimeUnit {
    pub fn seconds(self) -> f64 {
        match self {
            TimeUnit::Seconds => 1.0,
            TimeUnit::Millis => 1e-3,
        }
    }

    pub fn suffix(self) -> &'static str {
        match self {
            TimeUnit::Seconds => "s",
            TimeUnit::Millis => "ms",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum UnaryOp {
    Neg,
    Not,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinaryOp {
    Add,
    Sub,
    Mul,
    Div,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    Implies,
}

impl BinaryOp {
    pub fn symbol(self) -> &'static str {
        match self {
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Lt => "<",
            BinaryOp::Le => "<=",
            BinaryOp::Gt => ">",
            BinaryOp::Ge => ">=",
            BinaryOp::Eq => "==",
            BinaryOp::Ne => "!=",
            BinaryOp::Implies => "->",
        }
    }

    pub fn is_comparison(self) -> bool {
        matches!(
            self,
            BinaryOp::Lt | BinaryOp::Le | BinaryOp::Gt | BinaryOp::Ge | BinaryOp::Eq | BinaryOp::Ne
        )
    }
}

/// `&&` and `||` are n-ary in the tree, so a long conjunction is wide, not deep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LogicOp {
    And,
    Or,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TemporalOp {
    Always,
    Eventually,
    Next,
    Historically,
    Once,
    Prev,
}

impl TemporalOp {
    pub fn keyword(self) -> &'static str {
        match self {
            TemporalOp::Always => "always",
            TemporalOp::Eventually => "eventually",
            TemporalOp::Next => "next",
            TemporalOp::Historically => "historically",
            TemporalOp::Once => "once",
            TemporalOp::Prev => "prev",
        }
    }

    /// `next` and `prev` shift by one sample and take no interval.
    pub fn takes_interval(self) -> bool {
        !matches!(self, TemporalOp::Next | TemporalOp::Prev)
    }

    pub fn is_past(self) -> bool {
        matches!(
            self,
            TemporalOp::Historically | TemporalOp::Once | TemporalOp::Prev
        )
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TemporalBinOp {
    Until,
    Since,
}

impl TemporalBinOp {
    pub fn keyword(self) -> &'static str {
        match self {
            TemporalBinOp::Until => "until",
            TemporalBinOp::Since => "since",
        }
    }
}

/// `[a, b]`, `[a, inf)`, `[0s, 2.5s]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval {
    pub lo: Bound,
    pub hi: Bound,
    /// True when written with a closing `)`; only `inf` may be open.
    pub open_hi: bool,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Bound {
    pub value: BoundValue,
    pub negative: bool,
    pub span: Span,
}

#[derive(Debug, Clone, PartialEq)]
pub enum BoundValue {
    Samples(f64),
    Time(f64, TimeUnit),
    Inf,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    Number(f64),
    Duration(f64, TimeUnit),
    Bool(bool),
    Str(String),
    Inf,
    Name(Ident),
    /// `obs.hinge_qpos`
    Field(Box<Expr>, Ident),
    /// `v[0]`, also `mlp[16, 16]` in hyperparameters.
    Index(Box<Expr>, Vec<Expr>),
    /// `norm(v)`, `merge(mean)`, `first_time(d < 0.2)`.
    Call(Ident, Vec<Expr>),
    Unary(UnaryOp, Box<Expr>),
    Binary(BinaryOp, Box<Expr>, Box<Expr>),
    Logic(LogicOp, Vec<Expr>),
    /// Intervals are boxed: most formulas have none, and a small node keeps the
    /// parser's stack and the tree compact.
    Temporal(TemporalOp, Option<Box<Interval>>, Box<Expr>),
    TemporalBinary(TemporalBinOp, Option<Box<Interval>>, Box<Expr>, Box<Expr>),
    /// Did not parse; already reported.
    Error,
    /// Nested deeper than [`MAX_NESTING`]; reported by the checker.
    TooDeep,
}

impl Expr {
    /// Builds a node one level above its children, or a [`ExprKind::TooDeep`] leaf that
    /// swallows them once the nesting limit is passed (so one diagnostic covers the
    /// whole over-deep expression and the tree stays shallow).
    pub fn new(kind: ExprKind, span: Span) -> Expr {
        let mut child_depth = 0;
        let mut too_deep = false;
        kind.for_each_child(|c| {
            child_depth = child_depth.max(c.depth);
            too_deep |= matches!(c.kind, ExprKind::TooDeep);
        });
        let depth = child_depth + 1;
        if too_deep || depth > MAX_NESTING {
            Expr {
                kind: ExprKind::TooDeep,
                span,
                depth: 1,
            }
        } else {
            Expr { kind, span, depth }
        }
    }

    pub fn leaf(kind: ExprKind, span: Span) -> Expr {
        Expr {
            kind,
            span,
            depth: 1,
        }
    }

    /// `( e )`: same node, wider span, one level deeper.
    pub fn parenthesized(mut self, span: Span) -> Expr {
        if matches!(self.kind, ExprKind::TooDeep) {
            self.span = span;
            return self;
        }
        self.span = span;
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Expr::leaf(ExprKind::TooDeep, span);
        }
        self
    }

    /// Appends `rhs` to an n-ary `&&`/`||` on the left, or starts one.
    /// `&&` and `||` are associative, so flattening even a parenthesised operand keeps
    /// the meaning.
    pub fn logic(op: LogicOp, lhs: Expr, rhs: Expr) -> Expr {
        let span = lhs.span.to(rhs.span);
        let lhs_depth = lhs.depth;
        match lhs.kind {
            // The chain's depth is known: only the new operand can deepen it. Going
            // through `Expr::new` would rescan every operand, O(n²) for `a && b && ...`.
            ExprKind::Logic(o, mut args) if o == op && !matches!(rhs.kind, ExprKind::TooDeep) => {
                let depth = lhs_depth.max(rhs.depth + 1);
                args.push(rhs);
                if depth > MAX_NESTING {
                    return Expr::new(ExprKind::Logic(op, args), span);
                }
                Expr {
                    kind: ExprKind::Logic(op, args),
                    span,
                    depth,
                }
            }
            kind => {
                let lhs = Expr {
                    kind,
                    span: lhs.span,
                    depth: lhs.depth,
                };
                Expr::new(ExprKind::Logic(op, vec![lhs, rhs]), span)
            }
        }
    }
}

impl ExprKind {
    pub fn for_each_child(&self, mut f: impl FnMut(&Expr)) {
        match self {
            ExprKind::Number(_)
            | ExprKind::Duration(..)
            | ExprKind::Bool(_)
            | ExprKind::Str(_)
            | ExprKind::Inf
            | ExprKind::Name(_)
            | ExprKind::Error
            | ExprKind::TooDeep => {}
            ExprKind::Field(e, _) | ExprKind::Unary(_, e) | ExprKind::Temporal(_, _, e) => f(e),
            ExprKind::Index(e, args) => {
                f(e);
                args.iter().for_each(f);
            }
            ExprKind::Call(_, args) | ExprKind::Logic(_, args) => args.iter().for_each(f),
            ExprKind::Binary(_, a, b) | ExprKind::TemporalBinary(_, _, a, b) => {
                f(a);
                f(b);
            }
        }
    }
}
