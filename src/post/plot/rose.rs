//! Rose diagram of contact normals (axial data: each bin is drawn at θ and θ + π).
use super::{FONT, Figure, PlotError, pe, render, series_color};
use crate::post::analysis::fabric::{Fabric, Rose};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::f64::consts::PI;
use std::path::{Path, PathBuf};

struct RoseFig<'a> {
    title: &'a str,
    rose: &'a Rose,
    fabric: Option<&'a Fabric>,
}

fn nice_step(max: f64) -> f64 {
    let raw = max / 3.0;
    let p = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 2.5, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * p)
}

impl Figure for RoseFig<'_> {
    fn size(&self) -> (u32, u32) {
        (800, 860)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let fmax = self.rose.fraction.iter().fold(0.0f64, |a, &b| a.max(b));
        let fmax = if fmax > 0.0 { fmax } else { 1.0 };
        let step = nice_step(fmax);
        let rings = (fmax / step).ceil().max(1.0) as usize;
        let r = rings as f64 * step * 1.18;
        let area = root.titled(self.title, (FONT, 28)).map_err(pe)?;
        let sub = match self.fabric {
            Some(f) => format!(
                "fraction of contacts per {:.0}° bin; anisotropy a = 2(λ1−λ2) = {:.3}, principal direction {:.1}°, C = {}",
                180.0 / self.rose.counts.len().max(1) as f64,
                f.anisotropy,
                f.direction.to_degrees(),
                f.contacts
            ),
            None => "fraction of contacts per bin".to_string(),
        };
        let area = area.titled(&sub, (FONT, 16)).map_err(pe)?;
        let mut chart = ChartBuilder::on(&area)
            .margin(25)
            .build_cartesian_2d(-r..r, -r..r)
            .map_err(pe)?;
        let grey = RGBColor(190, 190, 190);
        // Rings and spokes.
        for k in 1..=rings {
            let rr = k as f64 * step;
            let ring: Vec<(f64, f64)> = (0..=120)
                .map(|i| {
                    let a = 2.0 * PI * i as f64 / 120.0;
                    (rr * a.cos(), rr * a.sin())
                })
                .collect();
            chart
                .draw_series(std::iter::once(PathElement::new(
                    ring,
                    grey.stroke_width(1),
                )))
                .map_err(pe)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{rr:.3}"),
                    (rr * 0.707, rr * 0.707),
                    (FONT, 14).into_font().color(&RGBColor(90, 90, 90)),
                )))
                .map_err(pe)?;
        }
        let rmax = rings as f64 * step;
        for k in 0..12 {
            let a = k as f64 * PI / 6.0;
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(0.0, 0.0), (rmax * a.cos(), rmax * a.sin())],
                    grey.stroke_width(1),
                )))
                .map_err(pe)?;
            let (lx, ly) = (1.08 * rmax * a.cos(), 1.08 * rmax * a.sin());
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{}°", k * 30),
                    (lx, ly),
                    TextStyle::from((FONT, 16).into_font())
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                )))
                .map_err(pe)?;
        }
        // Wedges.
        let c = series_color(0);
        for (k, &fr) in self.rose.fraction.iter().enumerate() {
            let (t0, t1) = (self.rose.edges[k], self.rose.edges[k + 1]);
            for shift in [0.0, PI] {
                let mut pts = vec![(0.0, 0.0)];
                for i in 0..=8 {
                    let a = shift + t0 + (t1 - t0) * i as f64 / 8.0;
                    pts.push((fr * a.cos(), fr * a.sin()));
                }
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        pts.clone(),
                        c.mix(0.55).filled(),
                    )))
                    .map_err(pe)?;
                pts.push((0.0, 0.0));
                chart
                    .draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(1))))
                    .map_err(pe)?;
            }
        }
        if let Some(f) = self.fabric {
            let (dx, dy) = (rmax * f.direction.cos(), rmax * f.direction.sin());
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(-dx, -dy), (dx, dy)],
                    12,
                    6,
                    RED.stroke_width(3),
                ))
                .map_err(pe)?;
        }
        Ok(())
    }
}

/// Rose diagram of a [`Rose`] with, if given, the fabric's principal direction (red dashed)
/// and anisotropy in the subtitle.
pub fn rose_plot(
    dir: &Path,
    name: &str,
    title: &str,
    rose: &Rose,
    fabric: Option<&Fabric>,
) -> Result<Vec<PathBuf>, PlotError> {
    render(
        &RoseFig {
            title,
            rose,
            fabric,
        },
        dir,
        name,
    )
}
