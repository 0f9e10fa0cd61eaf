//! Checkpoints: the complete state of a run in one compact binary file, so
//! that `grainbox run --resume DIR` continues bit-identically (see
//! `systems_docs/checkpoint.md`).
//!
//! The state ([`State`], `state.rs`) is a set of plain serde structs,
//! encoded with `postcard` (every `f64` as its bits, so values round-trip
//! exactly, NaN payloads included). It holds every entity's components
//! (particles and contacts in their table order, which fixes the order of
//! every floating-point sum), the Verlet list with the positions it was
//! built from, the clock, energy, the protocol's state machine, the laws'
//! current friction, the observables the protocol reads between samples,
//! and the output writers' progress (rows kept in memory, bytes written to
//! each file). Nothing that depends on the thread count is stored, so the
//! payload of the same state is the same bytes on 1 or 2 threads
//! ([`state_hash`]).
//!
//! - `capture.rs`: world → [`State`];
//! - `apply.rs`: [`State`] checked against the scene and put into a world;
//! - `file.rs`: the file around the payload (magic, format version,
//!   header with the scene hash, checksum), its atomic write and read;
//! - `signals.rs`: SIGINT/SIGTERM stop the run after a checkpoint.
use std::path::PathBuf;

use crate::scene::Scene;

mod apply;
mod capture;
mod file;
mod signals;
mod state;
#[cfg(test)]
mod tests;

pub use file::{FILE_NAME, FORMAT_VERSION, Header, file_bytes, parse, read, write};
pub use signals::{EXIT_INTERRUPTED, install_signal_handlers, interrupt_requested, signal_name};
pub use state::State;

/// What went wrong saving, reading or restoring a checkpoint. The texts
/// are what the user sees after "cannot resume from PATH: ".
#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error(
        "no checkpoint in {}: {} does not exist (the run wrote none yet: see output.checkpoint_every; or it finished, which removes it)",
        dir.display(),
        path.display()
    )]
    Missing { dir: PathBuf, path: PathBuf },
    #[error("cannot read {}: {source}", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{message}")]
    Write { message: String },
    #[error("truncated ({len} bytes): not a complete checkpoint")]
    Incomplete { len: usize },
    #[error("not a grainbox checkpoint (wrong magic bytes)")]
    Foreign,
    #[error(
        "written by an older grainbox (checkpoint format version {found}); this grainbox reads format version {reads}: re-run the scene without --resume, or resume with the grainbox that wrote it"
    )]
    OlderFormat { found: u32, reads: u32 },
    #[error(
        "written by a newer grainbox (checkpoint format version {found}); this grainbox reads format version {reads}: resume with the grainbox that wrote it"
    )]
    NewerFormat { found: u32, reads: u32 },
    #[error("truncated ({len} bytes): the header is incomplete")]
    HeaderIncomplete { len: usize },
    #[error("truncated: {len} bytes, the header announces {expected}")]
    Truncated { len: usize, expected: u64 },
    #[error("corrupted: {len} bytes, the header announces {expected}")]
    Oversized { len: usize, expected: u64 },
    #[error("corrupted: checksum mismatch")]
    Checksum,
    #[error(
        "written by grainbox {found}; this is grainbox {this} (a checkpoint only resumes with the version that wrote it)"
    )]
    OtherGrainbox { found: String, this: &'static str },
    #[error("checkpoint {part} cannot be decoded: {source}")]
    Decode {
        part: &'static str,
        source: postcard::Error,
    },
    #[error("checkpoint: {extra} unexpected bytes after the state")]
    Trailing { extra: usize },
    #[error("checkpoint does not fit the scene: {0}")]
    Mismatch(String),
    #[error("cannot checkpoint: {0}")]
    Unrepresentable(String),
}

/// For the `Result<_, String>` of [`crate::sim::Simulation`]'s API.
impl From<CheckpointError> for String {
    fn from(e: CheckpointError) -> String {
        e.to_string()
    }
}

/// FNV-1a 64 of `bytes` (checksum and state hash).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Hash of the scene as a run directory's `scene.ron` holds it.
pub fn scene_hash(scene: &Scene) -> u64 {
    fnv1a(crate::scene::to_ron(scene).as_bytes())
}

/// FNV-1a of the state payload of `world`: equal hashes mean equal state
/// (every component, contact, counter and output row, as bits). The error
/// is the [`CheckpointError`]'s text, as `Simulation::state_hash` returns it.
pub fn state_hash(world: &mut bevy_ecs::world::World) -> Result<u64, CheckpointError> {
    Ok(fnv1a(&State::capture(world)?.encode()))
}
