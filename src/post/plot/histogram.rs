//! Density histograms (outlined bars), several series overlaid.
use super::{FONT, Figure, PlotError, pe, render, series_color};
use crate::post::analysis::rotation::Histogram;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

struct HistFig<'a> {
    title: &'a str,
    xl: &'a str,
    series: &'a [(String, &'a Histogram)],
}

impl Figure for HistFig<'_> {
    fn size(&self) -> (u32, u32) {
        (1000, 700)
    }
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), PlotError> {
        let x0 = self
            .series
            .iter()
            .filter_map(|s| s.1.edges.first())
            .fold(f64::INFINITY, |a, &b| a.min(b));
        let x1 = self
            .series
            .iter()
            .filter_map(|s| s.1.edges.last())
            .fold(f64::NEG_INFINITY, |a, &b| a.max(b));
        let (x0, x1) = if x0 < x1 { (x0, x1) } else { (0.0, 1.0) };
        let ymax = self
            .series
            .iter()
            .flat_map(|s| s.1.density.iter())
            .fold(0.0f64, |a, &b| a.max(b));
        let ymax = if ymax > 0.0 { ymax * 1.1 } else { 1.0 };
        let mut chart = ChartBuilder::on(root)
            .caption(self.title, (FONT, 28))
            .margin(20)
            .x_label_area_size(60)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, 0.0..ymax)
            .map_err(pe)?;
        let (fx, fy) = (super::tick_fmt(x0, x1), super::tick_fmt(0.0, ymax));
        chart
            .configure_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .x_desc(self.xl)
            .y_desc("probability density (1/°)")
            .label_style((FONT, 18))
            .axis_desc_style((FONT, 22))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(pe)?;
        for (i, (label, h)) in self.series.iter().enumerate() {
            let color = series_color(i);
            let fill = color.mix(if self.series.len() == 1 { 0.5 } else { 0.18 });
            chart
                .draw_series((0..h.density.len()).map(|k| {
                    Rectangle::new(
                        [(h.edges[k], 0.0), (h.edges[k + 1], h.density[k])],
                        fill.filled(),
                    )
                }))
                .map_err(pe)?;
            // Step outline.
            let mut pts = Vec::with_capacity(2 * h.density.len() + 2);
            for k in 0..h.density.len() {
                pts.push((h.edges[k], h.density[k]));
                pts.push((h.edges[k + 1], h.density[k]));
            }
            let lbl = format!("{label} (N = {})", h.n);
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(pe)?
                .label(lbl)
                .legend(move |(x, y)| {
                    Rectangle::new([(x, y - 6), (x + 20, y + 6)], color.filled())
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 18))
            .draw()
            .map_err(pe)?;
        Ok(())
    }
}

/// Overlaid density histograms, e.g. cumulative rotation of all / small / big particles.
pub fn histogram_plot(
    dir: &Path,
    name: &str,
    title: &str,
    x_label: &str,
    series: &[(String, &Histogram)],
) -> Result<Vec<PathBuf>, PlotError> {
    render(
        &HistFig {
            title,
            xl: x_label,
            series,
        },
        dir,
        name,
    )
}
