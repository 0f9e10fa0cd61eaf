//! The oedometer's `stages.csv`: the e–log σ1 curve of its stages.
use std::path::{Path, PathBuf};

use super::plot::{self, Curve, PlotError};

/// (σ1, void ratio) of each stage of `stages.csv`; none when the file is
/// absent or has no such columns.
pub fn read_stages(path: &Path) -> Option<Vec<(f64, f64)>> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (s, e) = (col("sigma1")?, col("void_ratio")?);
    let rows = lines
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            Some((f.get(s)?.parse().ok()?, f.get(e)?.parse().ok()?))
        })
        .collect();
    Some(rows)
}

/// The e–log σ1 plot of `dir/stages.csv` into `plots` (x: log10 of σ1 in
/// kPa), or none without stages.
pub fn e_log_sigma_plot(dir: &Path, plots: &Path) -> Option<Result<Vec<PathBuf>, PlotError>> {
    let rows = read_stages(&dir.join("stages.csv"))?;
    let rows: Vec<(f64, f64)> = rows
        .into_iter()
        .filter(|(s, e)| *s > 0.0 && e.is_finite())
        .collect();
    if rows.is_empty() {
        return None;
    }
    let curve = Curve {
        label: "stages".into(),
        x: rows.iter().map(|r| (r.0 / 1e3).log10()).collect(),
        y: rows.iter().map(|r| r.1).collect(),
        measured: true,
        dashed: false,
    };
    Some(plot::line_plot(
        plots,
        "e_log_sigma1",
        "Oedometer: void ratio against σ1",
        "log10 σ1 (kPa)",
        "void ratio e",
        &[curve],
    ))
}
