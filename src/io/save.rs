//! Save files: the whole model, restartable bit for bit.
//!
//! # Format (version 3)
//! A 32-byte header, then the payload:
//!
//! | bytes  | content                                                         |
//! |--------|-----------------------------------------------------------------|
//! | 0..8   | magic `b"BALLAST\x1a"`                                          |
//! | 8..12  | format version, u32 little-endian ([`FORMAT_VERSION`])          |
//! | 12..16 | flags, u32 (0)                                                  |
//! | 16..24 | payload length in bytes, u64 little-endian                      |
//! | 24..28 | CRC-32 (IEEE) of the payload                                    |
//! | 28..32 | CRC-32 of bytes 0..28                                           |
//!
//! The payload is a [`SaveFile`] encoded with `postcard` (serde; floats as their exact bits):
//! the model, then the session, then the model's rigid groups, then the rolling-resistance
//! section ([`RollingState`]: each group's rolling properties and every pair's rolling moment).
//! Version 2 files end after the session and still load: with no rigid groups, no rolling
//! resistance and zero moments.
//! A file of another version, a truncated file or one whose checksums do not match is refused
//! with an error that says which, before anything is decoded, so the model in memory is never
//! touched by a bad file. A file that passes its checksums but does not decode, or decodes to
//! a state that breaks an invariant of the core ([`World::check_restored`]: array lengths,
//! contact-list indices, ids, finite and positive values, ...), is refused as
//! `FILE: damaged save: WHAT`.
//!
//! Writes are atomic ([`write_atomic`]): the bytes go to a temporary file in the same
//! directory, which is flushed to disk and then renamed over the target, so a crash leaves
//! either the old file or the new one, never half of one.
//!
//! Any change to a saved type (`World` and everything in it, [`SessionState`]) changes the
//! encoding: bump [`FORMAT_VERSION`] with it.

use super::history::{Histories, StateError};
use super::{write_atomic, IoError, IoResult};
use crate::core::restore::RollingState;
use crate::core::World;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Magic bytes at the start of every save file.
pub const MAGIC: [u8; 8] = *b"BALLAST\x1a";
/// The save format this build writes and reads.
pub const FORMAT_VERSION: u32 = 3;
/// The oldest save format this build reads (version 2: no rigid groups, no rolling section).
pub const OLDEST_VERSION: u32 = 2;
/// Header length, bytes.
pub const HEADER_LEN: usize = 32;

/// A Rhai value as plain data (the script layer converts `Dynamic` to and from it).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// `()`.
    Unit,
    /// A boolean.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float (exact bits).
    Float(f64),
    /// A character.
    Char(char),
    /// A string.
    Str(String),
    /// An array.
    Array(Vec<Value>),
    /// An object map, in key order.
    Map(Vec<(String, Value)>),
    /// A `vec3`.
    Vec3([f64; 3]),
    /// A blob.
    Blob(Vec<u8>),
    /// A typed handle the script layer knows how to rebuild (ball id, wall name, ...):
    /// type name and key.
    Handle(String, String),
}

/// A Rhai function called between steps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CallbackSpec {
    /// Function name.
    pub function: String,
    /// Steps between calls.
    pub every: u64,
}

/// An `export vtk PREFIX every N` series in progress.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VtkSeriesState {
    /// File prefix.
    pub prefix: String,
    /// Steps between files (0: none while cycling).
    pub every: u64,
    /// Files written so far: (model time, step).
    pub written: Vec<(f64, u64)>,
    /// ASCII arrays instead of base64 binary.
    pub ascii: bool,
}

/// A Rhai global variable.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GlobalVar {
    /// Name.
    pub name: String,
    /// Value.
    pub value: Value,
    /// Defined with `const` (read-only).
    pub constant: bool,
}

/// What the executor keeps beside the [`World`] (no Rhai): histories, periodic exports, the
/// displacement reference.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutputState {
    /// Recorded histories.
    pub histories: Histories,
    /// Periodic VTK series (`export vtk PREFIX every N`), and every prefix exported so far.
    pub vtk: Vec<VtkSeriesState>,
    /// Periodic HDF5 series (`export hdf5 FILE every N append`): (file, every).
    pub hdf5: Vec<(String, u64)>,
    /// Reference positions for `plot balls color-by displacement`: (ball id, position).
    pub reference: Option<Vec<(u32, [f64; 3])>>,
}

/// What the scripting host keeps: callbacks, Rhai globals, the sources of its functions.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HostState {
    /// Callbacks, in call order.
    pub callbacks: Vec<CallbackSpec>,
    /// Rhai global variables, in definition order.
    pub globals: Vec<GlobalVar>,
    /// Rhai sources whose function definitions (and top-level imports) persist (`define`
    /// blocks, `script call` files), in the order they were run. On restore only their
    /// functions and imports are re-created, their statements are not run again.
    pub function_sources: Vec<String>,
}

/// What lives beside the [`World`] in a session and is saved with it.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SessionState {
    /// The executor's part.
    pub output: OutputState,
    /// The scripting host's part.
    pub host: HostState,
    /// Named pieces other layers add (key, bytes); unknown keys are kept as they are.
    pub extra: Vec<(String, Vec<u8>)>,
}

/// The payload of a save file.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SaveFile {
    /// The ballast version that wrote it (for messages).
    pub ballast_version: String,
    /// The model.
    pub world: World,
    /// Whether the contact lists were stale when saved (a skipped field of `Neighbors`).
    pub neighbors_dirty: bool,
    /// Session state.
    pub session: SessionState,
}

/// Encode a save file's bytes (header and payload).
pub fn encode(world: &World, session: &SessionState) -> IoResult<Vec<u8>> {
    #[derive(Serialize)]
    struct SaveRef<'a> {
        ballast_version: &'a str,
        world: &'a World,
        neighbors_dirty: bool,
        session: &'a SessionState,
        rigid: &'a [crate::core::rigid::RigidGroup],
    }
    let cannot = |e: postcard::Error| IoError::Format {
        path: PathBuf::new(),
        message: format!("cannot encode the model: {e}"),
    };
    let mut payload = postcard::to_stdvec(&SaveRef {
        ballast_version: env!("CARGO_PKG_VERSION"),
        world,
        neighbors_dirty: world.neighbors().dirty,
        session,
        rigid: world.rigid(),
    })
    .map_err(cannot)?;
    payload.extend(postcard::to_stdvec(&world.rolling_state()).map_err(cannot)?);
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    let head_crc = crc32fast::hash(&out[..28]);
    out.extend_from_slice(&head_crc.to_le_bytes());
    out.extend_from_slice(&payload);
    Ok(out)
}

/// Check a save file's header and checksums and decode it. `path` is for messages.
pub fn decode(bytes: &[u8], path: &Path) -> IoResult<SaveFile> {
    let p = || path.to_path_buf();
    if bytes.len() < 8 || bytes[..8] != MAGIC {
        return Err(IoError::NotASave { path: p() });
    }
    if bytes.len() < HEADER_LEN {
        return Err(IoError::Truncated {
            path: p(),
            expected: HEADER_LEN as u64,
            found: bytes.len() as u64,
        });
    }
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().expect("4 bytes"));
    if crc32fast::hash(&bytes[..28]) != u32_at(28) {
        return Err(IoError::Checksum {
            path: p(),
            what: "header",
        });
    }
    let version = u32_at(8);
    if !(OLDEST_VERSION..=FORMAT_VERSION).contains(&version) {
        return Err(IoError::Version {
            path: p(),
            found: version,
            expected: FORMAT_VERSION,
            oldest: OLDEST_VERSION,
            ballast: env!("CARGO_PKG_VERSION"),
        });
    }
    let len = u64::from_le_bytes(bytes[16..24].try_into().expect("8 bytes"));
    let found = (bytes.len() - HEADER_LEN) as u64;
    if found != len {
        return Err(IoError::Truncated {
            path: p(),
            expected: len,
            found,
        });
    }
    let payload = &bytes[HEADER_LEN..];
    if crc32fast::hash(payload) != u32_at(24) {
        return Err(IoError::Checksum {
            path: p(),
            what: "data",
        });
    }
    let damaged = |what: String| IoError::Damaged { path: p(), what };
    let decode_err = |e: postcard::Error| damaged(format!("cannot decode the saved model: {e}"));
    let (mut file, rest): (SaveFile, &[u8]) =
        postcard::take_from_bytes(payload).map_err(decode_err)?;
    let mut rigid = Vec::new();
    let (rolling, rest) = if version >= 3 {
        let (saved, rest) = postcard::take_from_bytes(rest).map_err(decode_err)?;
        rigid = saved;
        postcard::take_from_bytes::<RollingState>(rest)
            .map_err(|e| damaged(format!("cannot decode the rolling-resistance section: {e}")))?
    } else {
        (RollingState::default(), rest)
    };
    if !rest.is_empty() {
        return Err(damaged(format!(
            "{} bytes after the end of the saved model",
            rest.len()
        )));
    }
    // The checksums show the file is as written, not that a ballast wrote it: check what the
    // core and the executor rely on before anything uses it.
    file.world
        .check_restored_with_rigid(rigid)
        .map_err(damaged)?;
    if version >= 3 {
        file.world.restore_rolling(rolling).map_err(damaged)?;
    }
    file.session.check().map_err(|e| damaged(e.to_string()))?;
    file.world.prepare_restored(file.neighbors_dirty);
    Ok(file)
}

impl SessionState {
    /// Check restored session state (histories, periodic exports, the displacement
    /// reference). `Err` says what is wrong.
    pub fn check(&self) -> Result<(), StateError> {
        let o = &self.output;
        o.histories.check()?;
        if let Some(r) = &o.reference {
            if r.iter().any(|(_, p)| !p.iter().all(|x| x.is_finite())) {
                return Err(StateError::Reference);
            }
        }
        if self.host.callbacks.iter().any(|c| c.every == 0) {
            return Err(StateError::Callback);
        }
        Ok(())
    }
}

/// Save the model and session to `path`, atomically.
pub fn save(path: &Path, world: &World, session: &SessionState) -> IoResult<()> {
    let bytes = encode(world, session).map_err(|e| match e {
        IoError::Format { message, .. } => IoError::Format {
            path: path.to_path_buf(),
            message,
        },
        e => e,
    })?;
    write_atomic(path, &bytes)
}

/// Read and check a save file. Nothing in memory changes on error: the caller swaps the
/// returned world in only on success.
pub fn load(path: &Path) -> IoResult<SaveFile> {
    let bytes = std::fs::read(path).map_err(|e| IoError::os(path, e))?;
    decode(&bytes, path)
}
