//! The shipped scenarios: `examples/*.opq` and every `.opq` under `docs/`, relative to
//! the repository, in a stable order (shared by the tests that run every example).

use std::path::{Path, PathBuf};

pub fn scenarios() -> Vec<PathBuf> {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut found = Vec::new();
    let mut folders = vec![PathBuf::from("examples"), PathBuf::from("docs")];
    while let Some(dir) = folders.pop() {
        let Ok(entries) = std::fs::read_dir(Path::new(root).join(&dir)) else { continue };
        for e in entries.flatten() {
            let rel = dir.join(e.file_name());
            match e.file_type() {
                Ok(t) if t.is_dir() => folders.push(rel),
                Ok(t) if t.is_file() && rel.extension().is_some_and(|x| x == "opq") => found.push(rel),
                _ => {}
            }
        }
    }
    found.sort();
    assert!(found.len() >= 3, "the shipped examples were not found: {found:?}");
    found
}
