//! The body of `opq export FILE --to FORMAT DIR` (the command line's enum variant
//! calls [`run`]): read the scenario and its imports, export, write the files.

use super::{Request, Target};
use crate::diag::{Code, Diagnostic};
use std::path::{Path, PathBuf};

/// Exports `file` as `req` asks (its imports are read here).
pub fn run(file: &Path, to: Target, dir: &PathBuf, mut req: Request) -> i32 {
    let src = match crate::cli::read(file) {
        Ok(s) => s,
        Err(code) => return code,
    };
    let name = file.display().to_string();
    req.files = crate::import::read_imports(&src, file);
    let (files, warnings) = match super::export(&src, to, &req) {
        Ok(x) => x,
        Err(diags) => {
            crate::cli::report(&diags, &name, &src);
            return 1;
        }
    };
    crate::cli::report(&warnings, &name, &src);
    if let Err(e) = std::fs::create_dir_all(dir) {
        let d = Diagnostic::error(Code::Io, format!("cannot create {}: {e}", dir.display()))
            .help("check the path and its permissions");
        crate::cli::report(&[d], &name, "");
        return 1;
    }
    let names: Vec<&str> = files.iter().map(|f| f.name.as_str()).collect();
    if let Err(d) = super::write_files(dir, &files) {
        crate::cli::report(&[d], &name, "");
        return 1;
    }
    // The list of files written goes to stderr: stdout carries results only.
    crate::say!(
        "{}: wrote {} to {}",
        crate::diag::escape_controls(&name),
        names.join(", "),
        crate::diag::escape_controls(&dir.display().to_string())
    );
    0
}
