//! Particle maps: colour by cumulative rotation (diverging scale with colour bar) or by shear
//! band membership (black = band, as in Fig. 9 of the seed study). Polygons (`sides > 0`) are
//! drawn as regular polygons at their orientation, disks as 24-gons, all to scale.
use super::{FONT, Figure, PlotError, diverging, outline, pe, render};
use crate::post::analysis::tracks::Frame;
use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

enum Colouring<'a> {
    Rotation { vmax_deg: f64 },
    Band(&'a HashMap<u64, bool>),
}

struct MapFig<'a> {
    title: &'a str,
    frame: &'a Frame,
    colouring: Colouring<'a>,
    bounds: (f64, f64, f64, f64),
}

const MAP_W: u32 = 900;
const BAR_W: u32 = 150;

fn bounds(frame: &Frame) -> (f64, f64, f64, f64) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for i in 0..frame.len() {
        let r = frame.radius[i] * if frame.sides_of(i) >= 3 { 1.2 } else { 1.0 };
        x0 = x0.min(frame.x[i] - r);
        x1 = x1.max(frame.x[i] + r);
        y0 = y0.min(frame.y[i] - r);
        y1 = y1.max(frame.y[i] + r);
    }
    if !(x1 > x0 && y1 > y0) {
        return (0.0, 1.0, 0.0, 1.0);
    }
    let p = 0.02 * (x1 - x0).max(y1 - y0);
    (x0 - p, x1 + p, y0 - p, y1 + p)
}

impl Figure for MapFig<'_> {
    fn size(&self) -> (u32, u32) {
        let (x0, x1, y0, y1) = self.bounds;
        let pw = (MAP_W - 40 - 80) as f64;
        let ph = pw * (y1 - y0) / (x1 - x0);
        (
            MAP_W + BAR_W,
            (ph + 40.0 + 60.0 + 50.0).clamp(300.0, 2400.0) as u32,
        )
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let area = root.titled(self.title, (FONT, 26)).map_err(pe)?;
        let (map_area, bar_area) = area.split_horizontally(MAP_W);
        let (x0, x1, y0, y1) = self.bounds;
        // Build once to measure the plotting area, then fit the ranges to an equal aspect.
        let build = |xr: (f64, f64), yr: (f64, f64)| {
            ChartBuilder::on(&map_area)
                .margin(20)
                .x_label_area_size(60)
                .y_label_area_size(80)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        };
        let probe = build((x0, x1), (y0, y1)).map_err(pe)?;
        let (pw, ph) = probe.plotting_area().dim_in_pixel();
        drop(probe);
        let (sx, sy) = ((x1 - x0) / pw.max(1) as f64, (y1 - y0) / ph.max(1) as f64);
        let s = sx.max(sy);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let (hw, hh) = (0.5 * s * pw as f64, 0.5 * s * ph as f64);
        let mut chart = build((cx - hw, cx + hw), (cy - hh, cy + hh)).map_err(pe)?;
        let (fx, fy) = (
            super::tick_fmt(cx - hw, cx + hw),
            super::tick_fmt(cy - hh, cy + hh),
        );
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style((FONT, 16))
            .axis_desc_style((FONT, 20))
            .draw()
            .map_err(pe)?;
        let f = self.frame;
        let edge = RGBColor(70, 70, 70);
        match &self.colouring {
            Colouring::Rotation { vmax_deg } => {
                for i in 0..f.len() {
                    let col = diverging(f.rotation[i].to_degrees() / vmax_deg);
                    draw_particle(&mut chart, f, i, col, edge)?;
                }
                draw_colour_bar(&bar_area, *vmax_deg)?;
            }
            Colouring::Band(band) => {
                let light = RGBColor(225, 225, 225);
                let (mut nin, mut nout) = (0usize, 0usize);
                for i in 0..f.len() {
                    let inside = band.get(&f.id[i]).copied().unwrap_or(false);
                    if inside {
                        nin += 1
                    } else {
                        nout += 1
                    }
                    let col = if inside { BLACK } else { light };
                    draw_particle(&mut chart, f, i, col, RGBColor(130, 130, 130))?;
                }
                draw_band_legend(&bar_area, nin, nout, light)?;
            }
        }
        Ok(())
    }
}

/// Particle `i` of `f` filled with `fill`, outlined with `edge`.
fn draw_particle<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    f: &Frame,
    i: usize,
    fill: RGBColor,
    edge: RGBColor,
) -> Result<(), PlotError> {
    let pts = outline(f.x[i], f.y[i], f.radius[i], f.sides_of(i), f.angle_of(i));
    chart
        .draw_series(std::iter::once(Polygon::new(pts.clone(), fill.filled())))
        .map_err(pe)?;
    let mut closed = pts;
    closed.push(closed[0]);
    chart
        .draw_series(std::iter::once(PathElement::new(
            closed,
            edge.stroke_width(1),
        )))
        .map_err(pe)?;
    Ok(())
}

/// The band map's legend: black = band, `light` = outside, with their shares of particles.
fn draw_band_legend<DB: DrawingBackend>(
    bar_area: &DrawingArea<DB, Shift>,
    nin: usize,
    nout: usize,
    light: RGBColor,
) -> Result<(), PlotError> {
    let n = (nin + nout).max(1) as f64;
    let style = (FONT, 18).into_font();
    bar_area
        .draw(&Rectangle::new([(10, 60), (34, 84)], BLACK.filled()))
        .map_err(pe)?;
    bar_area
        .draw(&Text::new("band", (40, 62), style.clone()))
        .map_err(pe)?;
    bar_area
        .draw(&Text::new(
            format!("{:.1} %", 100.0 * nin as f64 / n),
            (40, 86),
            (FONT, 15).into_font(),
        ))
        .map_err(pe)?;
    bar_area
        .draw(&Rectangle::new([(10, 120), (34, 144)], light.filled()))
        .map_err(pe)?;
    bar_area
        .draw(&Rectangle::new(
            [(10, 120), (34, 144)],
            RGBColor(130, 130, 130).stroke_width(1),
        ))
        .map_err(pe)?;
    bar_area
        .draw(&Text::new("outside", (40, 122), style))
        .map_err(pe)?;
    bar_area
        .draw(&Text::new(
            format!("{:.1} %", 100.0 * nout as f64 / n),
            (40, 146),
            (FONT, 15).into_font(),
        ))
        .map_err(pe)?;
    Ok(())
}

/// The colour bar of the rotation map, −`vmax` to `vmax` degrees.
fn draw_colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    vmax: f64,
) -> Result<(), PlotError> {
    let mut bar = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(90)
        .margin_left(10)
        .margin_right(10)
        .set_label_area_size(LabelAreaPosition::Right, 80)
        .build_cartesian_2d(0.0..1.0, -vmax..vmax)
        .map_err(pe)?;
    let fy = super::tick_fmt(-vmax, vmax);
    bar.configure_mesh()
        .y_label_formatter(&fy)
        .disable_mesh()
        .disable_x_axis()
        .y_desc("cumulative rotation (°), + = counter-clockwise")
        .label_style((FONT, 15))
        .axis_desc_style((FONT, 15))
        .draw()
        .map_err(pe)?;
    let n = 100;
    bar.draw_series((0..n).map(|k| {
        let a = -vmax + 2.0 * vmax * k as f64 / n as f64;
        let b = -vmax + 2.0 * vmax * (k + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            diverging((a + b) / (2.0 * vmax)).filled(),
        )
    }))
    .map_err(pe)?;
    bar.draw_series(std::iter::once(Rectangle::new(
        [(0.0, -vmax), (1.0, vmax)],
        BLACK.stroke_width(1),
    )))
    .map_err(pe)?;
    Ok(())
}

/// Symmetric colour range for rotations: the 98th percentile of |θ| in degrees, rounded up.
fn rotation_scale(frame: &Frame) -> f64 {
    let mut a: Vec<f64> = frame
        .rotation
        .iter()
        .map(|t| t.to_degrees().abs())
        .filter(|v| v.is_finite())
        .collect();
    if a.is_empty() {
        return 1.0;
    }
    a.sort_by(f64::total_cmp);
    let p = a[((a.len() - 1) as f64 * 0.98) as usize];
    if p <= 0.0 {
        return 1.0;
    }
    let step = if p > 20.0 {
        10.0
    } else if p > 5.0 {
        5.0
    } else {
        10f64.powf(p.log10().floor())
    };
    (p / step).ceil() * step
}

/// Map of one frame coloured by cumulative rotation (blue = clockwise, red = counter-clockwise;
/// colour range ±98th percentile of |θ|) with a colour bar.
pub fn rotation_map(
    dir: &Path,
    name: &str,
    title: &str,
    frame: &Frame,
) -> Result<Vec<PathBuf>, PlotError> {
    if frame.is_empty() {
        return Err(PlotError::Data(format!(
            "rotation map '{name}': frame {} has no particle",
            frame.frame
        )));
    }
    let vmax_deg = rotation_scale(frame);
    render(
        &MapFig {
            title,
            frame,
            colouring: Colouring::Rotation { vmax_deg },
            bounds: bounds(frame),
        },
        dir,
        name,
    )
}

/// Map of one frame with shear band particles black and the others light grey.
pub fn band_map(
    dir: &Path,
    name: &str,
    title: &str,
    frame: &Frame,
    band: &HashMap<u64, bool>,
) -> Result<Vec<PathBuf>, PlotError> {
    if frame.is_empty() {
        return Err(PlotError::Data(format!(
            "band map '{name}': frame {} has no particle",
            frame.frame
        )));
    }
    render(
        &MapFig {
            title,
            frame,
            colouring: Colouring::Band(band),
            bounds: bounds(frame),
        },
        dir,
        name,
    )
}
