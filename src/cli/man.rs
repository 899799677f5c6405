//! `opq man [COMMAND]`: the manual page of opq or of one command, in roff.

use crate::diag::{Code, Diagnostic};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// The command whose page to write (`opq-compile(1)`); without it, opq's own page.
    command: Option<String>,
    /// Write the page to this file instead of stdout (any name, e.g. `opq.1`).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    output: Option<PathBuf>,
}

pub fn run(a: Args) -> i32 {
    let cli = super::definition();
    let cmd = match &a.command {
        None => cli,
        Some(name) => match cli.find_subcommand(name) {
            Some(sub) => sub
                .clone()
                .name(format!("opq-{name}"))
                .bin_name(format!("opq {name}"))
                .version(env!("CARGO_PKG_VERSION")),
            None => {
                let names: Vec<&str> = cli.get_subcommands().map(|c| c.get_name()).collect();
                return super::usage(
                    &format!("opq has no command `{}`", crate::diag::excerpt(name)),
                    &format!("the commands are {}", names.join(", ")),
                );
            }
        },
    };
    let mut page = Vec::new();
    if let Err(e) = clap_mangen::Man::new(cmd).render(&mut page) {
        let d = Diagnostic::error(Code::Io, format!("cannot make the manual page: {e}"))
            .help("this is a bug; please report it");
        super::scenario::report(&[d], "opq man", "");
        return 1;
    }
    crate::output::emit(crate::output::Target::of(a.output.as_deref()), &page)
}
