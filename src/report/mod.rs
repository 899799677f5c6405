//! Output for people and programs, on top of the pipeline (next to [`crate::cli`]):
//! the formats of `opq compile` ([`compile`]), the meaning of the policy's memory
//! ([`knowledge`], which lives with the policy), the exact trade-off curve of `opq frontier` ([`frontier`]) and
//! the pictures of `opq render` ([`render`]) and the explained plays of
//! `opq explain-play` ([`witness`]).
//! The pipeline computes; this module only reads its results and prints them.

pub mod compile;
pub mod design;
pub mod frontier;
pub use crate::policy::knowledge;
pub mod render;
pub mod svg;
pub mod witness;

use std::path::Path;

/// Every file the report commands write goes through this one function, so that it can
/// be pointed at a shared safe-output module in one place.
pub fn write_file(path: &Path, data: &[u8]) -> std::io::Result<()> {
    crate::output::write_file(path, data)
}
