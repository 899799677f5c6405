//! Temporary files that become output files: the one way opq makes a file it writes.
//!
//! A [`Staged`] file is created beside its destination under a name no one else uses
//! (`O_CREAT|O_EXCL`, so nothing already there, a link included, is opened), written,
//! synced, and only then renamed over the destination. A rename replaces whatever the
//! destination's name was (a file, a link, a FIFO) and never writes through it. A staged
//! file that is not renamed is removed when it is dropped, and on SIGINT, SIGTERM or
//! SIGHUP: every live temporary path is kept in a registry that a signal watcher empties
//! before the process ends with the signal.

use std::fs::{self, File, Metadata, OpenOptions};
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The longest file name (one path component) of the file systems opq writes to.
const NAME_MAX: usize = 255;

/// How a staged file takes over from the file it replaces.
#[derive(Clone, Copy, Debug)]
pub enum Keep<'a> {
    /// A new file: the default permissions (0666 less the umask) and the writer's owner.
    Nothing,
    /// The permissions of `meta`, and its owner and group when the writer may set them
    /// (otherwise the writer's, as any editor's save gives).
    Like(&'a Metadata),
    /// The permissions, owner and group of `meta`, or an error of kind
    /// `PermissionDenied` when the owner or group cannot be kept.
    Exactly(&'a Metadata),
}

/// A temporary file to be renamed over `dest` (see the module's description).
#[derive(Debug)]
pub struct Staged {
    tmp: PathBuf,
    dest: PathBuf,
    file: Option<File>,
    id: u64,
    renamed: bool,
}

impl Staged {
    /// Creates the temporary file for `dest` in `dest`'s folder, with the permissions
    /// (and owner) `keep` asks for set before a byte is written.
    pub fn create(dest: &Path, keep: Keep<'_>) -> io::Result<Staged> {
        let dir = parent_of(dest);
        let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let pid = std::process::id();
        let mut last = None;
        for n in 0..100 {
            let tmp = dir.join(temporary_name(&name, pid, n));
            match registry::create(&tmp) {
                Ok((file, id)) => {
                    let mut staged = Staged { tmp, dest: dest.to_path_buf(), file: Some(file), id, renamed: false };
                    staged.take_over(keep)?;
                    return Ok(staged);
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or_else(|| io::Error::other("no free temporary file name")))
    }

    /// The file it will replace.
    pub fn dest(&self) -> &Path {
        &self.dest
    }

    #[cfg(unix)]
    fn take_over(&mut self, keep: Keep<'_>) -> io::Result<()> {
        use std::os::unix::fs::{MetadataExt, PermissionsExt, fchown};
        let (meta, required) = match keep {
            Keep::Nothing => return Ok(()),
            Keep::Like(m) => (m, false),
            Keep::Exactly(m) => (m, true),
        };
        let file = self.file.as_ref().expect("a staged file is open until written");
        let mine = file.metadata()?;
        // The owner first: changing it clears the set-user-ID and set-group-ID bits,
        // which the permissions below then set again.
        if (mine.uid(), mine.gid()) != (meta.uid(), meta.gid()) {
            match fchown(file, Some(meta.uid()), Some(meta.gid())) {
                Ok(()) => {}
                Err(e) if required => {
                    return Err(io::Error::new(
                        io::ErrorKind::PermissionDenied,
                        format!("its owner and group (uid {}, gid {}) cannot be kept: {e}", meta.uid(), meta.gid()),
                    ));
                }
                Err(_) => {}
            }
        }
        file.set_permissions(fs::Permissions::from_mode(meta.mode() & 0o7777))
    }

    #[cfg(not(unix))]
    fn take_over(&mut self, keep: Keep<'_>) -> io::Result<()> {
        match keep {
            Keep::Nothing => Ok(()),
            Keep::Like(m) | Keep::Exactly(m) => {
                self.file.as_ref().expect("a staged file is open until written").set_permissions(m.permissions())
            }
        }
    }

    /// Writes the contents through a buffer, then syncs and closes the file.
    pub fn write_with(&mut self, make: impl FnOnce(&mut dyn Write) -> io::Result<()>) -> io::Result<()> {
        let file = self.file.take().ok_or_else(|| io::Error::other("a staged file is written once"))?;
        let mut buffered = io::BufWriter::new(file);
        make(&mut buffered)?;
        let file = buffered.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()
    }

    /// Renames the written file over its destination.
    pub fn commit(self) -> io::Result<()> {
        commit_all(vec![self]).map_err(|p| p.error)
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.renamed {
            self.file = None;
            registry::remove(self.id, &self.tmp);
        }
    }
}

/// A rename that failed part way through [`commit_all`].
#[derive(Debug)]
pub struct PartialCommit {
    /// The destinations replaced, in order.
    pub renamed: Vec<PathBuf>,
    /// The destination whose rename failed, then those not tried: all as they were.
    pub stale: Vec<PathBuf>,
    pub error: io::Error,
}

/// Renames every staged file over its destination, in order. A signal cannot cut the
/// renames short (the signal watcher waits for them), so the destinations all change
/// or, when a rename fails, the error says which ones did; the temporaries left are
/// removed either way.
pub fn commit_all(mut staged: Vec<Staged>) -> Result<(), PartialCommit> {
    if let Some(s) = staged.iter().find(|s| s.file.is_some()) {
        return Err(PartialCommit {
            renamed: Vec::new(),
            stale: staged.iter().map(|s| s.dest.clone()).collect(),
            error: io::Error::other(format!("{} was never written", s.dest.display())),
        });
    }
    let pairs: Vec<(u64, &Path, &Path)> = staged.iter().map(|s| (s.id, s.tmp.as_path(), s.dest.as_path())).collect();
    let (done, error) = registry::rename_all(&pairs);
    for s in &mut staged[..done] {
        s.renamed = true;
    }
    // Make the renames durable; not every file system can sync a folder.
    let mut dirs: Vec<&Path> = staged[..done].iter().map(|s| parent_of(&s.dest)).collect();
    dirs.dedup();
    for d in dirs {
        if let Ok(d) = File::open(d) {
            let _ = d.sync_all();
        }
    }
    match error {
        None => Ok(()),
        Some(error) => Err(PartialCommit {
            renamed: staged[..done].iter().map(|s| s.dest.clone()).collect(),
            stale: staged[done..].iter().map(|s| s.dest.clone()).collect(),
            error,
        }),
    }
}

pub(crate) fn parent_of(p: &Path) -> &Path {
    p.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."))
}

/// `.NAME.opq-tmp.PID.N`, within the 255 bytes a file name may have: a long `NAME` is cut
/// (at a character) and a hash of the whole name added, `.PREFIX~HASH.opq-tmp.PID.N`, so
/// that the temporaries of two long names sharing a prefix stay apart.
fn temporary_name(name: &str, pid: u32, n: u32) -> String {
    let suffix = format!(".opq-tmp.{pid}.{n}");
    if 1 + name.len() + suffix.len() <= NAME_MAX {
        return format!(".{name}{suffix}");
    }
    use std::hash::{DefaultHasher, Hash, Hasher};
    let mut h = DefaultHasher::new();
    name.hash(&mut h);
    let hash = format!("~{:016x}", h.finish());
    let mut keep = NAME_MAX - 1 - suffix.len() - hash.len();
    while !name.is_char_boundary(keep) {
        keep -= 1;
    }
    format!(".{}{hash}{suffix}", &name[..keep])
}

/// Whether making a temporary file installs the signal watcher (see `registry`).
static WATCH_SIGNALS: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(true);

/// Makes opq leave the process's signal handlers alone: no watcher is installed to
/// remove temporary files on SIGINT, SIGTERM or SIGHUP. For a host that handles its own
/// signals (the Python package, where Ctrl-C must raise `KeyboardInterrupt` rather than
/// end the interpreter); a temporary file an interrupted write leaves is then the
/// host's to remove. Call it before the first file is written.
pub fn leave_signals_alone() {
    WATCH_SIGNALS.store(false, std::sync::atomic::Ordering::Relaxed);
}

/// The live temporary files, and the signal watcher that removes them.
mod registry {
    use super::*;

    struct Live {
        next: u64,
        paths: Vec<(u64, PathBuf)>,
    }

    static LIVE: Mutex<Live> = Mutex::new(Live { next: 0, paths: Vec::new() });

    fn live() -> std::sync::MutexGuard<'static, Live> {
        LIVE.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Creates `path` as a new file and records it, in one step with respect to the
    /// signal watcher: a temporary file is never on disk unrecorded.
    pub(super) fn create(path: &Path) -> io::Result<(File, u64)> {
        if WATCH_SIGNALS.load(std::sync::atomic::Ordering::Relaxed) {
            signals::install();
        }
        let mut live = live();
        let file = OpenOptions::new().write(true).create_new(true).open(path)?;
        let id = live.next;
        live.next += 1;
        live.paths.push((id, path.to_path_buf()));
        Ok((file, id))
    }

    /// Removes the temporary file `path` and its record.
    pub(super) fn remove(id: u64, path: &Path) {
        let mut live = live();
        let _ = fs::remove_file(path);
        live.paths.retain(|(i, _)| *i != id);
    }

    /// Renames each `(id, from, to)` in order until one fails: how many were renamed,
    /// and the failure.
    pub(super) fn rename_all(pairs: &[(u64, &Path, &Path)]) -> (usize, Option<io::Error>) {
        let mut live = live();
        for (done, (id, from, to)) in pairs.iter().enumerate() {
            if let Err(e) = fs::rename(from, to) {
                return (done, Some(e));
            }
            live.paths.retain(|(i, _)| i != id);
        }
        (pairs.len(), None)
    }

    /// Removes every live temporary file and keeps the registry locked, so that no new
    /// one is made and no rename runs while the process ends.
    #[cfg(target_os = "linux")]
    fn remove_all_and_hold() -> std::sync::MutexGuard<'static, Live> {
        let live = live();
        for (_, p) in &live.paths {
            let _ = fs::remove_file(p);
        }
        live
    }

    /// SIGINT, SIGTERM and SIGHUP end the process the usual way, after the temporary
    /// files are removed. The handler only writes the signal's number into a pipe (a
    /// `write` is async-signal-safe; allocating or locking is not); a watcher thread
    /// reads it, removes the files, restores the default action and raises the signal
    /// again, so the exit status says which signal ended opq. A signal that was ignored
    /// when opq started (`nohup`) stays ignored.
    #[cfg(target_os = "linux")]
    mod signals {
        use std::sync::atomic::{AtomicI32, Ordering};

        const SIGNALS: [libc::c_int; 3] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP];

        static PIPE: AtomicI32 = AtomicI32::new(-1);

        extern "C" fn handler(sig: libc::c_int) {
            let fd = PIPE.load(Ordering::Relaxed);
            if fd >= 0 {
                // SAFETY: `write` and the errno location are async-signal-safe; errno is
                // restored for the code the signal interrupted.
                unsafe {
                    let errno = *libc::__errno_location();
                    let byte = sig as u8;
                    libc::write(fd, (&byte as *const u8).cast(), 1);
                    *libc::__errno_location() = errno;
                }
            }
        }

        fn watch(read: libc::c_int) {
            let mut byte = 0u8;
            loop {
                // SAFETY: reads one byte into a live local.
                let n = unsafe { libc::read(read, (&mut byte as *mut u8).cast(), 1) };
                if n == 1 {
                    break;
                }
                if n < 0 && std::io::Error::last_os_error().kind() == std::io::ErrorKind::Interrupted {
                    continue;
                }
                // The pipe failed: nothing will come, and signals keep ending the process
                // (after this thread, they find a closed pipe and do nothing).
                return;
            }
            let sig = byte as libc::c_int;
            let _held = super::remove_all_and_hold();
            // SAFETY: plain calls on a signal number opq handles.
            unsafe {
                libc::signal(sig, libc::SIG_DFL);
                libc::raise(sig);
                libc::_exit(128 + sig);
            }
        }

        pub(super) fn install() {
            static ONCE: std::sync::Once = std::sync::Once::new();
            ONCE.call_once(|| {
                let mut fds = [-1; 2];
                // SAFETY: `fds` has room for the two descriptors.
                if unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) } != 0 {
                    return;
                }
                // The handler must never block: past a full pipe, a signal is dropped
                // (the watcher needs only the first).
                // SAFETY: fcntl on a descriptor just made.
                unsafe {
                    let flags = libc::fcntl(fds[1], libc::F_GETFL);
                    libc::fcntl(fds[1], libc::F_SETFL, flags | libc::O_NONBLOCK);
                }
                let read = fds[0];
                if std::thread::Builder::new().name("opq-signals".into()).spawn(move || watch(read)).is_err() {
                    // SAFETY: closing the descriptors just made.
                    unsafe {
                        libc::close(fds[0]);
                        libc::close(fds[1]);
                    }
                    return;
                }
                PIPE.store(fds[1], Ordering::Relaxed);
                for sig in SIGNALS {
                    // SAFETY: a zeroed `sigaction` is valid input; the handler is
                    // async-signal-safe (above).
                    unsafe {
                        let mut old: libc::sigaction = std::mem::zeroed();
                        if libc::sigaction(sig, std::ptr::null(), &mut old) != 0 || old.sa_sigaction == libc::SIG_IGN {
                            continue;
                        }
                        let mut new: libc::sigaction = std::mem::zeroed();
                        new.sa_sigaction = handler as extern "C" fn(libc::c_int) as libc::sighandler_t;
                        new.sa_flags = libc::SA_RESTART;
                        libc::sigemptyset(&mut new.sa_mask);
                        libc::sigaction(sig, &new, std::ptr::null_mut());
                    }
                }
            });
        }
    }

    #[cfg(not(target_os = "linux"))]
    mod signals {
        pub(super) fn install() {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn temporary_names_fit_a_file_name() {
        assert_eq!(temporary_name("out.json", 42, 0), ".out.json.opq-tmp.42.0");
        for len in [200, 230, 240, 250, 255] {
            let name = "a".repeat(len - 5) + ".json";
            let t = temporary_name(&name, u32::MAX, 99);
            assert!(t.len() <= NAME_MAX, "{len}: {} bytes", t.len());
            assert!(t.starts_with(".aaaa") && t.ends_with(&format!(".opq-tmp.{}.99", u32::MAX)), "{t}");
        }
        // Two long names that differ only at the end get different temporaries.
        let a = temporary_name(&("é".repeat(125) + "a"), 1, 0);
        let b = temporary_name(&("é".repeat(125) + "b"), 1, 0);
        assert_ne!(a, b);
        assert!(a.len() <= NAME_MAX && b.len() <= NAME_MAX);
    }
}
