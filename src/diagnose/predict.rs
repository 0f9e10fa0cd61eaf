//! Held-out prediction (`--predict MODEL=DATA`): the chosen extension with its calibrated
//! parameters, unchanged, applied to other models and scored against their own data — the
//! test of a cause that was calibrated elsewhere (e.g. calibrated on disks, predicting
//! hexagons).
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

use serde::Serialize;

use super::context::{Ctx, gain_part, sanitize};
use super::dataset::{Dataset, load_dataset};
use super::error::DiagnoseError;
use super::extensions::Extension;
use super::observables::{ObsMap, Spec};
use super::{DiagnoseOptions, GainPart};
use crate::scene::LoadedScene;

/// A model and the dataset it is to predict, loaded and checked before any run.
pub(super) struct Target {
    pub(super) model_path: PathBuf,
    pub(super) data_path: PathBuf,
    pub(super) loaded: LoadedScene,
    pub(super) data: Dataset,
    pub(super) observables: (Vec<Spec>, Vec<ObsMap>, ObsMap),
    pub(super) notes: Vec<String>,
}

/// One held-out prediction.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Prediction {
    /// The model scene file and its name.
    pub model: String,
    pub model_name: String,
    /// The dataset folder and its name.
    pub dataset: String,
    pub dataset_name: String,
    /// The extension applied and its parameters, as calibrated.
    pub extension: String,
    pub params: BTreeMap<String, f64>,
    /// Misfit of the model as it is (`before`) and with the extension (`after`), total and
    /// per observable, over every test of the dataset; None when it could not be made.
    pub gain: Option<GainPart>,
    /// Why there is no gain (the extension does not apply to this model, a run failed).
    pub error: Option<String>,
    /// Notes on the dataset against this model (strain beyond the model's, …).
    pub notes: Vec<String>,
    pub baseline_runs: Vec<String>,
    pub extended_runs: Vec<String>,
}

/// Parse `MODEL=DATA` (the `--predict` argument).
pub fn parse_pair(s: &str) -> Result<(PathBuf, PathBuf), String> {
    match s.split_once('=') {
        Some((m, d)) if !m.trim().is_empty() && !d.trim().is_empty() => {
            Ok((PathBuf::from(m.trim()), PathBuf::from(d.trim())))
        }
        _ => Err(format!(
            "--predict `{s}`: expected MODEL=DATA (a scene file and a dataset folder)"
        )),
    }
}

/// Load every `(model, data)` pair of `opts.predict` (with `opts.sets` on each model).
pub(super) fn load_targets(opts: &DiagnoseOptions) -> Result<Vec<Target>, DiagnoseError> {
    let mut out = Vec::new();
    for (model, data) in &opts.predict {
        let ds = load_dataset(data)?;
        let (loaded, model_max) = super::load_model(model, opts)?;
        let mut notes = Vec::new();
        let observables = super::data_observables(&ds, model_max, data, &mut notes)?;
        out.push(Target {
            model_path: model.clone(),
            data_path: data.clone(),
            loaded,
            data: ds,
            observables,
            notes,
        });
    }
    Ok(out)
}

/// Apply `ext` at `values` to each target's model and score model and extended model
/// against its data, runs under `OUT/runs/predict<k>_<name>/`; the predictions and the
/// number of runs made.
pub(super) fn predict(
    targets: &[Target],
    ext: &Extension,
    values: &[f64],
    out: &Path,
    opts: &DiagnoseOptions,
) -> (Vec<Prediction>, usize) {
    let mut runs = 0;
    let mut list = Vec::new();
    for (k, t) in targets.iter().enumerate() {
        let ctx = Ctx::new(&t.loaded, &t.data, t.observables.clone(), out, opts);
        let mut p = Prediction {
            model: t.model_path.display().to_string(),
            model_name: t.loaded.scene.name.clone(),
            dataset: t.data_path.display().to_string(),
            dataset_name: t.data.name.clone(),
            extension: ext.name.clone(),
            params: ext
                .params
                .iter()
                .map(|p| p.name.clone())
                .zip(values.iter().copied())
                .collect(),
            gain: None,
            error: None,
            notes: t.notes.clone(),
            baseline_runs: Vec::new(),
            extended_runs: Vec::new(),
        };
        let root = out
            .join("runs")
            .join(format!("predict{k}_{}", sanitize(&t.loaded.scene.name)));
        if let Err(e) = score(&ctx, ext, values, &root, &mut p) {
            ctx.say(&format!("prediction of {}: {e}", p.dataset_name));
            p.error = Some(e);
        }
        runs += ctx.runs.load(Ordering::Relaxed);
        list.push(p);
    }
    (list, runs)
}

/// Run the target model as it is and with `ext` at `values` on every test (two at a time),
/// and fill in `p`'s gain and run directories; the reason when the extension does not
/// apply to the target model or a run fails.
fn score(
    ctx: &Ctx,
    ext: &Extension,
    values: &[f64],
    root: &Path,
    p: &mut Prediction,
) -> Result<(), String> {
    ext.applies(&ctx.base)
        .map_err(|e| format!("`{}` does not apply to {}: {e}", ext.name, p.model_name))?;
    let extended = ext.apply(&ctx.base, values).map_err(|e| e.to_string())?;
    let all: Vec<usize> = (0..ctx.data.tests.len()).collect();
    let scenes = [
        (&ctx.base, root.join("model")),
        (&extended, root.join(sanitize(&ext.name))),
    ];
    let mut evals = super::par_map(&scenes, ctx.opts.jobs, |(s, dir)| {
        ctx.evaluate(s, &all, dir, false)
    });
    let after = evals.pop().expect("two runs").map_err(|e| e.to_string())?;
    let before = evals.pop().expect("two runs").map_err(|e| e.to_string())?;
    let names: Vec<String> = ctx.data.tests.iter().map(|t| t.name.clone()).collect();
    let g = gain_part(names, &before.misfit, &after.misfit);
    ctx.say(&format!(
        "prediction of {} with {}: χ² {:.1} → {:.1}",
        p.dataset_name, ext.name, g.before, g.after
    ));
    p.gain = Some(g);
    p.baseline_runs = before.dirs;
    p.extended_runs = after.dirs;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predict_pairs_parse_and_bad_ones_say_the_form() {
        let (m, d) = parse_pair("scenes/hex.ron=data/hex").unwrap();
        assert_eq!(m, PathBuf::from("scenes/hex.ron"));
        assert_eq!(d, PathBuf::from("data/hex"));
        for bad in ["scenes/hex.ron", "=data", "scene.ron="] {
            let e = parse_pair(bad).unwrap_err();
            assert!(e.contains("MODEL=DATA"), "{e}");
        }
    }
}
