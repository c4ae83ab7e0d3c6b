//! Fallible writes to stdout and stderr: `println!`/`eprintln!` panic when the stream is closed
//! (`mirrorvis scene S | true`) or full (`> /dev/full`). Every line the command line prints goes
//! through here: a write error on stdout is an [`Error::Io`] named `stdout` — a closed pipe
//! ends the process quietly ([`is_broken_pipe`], exit [`BROKEN_PIPE_EXIT`]), anything else (no
//! space left) is reported and exits 1; a write error on stderr is ignored (there is nowhere
//! left to say it), and the exit code still tells.

use std::io::Write;

use crate::error::{Error, Result};

/// The exit code after a closed stdout: what a shell reports for a process SIGPIPE ended
/// (128 + 13), as `head` and other Unix tools' writers do.
pub const BROKEN_PIPE_EXIT: i32 = 141;

/// Writes `text` to stdout and flushes it.
pub fn out(text: &str) -> Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_all(text.as_bytes()).and_then(|_| o.flush()).map_err(|e| Error::io("stdout", e))
}

/// Writes one line to stderr; a failure is ignored (see the module's documentation).
pub fn err(text: &str) {
    let mut e = std::io::stderr().lock();
    let _ = e.write_all(text.as_bytes()).and_then(|_| e.write_all(b"\n")).and_then(|_| e.flush());
}

/// Whether `e` is a write to a closed pipe (EPIPE), on stdout or on a streamed output.
pub fn is_broken_pipe(e: &Error) -> bool {
    matches!(e, Error::Io { source, .. } if source.kind() == std::io::ErrorKind::BrokenPipe)
}

/// `println!` through [`out`]: `?` on its error (only in functions returning [`Result`]).
macro_rules! outln {
    ($($t:tt)*) => {
        $crate::cli::io::out(&format!("{}\n", format_args!($($t)*)))?
    };
}
pub(crate) use outln;

/// `eprintln!` through [`err`].
macro_rules! say {
    ($($t:tt)*) => {
        $crate::cli::io::err(&format!($($t)*))
    };
}
pub(crate) use say;
