//! `DIR/study.html`: the study table of [`super::study`] per model, and per
//! model a figure of σ1/σ3 against εs (every run's `history.csv`, the
//! pressures overlaid) with the study's (σ1/σ3)cs as horizontal lines,
//! drawn with [`crate::post::plot::line_plot`] into `DIR/plots_study/`
//! (PNG and SVG).
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::study::{Group, Pressure, QUANTITIES, Stat, Study, StudyRow, StudyRun};
use crate::post::analysis::load_history;
use crate::post::plot::{Curve, line_plot};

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

/// A file-name-safe form of a group's key.
fn file_key(g: &Group) -> String {
    g.key()
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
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

/// The σ1/σ3–εs figure of one model; None when no run has a usable history.
fn model_figure(dir: &Path, group: &Group, runs: &[&StudyRun]) -> Result<Option<String>, String> {
    let several_seeds = {
        let mut s: Vec<&str> = runs.iter().map(|r| r.seed.as_str()).collect();
        s.sort_unstable();
        s.dedup();
        s.len() > 1
    };
    let mut sorted: Vec<&&StudyRun> = runs.iter().collect();
    sorted.sort_by(|a, b| {
        let key = |r: &StudyRun| r.sigma3.unwrap_or(f64::INFINITY);
        key(a).total_cmp(&key(b)).then(a.seed.cmp(&b.seed))
    });
    let mut curves = Vec::new();
    let mut x_max: f64 = 0.0;
    for r in sorted {
        let path = r.dir.join("history.csv");
        if !path.is_file() {
            continue;
        }
        let h = load_history(&path).map_err(|e| e.to_string())?;
        let Some((x, y)) = h.stress_ratio().and_then(|y| h.xy("deviatoric_strain", &y)) else {
            continue;
        };
        let x: Vec<f64> = x.iter().map(|v| v * 100.0).collect();
        x_max = x.iter().copied().fold(x_max, f64::max);
        let mut label = r
            .sigma3
            .map_or_else(|| r.name.clone(), |p| format!("σ3 = {} kPa", p / 1000.0));
        if several_seeds {
            let _ = write!(label, ", seed {}", r.seed);
        }
        curves.push(Curve::line(label, x, y));
    }
    if curves.is_empty() {
        return Ok(None);
    }
    if let Some(reference) = group.reference() {
        for (who, v) in [
            ("experiment", reference.experiment[0]),
            ("study PFC", reference.pfc[0]),
        ] {
            if let Some(v) = v {
                let mut c = Curve::line(
                    format!("{who} (σ1/σ3)cs = {v}"),
                    vec![0.0, x_max],
                    vec![v, v],
                );
                c.dashed = true;
                curves.push(c);
            }
        }
    }
    let name = format!("stress_ratio_{}", file_key(group));
    line_plot(
        &dir.join("plots_study"),
        &name,
        &format!("σ1/σ3 during shear: {}", group.label()),
        "deviatoric strain εs (%)",
        "stress ratio σ1/σ3 (–)",
        &curves,
    )
    .map_err(String::from)?;
    Ok(Some(name))
}

/// Write `DIR/study.html` (and its figures); a figure that cannot be drawn
/// becomes a note.
pub fn write_html(s: &mut Study) -> Result<PathBuf, String> {
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>grainbox study: {t}</title>\n<style>body{{font-family:sans-serif;max-width:1200px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 10px;text-align:left}}th{{background:#f3f3f3}}img{{max-width:100%;border:1px solid #ddd}}figure{{margin:2em 0}}</style></head><body>\n<h1>Study table: {t}</h1>\n",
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
        match model_figure(&s.dir, g, &runs) {
            Ok(Some(stem)) => {
                let _ = writeln!(
                    h,
                    "<figure><img src=\"plots_study/{s}.png\" alt=\"{s}\"><figcaption>σ1/σ3 against εs, {c}; dashed: the study's (σ1/σ3)cs (<a href=\"plots_study/{s}.svg\">SVG</a>)</figcaption></figure>",
                    s = esc(&stem),
                    c = esc(&g.label())
                );
            }
            Ok(None) => notes.push(format!("{}: no history.csv with σ1/σ3 and εs", g.key())),
            Err(e) => notes.push(format!("{}: figure not drawn: {e}", g.key())),
        }
    }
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
