//! `opq ltlf FORMULA`: the minimal DFA of an LTLf formula.

use super::args::{DfaFormat, LimitArgs, OutputArgs};
use super::scenario::report;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The LTLf formula, in the syntax of a scenario's `task` and `secret` (e.g. `F a & G !b`).
    formula: String,
    #[command(flatten)]
    out: OutputArgs<DfaFormat>,
    #[command(flatten)]
    limits: LimitArgs,
}

pub fn run(a: Args) -> i32 {
    let format = or_exit!(a.out.resolve());
    let f = match crate::syntax::parse_formula(&a.formula) {
        Ok(f) => f,
        Err(d) => {
            report(&[d], "<formula>", &a.formula);
            return 1;
        }
    };
    let dfa = match crate::ltlf::compile_within(&f, a.limits.limits()) {
        Ok(d) => d,
        Err(d) => {
            report(&[d], "<formula>", &a.formula);
            return 1;
        }
    };
    let text = match format {
        DfaFormat::Table => crate::ltlf::render::text(&dfa),
        DfaFormat::Json => crate::ltlf::render::json(&dfa) + "\n",
        DfaFormat::Dot => crate::ltlf::render::dot(&dfa),
    };
    crate::output::emit(a.out.target(), text.as_bytes())
}
