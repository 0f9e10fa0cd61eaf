//! Output files: written to a temporary name and renamed, so no file is
//! ever left half-written.
use std::io::Write;
use std::path::Path;

/// Write `contents` to `path` atomically (temp file in the same folder, then rename).
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), String> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("out")
    ));
    let mut f =
        std::fs::File::create(&tmp).map_err(|e| format!("cannot create {}: {e}", tmp.display()))?;
    f.write_all(contents)
        .and_then(|_| f.sync_all())
        .map_err(|e| format!("cannot write {}: {e}", tmp.display()))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| format!("cannot rename {} to {}: {e}", tmp.display(), path.display()))
}

/// Open `path` for appending after cutting it back to `len` bytes, which
/// must hold exactly `lines` complete lines: an output file continued after
/// a checkpoint. Errors (no panic) when the file is missing, shorter than
/// `len`, or does not match.
pub fn reopen_truncated(path: &Path, len: u64, lines: u64) -> Result<std::fs::File, String> {
    use std::io::{Read, Seek, SeekFrom};
    let name = path.display();
    let mut f = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(path)
        .map_err(|e| format!("cannot resume: cannot open {name}: {e}"))?;
    let size = f
        .metadata()
        .map_err(|e| format!("cannot resume: {name}: {e}"))?
        .len();
    if size < len {
        return Err(format!(
            "cannot resume: {name} has {size} bytes but the checkpoint recorded {len}: the file was truncated or replaced after the checkpoint"
        ));
    }
    let mut kept = Vec::new();
    (&mut f)
        .take(len)
        .read_to_end(&mut kept)
        .map_err(|e| format!("cannot resume: cannot read {name}: {e}"))?;
    let found = kept.iter().filter(|&&b| b == b'\n').count() as u64;
    if found != lines || kept.last().is_some_and(|&b| b != b'\n') {
        return Err(format!(
            "cannot resume: the first {len} bytes of {name} hold {found} lines, the checkpoint expects {lines} complete lines: the file does not belong to this checkpoint"
        ));
    }
    f.set_len(len)
        .and_then(|_| f.seek(SeekFrom::End(0)).map(|_| ()))
        .map_err(|e| format!("cannot resume: cannot truncate {name}: {e}"))?;
    Ok(f)
}
