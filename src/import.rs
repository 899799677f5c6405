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
//!
//! A refusal must not tell the scenario's author anything about files outside those
//! folders, not even whether one exists. So the path is first checked as written (an
//! absolute path or `..` that climbs out is refused before any file system call on it),
//! then resolved and checked again (links); a path that does not resolve is judged by
//! the deepest part of it that does, or by where its dangling link points.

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
    let written_roots = written_roots(dir, &settings.import_dirs);
    let limit = settings.limit(Kind::Import);
    let mut files = Files::default();
    for p in paths {
        if files.get(&p).is_some() {
            continue;
        }
        let text = read_one(&dir.join(&p), &written_roots, &roots, limit).map_err(|r| ImportError {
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

/// The folders imports may come from as written (absolute, `.` and `..` removed by
/// their text), for the check of a path as written.
fn written_roots(dir: &Path, extra: &[PathBuf]) -> Vec<PathBuf> {
    std::iter::once(dir).chain(extra.iter().map(PathBuf::as_path)).filter_map(lexical).collect()
}

/// `path` made absolute (against the working folder) with `.` and `..` removed by
/// their text alone, without asking the file system (`..` at the root stays there).
fn lexical(path: &Path) -> Option<PathBuf> {
    use std::path::Component;
    let mut out = PathBuf::new();
    for c in std::path::absolute(path).ok()?.components() {
        match c {
            Component::Prefix(_) | Component::RootDir | Component::Normal(_) => out.push(c),
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
        }
    }
    Some(out)
}

/// Resolves `path` (links and `..`) and checks that it lies in a root. A path that does
/// not resolve is outside when the deepest prefix of it that resolves is, or when it is
/// a dangling link pointing outside: a missing file outside gets the same refusal as
/// an existing one. `hops` bounds a chain of dangling links.
fn resolve_inside(path: &Path, roots: &[PathBuf], hops: u32) -> Result<PathBuf, Refusal> {
    let inside = |p: &Path| roots.iter().any(|r| p.starts_with(r));
    let err = match path.canonicalize() {
        Ok(resolved) if inside(&resolved) => return Ok(resolved),
        Ok(_) => return Err(Refusal::Outside),
        Err(e) => e,
    };
    let parent = path.parent().unwrap_or(Path::new("."));
    if let Ok(m) = std::fs::symlink_metadata(path)
        && m.file_type().is_symlink()
        && let (Ok(target), Ok(at)) = (std::fs::read_link(path), parent.canonicalize())
    {
        // A dangling link: judged by where it points, from its resolved folder.
        if hops >= 40 {
            return Err(if inside(&at) { Refusal::Io(err) } else { Refusal::Outside });
        }
        return resolve_inside(&at.join(target), roots, hops + 1);
    }
    for a in path.ancestors().skip(1) {
        if let Ok(resolved) = a.canonicalize() {
            return Err(if inside(&resolved) { Refusal::Io(err) } else { Refusal::Outside });
        }
    }
    Err(Refusal::Outside)
}

/// Reads one imported file: inside a root as written and once resolved, a regular
/// file, within `limit`. `written`: the roots as [`written_roots`] gives them.
fn read_one(path: &Path, written: &[PathBuf], roots: &[PathBuf], limit: u64) -> Result<String, Refusal> {
    // As written first: no file system call on a path that climbs out of the folders.
    let as_written = lexical(path).ok_or(Refusal::Outside)?;
    if !written.iter().chain(roots).any(|r| as_written.starts_with(r)) {
        return Err(Refusal::Outside);
    }
    let resolved = resolve_inside(path, roots, 0)?;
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
    fn paths_as_written_lose_dot_and_dotdot_by_their_text() {
        let cwd = std::env::current_dir().unwrap();
        assert_eq!(lexical(Path::new("/a/./b/../c")).unwrap(), Path::new("/a/c"));
        assert_eq!(lexical(Path::new("/a/../../../etc")).unwrap(), Path::new("/etc"));
        assert_eq!(lexical(Path::new("x/../y")).unwrap(), cwd.join("y"));
        let roots = written_roots(Path::new("/s/scenario"), &[PathBuf::from("/s/other")]);
        assert_eq!(roots, [PathBuf::from("/s/scenario"), PathBuf::from("/s/other")]);
    }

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
