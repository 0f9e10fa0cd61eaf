//! Physical and referential checks of a scene; each error names its field.
use super::schema::*;
use crate::registry::Registry;

/// Every problem found, each naming its field.
pub fn validate(scene: &Scene, registry: &Registry) -> Result<(), Vec<String>> {
    let mut errs = Vec::new();
    let mut err = |s: String| errs.push(s);
    if !(scene.thickness.is_finite() && scene.thickness > 0.0) {
        err(format!("thickness: must be > 0, got {}", scene.thickness));
    }
    if scene.materials.is_empty() {
        err("materials: at least one material is needed".into());
    }
    let names: Vec<&str> = scene.materials.iter().map(|m| m.name.as_str()).collect();
    for (i, m) in scene.materials.iter().enumerate() {
        if !(m.density.is_finite() && m.density > 0.0) {
            err(format!(
                "materials[{i}].density: must be > 0, got {}",
                m.density
            ));
        }
        if names.iter().filter(|n| **n == m.name).count() > 1 {
            err(format!(
                "materials[{i}].name: `{}` is defined twice",
                m.name
            ));
        }
    }
    let known_mat = |field: String, name: &str, err: &mut dyn FnMut(String)| {
        if !names.contains(&name) {
            err(format!(
                "{field}: unknown material `{name}`; known materials: {}",
                names.join(", ")
            ));
        }
    };
    for (i, it) in scene.interactions.iter().enumerate() {
        known_mat(
            format!("interactions[{i}].materials.0"),
            &it.materials.0,
            &mut err,
        );
        known_mat(
            format!("interactions[{i}].materials.1"),
            &it.materials.1,
            &mut err,
        );
        if let Err(e) = registry.laws.build(&it.law, &it.params) {
            err(format!("interactions[{i}].law: {e}"));
        }
    }
    // Each pair of materials that can meet needs exactly one law.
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
                err(format!(
                    "interactions: materials ({a}, {b}) have {n} laws; give one"
                ));
            }
        }
    }
    let shape_ok = |field: String, s: &ShapeSpec, err: &mut dyn FnMut(String)| {
        if let Err(e) = super::shape_of(s) {
            err(format!("{field}: {e}"));
        }
    };
    match &scene.particles {
        ParticleSource::List(list) => {
            if list.is_empty() {
                err("particles: the list is empty".into());
            }
            for (i, p) in list.iter().enumerate() {
                shape_ok(format!("particles[{i}].shape"), &p.shape, &mut err);
                known_mat(format!("particles[{i}].material"), &p.material, &mut err);
                if !(p.pos.0.is_finite() && p.pos.1.is_finite()) {
                    err(format!("particles[{i}].pos: must be finite"));
                }
            }
        }
        ParticleSource::Packing { file, material, .. } => {
            known_mat("particles.material".into(), material, &mut err);
            if file.trim().is_empty() {
                err("particles.file: empty path".into());
            }
        }
        ParticleSource::Generate(g) => {
            if g.species.is_empty() {
                err("particles.species: at least one species is needed".into());
            }
            let total: f64 = g.species.iter().map(|s| s.mass_fraction).sum();
            for (i, s) in g.species.iter().enumerate() {
                shape_ok(format!("particles.species[{i}].shape"), &s.shape, &mut err);
                known_mat(
                    format!("particles.species[{i}].material"),
                    &s.material,
                    &mut err,
                );
                if !(s.mass_fraction > 0.0 && s.mass_fraction.is_finite()) {
                    err(format!(
                        "particles.species[{i}].mass_fraction: must be > 0, got {}",
                        s.mass_fraction
                    ));
                }
            }
            if (total - 1.0).abs() > 1e-6 && !g.species.is_empty() {
                err(format!(
                    "particles.species: mass fractions sum to {total}, not 1"
                ));
            }
            if !(g.porosity > 0.0 && g.porosity < 1.0) {
                err(format!(
                    "particles.porosity: must lie in (0, 1), got {}",
                    g.porosity
                ));
            }
            if !(g.initial_scale > 0.0 && g.initial_scale <= 1.0) {
                err(format!(
                    "particles.initial_scale: must lie in (0, 1], got {}",
                    g.initial_scale
                ));
            }
            if !matches!(scene.walls, WallsSpec::Box(_)) {
                err("particles: Generate needs walls: Box(...) to fill".into());
            }
        }
    }
    match &scene.walls {
        WallsSpec::Box(b) => {
            if !(b.width > 0.0 && b.width.is_finite()) {
                err(format!("walls.width: must be > 0, got {}", b.width));
            }
            if !(b.height > 0.0 && b.height.is_finite()) {
                err(format!("walls.height: must be > 0, got {}", b.height));
            }
            known_mat("walls.material".into(), &b.material, &mut err);
            for (side, m) in [
                ("left", &b.left),
                ("right", &b.right),
                ("bottom", &b.bottom),
                ("top", &b.top),
            ] {
                if let Some(m) = m {
                    known_mat(format!("walls.{side}"), m, &mut err);
                }
            }
        }
        WallsSpec::List(list) => {
            for (i, w) in list.iter().enumerate() {
                known_mat(format!("walls[{i}].material"), &w.material, &mut err);
                let (nx, ny) = w.normal;
                if !((nx * nx + ny * ny) > 0.0) || !nx.is_finite() || !ny.is_finite() {
                    err(format!("walls[{i}].normal: must be a non-zero vector"));
                }
                if !(w.length > 0.0 && w.length.is_finite()) {
                    err(format!("walls[{i}].length: must be > 0, got {}", w.length));
                }
                check_drive(&format!("walls[{i}].drive"), &w.drive, &mut err);
            }
            if list.len() >= 2 {
                let n = list.len() as f64;
                let cx = list.iter().map(|w| w.center.0).sum::<f64>() / n;
                let cy = list.iter().map(|w| w.center.1).sum::<f64>() / n;
                for (i, w) in list.iter().enumerate() {
                    let len = (w.normal.0.hypot(w.normal.1)).max(1e-300);
                    let d = ((cx - w.center.0) * w.normal.0 + (cy - w.center.1) * w.normal.1) / len;
                    if d < 0.0 {
                        err(format!(
                            "walls[{i}].normal: the walls do not enclose anything (wall `{}` faces away from the others)",
                            w.name
                        ));
                    }
                }
            }
        }
    }
    if !(scene.damping.local >= 0.0 && scene.damping.local < 1.0) {
        err(format!(
            "damping.local: must lie in [0, 1), got {}",
            scene.damping.local
        ));
    }
    match scene.time_step {
        TimeStep::Auto { safety } if !(safety > 0.0 && safety <= 1.0) => err(format!(
            "time_step.safety: must lie in (0, 1], got {safety}"
        )),
        TimeStep::Fixed(dt) if !(dt > 0.0 && dt.is_finite()) => {
            err(format!("time_step: must be > 0, got {dt}"))
        }
        _ => {}
    }
    match &scene.protocol {
        Protocol::Run { steps, duration } => {
            if steps.is_none() && duration.is_none() {
                err("protocol: Run needs `steps` or `duration`".into());
            }
            if let Some(d) = duration
                && !(*d > 0.0)
            {
                err(format!("protocol.duration: must be > 0, got {d}"));
            }
        }
        Protocol::Biaxial(b) => {
            if !(b.confining_stress > 0.0 && b.confining_stress.is_finite()) {
                err(format!(
                    "protocol.confining_stress: must be > 0, got {}",
                    b.confining_stress
                ));
            }
            if !(b.target_deviatoric_strain > 0.0 && b.target_deviatoric_strain < 1.0) {
                err(format!(
                    "protocol.target_deviatoric_strain: must lie in (0, 1), got {}",
                    b.target_deviatoric_strain
                ));
            }
            if let Some(i) = b.inertial_number
                && !(i > 0.0)
            {
                err(format!("protocol.inertial_number: must be > 0, got {i}"));
            }
            if let Some(r) = b.strain_rate
                && !(r > 0.0)
            {
                err(format!("protocol.strain_rate: must be > 0, got {r}"));
            }
            if b.inertial_number.is_none() && b.strain_rate.is_none() {
                err("protocol: give `inertial_number` or `strain_rate`".into());
            }
            if !(b.servo_gain > 0.0 && b.servo_gain <= 1.0) {
                err(format!(
                    "protocol.servo_gain: must lie in (0, 1], got {}",
                    b.servo_gain
                ));
            }
            if b.generation_friction < 0.0 {
                err(format!(
                    "protocol.generation_friction: must be ≥ 0, got {}",
                    b.generation_friction
                ));
            }
            if !matches!(scene.walls, WallsSpec::Box(_)) {
                err("protocol: Biaxial needs walls: Box(...)".into());
            }
        }
    }
    if scene.output.history_every == 0 {
        err("output.history_every: must be ≥ 1".into());
    }
    if scene.output.checkpoint_every == Some(0) {
        err(
            "output.checkpoint_every: must be ≥ 1 step, or None to turn periodic checkpoints off"
                .into(),
        );
    }
    if scene.schedule.threads == 0 {
        err("schedule.threads: must be ≥ 1".into());
    }
    if !(scene.schedule.skin > 0.0) {
        err(format!(
            "schedule.skin: must be > 0, got {}",
            scene.schedule.skin
        ));
    }
    for (i, s) in scene.systems.iter().enumerate() {
        if let Err(e) = crate::core::SimSet::from_name(&s.stage) {
            err(format!("systems[{i}].stage: {e}"));
        }
        if !registry.systems.contains(&s.name) {
            err(format!(
                "systems[{i}].name: unknown system `{}`; known systems: {}",
                s.name,
                registry.systems.names().join(", ")
            ));
        }
    }
    if errs.is_empty() { Ok(()) } else { Err(errs) }
}

fn check_drive(field: &str, d: &DriveSpec, err: &mut dyn FnMut(String)) {
    if let DriveSpec::Servo {
        stress,
        gain,
        max_speed,
    } = d
    {
        if !(*stress >= 0.0 && stress.is_finite()) {
            err(format!("{field}.stress: must be ≥ 0, got {stress}"));
        }
        if !(*gain > 0.0 && *gain <= 1.0) {
            err(format!("{field}.gain: must lie in (0, 1], got {gain}"));
        }
        if !(*max_speed > 0.0) {
            err(format!("{field}.max_speed: must be > 0, got {max_speed}"));
        }
    }
}
