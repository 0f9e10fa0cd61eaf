//! `DIR/report.html` of a sweep: every finished run's σ1/σ3 and εv against
//! εs overlaid (`DIR/plots_sweep/`, PNG and SVG), and the table of the
//! points (name, overrides, status, the headline numbers of `summary.json`,
//! CPU time), each name linking the run's own report. Rewritten at the end
//! of every sweep; `grainbox study DIR` adds the comparison with the study.
use std::fmt::Write as _;
use std::path::Path;

use super::exec::Outcome;
use super::points::Point;
use crate::post::analysis::load_history;
use crate::post::plot::{Curve, line_plot};

/// The `summary.json` numbers the table shows: (key, header).
const HEADLINE: [(&str, &str); 5] = [
    ("critical_stress_ratio", "(σ1/σ3)cs"),
    ("peak_stress_ratio", "peak σ1/σ3"),
    ("final_volumetric_strain", "final εv"),
    ("rm_total_deg", "r_m all (°)"),
    ("rotation_ratio_small_big", "r_m small/big"),
];

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The curves of `column` (or σ1/σ3 when None) of the finished runs.
fn curves(points: &[Point], outcomes: &[Outcome], runs: &Path, column: Option<&str>) -> Vec<Curve> {
    let mut out = Vec::new();
    for (p, o) in points.iter().zip(outcomes) {
        if o.status.word() != "done" {
            continue;
        }
        let Ok(h) = load_history(&runs.join(&p.name).join("history.csv")) else {
            continue;
        };
        let xy = match column {
            None => h.stress_ratio().and_then(|y| h.xy("deviatoric_strain", &y)),
            Some(c) => h
                .xy_cols("deviatoric_strain", c)
                .map(|(x, y)| (x, y.iter().map(|v| v * 100.0).collect())),
        };
        if let Some((x, y)) = xy {
            let x = x.iter().map(|v| v * 100.0).collect();
            out.push(Curve::line(p.name.clone(), x, y));
        }
    }
    out
}

/// A number of a run's `summary.json`.
fn headline(runs: &Path, p: &Point, key: &str) -> String {
    std::fs::read_to_string(runs.join(&p.name).join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v.get(key).and_then(serde_json::Value::as_f64))
        .map_or_else(|| "—".into(), |x| format!("{x:.4}"))
}

fn table(h: &mut String, points: &[Point], outcomes: &[Outcome], runs: &Path) {
    h.push_str("<table><tr><th>run</th><th>overrides</th><th>status</th>");
    for (_, head) in HEADLINE {
        let _ = write!(h, "<th>{}</th>", esc(head));
    }
    h.push_str("<th>CPU (s)</th></tr>\n");
    for (p, o) in points.iter().zip(outcomes) {
        let sets: Vec<String> = p.set_args();
        let status = match o.status.error() {
            e if e.is_empty() => o.status.word().to_string(),
            e => format!("{}: {e}", o.status.word()),
        };
        let _ = write!(
            h,
            "<tr><td><a href=\"runs/{n}/report.html\">{n}</a></td><td><code>{}</code></td><td>{}</td>",
            esc(&sets.join(" ")),
            esc(&status),
            n = esc(&p.name)
        );
        for (key, _) in HEADLINE {
            let _ = write!(h, "<td>{}</td>", headline(runs, p, key));
        }
        let cpu = o
            .cpu_seconds
            .map_or_else(|| "—".into(), |c| format!("{c:.1}"));
        let _ = writeln!(h, "<td>{cpu}</td></tr>");
    }
    h.push_str("</table>\n");
}

/// Write `out/report.html` (and its figures) for the sweep's points.
pub fn write(out: &Path, name: &str, points: &[Point], outcomes: &[Outcome]) -> Result<(), String> {
    let runs = out.join("runs");
    let mut h = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>grainbox sweep: {t}</title>\n<style>body{{font-family:sans-serif;max-width:1300px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 8px;text-align:left}}th{{background:#f3f3f3}}img{{max-width:100%;border:1px solid #ddd}}.figs{{display:grid;grid-template-columns:repeat(auto-fill,minmax(480px,1fr));gap:1em}}</style></head><body>\n<h1>Sweep: {t}</h1>\n<p>{n} points; the table is also <a href=\"sweep.csv\">sweep.csv</a>.</p>\n<div class=\"figs\">\n",
        t = esc(name),
        n = points.len()
    );
    let plots = out.join("plots_sweep");
    for (stem, column, title, y) in [
        (
            "stress_ratio",
            None,
            "σ1/σ3 of every run",
            "stress ratio σ1/σ3 (–)",
        ),
        (
            "volumetric_strain",
            Some("volumetric_strain"),
            "εv of every run",
            "volumetric strain εv (%, compression +)",
        ),
    ] {
        let c = curves(points, outcomes, &runs, column);
        if c.is_empty() {
            continue;
        }
        line_plot(&plots, stem, title, "deviatoric strain εs (%)", y, &c).map_err(String::from)?;
        let _ = writeln!(
            h,
            "<figure><img src=\"plots_sweep/{stem}.png\" alt=\"{stem}\"><figcaption>{} against εs (<a href=\"plots_sweep/{stem}.svg\">SVG</a>)</figcaption></figure>",
            esc(title)
        );
    }
    h.push_str("</div>\n");
    table(&mut h, points, outcomes, &runs);
    h.push_str("</body></html>\n");
    crate::core::output::write_atomic(&out.join("report.html"), h.as_bytes())
}
