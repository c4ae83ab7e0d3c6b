//! Small shared utilities: a seeded RNG, atomic file writes, content hashing.

use std::path::Path;

use crate::error::{Error, Result};

/// SplitMix64-seeded PCG32: small, fast, deterministic on every platform.
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

impl Rng {
    pub fn new(seed: u64) -> Self {
        let mut s = seed;
        let mut splitmix = || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        let state = splitmix();
        let inc = splitmix() | 1;
        let mut rng = Rng { state, inc };
        rng.next_u32();
        rng
    }

    /// A stream derived from `seed` and an index, so parallel work stays deterministic.
    pub fn for_stream(seed: u64, stream: u64) -> Self {
        Rng::new(seed ^ stream.wrapping_mul(0xA24B_AED4_963E_E407).rotate_left(17))
    }

    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// Uniform in [0, 1).
    pub fn next_f32(&mut self) -> f32 {
        (self.next_u32() >> 8) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in [lo, hi).
    pub fn range_f32(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.next_f32()
    }

    /// Uniform integer in [0, n).
    pub fn below(&mut self, n: u32) -> u32 {
        ((self.next_u32() as u64 * n as u64) >> 32) as u32
    }
}

/// Reads an input file whole, through the checked reader: opened without blocking (a FIFO
/// with no writer, a device), the *opened* file checked to be a regular file within the memory
/// budget ([`crate::budget`]) before a byte is read, so a path swapped after a check cannot
/// make it hang. The one way input files are read.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    use std::io::Read;
    let mut file = open_input(path)?;
    let len = file.metadata().map_err(|e| Error::io(path, e))?.len();
    let mut bytes = Vec::with_capacity(len as usize);
    // At most what fstat said (plus one byte, to see a file that grew): never unbounded.
    (&mut file).take(len + 1).read_to_end(&mut bytes).map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > len {
        return Err(Error::io(path, std::io::Error::other("the file grew while it was read")));
    }
    Ok(bytes)
}

/// [`read_input`] of the file `name` in the already opened folder `dir` (`openat`): every file
/// of one folder read this way comes from the same folder, even if it is swapped meanwhile (a
/// frame folder replaced as a unit is read as the old one or the new one, never a mix).
/// `dir_path` names it in errors.
pub fn read_input_in(dir: &std::fs::File, dir_path: &Path, name: &str) -> Result<Vec<u8>> {
    use std::io::Read;
    use std::os::fd::{AsRawFd, FromRawFd};
    let path = dir_path.join(name);
    let c = std::ffi::CString::new(name).map_err(|e| Error::io(&path, std::io::Error::other(e)))?;
    // SAFETY: openat with a descriptor `dir` owns and a NUL-terminated name; the result, if
    // valid, is owned by the File made from it.
    let fd = unsafe {
        libc::openat(dir.as_raw_fd(), c.as_ptr(), libc::O_RDONLY | libc::O_NONBLOCK | libc::O_NOCTTY | libc::O_CLOEXEC)
    };
    if fd < 0 {
        return Err(Error::io(&path, std::io::Error::last_os_error()));
    }
    // SAFETY: `fd` was just opened and is owned by nobody else.
    let mut file = unsafe { std::fs::File::from_raw_fd(fd) };
    let meta = file.metadata().map_err(|e| Error::io(&path, e))?;
    check_meta(&path, &meta)?;
    set_blocking(&file).map_err(|e| Error::io(&path, e))?;
    let len = meta.len();
    let mut bytes = Vec::with_capacity(len as usize);
    (&mut file).take(len + 1).read_to_end(&mut bytes).map_err(|e| Error::io(&path, e))?;
    if bytes.len() as u64 > len {
        return Err(Error::io(&path, std::io::Error::other("the file grew while it was read")));
    }
    Ok(bytes)
}

/// Clears `O_NONBLOCK` on `f`, opened without blocking so that a FIFO could not hang the open.
pub fn set_blocking(f: &std::fs::File) -> std::io::Result<()> {
    use std::os::fd::AsRawFd;
    let fd = f.as_raw_fd();
    // SAFETY: fcntl on a descriptor `f` owns, integer arguments only.
    let flags = unsafe { libc::fcntl(fd, libc::F_GETFL) };
    // SAFETY: as above.
    if flags < 0 || unsafe { libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) } < 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(())
}

/// `path` opened read-only and without blocking (a FIFO never waits for a writer), with `flags`.
fn open_nonblocking(path: &Path, flags: i32) -> Result<std::fs::File> {
    use std::os::unix::fs::OpenOptionsExt;
    std::fs::OpenOptions::new()
        .read(true)
        .custom_flags(flags | libc::O_NONBLOCK | libc::O_CLOEXEC)
        .open(path)
        .map_err(|e| Error::io(path, e))
}

/// Opens a folder for [`read_input_in`] (a FIFO or device there is refused without blocking).
pub fn open_folder(path: &Path) -> Result<std::fs::File> {
    open_nonblocking(path, libc::O_DIRECTORY)
}

/// Opens an input for reading: `O_NONBLOCK` (opening a FIFO never waits for a writer), then
/// the opened file's type and size checked ([`check_input`]'s rules), then blocking again.
pub fn open_input(path: &Path) -> Result<std::fs::File> {
    let file = open_nonblocking(path, libc::O_NOCTTY)?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    check_meta(path, &meta)?;
    set_blocking(&file).map_err(|e| Error::io(path, e))?;
    Ok(file)
}

/// Refuses an input, naming the file, that is not a regular file (a FIFO blocks forever,
/// `/dev/zero` never ends, a directory is a mistake) or is larger than the memory budget
/// ([`crate::budget`]), before a byte is read. Readers use [`read_input`], which applies the
/// same rules to the file it opened.
pub fn check_input(path: &Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|e| crate::error::Error::io(path, e))?;
    check_meta(path, &meta)
}

fn check_meta(path: &Path, meta: &std::fs::Metadata) -> Result<()> {
    if !meta.is_file() {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        let kind = if t.is_dir() {
            "a directory"
        } else if t.is_fifo() {
            "a FIFO"
        } else if t.is_char_device() || t.is_block_device() {
            "a device"
        } else if t.is_socket() {
            "a socket"
        } else {
            "not a file"
        };
        return Err(crate::error::Error::io(path, std::io::Error::other(format!("not a regular file ({kind})"))));
    }
    crate::budget::check_file(path, "reading it whole", meta.len())
}

/// [`read_input`], or `None` where nothing is at `path` (an optional input: a cache entry, a
/// sidecar). Anything that is there goes through the same checks.
pub fn read_optional(path: &Path) -> Result<Option<Vec<u8>>> {
    match std::fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        _ => read_input(path).map(Some),
    }
}

/// [`read_input`] as UTF-8 text.
pub fn read_input_text(path: &Path) -> Result<String> {
    String::from_utf8(read_input(path)?).map_err(|e| {
        crate::error::Error::io(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidData, format!("not UTF-8 text: {e}")),
        )
    })
}

/// Reads a TOML data file beside a scene (tolerances, snapshot specs); errors name the file.
pub fn read_toml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = read_input_text(path)?;
    toml::from_str(&text)
        .map_err(|e| crate::error::Error::Manifest { path: path.to_path_buf(), message: e.to_string() })
}

/// The one name sanitiser: a name from a manifest or spec (a scene, view, path or snapshot
/// name) that becomes part of a file name must be a plain name — non-empty, at most 200 bytes,
/// not `.` or `..`, without `/`, `\\`, NUL or control characters, not starting with `-` or `.`
/// (an option, a hidden file) — so it can never name a path outside its folder. `Err` says why;
/// callers name the file and field.
pub fn plain_name(name: &str) -> std::result::Result<(), String> {
    let why = if name.is_empty() {
        Some("is empty")
    } else if name.len() > 200 {
        Some("is longer than 200 bytes")
    } else if name == "." || name == ".." || name.contains("..") {
        Some("contains '..'")
    } else if name.contains(['/', '\\']) {
        Some("contains a path separator")
    } else if name.contains('\0') {
        Some("contains a NUL character")
    } else if name.chars().any(char::is_control) {
        Some("contains a control character")
    } else if name.starts_with(['-', '.']) {
        Some("starts with '-' or '.'")
    } else {
        None
    };
    match why {
        None => Ok(()),
        Some(w) => Err(format!(
            "{name:?} {w}: it names a file, so it must be a plain name (letters, digits, '-', '_', spaces)"
        )),
    }
}

/// Refuses a number read from a data file (tolerances, snapshot specs, recorded cameras) that is
/// not finite or lies outside `lo..=hi`, naming the file and the field: a NaN bound passes every
/// comparison, an infinite or negative one makes a check void.
pub fn check_value(path: &Path, field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v >= lo && v <= hi {
        return Ok(());
    }
    Err(Error::Manifest {
        path: path.to_path_buf(),
        message: format!("{field}: {v} must be a finite number in [{lo}, {hi}]"),
    })
}

/// Geometric mean of positive ratios (speed-ups); 0 for none. Values are floored at 1e-12.
pub fn geometric_mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v.max(1e-12).ln(), n + 1));
    if n == 0 {
        0.0
    } else {
        (sum / n as f64).exp()
    }
}

/// Writes `bytes` to `path` atomically through the one writer ([`crate::output::write`]):
/// an exclusive temporary file with an unpredictable name in the same folder, then a rename,
/// so a crash never leaves a half-written output; a target that is not a regular file is
/// refused, never replaced.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::output::write::write_bytes(path, bytes)
}

/// Like [`write_atomic`] but the content is produced by a writer callback.
pub fn write_atomic_with(path: &Path, produce: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>) -> Result<()> {
    crate::output::write::write_regular(path, produce)
}

/// Streaming 128-bit content hash (xxh3), used to key caches and databases to a scene.
pub struct ContentHasher(xxhash_rust::xxh3::Xxh3);

impl Default for ContentHasher {
    fn default() -> Self {
        ContentHasher(xxhash_rust::xxh3::Xxh3::new())
    }
}

impl ContentHasher {
    pub fn bytes(&mut self, b: &[u8]) -> &mut Self {
        self.0.update(&(b.len() as u64).to_le_bytes());
        self.0.update(b);
        self
    }
    pub fn f32s(&mut self, v: &[f32]) -> &mut Self {
        self.0.update(&(v.len() as u64).to_le_bytes());
        for x in v {
            self.0.update(&x.to_bits().to_le_bytes());
        }
        self
    }
    pub fn u32s(&mut self, v: &[u32]) -> &mut Self {
        self.0.update(&(v.len() as u64).to_le_bytes());
        for x in v {
            self.0.update(&x.to_le_bytes());
        }
        self
    }
    pub fn str(&mut self, s: &str) -> &mut Self {
        self.bytes(s.as_bytes())
    }
    pub fn finish_hex(&self) -> String {
        format!("{:032x}", self.0.digest128())
    }
}

/// A field-less enum with one spelling per variant, used by the CLI, reports and cache keys
/// alike (never `Debug` output). Implemented by [`named_enum!`].
pub trait Named: Copy + std::str::FromStr<Err = String> + Send + Sync + 'static {
    const ALL: &'static [Self];
    fn name(self) -> &'static str;
}

/// Gives a field-less enum its one spelling: [`Named`], `Display` and `FromStr` (whose error
/// lists the choices).
#[macro_export]
macro_rules! named_enum {
    ($ty:ident { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $crate::util::Named for $ty {
            const ALL: &'static [$ty] = &[$($ty::$variant),+];
            fn name(self) -> &'static str {
                match self { $($ty::$variant => $name),+ }
            }
        }
        impl std::fmt::Display for $ty {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::util::Named::name(*self))
            }
        }
        impl std::str::FromStr for $ty {
            type Err = String;
            fn from_str(s: &str) -> std::result::Result<Self, String> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err(format!(
                        "'{s}' is not one of: {}",
                        [$($name),+].join(", ")
                    )),
                }
            }
        }
    };
}
pub use named_enum;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn geometric_mean_of_ratios() {
        assert!((geometric_mean([2.0, 8.0].into_iter()) - 4.0).abs() < 1e-12);
        assert!((geometric_mean([0.5, 2.0].into_iter()) - 1.0).abs() < 1e-12);
        assert_eq!(geometric_mean(std::iter::empty()), 0.0);
    }

    #[test]
    fn rng_is_deterministic_and_uniform_enough() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        let xs: Vec<f32> = (0..10_000).map(|_| a.next_f32()).collect();
        let ys: Vec<f32> = (0..10_000).map(|_| b.next_f32()).collect();
        assert_eq!(xs, ys);
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        assert!((mean - 0.5).abs() < 0.02, "mean {mean}");
        assert!(xs.iter().all(|x| (0.0..1.0).contains(x)));
        assert_ne!(Rng::new(8).next_u32(), Rng::new(7).next_u32());
    }

    #[test]
    fn plain_names_only() {
        for ok in ["front", "down the corridor", "hall-2_b", "Ünïcode"] {
            assert!(plain_name(ok).is_ok(), "{ok}");
        }
        for bad in ["", ".", "..", "../x", "/abs", "a/b", "a\\b", "a\0b", "a\u{7}b", "a\nb", "-rf", ".hidden", "x..y"] {
            assert!(plain_name(bad).is_err(), "{bad:?}");
        }
        assert!(plain_name(&"v".repeat(201)).is_err());
    }

    #[test]
    fn the_checked_reader_refuses_what_is_not_a_regular_file() {
        let d = tempfile::tempdir().unwrap();
        assert!(read_input(d.path()).unwrap_err().to_string().contains("directory"));
        assert!(read_input(Path::new("/dev/zero")).unwrap_err().to_string().contains("device"));
        let fifo = d.path().join("f");
        assert!(std::process::Command::new("mkfifo").arg(&fifo).status().unwrap().success());
        assert!(read_input(&fifo).unwrap_err().to_string().contains("FIFO"), "a FIFO must not block");
        assert!(read_optional(&d.path().join("none")).unwrap().is_none());
        std::fs::write(d.path().join("a"), b"abc").unwrap();
        let folder = open_folder(d.path()).unwrap();
        assert_eq!(read_input_in(&folder, d.path(), "a").unwrap(), b"abc");
        assert!(read_input_in(&folder, d.path(), "f").unwrap_err().to_string().contains("FIFO"));
    }

    #[test]
    fn write_atomic_replaces_whole_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        write_atomic(&p, b"first").unwrap();
        write_atomic(&p, b"second").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"second");
        let leftovers: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(leftovers.len(), 1, "temporary file left behind");
    }
}
