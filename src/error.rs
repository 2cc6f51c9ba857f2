//! Errors: input errors (bad scenario, bad CSV, unstable step) exit with code 2 and name the file,
//! key or row, the value and what is allowed; run-time errors (GPU, I/O) exit with code 1.

use std::fmt;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ErrorKind {
    /// The user's input is wrong; nothing was run.
    Input,
    /// No usable GPU adapter, or the device failed.
    Gpu,
    /// Reading or writing a file failed.
    Io,
}

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Error {
    pub kind: ErrorKind,
    pub message: String,
}

impl Error {
    pub fn input(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::Input,
            message: message.into(),
        }
    }
    pub fn gpu(message: impl Into<String>) -> Error {
        Error {
            kind: ErrorKind::Gpu,
            message: message.into(),
        }
    }
    pub fn io(path: &std::path::Path, e: impl fmt::Display) -> Error {
        Error {
            kind: ErrorKind::Io,
            message: format!("{}: {e}", path.display()),
        }
    }
    /// Prefixes the message with where it happened (a file name).
    pub fn context(mut self, what: impl fmt::Display) -> Error {
        self.message = format!("{what}: {}", self.message);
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
