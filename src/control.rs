//! What a caller attaches to a long computation: a [`Progress`] hook told what is
//! being done, and a [`Cancel`] question asked between stages and, at a cheap stride,
//! inside the long loops (policy iteration, clarabel's iterations, the trade-off
//! curve's splits). Both are cheap to clone and `'static`, so that a solver's own
//! callback (clarabel's termination callback) can hold them.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Told the stage about to run and its size, and how far a long solve or simulation
/// is; the core itself prints nothing.
#[derive(Clone)]
pub struct Progress(Arc<dyn Fn(&str) + Send + Sync>);

impl Progress {
    /// The hook of a closure.
    pub fn new(hook: impl Fn(&str) + Send + Sync + 'static) -> Progress {
        Progress(Arc::new(hook))
    }

    /// The hook of a shared closure.
    pub fn shared(hook: Arc<dyn Fn(&str) + Send + Sync>) -> Progress {
        Progress(hook)
    }

    /// Tells the hook `what` is being done.
    pub fn tell(&self, what: &str) {
        (self.0)(what)
    }
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress(..)")
    }
}

/// Whether the caller wants a computation stopped. Without a question attached (the
/// default) it never is.
#[derive(Clone, Default)]
pub struct Cancel(Option<Arc<dyn Fn() -> bool + Send + Sync>>);

impl Cancel {
    /// Never cancelled.
    pub fn never() -> Cancel {
        Cancel(None)
    }

    /// Cancelled once `asked` says so.
    pub fn new(asked: impl Fn() -> bool + Send + Sync + 'static) -> Cancel {
        Cancel(Some(Arc::new(asked)))
    }

    /// Cancelled once `flag` is set.
    pub fn flag(flag: Arc<AtomicBool>) -> Cancel {
        Cancel::new(move || flag.load(Ordering::Relaxed))
    }

    /// Whether the caller asked to stop (always `false` without a question).
    pub fn requested(&self) -> bool {
        self.0.as_ref().is_some_and(|asked| asked())
    }
}

impl std::fmt::Debug for Cancel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() { "Cancel(..)" } else { "Cancel(never)" })
    }
}

/// How many cheap steps (components, nodes) a loop takes between two looks at a
/// [`Cancel`]: a look is an atomic load, so this is about bounding the delay, not the cost.
pub const STRIDE: usize = 1024;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flag_cancels_once_set_and_never_is_never() {
        let flag = Arc::new(AtomicBool::new(false));
        let c = Cancel::flag(flag.clone());
        assert!(!c.requested());
        flag.store(true, Ordering::Relaxed);
        assert!(c.requested() && c.clone().requested());
        assert!(!Cancel::never().requested() && !Cancel::default().requested());
        let heard = Arc::new(std::sync::Mutex::new(String::new()));
        let h = heard.clone();
        Progress::new(move |m| h.lock().unwrap().push_str(m)).tell("lowering");
        assert_eq!(*heard.lock().unwrap(), "lowering");
    }
}
