//! All-or-nothing file output: one file ([`write_atomic`]) or a set of files written as one
//! ([`write_all_atomic`]), so that an error, a full disk or a crash never leaves a half-written
//! file behind and a failing second target never leaves the first one replaced alone.
//!
//! A target that is a symbolic link or a hard link is *replaced*: the rename puts a new regular
//! file in the target's directory entry, and whatever the link pointed to (or shared its inode
//! with) keeps its old content. Callers that must never touch their inputs compare every target
//! with them first ([`same_file`]).

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// A file whose complete new content sits, flushed to disk, in a temporary file beside its
/// target. [`Staged::commit`] renames it into place; dropping it uncommitted removes the
/// temporary, so no error path leaves one behind.
#[derive(Debug)]
struct Staged {
    path: PathBuf,
    tmp: PathBuf,
    dir: PathBuf,
    committed: bool,
}

fn io_error(path: &Path, source: std::io::Error) -> Error {
    Error::Io { path: path.to_path_buf(), source }
}

/// The directory a relative or absolute file path lives in (`.` for a bare name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Writes `bytes` to a fresh temporary file beside `path` (`.NAME.PID.N.tmp`) and syncs it.
/// Fails, leaving nothing behind, when the directory is missing or not writable or `path` is a
/// directory.
fn stage(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<Staged> {
    let path = path.as_ref();
    let file_name = path.file_name().ok_or_else(|| {
        io_error(path, std::io::Error::new(std::io::ErrorKind::InvalidInput, "the path does not name a file"))
    })?;
    if path.is_dir() {
        return Err(io_error(path, std::io::Error::new(std::io::ErrorKind::InvalidInput, "is a directory")));
    }
    let dir = parent_dir(path);

    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let (tmp, mut file) = loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut name = std::ffi::OsString::from(".");
        name.push(file_name);
        name.push(format!(".{}.{n}.tmp", std::process::id()));
        let tmp = dir.join(name);
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => break (tmp, f),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(io_error(path, e)),
        }
    };
    // From here on the guard removes the temporary on every early return.
    let staged = Staged { path: path.to_path_buf(), tmp, dir, committed: false };
    file.write_all(bytes.as_ref()).and_then(|()| file.sync_all()).map_err(|e| io_error(path, e))?;
    drop(file);
    // Keep the permissions of the file being replaced, if any.
    if let Ok(meta) = fs::metadata(path) {
        let _ = fs::set_permissions(&staged.tmp, meta.permissions());
    }
    Ok(staged)
}

impl Staged {
    /// Renames the temporary over the target and syncs the directory (best effort: not every
    /// platform can open a directory).
    fn commit(mut self) -> Result<()> {
        fs::rename(&self.tmp, &self.path).map_err(|e| io_error(&self.path, e))?;
        self.committed = true;
        if let Ok(d) = File::open(&self.dir) {
            let _ = d.sync_all();
        }
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically: readers see either the old file or the complete new
/// one, never a partial write; on any error `path` is untouched and no temporary remains.
/// Errors are [`Error::Io`] naming `path`.
pub fn write_atomic(path: impl AsRef<Path>, bytes: impl AsRef<[u8]>) -> Result<()> {
    stage(path, bytes)?.commit()
}

/// Writes several files as one output: refuses two targets that are the same file, writes
/// every temporary first (so an unwritable target fails before any file is replaced), then
/// renames them in order. Only a crash between the renames can leave a mixed set; writers put
/// a run identifier in each file so a reader can tell.
pub fn write_all_atomic<P: AsRef<Path>, B: AsRef<[u8]>>(files: &[(P, B)]) -> Result<()> {
    for (i, (a, _)) in files.iter().enumerate() {
        if let Some((b, _)) = files[..i].iter().find(|(b, _)| same_file(a.as_ref(), b.as_ref())) {
            let msg = format!(
                "is also the target of another output ({}): each output needs its own file",
                b.as_ref().display()
            );
            return Err(io_error(a.as_ref(), std::io::Error::new(std::io::ErrorKind::InvalidInput, msg)));
        }
    }
    let staged = files.iter().map(|(p, b)| stage(p, b)).collect::<Result<Vec<_>>>()?;
    staged.into_iter().try_for_each(Staged::commit)
}

/// Whether `a` and `b` name the same file: the same inode when both exist (through symbolic
/// and hard links), else the same canonical directory and file name.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if let (Ok(ma), Ok(mb)) = (fs::metadata(a), fs::metadata(b)) {
        return same_inode(&ma, &mb);
    }
    let canonical = |p: &Path| fs::canonicalize(parent_dir(p)).ok().zip(p.file_name().map(|n| n.to_os_string()));
    match (canonical(a), canonical(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

#[cfg(unix)]
fn same_inode(a: &fs::Metadata, b: &fs::Metadata) -> bool {
    use std::os::unix::fs::MetadataExt;
    a.dev() == b.dev() && a.ino() == b.ino()
}

#[cfg(not(unix))]
fn same_inode(a: &fs::Metadata, b: &fs::Metadata) -> bool {
    // Without inode numbers: equal size and modification time is the best cheap evidence;
    // callers also compare canonical paths.
    a.len() == b.len() && a.modified().ok() == b.modified().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("planecal-io-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn names(d: &Path) -> Vec<String> {
        let mut v: Vec<String> =
            fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    }

    #[test]
    fn write_atomic_replaces_and_leaves_no_temporaries() {
        let d = temp_dir("atomic");
        let p = d.join("out.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, "second").unwrap();
        assert_eq!(fs::read_to_string(&p).unwrap(), "second");
        assert_eq!(names(&d), vec!["out.txt"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn write_atomic_errors_name_the_path() {
        let d = temp_dir("atomic-err");
        let p = d.join("missing-dir").join("out.txt");
        let err = write_atomic(&p, b"x").unwrap_err();
        match &err {
            Error::Io { path, .. } => assert_eq!(path, &p),
            other => panic!("unexpected error {other:?}"),
        }
        assert!(err.to_string().contains("out.txt"));
        // A directory cannot be replaced by a file, and nothing is left behind.
        let sub = d.join("sub");
        fs::create_dir(&sub).unwrap();
        fs::write(sub.join("keep"), b"k").unwrap();
        assert!(write_atomic(&sub, b"x").is_err());
        assert_eq!(names(&d), vec!["sub"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_set_with_one_bad_target_replaces_nothing() {
        let d = temp_dir("atomic-set");
        let first = d.join("a.txt");
        fs::write(&first, "old").unwrap();
        let bad = d.join("missing").join("b.txt");
        assert!(write_all_atomic(&[(&first, "new"), (&bad, "new")]).is_err());
        assert_eq!(fs::read_to_string(&first).unwrap(), "old");
        assert_eq!(names(&d), vec!["a.txt"]);
        // Two spellings of one file are refused before anything is written.
        let again = d.join(".").join("a.txt");
        assert!(write_all_atomic(&[(&first, "x"), (&again, "y")]).is_err());
        assert_eq!(fs::read_to_string(&first).unwrap(), "old");
        write_all_atomic(&[(&first, "1"), (&d.join("c.txt"), "2")]).unwrap();
        assert_eq!(names(&d), vec!["a.txt", "c.txt"]);
        fs::remove_dir_all(&d).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn links_are_replaced_not_written_through() {
        let d = temp_dir("atomic-links");
        let target = d.join("target.txt");
        fs::write(&target, "kept").unwrap();
        let sym = d.join("sym.txt");
        std::os::unix::fs::symlink(&target, &sym).unwrap();
        let hard = d.join("hard.txt");
        fs::hard_link(&target, &hard).unwrap();
        assert!(same_file(&sym, &target) && same_file(&hard, &target));
        write_atomic(&sym, "new").unwrap();
        write_atomic(&hard, "new").unwrap();
        assert_eq!(fs::read_to_string(&target).unwrap(), "kept");
        assert!(!fs::symlink_metadata(&sym).unwrap().file_type().is_symlink());
        assert!(!same_file(&sym, &target) && !same_file(&hard, &target));
        fs::remove_dir_all(&d).unwrap();
    }
}
