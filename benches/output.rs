//! What the output stage of `opq compile` costs: `cargo bench --bench output
//! -- FILE [MAX_STATES] [OUT_DIR]`.
//!
//! Compiles FILE once, then times, for each format the command prints (the compact table,
//! `--policy full`, `--format json --no-timings` with and without `--policy none`,
//! `--format csv` likewise), the building of the output's view (`View::new`) and the
//! formatting, each as `opq compile` does them after the pipeline returns. With OUT_DIR
//! the outputs are written there as `table.out`, `full.out`, `json.out`,
//! `json-values.out`, `csv.out`, `csv-values.out`, to compare byte for byte with the
//! command's. `OPQ_OUTPUT_FORMATS` (comma separated, default all six) picks the formats; `json-size`
//! (not in the default) writes the JSON through a byte counter instead of into memory,
//! for a case whose JSON is too big to hold.

use opq::limit::Limits;
use opq::pipeline::{Options, compile_with};
use opq::report::compile::{self as fmt, JsonOptions, TableOptions, View};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).filter(|a| a != "--bench").collect();
    let Some(file) = args.first() else {
        eprintln!("usage: output FILE [MAX_STATES] [OUT_DIR]");
        return;
    };
    let max_states = args.get(1).and_then(|n| n.parse().ok()).unwrap_or(Limits::default().max_states);
    let out_dir = args.get(2);
    let src = std::fs::read_to_string(file).expect("readable scenario");
    let opts = Options { limits: Limits { max_states }, ..Options::default() };
    let files = opq::import::read_imports(&src, std::path::Path::new(file));
    let t = Instant::now();
    let (c, _) = compile_with(&src, &opts, &files).unwrap_or_else(|_| panic!("{file} does not compile"));
    println!("compile: {:.3} s, product {} states", t.elapsed().as_secs_f64(), c.stats.product_states);
    type Format = fn(&View) -> String;
    let formats: [(&str, Format); 6] = [
        ("table", |v| fmt::table(v, TableOptions::default())),
        ("full", |v| fmt::table(v, TableOptions { full: true, ..TableOptions::default() })),
        ("json", |v| fmt::json(v, JsonOptions { timings: false, policies: true })),
        ("json-values", |v| fmt::json(v, JsonOptions { timings: false, policies: false })),
        ("csv", |v| fmt::csv(v, true)),
        ("csv-values", |v| fmt::csv(v, false)),
    ];
    let only = std::env::var("OPQ_OUTPUT_FORMATS").ok();
    let wanted = |name: &str| only.as_deref().is_none_or(|o| o.split(',').any(|f| f.trim() == name));
    if only.as_deref().is_some_and(|o| o.split(',').any(|f| f.trim() == "json-size")) {
        let t = Instant::now();
        let view = View::new(&c, &src, None);
        let mut counter = Counter(0);
        fmt::write_json(&view, JsonOptions { timings: false, policies: true }, std::io::BufWriter::new(&mut counter))
            .expect("counting cannot fail");
        println!("json-size: view and format {:.3} s, {} bytes", t.elapsed().as_secs_f64(), counter.0);
    }
    for (name, format) in formats.into_iter().filter(|(name, _)| wanted(name)) {
        let t = Instant::now();
        let view = View::new(&c, &src, None);
        let built = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let text = format(&view);
        let printed = t.elapsed().as_secs_f64();
        println!(
            "{name:>5}: view {built:.3} s + format {printed:.3} s = {:.3} s, {} bytes",
            built + printed,
            text.len()
        );
        if let Some(dir) = out_dir {
            std::fs::write(format!("{dir}/{name}.out"), &text).expect("writable output directory");
        }
    }
}

/// Counts the bytes written to it.
struct Counter(u64);

impl std::io::Write for Counter {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0 += buf.len() as u64;
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}
