//! The abstract syntax of a scenario, with a span on everything a diagnostic may point at.

use crate::diag::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A probability as written: a decimal or a fraction `p/q`.
#[derive(Clone, Debug, PartialEq)]
pub struct Prob {
    pub value: f64,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Weighted<T> {
    pub item: T,
    /// `None` when the weight was left out (it then takes the rest of the mass).
    pub prob: Option<Prob>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TransitionRow {
    pub state: Ident,
    pub actions: Vec<Ident>,
    pub successors: Vec<Weighted<Ident>>,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    Opacity,
    Transparency,
}

impl Objective {
    pub fn as_str(self) -> &'static str {
        match self {
            Objective::Opacity => "opacity",
            Objective::Transparency => "transparency",
        }
    }
}

/// A grid cell as written: its number or its `(row, col)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CellRef {
    Index(u64),
    RowCol(u64, u64),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    pub at: CellRef,
    pub span: Span,
}

/// One item of a cell set: a cell, a numeric range `a..b`, or a rectangle `(r,c)..(r,c)`.
#[derive(Clone, Debug, PartialEq)]
pub enum CellItem {
    One(Cell),
    Range(Cell, Cell, Span),
}

impl CellItem {
    pub fn span(&self) -> Span {
        match self {
            CellItem::One(c) => c.span,
            CellItem::Range(_, _, s) => *s,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SensorKind {
    Binary,
    Precise,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Direction {
    North,
    South,
    East,
    West,
}

/// The kind of observer (semantics.md §3b).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Observer {
    /// One symbol per move (§3): the observer knows how many moves were made.
    #[default]
    Clock,
    /// A symbol only when the observation of the state changes.
    Changes,
    /// A symbol only when some sensor or camera detects the robot (gridworlds).
    Events,
}

impl Observer {
    pub fn as_str(self) -> &'static str {
        match self {
            Observer::Clock => "clock",
            Observer::Changes => "changes",
            Observer::Events => "events",
        }
    }
}

/// Which noise a sensor or camera clause gives (semantics.md §3c).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoiseKind {
    /// `miss P`: a covered robot goes unseen with probability `P`.
    Miss,
    /// `false P`: a binary sensor reads `true` where the robot is not, with probability `P`.
    FalseAlarm,
}

impl NoiseKind {
    pub fn as_str(self) -> &'static str {
        match self {
            NoiseKind::Miss => "miss",
            NoiseKind::FalseAlarm => "false",
        }
    }
}

/// One noise clause of a sensor or drone: `miss 0.1` or `false 1/50`.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseItem {
    pub kind: NoiseKind,
    /// The word `miss` or `false`.
    pub keyword: Span,
    pub prob: Prob,
}

impl NoiseItem {
    /// The whole clause.
    pub fn span(&self) -> Span {
        self.keyword.join(self.prob.span)
    }
}

/// One row of an explicit scenario's `noise { STATE -> STATE: P, ... }`: entering `state`
/// emits the class of each listed state with its probability.
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseRow {
    pub state: Ident,
    pub classes: Vec<Weighted<Ident>>,
    pub span: Span,
}

/// One observation class of an explicit scenario; `silent` is where `silent` was written.
#[derive(Clone, Debug, PartialEq)]
pub struct ObsClass {
    pub silent: Option<Span>,
    pub states: Vec<Ident>,
}

#[derive(Clone, Debug, PartialEq)]
pub enum DeclKind {
    States(Vec<Ident>),
    Actions(Vec<Ident>),
    Initial(Vec<Weighted<Ident>>),
    Transitions(Vec<TransitionRow>),
    Label {
        name: Ident,
        states: Vec<Ident>,
    },
    Observe(Vec<ObsClass>),
    /// `noise { ... }`: per state, the observation classes emitted on entering it.
    Noise(Vec<NoiseRow>),
    Observer(Observer),
    StartState(Ident),
    StopAction(Ident),
    Grid {
        width: u64,
        height: u64,
    },
    Walls(Vec<CellItem>),
    Alarms(Vec<CellItem>),
    Slip(Prob),
    Start(Vec<Weighted<Cell>>),
    Region {
        name: Ident,
        cells: Vec<CellItem>,
    },
    Sensor {
        name: Ident,
        kind: SensorKind,
        cells: Vec<CellItem>,
        noise: Vec<NoiseItem>,
    },
    Drone {
        name: Ident,
        route: Vec<Cell>,
        move_prob: Prob,
        camera: Vec<(Direction, Span)>,
        noise: Vec<NoiseItem>,
    },
    Variant {
        name: Ident,
        items: Vec<VariantItem>,
    },
    Task(Formula),
    Secret(Formula),
    Objective(Objective),
    Thresholds(Vec<Prob>),
    /// `candidate sensor ... cost N` or `candidate drone ... cost N` (semantics.md §7): a
    /// sensor or drone the defender may deploy. `decl` is the sensor or drone as written
    /// after `candidate`; `cost` is `None` when left out (it then costs 1).
    Candidate {
        decl: Box<Decl>,
        cost: Option<Count>,
    },
    /// `budget N`: what the defender may spend on candidates.
    Budget(Count),
    /// `model FORMAT "PATH" KIND "PATH" ...`: the MDP read from files.
    Model {
        format: Ident,
        path: PathLit,
        files: Vec<(Ident, PathLit)>,
    },
}

/// A whole number as written (a cost, a budget).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Count {
    pub value: u64,
    pub span: Span,
}

/// A quoted file name; the span covers the quotes.
#[derive(Clone, Debug, PartialEq)]
pub struct PathLit {
    pub value: String,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Decl {
    pub kind: DeclKind,
    /// The whole declaration.
    pub span: Span,
    /// The leading keyword alone.
    pub keyword: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum VariantItem {
    Without(Vec<Ident>),
    Decl(Decl),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    pub name: Ident,
    pub decls: Vec<Decl>,
}

/// An LTLf formula as written (semantics.md §2).
#[derive(Clone, Debug, PartialEq)]
pub struct Formula {
    pub kind: FormulaKind,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum FormulaKind {
    True,
    False,
    Last,
    Atom(String),
    Not(Box<Formula>),
    Next(Box<Formula>),
    WeakNext(Box<Formula>),
    Eventually(Box<Formula>),
    Always(Box<Formula>),
    And(Box<Formula>, Box<Formula>),
    Or(Box<Formula>, Box<Formula>),
    Implies(Box<Formula>, Box<Formula>),
    Iff(Box<Formula>, Box<Formula>),
    Until(Box<Formula>, Box<Formula>),
    Release(Box<Formula>, Box<Formula>),
}

impl Formula {
    /// Calls `f` on every atom occurrence, left to right.
    /// Iterative (an explicit stack), so that no formula depth can overflow the call stack.
    pub fn for_each_atom<'a>(&'a self, f: &mut impl FnMut(&'a str, Span)) {
        use FormulaKind::*;
        let mut stack = vec![self];
        while let Some(g) = stack.pop() {
            match &g.kind {
                True | False | Last => {}
                Atom(a) => f(a, g.span),
                Not(x) | Next(x) | WeakNext(x) | Eventually(x) | Always(x) => stack.push(x),
                And(a, b) | Or(a, b) | Implies(a, b) | Iff(a, b) | Until(a, b) | Release(a, b) => {
                    stack.push(b);
                    stack.push(a);
                }
            }
        }
    }
}

impl std::fmt::Display for Formula {
    /// Fully parenthesised, so that precedence is visible (used by tests and `opq ltlf`).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        use FormulaKind::*;
        match &self.kind {
            True => write!(f, "true"),
            False => write!(f, "false"),
            Last => write!(f, "last"),
            Atom(a) => write!(f, "{a}"),
            Not(x) => write!(f, "!{x}"),
            Next(x) => write!(f, "X {x}"),
            WeakNext(x) => write!(f, "WX {x}"),
            Eventually(x) => write!(f, "F {x}"),
            Always(x) => write!(f, "G {x}"),
            And(a, b) => write!(f, "({a} & {b})"),
            Or(a, b) => write!(f, "({a} | {b})"),
            Implies(a, b) => write!(f, "({a} -> {b})"),
            Iff(a, b) => write!(f, "({a} <-> {b})"),
            Until(a, b) => write!(f, "({a} U {b})"),
            Release(a, b) => write!(f, "({a} R {b})"),
        }
    }
}
