//! `report.html` of a run directory, laid out for a reader of the seed
//! study: what ran (scene, model, σ3, size, cost), the headline numbers
//! beside the study's experiment and PFC values when the run is one of the
//! study's models ([`crate::post::reference`]), the figures with captions,
//! and at the end the phase log, the band and fabric details and the raw
//! `summary.json` fields (collapsed).
//!
//! Reads only what [`super::write_report_with`] gathered: `summary.json`,
//! the parsed `scene.ron`, the history, the particle-scale analysis and the
//! drawn figures; writes nothing.
use super::{AnalysisJson, Figures, RunAnalysis};
use crate::post::analysis::History;
use crate::post::reference::{
    Basis, Model, QUANTITIES, Reference, STUDY_PRESSURES, difference_pct, study_pressure,
};
use crate::scene::{ParticleSource, Scene, ShapeSpec};
use serde_json::Value;
use std::fmt::Write as _;

/// What the page is made of.
pub(super) struct Inputs<'a> {
    /// The directory's name.
    pub me: &'a str,
    pub summary: Option<&'a Value>,
    pub scene: Option<&'a Scene>,
    /// Why `scene.ron` could not be read, when it exists.
    pub scene_error: Option<String>,
    pub history: Option<&'a History>,
    pub run: Option<&'a RunAnalysis>,
    pub json: &'a AnalysisJson<'a>,
    pub fig: &'a Figures,
}

impl Inputs<'_> {
    /// A finite number of `summary.json`.
    fn num(&self, key: &str) -> Option<f64> {
        self.summary?.get(key)?.as_f64().filter(|x| x.is_finite())
    }

    /// The scene's name: `summary.json`, else `scene.ron`, else the directory.
    fn scene_name(&self) -> String {
        self.summary
            .and_then(|s| s.get("scene"))
            .and_then(Value::as_str)
            .map(str::to_string)
            .or_else(|| self.scene.map(|s| s.name.clone()))
            .unwrap_or_else(|| self.me.to_string())
    }

    /// σ3 (Pa) of a biaxial scene.
    fn sigma3(&self) -> Option<f64> {
        match &self.scene?.protocol {
            crate::scene::Protocol::Biaxial(b) => Some(b.confining_stress),
            _ => None,
        }
    }
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1150px;margin:1.5em auto;padding:0 1em;color:#222;line-height:1.4}\
h1{margin-bottom:0.1em}.sub{color:#666;margin-top:0}\
table{border-collapse:collapse;margin:0.8em 0}td,th{border:1px solid #ccc;padding:3px 10px;text-align:left;vertical-align:top}\
th{background:#f3f3f3}td.n{text-align:right;font-variant-numeric:tabular-nums;white-space:nowrap}\
table.facts th{width:9em}tr.sep td{border-top:2px solid #999}\
.note{color:#444;font-size:0.92em;max-width:60em}.mean{color:#8a4b00}\
.figs{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:1.2em}\
figure{margin:0}img{width:100%;border:1px solid #ddd}figcaption{font-size:0.9em;color:#333}\
details{margin:1em 0}summary{cursor:pointer;font-weight:bold}";

pub(super) fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A number with `d` decimals, or "—".
fn fixed(v: Option<f64>, d: usize) -> String {
    v.filter(|x| x.is_finite()).map_or_else(
        || "—".to_string(),
        |x| {
            let s = format!("{x:.d$}");
            // No "-0.00": a rounded zero has no sign.
            match s.strip_prefix('-') {
                Some(t) if t.bytes().all(|b| b == b'0' || b == b'.') => t.to_string(),
                _ => s,
            }
        },
    )
}

/// A signed difference in %, or "—".
fn signed_pct(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:+.1} %"))
}

/// A number in a short general form (parameters, raw fields).
fn general(x: f64) -> String {
    let trim = |s: &str| {
        let s = s.trim_end_matches('0');
        s.strip_suffix('.').unwrap_or(s).to_string()
    };
    if x != 0.0 && (x.abs() < 1e-3 || x.abs() >= 1e6) {
        let s = format!("{x:.4e}");
        match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim(m)),
            None => s,
        }
    } else {
        trim(&format!("{x:.4}"))
    }
}

/// A `summary.json` value as the file holds it (strings unquoted, null as "–").
fn raw_json(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "–".into(),
        other => other.to_string(),
    }
}

/// A duration in seconds as "12.3 s" or "4 min 05 s" or "2 h 03 min".
fn duration(s: f64) -> String {
    if s < 120.0 {
        format!("{s:.1} s")
    } else if s < 7200.0 {
        format!("{} min {:02} s", (s / 60.0) as u64, (s % 60.0) as u64)
    } else {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    }
}

/// The whole page.
pub(super) fn render(i: &Inputs) -> String {
    let name = i.scene_name();
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>grainbox report: {t}</title>\n<style>{STYLE}</style></head><body>\n<h1>Run report: {t}</h1>\n<p class=\"sub\">run directory <code>{d}</code></p>\n",
        t = esc(&name),
        d = esc(i.me)
    );
    let model = Model::of_scene(&name);
    facts(&mut h, i, &name, model);
    headline(&mut h, i, model);
    for n in &i.fig.notes {
        let _ = writeln!(h, "<p class=\"note\"><em>{}</em></p>", esc(n));
    }
    figures(&mut h, i.fig);
    phase_log(&mut h, i);
    band_and_fabric(&mut h, i);
    raw_summary(&mut h, i.summary);
    raw_analysis(&mut h, i.run);
    h.push_str("</body></html>\n");
    h
}

/// One row of the facts table (`value` is HTML).
fn fact(h: &mut String, key: &str, value: &str) {
    let _ = writeln!(h, "<tr><th>{key}</th><td>{value}</td></tr>");
}

/// Scene, model, law, shape, σ3, particles, steps and CPU time.
fn facts(h: &mut String, i: &Inputs, name: &str, model: Option<Model>) {
    h.push_str("<table class=\"facts\">\n");
    let mut scene = esc(name);
    if let Some(d) = i
        .scene
        .map(|s| s.description.trim())
        .filter(|d| !d.is_empty())
    {
        let _ = write!(scene, " — {}", esc(d));
    }
    fact(h, "Scene", &scene);
    let m = match model {
        Some(m) => format!("{} (the study's {} model)", m.label(), m.source()),
        None => "not one of the study's models".to_string(),
    };
    fact(h, "Model", &esc(&m));
    if let Some(s) = i.scene {
        fact(h, "Contact law", &laws(s));
        fact(h, "Shape", &esc(&shapes(&s.particles)));
    } else {
        let why = i
            .scene_error
            .as_deref()
            .unwrap_or("no scene.ron in the directory");
        fact(h, "Contact law, shape", &format!("— ({})", esc(why)));
    }
    fact(h, "σ3", &esc(&sigma3_text(i)));
    let particles = i.num("particles").map_or("—".into(), |n| format!("{n}"));
    fact(h, "Particles", &particles);
    let mut steps = i.num("steps").map_or("—".into(), |n| format!("{n}"));
    if let (Some(dt), Some(t)) = (i.num("dt"), i.num("simulated_seconds")) {
        let _ = write!(steps, " (dt = {dt:.3e} s, {t:.4} s simulated)");
    }
    fact(h, "Steps", &steps);
    let mut cpu = i.num("cpu_seconds").map_or("—".into(), duration);
    if let Some(w) = i.num("wall_seconds") {
        let _ = write!(cpu, " (wall clock {})", duration(w));
    }
    fact(h, "CPU time", &cpu);
    h.push_str("</table>\n");
}

/// σ3 in kPa, with the study's pressure it matches and the shear rate.
fn sigma3_text(i: &Inputs) -> String {
    let Some(p) = i.sigma3() else {
        return "— (not a biaxial scene, or no scene.ron)".into();
    };
    let mut s = format!("{} kPa", general(p / 1000.0));
    match study_pressure(p) {
        Some(q) if q != p => {
            let _ = write!(s, " (the study's {} kPa)", general(q / 1000.0));
        }
        Some(_) => s.push_str(" (one of the study's pressures)"),
        None => s.push_str(" (not one of the study's 19.6, 39.2, 58.8 kPa)"),
    }
    if let Some(crate::scene::Protocol::Biaxial(b)) = i.scene.map(|s| &s.protocol) {
        if let Some(n) = b.inertial_number {
            let _ = write!(s, "; inertial number I = {}", general(n));
        }
        let _ = write!(
            s,
            "; sheared to εs = {} %",
            general(100.0 * b.target_deviatoric_strain)
        );
    }
    s
}

/// The interactions: material pair, law and parameters (HTML).
fn laws(s: &Scene) -> String {
    let rows: Vec<String> = s
        .interactions
        .iter()
        .map(|it| {
            let params: Vec<String> = it
                .params
                .iter()
                .map(|(k, v)| format!("{k} = {}", general(*v)))
                .collect();
            format!(
                "{}–{}: <b>{}</b> ({})",
                esc(&it.materials.0),
                esc(&it.materials.1),
                esc(&it.law),
                esc(&params.join(", "))
            )
        })
        .collect();
    if rows.is_empty() {
        "—".into()
    } else {
        rows.join("<br>")
    }
}

/// The name and size of one shape ("disk R = 5 mm").
fn shape_text(s: &ShapeSpec) -> String {
    match s {
        ShapeSpec::Disk { radius } => format!("disk R = {} mm", general(radius * 1000.0)),
        ShapeSpec::Regular {
            sides,
            inscribed_radius,
            overlap,
        } => {
            let kind = match sides {
                3 => "triangle".to_string(),
                4 => "square".to_string(),
                6 => "hexagon".to_string(),
                n => format!("{n}-gon"),
            };
            format!(
                "{kind} inscribed r = {} mm ({overlap:?} overlap)",
                general(inscribed_radius * 1000.0)
            )
        }
        ShapeSpec::Vertices(v) => format!("polygon of {} vertices", v.len()),
    }
}

/// The particles' shapes as the scene gives them.
fn shapes(p: &ParticleSource) -> String {
    match p {
        ParticleSource::Generate(g) => {
            let sp: Vec<String> = g
                .species
                .iter()
                .map(|s| {
                    format!(
                        "{} ({} % by mass)",
                        shape_text(&s.shape),
                        general(100.0 * s.mass_fraction)
                    )
                })
                .collect();
            format!(
                "{}; generated at porosity {}",
                sp.join(", "),
                general(g.porosity)
            )
        }
        ParticleSource::Packing { file, .. } => format!("disks from the packing {file}"),
        ParticleSource::List(list) => {
            let mut kinds: Vec<String> = list.iter().map(|p| shape_text(&p.shape)).collect();
            kinds.sort();
            kinds.dedup();
            format!("{} listed particles: {}", list.len(), kinds.join(", "))
        }
    }
}

/// One quantity of the headline table.
struct Headline {
    label: String,
    unit: &'static str,
    value: Option<f64>,
    decimals: usize,
    /// Index in [`QUANTITIES`] of the study's value, if it reports one.
    reference: Option<usize>,
}

/// The headline quantities: summary.json, the r_m and band values from the
/// report's own analysis when it ran (they match the figures).
fn headline_rows(i: &Inputs) -> Vec<Headline> {
    let a = i.run.map(|r| &r.summary);
    let pick = |from_run: Option<Option<f64>>, key: &str| from_run.flatten().or_else(|| i.num(key));
    let at = a
        .and_then(|s| s.rm_deviatoric_strain)
        .or_else(|| i.num("rm_deviatoric_strain"))
        .map_or(String::new(), |e| format!(" at εs = {:.1} %", 100.0 * e));
    let row = |label: String, unit, value, decimals, reference| Headline {
        label,
        unit,
        value,
        decimals,
        reference,
    };
    vec![
        row(
            "(σ1/σ3) at critical state".into(),
            "−",
            i.num("critical_stress_ratio"),
            3,
            Some(0),
        ),
        row(
            "(σ1/σ3) at peak".into(),
            "−",
            i.num("peak_stress_ratio"),
            3,
            None,
        ),
        row(
            "final volumetric strain εv (compression +)".into(),
            "%",
            i.num("final_volumetric_strain").map(|x| 100.0 * x),
            2,
            None,
        ),
        row(
            "final porosity".into(),
            "−",
            i.num("final_porosity"),
            4,
            None,
        ),
        row(
            "coordination number 2C/N".into(),
            "−",
            i.num("final_coordination"),
            2,
            None,
        ),
        row(
            format!("r_m all particles{at}"),
            "°",
            pick(a.map(|s| s.rm_total_deg), "rm_total_deg"),
            1,
            Some(1),
        ),
        row(
            "r_m inside the shear band".into(),
            "°",
            pick(a.map(|s| s.rm_inside_band_deg), "rm_inside_band_deg"),
            1,
            Some(2),
        ),
        row(
            "r_m outside the shear band".into(),
            "°",
            pick(a.map(|s| s.rm_outside_band_deg), "rm_outside_band_deg"),
            1,
            Some(3),
        ),
        row(
            "r_m small / r_m big".into(),
            "−",
            pick(
                a.map(|s| s.rotation_ratio_small_big),
                "rotation_ratio_small_big",
            ),
            2,
            Some(4),
        ),
        row(
            "shear band fraction".into(),
            "%",
            pick(a.map(|s| s.band_fraction), "band_fraction").map(|x| 100.0 * x),
            1,
            None,
        ),
    ]
}

/// How the run matches the study: its model's numbers and the study's
/// pressure within 1 % of the run's σ3.
struct Match {
    model: Model,
    reference: &'static Reference,
    sigma3: Option<f64>,
    pressure: Option<f64>,
    /// A `quick_` scene (a small sample).
    quick: bool,
}

impl Match {
    /// Whether the study's value of quantity `q` applies to this run.
    fn applies(&self, q: usize) -> bool {
        match QUANTITIES[q].basis {
            Basis::MeanOverPressures => true,
            Basis::At(_) => self.pressure.is_some(),
        }
    }

    /// What the study's value of quantity `q` stands for (HTML).
    fn basis(&self, q: usize) -> String {
        match QUANTITIES[q].basis {
            Basis::MeanOverPressures => {
                "<span class=\"mean\"><b>mean over the three pressures</b></span>".into()
            }
            Basis::At(p) => match self.pressure {
                Some(mine) if mine != p => format!(
                    "σ3 = {} kPa (this run: {} kPa)",
                    general(p / 1000.0),
                    general(mine / 1000.0)
                ),
                Some(_) => format!("σ3 = {} kPa, as this run", general(p / 1000.0)),
                None => format!("σ3 = {} kPa only", general(p / 1000.0)),
            },
        }
    }
}

/// The headline table, with the study's values beside grainbox's when the run is one of its models.
fn headline(h: &mut String, i: &Inputs, model: Option<Model>) {
    h.push_str("<h2>Headline numbers</h2>\n");
    let m = model.map(|model| Match {
        model,
        reference: model.reference(),
        sigma3: i.sigma3(),
        pressure: i.sigma3().and_then(study_pressure),
        quick: i.scene_name().starts_with("quick_"),
    });
    match &m {
        Some(m) => match_note(h, m),
        None => h.push_str("<p class=\"note\">The scene is not one of the seed study's models (<code>biaxial_</code> or <code>quick_</code> + <code>disks_hertz</code>, <code>hexagons_hertz</code>, <code>disks_linear</code>, <code>disks_rolling</code>, <code>hexagons_linear</code>): no reference values.</p>\n"),
    }
    h.push_str("<table class=\"headline\"><tr><th>quantity</th><th>unit</th><th>grainbox</th>");
    if let Some(m) = &m {
        let _ = write!(
            h,
            "<th>experiment ({})</th><th>Δ vs experiment</th><th>study's PFC</th><th>Δ vs PFC</th><th>the study's value is</th>",
            esc(m.reference.experiment_name)
        );
    }
    h.push_str("</tr>\n");
    for r in headline_rows(i) {
        let _ = write!(
            h,
            "<tr><td>{}</td><td>{}</td><td class=\"n\"><b>{}</b></td>",
            esc(&r.label),
            r.unit,
            fixed(r.value, r.decimals)
        );
        if let Some(m) = &m {
            headline_reference(h, m, &r);
        }
        h.push_str("</tr>\n");
    }
    h.push_str("</table>\n");
    if let Some(d) = i
        .summary
        .and_then(|s| s.get("critical_stress_ratio_definition"))
        .and_then(Value::as_str)
    {
        let _ = writeln!(h, "<p class=\"note\">Critical state: {}.</p>", esc(d));
    }
}

/// The study's columns of one headline row.
fn headline_reference(h: &mut String, m: &Match, r: &Headline) {
    let Some(q) = r.reference.filter(|&q| m.applies(q)) else {
        let why = match r.reference {
            Some(q) => m.basis(q),
            None => "not reported".into(),
        };
        let _ = write!(
            h,
            "<td class=\"n\">—</td><td class=\"n\">—</td><td class=\"n\">—</td><td class=\"n\">—</td><td>{why}</td>"
        );
        return;
    };
    let (e, p) = (m.reference.experiment[q], m.reference.pfc[q]);
    let scale = |x: Option<f64>| fixed(x, r.decimals.min(2));
    let _ = write!(
        h,
        "<td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td>",
        scale(e),
        signed_pct(difference_pct(r.value, e)),
        scale(p),
        signed_pct(difference_pct(r.value, p)),
        m.basis(q)
    );
}

/// Which of the study's models and pressures the run is compared with.
fn match_note(h: &mut String, m: &Match) {
    let _ = write!(
        h,
        "<p class=\"note\">Compared with the seed study's model <b>{}</b> ({}) and the {} experiment. Δ = (grainbox − reference) / reference. ",
        esc(m.model.label()),
        m.model.source(),
        esc(m.reference.experiment_name)
    );
    h.push_str("<span class=\"mean\">The study gives (σ1/σ3) at critical state as the <b>mean over σ3 = 19.6, 39.2 and 58.8 kPa</b>: one run at one pressure is not the like-for-like comparison (<code>grainbox study</code> over a sweep of the three pressures is).</span> ");
    h.push_str("Its rotations r_m are measured at σ3 = 39.2 kPa at the end of shear (εs ≈ 20 %).");
    match (m.sigma3, m.pressure) {
        (Some(s), None) => {
            let list: Vec<String> = STUDY_PRESSURES
                .iter()
                .map(|p| general(p / 1000.0))
                .collect();
            let _ = write!(
                h,
                " This run's σ3 = {} kPa is not within 1 % of the study's {} kPa: only the values given as a mean over pressures are shown.",
                general(s / 1000.0),
                list.join(", ")
            );
        }
        (None, _) => h.push_str(" This run's σ3 is not known (no biaxial scene.ron): only the values given as a mean over pressures are shown."),
        _ => {}
    }
    if m.quick {
        h.push_str(" A <code>quick_</code> scene is a small sample (the study's have about 2700 disks or 2400 hexagons): its numbers scatter more from run to run.");
    }
    h.push_str("</p>\n");
}

/// The figures with their captions, numbered.
fn figures(h: &mut String, fig: &Figures) {
    h.push_str("<h2>Figures</h2>\n");
    if fig.list.is_empty() {
        h.push_str("<p>No plot: the directory has no history.csv, tracks.csv or contacts.csv with usable columns.</p>\n");
        return;
    }
    h.push_str("<div class=\"figs\">\n");
    for (k, (stem, caption)) in fig.list.iter().enumerate() {
        let _ = writeln!(
            h,
            "<figure><a href=\"plots/{s}.png\"><img src=\"plots/{s}.png\" alt=\"{s}\"></a><figcaption><b>Figure {n}.</b> {c} (<a href=\"plots/{s}.svg\">SVG</a>)</figcaption></figure>",
            s = esc(stem),
            n = k + 1,
            c = esc(caption)
        );
    }
    h.push_str("</div>\n");
}

/// The history row nearest `step` (by the `step` column).
fn history_row(hist: &History, step: f64) -> Option<usize> {
    let steps = hist.col("step")?;
    (0..steps.len())
        .filter(|&r| steps[r].is_finite())
        .min_by(|&a, &b| (steps[a] - step).abs().total_cmp(&(steps[b] - step).abs()))
}

/// The phase log of `summary.json` as a table: each phase, its steps, the
/// state at its end (from the nearest history row) and what ended it.
fn phase_log(h: &mut String, i: &Inputs) {
    let Some(log) = i
        .summary
        .and_then(|s| s.get("phase_log"))
        .and_then(Value::as_array)
        .filter(|l| !l.is_empty())
    else {
        return;
    };
    h.push_str("<h2>Phase log</h2>\n<table><tr><th>phase</th><th>steps</th><th>ends at step</th><th>time (s)</th><th>εs (%)</th><th>εv (%)</th><th>σ1/σ3</th><th>next</th><th>why it ended</th></tr>\n");
    let mut start = 0.0;
    for e in log {
        let step = e.get("step").and_then(Value::as_f64);
        let event = e.get("event").map_or_else(String::new, |v| match v {
            Value::String(s) => s.clone(),
            other => other.to_string(),
        });
        let (phase, next, why) = split_event(&event);
        let row = step
            .zip(i.history)
            .and_then(|(s, hs)| Some((history_row(hs, s)?, hs)));
        let col = |name: &str, scale: f64, d: usize| {
            fixed(
                row.and_then(|(r, hs)| hs.col(name).map(|c| scale * c[r])),
                d,
            )
        };
        let ratio = row.and_then(|(r, hs)| hs.stress_ratio().map(|c| c[r]));
        let _ = writeln!(
            h,
            "<tr><td><b>{}</b></td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td>{}</td><td>{}</td></tr>",
            esc(phase),
            step.map_or("—".into(), |s| format!("{}", s - start)),
            step.map_or("—".into(), |s| format!("{s}")),
            col("time", 1.0, 4),
            col("deviatoric_strain", 100.0, 2),
            col("volumetric_strain", 100.0, 2),
            fixed(ratio, 3),
            esc(next),
            esc(why)
        );
        start = step.unwrap_or(start);
    }
    h.push_str("</table>\n<p class=\"note\">Time, εs, εv and σ1/σ3 are those of the history.csv row nearest the step.</p>\n");
}

/// "settle → isotropic: why" as ("settle", "isotropic", "why"); an event of
/// another form is all "why".
fn split_event(event: &str) -> (&str, &str, &str) {
    let Some((from, rest)) = event.split_once(" → ") else {
        return ("", "", event);
    };
    match rest.split_once(": ") {
        Some((to, why)) => (from, to, why),
        None => (from, rest, ""),
    }
}

/// The shear band identification and the contact fabric per frame.
fn band_and_fabric(h: &mut String, i: &Inputs) {
    if i.json.band.is_none() && i.json.fabric.is_empty() {
        return;
    }
    h.push_str("<h2>Shear band and fabric</h2>\n<table>\n");
    if let Some(b) = &i.json.band {
        let _ = writeln!(
            h,
            "<tr><th>shear band</th><td>local deviatoric strain (convention {}) above {} between frames {} and {} (εs = {:.2} % and {:.2} %); {} of {} triangles kept, {} particles; {:.1} % in the band</td></tr>",
            esc(&b.convention),
            general(b.threshold),
            b.frames[0],
            b.frames[1],
            100.0 * b.strains[0],
            100.0 * b.strains[1],
            b.triangles_kept,
            b.triangles,
            b.particles,
            100.0 * b.fraction
        );
    }
    for f in &i.json.fabric {
        let eps = if f.deviatoric_strain.is_finite() {
            format!(" (εs = {:.1} %)", 100.0 * f.deviatoric_strain)
        } else {
            String::new()
        };
        let _ = writeln!(
            h,
            "<tr><th>fabric, frame {}{eps}</th><td>anisotropy 2(λ1−λ2) = {:.4}, principal direction {:.1}°, {} contacts</td></tr>",
            f.frame,
            f.fabric.anisotropy,
            f.fabric.direction.to_degrees(),
            f.fabric.contacts
        );
    }
    h.push_str("</table>\n");
}

/// Every field of `summary.json`, collapsed (the phase log is the table above).
fn raw_summary(h: &mut String, summary: Option<&Value>) {
    let Some(v) = summary else {
        return;
    };
    h.push_str("<details class=\"raw\"><summary>All fields of summary.json</summary>\n<table><tr><th>field</th><th>value</th></tr>\n");
    match v.as_object() {
        Some(o) => {
            for (k, v) in o {
                let text = if k == "phase_log" && v.is_array() {
                    "(the phase log table above)".to_string()
                } else {
                    raw_json(v)
                };
                let _ = writeln!(h, "<tr><td>{}</td><td>{}</td></tr>", esc(k), esc(&text));
            }
        }
        None => {
            let _ = writeln!(
                h,
                "<tr><td>(not an object)</td><td>{}</td></tr>",
                esc(&raw_json(v))
            );
        }
    }
    h.push_str("</table></details>\n");
}

/// The particle-scale analysis summary (`analysis.json`), collapsed.
fn raw_analysis(h: &mut String, run: Option<&RunAnalysis>) {
    let Some(r) = run else {
        return;
    };
    let v = serde_json::to_value(&r.summary).unwrap_or_default();
    h.push_str("<details class=\"raw\"><summary>Particle-scale analysis (analysis.json summary)</summary>\n<table><tr><th>field</th><th>value</th></tr>\n");
    if let Some(o) = v.as_object() {
        for (k, v) in o {
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td>{}</td></tr>",
                esc(k),
                esc(&raw_json(v))
            );
        }
    }
    h.push_str("</table></details>\n");
}
