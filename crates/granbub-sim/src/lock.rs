//! Exclusive locks of run folders and sweep points: a lock file (`DIR/.granbub.lock`) locked with
//! flock(2) (`std::fs::File::try_lock`) and holding the PID of its holder. The kernel releases
//! the lock when the holder ends, however it ends (SIGKILL, a crash), so a lock is never left
//! held by a dead process; the PID it leaves in the file tells the next holder that it takes
//! over a stale lock (a warning). A clean end empties the file.

use std::fs::{File, TryLockError};
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// File name of the lock inside a locked folder.
pub const LOCK_FILE: &str = ".granbub.lock";

/// A held lock; released (and its PID cleared) on drop.
#[derive(Debug)]
pub struct DirLock {
    file: File,
    path: PathBuf,
    /// PID left in the lock file by a holder that ended without releasing it cleanly.
    pub stale_pid: Option<u32>,
}

/// Why a lock could not be taken.
#[derive(Debug)]
pub enum LockError {
    /// Another process holds it (its PID, if it has written it yet).
    Busy {
        /// The lock file.
        path: PathBuf,
        /// The holder's PID.
        pid: Option<u32>,
    },
    /// The lock file could not be created or locked.
    Io {
        /// The lock file.
        path: PathBuf,
        /// The I/O error.
        error: std::io::Error,
    },
}

impl std::fmt::Display for LockError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LockError::Busy { path, pid } => {
                write!(
                f,
                "in use by another granbub process ({}; lock {}): wait until it ends or stop it",
                pid.map_or("its PID not yet written".to_string(), |p| format!("pid {p}")),
                path.display()
            )
            }
            LockError::Io { path, error } => write!(f, "cannot lock {}: {error}", path.display()),
        }
    }
}

impl std::error::Error for LockError {}

fn read_pid(file: &mut File) -> Option<u32> {
    let mut s = String::new();
    file.seek(SeekFrom::Start(0)).ok()?;
    file.read_to_string(&mut s).ok()?;
    s.trim().parse().ok()
}

/// Takes the exclusive lock `dir/name` (the folder must exist) without waiting.
pub fn lock_file(dir: &Path, name: &str) -> Result<DirLock, LockError> {
    let path = dir.join(name);
    let io = |error| LockError::Io {
        path: path.clone(),
        error,
    };
    // never through a symbolic link: that would write the PID into (truncate) its target
    let mut opts = File::options();
    opts.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        opts.custom_flags(libc::O_NOFOLLOW);
    }
    let mut file = opts.open(&path).map_err(io)?;
    match file.try_lock() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            // the holder writes its PID right after taking the lock
            let mut pid = read_pid(&mut file);
            for _ in 0..20 {
                if pid.is_some() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(10));
                pid = read_pid(&mut file);
            }
            return Err(LockError::Busy { pid, path });
        }
        Err(TryLockError::Error(e)) => return Err(io(e)),
    }
    let own = std::process::id();
    let stale_pid = read_pid(&mut file).filter(|&p| p != own);
    file.set_len(0).map_err(io)?;
    file.seek(SeekFrom::Start(0)).map_err(io)?;
    writeln!(file, "{own}").map_err(io)?;
    Ok(DirLock {
        file,
        path,
        stale_pid,
    })
}

/// Takes the exclusive lock of the folder `dir` ([`LOCK_FILE`]).
pub fn lock_dir(dir: &Path) -> Result<DirLock, LockError> {
    lock_file(dir, LOCK_FILE)
}

impl DirLock {
    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        // a clean end: no PID left behind (the lock itself goes with the file handle)
        let _ = self.file.set_len(0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_holder_is_refused_and_a_stale_pid_reported() {
        let d = tempfile::tempdir().unwrap();
        let a = lock_dir(d.path()).unwrap();
        assert_eq!(a.stale_pid, None);
        // flock locks belong to the open file: a second open in this process is refused too
        match lock_dir(d.path()) {
            Err(LockError::Busy { pid, .. }) => assert_eq!(pid, Some(std::process::id())),
            other => panic!("{other:?}"),
        }
        drop(a);
        assert_eq!(
            std::fs::read_to_string(d.path().join(LOCK_FILE)).unwrap(),
            ""
        );
        // a holder that died leaves its PID: the next one reports it
        std::fs::write(d.path().join(LOCK_FILE), "4000000\n").unwrap();
        let b = lock_dir(d.path()).unwrap();
        assert_eq!(b.stale_pid, Some(4_000_000));
        let e = lock_dir(d.path()).unwrap_err().to_string();
        assert!(e.contains(&format!("pid {}", std::process::id())), "{e}");
    }
}
