//! The library's typed errors. Every variant carries what a user needs to fix the input: the file, the
//! element or field, and what was expected against what was found.

use std::path::PathBuf;

/// dynid's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Every failure the library reports.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A URDF file (or string) that dynid cannot read. `line` is 1-based; 0 when unknown.
    #[error("{source_name}:{line}: {element}: {message}")]
    Urdf { source_name: String, line: u32, element: String, message: String },

    /// An OpenSim model (`.osim`) or ExternalLoads XML that dynid cannot read or does not support. `line` is
    /// 1-based; 0 when unknown; `element` names the XML element (and its `name`).
    #[error("{source_name}:{line}: {element}: {message}")]
    Osim { source_name: String, line: u32, element: String, message: String },

    /// A CSV file (or string) that dynid cannot read. `line` is 1-based (the header row is line 1); 0 when the
    /// error concerns the whole file. `column` names the column (or lists several); empty when the error concerns
    /// a whole row or the file. The message leaves out a line 0 and an empty column.
    #[error(
        "{file}{}: {}{message}",
        if *.line == 0 { String::new() } else { format!(":{}", .line) },
        if .column.is_empty() { String::new() } else { format!("{}: ", .column) }
    )]
    Csv { file: String, line: u64, column: String, message: String },

    /// A file could not be read or written.
    #[error("{path}: {error}")]
    Io { path: PathBuf, error: std::io::Error },

    /// A model that is not a valid kinematic tree, or a name or index that does not exist in it.
    #[error("model {model}: {message}")]
    Model { model: String, message: String },

    /// Two sizes that must agree do not.
    #[error("{what}: expected {expected}, found {found}")]
    Shape { what: String, expected: String, found: String },

    /// A value that is outside its domain (NaN, negative where positive is required, …).
    #[error("{what}: {message}")]
    InvalidInput { what: String, message: String },

    /// A linear-algebra operation that cannot be carried out (for example eq. 2.8 on a rank-deficient matrix).
    #[error("{operation}: {message}")]
    Numerical { operation: String, message: String },

    /// The GPU backend was requested but dynid was built without the `gpu` feature.
    #[error(
        "the GPU backend was requested but dynid was built without the `gpu` feature (rebuild with `--features gpu`)"
    )]
    GpuNotCompiled,

    /// No GPU adapter could be found or opened.
    #[error("no usable GPU adapter: {reason}")]
    NoGpuAdapter { reason: String },

    /// A GPU operation failed (validation, out of memory, device lost, mapping, a limit exceeded).
    #[error("GPU {operation} failed: {message}")]
    Gpu { operation: String, message: String },

    /// A C3D file that dynid cannot read (or a C3D description it cannot write). `section` is `header`,
    /// `parameter`, `data`, `force plate` or `write`; `field` names the `GROUP:PARAMETER`, the header word or the
    /// byte offset concerned (empty when the error concerns the whole section); the message says what was expected
    /// against what was found.
    #[error("{file}: {section}: {}{message}", if .field.is_empty() { String::new() } else { format!("{}: ", .field) })]
    C3d { file: String, section: String, field: String, message: String },
}

impl Error {
    /// Wraps an `std::io::Error` with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Error::Io { path: path.into(), error }
    }

    pub(crate) fn shape(what: impl Into<String>, expected: impl ToString, found: impl ToString) -> Self {
        Error::Shape { what: what.into(), expected: expected.to_string(), found: found.to_string() }
    }

    pub(crate) fn invalid(what: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidInput { what: what.into(), message: message.into() }
    }
}
