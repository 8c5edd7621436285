//! Crash-safe file replacement: write a temporary file next to the target,
//! flush and fsync it, then `rename` it over the target.
//!
//! Readers (ParaView, a restarting run) therefore see either the old complete
//! file or the new complete file, never a partial one.

use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Buffer size used for the temporary file's `BufWriter`.
const BUF_CAPACITY: usize = 1 << 20;

static SEQ: AtomicU64 = AtomicU64::new(0);

/// Removes the temporary file on drop unless disarmed (covers errors and panics).
struct TempGuard {
    path: Option<PathBuf>,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if let Some(p) = self.path.take() {
            let _ = fs::remove_file(p);
        }
    }
}

/// Temporary path `.NAME.tmp-PID[-SEQ]` in the target's directory.
fn temp_path(path: &Path) -> io::Result<PathBuf> {
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            format!("write_atomic: `{}` has no file name", path.display()),
        )
    })?;
    let seq = SEQ.fetch_add(1, Ordering::Relaxed);
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(".tmp-{}", std::process::id()));
    if seq > 0 {
        // Several writers in one process never share a temporary file.
        tmp_name.push(format!("-{seq}"));
    }
    Ok(path.with_file_name(tmp_name))
}

/// Atomically replaces `path` with what `write` produces.
///
/// `write` gets a buffered writer on `.NAME.tmp-PID` in the same directory; on
/// success the buffer is flushed, the file fsynced and renamed over `path`
/// (then the directory is fsynced, best effort). On any error the temporary
/// file is removed and `path` is left untouched.
pub fn write_atomic<P, F>(path: P, write: F) -> io::Result<()>
where
    P: AsRef<Path>,
    F: FnOnce(&mut BufWriter<File>) -> io::Result<()>,
{
    let path = path.as_ref();
    let tmp = temp_path(path)?;
    let file = OpenOptions::new()
        .write(true)
        .create(true)
        .truncate(true)
        .open(&tmp)?;
    let mut guard = TempGuard {
        path: Some(tmp.clone()),
    };
    let mut w = BufWriter::with_capacity(BUF_CAPACITY, file);
    write(&mut w)?;
    w.flush()?;
    let file = w.into_inner().map_err(|e| e.into_error())?;
    file.sync_all()?;
    drop(file);
    fs::rename(&tmp, path)?;
    guard.path = None;
    sync_parent_dir(path);
    Ok(())
}

/// Atomically replaces `path` with `bytes` (see [`write_atomic`]).
pub fn write_atomic_bytes<P: AsRef<Path>>(path: P, bytes: &[u8]) -> io::Result<()> {
    write_atomic(path, |w| w.write_all(bytes))
}

/// Makes the rename durable; errors are ignored (not all platforms allow it).
fn sync_parent_dir(path: &Path) {
    #[cfg(unix)]
    {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir_entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn writes_and_replaces() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic_bytes(&p, b"first").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first");
        write_atomic(&p, |w| w.write_all(b"second, longer")).unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert_eq!(dir_entries(dir.path()), vec!["a.txt".to_string()]);
    }

    #[test]
    fn error_keeps_old_target_and_removes_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("b.txt");
        write_atomic_bytes(&p, b"good").unwrap();
        let err = write_atomic(&p, |w| {
            w.write_all(b"partial")?;
            Err(io::Error::other("boom"))
        })
        .unwrap_err();
        assert_eq!(err.to_string(), "boom");
        assert_eq!(fs::read(&p).unwrap(), b"good");
        assert_eq!(dir_entries(dir.path()), vec!["b.txt".to_string()]);
    }

    #[test]
    fn error_without_target_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("c.txt");
        assert!(write_atomic(&p, |_| Err(io::Error::other("no"))).is_err());
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn panic_removes_temp() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("d.txt");
        let r = std::panic::catch_unwind(|| {
            let _ = write_atomic(&p, |w| {
                w.write_all(b"x")?;
                panic!("writer panicked");
            });
        });
        assert!(r.is_err());
        assert!(dir_entries(dir.path()).is_empty());
    }

    #[test]
    fn temp_name_is_hidden_sibling() {
        let t = temp_path(Path::new("/x/y/out.vtu")).unwrap();
        assert_eq!(t.parent().unwrap(), Path::new("/x/y"));
        let name = t.file_name().unwrap().to_string_lossy().into_owned();
        let prefix = format!(".out.vtu.tmp-{}", std::process::id());
        assert!(name.starts_with(&prefix), "{name}");
        assert!(temp_path(Path::new("/")).is_err());
    }

    #[test]
    fn missing_directory_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("no/such/dir/e.txt");
        assert!(write_atomic_bytes(&p, b"x").is_err());
    }
}
