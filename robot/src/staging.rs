//! What an interrupted process must not leave behind: the temporary files and folders that
//! writers stage before renaming them into place (a recording's `.NAME.*.partial`, a model's
//! `.NAME.tmp-PID` folder).
//!
//! A writer holds a [`Staged`] guard for as long as its temporary path exists; an
//! application's Ctrl-C (SIGINT, SIGTERM) handler calls [`remove_staged`] and exits. This
//! crate installs no signal handler itself: that is the application's choice. A process killed
//! with SIGKILL cannot clean up; the next writer in the same folder removes what it left.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

/// The staged paths of this process, by guard id; `None` once [`remove_staged`] ran (the
/// process is exiting), when a path staged after it is removed at once.
static STAGED: Mutex<Option<BTreeMap<u64, PathBuf>>> = Mutex::new(Some(BTreeMap::new()));
/// The next guard id.
static NEXT_ID: AtomicU64 = AtomicU64::new(0);

/// Registers a temporary path for [`remove_staged`] until the guard is dropped (after the
/// path was renamed into place, or removed).
#[derive(Debug)]
pub struct Staged {
    id: u64,
}

impl Staged {
    /// Registers `path` (a file or a folder). After [`remove_staged`] (the process is being
    /// interrupted) the path is removed at once instead: a writer that started meanwhile
    /// leaves nothing either.
    pub fn new(path: &Path) -> Self {
        let id = NEXT_ID.fetch_add(1, Ordering::Relaxed);
        match lock().as_mut() {
            Some(map) => {
                map.insert(id, path.to_path_buf());
            }
            None => {
                remove_path(path);
            }
        }
        Self { id }
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if let Some(map) = lock().as_mut() {
            map.remove(&self.id);
        }
    }
}

fn lock() -> std::sync::MutexGuard<'static, Option<BTreeMap<u64, PathBuf>>> {
    // A panic while holding the lock cannot leave the map inconsistent (one insert or remove).
    STAGED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes a file or a folder; whether it could be.
fn remove_path(p: &Path) -> bool {
    if p.is_dir() {
        std::fs::remove_dir_all(p).is_ok()
    } else {
        std::fs::remove_file(p).is_ok()
    }
}

/// Removes every staged path of this process; returns how many were removed. For an interrupt
/// handler, which then exits: from now on a newly staged path is removed at once, and a writer
/// still running finds its file gone and fails. Best effort: a path that cannot be removed is
/// skipped.
pub fn remove_staged() -> usize {
    let all = lock().take().unwrap_or_default();
    all.values().filter(|p| remove_path(p)).count()
}

/// Removes and forgets the staged paths for which `pick` is true (staging goes on).
#[cfg(test)]
fn remove_where(pick: impl Fn(&Path) -> bool) -> usize {
    let picked: Vec<PathBuf> = {
        let mut guard = lock();
        let Some(map) = guard.as_mut() else {
            return 0;
        };
        let ids: Vec<u64> = map
            .iter()
            .filter(|(_, p)| pick(p))
            .map(|(id, _)| *id)
            .collect();
        ids.iter().filter_map(|id| map.remove(id)).collect()
    };
    picked.iter().filter(|p| remove_path(p)).count()
}

/// The paths staged now (for tests and diagnostics), in registration order.
pub fn staged_paths() -> Vec<PathBuf> {
    lock()
        .as_ref()
        .map(|m| m.values().cloned().collect())
        .unwrap_or_default()
}

/// Whether the process `pid` is gone, so that what it staged is stale. On Linux from
/// `/proc`; elsewhere unknown (`false`), and callers fall back on the staged path's age.
pub fn process_is_gone(pid: u32) -> bool {
    if pid == std::process::id() {
        return false;
    }
    cfg!(target_os = "linux") && !Path::new("/proc").join(pid.to_string()).exists()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn staged_paths_are_removed_on_request_and_forgotten_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let (file, folder, done) = (
            dir.path().join(".a.partial"),
            dir.path().join(".m.tmp-1"),
            dir.path().join(".b.partial"),
        );
        std::fs::write(&file, b"x").unwrap();
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("config.json"), b"{}").unwrap();
        std::fs::write(&done, b"x").unwrap();
        let g1 = Staged::new(&file);
        let g2 = Staged::new(&folder);
        drop(Staged::new(&done));
        assert!(staged_paths().contains(&file) && !staged_paths().contains(&done));
        // Other tests of this binary stage their own paths meanwhile: remove ours only.
        assert_eq!(remove_where(|p| p.starts_with(dir.path())), 2);
        assert!(!file.exists() && !folder.exists() && done.exists());
        assert!(!staged_paths().contains(&file));
        drop((g1, g2));
    }

    #[test]
    fn this_process_is_alive() {
        assert!(!process_is_gone(std::process::id()));
        if cfg!(target_os = "linux") {
            // Above the kernel's largest pid (2^22).
            assert!(process_is_gone(5_000_000));
        }
    }
}
