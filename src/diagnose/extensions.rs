//! Candidate model extensions: named scene transformations with bounded parameters.
//!
//! Built in, by [`Kind`]:
//! - physical: `rolling_resistance`, `particle_shape` (slow, excluded unless asked for),
//!   `contact_law`, `contact_stiffness`, `interparticle_friction`, `wall_friction`,
//!   `initial_density`;
//! - measurement: `stress_reading` (which walls the stresses are read from);
//! - numerical: `damping`, `inertial_number` (slow), `time_step` (slow).
//!
//! Each says whether it applies to a model scene ([`Extension::applies`]): a candidate that
//! cannot change the model (porosity of a packing read from a file, rolling resistance on a
//! law without a rolling parameter, polygons for a model already polygonal) is skipped with
//! the reason, never run. Users register their own:
//!
//! ```
//! use grainbox::diagnose::{DiagnoseOptions, Extension, Param};
//!
//! let mut opts = DiagnoseOptions::default();
//! opts.extensions.register(Extension::new(
//!     "servo_gain",
//!     "gain of the lateral stress servo",
//!     vec![Param::linear("gain", 0.2, 0.9)],
//!     |scene, p| Ok(grainbox::scene::overrides::apply(scene, &format!("protocol.servo_gain={}", p[0]))?),
//! ));
//! assert!(opts.extensions.get("servo_gain").is_some());
//! ```
use std::collections::BTreeSet;
use std::sync::Arc;

use serde::Serialize;

use super::error::DiagnoseError;

use crate::scene::{ParticleSource, Protocol, Scene, ShapeSpec, StressSource, TimeStep, WallsSpec};
use crate::shape::OverlapMeasure;

/// Polygon overlap measure of the shapes `particle_shape` makes. The one place it is named:
/// switching the diagnosis to another measure (e.g. an energy-conserving one) is this line.
/// `scenes/diagnose_truth_hexagons.ron` writes the same name (a scene cannot use a const);
/// the hidden-shape test in `tests/diagnose.rs` sets its polygons to this const anyway, so
/// truth and candidate cannot drift apart.
pub const SHAPE_OVERLAP: OverlapMeasure = OverlapMeasure::Winkler;

/// A bounded parameter of an extension.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Param {
    pub name: String,
    pub lo: f64,
    pub hi: f64,
    /// Search in log space (multipliers, stiffnesses).
    pub log: bool,
    /// Integer values only (polygon sides).
    pub integer: bool,
}

impl Param {
    pub fn linear(name: &str, lo: f64, hi: f64) -> Self {
        Param {
            name: name.into(),
            lo,
            hi,
            log: false,
            integer: false,
        }
    }
    pub fn log(name: &str, lo: f64, hi: f64) -> Self {
        Param {
            log: true,
            ..Param::linear(name, lo, hi)
        }
    }
    pub fn integer(name: &str, lo: f64, hi: f64) -> Self {
        Param {
            integer: true,
            ..Param::linear(name, lo, hi)
        }
    }
    /// Value at the unit coordinate u ∈ [0, 1].
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        let v = if self.log {
            (self.lo.ln() + u * (self.hi.ln() - self.lo.ln())).exp()
        } else {
            self.lo + u * (self.hi - self.lo)
        };
        if self.integer { v.round() } else { v }
    }
    /// Unit coordinate of a value.
    pub fn unit(&self, v: f64) -> f64 {
        let u = if self.log {
            (v.ln() - self.lo.ln()) / (self.hi.ln() - self.lo.ln())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        u.clamp(0.0, 1.0)
    }
}

type ApplyFn = dyn Fn(&Scene, &[f64]) -> Result<Scene, String> + Send + Sync;
type AppliesFn = dyn Fn(&Scene) -> Result<(), String> + Send + Sync;

/// What a candidate changes: the physics of the material, how the numbers are read from the
/// simulation, or the numerics of the simulation. A numerical candidate that explains the
/// misfit says the model is not converged, not what the material lacks: the diagnosis then
/// checks the convergence instead of recommending it.
#[derive(Clone, Copy, Debug, Serialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Physical,
    Measurement,
    Numerical,
}

impl Kind {
    /// The word the report uses.
    pub fn label(self) -> &'static str {
        match self {
            Kind::Physical => "physical",
            Kind::Measurement => "measurement",
            Kind::Numerical => "numerical",
        }
    }
}

/// A candidate extension: a transformation of the model scene with bounded parameters.
#[derive(Clone)]
pub struct Extension {
    pub name: String,
    pub description: String,
    pub params: Vec<Param>,
    /// Slow to run (excluded from the default candidates).
    pub slow: bool,
    /// Physical, measurement or numerical (physical unless said).
    pub kind: Kind,
    apply: Arc<ApplyFn>,
    applies: Arc<AppliesFn>,
}

impl std::fmt::Debug for Extension {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Extension")
            .field("name", &self.name)
            .field("params", &self.params)
            .field("slow", &self.slow)
            .field("kind", &self.kind)
            .finish()
    }
}

impl Extension {
    pub fn new(
        name: &str,
        description: &str,
        params: Vec<Param>,
        apply: impl Fn(&Scene, &[f64]) -> Result<Scene, String> + Send + Sync + 'static,
    ) -> Self {
        Extension {
            name: name.into(),
            description: description.into(),
            params,
            slow: false,
            kind: Kind::Physical,
            apply: Arc::new(apply),
            applies: Arc::new(|_| Ok(())),
        }
    }
    /// Mark as slow (left out of the default candidate list).
    pub fn slow(mut self) -> Self {
        self.slow = true;
        self
    }
    /// Set its kind (physical by default).
    pub fn kind(mut self, kind: Kind) -> Self {
        self.kind = kind;
        self
    }
    /// The condition under which it applies to a model scene (`Err` with the one-line reason
    /// when it does not); without one it applies to every scene.
    pub fn applies_when(
        mut self,
        f: impl Fn(&Scene) -> Result<(), String> + Send + Sync + 'static,
    ) -> Self {
        self.applies = Arc::new(f);
        self
    }
    /// Whether it can change `scene`: `Err` with the reason when it cannot.
    pub fn applies(&self, scene: &Scene) -> Result<(), String> {
        (self.applies)(scene)
    }
    /// The scene with this extension at parameter values `p`.
    pub fn apply(&self, scene: &Scene, p: &[f64]) -> Result<Scene, DiagnoseError> {
        if p.len() != self.params.len() {
            return Err(DiagnoseError::ParameterCount {
                name: self.name.clone(),
                expected: self.params.len(),
                got: p.len(),
            });
        }
        (self.apply)(scene, p).map_err(|message| DiagnoseError::Extension {
            name: self.name.clone(),
            message,
        })
    }
}

/// The registered extensions, in registration order.
#[derive(Clone, Debug)]
pub struct ExtensionRegistry {
    list: Vec<Extension>,
}

impl Default for ExtensionRegistry {
    fn default() -> Self {
        let mut r = ExtensionRegistry { list: Vec::new() };
        for e in builtins() {
            r.register(e);
        }
        r
    }
}

impl ExtensionRegistry {
    /// An empty registry.
    pub fn empty() -> Self {
        ExtensionRegistry { list: Vec::new() }
    }
    /// Add (or replace by name) an extension.
    pub fn register(&mut self, e: Extension) {
        if let Some(old) = self.list.iter_mut().find(|x| x.name == e.name) {
            *old = e;
        } else {
            self.list.push(e);
        }
    }
    pub fn get(&self, name: &str) -> Option<&Extension> {
        self.list.iter().find(|e| e.name == name)
    }
    pub fn names(&self) -> Vec<String> {
        self.list.iter().map(|e| e.name.clone()).collect()
    }
    pub fn all(&self) -> &[Extension] {
        &self.list
    }
    /// The extensions named (error listing the known ones on an unknown name), or every
    /// non-slow one (and the slow ones too with `include_slow`).
    pub fn select(
        &self,
        names: Option<&[String]>,
        include_slow: bool,
    ) -> Result<Vec<Extension>, DiagnoseError> {
        match names {
            Some(ns) => ns
                .iter()
                .map(|n| {
                    self.get(n)
                        .cloned()
                        .ok_or_else(|| DiagnoseError::UnknownCandidate {
                            name: n.clone(),
                            known: self.names(),
                        })
                })
                .collect(),
            None => Ok(self
                .list
                .iter()
                .filter(|e| include_slow || !e.slow)
                .cloned()
                .collect()),
        }
    }
}

/// Materials of the particles and of the walls.
fn material_roles(scene: &Scene) -> (BTreeSet<String>, BTreeSet<String>) {
    let mut particles = BTreeSet::new();
    match &scene.particles {
        ParticleSource::List(l) => particles.extend(l.iter().map(|p| p.material.clone())),
        ParticleSource::Packing { material, .. } => {
            particles.insert(material.clone());
        }
        ParticleSource::Generate(g) => {
            particles.extend(g.species.iter().map(|s| s.material.clone()))
        }
    }
    let mut walls = BTreeSet::new();
    match &scene.walls {
        WallsSpec::Box(b) => {
            walls.insert(b.material.clone());
            for w in [&b.left, &b.right, &b.bottom, &b.top].into_iter().flatten() {
                walls.insert(w.clone());
            }
        }
        WallsSpec::List(l) => walls.extend(l.iter().map(|w| w.material.clone())),
    }
    (particles, walls)
}

/// Indices of the particle–particle interactions and of the particle–wall ones.
fn interaction_roles(scene: &Scene) -> (Vec<usize>, Vec<usize>) {
    let (p, w) = material_roles(scene);
    let is_p = |m: &str| p.contains(m) && !w.contains(m);
    let (mut pp, mut pw) = (Vec::new(), Vec::new());
    for (i, it) in scene.interactions.iter().enumerate() {
        if is_p(&it.materials.0) && is_p(&it.materials.1) {
            pp.push(i);
        } else if w.contains(&it.materials.0) || w.contains(&it.materials.1) {
            pw.push(i);
        }
    }
    (pp, pw)
}

fn set_rolling(scene: &mut Scene, i: usize, mu_r: f64) -> Result<(), String> {
    let it = &mut scene.interactions[i];
    match it.law.as_str() {
        "linear" | "rolling_linear" => {
            it.law = "rolling_linear".into();
            it.params.insert("rolling_friction".into(), mu_r);
        }
        "hertz_mindlin" => {
            it.params.insert("rolling_friction".into(), mu_r);
        }
        other => {
            return Err(format!(
                "law `{other}` has no known rolling-resistance parameter"
            ));
        }
    }
    Ok(())
}

fn scale_stiffness(scene: &mut Scene, i: usize, s: f64) -> Result<(), String> {
    let it = &mut scene.interactions[i];
    let key = match it.law.as_str() {
        "linear" | "rolling_linear" if it.params.contains_key("kn") => "kn",
        "linear" | "rolling_linear" => "emod",
        "hertz_mindlin" => "shear_modulus",
        other => return Err(format!("law `{other}` has no known stiffness parameter")),
    };
    let v = it
        .params
        .get(key)
        .copied()
        .ok_or_else(|| format!("interaction {i} has no `{key}`"))?;
    it.params.insert(key.into(), v * s);
    Ok(())
}

/// Mean particle radius (species weighted equally) and the confining stress, for the contact
/// law switch's stiffness matching.
fn typical_contact(scene: &Scene) -> (f64, f64) {
    let r = match &scene.particles {
        ParticleSource::Generate(g) => {
            let rs: Vec<f64> = g
                .species
                .iter()
                .map(|s| match &s.shape {
                    ShapeSpec::Disk { radius } => *radius,
                    ShapeSpec::Regular {
                        inscribed_radius, ..
                    } => *inscribed_radius,
                    ShapeSpec::Vertices(v) => v
                        .iter()
                        .map(|p| (p.0 * p.0 + p.1 * p.1).sqrt())
                        .fold(0.0, f64::max),
                })
                .collect();
            rs.iter().sum::<f64>() / rs.len().max(1) as f64
        }
        ParticleSource::List(l) => {
            let rs: Vec<f64> = l
                .iter()
                .filter_map(|p| match p.shape {
                    ShapeSpec::Disk { radius } => Some(radius),
                    ShapeSpec::Regular {
                        inscribed_radius, ..
                    } => Some(inscribed_radius),
                    _ => None,
                })
                .collect();
            rs.iter().sum::<f64>() / rs.len().max(1) as f64
        }
        ParticleSource::Packing { .. } => 0.004,
    };
    let s3 = match &scene.protocol {
        Protocol::Biaxial(b) => b.confining_stress,
        _ => 4e4,
    };
    (if r > 0.0 { r } else { 0.004 }, s3)
}

/// linear ↔ hertz_mindlin with matched stiffness: the Hertz tangent stiffness
/// 1.5·hn^(2/3)·Fn^(1/3), hn = 2G√(2R)/(3(1−ν)), equals the linear kn = E*·t of two equal
/// disks at the typical contact force Fn = σ3·2R·t.
fn switch_law(scene: &mut Scene, i: usize) -> Result<(), String> {
    let (r, s3) = typical_contact(scene);
    let t = scene.thickness;
    let fnc = s3 * 2.0 * r * t;
    let nu = 0.3;
    let it = &mut scene.interactions[i];
    let keep = |it: &crate::scene::InteractionSpec, k: &str| it.params.get(k).copied();
    match it.law.as_str() {
        "linear" | "rolling_linear" => {
            let kn = match keep(it, "kn") {
                Some(k) => k,
                None => keep(it, "emod").ok_or("linear law without `emod`")? * t,
            };
            let hn = (kn / (1.5 * fnc.cbrt())).powf(1.5);
            let g = hn * 3.0 * (1.0 - nu) / (2.0 * (2.0 * r).sqrt());
            let mut p = crate::law::LawParams::new();
            p.insert("shear_modulus".into(), g);
            p.insert("poisson".into(), nu);
            for k in [
                "friction",
                "rolling_friction",
                "normal_damping",
                "shear_damping",
            ] {
                if let Some(v) = keep(it, k) {
                    p.insert(k.into(), v);
                }
            }
            it.law = "hertz_mindlin".into();
            it.params = p;
        }
        "hertz_mindlin" => {
            let g = keep(it, "shear_modulus").ok_or("hertz_mindlin without `shear_modulus`")?;
            let nu = keep(it, "poisson").unwrap_or(0.3);
            let hn = 2.0 * g * (2.0 * r).sqrt() / (3.0 * (1.0 - nu));
            let kn = 1.5 * hn.powf(2.0 / 3.0) * fnc.cbrt();
            let mut p = crate::law::LawParams::new();
            p.insert("emod".into(), kn / t);
            p.insert("kratio".into(), 2.0);
            for k in ["friction", "normal_damping", "shear_damping"] {
                if let Some(v) = keep(it, k) {
                    p.insert(k.into(), v);
                }
            }
            let mu_r = keep(it, "rolling_friction").unwrap_or(0.0);
            if mu_r > 0.0 {
                p.insert("rolling_friction".into(), mu_r);
                it.law = "rolling_linear".into();
            } else {
                it.law = "linear".into();
            }
            it.params = p;
        }
        other => {
            return Err(format!(
                "cannot switch law `{other}` (linear ↔ hertz_mindlin only)"
            ));
        }
    }
    Ok(())
}

/// Bounds of the `contact_stiffness` scale.
pub const STIFFNESS_LO: f64 = 0.25;
pub const STIFFNESS_HI: f64 = 4.0;

fn all_interactions(scene: &Scene) -> Vec<usize> {
    (0..scene.interactions.len()).collect()
}

/// The built-in extensions.
pub fn builtins() -> Vec<Extension> {
    vec![
        Extension::new(
            "rolling_resistance",
            "rolling resistance μr on the particle–particle laws (linear → rolling_linear; hertz_mindlin rolling_friction)",
            vec![Param::linear("rolling_friction", 0.0, 0.5)],
            with_rolling,
        )
        .applies_when(rolling_applies),
        Extension::new(
            "particle_shape",
            "regular polygons instead of disks (Disk(radius) → Regular(sides, inscribed_radius = radius)); slow: polygon packings cost several times more per step",
            vec![Param::integer("sides", 4.0, 8.0)],
            with_polygons,
        )
        .slow()
        .applies_when(shape_applies),
        Extension::new(
            "contact_law",
            "switch linear ↔ hertz_mindlin, stiffness matched at the typical contact force σ3·2R·t (no parameter)",
            vec![],
            |s, _| {
                let mut s = s.clone();
                for i in all_interactions(&s) {
                    switch_law(&mut s, i)?;
                }
                Ok(s)
            },
        )
        .applies_when(|s| known_laws(s, &["linear", "rolling_linear", "hertz_mindlin"], "no linear ↔ hertz_mindlin switch")),
        Extension::new(
            "contact_stiffness",
            "scale of every contact stiffness (linear emod or kn, hertz_mindlin shear_modulus)",
            vec![Param::log("stiffness_scale", STIFFNESS_LO, STIFFNESS_HI)],
            |s, p| {
                let mut s = s.clone();
                for i in all_interactions(&s) {
                    scale_stiffness(&mut s, i, p[0])?;
                }
                Ok(s)
            },
        )
        .applies_when(|s| known_laws(s, &["linear", "rolling_linear", "hertz_mindlin"], "no known stiffness parameter")),
        Extension::new(
            "interparticle_friction",
            "Coulomb friction μ between particles",
            vec![Param::linear("friction", 0.05, 0.8)],
            |s, p| set_friction(s, false, p[0]),
        )
        .applies_when(|s| friction_applies(s, false)),
        Extension::new(
            "wall_friction",
            "Coulomb friction μ between particles and walls",
            vec![Param::linear("wall_friction", 0.0, 0.8)],
            |s, p| set_friction(s, true, p[0]),
        )
        .applies_when(|s| friction_applies(s, true)),
        Extension::new(
            "stress_reading",
            "which walls σ1 and σ3 are read from (a convention of the measurement, not of the physics): 0 Apparatus (axial = mean of top and bottom, lateral = right), 1 MovingWalls (top, right), 2 AllWalls (means of opposite walls)",
            vec![Param::integer("stress_source", 0.0, 2.0)],
            with_stress_reading,
        )
        .kind(Kind::Measurement)
        .applies_when(biaxial_applies),
        Extension::new(
            "damping",
            "Cundall local damping coefficient α",
            vec![Param::linear("local_damping", 0.02, 0.8)],
            |s, p| {
                let mut s = s.clone();
                s.damping.local = p[0];
                Ok(s)
            },
        )
        .kind(Kind::Numerical),
        Extension::new(
            "inertial_number",
            "inertial number I of the shear (the strain rate); slow: a run costs ∝ 1/I",
            vec![Param::log("inertial_number", 2.5e-4, 4e-3)],
            with_inertial_number,
        )
        .kind(Kind::Numerical)
        .slow()
        .applies_when(inertial_applies),
        Extension::new(
            "time_step",
            "scale of the time step (Auto safety factor or Fixed step); slow: a run costs ∝ 1/scale",
            vec![Param::log("time_step_scale", 0.25, 1.5)],
            with_time_step,
        )
        .kind(Kind::Numerical)
        .slow(),
        Extension::new(
            "initial_density",
            "target porosity of the generated sample",
            vec![Param::linear("porosity", 0.11, 0.23)],
            with_porosity,
        )
        .applies_when(porosity_applies),
    ]
}

/// The readings `stress_reading` tries, by its parameter's value.
pub const STRESS_READINGS: [StressSource; 3] = [
    StressSource::Apparatus,
    StressSource::MovingWalls,
    StressSource::AllWalls,
];

/// `stress_reading`: the biaxial test's stresses read as `STRESS_READINGS[p[0]]`. The
/// simulation is the same; only the reported σ1 and σ3 change.
fn with_stress_reading(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    let mut s = s.clone();
    let Protocol::Biaxial(b) = &mut s.protocol else {
        return Err("stress_reading needs a Biaxial protocol".into());
    };
    let k = p[0].round();
    b.stress_source = *STRESS_READINGS
        .get(k as usize)
        .filter(|_| k >= 0.0)
        .ok_or_else(|| format!("stress_source index {k} outside 0..=2"))?;
    Ok(s)
}

/// `rolling_resistance`: rolling friction `p[0]` on every particle–particle law.
fn with_rolling(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    let mut s = s.clone();
    let (pp, _) = interaction_roles(&s);
    if pp.is_empty() {
        return Err("no particle–particle interaction".into());
    }
    for i in pp {
        set_rolling(&mut s, i, p[0])?;
    }
    Ok(s)
}

/// `particle_shape`: every generated disk species as a regular polygon of `p[0]` sides.
fn with_polygons(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    let mut s = s.clone();
    let sides = p[0].round().max(3.0) as usize;
    let ParticleSource::Generate(g) = &mut s.particles else {
        return Err("needs generated particles (Generate species)".into());
    };
    let mut changed = false;
    for sp in &mut g.species {
        if let ShapeSpec::Disk { radius } = sp.shape {
            // Through serde so that optional fields of `Regular` keep their
            // scene defaults.
            sp.shape = serde_json::from_value(serde_json::json!({
                "Regular": {"sides": sides, "inscribed_radius": radius, "overlap": SHAPE_OVERLAP}
            }))
            .map_err(|e| format!("cannot build a Regular shape: {e}"))?;
            changed = true;
        }
    }
    if !changed {
        return Err("no Disk species to replace".into());
    }
    Ok(s)
}

/// `initial_density`: the generated sample's target porosity `p[0]`.
fn with_porosity(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    let mut s = s.clone();
    let ParticleSource::Generate(g) = &mut s.particles else {
        return Err("needs generated particles (Generate)".into());
    };
    g.porosity = p[0];
    Ok(s)
}

/// The scene with Coulomb friction `mu` on every particle–particle law
/// (`walls` false) or every particle–wall law (`walls` true).
fn set_friction(s: &Scene, walls: bool, mu: f64) -> Result<Scene, String> {
    let mut s = s.clone();
    let (pp, pw) = interaction_roles(&s);
    let (list, what) = if walls {
        (pw, "particle–wall")
    } else {
        (pp, "particle–particle")
    };
    if list.is_empty() {
        return Err(format!("no {what} interaction"));
    }
    for i in list {
        s.interactions[i].params.insert("friction".into(), mu);
    }
    Ok(s)
}

/// `inertial_number`: the biaxial shear at inertial number `p[0]`.
fn with_inertial_number(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    inertial_applies(s)?;
    let mut s = s.clone();
    if let Protocol::Biaxial(b) = &mut s.protocol {
        b.inertial_number = Some(p[0]);
    }
    Ok(s)
}

/// `time_step`: the time step scaled by `p[0]` (the Auto safety factor, capped at 1, or the
/// Fixed step).
fn with_time_step(s: &Scene, p: &[f64]) -> Result<Scene, String> {
    let mut s = s.clone();
    s.time_step = match s.time_step {
        TimeStep::Auto { safety } => TimeStep::Auto {
            safety: (safety * p[0]).min(1.0),
        },
        TimeStep::Fixed(dt) => TimeStep::Fixed(dt * p[0]),
    };
    Ok(s)
}

/// Every interaction's law is one of `laws` (else `what` for the first that is not).
fn known_laws(s: &Scene, laws: &[&str], what: &str) -> Result<(), String> {
    match s
        .interactions
        .iter()
        .find(|i| !laws.contains(&i.law.as_str()))
    {
        Some(i) => Err(format!("law `{}`: {what}", i.law)),
        None => Ok(()),
    }
}

/// Rolling resistance needs particle–particle laws with a known rolling parameter.
fn rolling_applies(s: &Scene) -> Result<(), String> {
    let (pp, _) = interaction_roles(s);
    if pp.is_empty() {
        return Err("no particle–particle interaction".into());
    }
    for i in pp {
        let law = &s.interactions[i].law;
        if !["linear", "rolling_linear", "hertz_mindlin"].contains(&law.as_str()) {
            return Err(format!("law `{law}` has no rolling-resistance parameter"));
        }
    }
    Ok(())
}

/// Polygons replace generated disk species only.
fn shape_applies(s: &Scene) -> Result<(), String> {
    match &s.particles {
        ParticleSource::Generate(g)
            if g.species
                .iter()
                .any(|sp| matches!(sp.shape, ShapeSpec::Disk { .. })) =>
        {
            Ok(())
        }
        ParticleSource::Generate(_) => {
            Err("the model's particles are polygons already (no Disk species)".into())
        }
        ParticleSource::Packing { file, .. } => Err(format!(
            "the particles are read from the packing file `{file}`, not generated"
        )),
        ParticleSource::List(_) => {
            Err("the particles are listed in the scene, not generated".into())
        }
    }
}

/// A target porosity needs a generated sample.
fn porosity_applies(s: &Scene) -> Result<(), String> {
    match &s.particles {
        ParticleSource::Generate(_) => Ok(()),
        ParticleSource::Packing { file, .. } => Err(format!(
            "the particles are read from the packing file `{file}`: its porosity is fixed"
        )),
        ParticleSource::List(_) => {
            Err("the particles are listed in the scene: their porosity is fixed".into())
        }
    }
}

/// Friction needs particle–particle (`walls` false) or particle–wall interactions.
fn friction_applies(s: &Scene, walls: bool) -> Result<(), String> {
    let (pp, pw) = interaction_roles(s);
    match (walls, pp.is_empty(), pw.is_empty()) {
        (false, true, _) => Err("no particle–particle interaction".into()),
        (true, _, true) => Err("no particle–wall interaction".into()),
        _ => Ok(()),
    }
}

fn biaxial_applies(s: &Scene) -> Result<(), String> {
    match s.protocol {
        Protocol::Biaxial(_) => Ok(()),
        _ => Err("needs a Biaxial protocol".into()),
    }
}

/// The inertial number sets the shear rate unless `strain_rate` is given.
fn inertial_applies(s: &Scene) -> Result<(), String> {
    match &s.protocol {
        Protocol::Biaxial(b) if b.strain_rate.is_none() => Ok(()),
        Protocol::Biaxial(_) => {
            Err("the shear rate is set by protocol.strain_rate, not an inertial number".into())
        }
        _ => Err("needs a Biaxial protocol".into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> Scene {
        crate::scene::parse(include_str!("../../scenes/diagnose_model.ron"), "model")
            .expect("the model scene parses")
    }

    fn reason(name: &str, s: &Scene) -> Result<(), String> {
        ExtensionRegistry::default().get(name).unwrap().applies(s)
    }

    #[test]
    fn every_builtin_applies_to_the_disk_model() {
        let s = model();
        for e in ExtensionRegistry::default().all() {
            e.applies(&s).unwrap_or_else(|r| panic!("{}: {r}", e.name));
        }
    }

    #[test]
    fn candidates_that_cannot_change_the_model_say_why() {
        let mut s = model();
        s.particles = ParticleSource::Packing {
            file: "grid.csv".into(),
            material: "aluminium".into(),
            size_split: None,
        };
        let e = reason("initial_density", &s).unwrap_err();
        assert!(e.contains("packing file `grid.csv`"), "{e}");
        assert!(
            reason("particle_shape", &s)
                .unwrap_err()
                .contains("packing")
        );
        let hex = crate::scene::parse(
            include_str!("../../scenes/diagnose_truth_hexagons.ron"),
            "hexagons",
        )
        .unwrap();
        let e = reason("particle_shape", &hex).unwrap_err();
        assert!(e.contains("polygons already"), "{e}");
        let mut s = model();
        s.interactions[0].law = "my_law".into();
        let e = reason("rolling_resistance", &s).unwrap_err();
        assert!(e.contains("`my_law` has no rolling"), "{e}");
        assert!(reason("contact_law", &s).is_err());
        assert!(reason("contact_stiffness", &s).is_err());
        let mut s = model();
        if let Protocol::Biaxial(b) = &mut s.protocol {
            b.strain_rate = Some(0.1);
        }
        assert!(
            reason("inertial_number", &s)
                .unwrap_err()
                .contains("strain_rate")
        );
    }

    #[test]
    fn candidates_carry_their_kind() {
        let r = ExtensionRegistry::default();
        let kind = |n: &str| r.get(n).unwrap().kind;
        assert_eq!(kind("wall_friction"), Kind::Physical);
        assert_eq!(kind("initial_density"), Kind::Physical);
        assert_eq!(kind("stress_reading"), Kind::Measurement);
        for n in ["damping", "inertial_number", "time_step"] {
            assert_eq!(kind(n), Kind::Numerical, "{n}");
        }
        assert!(r.get("inertial_number").unwrap().slow && r.get("time_step").unwrap().slow);
        let s = model();
        let t = r.get("time_step").unwrap().apply(&s, &[0.5]).unwrap();
        assert_eq!(t.time_step, TimeStep::Auto { safety: 0.1 });
    }
}
