//! `OUT/diagnosis.json` and `OUT/report.html`: the convergence check when a numerical
//! candidate ranks first, mismatches, ranked causes (with their kind) and the skipped ones,
//! the chosen extension and its gain, the held-out predictions, with measured, model and
//! extended curves overlaid.
use std::fmt::Write as _;
use std::path::Path;

use super::dataset::{Curves, load_curves};
use super::numerics::ConvergenceCheck;
use super::observables::label;
use super::{DiagnoseError, Diagnosis, Gain, ObservableGain, Prediction};
use crate::post::ReportError;
use crate::post::analysis::io::write_atomic;
use crate::post::plot::{self, Curve};

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn num(x: f64) -> String {
    if !x.is_finite() {
        "–".into()
    } else if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e5) {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

fn curves_of(dir: &str) -> Option<Curves> {
    load_curves(&Path::new(dir).join("history.csv")).ok()
}

/// Write `diagnosis.json` and `report.html` (with plots in `out/plots/`).
pub fn write(out: &Path, d: &Diagnosis) -> Result<(), DiagnoseError> {
    let json = serde_json::to_string_pretty(d).map_err(|e| DiagnoseError::Json(e.to_string()))?;
    write_atomic(&out.join("diagnosis.json"), json.as_bytes())?;
    let figs = curve_plots(&out.join("plots"), d)?;
    let mut h = String::new();
    html_head(&mut h, d);
    if let Some(c) = &d.convergence {
        html_convergence(&mut h, c);
    }
    html_mismatches(&mut h, d);
    html_causes(&mut h, d);
    match (&d.chosen, &d.gain) {
        (Some(c), Some(g)) => html_gain(&mut h, c, g, d.convergence.is_some()),
        _ => h.push_str("<h2>No extension chosen</h2>\n"),
    }
    if !d.predictions.is_empty() {
        html_predictions(&mut h, &d.predictions);
    }
    html_notes_and_figures(&mut h, d, &figs);
    write_atomic(&out.join("report.html"), h.as_bytes())?;
    Ok(())
}

/// Per test, σ1/σ3 and εv against εs: measured, model and extended, up to the
/// compared strain; returns the figures (file stem, caption).
fn curve_plots(plots_dir: &Path, d: &Diagnosis) -> Result<Vec<(String, String)>, ReportError> {
    let mut figs: Vec<(String, String)> = Vec::new();
    for (i, t) in d.data.tests.iter().enumerate() {
        let end = d.tests[i].spec.end();
        let cut = |c: &Curves, y: &Option<Vec<f64>>| -> Option<(Vec<f64>, Vec<f64>)> {
            let y = y.as_ref()?;
            let (x, y): (Vec<f64>, Vec<f64>) = c
                .deviatoric_strain
                .iter()
                .zip(y)
                .filter(|(x, _)| **x <= end + 1e-9)
                .map(|(a, b)| (*a, *b))
                .unzip();
            (!x.is_empty()).then_some((x, y))
        };
        let mut sr = Vec::new();
        let mut ev = Vec::new();
        if let Some(c) = &t.curves {
            if let Some((x, y)) = cut(c, &c.stress_ratio) {
                sr.push(Curve::measured("measured", x, y));
            }
            if let Some((x, y)) = cut(c, &c.volumetric_strain) {
                ev.push(Curve::measured("measured", x, y));
            }
        }
        let runs = [
            ("model", d.baseline_runs.get(i), false),
            (
                d.chosen.as_deref().unwrap_or("extended"),
                d.extended_runs.get(i),
                true,
            ),
        ];
        for (name, dir, dashed) in runs {
            if let Some(c) = dir.and_then(|p| curves_of(p)) {
                if let Some((x, y)) = cut(&c, &c.stress_ratio) {
                    let mut k = Curve::line(name, x, y);
                    k.dashed = dashed;
                    sr.push(k);
                }
                if let Some((x, y)) = cut(&c, &c.volumetric_strain) {
                    let mut k = Curve::line(name, x, y);
                    k.dashed = dashed;
                    ev.push(k);
                }
            }
        }
        let stem = format!("test{i}");
        if !sr.is_empty() {
            plot::stress_ratio_plot(plots_dir, &format!("{stem}_stress_ratio"), &sr)?;
            figs.push((
                format!("{stem}_stress_ratio"),
                format!(
                    "Test {}: σ1/σ3 versus εs, measured (markers), model and extended.",
                    t.name
                ),
            ));
        }
        if !ev.is_empty() {
            plot::volumetric_plot(plots_dir, &format!("{stem}_volumetric"), &ev)?;
            figs.push((
                format!("{stem}_volumetric"),
                format!(
                    "Test {}: εn versus εs, measured, model and extended.",
                    t.name
                ),
            ));
        }
    }
    Ok(figs)
}

/// The head of the page.
fn html_head(h: &mut String, d: &Diagnosis) {
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>grainbox diagnosis: {m} vs {ds}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #ccc;padding:3px 10px;text-align:left}}th{{background:#f3f3f3}}img{{max-width:100%;border:1px solid #ddd}}.bad{{color:#b00}}</style></head><body>\n<h1>Diagnosis: model <code>{m}</code> against <code>{ds}</code></h1>\n<p>Data source: {src}. {runs} simulations in {secs:.1} s.</p>\n",
        m = esc(&d.model),
        ds = esc(&d.dataset),
        src = esc(&d.dataset_source),
        runs = d.runs,
        secs = d.wall_seconds
    );
}

/// The summary sentences and the table of mismatches.
fn html_mismatches(h: &mut String, d: &Diagnosis) {
    h.push_str("<h2>What the model gets wrong</h2>\n<ul>\n");
    for s in &d.summary {
        let _ = writeln!(h, "<li>{}</li>", esc(s));
    }
    h.push_str("</ul>\n");
    let _ = writeln!(
        h,
        "<p>Total misfit χ² = Σ z² = {} on the calibration test(s); z = (model − data)/uncertainty (curves: rms over the εs grid).</p>",
        num(d.misfit_before)
    );
    h.push_str("<table><tr><th>observable</th><th>test</th><th>data</th><th>model</th><th>uncertainty</th><th>z</th></tr>\n");
    for m in &d.mismatches {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td class=\"{}\">{:+.2}</td></tr>",
            esc(label(&m.observable)),
            esc(&m.test),
            num(m.data),
            num(m.model),
            num(m.uncertainty),
            if m.z.abs() >= 2.0 { "bad" } else { "" },
            m.z
        );
    }
    h.push_str("</table>\n");
}

/// The table of candidate causes, their failed runs and the ambiguities.
fn html_causes(h: &mut String, d: &Diagnosis) {
    h.push_str("<h2>Candidate causes</h2>\n<table><tr><th>rank</th><th>extension</th><th>kind</th><th>calibrated parameters</th><th>runs</th><th>χ² after</th><th>explained</th><th>score</th></tr>\n");
    for c in &d.causes {
        let params = params_text(&c.params);
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            if c.rank > 0 {
                c.rank.to_string()
            } else {
                "–".into()
            },
            esc(&c.name),
            c.kind.label(),
            esc(&match &c.error {
                Some(e) => format!("not evaluated: {e}"),
                None => params.clone(),
            }),
            c.runs,
            num(c.misfit_after),
            if c.explained_fraction.is_finite() {
                format!("{:.0} %", 100.0 * c.explained_fraction)
            } else {
                "–".into()
            },
            num(c.score)
        );
    }
    h.push_str("</table>\n");
    if !d.skipped.is_empty() {
        h.push_str("<p>Skipped (they do not apply to this model; not run):</p>\n<ul>");
        for s in &d.skipped {
            let _ = write!(
                h,
                "<li>{} ({}): {}</li>",
                esc(&s.name),
                s.kind.label(),
                esc(&s.reason)
            );
        }
        h.push_str("</ul>\n");
    }
    for c in d.causes.iter().filter(|c| !c.failed_runs.is_empty()) {
        let _ = writeln!(
            h,
            "<p>{}: failed calibration runs (counted as infinite misfit): {}</p>",
            esc(&c.name),
            esc(&c.failed_runs.join("; "))
        );
    }
    for a in &d.ambiguities {
        let _ = writeln!(h, "<p><strong>Ambiguous:</strong> {}</p>", esc(&a.sentence));
        if !a.would_separate.is_empty() {
            h.push_str("<ul>");
            for s in &a.would_separate {
                let _ = write!(h, "<li>{}</li>", esc(s));
            }
            h.push_str("</ul>\n");
        }
    }
}

/// The chosen extension `c`: its parameters, the misfit before and after per set of
/// tests, and per observable; `after_check`: recommended as the best non-numerical cause,
/// after the convergence check.
fn html_gain(h: &mut String, c: &str, g: &Gain, after_check: bool) {
    let params = params_text(&g.params);
    let _ = writeln!(
        h,
        "<h2>{}: {} ({})</h2>",
        if after_check {
            "Chosen extension (the best non-numerical cause; read it once the numerics are fixed)"
        } else {
            "Chosen extension"
        },
        esc(c),
        esc(&params)
    );
    h.push_str(
        "<table><tr><th>tests</th><th>χ² before</th><th>χ² after</th><th>reduction</th></tr>\n",
    );
    let parts = [
        ("calibration", Some(&g.calibration)),
        ("held out", g.held_out.as_ref()),
        ("all", Some(&g.all)),
    ];
    for (name, p) in parts {
        if let Some(p) = p {
            let _ = writeln!(
                h,
                "<tr><td>{name}: {}</td><td>{}</td><td>{}</td><td>{:.0} %</td></tr>",
                esc(&p.tests.join(", ")),
                num(p.before),
                num(p.after),
                100.0 * p.reduction
            );
        }
    }
    h.push_str("</table>\n");
    observable_table(h, &g.all.per_observable, ["model", "extended"]);
}

/// Per observable: data, the model before and after, and their z scores.
fn observable_table(h: &mut String, rows: &[ObservableGain], heads: [&str; 2]) {
    let _ = writeln!(
        h,
        "<table><tr><th>observable</th><th>test</th><th>data</th><th>{}</th><th>{}</th><th>z before</th><th>z after</th></tr>",
        heads[0], heads[1]
    );
    for o in rows {
        let _ = writeln!(
            h,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:+.2}</td><td>{:+.2}</td></tr>",
            esc(label(&o.observable)),
            esc(&o.test),
            num(o.data),
            num(o.model),
            num(o.extended),
            o.z_before,
            o.z_after
        );
    }
    h.push_str("</table>\n");
}

/// Calibrated parameters as `name = value, …`.
fn params_text(params: &std::collections::BTreeMap<String, f64>) -> String {
    params
        .iter()
        .map(|(k, v)| format!("{k} = {}", num(*v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// The convergence check, leading the report when a numerical candidate ranks first.
fn html_convergence(h: &mut String, c: &ConvergenceCheck) {
    let params = params_text(&c.params);
    let _ = writeln!(
        h,
        "<h2>Convergence check</h2>\n<p class=\"bad\"><strong>{}.</strong></p>\n<p>The candidate ranked first is numerical: <code>{}</code> ({}) explains {:.0} % of the misfit. A numerical setting that changes the answer says the model's response depends on its numerics, not what the material lacks, so it is not recommended. The model as it is, with one numerical setting changed (χ² on the calibration test(s), model as is: {}):</p>",
        esc(&c.verdict),
        esc(&c.numerical_candidate),
        esc(&params),
        100.0 * c.explained_fraction,
        num(c.misfit_before)
    );
    h.push_str("<table><tr><th>change</th><th>χ² vs data</th><th>misfit change</th><th>response moved (χ² vs the model as is)</th></tr>\n");
    for r in &c.runs {
        match &r.error {
            None => {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td>{}</td><td>{:+.1}</td><td>{}</td></tr>",
                    esc(&r.change),
                    num(r.misfit),
                    r.misfit_change,
                    num(r.response_change)
                );
            }
            Some(e) => {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td colspan=\"3\">failed: {}</td></tr>",
                    esc(&r.change),
                    esc(e)
                );
            }
        }
    }
    h.push_str("</table>\n<p>The extension recommended below, if any, is the best non-numerical candidate (the numerical ones stay listed in the ranking).</p>\n");
}

/// One table per predicted dataset: data, model before and model after per observable.
fn html_predictions(h: &mut String, preds: &[Prediction]) {
    h.push_str("<h2>Held-out prediction</h2>\n<p>The chosen extension with its calibrated parameters, unchanged, applied to other models and scored against their own data.</p>\n");
    for p in preds {
        let params = params_text(&p.params);
        let _ = writeln!(
            h,
            "<h3>Model <code>{}</code> against <code>{}</code>, with {} ({})</h3>",
            esc(&p.model_name),
            esc(&p.dataset_name),
            esc(&p.extension),
            esc(&params)
        );
        let Some(g) = &p.gain else {
            let _ = writeln!(
                h,
                "<p>No prediction: {}</p>",
                esc(p.error.as_deref().unwrap_or("no run"))
            );
            continue;
        };
        let _ = writeln!(
            h,
            "<p>χ² {} (model as is) → {} (with the extension): {:.0} % {}.</p>",
            num(g.before),
            num(g.after),
            100.0 * g.reduction.abs(),
            if g.reduction >= 0.0 {
                "lower"
            } else {
                "higher"
            }
        );
        observable_table(h, &g.per_observable, ["model before", "model after"]);
        for n in &p.notes {
            let _ = writeln!(h, "<p>{}</p>", esc(n));
        }
    }
}

/// The notes and the figures.
fn html_notes_and_figures(h: &mut String, d: &Diagnosis, figs: &[(String, String)]) {
    if !d.notes.is_empty() {
        h.push_str("<h2>Notes</h2>\n<ul>");
        for n in &d.notes {
            let _ = write!(h, "<li>{}</li>", esc(n));
        }
        h.push_str("</ul>\n");
    }
    if !figs.is_empty() {
        h.push_str("<h2>Curves</h2>\n");
    }
    for (stem, cap) in figs {
        let _ = writeln!(
            h,
            "<figure><img src=\"plots/{s}.png\" alt=\"{s}\"><figcaption>{c} (<a href=\"plots/{s}.svg\">SVG</a>)</figcaption></figure>",
            s = esc(stem),
            c = esc(cap)
        );
    }
    h.push_str("</body></html>\n");
}
