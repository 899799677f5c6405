//! `opq completions SHELL`: a completion script made from the command definitions.

use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The shell to complete for.
    #[arg(value_enum)]
    shell: clap_complete::Shell,
    /// Write the script to this file instead of stdout (any name: shells look for `opq`, `_opq`, `opq.fish`, ...).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: Option<PathBuf>,
}

pub fn run(a: Args) -> i32 {
    let mut script = Vec::new();
    clap_complete::generate(a.shell, &mut super::definition(), "opq", &mut script);
    crate::output::emit(crate::output::Target::of(a.output.as_deref()), &script)
}
