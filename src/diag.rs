//! The single diagnostic type of the front end and everything after it.
//!
//! Every problem opq reports is a [`Diagnostic`] with a stable [`Code`]; the terminal
//! renders it with miette, `opq explain CODE` prints the code's explanation, and the
//! language server converts the same values. Spans are byte ranges into the source.

use std::fmt;

/// A byte range `[start, end)` into the scenario source.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, PartialOrd, Ord)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Error,
    Warning,
}

macro_rules! codes {
    ($($variant:ident => $code:literal, $explain:literal;)*) => {
        /// Stable diagnostic codes. The string form never changes once released.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
        pub enum Code { $($variant),* }
        impl Code {
            pub const ALL: &'static [Code] = &[$(Code::$variant),*];
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$variant => $code),* }
            }
            /// One paragraph: what the code means and how to fix it.
            pub fn explain(self) -> &'static str {
                match self { $(Code::$variant => $explain),* }
            }
            pub fn from_str(s: &str) -> Option<Code> {
                let s = s.strip_prefix("opq::").unwrap_or(s);
                Code::ALL.iter().copied().find(|c| c.as_str().strip_prefix("opq::") == Some(s))
            }
        }
    };
}

codes! {
    Syntax => "opq::syntax",
        "The file does not follow the grammar of the .opq language. The message says what was expected at the marked place; a declaration starts with a keyword such as `states`, `transitions`, `task`.";
    Keyword => "opq::keyword",
        "A keyword (for example `task`, `F`, `U`, `north`) stands where a name was expected. Keywords are reserved; rename the state, action, region, sensor or drone.";
    UnknownName => "opq::unknown-name",
        "A name is used that was never declared: a state, an action, a label, a region, a sensor or a drone. Declare it, or fix the spelling (the help line suggests the closest declared name).";
    DuplicateName => "opq::duplicate-name",
        "The same name is declared twice in one namespace (states, actions, propositions, sensors and drones). Each name must be declared once.";
    DuplicateDecl => "opq::duplicate-declaration",
        "A declaration that may appear only once (for example `task`, `secret`, `initial`, `observe`, `grid`) appears twice. Keep one.";
    DuplicateRow => "opq::duplicate-transition",
        "The same state and action have two transition rows, or the same successor appears twice in one row. Merge them into one row with one probability per successor.";
    Missing => "opq::missing-declaration",
        "A scenario needs a model (states and transitions, or a grid), an initial state, an observer, a task and a secret. The message names the declaration that is missing.";
    ProbabilityRange => "opq::probability-range",
        "A probability (a transition or initial weight, a slip or move probability, a threshold) lies outside [0, 1]. Probabilities are numbers like 0.25 or fractions like 1/4.";
    ProbabilitySum => "opq::probability-sum",
        "The successors of a transition row (or the initial distribution) do not sum to 1 within 1e-9. Fix the numbers, or leave exactly one probability out: it then takes the rest.";
    ObservationPartition => "opq::observation-partition",
        "The observation classes of an explicit scenario must partition the states: every state in exactly one class.";
    UnknownProposition => "opq::unknown-proposition",
        "A task or secret formula names an atomic proposition that the scenario does not define. In an explicit scenario every state name and every label is a proposition; in a gridworld, every region and `alarm`.";
    FormulaTooLarge => "opq::formula-too-large",
        "A formula mentions too many distinct propositions for its automaton's alphabet (at most 16). Split the formula, or group propositions into a label or region.";
    MixedScenario => "opq::mixed-scenario",
        "A scenario is either explicit (states, actions, transitions, observe) or a gridworld (grid, walls, sensors, drones). This declaration belongs to the other kind.";
    Grid => "opq::grid",
        "A gridworld declaration is inconsistent: a cell outside the grid, a wall that is also used as a region, start or route cell, a sensor covering a wall, a route that is not a path of neighbouring cells, or an empty set.";
    Objective => "opq::objective",
        "No objective was given: write `objective opacity` or `objective transparency` in the file, or pass `--objective`.";
    Threshold => "opq::threshold",
        "No task threshold was given: write `thresholds 0.4 0.6` in the file, or pass `--threshold`.";
    Infeasible => "opq::infeasible",
        "No policy satisfies the task with the requested probability. The message states the largest achievable task probability; lower the threshold to at most that.";
    Solver => "opq::solver",
        "The LP solver did not reach an optimal solution, or its solution failed verification (flow residuals, the task bound, or the value recomputed from the policy disagree by more than 1e-6). This is a bug or a numerically hard instance; please report it with the scenario.";
    Variant => "opq::variant",
        "A variant names something the base scenario does not have, or the requested variant does not exist.";
    Policy => "opq::policy",
        "A policy file does not fit the scenario: an unknown state or action, probabilities that do not sum to 1, or a state the policy reaches but does not cover.";
    UnusedDeclaration => "opq::unused",
        "Warning: something is declared but nothing uses it (a label or region no formula mentions, a sensor or drone that observes nothing new).";
    Unreachable => "opq::unreachable-state",
        "Warning: a state that no transition and no initial weight reaches. It cannot influence any result.";
    TrivialThreshold => "opq::trivial-threshold",
        "Warning: a threshold of 0 constrains nothing; the result is the unconstrained optimum.";
    Io => "opq::io",
        "A file could not be read or written.";
}

impl fmt::Display for Code {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// One problem found in a scenario (or later in the pipeline).
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnostic {
    pub code: Code,
    pub severity: Severity,
    pub message: String,
    /// The primary location and its label; `None` for problems with no place in the file
    /// (a threshold given on the command line, a solver failure).
    pub primary: Option<(Span, String)>,
    pub secondary: Vec<(Span, String)>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: Code, message: impl Into<String>) -> Self {
        Diagnostic {
            code,
            severity: Severity::Error,
            message: message.into(),
            primary: None,
            secondary: Vec::new(),
            help: None,
        }
    }
    pub fn warning(code: Code, message: impl Into<String>) -> Self {
        Diagnostic { severity: Severity::Warning, ..Diagnostic::error(code, message) }
    }
    pub fn at(mut self, span: Span, label: impl Into<String>) -> Self {
        self.primary = Some((span, label.into()));
        self
    }
    pub fn also(mut self, span: Span, label: impl Into<String>) -> Self {
        self.secondary.push((span, label.into()));
        self
    }
    pub fn help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }
}

/// True when any diagnostic is an error (warnings alone do not stop compilation).
pub fn has_errors(diags: &[Diagnostic]) -> bool {
    diags.iter().any(Diagnostic::is_error)
}

/// Sorts diagnostics by position so a file's errors read top to bottom.
pub fn sort(diags: &mut [Diagnostic]) {
    diags.sort_by_key(|d| (d.primary.as_ref().map(|p| p.0), d.severity));
}

// ------------------------------------------------------------------ rendering with miette

struct Rendered<'a> {
    diag: &'a Diagnostic,
    source: &'a miette::NamedSource<String>,
}

impl fmt::Debug for Rendered<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diag.message)
    }
}
impl fmt::Display for Rendered<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.diag.message)
    }
}
impl std::error::Error for Rendered<'_> {}

impl miette::Diagnostic for Rendered<'_> {
    fn code<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        Some(Box::new(self.diag.code))
    }
    fn severity(&self) -> Option<miette::Severity> {
        Some(match self.diag.severity {
            Severity::Error => miette::Severity::Error,
            Severity::Warning => miette::Severity::Warning,
        })
    }
    fn help<'a>(&'a self) -> Option<Box<dyn fmt::Display + 'a>> {
        self.diag.help.as_ref().map(|h| Box::new(h) as Box<dyn fmt::Display>)
    }
    fn source_code(&self) -> Option<&dyn miette::SourceCode> {
        if self.diag.primary.is_some() || !self.diag.secondary.is_empty() { Some(self.source) } else { None }
    }
    fn labels(&self) -> Option<Box<dyn Iterator<Item = miette::LabeledSpan> + '_>> {
        let len = self.source.inner().len();
        let clamp = move |s: Span| {
            let start = s.start.min(len);
            (start, s.end.min(len).saturating_sub(start))
        };
        let primary = self.diag.primary.iter().map(move |(s, l)| {
            let (o, n) = clamp(*s);
            miette::LabeledSpan::new_primary_with_span(Some(l.clone()), (o, n))
        });
        let secondary = self.diag.secondary.iter().map(move |(s, l)| {
            let (o, n) = clamp(*s);
            miette::LabeledSpan::new_with_span(Some(l.clone()), (o, n))
        });
        Some(Box::new(primary.chain(secondary)))
    }
}

/// How to draw diagnostics: colours only on a terminal; tests use a fixed plain style.
#[derive(Clone, Copy, Debug)]
pub struct Style {
    pub color: bool,
    pub unicode: bool,
    pub width: usize,
}

impl Style {
    /// The deterministic style of snapshot tests: no colour, ASCII art, 100 columns.
    pub const PLAIN: Style = Style { color: false, unicode: false, width: 100 };
}

/// Renders diagnostics as miette reports, one after another.
pub fn render(diags: &[Diagnostic], file_name: &str, source: &str, style: Style) -> String {
    let named = miette::NamedSource::new(file_name, source.to_string());
    let theme = match (style.unicode, style.color) {
        (true, true) => miette::GraphicalTheme::unicode(),
        (true, false) => miette::GraphicalTheme::unicode_nocolor(),
        (false, true) => {
            miette::GraphicalTheme { characters: miette::ThemeCharacters::ascii(), ..miette::GraphicalTheme::unicode() }
        }
        (false, false) => miette::GraphicalTheme::none(),
    };
    let handler = miette::GraphicalReportHandler::new_themed(theme).with_width(style.width).with_links(false);
    let mut out = String::new();
    for d in diags {
        let r = Rendered { diag: d, source: &named };
        // Writing into a String cannot fail.
        let _ = handler.render_report(&mut out, &r);
    }
    out
}

/// The closest candidate by edit distance, for "did you mean" help lines.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let limit = (name.len() / 3).max(1);
    candidates
        .into_iter()
        .map(|c| (edit_distance(name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, *c))
        .map(|(_, c)| c)
}

fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut cur = vec![i + 1; b.len() + 1];
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != *cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        prev = cur;
    }
    prev[b.len()]
}
