//! Writing results: the single way opq puts a result on stdout or into a file.
//!
//! Every command that prints or writes a file goes through [`emit`] (or, to handle the
//! outcome itself, [`write`]; for a result written as it is made, [`emit_with`]). The
//! rules (issue 10):
//! - a regular file is replaced atomically: a temporary file in the same folder, written,
//!   synced, then renamed over the target, so a reader sees the old or the new contents,
//!   never half of them, and a failure leaves the old file as it was;
//! - a symbolic link is followed: its target is written and the link stays;
//! - a character or block device or a FIFO is opened and written in place (no rename);
//! - anything else (a folder, a socket) is never replaced: that is an error;
//! - every write error is an `opq::io` diagnostic and exit code 1, except a closed pipe on
//!   stdout (`opq … | head`), which ends quietly with 0. Rust ignores SIGPIPE, so the
//!   closed pipe arrives as an `EPIPE` error and is recognised here.
//!
//! Diagnostics go to stderr through [`report`], which never panics (unlike `eprintln!`).

use crate::diag::{self, Code, Diagnostic, Style};
use std::fs::{self, File, OpenOptions};
use std::io::{self, IsTerminal, Write};
use std::path::{Path, PathBuf};

/// Where a result goes.
#[derive(Clone, Copy, Debug)]
pub enum Target<'a> {
    Stdout,
    File(&'a Path),
}

impl<'a> Target<'a> {
    /// `-o PATH` when given, stdout otherwise.
    pub fn of(output: Option<&'a Path>) -> Target<'a> {
        output.map_or(Target::Stdout, Target::File)
    }
}

/// How a successful write ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Written {
    All,
    /// The reader of stdout went away (a closed pipe); the rest was dropped on purpose.
    ClosedPipe,
}

/// Writes `data` to `target`, reports a failure on stderr, and returns the exit code:
/// 0 when written (or when stdout's pipe was closed), 1 on a write error.
pub fn emit(target: Target<'_>, data: &[u8]) -> i32 {
    emit_with(target, |w| w.write_all(data))
}

/// [`emit`] for a result written as it is made (one too big to hold): `make` writes it
/// to the (buffered) writer it is given, by the same rules.
pub fn emit_with(target: Target<'_>, make: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> i32 {
    match write_with(target, make) {
        Ok(_) => 0,
        Err(d) => {
            report(&[d], "", "");
            1
        }
    }
}

/// Writes `data` to `target`; a failure is an `opq::io` diagnostic.
pub fn write(target: Target<'_>, data: &[u8]) -> Result<Written, Diagnostic> {
    write_with(target, |w| w.write_all(data))
}

/// [`write`] for a result written as it is made (see [`emit_with`]).
pub fn write_with(
    target: Target<'_>,
    make: impl FnOnce(&mut dyn Write) -> io::Result<()>,
) -> Result<Written, Diagnostic> {
    match target {
        Target::Stdout => match write_stdout(make) {
            Ok(()) => Ok(Written::All),
            Err(e) if e.kind() == io::ErrorKind::BrokenPipe => Ok(Written::ClosedPipe),
            Err(e) => Err(Diagnostic::error(Code::Io, format!("cannot write the result to stdout: {e}"))
                .help("check where stdout goes: the disk may be full or the device may refuse writes")),
        },
        Target::File(path) => write_file_with(path, make).map(|()| Written::All).map_err(|e| {
            Diagnostic::error(
                Code::Io,
                format!("cannot write {}: {e}", diag::escape_controls(&path.display().to_string())),
            )
            .help("check the path, its folder's permissions and the free space; nothing was replaced")
        }),
    }
}

fn write_stdout(make: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let mut out = io::BufWriter::new(io::stdout().lock());
    make(&mut out)?;
    out.flush()
}

/// Writes `data` to the file `path` by the rules of this module.
pub fn write_file(path: &Path, data: &[u8]) -> io::Result<()> {
    write_file_with(path, |w| w.write_all(data))
}

/// [`write_file`] for a result written as it is made (see [`emit_with`]).
pub fn write_file_with(path: &Path, make: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let target = follow_links(path)?;
    match fs::metadata(&target) {
        Ok(m) if m.is_file() => replace_atomically(&target, make, Some(m.permissions())),
        Ok(m) if is_device_or_fifo(&m) => {
            let mut f = io::BufWriter::new(OpenOptions::new().write(true).open(&target)?);
            make(&mut f)?;
            f.flush()
        }
        Ok(m) => Err(io::Error::other(format!(
            "it is {}, not a regular file, and opq replaces only regular files",
            if m.is_dir() { "a folder" } else { "a special file" }
        ))),
        Err(e) if e.kind() == io::ErrorKind::NotFound => replace_atomically(&target, make, None),
        Err(e) => Err(e),
    }
}

/// The path a chain of symbolic links ends at (itself when it is no link). A dangling
/// link gives the path its target would have, which is then created.
fn follow_links(path: &Path) -> io::Result<PathBuf> {
    let mut p = path.to_path_buf();
    // The same bound as Linux's for a chain of links (ELOOP past it).
    for _ in 0..40 {
        match fs::symlink_metadata(&p) {
            Ok(m) if m.file_type().is_symlink() => {
                let next = fs::read_link(&p)?;
                p = if next.is_absolute() { next } else { parent_of(&p).join(next) };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
}

fn parent_of(p: &Path) -> &Path {
    p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

#[cfg(unix)]
fn is_device_or_fifo(m: &fs::Metadata) -> bool {
    use std::os::unix::fs::FileTypeExt;
    let t = m.file_type();
    t.is_char_device() || t.is_block_device() || t.is_fifo()
}

#[cfg(not(unix))]
fn is_device_or_fifo(_: &fs::Metadata) -> bool {
    false
}

/// A temporary file beside `path`, written and synced, then renamed over `path`. The
/// replaced file's permissions carry over.
fn replace_atomically(
    path: &Path,
    make: impl FnOnce(&mut dyn Write) -> io::Result<()>,
    permissions: Option<fs::Permissions>,
) -> io::Result<()> {
    let dir = parent_of(path);
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let (tmp, file) = temporary(dir, &name)?;
    let res = (|| {
        let mut buffered = io::BufWriter::new(file);
        make(&mut buffered)?;
        let file = buffered.into_inner().map_err(|e| e.into_error())?;
        if let Some(p) = permissions {
            file.set_permissions(p)?;
        }
        file.sync_all()?;
        drop(file);
        fs::rename(&tmp, path)?;
        // Make the rename itself durable; not every file system can sync a folder.
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if res.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    res
}

/// Creates a new file `.NAME.opq-tmp.PID.N` in `dir` that did not exist before.
fn temporary(dir: &Path, name: &str) -> io::Result<(PathBuf, File)> {
    let pid = std::process::id();
    let mut last = None;
    for n in 0..100 {
        let tmp = dir.join(format!(".{name}.opq-tmp.{pid}.{n}"));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last.unwrap_or_else(|| io::Error::other("no free temporary file name")))
}

/// Diagnostics style for stderr: colour and Unicode only on a terminal.
pub fn stderr_style() -> Style {
    let tty = io::stderr().is_terminal();
    let color = tty && std::env::var_os("NO_COLOR").is_none();
    Style { color, unicode: tty, width: 100 }
}

/// `--quiet`: warnings are dropped, errors still reported.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

pub fn set_quiet(quiet: bool) {
    QUIET.store(quiet, std::sync::atomic::Ordering::Relaxed);
}

/// Whether `--quiet` was given (no progress either).
pub fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// Renders diagnostics of the file `name` (with its `source`) on stderr (errors only under
/// `--quiet`).
pub fn report(diags: &[Diagnostic], name: &str, source: &str) {
    let kept: Vec<Diagnostic>;
    let diags = if QUIET.load(std::sync::atomic::Ordering::Relaxed) {
        kept = diags.iter().filter(|d| d.is_error()).cloned().collect();
        &kept[..]
    } else {
        diags
    };
    if diags.is_empty() {
        return;
    }
    message(&diag::render(diags, name, source, stderr_style()));
}

/// Writes `text` on stderr. A failing stderr has nowhere left to be reported, so it is
/// ignored rather than a panic (`eprintln!` would panic).
pub fn message(text: &str) {
    let mut err = io::stderr().lock();
    let _ = err.write_all(text.as_bytes());
    let _ = err.flush();
}

/// Writes one line on stderr, ignoring a failing stderr (see [`message`]); what
/// [`say!`](crate::say) expands to.
pub fn say_line(args: std::fmt::Arguments<'_>) {
    crate::progress::suspend(|| {
        let mut err = io::stderr().lock();
        let _ = writeln!(err, "{args}");
        let _ = err.flush();
    });
}

/// `eprintln!` that never panics: the one way opq prints a note, a trace line or the
/// list of files an export wrote on stderr. A full or closed stderr (`2>/dev/full`)
/// drops the line instead of ending opq with a panic. Results go to stdout through
/// [`emit`], diagnostics through [`report`]; nothing in `src/` uses the `print` macros
/// (a test greps for them).
#[macro_export]
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::output::say_line(format_args!($($arg)*))
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("opq-output-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn regular_files_are_replaced_and_keep_their_permissions() {
        let d = scratch("regular");
        let f = d.join("out.json");
        write_file(&f, b"one").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"one");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            fs::set_permissions(&f, fs::Permissions::from_mode(0o640)).unwrap();
            write_file(&f, b"two").unwrap();
            assert_eq!(fs::metadata(&f).unwrap().permissions().mode() & 0o777, 0o640);
        }
        assert_eq!(fs::read(&f).unwrap(), b"two");
        // No temporary file is left behind.
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        let _ = fs::remove_dir_all(&d);
    }

    #[cfg(unix)]
    #[test]
    fn links_are_followed_and_folders_refused() {
        let d = scratch("links");
        let target = d.join("real.json");
        fs::write(&target, b"old").unwrap();
        let link = d.join("link.json");
        std::os::unix::fs::symlink("real.json", &link).unwrap();
        write_file(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&target).unwrap(), b"new");
        // A dangling link creates its target.
        let dangling = d.join("dangling.json");
        std::os::unix::fs::symlink("made.json", &dangling).unwrap();
        write_file(&dangling, b"x").unwrap();
        assert_eq!(fs::read(d.join("made.json")).unwrap(), b"x");
        let e = write_file(&d, b"x").unwrap_err();
        assert!(e.to_string().contains("a folder"), "{e}");
        // A loop of links is an error, not a hang.
        std::os::unix::fs::symlink("loop2", d.join("loop1")).unwrap();
        std::os::unix::fs::symlink("loop1", d.join("loop2")).unwrap();
        assert!(write_file(&d.join("loop1"), b"x").is_err());
        let _ = fs::remove_dir_all(&d);
    }

    /// A result written as it is made replaces the file only when all of it is written:
    /// a failure part way leaves the old file and no temporary one.
    #[test]
    fn a_result_made_while_written_replaces_the_file_whole_or_not_at_all() {
        let d = scratch("streamed");
        let f = d.join("out.json");
        write_file(&f, b"old").unwrap();
        let e = write_file_with(&f, |w| {
            w.write_all(&[b'x'; 100_000])?;
            Err(io::Error::other("the result failed part way"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("part way"), "{e}");
        assert_eq!(fs::read(&f).unwrap(), b"old");
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        write_file_with(&f, |w| (0..1000).try_for_each(|i| write!(w, "{i},"))).unwrap();
        let expected: String = (0..1000).map(|i| format!("{i},")).collect();
        assert_eq!(fs::read_to_string(&f).unwrap(), expected);
        assert_eq!(fs::read_dir(&d).unwrap().count(), 1);
        let _ = fs::remove_dir_all(&d);
    }
}
