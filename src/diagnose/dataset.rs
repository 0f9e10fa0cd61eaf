//! Measured datasets: `dataset.ron` (metadata, tests, reported scalars, uncertainties),
//! `history.csv` with whichever curve columns the data has, optional `tracks.csv`.
//!
//! Any run directory is a valid dataset: without `dataset.ron`, a directory with `scene.ron`
//! and `history.csv` is read as one test at the scene's confining stress, and the headline
//! numbers of `summary.json` / `analysis.json` become reported scalars.
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::error::DatasetError;
use crate::post::AnalysisError;
use crate::post::analysis::history::load_history_as;
use crate::post::analysis::table::{Quantity, Units};
use crate::post::analysis::tracks::load_tracks_as;
use crate::post::analysis::{Frame, History, load_history, load_tracks};

/// A reported scalar with its uncertainty and where it comes from.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Scalar {
    pub value: f64,
    /// One standard uncertainty in the unit of `value`; default from the observable.
    #[serde(default)]
    pub uncertainty: Option<f64>,
    /// Where the number comes from (table, figure, file).
    #[serde(default)]
    pub source: String,
    /// Deviatoric strain the value refers to (rotations: the frame it is read at).
    #[serde(default)]
    pub at_deviatoric_strain: Option<f64>,
}

/// One test of a dataset as `dataset.ron` lists it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TestSpec {
    pub name: String,
    /// σ3 (Pa) of the test; the model is run at it.
    pub confining_stress: f64,
    /// Curve file relative to the dataset folder (default `history.csv` when the dataset has
    /// one test and the file exists).
    #[serde(default)]
    pub history: Option<String>,
    /// Particle track file (default `tracks.csv` as for `history`).
    #[serde(default)]
    pub tracks: Option<String>,
    /// Scalars reported for this test alone.
    #[serde(default)]
    pub scalars: BTreeMap<String, Scalar>,
    /// `Pa` (default), `kPa`, `MPa`, `GPa`, `psi`: `confining_stress` and the stress columns (overrides the dataset's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_unit: Option<String>,
    /// `fraction` (default) or `%`: the strain columns and `at_deviatoric_strain` (overrides the dataset's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_unit: Option<String>,
    /// `rad` (default) or `deg`: the `rotation` and `angle` columns of `tracks.csv` (overrides the dataset's).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_unit: Option<String>,
}

/// Factors to grainbox's units of the unit names `stress`, `strain`, `angle` (a test's or the
/// dataset's), each falling back to `outer`; an unknown name is an error of `origin`. A
/// header that names its own unit (`sigma1 [kPa]`, `theta_deg`) wins over these.
fn resolve_units(
    names: [&Option<String>; 3],
    outer: &Units,
    origin: &str,
) -> Result<Units, DatasetError> {
    let one = |name: &Option<String>, field: &str, q: Quantity, dflt: f64| match name {
        None => Ok(dflt),
        Some(u) => q.factor(u).ok_or_else(|| {
            DatasetError::field(
                origin,
                format!("`{field}: \"{u}\"` is not {}", q.accepted()),
            )
        }),
    };
    Ok(Units {
        stress: one(names[0], "stress_unit", Quantity::Stress, outer.stress)?,
        strain: one(names[1], "strain_unit", Quantity::Strain, outer.strain)?,
        angle: one(names[2], "angle_unit", Quantity::Angle, outer.angle)?,
    })
}

/// `dataset.ron`.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DatasetSpec {
    pub name: String,
    /// Citation or provenance of the data.
    #[serde(default)]
    pub source: String,
    #[serde(default)]
    pub description: String,
    pub tests: Vec<TestSpec>,
    /// Scalars reported over all tests (compared with the mean of the model over its tests).
    #[serde(default)]
    pub scalars: BTreeMap<String, Scalar>,
    /// Uncertainty per observable overriding the defaults (same unit as the observable;
    /// `initial_stiffness` as a fraction of the value).
    #[serde(default)]
    pub uncertainties: BTreeMap<String, f64>,
    /// `Pa` (default), `kPa`, `MPa`, `GPa`, `psi`: `confining_stress` and the stress columns.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stress_unit: Option<String>,
    /// `fraction` (default) or `%`: the strain columns and `at_deviatoric_strain`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub strain_unit: Option<String>,
    /// `rad` (default) or `deg`: the `rotation` and `angle` columns of `tracks.csv`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_unit: Option<String>,
}

/// Shear-phase curves, sorted by deviatoric strain.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Curves {
    pub deviatoric_strain: Vec<f64>,
    pub stress_ratio: Option<Vec<f64>>,
    pub volumetric_strain: Option<Vec<f64>>,
    pub coordination: Option<Vec<f64>>,
}

impl Curves {
    /// Largest deviatoric strain of the curves.
    pub fn max_strain(&self) -> f64 {
        self.deviatoric_strain
            .iter()
            .copied()
            .fold(f64::NAN, f64::max)
    }
}

/// One loaded test.
#[derive(Clone, Debug, Default)]
pub struct TestData {
    pub name: String,
    pub confining_stress: Option<f64>,
    pub curves: Option<Curves>,
    pub frames: Option<Vec<Frame>>,
    pub scalars: BTreeMap<String, Scalar>,
    /// Where the files came from (for messages and plots).
    pub history_path: Option<PathBuf>,
}

/// A loaded dataset.
#[derive(Clone, Debug, Default)]
pub struct Dataset {
    pub name: String,
    pub source: String,
    pub dir: PathBuf,
    pub tests: Vec<TestData>,
    pub scalars: BTreeMap<String, Scalar>,
    pub uncertainties: BTreeMap<String, f64>,
    /// True when read from a run directory (no `dataset.ron`).
    pub from_run: bool,
}

/// `summary.json` / `analysis.json` keys taken as scalars from a run directory.
pub const RUN_SCALAR_KEYS: &[&str] = &[
    "critical_stress_ratio",
    "peak_stress_ratio",
    "rm_total_deg",
    "rm_inside_band_deg",
    "rm_outside_band_deg",
    "rm_small_deg",
    "rm_big_deg",
    "rotation_ratio_small_big",
    "final_porosity",
    "band_fraction",
];

/// Largest decrease of εs between successive rows still accepted as monotone (servo jitter).
pub const STRAIN_JITTER: f64 = 1e-3;

/// Load a dataset folder (with `dataset.ron`) or a run directory.
pub fn load_dataset(dir: &Path) -> Result<Dataset, DatasetError> {
    if !dir.is_dir() {
        return Err(DatasetError::NotADirectory(dir.to_path_buf()));
    }
    let ron_path = dir.join("dataset.ron");
    if ron_path.is_file() {
        let text = std::fs::read_to_string(&ron_path).map_err(|e| read_error(&ron_path, e))?;
        let spec = parse_spec(&text, &ron_path.display().to_string())?;
        return from_spec(dir, spec);
    }
    if dir.join("history.csv").is_file() {
        return from_run_dir(dir);
    }
    Err(DatasetError::Empty(dir.to_path_buf()))
}

fn read_error(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Read {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Parse `dataset.ron` text (errors carry line:column).
pub fn parse_spec(text: &str, origin: &str) -> Result<DatasetSpec, DatasetError> {
    ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<DatasetSpec>(text)
        .map_err(|e| DatasetError::Syntax {
            origin: origin.to_string(),
            line: e.span.start.line,
            column: e.span.start.col,
            message: e.code.to_string(),
        })
}

fn check_scalars(origin: &str, m: &BTreeMap<String, Scalar>) -> Result<(), DatasetError> {
    for (k, s) in m {
        if !s.value.is_finite() {
            return Err(DatasetError::field(
                origin,
                format!("scalar `{k}` is not a finite number"),
            ));
        }
        if let Some(u) = s.uncertainty
            && !(u > 0.0 && u.is_finite())
        {
            return Err(DatasetError::field(
                origin,
                format!("scalar `{k}` has uncertainty {u}; it must be > 0"),
            ));
        }
    }
    Ok(())
}

/// The dataset `spec` of folder `dir`: its units, scalars and uncertainties checked, each
/// test loaded.
fn from_spec(dir: &Path, spec: DatasetSpec) -> Result<Dataset, DatasetError> {
    let origin = dir.join("dataset.ron").display().to_string();
    if spec.tests.is_empty() {
        return Err(DatasetError::field(
            &origin,
            "`tests` is empty; list at least one test",
        ));
    }
    let units = resolve_units(
        [&spec.stress_unit, &spec.strain_unit, &spec.angle_unit],
        &Units::default(),
        &origin,
    )?;
    check_scalars(&origin, &spec.scalars)?;
    for (k, u) in &spec.uncertainties {
        if !(*u > 0.0 && u.is_finite()) {
            return Err(DatasetError::field(
                &origin,
                format!("uncertainty of `{k}` is {u}; it must be > 0"),
            ));
        }
    }
    let single = spec.tests.len() == 1;
    let mut tests = Vec::new();
    for t in &spec.tests {
        tests.push(load_test(
            dir,
            &origin,
            t,
            single,
            spec.scalars.is_empty(),
            &units,
        )?);
    }
    Ok(Dataset {
        name: spec.name,
        source: spec.source,
        dir: dir.to_path_buf(),
        tests,
        scalars: in_strain_unit(spec.scalars, units.strain),
        uncertainties: spec.uncertainties,
        from_run: false,
    })
}

/// `v` times `f`, exactly `v` when `f` is 1.
fn scaled(v: f64, f: f64) -> f64 {
    if f == 1.0 { v } else { v * f }
}

/// Scalars with their `at_deviatoric_strain` converted by `strain` to a fraction.
fn in_strain_unit(mut m: BTreeMap<String, Scalar>, strain: f64) -> BTreeMap<String, Scalar> {
    for s in m.values_mut() {
        s.at_deviatoric_strain = s.at_deviatoric_strain.map(|e| scaled(e, strain));
    }
    m
}

/// A data file of test `t` of `dataset.ron` (`origin`): the one it names, else `default`
/// when it is the folder's `single` test and the file exists.
fn pick_file(
    dir: &Path,
    origin: &str,
    t: &TestSpec,
    given: &Option<String>,
    default: &str,
    single: bool,
) -> Result<Option<PathBuf>, DatasetError> {
    match given {
        Some(f) => {
            let p = dir.join(f);
            if p.is_file() {
                Ok(Some(p))
            } else {
                Err(DatasetError::field(
                    origin,
                    format!(
                        "test `{}` names {} which does not exist",
                        t.name,
                        p.display()
                    ),
                ))
            }
        }
        None if single && dir.join(default).is_file() => Ok(Some(dir.join(default))),
        None => Ok(None),
    }
}

/// One test of `dataset.ron` (`origin`): its units (over the dataset's `outer`), confining
/// stress and scalars checked, its history (curves) and tracks loaded (by default the
/// folder's own when it is the `single` test); an error when it has nothing to compare.
fn load_test(
    dir: &Path,
    origin: &str,
    t: &TestSpec,
    single: bool,
    no_dataset_scalars: bool,
    outer: &Units,
) -> Result<TestData, DatasetError> {
    let test_origin = format!("{origin}: test `{}`", t.name);
    let units = resolve_units(
        [&t.stress_unit, &t.strain_unit, &t.angle_unit],
        outer,
        &test_origin,
    )?;
    if !(t.confining_stress > 0.0 && t.confining_stress.is_finite()) {
        return Err(DatasetError::field(
            origin,
            format!(
                "test `{}` has confining_stress {}; it must be > 0 (Pa, or the stress_unit)",
                t.name, t.confining_stress
            ),
        ));
    }
    let confining = scaled(t.confining_stress, units.stress);
    check_scalars(&test_origin, &t.scalars)?;
    let hp = pick_file(dir, origin, t, &t.history, "history.csv", single)?;
    let tp = pick_file(dir, origin, t, &t.tracks, "tracks.csv", single)?;
    let curves = match &hp {
        Some(p) => {
            let h = load_history_as(p, &units)?;
            let c = curves_from_history(&h, &p.display().to_string())?;
            check_confining(&test_origin, confining, &h, p)?;
            Some(c)
        }
        None => None,
    };
    let frames = match &tp {
        Some(p) => Some(load_tracks_as(p, &units)?),
        None => None,
    };
    if curves.is_none() && frames.is_none() && t.scalars.is_empty() && no_dataset_scalars {
        return Err(DatasetError::field(
            origin,
            format!(
                "test `{}` has no history, no tracks and no scalars: nothing to compare",
                t.name
            ),
        ));
    }
    Ok(TestData {
        name: t.name.clone(),
        confining_stress: Some(confining),
        curves,
        frames,
        scalars: in_strain_unit(t.scalars.clone(), units.strain),
        history_path: hp,
    })
}

/// Largest factor between a test's `confining_stress` and the median |σ3| of its shear rows.
pub const CONFINING_MISMATCH: f64 = 3.0;

/// An error when the σ3 column of history `h` (file `path`) and the test's confining stress
/// (both in Pa) differ by more than [`CONFINING_MISMATCH`]: a stress unit given wrong.
fn check_confining(
    origin: &str,
    confining: f64,
    h: &History,
    path: &Path,
) -> Result<(), DatasetError> {
    let Some(s3) = h.col("sigma3") else {
        return Ok(());
    };
    let mut v: Vec<f64> = h
        .shear_rows()
        .iter()
        .map(|&r| s3[r].abs())
        .filter(|x| x.is_finite())
        .collect();
    if v.is_empty() {
        return Ok(());
    }
    v.sort_by(f64::total_cmp);
    let median = v[v.len() / 2];
    let ratio = median / confining;
    if (1.0 / CONFINING_MISMATCH..=CONFINING_MISMATCH).contains(&ratio) {
        return Ok(());
    }
    Err(DatasetError::field(
        origin,
        format!(
            "confining_stress is {confining:e} Pa but σ3 in {} is {median:e} Pa (median over the shear rows), {ratio:.3e} times it; check stress_unit (it applies to confining_stress and to the stress columns) or a unit in the header",
            path.display()
        ),
    ))
}

/// A run directory read as a dataset of one test.
fn from_run_dir(dir: &Path) -> Result<Dataset, DatasetError> {
    let test = load_run_test(dir)?;
    let name = dir
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| dir.display().to_string());
    Ok(Dataset {
        name,
        source: format!("run directory {}", dir.display()),
        dir: dir.to_path_buf(),
        tests: vec![test],
        scalars: BTreeMap::new(),
        uncertainties: BTreeMap::new(),
        from_run: true,
    })
}

/// Read one run directory as a test: curves from `history.csv`, frames from `tracks.csv`,
/// the confining stress from `scene.ron`, scalars from `summary.json` and `analysis.json`.
/// Model runs of the diagnosis are read with this same function.
pub fn load_run_test(dir: &Path) -> Result<TestData, DatasetError> {
    let hp = dir.join("history.csv");
    let curves = load_curves(&hp)?;
    let tp = dir.join("tracks.csv");
    let frames = if tp.is_file() && std::fs::metadata(&tp).is_ok_and(|m| m.len() > 0) {
        match load_tracks(&tp) {
            Ok(f) => Some(f),
            Err(AnalysisError::NoData { .. }) => None,
            Err(e) => return Err(e.into()),
        }
    } else {
        None
    };
    let mut confining = None;
    let sp = dir.join("scene.ron");
    if sp.is_file() {
        let text = std::fs::read_to_string(&sp).map_err(|e| read_error(&sp, e))?;
        let scene = crate::scene::parse(&text, &sp.display().to_string())
            .map_err(|e| DatasetError::Scene(e.to_string()))?;
        if let crate::scene::Protocol::Biaxial(b) = &scene.protocol {
            confining = Some(b.confining_stress);
        }
    }
    let mut scalars = BTreeMap::new();
    for (file, nested) in [("summary.json", None), ("analysis.json", Some("summary"))] {
        let p = dir.join(file);
        if !p.is_file() {
            continue;
        }
        let text = std::fs::read_to_string(&p).map_err(|e| read_error(&p, e))?;
        let v: serde_json::Value =
            serde_json::from_str(&text).map_err(|e| DatasetError::Syntax {
                origin: p.display().to_string(),
                line: e.line(),
                column: e.column(),
                message: e.to_string(),
            })?;
        let obj = match nested {
            Some(k) => v.get(k).cloned().unwrap_or_default(),
            None => v,
        };
        for k in RUN_SCALAR_KEYS {
            if let Some(x) = obj.get(*k).and_then(|x| x.as_f64())
                && x.is_finite()
            {
                scalars.insert(
                    k.to_string(),
                    Scalar {
                        value: x,
                        uncertainty: None,
                        source: format!("{file} of {}", dir.display()),
                        at_deviatoric_strain: None,
                    },
                );
            }
        }
    }
    Ok(TestData {
        name: dir
            .file_name()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        confining_stress: confining,
        curves: Some(curves),
        frames,
        scalars,
        history_path: Some(hp),
    })
}

/// Load and check the shear curves of a `history.csv`: a `deviatoric_strain` column and at
/// least one of `stress_ratio` (or `sigma1` and `sigma3`) and `volumetric_strain`; strain
/// monotone over the shear rows (decreases up to [`STRAIN_JITTER`] tolerated), no NaN in the
/// columns used.
pub fn load_curves(path: &Path) -> Result<Curves, DatasetError> {
    let h = load_history(path)?;
    curves_from_history(&h, &path.display().to_string())
}

/// `origin:line:field` of row `r` of column `name` of `h` (the field of the cell that is not a
/// number when `name` was derived from several).
fn at(h: &History, origin: &str, name: &str, r: usize) -> String {
    match h.field_of(name, r) {
        Some(f) => format!("{origin}:{}:{}", h.line(r), f + 1),
        None => format!("{origin}:{}", h.line(r)),
    }
}

/// The error for the cell of column `name` at row `r` that is not a finite number.
fn not_finite(h: &History, origin: &str, name: &str, r: usize) -> DatasetError {
    let field = h.field_of(name, r);
    let header = field
        .and_then(|f| h.columns.get(f))
        .map(String::as_str)
        .unwrap_or(name);
    let found = match field.and_then(|f| h.unparsed.get(&(f, r))) {
        Some(text) => format!("'{text}'"),
        None => "NaN or empty".to_string(),
    };
    DatasetError::field(
        at(h, origin, name, r),
        format!(
            "`{name}` is NaN or not a number ({found} in column '{header}'); expected a finite number"
        ),
    )
}

/// Shear-phase curves of history `h` read from `origin` (see [`load_curves`]). Errors name
/// the file, line and column.
pub fn curves_from_history(h: &History, origin: &str) -> Result<Curves, DatasetError> {
    let Some(es) = h.col("deviatoric_strain") else {
        return Err(DatasetError::field(
            origin,
            format!(
                "missing column `deviatoric_strain` (εs = ε1 − ε3 as a fraction; or `axial_strain` and `lateral_strain`); columns present: {}",
                h.columns.join(", ")
            ),
        ));
    };
    let ratio = h.stress_ratio();
    let has_ratio =
        h.col("stress_ratio").is_some() || (h.col("sigma1").is_some() && h.col("sigma3").is_some());
    let ev = h.col("volumetric_strain");
    if !has_ratio && ev.is_none() {
        return Err(DatasetError::field(
            origin,
            format!(
                "no curve column: need `stress_ratio` (or `sigma1` and `sigma3`) or `volumetric_strain`; columns present: {}",
                h.columns.join(", ")
            ),
        ));
    }
    let rows = h.shear_rows();
    if rows.len() < 3 {
        return Err(DatasetError::field(
            origin,
            format!("{} shear rows; need at least 3", rows.len()),
        ));
    }
    let check = |names: &[&str], col: &[f64]| -> Result<(), DatasetError> {
        for &r in &rows {
            if !col[r].is_finite() {
                let name = names
                    .iter()
                    .copied()
                    .find(|n| h.col(n).is_some_and(|c| !c[r].is_finite()))
                    .unwrap_or(names[names.len() - 1]);
                return Err(not_finite(h, origin, name, r));
            }
        }
        Ok(())
    };
    check(&["deviatoric_strain"], es)?;
    let ratio = if has_ratio {
        let v = ratio.unwrap_or_default();
        let from_ratio = h
            .col("stress_ratio")
            .is_some_and(|c| c.iter().any(|v| v.is_finite()));
        if from_ratio {
            check(&["stress_ratio"], &v)?;
        } else {
            check(&["sigma1", "sigma3"], &v)?;
        }
        Some(v)
    } else {
        None
    };
    if let Some(ev) = ev {
        check(&["volumetric_strain"], ev)?;
    }
    let coordination = h
        .col("coordination")
        .filter(|c| rows.iter().all(|&r| c[r].is_finite()));
    check_increasing(h, origin, es, &rows)?;
    // Stable sort by strain (jitter only reorders neighbours).
    let mut order = rows.clone();
    order.sort_by(|a, b| es[*a].total_cmp(&es[*b]));
    let pick = |c: &[f64]| order.iter().map(|&r| c[r]).collect::<Vec<f64>>();
    Ok(Curves {
        deviatoric_strain: pick(es),
        stress_ratio: ratio.as_deref().map(pick),
        volumetric_strain: ev.map(pick),
        coordination: coordination.map(pick),
    })
}

/// An error at the first of `rows` where εs `es` falls more than [`STRAIN_JITTER`] below
/// its running maximum.
fn check_increasing(
    h: &History,
    origin: &str,
    es: &[f64],
    rows: &[usize],
) -> Result<(), DatasetError> {
    let mut run_max = f64::NEG_INFINITY;
    for &r in rows {
        if es[r] < run_max - STRAIN_JITTER {
            let hint = if rows.iter().all(|&k| es[k] <= STRAIN_JITTER) {
                " (grainbox counts compression positive, εs = ε1 − ε3 ≥ 0: negate the strains of a tension-positive code)"
            } else {
                ""
            };
            return Err(DatasetError::field(
                at(h, origin, "deviatoric_strain", r),
                format!(
                    "deviatoric_strain decreases from {:.6} to {:.6}; the shear rows must be ordered by increasing strain{hint}",
                    run_max, es[r]
                ),
            ));
        }
        run_max = run_max.max(es[r]);
    }
    Ok(())
}
