//! Reading the files a scenario imports (`model prism "m.tra" labels "m.lab" ...`):
//! the IO half of the import, on top of the pipeline (whose core does no IO). Paths are
//! relative to the scenario's folder. What cannot be read is passed down as the reason,
//! so the checker reports it at the file's name in the scenario.

use crate::check::Files;
use std::path::Path;

/// The largest imported file read (1 GiB): beyond that the model would not fit anyway.
pub const MAX_FILE_BYTES: u64 = 1 << 30;

/// Reads every file the scenario `source` (at `scenario`) imports. A source that does
/// not parse imports nothing; the pipeline reports its syntax error.
pub fn read_imports(source: &str, scenario: &Path) -> Files {
    let Ok(ast) = crate::syntax::parse(source) else {
        return Files::default();
    };
    let dir = scenario.parent().unwrap_or(Path::new(""));
    let mut files = Files::default();
    for p in crate::check::prism::imported_paths(&ast.decls) {
        if files.get(&p).is_some() {
            continue;
        }
        let path = dir.join(&p);
        let text = match std::fs::metadata(&path) {
            Ok(m) if m.len() > MAX_FILE_BYTES => {
                Err(format!("it has {} bytes, more than the {MAX_FILE_BYTES} opq reads", m.len()))
            }
            _ => std::fs::read_to_string(&path).map_err(|e| e.to_string()),
        };
        files.files.push((p, text));
    }
    files
}
