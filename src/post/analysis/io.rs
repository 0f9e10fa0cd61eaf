//! Small file helpers shared by the analysis, plot, VTK and report layers.
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::post::AnalysisError;

/// A temporary sibling path for `path` (same folder, so that `rename` is atomic).
/// The extension is kept last (`name.tmp-PID.ext`) because some writers pick the format from it.
pub fn temp_sibling(path: &Path) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let name = match path.extension() {
        Some(ext) => format!(
            ".{stem}.tmp-{}.{}",
            std::process::id(),
            ext.to_string_lossy()
        ),
        None => format!(".{stem}.tmp-{}", std::process::id()),
    };
    path.with_file_name(name)
}

/// Write `bytes` to `path` via a temporary file in the same folder and a rename, so a reader
/// never sees a half-written file. Creates the parent folder if needed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), AnalysisError> {
    if let Some(parent) = path.parent()
        && !parent.as_os_str().is_empty()
    {
        fs::create_dir_all(parent)
            .map_err(|e| AnalysisError::io(parent, format!("cannot create folder: {e}")))?;
    }
    let tmp = temp_sibling(path);
    let result = (|| {
        let mut f = fs::File::create(&tmp).map_err(|e| AnalysisError::io(&tmp, e))?;
        f.write_all(bytes).map_err(|e| AnalysisError::io(&tmp, e))?;
        f.sync_all().map_err(|e| AnalysisError::io(&tmp, e))?;
        fs::rename(&tmp, path)
            .map_err(|e| AnalysisError::io(path, format!("cannot rename into place: {e}")))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// Rename a finished temporary file into place (removing the temporary on failure).
pub fn commit_temp(tmp: &Path, path: &Path) -> Result<(), AnalysisError> {
    fs::rename(tmp, path).map_err(|e| {
        let _ = fs::remove_file(tmp);
        AnalysisError::io(path, format!("cannot rename into place: {e}"))
    })
}
