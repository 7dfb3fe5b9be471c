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

use std::io::Write;
use std::path::{Path, PathBuf};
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

/// Where a simulated fault strikes during [`write_atomic_with_fault`] (tests only).
#[doc(hidden)]
#[derive(Clone, Copy, Debug)]
pub enum Fault {
    /// No fault.
    None,
    /// Return an I/O error after writing this many bytes (a full disk).
    ErrorAfter(usize),
    /// Abort the process after writing (and flushing) this many bytes (a crash or kill).
    AbortAfter(usize),
}

/// Write `bytes` to `path` atomically: temporary file in the same directory, flush and fsync,
/// rename over `path`, fsync the directory. On error the temporary file is removed and `path`
/// is untouched. A symlink is followed and its target replaced; a path that is not a regular
/// file (a device such as `/dev/null`, a FIFO) is written in place, see [`replace_atomic`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> IoResult<()> {
    write_atomic_with_fault(path, bytes, Fault::None)
}

/// [`write_atomic`] with a simulated fault, for the tests.
#[doc(hidden)]
pub fn write_atomic_with_fault(path: &Path, bytes: &[u8], fault: Fault) -> IoResult<()> {
    replace_atomic(path, |tmp| {
        let mut f = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(true)
            .open(tmp)?;
        match fault {
            Fault::None => f.write_all(bytes).and_then(|_| f.flush()),
            Fault::ErrorAfter(n) => {
                f.write_all(&bytes[..n.min(bytes.len())])?;
                Err(std::io::Error::new(
                    std::io::ErrorKind::StorageFull,
                    "simulated: no space left on device",
                ))
            }
            Fault::AbortAfter(n) => {
                f.write_all(&bytes[..n.min(bytes.len())])?;
                f.sync_all()?;
                std::process::abort();
            }
        }
    })
    .map_err(|e| match e {
        ReplaceError::Fill(e) | ReplaceError::Commit(e) => IoError::os(path, e),
    })
}

/// Why [`replace_atomic`] failed: while the temporary file was written, or while it was
/// made durable and renamed.
pub enum ReplaceError<E> {
    /// The `fill` function's error.
    Fill(E),
    /// fsync or rename failed.
    Commit(std::io::Error),
}

/// Where an output path really leads.
enum Target {
    /// A regular file, or nothing yet: replace it by a rename (symlinks already followed).
    Replace(PathBuf),
    /// Something else (a character device, a FIFO, a socket): write it in place, as a rename
    /// would swap the device node for a regular file.
    InPlace,
}

/// Follow `path` through its symlinks (a dangling one leads to the file it names, which the
/// write creates) and say how to write what it leads to.
fn resolve_target(path: &Path) -> std::io::Result<Target> {
    let mut p = path.to_path_buf();
    // The kernel's own limit on symlink hops (Linux MAXSYMLINKS).
    for _ in 0..40 {
        let meta = match std::fs::symlink_metadata(&p) {
            Ok(m) => m,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Target::Replace(p)),
            Err(e) => return Err(e),
        };
        let kind = meta.file_type();
        if kind.is_symlink() {
            let link = std::fs::read_link(&p)?;
            p = if link.is_absolute() {
                link
            } else {
                p.parent().map(|d| d.join(&link)).unwrap_or(link)
            };
        } else if kind.is_dir() {
            return Err(std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory",
            ));
        } else if kind.is_file() {
            return Ok(Target::Replace(p));
        } else {
            return Ok(Target::InPlace);
        }
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::InvalidInput,
        "too many levels of symbolic links",
    ))
}

/// Replace `path` atomically by what `fill` writes to the temporary path it is given (in the
/// same directory as the real file, so the rename cannot cross file systems): fsync it, rename
/// it over the file, fsync the directory. On error the temporary file is removed and the file
/// is untouched. A symlink is followed, so the link stays and its target gets the new bytes.
/// A path that is neither a regular file nor absent (`/dev/null`, `/dev/full`, a FIFO) is
/// handed to `fill` itself: written in place, its errors reported as `fill`'s.
pub fn replace_atomic<E>(
    path: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), ReplaceError<E>> {
    let path = match resolve_target(path).map_err(ReplaceError::Commit)? {
        Target::Replace(p) => p,
        Target::InPlace => return fill(path).map_err(ReplaceError::Fill),
    };
    let path = path.as_path();
    let name = match path.file_name() {
        Some(n) => n.to_string_lossy().into_owned(),
        None => {
            return Err(ReplaceError::Commit(std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "not a file name",
            )))
        }
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    if let Err(e) = fill(&tmp) {
        let _ = std::fs::remove_file(&tmp);
        return Err(ReplaceError::Fill(e));
    }
    let commit = (|| -> std::io::Result<()> {
        std::fs::OpenOptions::new()
            .write(true)
            .open(&tmp)?
            .sync_all()?;
        std::fs::rename(&tmp, path)?;
        // Make the rename itself durable.
        #[cfg(unix)]
        if let Ok(d) = std::fs::File::open(&dir) {
            let _ = d.sync_all();
        }
        Ok(())
    })();
    if let Err(e) = commit {
        let _ = std::fs::remove_file(&tmp);
        return Err(ReplaceError::Commit(e));
    }
    Ok(())
}
