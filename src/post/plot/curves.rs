//! Line charts: stress ratio and volumetric strain versus εs, r_m histories.
use super::{FONT, Figure, PlotError, finite_range, padded, pe, render, series_color};
use crate::post::analysis::rotation::RmHistory;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One series of a line chart. Measured data is drawn as black-edged markers, runs as lines.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// Abscissae (in plot units).
    pub x: Vec<f64>,
    /// Ordinates (in plot units).
    pub y: Vec<f64>,
    /// Draw as markers (measured data) instead of a line.
    pub measured: bool,
    /// Dashed line.
    pub dashed: bool,
}

impl Curve {
    /// A line series.
    pub fn line(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Curve {
            label: label.into(),
            x,
            y,
            ..Curve::default()
        }
    }
    /// A measured (marker) series.
    pub fn measured(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Self {
        Curve {
            label: label.into(),
            x,
            y,
            measured: true,
            dashed: false,
        }
    }
    fn scaled(&self, sx: f64, sy: f64) -> Curve {
        Curve {
            x: self.x.iter().map(|v| v * sx).collect(),
            y: self.y.iter().map(|v| v * sy).collect(),
            ..self.clone()
        }
    }
}

struct LineFig<'a> {
    title: &'a str,
    xl: &'a str,
    yl: &'a str,
    curves: &'a [Curve],
    y_from_zero: bool,
}

impl Figure for LineFig<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let xr = finite_range(self.curves.iter().flat_map(|c| c.x.iter())).unwrap_or((0.0, 1.0));
        let mut yr =
            finite_range(self.curves.iter().flat_map(|c| c.y.iter())).unwrap_or((0.0, 1.0));
        if self.y_from_zero {
            yr.0 = yr.0.min(0.0);
        }
        let (x0, x1) = padded(xr, 0.02);
        let (y0, y1) = padded(yr, 0.06);
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FONT, 28))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(pe)?;
        let (fx, fy) = (super::tick_fmt(x0, x1), super::tick_fmt(y0, y1));
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc(self.xl)
            .y_desc(self.yl)
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 22))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(pe)?;
        let mut any_label = false;
        for (i, c) in self.curves.iter().enumerate() {
            let color = if c.measured { BLACK } else { series_color(i) };
            let pts: Vec<(f64, f64)> =
                c.x.iter()
                    .zip(&c.y)
                    .filter(|(a, b)| a.is_finite() && b.is_finite())
                    .map(|(a, b)| (*a, *b))
                    .collect();
            let anno = if c.measured {
                let step = (pts.len() / 60).max(1);
                chart
                    .draw_series(
                        pts.iter()
                            .step_by(step)
                            .map(|&p| Circle::new(p, 4, color.stroke_width(2))),
                    )
                    .map_err(pe)?
            } else if c.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 10, 6, color.stroke_width(2)))
                    .map_err(pe)?
            } else {
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(pe)?
            };
            if !c.label.is_empty() {
                any_label = true;
                let measured = c.measured;
                anno.label(c.label.clone()).legend(move |(x, y)| {
                    if measured {
                        Circle::new((x + 10, y), 4, color.stroke_width(2)).into_dyn()
                    } else {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3))
                            .into_dyn()
                    }
                });
            }
        }
        if any_label {
            chart
                .configure_series_labels()
                .position(legend_corner(self.curves, (x0, x1), (y0, y1)))
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 18))
                .draw()
                .map_err(pe)?;
        }
        Ok(())
    }
}

/// The corner (of four) with the fewest data points, for the legend box.
fn legend_corner(curves: &[Curve], xr: (f64, f64), yr: (f64, f64)) -> SeriesLabelPosition {
    let mut n = [0usize; 4]; // lower right, upper right, upper left, lower left
    for c in curves {
        for (x, y) in c.x.iter().zip(&c.y) {
            let u = (x - xr.0) / (xr.1 - xr.0);
            let v = (y - yr.0) / (yr.1 - yr.0);
            if !(u.is_finite() && v.is_finite()) {
                continue;
            }
            let (right, left, low, high) = (u > 0.5, u < 0.5, v < 0.4, v > 0.6);
            if right && low {
                n[0] += 1
            }
            if right && high {
                n[1] += 1
            }
            if left && high {
                n[2] += 1
            }
            if left && low {
                n[3] += 1
            }
        }
    }
    let best = (0..4).min_by_key(|&k| n[k]).unwrap_or(0);
    [
        SeriesLabelPosition::LowerRight,
        SeriesLabelPosition::UpperRight,
        SeriesLabelPosition::UpperLeft,
        SeriesLabelPosition::LowerLeft,
    ][best]
        .clone()
}

/// A generic line chart of `curves` with title and axis labels (units in the labels).
pub fn line_plot(
    dir: &Path,
    name: &str,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<Vec<PathBuf>, PlotError> {
    render(
        &LineFig {
            title,
            xl: x_label,
            yl: y_label,
            curves,
            y_from_zero: false,
        },
        dir,
        name,
    )
}

/// σ1/σ3 versus εs. Curves hold εs as a fraction and the ratio; the axis shows εs in %.
pub fn stress_ratio_plot(
    dir: &Path,
    name: &str,
    curves: &[Curve],
) -> Result<Vec<PathBuf>, PlotError> {
    let c: Vec<Curve> = curves.iter().map(|c| c.scaled(100.0, 1.0)).collect();
    line_plot(
        dir,
        name,
        "Stress ratio during shear",
        "deviatoric strain εs (%)",
        "stress ratio σ1/σ3 (–)",
        &c,
    )
}

/// εv versus εs (both fractions in, % on the axes; compression positive).
pub fn volumetric_plot(
    dir: &Path,
    name: &str,
    curves: &[Curve],
) -> Result<Vec<PathBuf>, PlotError> {
    let c: Vec<Curve> = curves.iter().map(|c| c.scaled(100.0, 100.0)).collect();
    line_plot(
        dir,
        name,
        "Volumetric strain during shear",
        "deviatoric strain εs (%)",
        "volumetric strain εv (%, compression +)",
        &c,
    )
}

/// Picks one set's r_m out of an [`crate::post::analysis::RmSets`].
pub type RmGetter = fn(&crate::post::analysis::RmSets) -> Option<f64>;

fn rm_curves(h: &RmHistory, sets: &[(&str, RmGetter)]) -> Vec<Curve> {
    sets.iter()
        .filter_map(|(label, get)| {
            let (x, y): (Vec<f64>, Vec<f64>) = h
                .iter()
                .filter_map(|s| get(s).map(|v| (s.deviatoric_strain * 100.0, v)))
                .unzip();
            (!x.is_empty()).then(|| Curve::line(*label, x, y))
        })
        .collect()
}

/// The r_m sets of [`rm_history_plot`]: all particles, inside and outside the shear band.
pub const RM_BAND_SETS: &[(&str, RmGetter)] = &[
    ("all", |s| s.all),
    ("inside band", |s| s.inside),
    ("outside band", |s| s.outside),
];

/// The r_m sets by size class: all, small and big particles.
pub const RM_SIZE_SETS: &[(&str, RmGetter)] = &[
    ("all", |s| s.all),
    ("small", |s| s.small),
    ("big", |s| s.big),
];

/// r_m history of the chosen sets ([`RM_BAND_SETS`], [`RM_SIZE_SETS`]) versus εs (%).
pub fn rm_history_plot(
    dir: &Path,
    name: &str,
    title: &str,
    h: &RmHistory,
    sets: &[(&str, RmGetter)],
) -> Result<Vec<PathBuf>, PlotError> {
    render(
        &LineFig {
            title,
            xl: "deviatoric strain εs (%)",
            yl: "mean |cumulative rotation| rm (°)",
            curves: &rm_curves(h, sets),
            y_from_zero: true,
        },
        dir,
        name,
    )
}
