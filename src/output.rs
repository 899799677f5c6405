//! Writing results: the single way opq puts a result on stdout or into a file.
//!
//! Every command that prints or writes a file goes through [`emit`] (or, to handle the
//! outcome itself, [`write`]; for a result written as it is made, [`emit_with`]); `opq
//! export` writes its folder of files through [`write_into`], and `opq fmt` rewrites
//! files through [`rewrite`]. The rules:
//! - every file opq makes is a [`Staged`] temporary file (`.NAME.opq-tmp.PID.N`, created
//!   with `O_CREAT|O_EXCL`, so nothing already there is opened), written, synced, then
//!   renamed over the target, so a reader sees the old or the new contents, never half of
//!   them, and a failure (or SIGINT, SIGTERM, SIGHUP) leaves the old file as it was and
//!   no temporary file behind;
//! - `-o FILE`: a regular file is replaced that way, keeping its permissions; a symbolic
//!   link the user names is followed (its target is replaced, the link stays); a
//!   character or block device or a FIFO is opened and written in place (no rename);
//!   anything else (a folder, a socket) is never replaced: that is an error;
//! - `opq export … DIR`: each file is a new file in `DIR` (a link or FIFO of its name is
//!   replaced, not written through), and all are written before any is renamed;
//! - `opq fmt FILE`: the file keeps its permissions, owner and group, and is refused
//!   when it is read-only, its owner cannot be kept, or it changed since it was read;
//! - every write error is an `opq::io` diagnostic and exit code 1, except a closed pipe on
//!   stdout (`opq … | head`), which ends quietly with 0. Rust ignores SIGPIPE, so the
//!   closed pipe arrives as an `EPIPE` error and is recognised here.
//!
//! Diagnostics go to stderr through [`report`], which never panics (unlike `eprintln!`).

mod temp;

pub use temp::{Keep, PartialCommit, Staged, commit_all, leave_signals_alone};

use crate::diag::{self, Code, Diagnostic, Style};
use std::fs::{self, OpenOptions};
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
        Ok(m) if m.is_file() => replace(&target, Keep::Like(&m), make),
        Ok(m) if is_device_or_fifo(&m) => {
            let mut f = io::BufWriter::new(OpenOptions::new().write(true).open(&target)?);
            make(&mut f)?;
            f.flush()
        }
        Ok(m) => Err(io::Error::other(format!(
            "it is {}, not a regular file, and opq replaces only regular files",
            if m.is_dir() { "a folder" } else { "a special file" }
        ))),
        Err(e) if e.kind() == io::ErrorKind::NotFound => replace(&target, Keep::Nothing, make),
        Err(e) => Err(e),
    }
}

/// A staged file for `path`, written, synced and renamed over it.
fn replace(path: &Path, keep: Keep<'_>, make: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
    let mut staged = Staged::create(path, keep)?;
    staged.write_with(make)?;
    staged.commit()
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
                p = if next.is_absolute() { next } else { temp::parent_of(&p).join(next) };
            }
            _ => return Ok(p),
        }
    }
    Err(io::Error::other("too many levels of symbolic links"))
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

/// What a file that is not a regular one is, for a message.
fn kind_of(m: &fs::Metadata) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = m.file_type();
        if t.is_fifo() {
            return "a FIFO";
        }
        if t.is_char_device() || t.is_block_device() {
            return "a device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    if m.is_dir() {
        "a folder"
    } else if m.file_type().is_symlink() {
        "a symbolic link"
    } else {
        "a special file"
    }
}

fn shown(p: &Path) -> String {
    diag::escape_controls(&p.display().to_string()).into_owned()
}

/// Writes files named `names` into the folder `dir` together (`opq export`): `make(i, w)`
/// writes the contents of `names[i]`. Each is a new file made in `dir`, and whatever had
/// its name there (a file, a link, a FIFO) is replaced by a rename, never written through,
/// so nothing outside `dir` changes. All are written to temporary files before any is
/// renamed: a failure while writing leaves `dir` as it was, and a failed rename (rare:
/// the folder changed meanwhile) is reported with the files already new and those still
/// as before. A name that is a folder in `dir` is refused before anything is written.
pub fn write_into(
    dir: &Path,
    names: &[&str],
    mut make: impl FnMut(usize, &mut dyn Write) -> io::Result<()>,
) -> Result<(), Diagnostic> {
    let unchanged = || format!("nothing in {} was changed", shown(dir));
    let mut staged = Vec::with_capacity(names.len());
    for (i, name) in names.iter().enumerate() {
        let dest = dir.join(name);
        let cannot =
            |e: &dyn std::fmt::Display| Diagnostic::error(Code::Io, format!("cannot write {}: {e}", shown(&dest)));
        if Path::new(name).file_name() != Some(std::ffi::OsStr::new(name)) {
            return Err(cannot(&"not a plain file name").help(unchanged()));
        }
        let old = match fs::symlink_metadata(&dest) {
            Ok(m) if m.is_dir() => {
                return Err(cannot(&"it is a folder, and opq replaces only files")
                    .help(format!("{}; move the folder away and export again", unchanged())));
            }
            Ok(m) => Some(m),
            Err(e) if e.kind() == io::ErrorKind::NotFound => None,
            Err(e) => return Err(cannot(&e).help(unchanged())),
        };
        // A replaced regular file keeps its permissions; a link's target is not looked at.
        let keep = match &old {
            Some(m) if m.is_file() => Keep::Like(m),
            _ => Keep::Nothing,
        };
        let mut s = Staged::create(&dest, keep).map_err(|e| {
            cannot(&e).help(format!("{}: check the folder's permissions and the free space", unchanged()))
        })?;
        s.write_with(|w| make(i, w))
            .map_err(|e| cannot(&e).help(format!("{}: check the free space and the file size limit", unchanged())))?;
        staged.push(s);
    }
    temp::commit_all(staged).map_err(|p| {
        let names = |ps: &[PathBuf]| {
            let v: Vec<String> = ps.iter().map(|p| p.file_name().map_or(shown(p), |n| shown(Path::new(n)))).collect();
            if v.is_empty() { "none".to_string() } else { v.join(", ") }
        };
        Diagnostic::error(
            Code::Io,
            format!(
                "cannot rename the new {} into place: {}; in {} these are new: {}; these are as before: {}",
                p.stale.first().map_or_else(String::new, |d| shown(d)),
                p.error,
                shown(dir),
                names(&p.renamed),
                names(&p.stale)
            ),
        )
        .help("the files were not all replaced: fix the cause and export again")
    })
}

/// A file as it was before opq read it, for [`rewrite`].
#[derive(Debug)]
pub struct Original {
    /// The file itself, at the end of any chain of links (the links stay).
    path: PathBuf,
    meta: fs::Metadata,
}

impl Original {
    /// Looks at `path` before it is read.
    pub fn before_reading(path: &Path) -> io::Result<Original> {
        let path = follow_links(path)?;
        let meta = fs::symlink_metadata(&path)?;
        Ok(Original { path, meta })
    }

    /// Whether the file is still the one read, with the contents `read`: the same bytes,
    /// then the same file (device and inode), length and modification time. The bytes
    /// come first, so that a change made while they are read shows in the time.
    fn unchanged(&self, read: &[u8]) -> bool {
        if !matches!(crate::input::read_bytes(&self.path, read.len() as u64, true), Ok(b) if b == read) {
            return false;
        }
        let Ok(now) = fs::symlink_metadata(&self.path) else { return false };
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let (a, b) = (&self.meta, &now);
            if (a.dev(), a.ino(), a.mtime(), a.mtime_nsec()) != (b.dev(), b.ino(), b.mtime(), b.mtime_nsec()) {
                return false;
            }
        }
        now.is_file() && now.len() == self.meta.len() && now.len() == read.len() as u64
    }
}

/// Replaces a file the user asked opq to change in place (`opq fmt`), whose contents
/// were `read`, with `new`, the way an editor saves: the new file keeps the old one's
/// permissions, owner and group; a file that is not a regular one, is read-only, whose
/// owner cannot be kept, or that changed since it was read is refused and left alone.
/// `name` is the file as the user named it.
pub fn rewrite(original: &Original, read: &[u8], new: &[u8], name: &str) -> Result<(), Diagnostic> {
    let name = diag::escape_controls(name).into_owned();
    let meta = &original.meta;
    let not_rewritten = |why: String| Diagnostic::error(Code::Io, format!("{name} is not rewritten: {why}"));
    if !meta.is_file() {
        return Err(not_rewritten(format!("it is {}, not a regular file", kind_of(meta)))
            .help("opq rewrites regular files only; `opq fmt < FILE` prints the formatted text"));
    }
    if read_only(&original.path, meta) {
        return Err(not_rewritten(format!("it is read-only{}", mode_of(meta))).help(
            "make it writable (`chmod u+w`) to format it in place, or print the formatted text with `opq fmt < FILE`",
        ));
    }
    let mut staged = Staged::create(&original.path, Keep::Exactly(meta)).map_err(|e| {
        if e.kind() == io::ErrorKind::PermissionDenied {
            not_rewritten(e.to_string())
                .help("format it as its owner (or as root), or print the formatted text with `opq fmt < FILE`")
        } else {
            Diagnostic::error(Code::Io, format!("cannot write {name}: {e}")).help("check that the folder is writable")
        }
    })?;
    staged.write_with(|w| w.write_all(new)).map_err(|e| {
        Diagnostic::error(Code::Io, format!("cannot write {name}: {e}"))
            .help("check the free space; the file was left as it was")
    })?;
    if !original.unchanged(read) {
        return Err(not_rewritten("it changed since opq read it".into())
            .help("something else is writing it; run `opq fmt` again once it is done"));
    }
    staged.commit().map_err(|e| {
        Diagnostic::error(Code::Io, format!("cannot write {name}: {e}")).help("check that the folder is writable")
    })
}

/// Read-only the way editors see it: no write permission for anyone, even for root, who
/// may write anything; or none for opq's user.
#[cfg(unix)]
fn read_only(path: &Path, meta: &fs::Metadata) -> bool {
    use std::os::unix::ffi::OsStrExt;
    use std::os::unix::fs::PermissionsExt;
    if meta.permissions().mode() & 0o222 == 0 {
        return true;
    }
    let Ok(c) = std::ffi::CString::new(path.as_os_str().as_bytes()) else { return false };
    // SAFETY: `c` is a valid C string for the duration of the call.
    unsafe { libc::faccessat(libc::AT_FDCWD, c.as_ptr(), libc::W_OK, libc::AT_EACCESS) != 0 }
}

#[cfg(not(unix))]
fn read_only(_: &Path, meta: &fs::Metadata) -> bool {
    meta.permissions().readonly()
}

fn mode_of(meta: &fs::Metadata) -> String {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        format!(" (mode {:04o})", meta.permissions().mode() & 0o7777)
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        String::new()
    }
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

/// `--format json`: diagnostics go to stderr as JSON, one object per line.
static JSON_DIAGNOSTICS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Diagnostics on stderr as JSON Lines ([`diag::json`]) instead of rendered reports.
pub fn set_json_diagnostics(json: bool) {
    JSON_DIAGNOSTICS.store(json, std::sync::atomic::Ordering::Relaxed);
}

/// Renders diagnostics of the file `name` (with its `source`) on stderr (errors only under
/// `--quiet`), as miette reports or, after [`set_json_diagnostics`], one JSON object a line.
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
    if JSON_DIAGNOSTICS.load(std::sync::atomic::Ordering::Relaxed) {
        let mut lines = String::new();
        for d in diags {
            lines.push_str(&diag::json(d, name, source));
            lines.push('\n');
        }
        message(&lines);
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

    fn names_in(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(d).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[cfg(unix)]
    #[test]
    fn files_into_a_folder_are_new_files_and_change_together() {
        let d = scratch("into");
        let (dir, outside) = (d.join("dir"), d.join("outside"));
        fs::create_dir_all(&dir).unwrap();
        fs::create_dir_all(&outside).unwrap();
        fs::write(outside.join("v"), b"kept").unwrap();
        std::os::unix::fs::symlink("../outside/v", dir.join("a")).unwrap();
        std::os::unix::fs::symlink("../outside/made", dir.join("b")).unwrap();
        let text = |i: usize| format!("file {i}");
        write_into(&dir, &["a", "b", "c"], |i, w| w.write_all(text(i).as_bytes())).unwrap();
        assert_eq!(fs::read(outside.join("v")).unwrap(), b"kept", "written through a link");
        assert_eq!(names_in(&outside), ["v"], "a dangling link made a file outside");
        for (i, n) in ["a", "b", "c"].iter().enumerate() {
            let m = fs::symlink_metadata(dir.join(n)).unwrap();
            assert!(m.is_file(), "{n} is not a regular file");
            assert_eq!(fs::read_to_string(dir.join(n)).unwrap(), text(i));
        }
        // A failure while writing the second file leaves all three as they were.
        let e = write_into(&dir, &["a", "b", "c"], |i, w| {
            if i == 1 { Err(io::Error::other("the second file failed")) } else { w.write_all(b"new") }
        })
        .unwrap_err();
        assert!(e.message.contains("second file failed"), "{}", e.message);
        assert!(e.help.as_deref().unwrap().contains("nothing in"), "{:?}", e.help);
        assert_eq!(fs::read_to_string(dir.join("a")).unwrap(), text(0));
        assert_eq!(names_in(&dir), ["a", "b", "c"]);
        // A folder of a file's name is refused before anything is written.
        fs::create_dir(dir.join("d")).unwrap();
        let e = write_into(&dir, &["a", "d"], |_, w| w.write_all(b"new")).unwrap_err();
        assert!(e.message.contains("a folder"), "{}", e.message);
        assert_eq!(fs::read_to_string(dir.join("a")).unwrap(), text(0));
        assert_eq!(names_in(&dir), ["a", "b", "c", "d"]);
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_failed_rename_says_which_files_are_new_and_which_are_not() {
        let d = scratch("partial");
        for n in ["a", "b", "c"] {
            fs::write(d.join(n), b"old").unwrap();
        }
        let staged: Vec<Staged> = ["a", "b", "c"]
            .iter()
            .map(|n| {
                let mut s = Staged::create(&d.join(n), Keep::Nothing).unwrap();
                s.write_with(|w| w.write_all(b"new")).unwrap();
                s
            })
            .collect();
        // `b` becomes a folder that is not empty after its temporary was written.
        fs::remove_file(d.join("b")).unwrap();
        fs::create_dir_all(d.join("b").join("x")).unwrap();
        let p = commit_all(staged).unwrap_err();
        assert_eq!(p.renamed, [d.join("a")]);
        assert_eq!(p.stale, [d.join("b"), d.join("c")]);
        assert_eq!(fs::read(d.join("a")).unwrap(), b"new");
        assert_eq!(fs::read(d.join("c")).unwrap(), b"old");
        assert_eq!(names_in(&d), ["a", "b", "c"], "a temporary file was left");
        let _ = fs::remove_dir_all(&d);
    }

    #[test]
    fn a_file_that_changed_since_it_was_read_is_not_rewritten() {
        let d = scratch("rewrite");
        let f = d.join("x.opq");
        fs::write(&f, b"one\n").unwrap();
        let original = Original::before_reading(&f).unwrap();
        let read = fs::read(&f).unwrap();
        fs::OpenOptions::new().append(true).open(&f).unwrap().write_all(b"two\n").unwrap();
        let e = rewrite(&original, &read, b"ONE\n", "x.opq").unwrap_err();
        assert!(e.message.contains("x.opq") && e.message.contains("changed"), "{}", e.message);
        assert_eq!(fs::read(&f).unwrap(), b"one\ntwo\n");
        // The same length and a restored modification time: the contents still differ.
        let original = Original::before_reading(&f).unwrap();
        let read = fs::read(&f).unwrap();
        fs::write(&f, b"one\nTWO\n").unwrap();
        fs::File::options().write(true).open(&f).unwrap().set_modified(original.meta.modified().unwrap()).unwrap();
        assert!(rewrite(&original, &read, b"ONE\n", "x.opq").is_err());
        assert_eq!(fs::read(&f).unwrap(), b"one\nTWO\n");
        let original = Original::before_reading(&f).unwrap();
        let read = fs::read(&f).unwrap();
        rewrite(&original, &read, b"ONE\n", "x.opq").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"ONE\n");
        assert_eq!(names_in(&d), ["x.opq"]);
        let _ = fs::remove_dir_all(&d);
    }
}
