//! The sweep file (RON): base scenes, the points to run over them (a grid
//! of `--set` overrides and/or a list of named points) and the seeds. Every
//! struct refuses unknown fields, so a typo is an error with its line and
//! column, as in scenes.
//!
//! ```ron
//! (
//!     name: "pressures",
//!     scenes: ["../quick_disks_hertz.ron"],          // relative to this file
//!     set: ["protocol.inertial_number=1e-3"],         // on every point
//!     grid: {"protocol.confining_stress": [19600, 39200, 58800]},
//!     points: [(name: "mu0.3", set: ["interactions.0.params.friction=0.3"])],
//!     // a point may name the base scenes it runs on and its own seeds:
//!     // (name: "39.2kPa", scenes: ["quick_disks_hertz"], seeds: [2, 3], set: [..])
//!     seeds: [1, 2],                                  // or seed_count: 2
//!     executor: (kind: "slurm", partition: "short", time: "00:30:00"), // optional
//! )
//! ```
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// A whole sweep.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// A name for the sweep (default: the file's stem).
    #[serde(default)]
    pub name: String,
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub description: String,
    /// The base scene files, relative to the sweep file.
    pub scenes: Vec<String>,
    /// Overrides (`path.to.field=value`) applied to every point first.
    #[serde(default)]
    pub set: Vec<String>,
    /// The cartesian product of these overrides: field path → its values.
    #[serde(default)]
    pub grid: BTreeMap<String, Vec<SetValue>>,
    /// Named points, each a list of overrides (run after the grid's).
    #[serde(default)]
    pub points: Vec<PointSpec>,
    /// The seeds each point runs with (`--set seed=N`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
    /// Seeds 1..=N, instead of `seeds`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed_count: Option<u64>,
    /// Where the points run (the command line's flags win over it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executor: Option<ExecutorSpec>,
}

/// The `executor:` section: `local` (the default) or `slurm` with the
/// job options each Slurm job array is submitted with.
#[derive(Clone, Debug, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ExecutorSpec {
    /// `"local"` or `"slurm"`.
    #[serde(default = "local_kind")]
    pub kind: String,
    /// `sbatch --partition`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<String>,
    /// `sbatch --time` per task, e.g. `"00:30:00"` or `"90"` (minutes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time: Option<String>,
    /// `sbatch --cpus-per-task`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cpus_per_task: Option<u32>,
    /// `sbatch --account`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub account: Option<String>,
    /// More `sbatch` options, one each (`"--qos=long"`, `"--mem=2G"`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sbatch_args: Vec<String>,
}

fn local_kind() -> String {
    "local".into()
}

/// The executor names `kind` takes.
pub const EXECUTORS: [&str; 2] = ["local", "slurm"];

impl ExecutorSpec {
    /// Known kind; option texts that fit one `#SBATCH` line.
    pub fn validate(&self) -> Result<(), String> {
        if !EXECUTORS.contains(&self.kind.as_str()) {
            return Err(format!(
                "executor: unknown kind `{}` (expected \"local\" or \"slurm\")",
                self.kind
            ));
        }
        let texts = [
            ("partition", &self.partition),
            ("time", &self.time),
            ("account", &self.account),
        ];
        for (name, v) in texts {
            if let Some(v) = v
                && (v.trim().is_empty() || v.chars().any(char::is_whitespace))
            {
                return Err(format!("executor.{name}: `{v}` is empty or has spaces"));
            }
        }
        if self.cpus_per_task == Some(0) {
            return Err("executor.cpus_per_task must be at least 1".into());
        }
        for a in &self.sbatch_args {
            if !a.starts_with('-') || a.contains(['\n', '\r']) {
                return Err(format!(
                    "executor.sbatch_args: `{a}` is not one sbatch option (e.g. \"--qos=long\")"
                ));
            }
        }
        Ok(())
    }
}

/// One named point of the list.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    pub name: String,
    #[serde(default)]
    pub set: Vec<String>,
    /// The base scenes this point runs on, by scene `name` or file stem
    /// (default: all of them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scenes: Vec<String>,
    /// The seeds of this point, instead of the sweep's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seeds: Option<Vec<u64>>,
}

/// A grid value: a number, a bool or a text, passed on as `--set`'s value.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum SetValue {
    Int(i64),
    Float(f64),
    Bool(bool),
    Text(String),
}

impl SetValue {
    /// The value as `--set path=VALUE` takes it.
    pub fn text(&self) -> String {
        match self {
            SetValue::Int(i) => i.to_string(),
            SetValue::Float(x) => x.to_string(),
            SetValue::Bool(b) => b.to_string(),
            SetValue::Text(s) => s.clone(),
        }
    }
}

/// A sweep read from its file, with the folder its scene paths are
/// relative to.
#[derive(Clone, Debug)]
pub struct LoadedSweep {
    pub spec: SweepSpec,
    pub path: PathBuf,
    pub base_dir: PathBuf,
}

impl LoadedSweep {
    /// The base scene files, resolved against the sweep file's folder.
    pub fn scene_paths(&self) -> Vec<PathBuf> {
        self.spec
            .scenes
            .iter()
            .map(|s| {
                let p = self.base_dir.join(s);
                std::fs::canonicalize(&p)
                    .or_else(|_| std::path::absolute(&p))
                    .unwrap_or(p)
            })
            .collect()
    }

    /// The seeds each point runs with; `None` keeps each scene's own seed.
    pub fn seeds(&self) -> Option<Vec<u64>> {
        match (&self.spec.seeds, self.spec.seed_count) {
            (Some(s), _) => Some(s.clone()),
            (None, Some(n)) => Some((1..=n).collect()),
            (None, None) => None,
        }
    }

    /// The sweep as it runs: scene paths made absolute, so the copy in the
    /// sweep directory names the same scenes from anywhere.
    pub fn resolved(&self) -> SweepSpec {
        let mut spec = self.spec.clone();
        spec.scenes = self
            .scene_paths()
            .iter()
            .map(|p| p.display().to_string())
            .collect();
        if spec.name.is_empty() {
            spec.name = stem(&self.path);
        }
        spec
    }
}

fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "sweep".to_string())
}

/// Parse RON text; errors carry `origin:line:column`.
pub fn parse(text: &str, origin: &str) -> Result<SweepSpec, String> {
    let spec = ron::Options::default()
        .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
        .from_str::<SweepSpec>(text)
        .map_err(|e| {
            format!(
                "{origin}:{}:{}: {}",
                e.span.start.line, e.span.start.col, e.code
            )
        })?;
    validate(&spec).map_err(|e| format!("{origin}: {e}"))?;
    Ok(spec)
}

/// Read and parse a sweep file.
pub fn load(path: &Path) -> Result<LoadedSweep, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read sweep {}: {e}", path.display()))?;
    let spec = parse(&text, &path.display().to_string())?;
    let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    Ok(LoadedSweep {
        spec,
        path: path.to_path_buf(),
        base_dir,
    })
}

/// The sweep as RON text (what `sweep.ron` in a sweep directory holds).
pub fn to_ron(spec: &SweepSpec) -> String {
    ron::ser::to_string_pretty(spec, ron::ser::PrettyConfig::default().struct_names(false))
        .unwrap_or_else(|e| format!("// could not serialise the sweep: {e}"))
}

/// `path=value` with a non-empty path that is not the seed.
fn check_assignment(a: &str, whose: &str) -> Result<(), String> {
    let Some((path, _)) = a.split_once('=') else {
        return Err(format!("{whose}: `{a}`: expected path.to.field=value"));
    };
    check_path(path.trim(), whose)
}

fn check_path(path: &str, whose: &str) -> Result<(), String> {
    if path.is_empty() || path.contains('=') {
        return Err(format!("{whose}: `{path}` is not a field path"));
    }
    if path == "seed" {
        return Err(format!(
            "{whose}: give the seeds with `seeds: [..]` or `seed_count: N`, not as an override"
        ));
    }
    Ok(())
}

/// What the schema cannot say: at least one scene, one way to give seeds,
/// non-empty lists, well-formed overrides, unique point names.
pub fn validate(spec: &SweepSpec) -> Result<(), String> {
    if spec.scenes.is_empty() {
        return Err("`scenes` is empty: name at least one scene file".into());
    }
    if spec.scenes.iter().any(|s| s.trim().is_empty()) {
        return Err("`scenes` has an empty path".into());
    }
    match (&spec.seeds, spec.seed_count) {
        (Some(_), Some(_)) => return Err("give `seeds` or `seed_count`, not both".into()),
        (Some(s), None) if s.is_empty() => return Err("`seeds` is empty".into()),
        (None, Some(0)) => return Err("`seed_count` must be at least 1".into()),
        _ => {}
    }
    for a in &spec.set {
        check_assignment(a, "set")?;
    }
    for (path, values) in &spec.grid {
        check_path(path.trim(), "grid")?;
        if values.is_empty() {
            return Err(format!("grid: `{path}` has no values"));
        }
    }
    if let Some(e) = &spec.executor {
        e.validate()?;
    }
    let mut names = std::collections::BTreeSet::new();
    for p in &spec.points {
        if p.name.trim().is_empty() {
            return Err("points: a point has an empty name".into());
        }
        if !names.insert(p.name.as_str()) {
            return Err(format!("points: the name `{}` is given twice", p.name));
        }
        for a in &p.set {
            check_assignment(a, &format!("point `{}`", p.name))?;
        }
        if p.seeds.as_ref().is_some_and(Vec::is_empty) {
            return Err(format!("point `{}`: `seeds` is empty", p.name));
        }
        if p.scenes.iter().any(|s| s.trim().is_empty()) {
            return Err(format!("point `{}`: `scenes` has an empty name", p.name));
        }
    }
    Ok(())
}
