//! Errors. Every error names where the bad input is (file and line, byte offset, TOML key or
//! the parameter of a library call, which the CLI reports as its flag) and what was expected
//! there; a failed solver or program keeps its own error as the source. The CLI maps them all
//! to exit code 2.

use std::fmt;
use std::path::PathBuf;

/// Where in a file an error was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Location {
    /// 1-based line of an ASCII file.
    Line(usize),
    /// 0-based byte offset in a binary file.
    Byte(usize),
    /// The file as a whole.
    File,
}

/// A mesh file that could not be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{path}{at}: {kind}")]
pub struct MeshError {
    pub path: String,
    pub at: Location,
    /// Boxed, so that a `Result` carrying a `MeshError` (or an [`Error`]) stays a few words
    /// whatever a kind holds.
    pub kind: Box<MeshErrorKind>,
}

impl MeshError {
    pub fn new(path: impl Into<String>, at: Location, kind: MeshErrorKind) -> Self {
        MeshError { path: path.into(), at, kind: Box::new(kind) }
    }
}

impl Location {
    /// The place in words, for a message that names a second place: "line 12", "byte 40".
    pub fn place(&self) -> String {
        match self {
            Location::Line(l) => format!("line {l}"),
            Location::Byte(b) => format!("byte {b}"),
            Location::File => "the file".into(),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(l) => write!(f, ":{l}"),
            Location::Byte(b) => write!(f, ": byte {b}"),
            Location::File => Ok(()),
        }
    }
}

/// What was wrong with a mesh file.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MeshErrorKind {
    #[error("cannot read: {0}")]
    Io(String),
    #[error("unexpected end of file; expected {0}")]
    Truncated(&'static str),
    #[error("expected {what} ({expected}), found '{found}'")]
    Expected { what: &'static str, expected: &'static str, found: String },
    /// A line of a line-oriented ASCII section with another number of fields than the format
    /// gives it; `layout` names the fields.
    #[error("{what} has {found} fields, expected {expected}: {layout}")]
    FieldCount { what: &'static str, found: usize, expected: String, layout: String },
    /// A section marker, an empty line or the end of the file where a record belongs.
    #[error("expected {what} {index} of the {count} that {} announces, found '{found}'", header.place())]
    MissingRecord { what: &'static str, index: usize, count: usize, header: Location, found: String },
    /// A record after the last one that the section's header announces.
    #[error("{what} beyond the {count} that {} announces: found '{found}' where {marker} belongs", header.place())]
    ExtraRecord { what: &'static str, count: usize, header: Location, marker: &'static str, found: String },
    #[error("missing {marker}: found '{found}' instead")]
    MissingEnd { marker: &'static str, found: String },
    #[error("no {0} section in the file")]
    MissingSection(&'static str),
    #[error("unsupported MSH version {0}; mrbench reads 2.2 and 4.1 (gmsh -format msh22 or msh41)")]
    UnsupportedVersion(String),
    #[error("unknown element type {0}; gmsh defines no such type")]
    UnknownElementType(i64),
    #[error(
        "unsupported element type {code} ({name}); mrbench reads points, 2- and 3-node lines, 3- and 6-node triangles and 4-node quadrangles"
    )]
    UnsupportedElementType { code: i64, name: &'static str },
    #[error("element {element} refers to node {node}, which $Nodes does not define")]
    NodeOutOfRange { element: u64, node: i64 },
    #[error("element {element} lists node {node} twice")]
    RepeatedNode { element: u64, node: u64 },
    #[error("duplicate node tag {0}")]
    DuplicateNode(u64),
    #[error("duplicate element tag {0}")]
    DuplicateElement(u64),
    #[error("{what} tag {tag} lies outside [{min}, {max}], the range that {} gives", header.place())]
    TagOutOfRange { what: &'static str, tag: u64, min: u64, max: u64, header: Location },
    #[error("a second name for physical group (dimension {dim}, tag {tag}); {} names it \"{first_name}\"", first.place())]
    DuplicatePhysicalName { dim: u8, tag: i32, first_name: String, first: Location },
    #[error("node {node}: coordinate {axis} is {value}, not a finite number")]
    NonFinite { node: u64, axis: &'static str, value: f64 },
    #[error("physical name \"{name}\" (dimension {dim}, tag {tag}) refers to no element")]
    UnusedPhysicalName { dim: u8, tag: i32, name: String },
    #[error("{0}")]
    Invalid(String),
}

/// Errors of the library outside mesh parsing.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error(transparent)]
    Mesh(#[from] MeshError),
    /// A file that could not be read or written: the path and the I/O error.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A well-formed file whose content is wrong (unknown key, bad value, hash mismatch).
    #[error("{path}: {message}")]
    Input { path: PathBuf, message: String },
    /// A bad command-line value; names the flag. Built by the CLI only: the library names
    /// its parameters by [`Error::Invalid`].
    #[error("{0}")]
    Usage(String),
    /// A parameter of a library call outside its range; `field` names it as the library
    /// knows it (`"valve.flow_rates"`), and the CLI says the flag it came from instead.
    #[error("{field}: {message}")]
    Invalid { field: &'static str, message: String },
    /// A solver of the library that failed (a factorisation, a Newton or ALG2 iteration, a
    /// DEM step): `stage` says what was being solved, `source` keeps the solver's own error.
    #[error("{stage}: {source}")]
    Solver {
        stage: String,
        #[source]
        source: SolverError,
    },
    /// Output that could not be encoded (JSON, TOML, CSV) or drawn (a plot); `what` names it.
    #[error("{what}: {source}")]
    Encode {
        what: String,
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// A check case that could not run, re-raised by a caller of the gate: the case and why.
    #[error("check case {case}: {message}")]
    Case { case: String, message: String },
    /// An external program (gmsh, GetDP, LAMMPS) that could not be run or failed.
    #[error("{0}")]
    External(String),
}

/// The error of a failed solver, kept by [`Error::Solver`] as the solver returned it: the
/// field solver's `FieldError`, the duct's `DuctError`, a factorisation's `SolveError`, the
/// DEM's `DemError`, `MutualError` or `ContactSolveError`, or [`SearchFailed`]. It is boxed
/// so that this module, which every other module uses, depends on none of them; the type is
/// recovered by [`SolverError::downcast_ref`].
#[derive(Debug)]
pub struct SolverError(Box<dyn std::error::Error + Send + Sync + 'static>);

impl SolverError {
    /// The solver's error as its own type, if it is a `T`.
    pub fn downcast_ref<T: std::error::Error + 'static>(&self) -> Option<&T> {
        self.0.downcast_ref::<T>()
    }
}

impl fmt::Display for SolverError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

/// Transparent, as thiserror's `#[error(transparent)]`: the display and the source are the
/// solver error's own.
impl std::error::Error for SolverError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source()
    }
}

/// A search of the library's own that has no error type (a bracketed root, a secant
/// iteration, a least-squares fit) and found no answer: what it looked for and why not.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct SearchFailed(pub String);

impl Error {
    pub fn io(path: impl Into<PathBuf>, e: std::io::Error) -> Self {
        Error::Io { path: path.into(), source: e }
    }

    pub fn input(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Error::Input { path: path.into(), message: message.into() }
    }

    pub fn invalid(field: &'static str, message: impl Into<String>) -> Self {
        Error::Invalid { field, message: message.into() }
    }

    /// A failed solver: what was being solved and the solver's own error.
    pub fn solver(stage: impl Into<String>, e: impl std::error::Error + Send + Sync + 'static) -> Self {
        Error::Solver { stage: stage.into(), source: SolverError(Box::new(e)) }
    }

    pub fn encode(what: impl Into<String>, e: impl Into<Box<dyn std::error::Error + Send + Sync>>) -> Self {
        Error::Encode { what: what.into(), source: e.into() }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
