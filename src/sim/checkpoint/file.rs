//! The checkpoint file: a fixed prefix (magic, format version, body
//! length), the body (a postcard [`Header`], then the [`State`] payload)
//! and an FNV-1a checksum; written atomically, read with errors that say
//! what is wrong.
//!
//! ```text
//! offset  size  what
//!      0    12  MAGIC "GRAINBOXCKPT"
//!     12     4  FORMAT_VERSION, u32 little-endian
//!     16     8  N, the body length, u64 little-endian
//!     24     N  body: postcard Header, then the postcard State
//!   24+N     8  FNV-1a 64 of bytes 0..24+N, u64 little-endian
//! ```
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{CheckpointError, State, fnv1a, scene_hash};
use crate::scene::Scene;

/// Name of the checkpoint in a run directory.
pub const FILE_NAME: &str = "checkpoint.bin";
/// Version of the file layout; a file of another version is refused.
pub const FORMAT_VERSION: u32 = 6;
const MAGIC: &[u8; 12] = b"GRAINBOXCKPT";
/// Magic, format version and body length.
const PREFIX: usize = MAGIC.len() + 4 + 8;
const CHECKSUM: usize = 8;
/// The grainbox that reads and writes checkpoints.
const THIS_VERSION: &str = env!("CARGO_PKG_VERSION");

/// What a checkpoint file says about itself.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Header {
    /// From the fixed prefix (not repeated in the body).
    #[serde(skip)]
    pub format: u32,
    /// The grainbox version that wrote it.
    pub version: String,
    pub scene_name: String,
    pub scene_hash: u64,
    pub step: u64,
}

/// The whole file for `state` of `scene`.
pub fn file_bytes(scene: &Scene, state: &State) -> Vec<u8> {
    let header = Header {
        format: FORMAT_VERSION,
        version: THIS_VERSION.to_string(),
        scene_name: scene.name.clone(),
        scene_hash: scene_hash(scene),
        step: state.clock().step,
    };
    let mut out = Vec::with_capacity(4096);
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&0u64.to_le_bytes());
    // Strings and integers only: postcard cannot fail on them.
    let out = postcard::to_extend(&header, out).expect("postcard encodes a Header");
    let mut out = state.encode_into(out);
    let body = (out.len() - PREFIX) as u64;
    out[PREFIX - 8..PREFIX].copy_from_slice(&body.to_le_bytes());
    let sum = fnv1a(&out);
    out.extend_from_slice(&sum.to_le_bytes());
    out
}

/// Check a checkpoint file's framing (magic, format, length, checksum,
/// grainbox version) and return its header and payload.
pub fn parse(bytes: &[u8]) -> Result<(Header, &[u8]), CheckpointError> {
    let len = bytes.len();
    let format = check_prefix(bytes)?;
    let mut word = [0u8; 8];
    word.copy_from_slice(&bytes[PREFIX - 8..PREFIX]);
    let body = u64::from_le_bytes(word);
    let expected = (PREFIX as u64)
        .saturating_add(body)
        .saturating_add(CHECKSUM as u64);
    let len64 = len as u64;
    if len64 != expected {
        return Err(if len64 < expected {
            CheckpointError::Truncated { len, expected }
        } else {
            CheckpointError::Oversized { len, expected }
        });
    }
    let body_end = len - CHECKSUM;
    word.copy_from_slice(&bytes[body_end..]);
    if fnv1a(&bytes[..body_end]) != u64::from_le_bytes(word) {
        return Err(CheckpointError::Checksum);
    }
    let (mut header, payload) = postcard::take_from_bytes::<Header>(&bytes[PREFIX..body_end])
        .map_err(|source| CheckpointError::Decode {
            part: "header",
            source,
        })?;
    header.format = format;
    if header.version != THIS_VERSION {
        return Err(CheckpointError::OtherGrainbox {
            found: header.version,
            this: THIS_VERSION,
        });
    }
    Ok((header, payload))
}

/// The magic bytes, the format version (returned) and a complete prefix.
fn check_prefix(bytes: &[u8]) -> Result<u32, CheckpointError> {
    let len = bytes.len();
    let format_end = MAGIC.len() + 4;
    if len < format_end || !bytes.starts_with(MAGIC) {
        let partial = MAGIC.starts_with(bytes) || bytes.starts_with(MAGIC);
        return Err(if len < format_end && partial {
            CheckpointError::Incomplete { len }
        } else {
            CheckpointError::Foreign
        });
    }
    let mut word = [0u8; 4];
    word.copy_from_slice(&bytes[MAGIC.len()..format_end]);
    let found = u32::from_le_bytes(word);
    if found < FORMAT_VERSION {
        return Err(CheckpointError::OlderFormat {
            found,
            reads: FORMAT_VERSION,
        });
    }
    if found > FORMAT_VERSION {
        return Err(CheckpointError::NewerFormat {
            found,
            reads: FORMAT_VERSION,
        });
    }
    if len < PREFIX {
        return Err(CheckpointError::HeaderIncomplete { len });
    }
    Ok(found)
}

/// Read `dir/checkpoint.bin` with a clear error when there is none.
pub fn read(dir: &Path) -> Result<Vec<u8>, CheckpointError> {
    let path = dir.join(FILE_NAME);
    std::fs::read(&path).map_err(|source| {
        if source.kind() == std::io::ErrorKind::NotFound {
            CheckpointError::Missing {
                dir: dir.to_path_buf(),
                path,
            }
        } else {
            CheckpointError::Read { path, source }
        }
    })
}

/// Write `bytes` as `dir/checkpoint.bin` atomically (a temporary file,
/// synced, then renamed: a kill leaves the previous checkpoint intact).
pub fn write(dir: &Path, bytes: &[u8]) -> Result<PathBuf, CheckpointError> {
    let path = dir.join(FILE_NAME);
    crate::core::output::write_atomic(&path, bytes)
        .map_err(|message| CheckpointError::Write { message })?;
    Ok(path)
}
