//! Removing unfinished outputs when the process is stopped by a signal.
//!
//! [`install`] starts a thread that waits for SIGINT, SIGTERM or SIGHUP
//! (`signal-hook`'s iterator: the handler itself only wakes the thread, so
//! the removal runs as ordinary code, not in signal context). On a signal
//! it removes every registered temporary and then ends the process by that
//! signal's default action, so the parent still sees it killed by the
//! signal (a shell loop stops on Ctrl-C). The registry's lock is held over
//! [`crate::outputs::Outputs::commit`]'s renames, so a signal finds either
//! every temporary of a command or none that was already renamed.
//!
//! Not here: which files are outputs (`outputs`).

use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
use signal_hook::iterator::Signals;

static TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temps() -> MutexGuard<'static, Vec<PathBuf>> {
    TEMPS.lock().unwrap_or_else(|p| p.into_inner())
}

/// Start the signal thread. Without it (a failure to register is only
/// reported) the signals keep their default action and temporaries stay.
pub fn install() {
    let mut signals = match Signals::new([SIGINT, SIGTERM, SIGHUP]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("octree: warning: no signal handler ({e}); a killed run may leave .tmp files");
            return;
        }
    };
    let spawned = std::thread::Builder::new().name("signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            let list = temps();
            for t in list.iter() {
                let _ = std::fs::remove_file(t);
            }
            // Still holding the list: no new temporary is registered, and
            // the process ends before any commit can start.
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
    if let Err(e) = spawned {
        eprintln!("octree: warning: no signal thread ({e}); a killed run may leave .tmp files");
    }
}

/// Remember temporaries to remove on a signal.
pub fn register(paths: impl IntoIterator<Item = PathBuf>) {
    temps().extend(paths);
}

/// Forget temporaries (renamed or removed).
pub fn unregister<'a>(paths: impl IntoIterator<Item = &'a Path>) {
    let mut list = temps();
    for p in paths {
        list.retain(|t| t != p);
    }
}

/// Hold off the signal handler (for the renames of a commit).
pub fn hold() -> MutexGuard<'static, Vec<PathBuf>> {
    temps()
}
