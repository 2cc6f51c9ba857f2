//! Errors: input errors (bad scenario, bad CSV, unstable step) exit with code 2 and name the file,
//! key or row, the value and what is allowed; run-time errors (GPU, I/O) exit with code 1.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The user's input is wrong; nothing was run.
    Input,
    /// No usable GPU adapter, or the device failed.
    Gpu,
    /// The device could not allocate a batch's buffers (a smaller batch may fit).
    GpuOutOfMemory,
    /// Reading or writing a file failed.
    Io,
    /// An output is locked by another run that is still going (it may succeed later).
    Busy,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub message: String,
}

/// Every message is one line: a line break that reaches it from the input (a quoted TOML key,
/// a CSV cell, a file name) or from a driver's report is written as `\n`.
fn one_line(message: String) -> String {
    if message.contains(['\n', '\r']) {
        message.replace('\r', "\\r").replace('\n', "\\n")
    } else {
        message
    }
}

impl Error {
    pub fn input(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::Input,
            message: one_line(message.into()),
        }
    }
    pub fn gpu(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::Gpu,
            message: one_line(message.into()),
        }
    }
    pub fn gpu_out_of_memory(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::GpuOutOfMemory,
            message: one_line(message.into()),
        }
    }
    pub fn busy(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::Busy,
            message: one_line(message.into()),
        }
    }
    pub fn io(path: &std::path::Path, e: impl fmt::Display) -> Error {
        Error {
            kind: ErrorKind::Io,
            message: one_line(format!("{}: {e}", path.display())),
        }
    }
    /// Prefixes the message with where it happened (a file name).
    pub fn context(mut self, what: impl fmt::Display) -> Error {
        self.message = one_line(format!("{what}: {}", self.message));
        self
    }
    /// Process exit code: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self.kind {
            ErrorKind::Input => 2,
            _ => 1,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for Error {}

/// Opens a file the user named as input (`what` is how the message names it: "--params",
/// "the scenario"). Refuses a folder and a character or block device (`/dev/zero` and
/// `/dev/full` never end; reading one would fill the memory); a FIFO or a pipe is read as it
/// streams.
pub fn open_input(path: &std::path::Path, what: &str) -> Result<std::fs::File, Error> {
    let shown = path.display();
    let meta = std::fs::metadata(path)
        .map_err(|e| Error::input(format!("{what} {shown}: cannot read it: {e}")))?;
    if meta.is_dir() {
        return Err(Error::input(format!(
            "{what} {shown}: is a folder, not a file"
        )));
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        if t.is_char_device() || t.is_block_device() {
            return Err(Error::input(format!(
                "{what} {shown}: is a device, not a file"
            )));
        }
    }
    #[cfg(unix)]
    if meta.file_type().is_fifo_like() {
        // A FIFO with no writer would block open() for ever: open it without waiting, then
        // read as usual. With no writer there the read ends at once (an empty input, refused
        // as such); a writer that is there (a process substitution, `<(…)`) is read in full.
        use std::os::unix::fs::OpenOptionsExt;
        use std::os::unix::io::AsRawFd;
        let f = std::fs::OpenOptions::new()
            .read(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| Error::input(format!("{what} {shown}: cannot read it: {e}")))?;
        // SAFETY: F_GETFL/F_SETFL on a descriptor this function owns.
        unsafe {
            let fd = f.as_raw_fd();
            let flags = libc::fcntl(fd, libc::F_GETFL);
            if flags >= 0 {
                libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK);
            }
        }
        return Ok(f);
    }
    std::fs::File::open(path)
        .map_err(|e| Error::input(format!("{what} {shown}: cannot read it: {e}")))
}

#[cfg(unix)]
trait FifoLike {
    fn is_fifo_like(&self) -> bool;
}

#[cfg(unix)]
impl FifoLike for std::fs::FileType {
    fn is_fifo_like(&self) -> bool {
        use std::os::unix::fs::FileTypeExt;
        self.is_fifo()
    }
}

/// Reads a text file the user named as input, at most `limit` bytes (a scenario is a few
/// kilobytes; a stream that goes on past the limit is refused rather than held in memory).
pub fn read_input(path: &std::path::Path, what: &str, limit: u64) -> Result<String, Error> {
    use std::io::Read;
    let mut text = String::new();
    open_input(path, what)?
        .take(limit + 1)
        .read_to_string(&mut text)
        .map_err(|e| Error::input(format!("{what} {}: cannot read it: {e}", path.display())))?;
    if text.len() as u64 > limit {
        return Err(Error::input(format!(
            "{what} {}: longer than {} MiB; a scenario is a few kilobytes",
            path.display(),
            limit >> 20
        )));
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_message_is_one_line_whatever_it_quotes() {
        let e = Error::input("unknown key `a\nb`").context("s.toml");
        assert_eq!(e.message, "s.toml: unknown key `a\\nb`");
        assert!(!Error::gpu("line 1\r\nline 2")
            .message
            .contains(['\n', '\r']));
        assert!(!Error::io(std::path::Path::new("x\ny"), "z")
            .message
            .contains('\n'));
    }
}
