//! Reading the files opq is given, within bounds: the scenario (`opq check FILE`, ...),
//! the files it imports (`model prism "m.tra" ...`) and policy files (`--policy`).
//!
//! - Every file is bounded in size before it is read: a regular file's size is checked
//!   first, and every file is read through `Read::take(limit + 1)`, so that one that
//!   grows while it is read, or a device that never ends (`/dev/zero`), stops at the
//!   limit too. The limits are [`MAX_SCENARIO_BYTES`], [`MAX_IMPORT_BYTES`] and
//!   [`MAX_POLICY_BYTES`]; `--max-input-bytes N` sets all three.
//! - The scenario and a policy file are named by the user on the command line, so they
//!   may be any readable file (a pipe such as `<(...)` included). An imported file is
//!   named by the scenario's text, so it must be a regular file, opened without
//!   blocking (a FIFO cannot hang the open) and checked on the opened handle, and it
//!   must lie inside the scenario's folder or a folder given with `--import-dir`
//!   ([`crate::import`] checks that).

use crate::diag::{Code, Diagnostic};
use crate::limit::group;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::RwLock;

/// The largest scenario read (64 MiB): far more than any scenario opq can compile.
pub const MAX_SCENARIO_BYTES: u64 = 64 << 20;
/// The largest imported model file read (256 MiB): a `.tra` file of this size holds
/// more transitions than the product construction accepts by default.
pub const MAX_IMPORT_BYTES: u64 = 256 << 20;
/// The largest policy file read (256 MiB).
pub const MAX_POLICY_BYTES: u64 = 256 << 20;

/// What a file is to opq, which decides its size limit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Scenario,
    Import,
    Policy,
}

impl Kind {
    pub fn default_limit(self) -> u64 {
        match self {
            Kind::Scenario => MAX_SCENARIO_BYTES,
            Kind::Import => MAX_IMPORT_BYTES,
            Kind::Policy => MAX_POLICY_BYTES,
        }
    }
    fn noun(self) -> &'static str {
        match self {
            Kind::Scenario => "a scenario",
            Kind::Import => "an imported file",
            Kind::Policy => "a policy file",
        }
    }
}

/// What the user allows opq to read beyond the defaults: `--max-input-bytes` and
/// `--import-dir` on the command line, the `importDirs` initialization option of the
/// language server.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Settings {
    /// The size limit of every input file, instead of the defaults of [`Kind`].
    pub max_bytes: Option<u64>,
    /// Folders (besides the scenario's own) that imports may come from.
    pub import_dirs: Vec<PathBuf>,
}

impl Settings {
    /// The size limit of a file of this kind.
    pub fn limit(&self, kind: Kind) -> u64 {
        self.max_bytes.unwrap_or(kind.default_limit())
    }
}

static SETTINGS: RwLock<Settings> = RwLock::new(Settings { max_bytes: None, import_dirs: Vec::new() });

/// Sets the process's settings (the command line does, once, before any file is read).
pub fn configure(s: Settings) {
    *SETTINGS.write().unwrap_or_else(|e| e.into_inner()) = s;
}

/// Adds folders imports may come from (the language server's `importDirs`).
pub fn allow_import_dirs(dirs: impl IntoIterator<Item = PathBuf>) {
    SETTINGS.write().unwrap_or_else(|e| e.into_inner()).import_dirs.extend(dirs);
}

/// The process's settings.
pub fn settings() -> Settings {
    SETTINGS.read().unwrap_or_else(|e| e.into_inner()).clone()
}

/// Why a file was not read.
#[derive(Debug)]
pub enum Refusal {
    /// The operating system's error opening or reading it.
    Io(std::io::Error),
    /// It is not a regular file; what it is instead ("a FIFO", "a directory", ...).
    NotAFile(&'static str),
    /// It is larger than the limit. `at_least`: it was read up to the limit and went on
    /// (a device, a pipe, a file that grew), so `size` is a lower bound.
    TooLarge { size: u64, limit: u64, at_least: bool },
    /// An import outside the folders it may come from, once `..` and links are resolved.
    Outside,
}

impl Refusal {
    /// The diagnostic code of the refusal.
    pub fn code(&self) -> Code {
        match self {
            Refusal::Io(_) => Code::Io,
            Refusal::NotAFile(_) => Code::NotAFile,
            Refusal::TooLarge { .. } => Code::Limit,
            Refusal::Outside => Code::ImportOutside,
        }
    }

    /// Why the file of kind `kind` was not read, to follow "cannot read FILE: ".
    pub fn reason(&self, kind: Kind) -> String {
        match self {
            Refusal::Io(e) => e.to_string(),
            Refusal::NotAFile(what) => format!("it is {what}, not a regular file"),
            Refusal::TooLarge { limit, at_least: true, .. } => {
                format!("it has more than {} bytes, the limit for {}", group(*limit), kind.noun())
            }
            Refusal::TooLarge { size, limit, at_least: false } => {
                format!("it has {} bytes, over the limit of {} bytes for {}", group(*size), group(*limit), kind.noun())
            }
            Refusal::Outside => {
                "it lies outside the scenario's folder (with `..` and links resolved) and every `--import-dir`"
                    .to_string()
            }
        }
    }

    /// What to do about it.
    pub fn help(&self) -> String {
        match self {
            Refusal::Io(_) => "check the path and its permissions".into(),
            Refusal::NotAFile(_) => "opq reads imported files only from regular files; copy the data into a file".into(),
            Refusal::TooLarge { size, .. } => format!(
                "check that this is the right file; raise the limit with `--max-input-bytes {}` if it is",
                size.saturating_mul(2).max(1)
            ),
            Refusal::Outside => "imports are read from the scenario's folder and below; move the file there, or allow its folder with `--import-dir DIR` (in an editor, the language server's `importDirs` option)".into(),
        }
    }

    /// The refusal as a diagnostic about the file `name` of kind `kind` (without a place:
    /// the caller adds the span of the path in the scenario, if there is one).
    pub fn diagnostic(&self, name: &str, kind: Kind) -> Diagnostic {
        Diagnostic::error(self.code(), format!("cannot read {}: {}", crate::diag::excerpt(name), self.reason(kind)))
            .help(self.help())
    }
}

/// What a file type is, for a refusal.
fn describe(t: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_dir() { "a folder" } else { "not a regular file" }
}

/// Opens `path` for reading; `regular_only` without blocking (a FIFO with no writer
/// would block a plain open forever) and without following a link at the last step.
fn open(path: &Path, regular_only: bool) -> std::io::Result<std::fs::File> {
    let mut o = std::fs::OpenOptions::new();
    o.read(true);
    #[cfg(unix)]
    if regular_only {
        use std::os::unix::fs::OpenOptionsExt;
        o.custom_flags(libc::O_NONBLOCK | libc::O_NOFOLLOW);
    }
    o.open(path)
}

/// Reads at most `limit` bytes of `path`. With `regular_only`, anything but a regular
/// file is refused on the opened handle, before a byte is read.
pub fn read_bytes(path: &Path, limit: u64, regular_only: bool) -> Result<Vec<u8>, Refusal> {
    let file = open(path, regular_only).map_err(Refusal::Io)?;
    let meta = file.metadata().map_err(Refusal::Io)?;
    if meta.is_file() && meta.len() > limit {
        return Err(Refusal::TooLarge { size: meta.len(), limit, at_least: false });
    }
    if regular_only && !meta.is_file() {
        return Err(Refusal::NotAFile(describe(meta.file_type())));
    }
    let mut bytes = Vec::new();
    // The size a regular file claims is only a hint: the read below is bounded anyway.
    let hint = if meta.is_file() { meta.len().min(limit) } else { 0 };
    bytes
        .try_reserve_exact(hint as usize)
        .map_err(|_| Refusal::Io(std::io::Error::from(std::io::ErrorKind::OutOfMemory)))?;
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes).map_err(Refusal::Io)?;
    if bytes.len() as u64 > limit {
        return Err(Refusal::TooLarge { size: bytes.len() as u64, limit, at_least: true });
    }
    Ok(bytes)
}

/// Reads a file of `kind` that the user named, within the process's size limit.
pub fn read_named(path: &Path, kind: Kind) -> Result<Vec<u8>, Refusal> {
    read_bytes(path, settings().limit(kind), false)
}

/// Reads a file of `kind` that the user named as UTF-8 text. A refusal or invalid UTF-8
/// is a diagnostic (`opq::io` at the first bad byte, with its offset), returned with the
/// text to render it against (the valid prefix exact, bad bytes as U+FFFD).
pub fn read_text(path: &Path, kind: Kind) -> Result<String, Box<(Diagnostic, String)>> {
    let name = path.display().to_string();
    let bytes = read_named(path, kind).map_err(|r| Box::new((r.diagnostic(&name, kind), String::new())))?;
    String::from_utf8(bytes).map_err(|e| Box::new(invalid_utf8(&name, e.as_bytes(), e.utf8_error())))
}

/// The diagnostic for a file that is not UTF-8, and the text to show it against.
fn invalid_utf8(name: &str, bytes: &[u8], e: std::str::Utf8Error) -> (Diagnostic, String) {
    let at = e.valid_up_to();
    let prefix = &bytes[..at];
    let line = prefix.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = prefix.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    // The prefix is valid UTF-8 by definition.
    let column = std::str::from_utf8(&prefix[line_start..]).map_or(0, |s| s.chars().count()) + 1;
    let shown = String::from_utf8_lossy(bytes).into_owned();
    let d = Diagnostic::error(
        Code::Io,
        format!(
            "{} is not valid UTF-8: byte 0x{:02X} at byte offset {at} (line {line}, column {column})",
            crate::diag::escape_controls(name),
            bytes[at]
        ),
    )
    .at(crate::diag::Span::new(at, at + '\u{fffd}'.len_utf8()), "not UTF-8")
    .help("opq reads scenarios as UTF-8: re-save the file as UTF-8 (e.g. `iconv -f latin1 -t utf-8`)");
    (d, shown)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("opq-input-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn files_are_bounded_before_and_while_they_are_read() {
        let d = temp("bounds");
        let f = d.join("a");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_bytes(&f, 10, true).unwrap(), b"0123456789");
        assert!(matches!(read_bytes(&f, 9, true), Err(Refusal::TooLarge { size: 10, limit: 9, at_least: false })));
        // A device that never ends stops one byte past the limit.
        assert!(matches!(
            read_bytes(Path::new("/dev/zero"), 1000, false),
            Err(Refusal::TooLarge { size: 1001, at_least: true, .. })
        ));
        assert!(matches!(read_bytes(Path::new("/dev/zero"), 1000, true), Err(Refusal::NotAFile("a character device"))));
        assert!(matches!(read_bytes(&d, 1000, true), Err(Refusal::NotAFile("a folder"))));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn a_fifo_is_refused_without_blocking() {
        let d = temp("fifo");
        let f = d.join("p");
        assert!(std::process::Command::new("mkfifo").arg(&f).status().unwrap().success());
        assert!(matches!(read_bytes(&f, 1000, true), Err(Refusal::NotAFile("a FIFO"))));
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn refusals_are_coded_diagnostics() {
        let d = Refusal::TooLarge { size: 2000, limit: 1000, at_least: true }.diagnostic("x.opq", Kind::Scenario);
        assert_eq!(d.code, Code::Limit);
        assert!(d.message.contains("more than 1,000 bytes, the limit for a scenario"), "{}", d.message);
        assert!(d.help.unwrap().contains("--max-input-bytes 4000"));
        let d = Refusal::NotAFile("a FIFO").diagnostic("p", Kind::Import);
        assert_eq!(d.code, Code::NotAFile);
        let d = Refusal::Outside.diagnostic("../../etc/passwd", Kind::Import);
        assert_eq!(d.code, Code::ImportOutside);
        assert!(d.help.unwrap().contains("--import-dir"));
    }
}
