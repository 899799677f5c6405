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
            /// The code named `s`, with or without its `opq::` prefix.
            pub fn named(s: &str) -> Option<Code> {
                let s = s.strip_prefix("opq::").unwrap_or(s);
                Code::ALL.iter().copied().find(|c| c.as_str().strip_prefix("opq::") == Some(s))
            }
        }
    };
}

codes! {
    Syntax => "opq::syntax",
        "The file does not follow the grammar of the .opq language. The message says what was expected at the marked place and what was found instead. Every file starts with `scenario NAME`; each declaration then starts with a keyword such as `states`, `transitions`, `grid`, `task` or `secret`.";
    Keyword => "opq::keyword",
        "A reserved word stands where a name was expected. Keywords (for example `task`, `start`, `route`, `north`, and the operators `X`, `F`, `G`, `U`, `R`) cannot name a state, action, label, region, sensor, drone or variant; rename it, e.g. `start` to `home`.";
    UnknownName => "opq::unknown-name",
        "A name is used that was never declared. States, actions and labels must be declared (`states`, `actions`, `label`) before transitions, labels and observation classes may use them. Declare the name, or fix its spelling: the help line suggests the closest declared name.";
    DuplicateName => "opq::duplicate-name",
        "The same name is declared twice in one namespace. States, actions, propositions (state names, labels, regions), sensors and drones, and variants each form a namespace; every name is declared once in its namespace. The start state and stop action names (`start`, `stop` unless set with `start_state`, `stop_action`) must not clash with a state or action either.";
    DuplicateDecl => "opq::duplicate-declaration",
        "A declaration that may appear only once appears twice. `task`, `secret`, `objective`, `thresholds`, `initial`, `observe`, `grid`, `walls`, `alarms`, `slip`, `start`, `start_state` and `stop_action` are singletons: keep one of them (a variant may replace them instead).";
    DuplicateRow => "opq::duplicate-transition",
        "A transition is given twice. Either a state and action have two rows, or one row lists the same successor twice. Merge them into one row that lists each successor once with its total probability.";
    Missing => "opq::missing-declaration",
        "A required declaration is missing. An explicit scenario needs `states`, `initial`, `transitions` and `observe`; a gridworld needs `grid` and `start`; both need `task` and `secret`. The message names the one that is missing.";
    ProbabilityRange => "opq::probability-range",
        "A probability lies outside [0, 1]. Transition and initial weights, slip and move probabilities, and thresholds are probabilities: write numbers like `0.25` or fractions like `1/4`.";
    ProbabilitySum => "opq::probability-sum",
        "A distribution does not sum to 1. The successors of a transition row, the `initial` states and the `start` cells must sum to 1 within 1e-9. Fix the numbers, or leave exactly one probability out: it then takes the rest.";
    ObservationPartition => "opq::observation-partition",
        "The observation classes do not partition the states. In `observe { s1 | s2 s3 }` every state must appear in exactly one class: none left out, none in two classes. A class may hold a single state.";
    UnknownProposition => "opq::unknown-proposition",
        "A task or secret formula names a proposition the scenario does not define. In an explicit scenario every state name and every label is a proposition; in a gridworld every region and the built-in `alarm`. Declare a label or region, or fix the spelling.";
    FormulaTooLarge => "opq::formula-too-large",
        "A formula mentions more than 16 distinct propositions. Its automaton reads one letter per set of propositions, 2^n letters for n of them. Group propositions under one label or region, or split the formula.";
    MixedScenario => "opq::mixed-scenario",
        "A declaration of the other kind of scenario was found. A scenario is either explicit (`states`, `actions`, `transitions`, `label`, `observe`) or a gridworld (`grid`, `walls`, `alarms`, `slip`, `start`, `region`, `sensor`, `drone`, `variant`); a file with `grid` is a gridworld. Remove the declaration, or rewrite it in the scenario's own terms.";
    Grid => "opq::grid",
        "A gridworld declaration does not fit the grid. Causes: a cell outside the grid, a wall cell used as a region, alarm, start, sensor or route cell, a range whose end comes before its start, a range that mixes numbers and (row, col), a drone route whose consecutive cells are not neighbours, or an unsupported grid size. Cells are numbered row by row from 0 at the top left, or written `(row, col)`.";
    Objective => "opq::objective",
        "No objective was given. Write `objective opacity` (keep the secret hidden) or `objective transparency` (reveal it) in the file, or pass `--objective` on the command line.";
    Threshold => "opq::threshold",
        "No task threshold was given. Write `thresholds 0.4 0.6` in the file (one policy is computed per threshold), or pass `--threshold 0.5` on the command line.";
    Infeasible => "opq::infeasible",
        "No policy satisfies the task with the requested probability. The message states the largest achievable task probability; lower the threshold to at most that, or make the task easier to reach.";
    Solver => "opq::solver",
        "The LP solver failed or its solution did not verify. Either it did not reach an optimal solution, or the flow residuals, the task bound, or the value recomputed from the policy disagree by more than 1e-6. This is a bug or a numerically hard instance: please report it with the scenario.";
    Variant => "opq::variant",
        "A variant is wrong or missing. The requested variant does not exist, `without` names a region, sensor or drone the base scenario does not have, or a variant declares a grid or another variant. `opq check --variant NAME` checks one variant.";
    Policy => "opq::policy",
        "A policy file does not fit the scenario. It names an unknown state or action, its probabilities do not sum to 1, or the policy reaches a state it does not cover.";
    Simulation => "opq::simulation",
        "A simulation of a policy disagrees with its computed values. Either the frequency of opaque (or transparent) runs or of task runs differs from the LP's value by more than 4 standard errors, or the independent judges of a run (the observer's estimate, the direct LTLf evaluation) disagree with the automata. Beyond 4 standard errors this is a bug, not bad luck: please report it with the scenario, the seed and the number of runs.";
    UnusedLabel => "opq::unused-label",
        "Warning: a label that no formula uses. A `label NAME = STATES` only matters through the task or secret formulas (of the scenario or of a variant); use it there, or remove it.";
    UnusedRegion => "opq::unused-region",
        "Warning: a region that no formula uses. A `region NAME = CELLS` only matters through the task or secret formulas (of the scenario or of a variant); use it there, or remove it.";
    UnusedSensor => "opq::unused-sensor",
        "Warning: a sensor or drone that tells the observer nothing. It repeats another sensor or drone exactly (same kind and coverage; or same route and camera, moving deterministically), or it is a binary sensor that covers every open cell and so always reads `on`. Remove it, or change what it covers.";
    NoObserver => "opq::no-observer",
        "Warning: a gridworld with no sensor and no drone. The observer then sees only time passing, so every policy has the same opacity; declare `sensor NAME binary covers CELLS` or `drone NAME route CELLS move P`.";
    Unreachable => "opq::unreachable-state",
        "Warning: a state that no transition and no initial weight reaches. It cannot influence any result; remove it, or add a transition into it.";
    TrivialThreshold => "opq::trivial-threshold",
        "Warning: a task threshold of 0 constrains nothing. The policy for it is the unconstrained optimum of the objective; remove the threshold unless that is what you want.";
    UnsatisfiableSecret => "opq::unsatisfiable-secret",
        "Warning: a secret that no play can satisfy. Its automaton reaches no accepting state over the propositions that actually hold together in some state, so the secret's probability is 0 for every policy: opacity and transparency are then trivial. Check the formula (for example `F (a & b)` where `a` and `b` never hold in the same state).";
    CertainTask => "opq::certain-task",
        "Warning: a task that every play satisfies. Its automaton accepts every non-empty trace over the propositions that actually hold, so every threshold is met by every policy; the thresholds then constrain nothing. Check the formula (for example `G true` or `F a | !a`).";
    Observer => "opq::observer",
        "The observer does not fit the scenario. `observer events` reports a move only when a sensor or a drone camera detects the robot, so it needs a gridworld; an explicit scenario has observation classes instead: use `observer clock` or `observer changes`, and mark the classes the observer cannot see with `silent`, as in `observe { s1 | s2 s3 | silent s4 }`.";
    IneffectiveSilent => "opq::silent-no-effect",
        "Warning: a silent observation class that changes nothing. Under `observer changes` a move into a state of the same class emits nothing already; when every move into the class comes from the class itself, declaring it `silent` changes no observation word. Remove `silent`, or use `observer clock` if the class should be silent only there.";
    TrivialObserver => "opq::trivial-observer",
        "Warning: every play is opaque, or every play is transparent, whatever the policy. So every policy has the same value under this observer and the objective decides nothing. The message gives the reason: for example no move is ever observed, or the secret has one outcome on every play, or the observer tells the outcome from every observation word. Choose another observer (`observer clock | changes | events`), other sensors or another secret.";
    Noise => "opq::noise",
        "A noisy sensor, camera or observation is declared wrongly (semantics.md §3c). `miss P` gives the probability that a covered robot goes unseen, `false P` (binary sensors only) that a binary sensor reads `on` where the robot is not; each is given at most once, and a precise sensor or a camera has no false alarms (it would have to invent a cell). A miss of 1 makes the sensor blind: remove it instead. Noise cannot be combined with `observer changes`, whose memory would have to include the last reading drawn: use `observer clock` or `observer events`. In an explicit scenario, `noise { s -> t: P, ... }` gives each state at most one row, and lists each observation class at most once (a state stands for its class).";
    UninformativeNoise => "opq::uninformative-noise",
        "Warning: a noisy reading that tells the observer nothing. The observer knows which readings are possible, not only the truth (semantics.md §3c): a binary sensor that both misses and raises false alarms can read `on` and `off` wherever the robot is, so none of its readings rules anything out, whatever the rates; likewise an observation class that every state may emit. Keep only one kind of noise (a sensor that only misses still proves presence when it reads `on`; one that only raises false alarms proves absence when it reads `off`), or remove the sensor.";
    Io => "opq::io",
        "A file could not be read or written. The message gives the path and the operating system's reason; check the path and its permissions.";
    ImportOutside => "opq::import-outside",
        "An imported file lies outside the folders imports may come from. A scenario's `model prism \"m.tra\" ...` reads files from the scenario's own folder and below, once `..` and symbolic links are resolved, so that a scenario from elsewhere cannot make opq read (and quote) any file on the machine. Move the file next to the scenario, or allow its folder explicitly: `--import-dir DIR` on the command line (repeatable), or the language server's `importDirs` initialization option in an editor.";
    NotAFile => "opq::not-a-file",
        "An imported path is not a regular file. opq reads imported models only from regular files: a FIFO could block it forever, a device (`/dev/zero`, `/dev/stdin`) never ends or belongs to someone else, a folder holds no model. The file's type is checked on the opened file, which is opened without blocking. Copy the data into a regular file and import that.";
    Nesting => "opq::nesting",
        "A formula is nested too deeply. opq reads formulas nested up to 1000 levels: parentheses, unary operators (`! X WX F G`) and chains of binary operators (`a -> b -> ...`, `a U b U ...`) each add a level. Deeper formulas are refused rather than risking the stack; factor the formula, for example with a label or region for a repeated part, or write a long conjunction with fewer levels of nesting.";
    Limit => "opq::limit",
        "A stage of the compiler would build more than its size limit. Before lowering a grid with drones, during the subset construction of the opaque-observation DFA, while building the product MDP and before the LP, opq estimates or counts what it builds and stops at `--max-states N` states, with at most 64 entries per state in its largest tables (a formula's own DFA stops at 2 transitions and 2 construction steps per state of the limit). The default limit follows the machine's memory: one state per KiB of half of it (its RAM, or its cgroup's limit if lower), and never below 2000000; `opq compile --help` shows it. `--solver clarabel` counts the LDL factor of its KKT matrix under clarabel's own ordering before the solve and refuses one of more than 64 entries per state of the limit: on large cyclic products that factor is far bigger than the LP, and the default solver builds none. It also stops, with this code, when the memory for a table cannot be allocated. Input files are bounded the same way before they are read: a scenario of more than 64 MiB, an imported model file or a policy file of more than 256 MiB is refused (`--max-input-bytes N` sets the limit of every input file), as is a policy file with more results or rows than the scenario can use. `opq simulate` makes at most 100000000 runs in all (`--runs` per policy times the policies) unless `--max-runs N` allows more. The message gives the estimate, the limit and the declarations that drive the size. Shrink those (fewer precise sensors, shorter drone routes, a smaller grid or secret region), or raise the limit with `--max-states N` if the machine has the memory.";
    SolverFallback => "opq::solver-fallback",
        "Warning: the exact solver failed, so clarabel solved the LP instead. The default solver (policy iteration) could not solve this LP; clarabel's interior-point method did, and its answer passed the same checks (flow residuals, task bound, the policy evaluated on the full product). The result is right, only slower and more randomized; please report the scenario, since the exact route should not fail.";
    Import => "opq::import",
        "An imported model file is malformed. `model prism \"m.tra\" labels \"m.lab\"` reads PRISM's explicit files: the message gives the file, line and column and what was expected there (the manual's appendix \"Explicit Model Files\" defines the formats). Also: an unknown format or file kind, no or several states labelled `init` without an `initial` file, two choices of a state with the same action.";
    Export => "opq::export",
        "An export cannot be written as asked. A drawing (`--to dot`) is refused past its size cap (`--max-dot-states`), and the LP and the induced chain are written for exactly one threshold (`--threshold EPS`).";
    Design => "opq::design",
        "The defender's design problem (`opq design`) is wrong or trivial. A scenario marks sensors and drones it may deploy with `candidate`, each with a whole-number `cost` (1 when left out), and gives a `budget`: every set of candidates whose costs sum to at most the budget is a design. Errors: candidates but no budget (write `budget 3` or pass `--budget 3`), a budget that no candidate fits, candidates in an explicit scenario. Warnings: a candidate that costs more than the whole budget, a candidate that can never change what the observer sees, a budget without candidates. `opq compile` ignores candidates (it deploys the fixed sensors and drones only) and says so.";
    Render => "opq::render",
        "A picture could not be made. The output file's extension names no format `opq render` writes (`.svg`, `.png`, `.dot` for explicit scenarios), the grid is too large to draw, or Graphviz's `dot`, which draws explicit scenarios, is not installed.";
    Cancelled => "opq::cancelled",
        "A compile was stopped by its caller before it finished. The library API (and the Python package, on Ctrl-C) asks whether to go on between the stages of the compiler and inside its long loops (each batch of the bisimulation quotient's splits, every round of policy iteration, every clarabel iteration, every split of the trade-off curve); once told to stop, it returns this error and nothing else. Compile again to get the result.";
}

impl Code {
    /// What `opq explain CODE` prints: the code, then its explanation filled to
    /// [`crate::wrap::WIDTH`] columns.
    pub fn page(self) -> String {
        format!("{}\n\n{}", self.as_str(), crate::wrap::words(self.explain(), "", ""))
    }

    /// What `opq explain` prints: each code with the first sentence of its explanation,
    /// a longer sentence going on under the first.
    pub fn list() -> String {
        let w = Code::ALL.iter().map(|c| c.as_str().len()).max().unwrap_or(0) + 1;
        let mut s = String::new();
        for c in Code::ALL {
            let first = c.explain().split(". ").next().unwrap_or("");
            s.push_str(&crate::wrap::words(first, &format!("{:<w$}", c.as_str()), &" ".repeat(w)));
        }
        s
    }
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

/// Whether a character must not reach a terminal as it is: control characters (except
/// newline and tab; a carriage return only before a newline) and the bidirectional
/// overrides that can make displayed source differ from the real one.
fn is_hostile(c: char, next: Option<char>) -> bool {
    match c {
        '\n' | '\t' => false,
        '\r' => next != Some('\n'),
        '\u{202a}'..='\u{202e}' | '\u{2066}'..='\u{2069}' => true,
        c => c.is_control(),
    }
}

/// `s` with every hostile character (see [`is_hostile`]) written as a Rust escape such
/// as `\u{1b}`, so that a diagnostic cannot retitle or clear the terminal.
pub fn escape_controls(s: &str) -> std::borrow::Cow<'_, str> {
    escape_with_map(s).0
}

/// The escaped text and, for each escaped character, its byte offset in `s` and the
/// bytes the escaping added up to and including it (for moving spans).
fn escape_with_map(s: &str) -> (std::borrow::Cow<'_, str>, Vec<(usize, usize)>) {
    let mut chars = s.char_indices().peekable();
    let mut out: Option<String> = None;
    let mut map = Vec::new();
    let mut added = 0;
    while let Some((i, c)) = chars.next() {
        let next = chars.peek().map(|&(_, n)| n);
        if is_hostile(c, next) {
            let o = out.get_or_insert_with(|| s[..i].to_string());
            let e = format!("\\u{{{:x}}}", c as u32);
            added += e.len() - c.len_utf8();
            map.push((i, added));
            o.push_str(&e);
        } else if let Some(o) = out.as_mut() {
            o.push(c);
        }
    }
    match out {
        Some(o) => (std::borrow::Cow::Owned(o), map),
        None => (std::borrow::Cow::Borrowed(s), map),
    }
}

/// Renders diagnostics as miette reports, one after another. Control characters of the
/// source, the file name and the messages are escaped (see [`escape_controls`]).
pub fn render(diags: &[Diagnostic], file_name: &str, source: &str, style: Style) -> String {
    // Only a snippet needs the source: when none is drawn (every span is on a line too
    // long to draw), a source of megabytes is not escaped for nothing.
    let draws = diags.iter().flat_map(|d| d.primary.iter().chain(&d.secondary)).any(|(s, _)| !on_long_line(source, s));
    let (shown, map) = if draws { escape_with_map(source) } else { (std::borrow::Cow::Borrowed(""), Vec::new()) };
    // A byte offset of `source` in `shown`: after the escapes of the characters before it.
    let moved = |off: usize| {
        let k = map.partition_point(|&(at, _)| at < off);
        off + if k == 0 { 0 } else { map[k - 1].1 }
    };
    let move_span = |s: Span| {
        let start = s.start.min(source.len());
        Span::new(moved(start), moved(s.end.min(source.len()).max(start)))
    };
    let clean = |t: &str| escape_controls(t).into_owned();
    let named = miette::NamedSource::new(clean(file_name), shown.into_owned());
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
        // miette cannot draw a snippet of a very long line (it pads with the column as a
        // width, which panics past 65535); say where instead of drawing it.
        let long = |s: &Span| on_long_line(source, s);
        let placed;
        let d = if d.primary.iter().chain(&d.secondary).any(|(s, _)| long(s)) {
            let at = |s: &Span| {
                let start = s.start.min(source.len());
                let line = source[..start].matches('\n').count() + 1;
                let col = source[source[..start].rfind('\n').map_or(0, |i| i + 1)..start].chars().count() + 1;
                format!("{file_name}:{line}:{col}")
            };
            let mut plain = Diagnostic { primary: None, secondary: Vec::new(), ..d.clone() };
            for (s, label) in d.primary.iter().chain(&d.secondary) {
                plain.message.push_str(&format!("\n  at {}: {label}", at(s)));
            }
            placed = plain;
            &placed
        } else {
            d
        };
        let escaped = Diagnostic {
            message: clean(&d.message),
            primary: d.primary.as_ref().map(|(s, l)| (move_span(*s), clean(l))),
            secondary: d.secondary.iter().map(|(s, l)| (move_span(*s), clean(l))).collect(),
            help: d.help.as_deref().map(clean),
            ..d.clone()
        };
        let r = Rendered { diag: &escaped, source: &named };
        // Writing into a String cannot fail.
        let _ = handler.render_report(&mut out, &r);
    }
    out
}

/// Whether the span starts on a line too long to draw (see [`MAX_SNIPPET_LINE`]).
fn on_long_line(source: &str, s: &Span) -> bool {
    let start = s.start.min(source.len());
    let line_start = source[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = source[start..].find('\n').map_or(source.len(), |i| start + i);
    line_end - line_start > MAX_SNIPPET_LINE
}

/// Lines longer than this (in bytes) are not drawn in a report.
const MAX_SNIPPET_LINE: usize = 2000;

/// The most characters of a quoted excerpt (see [`excerpt`]).
pub const EXCERPT_CHARS: usize = 60;

/// `s` as a diagnostic may quote it: at most [`EXCERPT_CHARS`] characters (then `…`),
/// control characters escaped, tabs too (a message is one line; only a source snippet,
/// which the renderer lays out, may keep its tabs). Whatever a file holds, a message
/// shows only this much.
pub fn excerpt(s: &str) -> String {
    let mut cut = s.char_indices().nth(EXCERPT_CHARS).map_or(s, |(i, _)| &s[..i]).to_string();
    if cut.len() < s.len() {
        cut.push('…');
    }
    escape_controls(&cut).replace('\t', "\\t")
}

/// Names longer than this (in characters) get no suggestion: nobody mistypes them.
const SUGGEST_MAX_CHARS: usize = 64;
/// At most this many candidates are compared, so a suggestion costs the same however
/// many names a file declares.
const SUGGEST_MAX_CANDIDATES: usize = 10_000;

/// The closest candidate by edit distance, for "did you mean" help lines. Bounded: long
/// names get none, only the first [`SUGGEST_MAX_CANDIDATES`] candidates of a plausible
/// length are compared, and each comparison is of at most [`SUGGEST_MAX_CHARS`] chars.
pub fn suggest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    if name.len() > 4 * SUGGEST_MAX_CHARS || name.chars().count() > SUGGEST_MAX_CHARS {
        return None;
    }
    let name: Vec<char> = name.chars().collect();
    let limit = (name.len() / 3).max(1);
    candidates
        .into_iter()
        .take(SUGGEST_MAX_CANDIDATES)
        // A candidate whose length differs by more than the limit cannot be close.
        .filter(|c| c.len() <= 4 * (name.len() + limit) && c.chars().count().abs_diff(name.len()) <= limit)
        .map(|c| (edit_distance(&name, c), c))
        .filter(|(d, _)| *d <= limit)
        .min_by_key(|(d, c)| (*d, *c))
        .map(|(_, c)| c)
}

fn edit_distance(a: &[char], b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.iter().enumerate() {
        cur[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            cur[j + 1] = (prev[j] + usize::from(ca != cb)).min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

// ------------------------------------------------------------------ JSON for programs

/// A diagnostic as one line of JSON (no newline), for programs (`opq check --format
/// json`, and any command's diagnostics under `--format json`), in the manner of rustc's
/// `--error-format=json`: one object per diagnostic, one per line.
///
/// `{"code", "severity" ("error" | "warning"), "message", "file", "spans": [{"start",
/// "end" (byte offsets, end exclusive), "line", "column", "end_line", "end_column"
/// (1-based; columns count characters), "label", "primary"}], "help" (string or null)}`.
/// The primary span comes first; a diagnostic with no place in the file has no spans.
/// A span past the end of `source` is clamped to it. Strings are JSON-escaped, so
/// control characters cannot reach a terminal through it.
pub fn json(d: &Diagnostic, file: &str, source: &str) -> String {
    let spans: Vec<serde_json::Value> = d
        .primary
        .iter()
        .map(|p| (p, true))
        .chain(d.secondary.iter().map(|s| (s, false)))
        .map(|((span, label), primary)| {
            let start = floor_char_boundary(source, span.start);
            let end = floor_char_boundary(source, span.end.max(start));
            let (line, column) = line_column(source, start);
            let (end_line, end_column) = line_column(source, end);
            serde_json::json!({
                "start": start,
                "end": end,
                "line": line,
                "column": column,
                "end_line": end_line,
                "end_column": end_column,
                "label": label,
                "primary": primary,
            })
        })
        .collect();
    let v = serde_json::json!({
        "code": d.code.as_str(),
        "severity": match d.severity { Severity::Error => "error", Severity::Warning => "warning" },
        "message": d.message,
        "file": file,
        "spans": spans,
        "help": d.help,
    });
    v.to_string()
}

/// The largest char boundary of `s` at or before `i` (clamped to `s.len()`).
fn floor_char_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

/// The 1-based line and column (in characters) of byte offset `at`, a char boundary.
fn line_column(source: &str, at: usize) -> (usize, usize) {
    let before = &source[..at];
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (before.bytes().filter(|&b| b == b'\n').count() + 1, before[line_start..].chars().count() + 1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn very_long_lines_are_not_drawn() {
        let source = format!("states {}\n", "s ".repeat(40_000));
        let d =
            Diagnostic::warning(Code::Unreachable, "state `s` is never reached").at(Span::new(70_001, 70_002), "here");
        let out = render(&[d], "f.opq", &source, Style::PLAIN);
        assert!(out.contains("state `s` is never reached") && out.contains("at f.opq:1:70002: here"), "{out}");
    }

    #[test]
    fn control_characters_are_escaped_and_spans_follow() {
        assert_eq!(
            escape_controls("a\u{1b}]0;x\u{7}b\r\n\tc\rd\u{202e}"),
            "a\\u{1b}]0;x\\u{7}b\r\n\tc\\u{d}d\\u{202e}"
        );
        assert!(matches!(escape_controls("plain\n"), std::borrow::Cow::Borrowed(_)));
        let source = "scenario \u{1b}[2J\u{1b}]0;owned\u{7}\nstates a a\n";
        let second = source.rfind('a').unwrap();
        let d = Diagnostic::error(Code::DuplicateName, "state `a\u{1b}[2J` is declared twice")
            .at(Span::new(second, second + 1), "declared again \u{7}here")
            .help("rename\u{1b}");
        let out = render(&[d], "f\u{1b}.opq", source, Style::PLAIN);
        assert!(!out.chars().any(|c| c.is_control() && c != '\n'), "{out:?}");
        assert!(out.contains("scenario \\u{1b}[2J\\u{1b}]0;owned\\u{7}"), "{out}");
        assert!(out.contains("declared again \\u{7}here") && out.contains("f\\u{1b}.opq"), "{out}");
        // The label still points at the second `a` of line 2.
        let line = out.lines().find(|l| l.contains("states a a")).unwrap();
        let mark = out.lines().skip_while(|l| !l.contains("states a a")).nth(1).unwrap();
        assert_eq!(mark.rfind(['^', '|']), line.rfind('a'), "{out}");
    }

    #[test]
    fn suggestions_are_bounded() {
        assert_eq!(suggest("stat", ["state", "stop"]), Some("state"));
        assert_eq!(suggest("zzzz", ["state"]), None);
        let long = "x".repeat(10_000);
        assert_eq!(suggest(&long, [long.as_str()]), None);
        let many: Vec<String> = (0..50_000).map(|i| format!("name{i}")).collect();
        assert_eq!(suggest("name4999x", many.iter().map(String::as_str)), Some("name4999"));
    }

    #[test]
    fn excerpts_are_short_and_escaped() {
        assert_eq!(excerpt("ab\u{1b}c"), "ab\\u{1b}c");
        assert_eq!(excerpt("a\tb"), "a\\tb", "a tab in a message would reach the terminal");
        let e = excerpt(&"\0".repeat(1000));
        assert!(e.ends_with('…') && e.len() < 60 * 6 + 4, "{e}");
        assert!(!e.chars().any(|c| c.is_control()));
    }

    #[test]
    fn codes_are_distinct_and_round_trip() {
        for (i, a) in Code::ALL.iter().enumerate() {
            assert!(a.as_str().starts_with("opq::"), "{a}");
            assert_eq!(Code::named(a.as_str()), Some(*a));
            assert_eq!(Code::named(a.as_str().trim_start_matches("opq::")), Some(*a));
            for b in &Code::ALL[i + 1..] {
                assert_ne!(a.as_str(), b.as_str());
            }
        }
    }

    #[test]
    fn every_explanation_starts_with_a_one_line_summary() {
        // `opq explain` lists the text up to the first ". "; it must stand on its own.
        for c in Code::ALL {
            let text = c.explain();
            let first = text.split(". ").next().unwrap_or("");
            assert!(first.len() < text.len(), "{c}: the summary must be followed by details");
            assert!(first.len() <= 80, "{c}: summary too long for one line: {first}");
            assert!(first.chars().next().is_some_and(char::is_uppercase), "{c}: {first}");
            assert!(!first.contains('\n'), "{c}");
        }
    }

    #[test]
    fn json_gives_offsets_lines_and_columns() {
        let src = "a\nbé cd\n";
        // `cd` is bytes 6..8: line 2, columns 4..6 (é is one character, two bytes).
        let d = Diagnostic::error(Code::Syntax, "bad")
            .at(Span::new(6, 8), "here")
            .also(Span::new(0, 1), "first")
            .help("fix it");
        let v: serde_json::Value = serde_json::from_str(&json(&d, "f.opq", src)).unwrap();
        assert_eq!(v["code"], "opq::syntax");
        assert_eq!(v["severity"], "error");
        assert_eq!(v["file"], "f.opq");
        assert_eq!(v["help"], "fix it");
        let s = &v["spans"][0];
        assert_eq!((s["start"].as_u64(), s["end"].as_u64()), (Some(6), Some(8)));
        assert_eq!((s["line"].as_u64(), s["column"].as_u64()), (Some(2), Some(4)));
        assert_eq!((s["end_line"].as_u64(), s["end_column"].as_u64()), (Some(2), Some(6)));
        assert_eq!(s["primary"], true);
        assert_eq!(v["spans"][1]["primary"], false);
        assert_eq!(v["spans"][1]["line"], 1);
        // A span inside a character or past the end is moved to a boundary, never a panic.
        let d = Diagnostic::warning(Code::Syntax, "w").at(Span::new(4, 100), "x");
        let v: serde_json::Value = serde_json::from_str(&json(&d, "f", src)).unwrap();
        assert_eq!(v["spans"][0]["start"], 3);
        assert_eq!(v["spans"][0]["end"].as_u64(), Some(src.len() as u64));
        assert_eq!(v["help"], serde_json::Value::Null);
    }
}
