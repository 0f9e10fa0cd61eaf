//! Physical and referential checks of a scene; each error names its field.
//! One check per part of the scene, in the order the scene gives them;
//! every problem is reported, not only the first.
use super::error::{Bound, NameKind, SceneError, ValidationErrors};
use super::schema::*;
use crate::core::SimSet;
use crate::registry::Registry;

/// Every problem found, each naming its field.
pub fn validate(scene: &Scene, registry: &Registry) -> Result<(), ValidationErrors> {
    let mut c = Checks {
        errs: Vec::new(),
        materials: scene.materials.iter().map(|m| m.name.as_str()).collect(),
    };
    c.positive("thickness", scene.thickness);
    c.materials(scene);
    c.interactions(scene, registry);
    c.particles(scene);
    c.walls(&scene.walls);
    c.damping_and_time_step(scene);
    c.protocol(scene, registry);
    c.output_and_schedule(scene);
    c.systems(scene, registry);
    if c.errs.is_empty() {
        Ok(())
    } else {
        Err(ValidationErrors(c.errs))
    }
}

/// The stage a scene names at `field`.
pub fn stage_of(field: &str, name: &str) -> Result<SimSet, SceneError> {
    SimSet::from_name(name).map_err(|_| SceneError::UnknownName {
        field: field.to_string(),
        kind: NameKind::Stage,
        name: name.to_string(),
        known: SimSet::ALL.iter().map(|s| s.name().to_string()).collect(),
    })
}

/// The problems found so far, and the scene's material names.
struct Checks<'a> {
    errs: Vec<SceneError>,
    materials: Vec<&'a str>,
}

impl Checks<'_> {
    fn push(&mut self, e: SceneError) {
        self.errs.push(e);
    }

    fn invalid(&mut self, field: impl Into<String>, message: impl Into<String>) {
        self.push(SceneError::invalid(field, message));
    }

    /// `value` must satisfy `ok`; else out of `bound`.
    fn within(&mut self, field: impl Into<String>, value: f64, ok: bool, bound: Bound) {
        if !ok {
            self.push(SceneError::out_of_range(field, value, bound));
        }
    }

    /// `value` must be finite and > 0.
    fn positive(&mut self, field: impl Into<String>, value: f64) {
        self.within(
            field,
            value,
            value.is_finite() && value > 0.0,
            Bound::Above(0.0),
        );
    }

    fn known_material(&mut self, field: impl Into<String>, name: &str) {
        if !self.materials.contains(&name) {
            let known = self.materials.iter().map(|s| s.to_string()).collect();
            self.push(SceneError::UnknownName {
                field: field.into(),
                kind: NameKind::Material,
                name: name.to_string(),
                known,
            });
        }
    }

    fn shape(&mut self, field: String, s: &ShapeSpec) {
        if let Err(source) = super::shape_of(s) {
            self.push(SceneError::Shape { field, source });
        }
    }

    fn materials(&mut self, scene: &Scene) {
        if scene.materials.is_empty() {
            self.invalid("materials", "at least one material is needed");
        }
        for (i, m) in scene.materials.iter().enumerate() {
            self.positive(format!("materials[{i}].density"), m.density);
            if self.materials.iter().filter(|n| **n == m.name).count() > 1 {
                self.push(SceneError::Duplicate {
                    field: format!("materials[{i}].name"),
                    name: m.name.clone(),
                });
            }
        }
    }

    /// Known materials and laws; each pair of materials that can meet
    /// needs exactly one law.
    fn interactions(&mut self, scene: &Scene, registry: &Registry) {
        for (i, it) in scene.interactions.iter().enumerate() {
            self.known_material(format!("interactions[{i}].materials.0"), &it.materials.0);
            self.known_material(format!("interactions[{i}].materials.1"), &it.materials.1);
            if let Err(e) = registry.laws.build(&it.law, &it.params) {
                let field = format!("interactions[{i}].law");
                self.push(match e {
                    crate::registry::RegistryError::Unknown { kind, name, known } => {
                        SceneError::UnknownName {
                            field,
                            kind,
                            name,
                            known,
                        }
                    }
                    e => SceneError::invalid(field, e.to_string()),
                });
            }
        }
        let names = self.materials.clone();
        for a in &names {
            for b in &names {
                if a > b {
                    continue;
                }
                let n = scene
                    .interactions
                    .iter()
                    .filter(|it| {
                        (it.materials.0 == *a && it.materials.1 == *b)
                            || (it.materials.0 == *b && it.materials.1 == *a)
                    })
                    .count();
                if n > 1 {
                    self.invalid(
                        "interactions",
                        format!("materials ({a}, {b}) have {n} laws; give one"),
                    );
                }
            }
        }
    }

    fn particles(&mut self, scene: &Scene) {
        match &scene.particles {
            ParticleSource::List(list) => {
                if list.is_empty() {
                    self.invalid("particles", "the list is empty");
                }
                for (i, p) in list.iter().enumerate() {
                    self.shape(format!("particles[{i}].shape"), &p.shape);
                    self.known_material(format!("particles[{i}].material"), &p.material);
                    if !(p.pos.0.is_finite() && p.pos.1.is_finite()) {
                        self.invalid(format!("particles[{i}].pos"), "must be finite");
                    }
                }
            }
            ParticleSource::Packing { file, material, .. } => {
                self.known_material("particles.material", material);
                if file.trim().is_empty() {
                    self.invalid("particles.file", "empty path");
                }
            }
            ParticleSource::Generate(g) => self.generate(g, &scene.walls),
        }
    }

    fn generate(&mut self, g: &GenerateSpec, walls: &WallsSpec) {
        if g.species.is_empty() {
            self.invalid("particles.species", "at least one species is needed");
        }
        let total: f64 = g.species.iter().map(|s| s.mass_fraction).sum();
        for (i, s) in g.species.iter().enumerate() {
            self.shape(format!("particles.species[{i}].shape"), &s.shape);
            self.known_material(format!("particles.species[{i}].material"), &s.material);
            self.positive(
                format!("particles.species[{i}].mass_fraction"),
                s.mass_fraction,
            );
        }
        if (total - 1.0).abs() > 1e-6 && !g.species.is_empty() {
            self.invalid(
                "particles.species",
                format!("mass fractions sum to {total}, not 1"),
            );
        }
        let (n, k) = (g.porosity, g.initial_scale);
        self.within(
            "particles.porosity",
            n,
            n > 0.0 && n < 1.0,
            Bound::open(0.0, 1.0),
        );
        self.within(
            "particles.initial_scale",
            k,
            k > 0.0 && k <= 1.0,
            Bound::open_closed(0.0, 1.0),
        );
        if !matches!(walls, WallsSpec::Box(_)) {
            self.invalid("particles", "Generate needs walls: Box(...) to fill");
        }
    }

    fn walls(&mut self, walls: &WallsSpec) {
        match walls {
            WallsSpec::Box(b) => {
                self.positive("walls.width", b.width);
                self.positive("walls.height", b.height);
                self.known_material("walls.material", &b.material);
                for (side, m) in [
                    ("left", &b.left),
                    ("right", &b.right),
                    ("bottom", &b.bottom),
                    ("top", &b.top),
                ] {
                    if let Some(m) = m {
                        self.known_material(format!("walls.{side}"), m);
                    }
                }
            }
            WallsSpec::List(list) => self.wall_list(list),
        }
    }

    fn wall_list(&mut self, list: &[WallSpec]) {
        for (i, w) in list.iter().enumerate() {
            self.known_material(format!("walls[{i}].material"), &w.material);
            let (nx, ny) = w.normal;
            if !((nx * nx + ny * ny) > 0.0) || !nx.is_finite() || !ny.is_finite() {
                self.invalid(format!("walls[{i}].normal"), "must be a non-zero vector");
            }
            self.positive(format!("walls[{i}].length"), w.length);
            self.drive(&format!("walls[{i}].drive"), &w.drive);
        }
        if list.len() >= 2 {
            let n = list.len() as f64;
            let cx = list.iter().map(|w| w.center.0).sum::<f64>() / n;
            let cy = list.iter().map(|w| w.center.1).sum::<f64>() / n;
            for (i, w) in list.iter().enumerate() {
                let len = (w.normal.0.hypot(w.normal.1)).max(1e-300);
                let d = ((cx - w.center.0) * w.normal.0 + (cy - w.center.1) * w.normal.1) / len;
                if d < 0.0 {
                    self.invalid(
                        format!("walls[{i}].normal"),
                        format!(
                            "the walls do not enclose anything (wall `{}` faces away from the others)",
                            w.name
                        ),
                    );
                }
            }
        }
    }

    fn drive(&mut self, field: &str, d: &DriveSpec) {
        if let DriveSpec::Servo {
            stress,
            gain,
            max_speed,
        } = *d
        {
            self.within(
                format!("{field}.stress"),
                stress,
                stress >= 0.0 && stress.is_finite(),
                Bound::AtLeast(0.0),
            );
            self.within(
                format!("{field}.gain"),
                gain,
                gain > 0.0 && gain <= 1.0,
                Bound::open_closed(0.0, 1.0),
            );
            self.within(
                format!("{field}.max_speed"),
                max_speed,
                max_speed > 0.0,
                Bound::Above(0.0),
            );
        }
    }

    fn damping_and_time_step(&mut self, scene: &Scene) {
        let a = scene.damping.local;
        self.within(
            "damping.local",
            a,
            (0.0..1.0).contains(&a),
            Bound::closed_open(0.0, 1.0),
        );
        match scene.time_step {
            TimeStep::Auto { safety } => self.within(
                "time_step.safety",
                safety,
                safety > 0.0 && safety <= 1.0,
                Bound::open_closed(0.0, 1.0),
            ),
            TimeStep::Fixed(dt) => self.positive("time_step", dt),
        }
    }

    fn protocol(&mut self, scene: &Scene, registry: &Registry) {
        match &scene.protocol {
            Protocol::Run { steps, duration } => {
                if steps.is_none() && duration.is_none() {
                    self.invalid("protocol", "Run needs `steps` or `duration`");
                }
                if let Some(d) = *duration {
                    self.within("protocol.duration", d, d > 0.0, Bound::Above(0.0));
                }
            }
            Protocol::Biaxial(b) => self.biaxial(b, &scene.walls),
            Protocol::Named { name, params } => {
                if let Err(e) = registry.protocols.build(name, params) {
                    self.push(match e {
                        crate::registry::RegistryError::Unknown { kind, name, known } => {
                            SceneError::UnknownName {
                                field: "protocol.name".into(),
                                kind,
                                name,
                                known,
                            }
                        }
                        e => SceneError::invalid("protocol.params", e.to_string()),
                    });
                }
            }
        }
    }

    fn biaxial(&mut self, b: &BiaxialSpec, walls: &WallsSpec) {
        self.positive("protocol.confining_stress", b.confining_stress);
        let e = b.target_deviatoric_strain;
        self.within(
            "protocol.target_deviatoric_strain",
            e,
            e > 0.0 && e < 1.0,
            Bound::open(0.0, 1.0),
        );
        if let Some(i) = b.inertial_number {
            self.within("protocol.inertial_number", i, i > 0.0, Bound::Above(0.0));
        }
        if let Some(r) = b.strain_rate {
            self.within("protocol.strain_rate", r, r > 0.0, Bound::Above(0.0));
        }
        if b.inertial_number.is_none() && b.strain_rate.is_none() {
            self.invalid("protocol", "give `inertial_number` or `strain_rate`");
        }
        let g = b.servo_gain;
        self.within(
            "protocol.servo_gain",
            g,
            g > 0.0 && g <= 1.0,
            Bound::open_closed(0.0, 1.0),
        );
        let f = b.generation_friction;
        self.within(
            "protocol.generation_friction",
            f,
            f >= 0.0 || f.is_nan(),
            Bound::AtLeast(0.0),
        );
        if !matches!(walls, WallsSpec::Box(_)) {
            self.invalid("protocol", "Biaxial needs walls: Box(...)");
        }
    }

    fn output_and_schedule(&mut self, scene: &Scene) {
        if scene.output.history_every == 0 {
            self.invalid("output.history_every", "must be ≥ 1");
        }
        if scene.output.checkpoint_every == Some(0) {
            self.invalid(
                "output.checkpoint_every",
                "must be ≥ 1 step, or None to turn periodic checkpoints off",
            );
        }
        if scene.schedule.threads == 0 {
            self.invalid("schedule.threads", "must be ≥ 1");
        }
        let skin = scene.schedule.skin;
        self.within("schedule.skin", skin, skin > 0.0, Bound::Above(0.0));
    }

    fn systems(&mut self, scene: &Scene, registry: &Registry) {
        for (i, s) in scene.systems.iter().enumerate() {
            if let Err(e) = stage_of(&format!("systems[{i}].stage"), &s.stage) {
                self.push(e);
            }
            if !registry.systems.contains(&s.name) {
                self.push(SceneError::UnknownName {
                    field: format!("systems[{i}].name"),
                    kind: NameKind::System,
                    name: s.name.clone(),
                    known: registry.systems.names(),
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SCENE: &str = r#"(
    name: "t",
    materials: [(name: "grain", density: 2700.0)],
    interactions: [(materials: ("grain", "grain"), law: "hooke", params: {"friction": 0.2})],
    particles: List([(pos: (0.5, 0.5), shape: Disk(radius: 0.1), material: "grain")]),
    walls: Box((width: 1.0, height: 1.0, material: "grain")),
    damping: (local: 1.5),
)"#;

    fn problems() -> Vec<SceneError> {
        let scene = super::super::parse(SCENE, "t").unwrap();
        let errs = validate(&scene, &Registry::default()).expect_err("accepted");
        errs.into_iter().collect()
    }

    #[test]
    fn an_unknown_law_in_a_scene_is_matched_with_the_known_names() {
        let errs = problems();
        let found = errs.iter().find_map(|e| match e {
            SceneError::UnknownName {
                field,
                kind: NameKind::Law,
                name,
                known,
            } => Some((field.as_str(), name.as_str(), known.clone())),
            _ => None,
        });
        let (field, name, known) = found.expect("no unknown-law error");
        assert_eq!((field, name), ("interactions[0].law", "hooke"));
        assert_eq!(known, ["hertz_mindlin", "linear", "rolling_linear"]);
        assert_eq!(
            errs[0].to_string(),
            "interactions[0].law: unknown contact law `hooke`; known laws: hertz_mindlin, linear, rolling_linear"
        );
    }

    #[test]
    fn a_scene_value_out_of_range_carries_the_value_and_its_bound() {
        let errs = problems();
        let e = errs
            .iter()
            .find(|e| e.field() == Some("damping.local"))
            .expect("no damping error");
        let SceneError::OutOfRange { value, bound, .. } = e else {
            panic!("{e:?}")
        };
        assert_eq!(*value, 1.5);
        assert_eq!(*bound, Bound::closed_open(0.0, 1.0));
        assert_eq!(e.to_string(), "damping.local: must lie in [0, 1), got 1.5");
    }

    #[test]
    fn every_scene_problem_is_reported_one_a_line() {
        let scene = super::super::parse(SCENE, "t").unwrap();
        let errs = validate(&scene, &Registry::default()).unwrap_err();
        assert_eq!(errs.errors().len(), 2);
        assert_eq!(errs.to_string(), errs.join("\n"));
        assert_eq!(errs.to_string().lines().count(), 2);
    }
}
