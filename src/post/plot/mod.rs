//! Plots (plotters): every figure is written as `NAME.svg` and `NAME.png` into a folder.
//!
//! PNG text uses DejaVu Sans embedded from the `dejavu` crate through plotters' `ab_glyph`
//! feature, so no system font is needed. SVG text names `sans-serif` and is laid out with the
//! same font metrics.
//!
//! - [`curves`]: σ1/σ3–εs, εv–εs (several runs and measured data), r_m histories;
//! - [`histogram`]: rotation density histograms;
//! - [`rose`]: contact-normal rose diagram with the fabric's principal direction;
//! - [`map`]: particle maps coloured by cumulative rotation or band membership.

pub mod curves;
pub mod histogram;
pub mod map;
pub mod rose;

pub use curves::{
    Curve, RM_BAND_SETS, RM_SIZE_SETS, line_plot, rm_history_plot, stress_ratio_plot,
    volumetric_plot,
};
pub use histogram::histogram_plot;
pub use map::{band_map, rotation_map};
pub use rose::rose_plot;

use crate::post::AnalysisError;
use crate::post::analysis::io::{commit_temp, temp_sibling};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// Font family used for all text.
pub const FONT: &str = "sans-serif";

/// Why a plot was not drawn or written.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// An embedded font plotters does not accept (the font's name).
    #[error("plot: embedded {0} is not a valid font")]
    Font(&'static str),
    /// A drawing operation of plotters that failed.
    #[error("plot: {0}")]
    Draw(String),
    /// Data a figure cannot show (what and why in the message).
    #[error("{0}")]
    Data(String),
    /// The plot folder or a plot file that cannot be created or written.
    #[error(transparent)]
    File(#[from] AnalysisError),
}

impl From<PlotError> for String {
    fn from(e: PlotError) -> Self {
        e.to_string()
    }
}

/// Register the embedded DejaVu fonts with plotters (idempotent).
pub fn ensure_fonts() -> Result<(), PlotError> {
    static DONE: OnceLock<Result<(), &'static str>> = OnceLock::new();
    DONE.get_or_init(|| {
        for name in ["sans-serif", "serif", "monospace"] {
            plotters::style::register_font(name, FontStyle::Normal, dejavu::sans::regular())
                .map_err(|_| "DejaVu Sans")?;
            plotters::style::register_font(name, FontStyle::Bold, dejavu::sans::bold())
                .map_err(|_| "DejaVu Sans Bold")?;
        }
        Ok(())
    })
    .map_err(PlotError::Font)
}

/// A figure that can be drawn on any plotters backend.
pub trait Figure {
    /// Size in pixels (width, height).
    fn size(&self) -> (u32, u32);
    /// Draw onto `root` (already filled white).
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError>;
}

/// Convert any plotters error into a message.
pub(crate) fn pe<E: std::fmt::Display>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

/// Render `fig` to `dir/name.svg` and `dir/name.png` (each via temp file + rename) and return
/// both paths.
pub fn render<F: Figure>(fig: &F, dir: &Path, name: &str) -> Result<Vec<PathBuf>, PlotError> {
    ensure_fonts()?;
    std::fs::create_dir_all(dir).map_err(|e| AnalysisError::io(dir, e))?;
    let size = fig.size();
    let svg = dir.join(format!("{name}.svg"));
    let png = dir.join(format!("{name}.png"));
    let tmp = temp_sibling(&svg);
    {
        let root = SVGBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        fig.draw(&root)?;
        root.present().map_err(|e| AnalysisError::io(&svg, e))?;
    }
    commit_temp(&tmp, &svg)?;
    let tmp = temp_sibling(&png);
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(pe)?;
        fig.draw(&root)?;
        root.present().map_err(|e| AnalysisError::io(&png, e))?;
    }
    commit_temp(&tmp, &png)?;
    Ok(vec![svg, png])
}

/// A distinguishable colour for series `i` (Tableau 10).
pub fn series_color(i: usize) -> RGBColor {
    const C: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (214, 39, 40),
        (44, 160, 44),
        (255, 127, 14),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let c = C[i % C.len()];
    RGBColor(c.0, c.1, c.2)
}

/// Diverging blue–white–red colour for t in [−1, 1] (clamped; NaN gives grey).
pub fn diverging(t: f64) -> RGBColor {
    if !t.is_finite() {
        return RGBColor(160, 160, 160);
    }
    let t = t.clamp(-1.0, 1.0);
    let (lo, mid, hi) = (
        (33.0, 102.0, 172.0),
        (247.0, 247.0, 247.0),
        (178.0, 24.0, 43.0),
    );
    let (a, b, s) = if t < 0.0 { (mid, lo, -t) } else { (mid, hi, t) };
    let l = |x: f64, y: f64| (x + (y - x) * s).round() as u8;
    RGBColor(l(a.0, b.0), l(a.1, b.1), l(a.2, b.2))
}

/// Tick label formatter for an axis spanning `lo..hi`: just enough decimals for ~8 ticks.
pub(crate) fn tick_fmt(lo: f64, hi: f64) -> impl Fn(&f64) -> String {
    let span = (hi - lo).abs();
    let dec = if span > 0.0 && span.is_finite() {
        (-(span / 8.0).log10().floor()).clamp(0.0, 8.0) as usize
    } else {
        2
    };
    move |v: &f64| {
        let s = format!("{v:.dec$}");
        if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
            s[1..].to_string()
        } else {
            s
        }
    }
}

/// Finite min and max of values (None if none is finite).
pub(crate) fn finite_range<'a>(v: impl IntoIterator<Item = &'a f64>) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for &x in v {
        if x.is_finite() {
            r = Some(match r {
                None => (x, x),
                Some((a, b)) => (a.min(x), b.max(x)),
            });
        }
    }
    r
}

/// Pad a range by a fraction on both sides; widen a degenerate one.
pub(crate) fn padded(r: (f64, f64), frac: f64) -> (f64, f64) {
    let (a, b) = r;
    let w = b - a;
    if w <= 0.0 || !w.is_finite() {
        let d = if a.abs() > 0.0 { a.abs() * 0.1 } else { 1.0 };
        return (a - d, b + d);
    }
    (a - frac * w, b + frac * w)
}

/// Points of a regular polygon (or a 24-gon for a disk) around (x, y): `radius` is the
/// inscribed radius of a polygon; vertex k at angle + (2k + 1)π/n, so at angle 0 a face is
/// normal to +x.
pub(crate) fn outline(x: f64, y: f64, radius: f64, sides: u32, angle: f64) -> Vec<(f64, f64)> {
    use std::f64::consts::PI;
    let (n, r, phase) = if sides >= 3 {
        let n = sides as usize;
        // tracks.csv gives the circumradius; regular polygons are built with
        // a flat face down at angle 0 (vertices at −π/2 + π/n + 2πk/n).
        (n, radius, angle - PI / 2.0 + PI / n as f64)
    } else {
        (24, radius, 0.0)
    };
    (0..n)
        .map(|k| {
            let a = phase + 2.0 * PI * k as f64 / n as f64;
            (x + r * a.cos(), y + r * a.sin())
        })
        .collect()
}
