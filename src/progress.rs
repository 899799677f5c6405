//! Progress of a long compile on stderr: one spinner that shows the stage the
//! pipeline is in and its size, driven by the pipeline's progress hook. Only on a
//! terminal and not under `--quiet`; never on stdout. The core prints nothing itself.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::sync::Mutex;
use std::time::Duration;

static BAR: Mutex<Option<ProgressBar>> = Mutex::new(None);

/// The hook for [`crate::pipeline::Options::progress`], or `None` when stderr is not a
/// terminal or the caller is `quiet` (`--quiet`).
pub fn hook(quiet: bool) -> Option<crate::control::Progress> {
    (std::io::stderr().is_terminal() && !quiet).then(|| crate::control::Progress::new(stage))
}

/// Shows the stage that starts now (the spinner keeps the time since the compile began).
fn stage(what: &str) {
    let mut bar = BAR.lock().unwrap_or_else(|e| e.into_inner());
    let b = bar.get_or_insert_with(|| {
        let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
        b.set_style(
            ProgressStyle::with_template("opq: {spinner} {msg} ({elapsed})")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b.enable_steady_tick(Duration::from_millis(120));
        b
    });
    b.set_message(crate::diag::escape_controls(what).into_owned());
}

/// Runs `write` (which writes to stderr) with the spinner hidden meanwhile, so a line
/// printed during a stage does not mix with it.
pub fn suspend(write: impl FnOnce()) {
    let bar = BAR.lock().unwrap_or_else(|e| e.into_inner());
    match bar.as_ref() {
        Some(b) => b.suspend(write),
        None => write(),
    }
}

/// Clears the spinner before anything else is written to stderr.
pub fn clear() {
    if let Some(b) = BAR.lock().unwrap_or_else(|e| e.into_inner()).take() {
        b.finish_and_clear();
    }
}
