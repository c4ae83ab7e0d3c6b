//! The one writer: every file any command writes (frames, `--json`, `--report`, `--failures`,
//! `--diff`, exports and their MTLs, databases, caches) goes through [`write_file`], and every
//! folder of files (a frame folder, a report with its images) through [`FolderUnit`].
//!
//! - A regular file (or a path that does not exist yet) is replaced atomically: the content is
//!   written into a temporary file created exclusively (`O_CREAT | O_EXCL`, so never through a
//!   symlink planted at its name) under an unpredictable name in the target's own folder,
//!   synced, then renamed over the target. A failure (full disk, a kill) leaves the old file.
//! - A symbolic link is never replaced nor written through to a file: a link to a regular file
//!   or a folder is refused (give the file's own path); a link to a pipe or device (such as
//!   `/proc/self/fd/1`) is a stream like the device itself.
//! - A target that is not a regular file — `-`, a pipe, a FIFO, a character device such as
//!   `/dev/stdout` or `/dev/null` — is written through as a stream only where the caller says a
//!   stream is meant ([`Stream::Allowed`], the `--json` reports); otherwise it is refused,
//!   naming the file and what it is. A directory or a block device is always refused. Nothing
//!   that is not a regular file is ever replaced.
//! - A folder is written whole into a fresh sibling (`.NAME.new-XXXXXX`), then swapped in
//!   (`renameat2(RENAME_EXCHANGE)` on Linux, else rename aside + rename in) and the old one
//!   removed, under an exclusive lock (`.NAME.lock` beside it, `flock`): a second writer gets
//!   an error, and any failure before the swap leaves the old folder as it was.

use std::fs::File;
use std::io::Write;
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// Whether a target that is not a regular file may be written as a stream.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stream {
    /// `-` is stdout; a pipe, FIFO or character device is written through (the `--json` reports).
    Allowed,
    /// Only a regular file is written (replaced atomically); anything else is refused.
    Refused,
}

/// What a path names, for writing.
enum Target {
    /// A regular file, or nothing yet.
    File(PathBuf),
    /// Standard output.
    Stdout,
    /// A pipe, FIFO, socket or character device: written through, never replaced.
    Special(&'static str),
    /// Never written: a directory, a block device, a dangling link.
    Refuse(&'static str),
}

fn kind_of(t: &std::fs::FileType) -> Target {
    if t.is_file() {
        Target::File(PathBuf::new())
    } else if t.is_dir() {
        Target::Refuse("a directory")
    } else if t.is_fifo() {
        Target::Special("a FIFO or pipe")
    } else if t.is_char_device() {
        Target::Special("a character device")
    } else if t.is_socket() {
        Target::Special("a socket")
    } else if t.is_block_device() {
        Target::Refuse("a block device")
    } else {
        Target::Refuse("not a regular file")
    }
}

fn classify(path: &Path) -> std::io::Result<Target> {
    if path.as_os_str() == "-" {
        return Ok(Target::Stdout);
    }
    let lmeta = match std::fs::symlink_metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Target::File(path.to_path_buf())),
        Err(e) => return Err(e),
    };
    if !lmeta.file_type().is_symlink() {
        return Ok(match kind_of(&lmeta.file_type()) {
            Target::File(_) => Target::File(path.to_path_buf()),
            other => other,
        });
    }
    match std::fs::metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Target::Refuse("a symbolic link to nothing")),
        Err(e) => Err(e),
        Ok(m) => Ok(match kind_of(&m.file_type()) {
            // Neither the link nor the file it names is replaced.
            Target::File(_) => Target::Refuse("a symbolic link to a file"),
            Target::Refuse("a directory") => Target::Refuse("a symbolic link to a directory"),
            other => other,
        }),
    }
}

fn refused(path: &Path, what: &str, stream: Stream) -> Error {
    let why = if what.starts_with("a symbolic link to a") && what != "a symbolic link to nothing" {
        format!("is {what}: refusing to replace it or to write through it (give the file's own path)")
    } else if stream == Stream::Allowed || what == "a directory" || what.starts_with("a symbolic") {
        format!("is {what}, not a regular file: refusing to write it")
    } else {
        format!("is {what}, not a regular file: this output is only written to a file, and never replaces one that is not (choose a file name)")
    };
    Error::io(path, std::io::Error::other(why))
}

/// Writes what `produce` writes to `path` by the rules of this module (see the module's
/// documentation): atomically for a file, as a stream only where `stream` allows it.
pub fn write_file(
    path: &Path,
    stream: Stream,
    produce: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    match classify(path).map_err(|e| Error::io(path, e))? {
        Target::File(resolved) => replace_file(&resolved, |f| produce(f)).map_err(|e| Error::io(path, e)),
        Target::Stdout if stream == Stream::Allowed => {
            let out = std::io::stdout();
            let mut lock = out.lock();
            produce(&mut lock).and_then(|_| lock.flush()).map_err(|e| Error::io("stdout", e))
        }
        Target::Stdout => Err(Error::io(
            path,
            std::io::Error::other("this output cannot be written to standard output (give a file name)"),
        )),
        Target::Special(_) if stream == Stream::Allowed => write_through(path)
            .and_then(|mut f| produce(&mut f).and_then(|_| f.flush()))
            .map_err(|e| Error::io(path, e)),
        Target::Special(what) | Target::Refuse(what) => Err(refused(path, what, stream)),
    }
}

/// Refuses, before any work, a target [`write_file`] would refuse at the end (a device where a
/// file is meant, a directory, a dangling link): the guard calls it for every output file.
pub fn preflight(path: &Path, stream: Stream) -> Result<()> {
    match classify(path).map_err(|e| Error::io(path, e))? {
        Target::File(_) => Ok(()),
        Target::Stdout | Target::Special(_) if stream == Stream::Allowed => Ok(()),
        Target::Stdout => Err(Error::io(
            path,
            std::io::Error::other("this output cannot be written to standard output (give a file name)"),
        )),
        Target::Special(what) | Target::Refuse(what) => Err(refused(path, what, stream)),
    }
}

/// [`write_file`] for a file that must be a file (the common case), with a `File` to write to.
pub fn write_regular(path: &Path, produce: impl FnOnce(&mut File) -> std::io::Result<()>) -> Result<()> {
    match classify(path).map_err(|e| Error::io(path, e))? {
        Target::File(resolved) => replace_file(&resolved, produce).map_err(|e| Error::io(path, e)),
        Target::Stdout => Err(Error::io(
            path,
            std::io::Error::other("this output cannot be written to standard output (give a file name)"),
        )),
        Target::Special(what) | Target::Refuse(what) => Err(refused(path, what, Stream::Refused)),
    }
}

/// Opens a FIFO, pipe or device for writing without creating, truncating or replacing it, and
/// without blocking on a FIFO that has no reader (that is an error: nobody would read it).
fn write_through(path: &Path) -> std::io::Result<File> {
    let f = std::fs::OpenOptions::new()
        .write(true)
        .custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC)
        .open(path)
        .map_err(|e| {
            if e.raw_os_error() == Some(libc::ENXIO) {
                std::io::Error::other("a FIFO with no reader")
            } else {
                e
            }
        })?;
    crate::util::set_blocking(&f)?;
    Ok(f)
}

/// The atomic replacement of a regular file (or of nothing) at `path`.
fn replace_file(path: &Path, produce: impl FnOnce(&mut File) -> std::io::Result<()>) -> std::io::Result<()> {
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // An existing file keeps its mode; a new one gets 0666 less the umask, as `File::create`.
    let mode = std::fs::metadata(path).map(|m| m.permissions().mode() & 0o7777).unwrap_or(0o666);
    let mut tmp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(".tmp")
        .permissions(std::fs::Permissions::from_mode(mode))
        .tempfile_in(dir)?;
    produce(tmp.as_file_mut())?;
    tmp.as_file_mut().flush()?;
    tmp.as_file().sync_all()?;
    tmp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

/// Bytes to a file by [`write_regular`].
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    write_regular(path, |f| f.write_all(bytes))
}

/// A folder written as one unit: everything goes into [`FolderUnit::path`] (a fresh sibling of
/// the target), and [`FolderUnit::commit`] swaps it in. Created before the command's work, so a
/// second writer of the same folder is refused at once.
#[derive(Debug)]
pub struct FolderUnit {
    target: PathBuf,
    field: &'static str,
    staging: Option<tempfile::TempDir>,
    /// Names (or `prefix*` patterns) of the entries the command writes: the old folder's other
    /// files are carried over into the new one (hard links); another folder in it is refused.
    owned: Vec<String>,
    _lock: File,
}

impl FolderUnit {
    /// Locks `target` against another writer and makes the fresh folder to write into.
    /// `field` names the flag (library name) in errors.
    pub fn begin(field: &'static str, target: &Path, owned: &[&str]) -> Result<FolderUnit> {
        let err = |message: String| Error::Param { field, message: format!("{}: {message}", target.display()) };
        if target.as_os_str() == "-" {
            return Err(err("a folder of files cannot be written to standard output".into()));
        }
        let target = target.to_path_buf();
        let mut mode = 0o777;
        match std::fs::symlink_metadata(&target) {
            // The folder a link names would be swapped for a new one (its mode, its owner):
            // never; the link itself is not a folder either.
            Ok(m) if m.file_type().is_symlink() => {
                return Err(err(
                    "is a symbolic link: an output folder is replaced as a whole, so give the folder's own path".into(),
                ))
            }
            Ok(m) if m.is_dir() => mode = m.permissions().mode() & 0o7777,
            Ok(m) if !m.is_dir() => {
                let what = match kind_of(&m.file_type()) {
                    Target::File(_) => "a file",
                    Target::Special(w) | Target::Refuse(w) => w,
                    _ => "not a folder",
                };
                return Err(err(format!("is {what}, not a folder: refusing to replace it")));
            }
            _ => {}
        }
        if let (Ok(cwd), Ok(t)) = (std::env::current_dir(), target.canonicalize()) {
            if cwd.starts_with(&t) {
                return Err(err(
                    "is (or holds) the current folder: an output folder is replaced as a whole, so give it a folder of its own"
                        .into(),
                ));
            }
        }
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .filter(|n| n != ".." && n != ".")
            .ok_or_else(|| err("needs a folder name (not '.', '..' or '/')".into()))?;
        let parent = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let lock_path = parent.join(format!(".{name}.lock"));
        let lock = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .mode(0o644)
            .custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_CLOEXEC)
            .open(&lock_path)
            .map_err(|e| Error::io(&lock_path, e))?;
        if !lock.metadata().map_err(|e| Error::io(&lock_path, e))?.is_file() {
            return Err(Error::io(&lock_path, std::io::Error::other("the lock file is not a regular file")));
        }
        {
            use std::os::fd::AsRawFd;
            // SAFETY: flock on the descriptor just opened and owned by `lock`.
            if unsafe { libc::flock(lock.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
                let e = std::io::Error::last_os_error();
                if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
                    return Err(err(format!(
                        "another mirrorvis run is writing this folder (it holds {}); wait for it to finish or choose another folder",
                        lock_path.display()
                    )));
                }
                return Err(Error::io(&lock_path, e));
            }
        }
        // Under the lock: what a killed writer left beside the folder is removed.
        if let Ok(entries) = std::fs::read_dir(&parent) {
            let (new, old) = (format!(".{name}.new-"), format!(".{name}.old-"));
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().into_owned();
                if n.starts_with(&new) || n.starts_with(&old) {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let unit = |staging| FolderUnit {
            target: target.clone(),
            field,
            staging: Some(staging),
            owned: owned.iter().map(|s| s.to_string()).collect(),
            _lock: lock,
        };
        let staging = tempfile::Builder::new()
            .prefix(&format!(".{name}.new-"))
            .permissions(std::fs::Permissions::from_mode(mode))
            .tempdir_in(&parent)
            .map_err(|e| Error::io(&parent, e))?;
        let unit = unit(staging);
        // A folder the swap would have to refuse is refused now, before the command's work.
        unit.foreign_folder()?;
        Ok(unit)
    }

    /// The error for a folder inside the old target that this command does not write (it
    /// cannot be carried over into the new folder), if there is one.
    fn foreign_folder(&self) -> Result<()> {
        let Ok(entries) = std::fs::read_dir(&self.target) else { return Ok(()) };
        for e in entries.flatten() {
            let name = e.file_name();
            if !self.owns(&name.to_string_lossy()) && e.file_type().is_ok_and(|t| t.is_dir()) {
                return Err(Error::Param {
                    field: self.field,
                    message: format!(
                        "{}: holds the folder '{}', which this command does not write; an output folder is replaced as a whole, so move it away or choose another folder",
                        self.target.display(),
                        name.to_string_lossy()
                    ),
                });
            }
        }
        Ok(())
    }

    /// Where to write the folder's files.
    pub fn path(&self) -> &Path {
        self.staging.as_ref().map(|s| s.path()).unwrap_or(&self.target)
    }

    /// The folder it will replace.
    pub fn target(&self) -> &Path {
        &self.target
    }

    fn owns(&self, name: &str) -> bool {
        self.owned.iter().any(|o| match o.strip_suffix('*') {
            Some(prefix) => name.starts_with(prefix),
            None => o == name,
        })
    }

    /// Carries the old folder's entries this command does not write into the new folder (hard
    /// links, so their content is the same inode), then swaps the new folder in and removes
    /// the old one. On any error before the swap the old folder is untouched.
    pub fn commit(mut self) -> Result<()> {
        let staging = self.staging.take().expect("a unit commits once");
        let new = staging.path().to_path_buf();
        let target = self.target.clone();
        let exists = std::fs::symlink_metadata(&target).is_ok();
        if exists {
            let entries = std::fs::read_dir(&target).map_err(|e| Error::io(&target, e))?;
            for e in entries {
                let e = e.map_err(|e| Error::io(&target, e))?;
                let name = e.file_name();
                if self.owns(&name.to_string_lossy()) || new.join(&name).exists() {
                    continue;
                }
                let t = e.file_type().map_err(|er| Error::io(e.path(), er))?;
                if t.is_dir() {
                    // (Its own error; a folder that vanished meanwhile is still no reason to go on.)
                    return Err(self.foreign_folder().err().unwrap_or_else(|| {
                        Error::io(e.path(), std::io::Error::other("a folder the command does not write"))
                    }));
                }
                std::fs::hard_link(e.path(), new.join(&name)).map_err(|er| Error::io(e.path(), er))?;
            }
        }
        // Durable content before the swap makes it visible.
        sync_dir(&new);
        let _ = staging.keep();
        let swapped = if exists { exchange(&new, &target) } else { std::fs::rename(&new, &target) };
        match swapped {
            Ok(()) => {
                if exists {
                    // `new` now names the old folder.
                    let _ = std::fs::remove_dir_all(&new);
                }
            }
            Err(e) if exists && matches!(e.raw_os_error(), Some(libc::EINVAL) | Some(libc::ENOSYS)) => {
                // No RENAME_EXCHANGE on this file system: the old folder aside, the new one in.
                let aside = aside_name(&target);
                std::fs::rename(&target, &aside).map_err(|er| {
                    let _ = std::fs::remove_dir_all(&new);
                    Error::io(&target, er)
                })?;
                if let Err(er) = std::fs::rename(&new, &target) {
                    let _ = std::fs::rename(&aside, &target);
                    let _ = std::fs::remove_dir_all(&new);
                    return Err(Error::io(&target, er));
                }
                let _ = std::fs::remove_dir_all(&aside);
            }
            Err(e) => {
                let _ = std::fs::remove_dir_all(&new);
                return Err(Error::io(&target, e));
            }
        }
        if let Some(p) = target.parent() {
            sync_dir(if p.as_os_str().is_empty() { Path::new(".") } else { p });
        }
        Ok(())
    }
}

fn aside_name(target: &Path) -> PathBuf {
    let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    use std::hash::{BuildHasher, Hasher};
    let random = std::collections::hash_map::RandomState::new().build_hasher().finish();
    target.with_file_name(format!(".{name}.old-{random:016x}"))
}

fn sync_dir(dir: &Path) {
    if let Ok(f) = File::open(dir) {
        let _ = f.sync_all();
    }
}

/// Swaps two paths atomically (Linux `renameat2(RENAME_EXCHANGE)`).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt;
    let ca = std::ffi::CString::new(a.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    let cb = std::ffi::CString::new(b.as_os_str().as_bytes()).map_err(std::io::Error::other)?;
    // SAFETY: two NUL-terminated paths that live across the call.
    let r = unsafe { libc::renameat2(libc::AT_FDCWD, ca.as_ptr(), libc::AT_FDCWD, cb.as_ptr(), libc::RENAME_EXCHANGE) };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from_raw_os_error(libc::ENOSYS))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn replaces_a_file_and_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a.json");
        write_bytes(&p, b"one").unwrap();
        write_bytes(&p, b"two").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"two");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_link_is_neither_replaced_nor_written_through() {
        let d = tempfile::tempdir().unwrap();
        let real = d.path().join("real");
        std::fs::write(&real, "old").unwrap();
        std::os::unix::fs::symlink(&real, d.path().join("link")).unwrap();
        let e = write_bytes(&d.path().join("link"), b"new").unwrap_err().to_string();
        assert!(e.contains("symbolic link to a file"), "{e}");
        assert_eq!(std::fs::read(&real).unwrap(), b"old");
        assert!(std::fs::symlink_metadata(d.path().join("link")).unwrap().file_type().is_symlink());
        std::os::unix::fs::symlink(d.path(), d.path().join("dirlink")).unwrap();
        assert!(FolderUnit::begin("out", &d.path().join("dirlink"), &[]).is_err());
        // A link to a device is the device: a stream where allowed.
        std::os::unix::fs::symlink("/dev/null", d.path().join("null")).unwrap();
        write_file(&d.path().join("null"), Stream::Allowed, |w| w.write_all(b"x")).unwrap();
        assert!(write_bytes(&d.path().join("null"), b"x").is_err());
    }

    #[test]
    fn special_files_are_streamed_or_refused_never_replaced() {
        let d = tempfile::tempdir().unwrap();
        let e = write_bytes(Path::new("/dev/null"), b"x").unwrap_err().to_string();
        assert!(e.contains("/dev/null") && e.contains("character device"), "{e}");
        write_file(Path::new("/dev/null"), Stream::Allowed, |w| w.write_all(b"x")).unwrap();
        let e = write_bytes(d.path(), b"x").unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
        std::os::unix::fs::symlink(d.path().join("nothing"), d.path().join("dangling")).unwrap();
        assert!(write_bytes(&d.path().join("dangling"), b"x").is_err());
        assert!(!d.path().join("nothing").exists());
        assert!(write_bytes(Path::new("-"), b"x").is_err());
    }

    #[test]
    fn a_folder_unit_swaps_whole_keeps_foreign_files_and_locks() {
        let d = tempfile::tempdir().unwrap();
        let t = d.path().join("frame");
        std::fs::create_dir(&t).unwrap();
        std::fs::write(t.join("color.exr"), "old").unwrap();
        std::fs::write(t.join("notes.txt"), "mine").unwrap();
        let u = FolderUnit::begin("out", &t, &["color.exr", "ids.exr"]).unwrap();
        assert!(FolderUnit::begin("out", &t, &[]).unwrap_err().to_string().contains("another mirrorvis"));
        std::fs::write(u.path().join("color.exr"), "new").unwrap();
        assert_eq!(std::fs::read(t.join("color.exr")).unwrap(), b"old", "nothing visible before the commit");
        u.commit().unwrap();
        assert_eq!(std::fs::read(t.join("color.exr")).unwrap(), b"new");
        assert_eq!(std::fs::read(t.join("notes.txt")).unwrap(), b"mine");
        // A unit dropped without a commit (an error) leaves the old folder and no staging.
        let u = FolderUnit::begin("out", &t, &["color.exr"]).unwrap();
        std::fs::write(u.path().join("color.exr"), "half").unwrap();
        drop(u);
        assert_eq!(std::fs::read(t.join("color.exr")).unwrap(), b"new");
        let names: Vec<String> =
            std::fs::read_dir(d.path()).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
        assert!(names.iter().all(|n| !n.contains(".new-")), "{names:?}");
        // A file where the folder should be is refused.
        std::fs::write(d.path().join("file"), "x").unwrap();
        assert!(FolderUnit::begin("out", &d.path().join("file"), &[]).is_err());
    }
}
