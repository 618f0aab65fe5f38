//! Writing a file so that nothing is lost: the new contents go to a temporary file beside the target, are
//! flushed to disk and renamed over it, so readers and crashes see the old file or the new one, never a
//! part of either.
//!
//! What may be replaced:
//! - a path that does not exist yet, or a regular file;
//! - a symbolic link is followed to the regular file it names, which is replaced; the link itself stays
//!   (a link to nothing is refused: its target's name could be anywhere);
//! - anything else (a directory, a device node such as `/dev/null`, a FIFO, a socket) is refused with an
//!   error, because renaming over it would destroy it.
//!
//! A hard link to the replaced file keeps the old contents: the rename gives the path a new file.
//!
//! The temporary file is removed on every error path. A process killed while writing (`kill -9`) cannot
//! remove its own: the next write of the same file removes the temporary files of processes that no longer
//! run (on Linux, where `/proc` tells).

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{MotionError, Result};

/// Makes each temporary name unique within the process (with the process id, across processes).
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Writes `path` through `fill`, atomically as the module says. On failure `path` is untouched and no
/// temporary file is left.
pub fn write_atomically(path: &Path, fill: impl FnOnce(&mut File) -> Result<()>) -> Result<()> {
    let target = replaceable_target(path)?;
    let name = target
        .file_name()
        .ok_or_else(|| MotionError::Invalid { what: path.display().to_string(), reason: "not a file path".into() })?
        .to_string_lossy()
        .into_owned();
    let dir = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
    remove_orphaned_temporaries(&dir, &name);
    let unique = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let temp: PathBuf = dir.join(format!("{}{}-{unique}.tmp", temp_prefix(&name), std::process::id()));
    let mut file = OpenOptions::new().write(true).create_new(true).open(&temp).map_err(|e| MotionError::io(path, e))?;
    let result = fill(&mut file)
        .and_then(|()| file.sync_all().map_err(|e| MotionError::io(path, e)))
        .and_then(|()| fs::rename(&temp, &target).map_err(|e| MotionError::io(path, e)));
    drop(file);
    if result.is_err() {
        // Best effort: the error that matters is the one returned.
        let _ = fs::remove_file(&temp);
    }
    result
}

/// Writes `bytes` to `path` atomically.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    write_atomically(path, |file| file.write_all(bytes).map_err(|e| MotionError::io(path, e)))
}

/// The file a write to `path` replaces: `path` itself, or the regular file a symbolic link names; an error
/// for anything else (see the module). For writers that must name their temporary file themselves.
pub fn replaceable_target(path: &Path) -> Result<PathBuf> {
    let refuse = |reason: String| MotionError::Invalid { what: path.display().to_string(), reason };
    let meta = match fs::symlink_metadata(path) {
        Ok(meta) => meta,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(path.to_path_buf()),
        Err(e) => return Err(MotionError::io(path, e)),
    };
    if meta.file_type().is_symlink() {
        let real = fs::canonicalize(path)
            .map_err(|e| refuse(format!("a symbolic link whose target cannot be replaced ({e}); not written")))?;
        let real_meta = fs::metadata(&real).map_err(|e| MotionError::io(&real, e))?;
        if !real_meta.is_file() {
            return Err(refuse(format!(
                "a symbolic link to {} ({}), not to a regular file; not written",
                real.display(),
                kind_of(&real_meta)
            )));
        }
        return Ok(real);
    }
    if !meta.is_file() {
        return Err(refuse(format!("is {}, not a regular file; refusing to replace it", kind_of(&meta))));
    }
    Ok(path.to_path_buf())
}

/// What a file system entry is, in words.
fn kind_of(meta: &fs::Metadata) -> &'static str {
    let kind = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_char_device() {
            return "a character device";
        }
        if kind.is_block_device() {
            return "a block device";
        }
        if kind.is_fifo() {
            return "a FIFO";
        }
        if kind.is_socket() {
            return "a socket";
        }
    }
    if kind.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// The start of every temporary name of `name`: `.bout.npz.` (then `PID-N.tmp`).
fn temp_prefix(name: &str) -> String {
    format!(".{name}.")
}

/// Removes `dir`'s temporary files of `name` whose writing process no longer runs.
fn remove_orphaned_temporaries(dir: &Path, name: &str) {
    remove_orphans(dir, &temp_prefix(name), |p| fs::remove_file(p));
}

/// Removes the entries of `dir` named `{prefix}{pid}-{n}.tmp` whose process `pid` no longer runs.
fn remove_orphans(dir: &Path, prefix: &str, remove: impl Fn(&Path) -> std::io::Result<()>) {
    let proc_dir = Path::new("/proc");
    if !proc_dir.join("self").exists() {
        return;
    }
    let Ok(entries) = fs::read_dir(dir) else { return };
    for entry in entries.flatten() {
        let file_name = entry.file_name();
        let Some(rest) = file_name.to_str().and_then(|n| n.strip_prefix(prefix)) else { continue };
        let Some(pid) = rest.strip_suffix(".tmp").and_then(|r| r.split_once('-')).map(|(pid, _)| pid) else {
            continue;
        };
        let dead = pid.parse::<u32>().is_ok_and(|pid| !proc_dir.join(pid.to_string()).exists());
        let ours = entry.file_type().is_ok_and(|t| !t.is_symlink());
        if dead && ours {
            let _ = remove(&entry.path());
        }
    }
}

/// A folder of files written as one: everything goes into a hidden staging folder beside `target`, which
/// [`StagedDir::commit`] swaps into place in one rename (Linux `renameat2(RENAME_EXCHANGE)`; elsewhere two
/// renames). Until then `target` is untouched; dropped without a commit, the staging folder is removed, and
/// one left by a killed process is removed by the next staging of the same target.
pub struct StagedDir {
    target: PathBuf,
    staging: PathBuf,
    committed: bool,
}

impl StagedDir {
    /// Starts replacing `target` (created with its parents if missing). `replaceable` decides whether an
    /// existing, non-empty `target` may be replaced as a whole; it is never merged into.
    pub fn begin(target: &Path, replaceable: impl FnOnce(&Path) -> bool) -> Result<StagedDir> {
        let refuse = |reason: String| MotionError::Invalid { what: target.display().to_string(), reason };
        match fs::symlink_metadata(target) {
            Ok(meta) if meta.is_dir() => {
                let empty = fs::read_dir(target).map_err(|e| MotionError::io(target, e))?.next().is_none();
                if !empty && !replaceable(target) {
                    return Err(refuse(
                        "holds files this command did not write; choose a new or empty folder (nothing was written)"
                            .into(),
                    ));
                }
            }
            Ok(meta) => return Err(refuse(format!("is {}, not a folder; nothing was written", kind_of(&meta)))),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(MotionError::io(target, e)),
        }
        let name = target
            .file_name()
            .ok_or_else(|| refuse("not a folder path".into()))?
            .to_string_lossy()
            .into_owned();
        let parent = target.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new(".")).to_path_buf();
        fs::create_dir_all(&parent).map_err(|e| MotionError::io(&parent, e))?;
        let prefix = format!(".{name}.staging.");
        remove_orphans(&parent, &prefix, |p| fs::remove_dir_all(p));
        let unique = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
        let staging = parent.join(format!("{prefix}{}-{unique}.tmp", std::process::id()));
        fs::create_dir(&staging).map_err(|e| MotionError::io(&staging, e))?;
        Ok(StagedDir { target: target.to_path_buf(), staging, committed: false })
    }

    /// The folder to write into.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Puts the staged folder in `target`'s place and removes the old one.
    pub fn commit(mut self) -> Result<()> {
        let io = |e| MotionError::io(&self.target, e);
        if !self.target.exists() {
            fs::rename(&self.staging, &self.target).map_err(io)?;
        } else if exchange(&self.staging, &self.target).is_ok() {
            // The old folder now lives under the staging name.
            fs::remove_dir_all(&self.staging).map_err(io)?;
        } else {
            let old = self.staging.with_extension("old");
            fs::rename(&self.target, &old).map_err(io)?;
            fs::rename(&self.staging, &self.target).map_err(io)?;
            fs::remove_dir_all(&old).map_err(io)?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

/// Swaps two paths in one step.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::ffi::CString;
    use std::os::unix::ffi::OsStrExt;
    let c = |p: &Path| CString::new(p.as_os_str().as_bytes()).map_err(std::io::Error::other);
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths that live across the call.
    let rc = unsafe { libc::renameat2(libc::AT_FDCWD, a.as_ptr(), libc::AT_FDCWD, b.as_ptr(), libc::RENAME_EXCHANGE) };
    if rc == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> =
            fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        names
    }

    #[test]
    fn replaces_a_file_whole_and_leaves_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_file_atomically(&path, b"old").unwrap();
        write_file_atomically(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn a_failing_fill_leaves_the_old_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.txt");
        write_file_atomically(&path, b"old").unwrap();
        let err = write_atomically(&path, |file| {
            file.write_all(b"partial").unwrap();
            Err(MotionError::field(&path, "x", "simulated failure"))
        });
        assert!(err.is_err());
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["a.txt"]);
    }

    #[test]
    fn directories_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let sub = dir.path().join("sub");
        fs::create_dir(&sub).unwrap();
        let err = write_file_atomically(&sub, b"x").unwrap_err().to_string();
        assert!(err.contains("a directory") && err.contains("refusing"), "{err}");
        assert!(sub.is_dir());
    }

    #[cfg(unix)]
    #[test]
    fn fifos_and_device_nodes_are_left_untouched() {
        use std::os::unix::fs::FileTypeExt;
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("pipe");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        let err = write_file_atomically(&fifo, b"x").unwrap_err().to_string();
        assert!(err.contains("a FIFO"), "{err}");
        assert!(fs::symlink_metadata(&fifo).unwrap().file_type().is_fifo());
        // /dev/null is a character device on every Linux; as root the rename would replace it.
        let null = Path::new("/dev/null");
        if null.exists() {
            let err = write_file_atomically(null, b"x").unwrap_err().to_string();
            assert!(err.contains("a character device"), "{err}");
            assert!(fs::metadata(null).unwrap().file_type().is_char_device());
        }
        assert_eq!(names(dir.path()), ["pipe"]);
    }

    #[cfg(unix)]
    #[test]
    fn a_symbolic_link_is_followed_to_its_file_and_stays_a_link() {
        let dir = tempfile::tempdir().unwrap();
        let real = dir.path().join("real.txt");
        fs::write(&real, b"old").unwrap();
        let link = dir.path().join("link.txt");
        std::os::unix::fs::symlink(&real, &link).unwrap();
        write_file_atomically(&link, b"new").unwrap();
        assert!(fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(fs::read(&real).unwrap(), b"new");

        let dangling = dir.path().join("dangling.txt");
        std::os::unix::fs::symlink(dir.path().join("absent"), &dangling).unwrap();
        let err = write_file_atomically(&dangling, b"x").unwrap_err().to_string();
        assert!(err.contains("symbolic link"), "{err}");
        assert_eq!(names(dir.path()), ["dangling.txt", "link.txt", "real.txt"]);
    }

    #[test]
    fn temporaries_of_dead_processes_are_removed_and_live_ones_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("b.npz");
        // No process has pid 4194304 or above (Linux's pid_max is at most 2^22).
        let dead = dir.path().join(".b.npz.4194305-0.tmp");
        let live = dir.path().join(format!(".b.npz.{}-99.tmp", std::process::id()));
        let other = dir.path().join(".c.npz.4194305-0.tmp");
        for p in [&dead, &live, &other] {
            fs::write(p, b"partial").unwrap();
        }
        write_file_atomically(&path, b"x").unwrap();
        let expect_dead_gone = Path::new("/proc/self").exists();
        assert_eq!(dead.exists(), !expect_dead_gone);
        assert!(live.exists() && other.exists());
    }

    #[test]
    fn a_staged_folder_replaces_the_old_one_whole_or_not_at_all() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("set");
        // A new folder.
        let staged = StagedDir::begin(&out, |_| false).unwrap();
        fs::write(staged.path().join("a"), b"1").unwrap();
        fs::write(staged.path().join("b"), b"1").unwrap();
        assert!(!out.exists());
        staged.commit().unwrap();
        assert_eq!(names(&out), ["a", "b"]);

        // Not committed: the old folder stays as it was, the staging folder goes.
        let staged = StagedDir::begin(&out, |_| true).unwrap();
        fs::write(staged.path().join("c"), b"2").unwrap();
        drop(staged);
        assert_eq!(names(&out), ["a", "b"]);
        assert_eq!(names(dir.path()), ["set"]);

        // Committed over the old one: only the new files remain.
        let staged = StagedDir::begin(&out, |_| true).unwrap();
        fs::write(staged.path().join("c"), b"2").unwrap();
        staged.commit().unwrap();
        assert_eq!(names(&out), ["c"]);
        assert_eq!(names(dir.path()), ["set"]);

        // A folder of someone else's files is refused and untouched.
        let err = StagedDir::begin(&out, |_| false).err().unwrap().to_string();
        assert!(err.contains("did not write"), "{err}");
        assert_eq!(names(dir.path()), ["set"]);
        let file = dir.path().join("file");
        fs::write(&file, b"x").unwrap();
        assert!(StagedDir::begin(&file, |_| true).err().unwrap().to_string().contains("not a folder"));

        // The staging folder of a killed process is removed by the next staging.
        let orphan = dir.path().join(".set.staging.4194305-0.tmp");
        fs::create_dir(&orphan).unwrap();
        fs::write(orphan.join("bout"), b"partial").unwrap();
        drop(StagedDir::begin(&out, |_| true).unwrap());
        assert_eq!(orphan.exists(), !Path::new("/proc/self").exists());
    }
}
