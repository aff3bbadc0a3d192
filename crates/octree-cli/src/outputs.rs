//! The output rules of every command that writes files (`render`, `build`,
//! `csg`):
//!
//! - each output is checked before any work starts: its folder exists, it
//!   is not an existing directory, symbolic link, FIFO, device or socket
//!   (replacing one with a regular file is never what was meant), it is not
//!   one of the command's inputs, and no two outputs name the same file
//!   (paths compared canonicalised, and by device and inode where both
//!   exist);
//! - every output is written to a temporary file beside its target
//!   (`.NAME.PID.N.tmp`), and only when all of them are written are they
//!   renamed over their targets, so a failure leaves every old file as it
//!   was; the temporaries of a failed command are removed, and so are
//!   those of a command stopped by SIGINT, SIGTERM or SIGHUP (the
//!   `cleanup` module's handler; SIGKILL cannot be caught).
//!
//! The renames are one after the other, not one atomic step: a failure
//! between them (the disk vanishing) can leave the first outputs new and the
//! rest old; everything that can be checked before has been.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::CliError;

/// Planned outputs of one command: targets and their temporaries.
pub struct Outputs {
    /// (flag, target, temporary)
    files: Vec<(&'static str, PathBuf, PathBuf)>,
    committed: bool,
}

static NEXT: AtomicU64 = AtomicU64::new(0);

/// What an existing non-regular file is, in words.
fn kind_of(meta: &std::fs::Metadata) -> Option<&'static str> {
    let t = meta.file_type();
    if t.is_file() {
        return None;
    }
    if t.is_symlink() {
        return Some("a symbolic link");
    }
    if t.is_dir() {
        return Some("a directory");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return Some("a FIFO (named pipe)");
        }
        if t.is_char_device() {
            return Some("a character device");
        }
        if t.is_block_device() {
            return Some("a block device");
        }
        if t.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// The file a path names, for comparisons: the canonical folder joined
/// with the file name (the file itself may not exist yet).
fn identity(flag: &str, p: &Path) -> Result<PathBuf, CliError> {
    let shown = p.display();
    let name = p
        .file_name()
        .ok_or_else(|| CliError(format!("{flag} {shown}: names no file")))?;
    let dir = match p.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let dir = dir.canonicalize().map_err(|e| {
        CliError(format!(
            "{flag} {shown}: the folder {} cannot be used: {e}",
            dir.display()
        ))
    })?;
    if !dir.is_dir() {
        return Err(CliError(format!("{flag} {shown}: {} is not a folder", dir.display())));
    }
    Ok(dir.join(name))
}

#[cfg(unix)]
fn inode(p: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(p).ok().map(|m| (m.dev(), m.ino()))
}

#[cfg(not(unix))]
fn inode(_: &Path) -> Option<(u64, u64)> {
    None
}

impl Outputs {
    /// Check `outputs` (flag as the user wrote it, path) against each other
    /// and against `inputs`, and choose their temporaries.
    ///
    /// # Errors
    /// A message naming the flag and path: a missing folder, an existing
    /// target that is not a regular file (saying what it is), an output
    /// that is an input, two outputs naming one file.
    pub fn plan(outputs: &[(&'static str, &Path)], inputs: &[&Path]) -> Result<Outputs, CliError> {
        // (flag, path as given, canonical identity, device and inode)
        type Seen<'a> = (&'static str, &'a Path, PathBuf, Option<(u64, u64)>);
        let mut seen: Vec<Seen<'_>> = Vec::new();
        for &(flag, p) in outputs {
            let shown = p.display();
            // A trailing slash means a folder; say so rather than "not a directory".
            if p.as_os_str().to_string_lossy().ends_with('/') {
                return Err(CliError(format!("{flag} {shown}: names a folder; give a file name")));
            }
            if let Ok(meta) = std::fs::symlink_metadata(p)
                && let Some(what) = kind_of(&meta)
            {
                return Err(CliError(format!(
                    "{flag} {shown}: is {what}; refusing to replace it with a regular file \
                     (remove it or give another path)"
                )));
            }
            let id = identity(flag, p)?;
            let ino = inode(p);
            for input in inputs {
                let same_path = input.canonicalize().is_ok_and(|c| c == id);
                let same_inode = ino.is_some() && inode(input) == ino;
                if same_path || same_inode {
                    return Err(CliError(format!(
                        "{flag} {shown}: is the input {}; refusing to overwrite an input",
                        input.display()
                    )));
                }
            }
            for (other_flag, other, other_id, other_ino) in &seen {
                if *other_id == id || (ino.is_some() && *other_ino == ino) {
                    return Err(CliError(format!(
                        "{flag} {shown} and {other_flag} {}: name the same file; give each output its own",
                        other.display()
                    )));
                }
            }
            seen.push((flag, p, id, ino));
        }
        let files = seen
            .into_iter()
            .map(|(flag, p, id, _)| {
                crate::cleanup::remove_stale(&id);
                let name = id.file_name().expect("identity has a file name").to_string_lossy();
                let n = NEXT.fetch_add(1, Ordering::Relaxed);
                let tmp = id.with_file_name(format!(".{name}.{}.{n}.tmp", std::process::id()));
                (flag, p.to_path_buf(), tmp)
            })
            .collect::<Vec<_>>();
        crate::cleanup::register(files.iter().map(|f| f.2.clone()));
        Ok(Outputs {
            files,
            committed: false,
        })
    }

    /// The temporary to write the `i`-th output to.
    pub fn temp(&self, i: usize) -> &Path {
        &self.files[i].2
    }

    /// Rename every temporary over its target.
    ///
    /// # Errors
    /// The first rename that fails, naming the target; the temporaries not
    /// yet renamed are removed.
    pub fn commit(mut self) -> Result<(), CliError> {
        // A signal waits for the renames: it finds either all temporaries
        // or none of the renamed ones.
        let _hold = crate::cleanup::hold();
        for (flag, target, tmp) in &self.files {
            std::fs::rename(tmp, target).map_err(|e| {
                CliError(format!(
                    "{flag} {}: cannot move the finished file into place: {e}",
                    target.display()
                ))
            })?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (_, _, tmp) in &self.files {
            if !self.committed {
                // Best effort: the temporary may not have been written.
                crate::cleanup::remove_with_inner(tmp);
            }
        }
        // Only now: a signal arriving before the removals still finds the
        // temporaries registered and removes them itself.
        crate::cleanup::unregister(self.files.iter().map(|f| f.2.as_path()));
    }
}
