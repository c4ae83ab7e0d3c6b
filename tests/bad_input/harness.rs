//! The harness of `tests/bad_input.rs`: one case = files written into a fresh folder, one run
//! of the real `mirrorvis` binary, and the checks every class of bad input must pass.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// What a run may take at most: a refusal comes before any work, so a slow case is a bug.
const TIMEOUT: Duration = Duration::from_secs(90);
/// The child's address-space limit (KiB). A run that tries the allocation its budget should
/// have refused then aborts (a signal, which fails the case) instead of swapping the machine;
/// the library's budget reads the same limit, so its refusals stay deterministic.
const ADDRESS_SPACE_KIB: u64 = 6 * 1024 * 1024;

/// What the case's stdout is.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Stdout {
    Null,
    /// `/dev/full`: every write fails with ENOSPC.
    Full,
    /// A pipe whose reader is gone: every write fails with EPIPE.
    Closed,
}

/// How the run must end.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Exit {
    /// 1 or 2 (141 where stdout is a closed pipe): the bad input refused.
    Failure,
    /// 0: the input is tolerated (a tampered cache entry re-made, a stream written through);
    /// the case's `check` says what must hold.
    Success,
}

/// What must hold after a run: given the case's folder and its stderr.
pub type Check = fn(&Path, &str) -> Result<(), String>;

/// One class of bad input.
pub struct Case {
    pub name: String,
    /// Files written into the case's folder before the run (relative names).
    pub files: Vec<(String, Vec<u8>)>,
    /// Extra setup (links, folders) after the files are written.
    pub setup: Option<fn(&Path)>,
    /// Arguments; `{d}` stands for the case's folder.
    pub args: Vec<String>,
    /// Every one of these must appear in stderr (the field, flag or file the message names).
    pub expect: Vec<String>,
    pub exit: Exit,
    pub stdout: Stdout,
    /// Files under these names (relative to the case's folder) are outputs: they may change.
    pub may_change: Vec<String>,
    /// What must hold after the run (the folder, stderr).
    pub check: Option<Check>,
    /// `ulimit -f` (512-byte blocks) with SIGXFSZ ignored: writes past it fail (EFBIG), as on a
    /// full disk.
    pub file_size_blocks: Option<u64>,
}

impl Case {
    pub fn new(name: &str, args: &str, expect: &[&str]) -> Case {
        Case {
            name: name.to_string(),
            files: Vec::new(),
            setup: None,
            args: args.split_whitespace().map(str::to_string).collect(),
            expect: expect.iter().map(|s| s.to_string()).collect(),
            exit: Exit::Failure,
            stdout: Stdout::Null,
            may_change: Vec::new(),
            check: None,
            file_size_blocks: None,
        }
    }
    /// The run must succeed (and `check` hold).
    pub fn succeeds(mut self, check: Check) -> Case {
        self.exit = Exit::Success;
        self.check = Some(check);
        self
    }
    pub fn check(mut self, check: Check) -> Case {
        self.check = Some(check);
        self
    }
    pub fn may_change(mut self, prefix: &str) -> Case {
        self.may_change.push(prefix.to_string());
        self
    }
    pub fn stdout(mut self, s: Stdout) -> Case {
        self.stdout = s;
        self
    }
    pub fn file_size_limit(mut self, blocks: u64) -> Case {
        self.file_size_blocks = Some(blocks);
        self
    }
    pub fn file(mut self, name: &str, content: impl AsRef<[u8]>) -> Case {
        self.files.push((name.to_string(), content.as_ref().to_vec()));
        self
    }
    /// An argument containing spaces (or any text `new` would split).
    pub fn arg(mut self, a: &str) -> Case {
        self.args.push(a.to_string());
        self
    }
    pub fn setup(mut self, f: fn(&Path)) -> Case {
        self.setup = Some(f);
        self
    }
}

fn snapshot(dir: &Path, out: &mut BTreeMap<PathBuf, Vec<u8>>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        let meta = std::fs::symlink_metadata(&p).unwrap();
        if meta.is_dir() {
            snapshot(&p, out);
        } else if meta.is_file() {
            out.insert(p.clone(), std::fs::read(&p).unwrap());
        } else if meta.file_type().is_symlink() {
            // A link must stay the same link (never replaced by a file).
            let to = std::fs::read_link(&p).unwrap();
            out.insert(p.clone(), format!("\0link -> {}", to.display()).into_bytes());
        } else {
            // A FIFO, socket or device must stay one.
            use std::os::unix::fs::FileTypeExt;
            let t = meta.file_type();
            out.insert(p.clone(), format!("\0special fifo={} socket={}", t.is_fifo(), t.is_socket()).into_bytes());
        }
    }
}

/// Runs one case; `Err` says what went wrong.
pub fn run_case(case: &Case) -> Result<(), String> {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (name, content) in &case.files {
        let p = d.join(name);
        std::fs::create_dir_all(p.parent().unwrap()).unwrap();
        std::fs::write(&p, content).unwrap();
    }
    if let Some(f) = case.setup {
        f(d);
    }
    let mut before = BTreeMap::new();
    snapshot(d, &mut before);
    let args: Vec<String> = case.args.iter().map(|a| a.replace("{d}", &d.to_string_lossy())).collect();
    let fsize = case.file_size_blocks.map_or(String::new(), |b| format!("trap '' XFSZ; ulimit -f {b} && "));
    let stdout = match case.stdout {
        Stdout::Null => Stdio::null(),
        Stdout::Full => Stdio::from(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap()),
        Stdout::Closed => Stdio::from(closed_pipe()),
    };
    let mut child = Command::new("sh")
        .arg("-c")
        .arg(format!("{fsize}ulimit -v {ADDRESS_SPACE_KIB} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_mirrorvis"))
        .args(&args)
        .env("MIRRORVIS_CACHE_DIR", d.join(".cache"))
        .env("RUST_BACKTRACE", "0")
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if start.elapsed() > TIMEOUT {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("hung: killed after {TIMEOUT:?}"));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().unwrap(), &mut err).unwrap();
    let err = err.replace(&*d.to_string_lossy(), "{d}");
    let mut problems = Vec::new();
    match (status.code(), case.exit) {
        (Some(1) | Some(2), Exit::Failure) => {}
        (Some(141), Exit::Failure) if case.stdout == Stdout::Closed => {}
        (Some(0), Exit::Success) => {}
        (Some(0), Exit::Failure) => problems.push("exit 0: the bad input was accepted".to_string()),
        (Some(101), _) => problems.push("exit 101: panic".to_string()),
        (Some(c), _) => problems.push(format!("exit {c}")),
        (None, _) => problems.push(format!("killed by a signal ({status})")),
    }
    if err.contains("panicked") {
        problems.push("stderr says 'panicked'".into());
    }
    for e in &case.expect {
        if !err.contains(e.as_str()) {
            problems.push(format!("stderr lacks '{e}'"));
        }
    }
    let mut after = BTreeMap::new();
    snapshot(d, &mut after);
    for (p, bytes) in &before {
        let rel = p.strip_prefix(d).unwrap_or(p).to_string_lossy().into_owned();
        if case.may_change.iter().any(|m| rel.starts_with(m.as_str())) {
            continue;
        }
        match after.get(p) {
            Some(b) if b == bytes => {}
            Some(_) => problems.push(format!("input {} was modified", p.display())),
            None => problems.push(format!("input {} was removed", p.display())),
        }
    }
    if let Some(check) = case.check {
        if let Err(e) = check(d, &err) {
            problems.push(e);
        }
    }
    if problems.is_empty() {
        Ok(())
    } else {
        Err(format!("{}\n    stderr: {}", problems.join("; "), err.trim_end().replace('\n', "\n            ")))
    }
}

/// Runs a family's table and fails with every failing case listed.
pub fn run_table(family: &str, cases: Vec<Case>, at_least: usize) {
    assert!(cases.len() >= at_least, "{family}: {} classes, expected at least {at_least}", cases.len());
    let mut names = std::collections::HashSet::new();
    for c in &cases {
        assert!(names.insert(c.name.clone()), "{family}: case name '{}' used twice", c.name);
    }
    // The count by family, for the record (`--nocapture` shows it).
    println!("{family}: {} classes", cases.len());
    let failures: Vec<String> =
        cases.iter().filter_map(|c| run_case(c).err().map(|e| format!("  {family}/{}: {e}", c.name))).collect();
    assert!(
        failures.is_empty(),
        "{} of {} {family} classes failed:\n{}",
        failures.len(),
        cases.len(),
        failures.join("\n")
    );
}

/// The write end of a pipe whose read end is closed.
fn closed_pipe() -> std::fs::File {
    use std::os::fd::FromRawFd;
    let mut fds = [0i32; 2];
    // SAFETY: pipe fills two descriptors, each then owned by exactly one File.
    assert_eq!(unsafe { libc::pipe2(fds.as_mut_ptr(), libc::O_CLOEXEC) }, 0);
    // SAFETY: as above.
    drop(unsafe { std::fs::File::from_raw_fd(fds[0]) });
    // SAFETY: as above.
    unsafe { std::fs::File::from_raw_fd(fds[1]) }
}

pub fn scene_text(name: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml")).unwrap()
}
