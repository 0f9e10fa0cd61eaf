//! `DIR/study.html`: the study table of [`super::study`] per model, and per
//! model a figure of σ1/σ3 against εs (every run's `history.csv`, the
//! pressures overlaid) with the study's (σ1/σ3)cs as horizontal lines,
//! drawn with [`crate::post::plot::line_plot`] into `DIR/plots_study/`
//! (PNG and SVG).
use std::fmt::Write as _;
use std::path::PathBuf;

use super::study::{Group, Pressure, QUANTITIES, Stat, Study, StudyRow, StudyRun};
use super::study_figures::{Plotted, model_figure, pressure_figure};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number for the page: 3 significant-ish decimals, "—" for none.
fn num(v: Option<f64>) -> String {
    match v {
        Some(x) if x.abs() >= 100.0 => format!("{x:.1}"),
        Some(x) if x.abs() >= 10.0 => format!("{x:.2}"),
        Some(x) => format!("{x:.3}"),
        None => "—".into(),
    }
}

/// A reference number as the study gives it, "—" for none.
fn given(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |x| format!("{x}"))
}

fn stat(s: &Stat) -> String {
    match (s.mean, s.sd) {
        (Some(_), Some(sd)) => format!("{} ± {}", num(s.mean), num(Some(sd))),
        _ => num(s.mean),
    }
}

fn pct(v: Option<f64>) -> String {
    v.map_or_else(|| "—".into(), |x| format!("{x:+.1} %"))
}

/// The table of one model: a row per quantity; experiment, PFC, grainbox
/// per pressure and over the pressures, and the difference to the experiment.
fn model_table(h: &mut String, rows: &[&StudyRow]) {
    let Some(mean) = rows.iter().find(|r| r.pressure == Pressure::Mean) else {
        return;
    };
    h.push_str("<table><tr><th>quantity</th><th>experiment</th><th>PFC (study)</th>");
    for r in rows {
        let head = match r.pressure {
            Pressure::Mean => "grainbox, mean over σ3".to_string(),
            p => format!("grainbox, σ3 = {} kPa", p.text()),
        };
        let _ = write!(
            h,
            "<th>{}<br><small>n = {}</small></th>",
            esc(&head),
            r.seeds
        );
    }
    h.push_str("<th>grainbox vs experiment</th></tr>\n");
    for (q, quantity) in QUANTITIES.iter().enumerate() {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td>",
            esc(quantity.label),
            given(mean.experiment[q]),
            given(mean.pfc[q])
        );
        for r in rows {
            let _ = write!(h, "<td>{}</td>", stat(&r.grainbox[q]));
        }
        let _ = writeln!(h, "<td>{}</td></tr>", pct(mean.vs_experiment_pct(q)));
    }
    h.push_str("</table>\n");
}

/// A figure with its caption and SVG link.
fn figure(h: &mut String, stem: &str, caption: &str) {
    let _ = writeln!(
        h,
        "<figure><img src=\"plots_study/{s}.png\" alt=\"{s}\"><figcaption>{c} (<a href=\"plots_study/{s}.svg\">SVG</a>)</figcaption></figure>",
        s = esc(stem),
        c = esc(caption)
    );
}

/// A model's figures: σ1/σ3, εv and r_m against εs.
fn model_figures(
    h: &mut String,
    s: &Study,
    g: &Group,
    runs: &[&StudyRun],
    notes: &mut Vec<String>,
) {
    h.push_str("<div class=\"figs\">\n");
    for what in [Plotted::StressRatio, Plotted::Volumetric, Plotted::Rotation] {
        let extra = match what {
            Plotted::StressRatio => "; dashed: the study's (σ1/σ3)cs over εs = 15–20 %",
            Plotted::Rotation => "; markers: the study's r_m at εs = 20 %",
            Plotted::Volumetric => "",
        };
        match model_figure(&s.dir, g, runs, what) {
            Ok(Some(stem)) => figure(
                h,
                &stem,
                &format!("{} against εs, {}{extra}", what.what(), g.label()),
            ),
            Ok(None) => notes.push(format!("{}: no history.csv with {}", g.key(), what.what())),
            Err(e) => notes.push(format!("{}: figure not drawn: {e}", g.key())),
        }
    }
    h.push_str("</div>\n");
}

/// Links to each run's own band map and rotation histograms, a row per run.
fn run_gallery(h: &mut String, runs: &[&StudyRun]) {
    const PLOTS: [(&str, &str); 4] = [
        ("band_map", "band map"),
        ("rotation_hist", "rotation histogram"),
        ("rotation_hist_size", "rotation histogram by size class"),
        ("rm_history", "r_m inside / outside the band"),
    ];
    let mut sorted: Vec<&&StudyRun> = runs.iter().collect();
    sorted.sort_by(|a, b| {
        let key = |r: &StudyRun| r.sigma3.unwrap_or(f64::INFINITY);
        key(a).total_cmp(&key(b)).then(a.seed.cmp(&b.seed))
    });
    h.push_str("<table class=\"gallery\"><tr><th>run</th>");
    for (_, label) in PLOTS {
        let _ = write!(h, "<th>{label}</th>");
    }
    h.push_str("</tr>\n");
    for r in sorted {
        let _ = write!(
            h,
            "<tr><td><a href=\"runs/{n}/report.html\">{n}</a></td>",
            n = esc(&r.name)
        );
        for (stem, label) in PLOTS {
            if r.dir.join("plots").join(format!("{stem}.png")).is_file() {
                let _ = write!(
                    h,
                    "<td><a href=\"runs/{n}/plots/{stem}.png\"><img class=\"thumb\" src=\"runs/{n}/plots/{stem}.png\" alt=\"{label}\"></a></td>",
                    n = esc(&r.name)
                );
            } else {
                h.push_str("<td>—</td>");
            }
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
}

/// The figures per pressure with the models overlaid.
fn pressure_figures(h: &mut String, s: &Study, notes: &mut Vec<String>) {
    let mut pressures: Vec<f64> = s.runs.iter().filter_map(|r| r.sigma3).collect();
    pressures.sort_by(f64::total_cmp);
    pressures.dedup();
    if pressures.is_empty() {
        return;
    }
    h.push_str("<h2>The models side by side, per pressure</h2>\n<div class=\"figs\">\n");
    for p in pressures {
        for what in [Plotted::StressRatio, Plotted::Volumetric] {
            match pressure_figure(&s.dir, p, &s.runs, what) {
                Ok(Some(stem)) => figure(
                    h,
                    &stem,
                    &format!(
                        "{} against εs at σ3 = {} kPa, every model (first seed)",
                        what.what(),
                        p / 1000.0
                    ),
                ),
                Ok(None) => {}
                Err(e) => notes.push(format!("σ3 = {} kPa: figure not drawn: {e}", p / 1000.0)),
            }
        }
    }
    h.push_str("</div>\n");
}

/// Write `DIR/study.html` (and its figures); a figure that cannot be drawn
/// becomes a note.
pub fn write_html(s: &mut Study) -> Result<PathBuf, String> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>grainbox study: {t}</title>\n<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 10px;text-align:left}}th{{background:#f3f3f3}}img{{max-width:100%;border:1px solid #ddd}}figure{{margin:1em 0}}.figs{{display:grid;grid-template-columns:repeat(auto-fill,minmax(380px,1fr));gap:1em}}img.thumb{{max-width:220px}}</style></head><body>\n<h1>Study table: {t}</h1>\n",
        t = esc(&s.dir.display().to_string())
    );
    h.push_str(
        "<p>The seed study's numbers (experiment and PFC; \"—\" where the study reports none) beside \
         grainbox's: mean ± sample standard deviation over the seeds, n runs per pressure; the mean \
         over σ3 averages the per-pressure means (its ± is over the seeds that ran at every pressure). \
         The study reports (σ1/σ3)cs as the mean of its three pressures and r_m at εs ≈ 20 %; \
         the difference to the experiment is (grainbox − experiment) / experiment of the mean. \
         The same numbers are in <a href=\"study.csv\">study.csv</a>.</p>\n",
    );
    let mut groups: Vec<Group> = s.rows.iter().map(|r| r.group.clone()).collect();
    groups.dedup();
    let mut notes = Vec::new();
    for g in &groups {
        let rows: Vec<&StudyRow> = s.rows.iter().filter(|r| &r.group == g).collect();
        let runs: Vec<&StudyRun> = s.runs.iter().filter(|r| &r.group == g).collect();
        let _ = writeln!(h, "<h2>{}</h2>", esc(&g.label()));
        if let Some(r) = g.reference() {
            let _ = writeln!(
                h,
                "<p>Experiment: the {} of the study.</p>",
                r.experiment_name
            );
        }
        model_table(&mut h, &rows);
        model_figures(&mut h, s, g, &runs, &mut notes);
        let _ = writeln!(
            h,
            "<details><summary>Each run's band map and rotation histograms ({} runs)</summary>",
            runs.len()
        );
        run_gallery(&mut h, &runs);
        h.push_str("</details>\n");
    }
    pressure_figures(&mut h, s, &mut notes);
    s.notes.extend(notes);
    if !s.notes.is_empty() {
        h.push_str("<h2>Notes</h2>\n<ul>\n");
        for n in &s.notes {
            let _ = writeln!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul>\n");
    }
    h.push_str("</body></html>\n");
    let out = s.dir.join("study.html");
    crate::core::output::write_atomic(&out, h.as_bytes())?;
    Ok(out)
}
