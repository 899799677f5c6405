//! Reading the files a scenario imports (`model prism "m.tra" labels "m.lab" ...`):
//! the IO half of the import, on top of the pipeline (whose core does no IO). Paths are
//! relative to the scenario's folder. What cannot be read is passed down as the reason,
//! so the checker reports it at the file's name in the scenario.
//!
//! The scenario's text chooses these paths, not the user, so they are read only under
//! rules (see [`crate::input`]): once `..` and links are resolved, a path must lie in
//! the scenario's folder (or below), or in a folder the user allows (`--import-dir`,
//! the language server's `importDirs`); it must be a regular file; and it is bounded by
//! the import size limit before it is read.

use crate::check::Files;
use crate::check::prism::ImportError;
use crate::input::{Kind, Refusal, Settings};
use std::path::{Path, PathBuf};

/// Reads every file the scenario `source` (at `scenario`) imports, under the process's
/// settings ([`crate::input::settings`]). A source that does not parse imports nothing;
/// the pipeline reports its syntax error.
pub fn read_imports(source: &str, scenario: &Path) -> Files {
    read_imports_with(source, scenario, &crate::input::settings())
}

/// [`read_imports`] under `settings`.
pub fn read_imports_with(source: &str, scenario: &Path, settings: &Settings) -> Files {
    let Ok(ast) = crate::syntax::parse(source) else {
        return Files::default();
    };
    let paths = crate::check::prism::imported_paths(&ast.decls);
    if paths.is_empty() {
        return Files::default();
    }
    let dir = match scenario.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let roots = allowed_roots(dir, &settings.import_dirs);
    let limit = settings.limit(Kind::Import);
    let mut files = Files::default();
    for p in paths {
        if files.get(&p).is_some() {
            continue;
        }
        let text = read_one(&dir.join(&p), &roots, limit).map_err(|r| ImportError {
            code: r.code(),
            reason: r.reason(Kind::Import),
            // The checker's own help for an unreadable file says where paths start.
            help: (!matches!(r, Refusal::Io(_))).then(|| r.help()),
        });
        files.files.push((p, text));
    }
    files
}

/// The language server's setting: the `importDirs` initialization option (a list of
/// folders; a relative one is resolved against the server's working folder) allows
/// imports from those folders, as `--import-dir` does on the command line.
pub fn allow_editor_dirs(initialize_params: &serde_json::Value) {
    let dirs = initialize_params
        .pointer("/initializationOptions/importDirs")
        .and_then(serde_json::Value::as_array)
        .map(|a| a.iter().filter_map(|d| d.as_str()).map(PathBuf::from).collect::<Vec<_>>())
        .unwrap_or_default();
    crate::input::allow_import_dirs(dirs);
}

/// The folders imports may come from, resolved: the scenario's and the allowed ones
/// (a folder that does not exist allows nothing).
fn allowed_roots(dir: &Path, extra: &[PathBuf]) -> Vec<PathBuf> {
    std::iter::once(dir).chain(extra.iter().map(PathBuf::as_path)).filter_map(|d| d.canonicalize().ok()).collect()
}

/// Reads one imported file: resolved, inside a root, a regular file, within `limit`.
fn read_one(path: &Path, roots: &[PathBuf], limit: u64) -> Result<String, Refusal> {
    let resolved = path.canonicalize().map_err(Refusal::Io)?;
    if !roots.iter().any(|r| resolved.starts_with(r)) {
        return Err(Refusal::Outside);
    }
    // The resolved path has no link left; the open refuses one that appears meanwhile.
    let bytes = crate::input::read_bytes(&resolved, limit, true)?;
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        Refusal::Io(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("it is not valid UTF-8 (byte offset {at})"),
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn imports_stay_inside_the_allowed_folders() {
        let base = std::env::temp_dir().join(format!("opq-import-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let (inner, other) = (base.join("scenario"), base.join("other"));
        std::fs::create_dir_all(inner.join("sub")).unwrap();
        std::fs::create_dir_all(&other).unwrap();
        std::fs::write(inner.join("sub/a.tra"), "1 1 1\n").unwrap();
        std::fs::write(other.join("b.tra"), "secret\n").unwrap();
        let src = "scenario s\nmodel prism \"sub/a.tra\" labels \"../other/b.tra\"\ntask F a\nsecret F a\n";
        let scenario = inner.join("s.opq");
        let files = read_imports_with(src, &scenario, &Settings::default());
        assert_eq!(files.get("sub/a.tra").unwrap().as_deref().ok(), Some("1 1 1\n"));
        let e = files.get("../other/b.tra").unwrap().clone().unwrap_err();
        assert_eq!(e.code, crate::diag::Code::ImportOutside, "{e:?}");
        assert!(!e.reason.contains("secret"));
        let allowed = Settings { import_dirs: vec![other.clone()], ..Settings::default() };
        let files = read_imports_with(src, &scenario, &allowed);
        assert_eq!(files.get("../other/b.tra").unwrap().as_deref().ok(), Some("secret\n"));
        let small = Settings { max_bytes: Some(3), ..Settings::default() };
        let e = read_imports_with(src, &scenario, &small).get("sub/a.tra").unwrap().clone().unwrap_err();
        assert_eq!(e.code, crate::diag::Code::Limit, "{e:?}");
        let _ = std::fs::remove_dir_all(&base);
    }
}
