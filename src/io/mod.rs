//! Files ballast writes and reads: save files (whole-model restart), VTK for ParaView, HDF5
//! snapshots (feature `hdf5`), CSV histories, and the progress line of long commands.
//!
//! This layer uses only core types: it never names Rhai. What the script layer keeps (Rhai
//! globals, function sources, callbacks) reaches a save file through [`save::SessionState`],
//! plain data the script layer converts to and from.

pub mod fields;
#[cfg(feature = "hdf5")]
pub mod hdf5;
pub mod history;
pub mod progress;
pub mod save;
pub mod vtk;

use std::path::PathBuf;
use thiserror::Error;

/// An error of the output layer. Every message names the file.
#[derive(Debug, Error)]
pub enum IoError {
    /// The operating system refused a read or write.
    #[error("{path}: {source}")]
    Os {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The file is not a ballast save file (wrong magic bytes).
    #[error("{path}: not a ballast save file")]
    NotASave {
        /// The file.
        path: PathBuf,
    },
    /// A save file of another format version.
    #[error("{path}: save format version {found}, this ballast ({ballast}) reads versions {oldest} to {expected}")]
    Version {
        /// The file.
        path: PathBuf,
        /// Version found in the file.
        found: u32,
        /// Newest version this build reads (the one it writes).
        expected: u32,
        /// Oldest version this build reads.
        oldest: u32,
        /// This build's version string.
        ballast: &'static str,
    },
    /// The file is shorter or longer than its header says (an interrupted copy or write).
    #[error("{path}: truncated or damaged save file: header announces {expected} bytes of data, found {found}")]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Bytes the header announces.
        expected: u64,
        /// Bytes present.
        found: u64,
    },
    /// The checksum does not match: the file was damaged after it was written.
    #[error("{path}: corrupt save file: checksum mismatch ({what})")]
    Checksum {
        /// The file.
        path: PathBuf,
        /// Which checksum failed.
        what: &'static str,
    },
    /// The data passed the checksums but does not decode, or decodes to a model that breaks
    /// the core's invariants (a damaged or crafted file).
    #[error("{path}: damaged save: {what}")]
    Damaged {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// The data could not be encoded or decoded.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A request that cannot be satisfied (unknown history, bad option, ...).
    #[error("{0}")]
    Invalid(String),
}

impl IoError {
    /// An OS error on `path`.
    pub fn os(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        IoError::Os {
            path: path.into(),
            source,
        }
    }
}

/// Result of the output layer.
pub type IoResult<T> = Result<T, IoError>;
