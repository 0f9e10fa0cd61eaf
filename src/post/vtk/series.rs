//! The snapshot series of a run: `.pvd` collections (ParaView opens one as an animation whose
//! time is the deviatoric strain εs) and a frame's snapshot with the shear band marked.
use super::array;
use crate::post::AnalysisError;
use crate::post::analysis::io::write_atomic;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The particle snapshot of tracks frame `frame` (a file name in `snapshots/`).
pub fn frame_file(frame: u32) -> String {
    format!("frame_{frame:04}.vtp")
}

/// The contact force lines of tracks frame `frame` (a file name in `snapshots/`).
pub fn contacts_file(frame: u32) -> String {
    format!("contacts_{frame:04}.vtp")
}

/// One dataset of a collection: its time value and file name (relative to the `.pvd`).
#[derive(Clone, Debug, PartialEq)]
pub struct PvdEntry {
    /// Time value (here εs, a fraction).
    pub time: f64,
    /// File name relative to the collection.
    pub file: String,
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('"', "&quot;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The `.pvd` document listing `entries` in order.
pub fn pvd_string(entries: &[PvdEntry]) -> String {
    let mut s = String::with_capacity(80 * entries.len() + 200);
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n  <Collection>\n");
    for e in entries {
        let t = if e.time.is_finite() { e.time } else { 0.0 };
        let _ = writeln!(
            s,
            "    <DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{}\"/>",
            xml_escape(&e.file)
        );
    }
    s.push_str("  </Collection>\n</VTKFile>\n");
    s
}

/// Write a `.pvd` collection (temp file + rename).
pub fn write_pvd(path: &Path, entries: &[PvdEntry]) -> Result<(), AnalysisError> {
    write_atomic(path, pvd_string(entries).as_bytes())
}

/// The whitespace-separated values of the first ASCII array named `name` in `section`.
fn ascii_values<'a>(section: &'a str, name: &str) -> Option<Vec<&'a str>> {
    let at = section.find(&format!("Name=\"{name}\""))?;
    let body = &section[at..];
    let open = body.find('>')? + 1;
    let close = body.find("</DataArray>")?;
    Some(body.get(open..close)?.split_whitespace().collect())
}

/// Insert a `band` array (0/1 by `id`) as the first array of the `tag` block (`PointData` or
/// `CellData`) of `text`, when that block has an `id` array.
fn insert_band(text: &str, tag: &str, band: &HashMap<u64, bool>) -> Option<String> {
    let start = text.find(&format!("<{tag}"))?;
    let end = start + text[start..].find(&format!("</{tag}>"))?;
    let ids = ascii_values(&text[start..end], "id")?;
    let mut flags = Vec::with_capacity(ids.len());
    for v in ids {
        let id: u64 = v.parse().ok()?;
        flags.push(band.get(&id).copied().unwrap_or(false));
    }
    let after_open = start + text[start..].find('\n')? + 1;
    let mut block = String::new();
    array(&mut block, "UInt8", "band", 1, flags.iter(), |b| {
        if *b { "1".into() } else { "0".into() }
    });
    let mut out = String::with_capacity(text.len() + block.len());
    out.push_str(&text[..after_open]);
    out.push_str(&block);
    out.push_str(&text[after_open..]);
    Some(out)
}

/// The outline snapshot `source` (written by [`super::bodies_vtp_string`]) with a `band`
/// array (0/1 by id) added to its cell data (and to its point data when that has `id`),
/// written to `dest` (temp file + rename); a copy when `band` is None or `source` has a band
/// already. Errors when `source` cannot be read or is not such a snapshot.
pub fn write_with_band(
    source: &Path,
    dest: &Path,
    band: Option<&HashMap<u64, bool>>,
) -> Result<(), AnalysisError> {
    let text = std::fs::read_to_string(source).map_err(|e| AnalysisError::io(source, e))?;
    let Some(band) = band.filter(|_| !text.contains("Name=\"band\"")) else {
        return write_atomic(dest, text.as_bytes());
    };
    let not_ours = || AnalysisError::io(source, "not a grainbox outline snapshot (no cell `id`)");
    let with_cells = insert_band(&text, "CellData", band).ok_or_else(not_ours)?;
    let both = insert_band(&with_cells, "PointData", band).unwrap_or(with_cells);
    write_atomic(dest, both.as_bytes())
}
