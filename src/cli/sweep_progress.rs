//! The current phase of each running point, for the sweep's progress bar:
//! read from the last complete row of the run's `history.csv` (its
//! `phase` and `deviatoric_strain`), so the driver needs nothing from the
//! child but the file it writes anyway.
use std::io::{Read, Seek, SeekFrom};
use std::path::Path;

/// How many bytes from the end of `history.csv` are read (a row is a few
/// hundred bytes).
const TAIL_BYTES: u64 = 8192;

/// The last complete line of a file and its first line (the header).
fn header_and_last_line(path: &Path) -> Option<(String, String)> {
    let mut f = std::fs::File::open(path).ok()?;
    let mut head = String::new();
    std::io::BufRead::read_line(&mut std::io::BufReader::new(&mut f), &mut head).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(TAIL_BYTES)))
        .ok()?;
    let mut tail = String::new();
    f.take(TAIL_BYTES).read_to_string(&mut tail).ok()?;
    let complete = tail.rsplit_once('\n')?.0;
    let last = complete.rsplit('\n').next()?.to_string();
    (last != head.trim_end()).then(|| (head.trim_end().to_string(), last))
}

/// "phase εs = x %" of a run directory, or None before its first row.
pub fn phase_of(run_dir: &Path) -> Option<String> {
    let (head, last) = header_and_last_line(&run_dir.join("history.csv"))?;
    let cols: Vec<&str> = head.split(',').collect();
    let cells: Vec<&str> = last.split(',').collect();
    if cells.len() != cols.len() {
        return None;
    }
    let at = |name: &str| cols.iter().position(|c| *c == name).map(|i| cells[i]);
    let phase = at("phase")?;
    match at("deviatoric_strain").and_then(|v| v.parse::<f64>().ok()) {
        Some(e) if phase == "shear" => Some(format!("{phase} εs = {:.1} %", 100.0 * e)),
        _ => Some(phase.to_string()),
    }
}

/// The progress message: each running point with its phase.
pub fn message(running: &[(String, std::path::PathBuf)]) -> String {
    running
        .iter()
        .map(|(name, dir)| match phase_of(dir) {
            Some(p) => format!("{name} ({p})"),
            None => name.clone(),
        })
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_phase_is_the_last_complete_row() {
        let d = std::env::temp_dir().join(format!("grainbox-phase-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        assert_eq!(phase_of(&d), None);
        std::fs::write(d.join("history.csv"), "step,phase,deviatoric_strain\n").unwrap();
        assert_eq!(phase_of(&d), None);
        std::fs::write(
            d.join("history.csv"),
            "step,phase,deviatoric_strain\n0,generate,0\n200,shear,0.0312\n400,sh",
        )
        .unwrap();
        assert_eq!(phase_of(&d).as_deref(), Some("shear εs = 3.1 %"));
        std::fs::write(
            d.join("history.csv"),
            "step,phase,deviatoric_strain\n0,generate,0\n",
        )
        .unwrap();
        assert_eq!(phase_of(&d).as_deref(), Some("generate"));
        let _ = std::fs::remove_dir_all(&d);
    }
}
