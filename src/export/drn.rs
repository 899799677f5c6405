//! Storm's explicit DRN format (`storm --explicit-drn product.drn --prop product.props`):
//! a header (`@type: MDP`, `@parameters`, `@reward_models`, `@nr_states`,
//! `@nr_choices`), then `@model` with one `state ID LABELS` block per state, one
//! `action NAME` block per choice, and `TARGET : PROBABILITY` lines. The same product
//! as the PRISM export, with the same labels (a sink's self-loop is Storm's unlabelled
//! `__NOLABEL__` action); the readable names lead as comments.

use super::explicit::{self, ExplicitProduct, OPAQUE, TASK};
use super::{OutFile, num};
use crate::pipeline::Built;
use std::fmt::Write;

/// `product.drn`, written as it is made.
pub fn product(b: &Built) -> OutFile {
    let e = explicit::build(explicit::View::of_built(b));
    let scenario = b.checked.name.clone();
    OutFile::made("product.drn", move |s| write(&e, &scenario, s))
}

fn write(e: &ExplicitProduct, scenario: &str, s: &mut dyn Write) {
    let _ = write!(s, "// Exported by opq: the product MDP of scenario {scenario}\n// Original model type: MDP\n");
    for (v, n) in (0..e.n_states()).map(|v| (v, e.name(v))) {
        let _ = writeln!(s, "// state {v} is {n}");
    }
    let _ = write!(
        s,
        "@type: MDP\n@parameters\n\n@reward_models\n\n@nr_states\n{}\n@nr_choices\n{}\n@model\n",
        e.n_states(),
        e.n_choices()
    );
    for v in 0..e.n_states() {
        let _ = write!(s, "state {v}");
        if v == 0 {
            let _ = s.write_str(" init");
        }
        if let Some(o) = e.outcome[v] {
            if o & TASK != 0 {
                let _ = s.write_str(" task");
            }
            let _ = s.write_str(if o & OPAQUE != 0 { " opaque" } else { " transparent" });
        }
        let _ = s.write_char('\n');
        for c in e.choices(v) {
            let _ = writeln!(s, "\taction {}", e.action(c).map_or("__NOLABEL__".to_string(), super::ident::ident));
            for &(t, p) in e.succ(c) {
                let _ = writeln!(s, "\t\t{t} : {}", num(p));
            }
        }
    }
}
