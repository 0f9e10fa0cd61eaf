//! A sweep expanded into its points: every base scene × every grid
//! combination and listed point × every seed, each with a readable,
//! filesystem-safe and unique name such as `quick_disks_hertz_39.2kPa_s1`.
use std::collections::BTreeSet;
use std::path::PathBuf;

use super::spec::LoadedSweep;

/// One run of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Point {
    /// The run directory's name under `DIR/runs/`.
    pub name: String,
    /// The base scene file.
    pub scene: PathBuf,
    /// The base scene's `name`.
    pub scene_name: String,
    /// The overrides in the order they apply: `(path, value)`.
    pub sets: Vec<(String, String)>,
    /// The seed: given by the sweep (`--set seed=N`) or the scene's own.
    pub seed: u64,
    /// Whether the seed is passed as an override.
    pub seed_set: bool,
}

impl Point {
    /// The `--set` arguments of the point's run, the seed last. A point
    /// runs on one thread (`schedule.threads=1` first) unless its overrides
    /// set the thread count: the points of a sweep run side by side, and
    /// the numbers do not depend on the thread count.
    pub fn set_args(&self) -> Vec<String> {
        let mut v: Vec<String> = Vec::new();
        if !self.sets.iter().any(|(p, _)| p == "schedule.threads") {
            v.push("schedule.threads=1".into());
        }
        v.extend(self.sets.iter().map(|(p, x)| format!("{p}={x}")));
        if self.seed_set {
            v.push(format!("seed={}", self.seed));
        }
        v
    }

    /// The value the point gives `path` (the last override of it).
    pub fn value_of(&self, path: &str) -> Option<&str> {
        self.sets
            .iter()
            .rev()
            .find(|(p, _)| p == path)
            .map(|(_, v)| v.as_str())
    }
}

/// `path=value` split and trimmed.
fn split(a: &str) -> (String, String) {
    let (p, v) = a.split_once('=').unwrap_or((a, ""));
    (p.trim().to_string(), v.trim().to_string())
}

/// A variation of the base scene: its overrides and the labels it adds to
/// the point's name.
struct Variant {
    sets: Vec<(String, String)>,
    labels: Vec<String>,
    /// The base scenes it runs on (by name or file stem); empty: all.
    scenes: Vec<String>,
    /// Its own seeds, instead of the sweep's.
    seeds: Option<Vec<u64>>,
}

impl Variant {
    fn runs_on(&self, scene_name: &str, file: &std::path::Path) -> bool {
        let stem = file.file_stem().map(|s| s.to_string_lossy());
        self.scenes.is_empty()
            || self
                .scenes
                .iter()
                .any(|s| s == scene_name || stem.as_deref() == Some(s.as_str()))
    }
}

/// The grid's combinations (first key slowest), then the listed points; a
/// single empty variant when the sweep gives neither.
fn variants(l: &LoadedSweep) -> Vec<Variant> {
    let mut out = vec![Variant {
        sets: Vec::new(),
        labels: Vec::new(),
        scenes: Vec::new(),
        seeds: None,
    }];
    if l.spec.grid.is_empty() && !l.spec.points.is_empty() {
        out.clear();
    }
    for (path, values) in &l.spec.grid {
        let path = path.trim().to_string();
        let mut next = Vec::with_capacity(out.len() * values.len());
        for v in &out {
            for x in values {
                let x = x.text();
                let mut sets = v.sets.clone();
                let mut labels = v.labels.clone();
                labels.push(short_form(&path, &x));
                sets.push((path.clone(), x));
                next.push(Variant {
                    sets,
                    labels,
                    scenes: Vec::new(),
                    seeds: None,
                });
            }
        }
        out = next;
    }
    out.extend(l.spec.points.iter().map(|p| Variant {
        sets: p.set.iter().map(|a| split(a)).collect(),
        labels: vec![p.name.clone()],
        scenes: p.scenes.iter().map(|s| s.trim().to_string()).collect(),
        seeds: p.seeds.clone(),
    }));
    out
}

/// A point's `scenes` entry that names none of the base scenes.
fn unknown_scene(variants: &[Variant], known: &[(String, PathBuf)]) -> Option<String> {
    for v in variants {
        for s in &v.scenes {
            if !known.iter().any(|(n, p)| {
                n == s
                    || p.file_stem()
                        .is_some_and(|f| f.to_string_lossy() == s.as_str())
            }) {
                let names: Vec<&str> = known.iter().map(|(n, _)| n.as_str()).collect();
                return Some(format!(
                    "point `{}`: scene `{s}` is not one of the sweep's scenes (known: {})",
                    v.labels.join("_"),
                    names.join(", ")
                ));
            }
        }
    }
    None
}

/// The points of a sweep. Reads each base scene (for its name and seed);
/// a scene that does not parse is an error of the whole sweep.
pub fn expand(l: &LoadedSweep) -> Result<Vec<Point>, String> {
    let common: Vec<(String, String)> = l.spec.set.iter().map(|a| split(a)).collect();
    let seeds = l.seeds();
    let variants = variants(l);
    let mut scenes = Vec::new();
    for scene in l.scene_paths() {
        let loaded = crate::scene::load(&scene, &[])?;
        scenes.push((loaded.scene.name.clone(), loaded.scene.seed, scene));
    }
    let known: Vec<(String, PathBuf)> = scenes
        .iter()
        .map(|(n, _, p)| (n.clone(), p.clone()))
        .collect();
    if let Some(e) = unknown_scene(&variants, &known) {
        return Err(format!("{}: {e}", l.path.display()));
    }
    let mut points = Vec::new();
    let mut taken = BTreeSet::new();
    for (scene_name, own_seed, scene) in scenes {
        for v in variants.iter().filter(|v| v.runs_on(&scene_name, &scene)) {
            let (seed_list, seed_set) = match (&v.seeds, &seeds) {
                (Some(s), _) | (None, Some(s)) => (s.clone(), true),
                (None, None) => (vec![own_seed], false),
            };
            for &seed in &seed_list {
                let mut parts = vec![scene_name.clone()];
                parts.extend(v.labels.iter().cloned());
                parts.push(format!("s{seed}"));
                let name = unique(safe_name(&parts.join("_")), &mut taken);
                let mut sets = common.clone();
                sets.extend(v.sets.iter().cloned());
                points.push(Point {
                    name,
                    scene: scene.clone(),
                    scene_name: scene_name.clone(),
                    sets,
                    seed,
                    seed_set,
                });
            }
        }
    }
    Ok(points)
}

/// A short label for an override in a point's name: stresses in kPa
/// (`39.2kPa`), the inertial number as `I1e-3`, friction as `mu0.3`,
/// anything else as the field's last name and the value (`steps3000`).
pub fn short_form(path: &str, value: &str) -> String {
    let last = path.rsplit('.').next().unwrap_or(path);
    let number = value.parse::<f64>().ok().filter(|x| x.is_finite());
    if let Some(x) = number
        && (last.contains("stress") || last.contains("pressure"))
    {
        let (scale, unit) = match x.abs() {
            a if a >= 1e6 => (1e6, "MPa"),
            a if a >= 1e3 => (1e3, "kPa"),
            _ => (1.0, "Pa"),
        };
        return format!("{}{unit}", x / scale);
    }
    let key = match last {
        "inertial_number" => "I",
        "friction" => "mu",
        "rolling_friction" => "mur",
        other => other,
    };
    format!("{key}{value}")
}

/// Letters, digits, `.`, `-` and `_` only (others become `_`), no leading
/// dot, at most 200 bytes.
pub fn safe_name(s: &str) -> String {
    let mut out: String = s
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    if out.starts_with('.') || out.is_empty() {
        out.insert(0, '_');
    }
    out.truncate(200);
    out
}

/// `name`, or `name_2`, `name_3`, … when it is taken.
fn unique(name: String, taken: &mut BTreeSet<String>) -> String {
    let mut candidate = name.clone();
    let mut k = 2;
    while taken.contains(&candidate) {
        candidate = format!("{name}_{k}");
        k += 1;
    }
    taken.insert(candidate.clone());
    candidate
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_forms_are_readable() {
        assert_eq!(short_form("protocol.confining_stress", "39200"), "39.2kPa");
        assert_eq!(short_form("protocol.confining_stress", "19600"), "19.6kPa");
        assert_eq!(short_form("protocol.inertial_number", "1e-3"), "I1e-3");
        assert_eq!(short_form("protocol.steps", "3000"), "steps3000");
        assert_eq!(safe_name("a/b c"), "a_b_c");
        assert_eq!(safe_name(".."), "_..");
    }

    fn sweep_of(text: &str) -> LoadedSweep {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/study");
        LoadedSweep {
            spec: super::super::spec::parse(text, "test.ron").unwrap(),
            path: dir.join("test.ron"),
            base_dir: dir,
        }
    }

    #[test]
    fn a_point_runs_on_its_scenes_with_its_seeds() {
        let l = sweep_of(
            r#"(scenes: ["../quick_disks_hertz.ron", "../quick_disks_linear.ron"],
                grid: {"protocol.confining_stress": [19600, 39200]}, seeds: [1],
                points: [(name: "39.2kPa", scenes: ["quick_disks_hertz"], seeds: [2, 3],
                          set: ["protocol.confining_stress=39200"])])"#,
        );
        let names: Vec<String> = expand(&l).unwrap().into_iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "quick_disks_hertz_19.6kPa_s1",
                "quick_disks_hertz_39.2kPa_s1",
                "quick_disks_hertz_39.2kPa_s2",
                "quick_disks_hertz_39.2kPa_s3",
                "quick_disks_linear_19.6kPa_s1",
                "quick_disks_linear_39.2kPa_s1",
            ]
        );
    }

    #[test]
    fn a_point_naming_an_unknown_scene_lists_the_known_ones() {
        let l = sweep_of(
            r#"(scenes: ["../quick_disks_hertz.ron"],
                points: [(name: "p", scenes: ["quick_disk_hertz"])])"#,
        );
        let e = expand(&l).unwrap_err();
        assert!(e.contains("`quick_disk_hertz`"), "{e}");
        assert!(e.contains("known: quick_disks_hertz"), "{e}");
    }

    #[test]
    fn names_are_made_unique() {
        let mut taken = BTreeSet::new();
        assert_eq!(unique("a".into(), &mut taken), "a");
        assert_eq!(unique("a".into(), &mut taken), "a_2");
        assert_eq!(unique("a".into(), &mut taken), "a_3");
    }
}
