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
//! A registered temporary may have temporaries of its own: the writers
//! below the command (the `.oct` and PNG writers) write to
//! `.<name>.<pid>.<n>.tmp` beside the path they are given, which here is
//! the command's own temporary. The removal takes those too
//! ([`remove_with_inner`]). A temporary of our pattern whose process is gone
//! (a run killed by SIGKILL) is removed by the next run that writes the same
//! output ([`remove_stale`]).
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
                remove_with_inner(t);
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

/// Whether `name` is a temporary of ours for a file named `of`:
/// `.<of>.<pid>.<n>.tmp`; its pid when it is.
fn temp_of(name: &str, of: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?.strip_prefix(of)?.strip_prefix('.')?;
    let rest = rest.strip_suffix(".tmp")?;
    let (pid, n) = rest.split_once('.')?;
    n.parse::<u64>().ok()?;
    pid.parse().ok()
}

/// The temporaries of ours for `path` beside it (`.<name>.<pid>.<n>.tmp`):
/// each one's path and pid. Empty when the folder cannot be read.
fn temps_of(path: &Path) -> Vec<(PathBuf, u32)> {
    let (Some(dir), Some(name)) = (path.parent(), path.file_name().and_then(|n| n.to_str())) else {
        return Vec::new();
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .flatten()
        .filter_map(|e| {
            let pid = temp_of(e.file_name().to_str()?, name)?;
            Some((e.path(), pid))
        })
        .collect()
}

/// Remove `t` and the temporaries the writers made of it
/// (`.<t's name>.<pid>.<n>.tmp` beside it, this process's).
pub fn remove_with_inner(t: &Path) {
    let _ = std::fs::remove_file(t);
    let me = std::process::id();
    for (p, pid) in temps_of(t) {
        if pid == me {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Remove the temporaries of ours for `target` (and theirs) left by runs
/// whose process is gone: `.<name>.<pid>.<n>.tmp` beside it with no live
/// process `pid`. Only where the process table can be read (`/proc`).
pub fn remove_stale(target: &Path) {
    if !Path::new("/proc/self").exists() {
        return;
    }
    let me = std::process::id();
    for (p, pid) in temps_of(target) {
        if pid != me && !Path::new(&format!("/proc/{pid}")).exists() {
            // The stale temporary's own inner temporaries (any pid: the
            // writers of a gone process) go with it.
            for (inner, _) in temps_of(&p) {
                let _ = std::fs::remove_file(inner);
            }
            let _ = std::fs::remove_file(p);
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("octant-cleanup-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn the_pattern_is_recognised() {
        assert_eq!(temp_of(".a.png.123.0.tmp", "a.png"), Some(123));
        assert_eq!(temp_of("..a.png.9.0.tmp.9.4.tmp", ".a.png.9.0.tmp"), Some(9));
        assert_eq!(temp_of(".a.png.x.0.tmp", "a.png"), None);
        assert_eq!(temp_of(".a.png.1.tmp", "a.png"), None);
        assert_eq!(temp_of(".b.png.1.0.tmp", "a.png"), None);
        assert_eq!(temp_of("a.png", "a.png"), None);
    }

    /// A signal's removal takes the command's temporary and the writers'
    /// temporaries of it, and nothing else.
    #[test]
    fn removal_takes_the_inner_temporaries() {
        let d = dir("inner");
        let me = std::process::id();
        let outer = d.join(format!(".frame.png.{me}.0.tmp"));
        for n in [
            format!(".frame.png.{me}.0.tmp"),
            format!("..frame.png.{me}.0.tmp.{me}.3.tmp"),
            format!(".frame.png.{me}.1.tmp"),
            "frame.png".to_string(),
            ".other.tmp".to_string(),
        ] {
            std::fs::write(d.join(n), b"x").unwrap();
        }
        remove_with_inner(&outer);
        assert_eq!(
            names(&d),
            [
                ".frame.png.{me}.1.tmp".replace("{me}", &me.to_string()),
                ".other.tmp".into(),
                "frame.png".into()
            ]
        );
        let _ = std::fs::remove_dir_all(&d);
    }

    /// A later run removes the temporaries of a process that is gone, and
    /// keeps its own and a live process's.
    #[test]
    fn stale_temporaries_of_dead_processes_are_removed() {
        if !Path::new("/proc/self").exists() {
            println!("skipped: no /proc on this system");
            return;
        }
        let d = dir("stale");
        let me = std::process::id();
        // A pid above the kernel's limit (4,194,304) is never alive.
        let dead = 4_999_999u32;
        for n in [
            format!(".t.oct.{dead}.0.tmp"),
            format!("..t.oct.{dead}.0.tmp.{dead}.2.tmp"),
            format!(".t.oct.{me}.0.tmp"),
            ".t.oct.1.0.tmp".to_string(),
            "t.oct".to_string(),
        ] {
            std::fs::write(d.join(n), b"x").unwrap();
        }
        remove_stale(&d.join("t.oct"));
        assert_eq!(
            names(&d),
            [
                ".t.oct.1.0.tmp".to_string(),
                format!(".t.oct.{me}.0.tmp"),
                "t.oct".into()
            ]
        );
        let _ = std::fs::remove_dir_all(&d);
    }
}
