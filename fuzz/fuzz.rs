//! A fuzz harness for opq's whole front end, on the stable toolchain.
//!
//! ```sh
//! OPQ_FUZZ_SECS=600 cargo run --release --example fuzz          # ten minutes
//! OPQ_FUZZ_EXECS=1000000 OPQ_FUZZ_SEED=7 cargo run --release --example fuzz
//! ```
//!
//! Inputs are grammar-aware scenarios (explicit MDPs and gridworlds with formulas,
//! variants, deep and wide formulas, big and malformed numbers) and byte mutations of a
//! corpus (`examples/`, `tests/diagnostics/`, `tests/hostile/` and generated inputs). Each
//! runs through parse → check (the base scenario and its variants) → rendered
//! diagnostics (which must hold no control character) → LSP positions and the language
//! server's features (hover, definition, completion, outline at odd positions) and its
//! ranged changes (against the same changes applied plainly), and small
//! ones on through lowering, the product and the LP (`compile`, both solvers now and then,
//! which must agree), the output formats, simulation and exact evaluation. `opq ltlf`'s route (formula → DFA) is fuzzed too,
//! and so are imports (the input's bytes as a `.tra` or `.lab` file, whose diagnostics
//! must quote only an excerpt) and policy files (the input as a policy of the running
//! example, loaded and evaluated).
//!
//! The work runs in a child process (this same program with `--worker`), which writes
//! each input to `OUT/current.opq` before running it. A panic is caught in the child
//! (`catch_unwind`) and its input saved as `OUT/crashes/panic-*.opq`, deduplicated by the
//! panic's location. A crash that kills the child (a stack overflow or a failed
//! allocation aborts the process) is seen by the parent, which saves `current.opq` as
//! `OUT/crashes/abort-*.opq` (`stack-overflow-*` when the child's stderr says so) and
//! starts a new child. An input that runs longer than `OPQ_FUZZ_SLOW_SECS` (default 30)
//! is saved as `slow-*.opq` and the child restarted (`OPQ_FUZZ_SLOW_SECS`, default 10).
//!
//! Deep formulas (nesting of thousands) overflow the stack in today's parser and formula
//! walks; they are fixed on another branch. This harness keeps out of that known class:
//! the generator nests at most 20 unary operators deep and chains at most 25 operands, and any input with
//! more than [`DEEP`] formula operators or parentheses is skipped (counted as `excluded`).
//!
//! Environment: `OPQ_FUZZ_SECS` (time budget, default 60), `OPQ_FUZZ_EXECS` (stop after
//! this many executions), `OPQ_FUZZ_SEED` (default 1), `OPQ_FUZZ_OUT` (default
//! `target/fuzz`), `OPQ_FUZZ_DEEP=1` (let the deep class in, to see it caught). The parent prints a summary line: executions, excluded, crashes.

use opq::diag::{self, Style};
use opq::lp::Solver;
use opq::pipeline::{self, Options};
use opq::report::compile::{self as fmt, TableOptions, View};
use opq::syntax::ast::Objective;
use std::collections::BTreeMap;
use std::fs;
use std::io::{BufRead, BufReader, Seek, SeekFrom, Write};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Inputs with more formula operators and parentheses than this are the known deep class.
const DEEP: usize = 150;

fn env_u64(name: &str) -> Option<u64> {
    std::env::var(name).ok().and_then(|v| v.trim().parse().ok())
}

fn out_dir() -> PathBuf {
    std::env::var_os("OPQ_FUZZ_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("target/fuzz"))
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.get(1).map(String::as_str) == Some("--worker") {
        let seed = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1);
        let execs = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(u64::MAX);
        let secs = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(60);
        worker(seed, execs, Duration::from_secs(secs));
    } else {
        std::process::exit(supervise());
    }
}

// ------------------------------------------------------------------ the parent

fn supervise() -> i32 {
    let budget = Duration::from_secs(env_u64("OPQ_FUZZ_SECS").unwrap_or(60));
    let max_execs = env_u64("OPQ_FUZZ_EXECS").unwrap_or(u64::MAX);
    let slow = Duration::from_secs(env_u64("OPQ_FUZZ_SLOW_SECS").unwrap_or(10));
    let mut seed = env_u64("OPQ_FUZZ_SEED").unwrap_or(1);
    let out = out_dir();
    let crashes = out.join("crashes");
    fs::create_dir_all(&crashes).expect("the output folder can be created");
    let exe = std::env::current_exe().expect("the harness knows its own path");
    let start = Instant::now();
    let (mut execs, mut excluded, mut panics, mut aborts, mut slows) = (0u64, 0u64, 0u64, 0u64, 0u64);
    while start.elapsed() < budget && execs < max_execs {
        let left = budget.saturating_sub(start.elapsed()).as_secs().max(1);
        let stderr_path = out.join("worker.stderr");
        let stderr = fs::File::create(&stderr_path).expect("worker stderr file");
        let mut child = Command::new(&exe)
            .args(["--worker", &seed.to_string(), &(max_execs - execs).to_string(), &left.to_string()])
            .env("OPQ_FUZZ_OUT", &out)
            .stdout(Stdio::piped())
            .stderr(stderr)
            .spawn()
            .expect("the worker starts");
        let stdout = child.stdout.take().expect("piped stdout");
        let (tx, rx) = mpsc::channel();
        std::thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        // The counts of this child so far (it reports totals).
        let (mut e, mut x, mut p) = (0u64, 0u64, 0u64);
        let mut hung = false;
        let mut last = Instant::now();
        let mut progress = Instant::now();
        loop {
            if progress.elapsed() > Duration::from_secs(60) {
                progress = Instant::now();
                eprintln!("fuzz: {} executions after {:.0} s", execs + e, start.elapsed().as_secs_f64());
            }
            match rx.recv_timeout(Duration::from_millis(500)) {
                Ok(line) => {
                    last = Instant::now();
                    let w: Vec<&str> = line.split_whitespace().collect();
                    if let ["H", a, b, c] = w.as_slice() {
                        (e, x, p) = (a.parse().unwrap_or(e), b.parse().unwrap_or(x), c.parse().unwrap_or(p));
                    } else if let Some(rest) = line.strip_prefix("P ") {
                        eprintln!("fuzz: panic {rest}");
                    }
                }
                Err(mpsc::RecvTimeoutError::Disconnected) => break,
                Err(mpsc::RecvTimeoutError::Timeout) => {
                    if last.elapsed() > slow {
                        hung = true;
                        let _ = child.kill();
                        break;
                    }
                }
            }
        }
        let status = child.wait().expect("the worker is waited for");
        execs += e;
        excluded += x;
        panics += p;
        if hung || !status.success() {
            let input = fs::read(out.join("current.opq")).unwrap_or_default();
            let err = fs::read_to_string(&stderr_path).unwrap_or_default();
            let class = if hung {
                slows += 1;
                "slow"
            } else if err.contains("overflowed its stack") {
                aborts += 1;
                "stack-overflow"
            } else {
                aborts += 1;
                "abort"
            };
            let name = format!("{class}-{:016x}.opq", hash(&input));
            let _ = fs::write(crashes.join(&name), &input);
            let _ = fs::write(crashes.join(format!("{name}.txt")), format!("{status:?}\n{err}"));
            eprintln!("fuzz: {class} ({status:?}) saved as {}", crashes.join(&name).display());
            // Count the input that killed the child.
            execs += 1;
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        } else {
            break;
        }
    }
    let secs = start.elapsed().as_secs_f64();
    println!(
        "fuzz: {execs} executions in {secs:.0} s ({:.0}/s), {excluded} excluded as deep, {panics} panics, {aborts} aborts, {slows} slow; crashes in {}",
        execs as f64 / secs.max(1e-9),
        crashes.display()
    );
    i32::from(panics + aborts + slows > 0)
}

fn hash(b: &[u8]) -> u64 {
    // FNV-1a: stable names for saved inputs.
    b.iter().fold(0xcbf29ce484222325u64, |h, &x| (h ^ u64::from(x)).wrapping_mul(0x100000001b3))
}

// ------------------------------------------------------------------ the child

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        // splitmix64
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn range(&mut self, lo: usize, hi: usize) -> usize {
        lo + self.below(hi - lo + 1)
    }
    fn chance(&mut self, p: f64) -> bool {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64 <= p
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len())]
    }
}

thread_local! {
    static PANIC_AT: std::cell::RefCell<String> = const { std::cell::RefCell::new(String::new()) };
}

fn worker(seed: u64, max_execs: u64, budget: Duration) {
    let out = out_dir();
    let crashes = out.join("crashes");
    std::panic::set_hook(Box::new(|info| {
        let at = info.location().map(|l| format!("{}:{}", l.file(), l.line())).unwrap_or_default();
        PANIC_AT.with(|p| *p.borrow_mut() = at);
    }));
    let mut current = fs::File::create(out.join("current.opq")).expect("current input file");
    // `OPQ_FUZZ_DEEP=1` lets the known deep class in (and makes some deep ones), to check
    // that stack overflows are caught and saved.
    let include_deep = env_u64("OPQ_FUZZ_DEEP") == Some(1);
    let mut corpus = seed_corpus();
    let mut r = Rng(seed);
    let mut seen: BTreeMap<String, u64> = BTreeMap::new();
    let (mut execs, mut excluded, mut panics) = (0u64, 0u64, 0u64);
    let start = Instant::now();
    let mut beat = Instant::now();
    let stdout = std::io::stdout();
    while execs < max_execs && start.elapsed() < budget {
        let (input, small) = if include_deep && r.chance(0.001) {
            let n = r.range(5_000, 50_000);
            let task = "!".repeat(n);
            (format!("scenario d\ngrid 2 x 1\nstart 0\nregion a = 1\ntask {task}a\nsecret F a\n").into_bytes(), false)
        } else {
            make_input(&mut r, &corpus)
        };
        if !include_deep && deep(&input) {
            excluded += 1;
            continue;
        }
        let _ = current.set_len(0);
        let _ = current.seek(SeekFrom::Start(0));
        let _ = current.write_all(&input);
        let salt = r.next();
        let res = catch_unwind(AssertUnwindSafe(|| run(&input, small, salt)));
        execs += 1;
        if let Err(p) = res {
            let msg = p
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| p.downcast_ref::<String>().cloned())
                .unwrap_or_default();
            let at = PANIC_AT.with(|p| p.borrow().clone());
            let n = seen.entry(at.clone()).or_insert(0);
            *n += 1;
            if *n == 1 {
                panics += 1;
                let name = format!("panic-{:016x}.opq", hash(at.as_bytes()));
                let _ = fs::write(crashes.join(&name), &input);
                let _ = fs::write(crashes.join(format!("{name}.txt")), format!("{at}\n{msg}\n"));
                let _ = writeln!(stdout.lock(), "P {at}: {msg} -> {name}");
            }
        }
        if corpus.len() < 4000 && r.chance(0.01) {
            corpus.push(input);
        }
        if beat.elapsed() > Duration::from_millis(500) {
            let _ = writeln!(stdout.lock(), "H {execs} {excluded} {panics}");
            beat = Instant::now();
        }
    }
    let _ = writeln!(stdout.lock(), "H {execs} {excluded} {panics}");
}

/// Counts formula operators and parentheses: past [`DEEP`] the input may belong to the
/// known deep-formula class.
fn deep(input: &[u8]) -> bool {
    let mut n = 0;
    let mut prev_ident = false;
    for (i, &b) in input.iter().enumerate() {
        let ident = b.is_ascii_alphanumeric() || b == b'_';
        let op = match b {
            b'!' | b'(' | b'&' | b'|' => true,
            b'-' => input.get(i + 1) == Some(&b'>'),
            b'X' | b'F' | b'G' | b'U' | b'R' => {
                !prev_ident && !input.get(i + 1).is_some_and(|c| c.is_ascii_alphanumeric() || *c == b'_')
            }
            _ => false,
        };
        n += usize::from(op);
        prev_ident = ident;
    }
    n > DEEP
}

/// One input through the front end, and small ones on through the whole compiler.
fn run(input: &[u8], small: bool, salt: u64) {
    let src = String::from_utf8_lossy(input);
    let src = src.as_ref();
    if salt.is_multiple_of(7) {
        // `opq ltlf`'s route: a formula to its minimal DFA.
        if let Ok(f) = opq::syntax::parse_formula(src) {
            let mut atoms = std::collections::BTreeSet::new();
            f.for_each_atom(&mut |a, _| {
                atoms.insert(a.to_string());
            });
            if atoms.len() <= 6 {
                let _ = opq::ltlf::compile(&f);
            }
        }
    }
    if salt % 5 == 1 {
        // The language server on the text (after an earlier version of it), asked at
        // positions in and around it, mid-character and past line ends included.
        let lines = src.lines().count() as u64 + 2;
        let positions: Vec<(u32, u32)> =
            (0..6u64).map(|i| (((salt >> (8 * i)) % lines) as u32, ((salt >> (4 * i + 3)) % 90) as u32)).collect();
        let cut = src.char_indices().nth((salt % 97) as usize).map_or(src.len(), |(i, _)| i);
        opq::lsp::exercise(&[&src[..cut], src], &positions);
    }
    if salt % 5 == 2 {
        // Ranged changes, as an editor sends them and as a hostile client does: random
        // ranges, ends before starts, past the end of a line or of the text, between the
        // halves of a surrogate pair; the server's text must be the plainly changed one.
        let mut r = Rng(salt | 1);
        let lines = src.lines().count() + 3;
        let mut n = src.len().min(64);
        while !src.is_char_boundary(n) {
            n -= 1;
        }
        let head = &src[..n];
        let pieces = ["", "x", "\n", "\r\n", "é", "😀", "ab\ncd", "\u{1b}", "states a b\n"];
        let changes: Vec<opq::lsp::Change> = (0..r.range(1, 12))
            .map(|_| {
                let p = |r: &mut Rng| (r.below(lines) as u32, r.below(40) as u32);
                let start = p(&mut r);
                let end = if r.chance(0.3) { start } else { p(&mut r) };
                let with = if r.chance(0.2) { head } else { *r.pick(&pieces) };
                (start, end, with)
            })
            .collect();
        opq::lsp::exercise_changes(src, &changes);
    }
    if salt % 13 == 2 {
        imports(input, salt);
    }
    if salt % 13 == 3 {
        policy_file(src);
    }
    let (checked, diags) = pipeline::front_end(src, None);
    judge(src, &diags);
    let Some(checked) = checked else { return };
    for v in checked.variants.iter().take(3) {
        judge(src, &pipeline::front_end(src, Some(v)).1);
    }
    if !small {
        return;
    }
    let objective = match salt % 3 {
        0 => Some(Objective::Opacity),
        1 => Some(Objective::Transparency),
        _ => None,
    };
    let thresholds = salt.is_multiple_of(5).then(|| vec![0.0, 0.3, 0.9]);
    let variant = checked.variants.first().filter(|_| salt.is_multiple_of(4)).cloned();
    let opts = Options { objective, thresholds, variant, solver: Solver::PolicyIteration, ..Options::default() };
    match pipeline::compile(src, &opts) {
        Ok((c, w)) => {
            judge(src, &w);
            let view = View::new(&c, src, None);
            for full in [false, true] {
                let _ = fmt::table(&view, TableOptions { full, ..TableOptions::default() });
            }
            for policies in [false, true] {
                let _ = fmt::json(&view, fmt::JsonOptions { timings: false, policies });
                let _ = fmt::csv(&view, policies);
            }
            if salt.is_multiple_of(3) {
                // Simulation and exact evaluation of the policies, and of the uniform one.
                let _ = opq::sim::simulate_all(&c, 40, salt);
                let _ = opq::policy::evaluate::evaluate(&c.product, &opq::policy::evaluate::uniform(&c.product));
            }
            if salt % 7 == 1 {
                exports(src, &opts);
            }
            if salt.is_multiple_of(11) {
                // The two solvers are independent routes to the same optimum.
                let opts = Options { solver: Solver::Clarabel, ..opts };
                if let Ok((d, _)) = pipeline::compile(src, &opts) {
                    for (a, b) in c.results.iter().zip(&d.results) {
                        assert!(
                            (a.value - b.value).abs() <= 1e-4,
                            "the solvers disagree at threshold {}: {} and {}",
                            a.threshold,
                            a.value,
                            b.value
                        );
                    }
                }
            }
        }
        Err(d) => {
            judge(src, &d);
            assert!(
                !d.iter().any(|d| d.message.contains("this is a bug")),
                "the compiler calls its own failure a bug: {:?}",
                d.iter().map(|d| &d.message).collect::<Vec<_>>()
            );
        }
    }
}

/// The input's bytes as the imported `.tra` (or `.lab`) file of a fixed scenario: the
/// checker reads it into a model or reports it, quoting no more than an excerpt.
fn imports(input: &[u8], salt: u64) {
    const SRC: &str = "scenario f\nmodel prism \"m.tra\" labels \"m.lab\"\ntask F goal\nsecret F goal\n";
    const TRA: &str = "2 2 3\n0 0 1 0.5 go\n0 0 0 0.5 go\n0 1 1 1 jump\n";
    const LAB: &str = "0=\"init\" 1=\"deadlock\" 2=\"goal\"\n0: 0\n1: 2\n";
    let text = String::from_utf8_lossy(input).into_owned();
    let (tra, lab) = if salt.is_multiple_of(2) { (text, LAB.to_string()) } else { (TRA.to_string(), text) };
    let files = pipeline::Files { files: vec![("m.tra".into(), Ok(tra)), ("m.lab".into(), Ok(lab))] };
    let (_, diags) = pipeline::front_end_with(SRC, None, &files);
    judge(SRC, &diags);
    for d in &diags {
        assert!(d.message.len() < 1000, "a diagnostic quotes too much of an imported file: {} bytes", d.message.len());
    }
}

/// Every export of a scenario that compiles: each file is made whole, a `.tra` file's
/// header counts what follows it, and the scenario's MDP written as `model.*` imports
/// back without an error.
fn exports(src: &str, opts: &Options) {
    use opq::export::{Request, Target};
    let req = Request {
        objective: opts.objective,
        thresholds: Some(opts.thresholds.clone().map_or(vec![0.3], |t| t[..1].to_vec())),
        variant: opts.variant.clone(),
        max_dot_states: 200,
        ..Request::default()
    };
    for target in
        [Target::Prism, Target::PrismModel, Target::Storm, Target::PrismDtmc, Target::Dot, Target::Mps, Target::Lp]
    {
        let files = match opq::export::export(src, target, &req) {
            Ok((files, w)) => {
                judge(src, &w);
                files
            }
            Err(d) => {
                judge(src, &d);
                continue;
            }
        };
        let texts: Vec<(String, String)> = files.iter().map(|f| (f.name.clone(), f.text())).collect();
        for (name, text) in &texts {
            if name.ends_with(".tra") {
                let mut lines = text.lines();
                let header: Vec<usize> = lines.next().unwrap_or("").split(' ').filter_map(|w| w.parse().ok()).collect();
                let rows = lines.filter(|l| !l.is_empty()).count();
                assert_eq!(header.last().copied(), Some(rows), "{name}: the header {header:?} against {rows} rows");
            }
        }
        let model: Vec<(String, Result<String, opq::check::prism::ImportError>)> =
            texts.iter().filter(|(n, _)| n.starts_with("model.")).map(|(n, t)| (n.clone(), Ok(t.clone()))).collect();
        if target == Target::Prism && !model.is_empty() {
            let back = "scenario back\nmodel prism \"model.tra\" labels \"model.lab\" states \"model.sta\" observe \"model.obs\" initial \"model.init\"\ntask F true\nsecret F true\n";
            let (_, diags) = pipeline::front_end_with(back, None, &pipeline::Files { files: model });
            let errors: Vec<&str> = diags.iter().filter(|d| d.is_error()).map(|d| d.message.as_str()).collect();
            assert!(errors.is_empty(), "the exported model does not import back: {errors:?}");
        }
    }
}

/// The input as a policy file for the running example (compiled once).
fn policy_file(src: &str) {
    thread_local! {
        static COMPILED: Option<opq::pipeline::Compiled> = {
            let s = include_str!("../examples/running_example.opq");
            pipeline::compile(s, &Options::default()).ok().map(|c| c.0)
        };
    }
    COMPILED.with(|c| {
        let Some(c) = c else { return };
        match opq::policy::load::load(src, &opq::sim::Model::of_compiled(c)) {
            Ok((f, w)) => {
                judge(src, &w);
                for p in f.policies.iter().take(3) {
                    let _ = opq::policy::evaluate::evaluate(&c.product, &p.dist);
                }
            }
            Err(d) => judge(src, &d),
        }
    });
}

/// Every diagnostic renders, with no control character reaching the terminal, and its
/// span converts to an LSP range.
fn judge(src: &str, diags: &[diag::Diagnostic]) {
    if diags.is_empty() {
        return;
    }
    let out = diag::render(diags, "fuzz.opq", src, Style::PLAIN);
    assert!(!out.chars().any(|c| c.is_control() && c != '\n'), "a control character in a diagnostic: {out:?}");
    let lines = opq::lsp::position::LineIndex::new(src);
    for d in diags {
        for (s, _) in d.primary.iter().chain(&d.secondary) {
            let _ = lines.range(src, *s);
        }
    }
}

// ------------------------------------------------------------------ inputs

fn seed_corpus() -> Vec<Vec<u8>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    for dir in ["examples", "tests/diagnostics", "tests/hostile"] {
        let Ok(rd) = fs::read_dir(root.join(dir)) else { continue };
        let mut paths: Vec<PathBuf> = rd.flatten().map(|e| e.path()).collect();
        paths.sort();
        for p in paths {
            if p.extension().is_some_and(|e| e == "opq")
                && let Ok(b) = fs::read(&p)
            {
                out.push(b);
            }
        }
    }
    out
}

/// An input and whether it is small enough to compile.
fn make_input(r: &mut Rng, corpus: &[Vec<u8>]) -> (Vec<u8>, bool) {
    match r.below(10) {
        0..=2 if !corpus.is_empty() => {
            let base = r.pick(corpus).clone();
            let small = base.len() < 1500 && r.chance(0.2);
            let mut m = base;
            for _ in 0..r.range(1, 6) {
                mutate(r, &mut m);
            }
            let small = small && !big_numbers(&m);
            (m, small)
        }
        3 => (gen_formula(r, &["a", "b", "c", "s1", "goal"], 6).into_bytes(), false),
        4..=6 => {
            let (s, small) = gen_explicit(r);
            (s.into_bytes(), small)
        }
        _ => {
            let (s, small) = gen_grid(r);
            (s.into_bytes(), small)
        }
    }
}

/// Whether a mutated input has a number that could make it big (grid sizes, ranges).
fn big_numbers(b: &[u8]) -> bool {
    let mut run = 0;
    let mut value = 0u64;
    for &c in b {
        if c.is_ascii_digit() {
            run += 1;
            value = value.saturating_mul(10).saturating_add(u64::from(c - b'0'));
            if run > 2 || value > 40 {
                return true;
            }
        } else {
            run = 0;
            value = 0;
        }
    }
    b.windows(5).filter(|w| w == b"drone").count() > 1
}

/// Tokens mutations insert, besides the language's keywords (`opq::syntax::KEYWORDS`).
const TOKENS: &[&str] = &[
    "!",
    "&",
    "|",
    "->",
    "<->",
    "(",
    ")",
    "{",
    "}",
    ",",
    ":",
    "..",
    "=",
    "x",
    "0",
    "1",
    "0.5",
    "1/3",
    "1/0",
    "0/0",
    "1e308",
    "1e-400",
    "99999999999999999999",
    "18446744073709551616",
    "4294967296",
    "-1",
    ".5",
    "//",
    "\n",
    "\u{1b}[2J",
    "\u{7}",
    "\u{202e}",
    "\u{feff}",
    "\r",
    "é",
    "😀",
    "\u{0}",
    "alarm",
    "stop",
];

fn mutate(r: &mut Rng, m: &mut Vec<u8>) {
    let len = m.len();
    match r.below(8) {
        0 if len > 0 => {
            let i = r.below(len);
            m[i] ^= 1 << r.below(8);
        }
        1 => {
            let i = r.below(len + 1);
            let b = *r.pick(&[0u8, 0x1b, 0x7, 0xff, 0xc3, 0x80, b'\n', b'(', b')', b'{', b'}', b'9', b' ']);
            m.insert(i, b);
        }
        2 if len > 0 => {
            let i = r.below(len);
            let n = r.range(1, 16).min(len - i);
            m.drain(i..i + n);
        }
        3 if len > 0 => {
            let i = r.below(len);
            let n = r.range(1, 64).min(len - i);
            let chunk = m[i..i + n].to_vec();
            let at = r.below(len + 1);
            m.splice(at..at, chunk);
        }
        4 | 5 => {
            let i = r.below(len + 1);
            let t = if r.chance(0.5) { r.pick(TOKENS) } else { r.pick(opq::syntax::KEYWORDS) };
            let t = format!(" {t} ");
            m.splice(i..i, t.into_bytes());
        }
        6 if len > 0 => {
            // Replace a number by another.
            let i = r.below(len);
            if let Some(j) = m[i..].iter().position(u8::is_ascii_digit) {
                let s = i + j;
                let e = m[s..].iter().position(|c| !c.is_ascii_digit() && *c != b'.').map_or(m.len(), |k| s + k);
                let t = r.pick(&["0", "1", "2", "7", "0.999999999", "1e9", "65536", "1048577", "4294967295", "1/3"]);
                m.splice(s..e, t.bytes());
            }
        }
        _ => {
            // Truncate.
            if len > 0 {
                m.truncate(r.below(len));
            }
        }
    }
}

fn prob(r: &mut Rng) -> String {
    if r.chance(0.05) {
        return r
            .pick(&["1e308", "1e-400", "0/0", "1/0", "3/2", "99999999999999999999", "-0.5", "1.5", ".5"])
            .to_string();
    }
    match r.below(4) {
        0 => format!("1/{}", r.range(1, 9)),
        1 => format!("0.{}", r.range(1, 99)),
        2 => r.pick(&["0", "1", "0.5", "0.25"]).to_string(),
        _ => format!("{}", r.range(1, 9) as f64 / 10.0),
    }
}

fn gen_formula(r: &mut Rng, props: &[&str], depth: usize) -> String {
    if r.chance(0.04) {
        // Wide: a chain of operands (kept below the deep class).
        // Long chains of U, R and <-> blow up today's LTLf translation (a known finding,
        // see tests/hostile/open/); they stay short so that the runs find other things.
        let op = *r.pick(&["&", "|", "&", "|", "->", "U", "R", "<->"]);
        let n = if matches!(op, "&" | "|") { r.range(2, 25) } else { r.range(2, 5) };
        return (0..n).map(|_| r.pick(props).to_string()).collect::<Vec<_>>().join(&format!(" {op} "));
    }
    if r.chance(0.04) {
        // Deep, within bounds: a run of unary operators.
        let n = r.range(2, 20);
        let ops: String = (0..n).map(|_| *r.pick(&["!", "X ", "WX ", "F ", "G "])).collect();
        return format!("{ops}{}", r.pick(props));
    }
    if depth == 0 || r.chance(0.25) {
        return match r.below(12) {
            0 => "true".into(),
            1 => "false".into(),
            2 => "last".into(),
            3 => "nosuch".into(),
            _ => r.pick(props).to_string(),
        };
    }
    let sub = |r: &mut Rng| gen_formula(r, props, depth - 1);
    match r.below(4) {
        0 => format!("{} {}", r.pick(&["!", "X", "WX", "F", "G"]), sub(r)),
        1 => format!("({})", sub(r)),
        _ => {
            let (a, b) = (sub(r), sub(r));
            format!("({a} {} {b})", r.pick(&["&", "|", "->", "<->", "U", "R"]))
        }
    }
}

fn tail(r: &mut Rng, s: &mut String, props: &[&str]) {
    let depth = r.range(1, 4);
    if !r.chance(0.03) {
        s.push_str(&format!("task {}\n", gen_formula(r, props, depth)));
    }
    if !r.chance(0.03) {
        s.push_str(&format!("secret {}\n", gen_formula(r, props, depth)));
    }
    if !r.chance(0.1) {
        s.push_str(&format!("objective {}\n", r.pick(&["opacity", "transparency"])));
    }
    if !r.chance(0.1) {
        let n = r.range(1, 3);
        let ts: Vec<String> = (0..n).map(|_| prob(r)).collect();
        s.push_str(&format!("thresholds {}\n", ts.join(" ")));
    }
}

fn gen_explicit(r: &mut Rng) -> (String, bool) {
    let big = r.chance(0.03);
    let n = if big { r.range(50, 400) } else { r.range(1, 7) };
    let states: Vec<String> = (1..=n).map(|i| format!("s{i}")).collect();
    let acts: Vec<String> = (0..r.range(1, 3)).map(|i| ["a", "b", "c"][i].to_string()).collect();
    let mut s = format!("scenario e{}\n", r.below(100));
    s.push_str(&format!("states {}\nactions {}\n", states.join(" "), acts.join(" ")));
    let k = r.range(1, 2.min(n));
    let init: Vec<String> =
        (0..k).map(|i| if k == 1 { states[i].clone() } else { format!("{}: 0.5", states[i]) }).collect();
    s.push_str(&format!("initial {}\n", init.join(", ")));
    s.push_str("transitions {\n");
    for st in &states {
        for a in &acts {
            if r.chance(0.15) {
                continue;
            }
            let m = r.range(1, 3.min(n));
            let mut succ: Vec<String> = Vec::new();
            let mut left = 1.0f64;
            for j in 0..m {
                let t = r.pick(&states);
                if j + 1 == m {
                    succ.push(if r.chance(0.5) {
                        t.clone()
                    } else {
                        format!("{t}: {}", (left * 100.0).round() / 100.0)
                    });
                } else {
                    let p = ((left * r.range(1, 9) as f64 / 10.0) * 100.0).round() / 100.0;
                    left -= p;
                    succ.push(format!("{t}: {p}"));
                }
            }
            if r.chance(0.02) {
                succ.push(format!("{}: {}", r.pick(&states), prob(r)));
            }
            s.push_str(&format!("  {st} {a} -> {}\n", succ.join(", ")));
        }
    }
    s.push_str("}\n");
    let mut props: Vec<&str> = states.iter().map(String::as_str).collect();
    if r.chance(0.5) {
        s.push_str(&format!("label goal = {} {}\n", r.pick(&states), r.pick(&states)));
        props.push("goal");
    }
    // An observation partition (sometimes a broken one).
    let mut classes: Vec<Vec<&str>> = Vec::new();
    for st in &states {
        if classes.is_empty() || r.chance(0.5) {
            classes.push(vec![st]);
        } else {
            let i = r.below(classes.len());
            classes[i].push(st);
        }
    }
    if r.chance(0.05) {
        let extra = r.below(n);
        classes[0].push(&states[extra]);
    }
    let obs: Vec<String> = classes.iter().map(|c| c.join(" ")).collect();
    s.push_str(&format!("observe {{ {} }}\n", obs.join(" | ")));
    if r.chance(0.05) {
        s.push_str("start_state home\nstop_action halt\n");
    }
    tail(r, &mut s, &props);
    (s, !big)
}

fn cell(r: &mut Rng, w: usize, h: usize) -> String {
    let (w, h) = (w.max(1), h.max(1));
    let outside = usize::from(r.chance(0.05));
    if r.chance(0.5) { format!("{}", r.below(w * h + outside)) } else { format!("({}, {})", r.below(h), r.below(w)) }
}

fn cells(r: &mut Rng, w: usize, h: usize) -> String {
    let n = r.range(1, 4);
    (0..n)
        .map(|_| if r.chance(0.2) { format!("{}..{}", cell(r, w, h), cell(r, w, h)) } else { cell(r, w, h) })
        .collect::<Vec<_>>()
        .join(" ")
}

fn gen_grid(r: &mut Rng) -> (String, bool) {
    let huge = r.chance(0.03);
    let (w, h) = if huge {
        (*r.pick(&[0, 1, 1025, 65536, 100000, 4294967296, 99999999999]), *r.pick(&[0, 1, 2, 1024, 65536, 4294967297]))
    } else {
        (r.range(1, 5), r.range(1, 4))
    };
    let (cw, ch) = if huge { (4, 4) } else { (w, h) };
    let mut s = format!("scenario g{}\ngrid {w} x {h}\n", r.below(100));
    if r.chance(0.3) {
        s.push_str(&format!("walls {}\n", cells(r, cw, ch)));
    }
    if r.chance(0.3) {
        s.push_str(&format!("alarms {}\n", cells(r, cw, ch)));
    }
    if r.chance(0.5) {
        s.push_str(&format!("slip {}\n", prob(r)));
    }
    if r.chance(0.8) {
        let c = cell(r, cw, ch);
        s.push_str(&format!("start {c}\n"));
    } else {
        let (a, b) = (cell(r, cw, ch), cell(r, cw, ch));
        s.push_str(&format!("start {a}: 0.5, {b}: 0.5\n"));
    }
    let mut props = vec!["alarm"];
    let names = ["goal", "bad", "zone"];
    for name in names.iter().take(r.range(1, 3)) {
        s.push_str(&format!("region {name} = {}\n", cells(r, cw, ch)));
        props.push(name);
    }
    let mut drones = 0;
    for i in 0..r.range(0, 2) {
        if r.chance(0.6) {
            let kind = r.pick(&["binary", "precise"]);
            s.push_str(&format!("sensor s{i} {kind} covers {}\n", cells(r, cw, ch)));
        } else {
            drones += 1;
            // A route of neighbouring cells (a random walk), now and then with a gap.
            let mut at = r.below(cw * ch);
            let mut route = vec![at];
            for _ in 0..r.range(0, 3) {
                let (row, col) = (at / cw, at % cw);
                let next = match r.below(4) {
                    0 if row > 0 => at - cw,
                    1 if row + 1 < ch => at + cw,
                    2 if col > 0 => at - 1,
                    3 if col + 1 < cw => at + 1,
                    _ => r.below(cw * ch),
                };
                at = next;
                route.push(at);
            }
            let route: Vec<String> = route.iter().map(|c| c.to_string()).collect();
            s.push_str(&format!("drone d{i} route {} move {}", route.join(" "), prob(r)));
            if r.chance(0.5) {
                s.push_str(&format!(" camera {}", r.pick(&["north", "south east", "west", "north south east west"])));
            }
            s.push('\n');
        }
    }
    tail(r, &mut s, &props);
    if r.chance(0.2) {
        s.push_str(&format!("variant v {{ without {} }}\n", r.pick(&["s0", "d0", "goal", "nothing"])));
    }
    if r.chance(0.1) {
        s.push_str(&format!("variant w {{ task {} }}\n", gen_formula(r, &props, 2)));
    }
    (s, !huge && w * h <= 12 && drones <= 1)
}
