//! Build an ECS world from a validated scene.
use std::path::Path;

use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::core::Workers;
use crate::law::Interactions;
use crate::model::*;
use crate::registry::Registry;
use crate::scene::schema::*;
use crate::scene::shape_of;
use crate::shape::Shape;
use crate::stages::detect::BroadPhase;

use super::error::{PackingProblem, SetupError};

/// One particle to spawn.
#[derive(Clone, Debug)]
pub struct NewParticle {
    pub shape: Shape,
    pub pos: DVec2,
    pub angle: f64,
    pub velocity: DVec2,
    pub spin: f64,
    pub material: u16,
    pub size_class: u8,
}

/// In which order [`spawn_particles`] gives the particles their slots.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpawnOrder {
    /// Slot = position in the list (a scene's explicit list).
    Given,
    /// Slots in cell order ([`super::cell_order`]) when the list has at
    /// least [`CELL_ORDER_MIN`] particles; ids stay the list order.
    Cell,
}

/// Fewest particles for [`SpawnOrder::Cell`] to reorder. Above it, cell
/// order is what lets each thread own a slab of the sample
/// ([`crate::core::Workers::particles_per_task`]) and keeps neighbours
/// in cache; the tiny samples of the tests and of `diagnose` keep their
/// given order (and so their results bit for bit).
pub const CELL_ORDER_MIN: usize = 1_000;

/// Spawn particles with consecutive ids (their position in `list`) and
/// slots (`Particle::index`) starting at the current count.
pub fn spawn_particles(
    world: &mut World,
    list: Vec<NewParticle>,
    thickness: f64,
    order: SpawnOrder,
) {
    let mats = world.resource::<Materials>().clone();
    let start = world.query::<&Particle>().iter(world).len() as u32;
    let mut list: Vec<(usize, NewParticle)> = list.into_iter().enumerate().collect();
    if order == SpawnOrder::Cell && list.len() >= CELL_ORDER_MIN {
        let pos: Vec<DVec2> = list.iter().map(|(_, p)| p.pos).collect();
        let bound = list
            .iter()
            .map(|(_, p)| p.shape.bounding_radius())
            .fold(0.0, f64::max);
        let mut slots: Vec<Option<(usize, NewParticle)>> = list.into_iter().map(Some).collect();
        list = super::cell_order::cell_order(&pos, 2.0 * bound)
            .into_iter()
            .filter_map(|i| slots[i].take())
            .collect();
    }
    let batch: Vec<_> = list
        .into_iter()
        .enumerate()
        .map(|(k, (id, p))| {
            let mass = MassProps::of(&p.shape, mats.list[p.material as usize].density, thickness);
            let bundle: ParticleBundle = (
                Particle {
                    index: start + k as u32,
                    id: start + id as u32,
                },
                ShapeComp(p.shape),
                Pose {
                    pos: p.pos,
                    angle: p.angle,
                },
                Velocity {
                    lin: p.velocity,
                    ang: p.spin,
                },
                Load::default(),
                mass,
                MaterialId(p.material),
                SizeClass(p.size_class),
                Rotation {
                    cumulative: 0.0,
                    origin: p.pos,
                },
            );
            bundle
        })
        .collect();
    world.spawn_batch(batch);
}

/// Read a packing CSV `id,x,y,radius`.
pub fn read_packing(path: &Path) -> Result<Vec<(DVec2, f64)>, SetupError> {
    let at = |line: Option<usize>, problem| SetupError::Packing {
        path: path.to_path_buf(),
        line,
        problem,
    };
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .map_err(|source| SetupError::PackingRead {
            path: path.to_path_buf(),
            source,
        })?;
    let headers = rdr
        .headers()
        .map_err(|e| at(None, PackingProblem::Csv(e)))?
        .clone();
    let col = |name: &'static str| {
        headers
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| at(None, PackingProblem::MissingColumn(name)))
    };
    let (cx, cy, cr) = (col("x")?, col("y")?, col("radius")?);
    let mut out = Vec::new();
    for (line, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| at(None, PackingProblem::Csv(e)))?;
        let line = Some(line + 2);
        let num = |c: usize, name: &'static str| -> Result<f64, SetupError> {
            let v: f64 = rec
                .get(c)
                .unwrap_or("")
                .parse()
                .map_err(|_| at(line, PackingProblem::NotANumber(name)))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(at(line, PackingProblem::NotFinite(name)))
            }
        };
        let r = num(cr, "radius")?;
        if r <= 0.0 {
            return Err(at(line, PackingProblem::RadiusNotPositive));
        }
        out.push((DVec2::new(num(cx, "x")?, num(cy, "y")?), r));
    }
    if out.is_empty() {
        return Err(at(None, PackingProblem::Empty));
    }
    Ok(out)
}

/// The box walls (`left`, `right`, `bottom`, `top`), each segment three
/// times the box size so that corners never leak.
pub fn box_walls(b: &BoxSpec) -> Vec<WallSpec> {
    let (w, h) = (b.width, b.height);
    let len = 3.0 * w.max(h);
    let m = |o: &Option<String>| o.clone().unwrap_or_else(|| b.material.clone());
    vec![
        WallSpec {
            name: "left".into(),
            center: (0.0, 0.5 * h),
            normal: (1.0, 0.0),
            length: len,
            material: m(&b.left),
            drive: DriveSpec::Fixed,
        },
        WallSpec {
            name: "right".into(),
            center: (w, 0.5 * h),
            normal: (-1.0, 0.0),
            length: len,
            material: m(&b.right),
            drive: DriveSpec::Fixed,
        },
        WallSpec {
            name: "bottom".into(),
            center: (0.5 * w, 0.0),
            normal: (0.0, 1.0),
            length: len,
            material: m(&b.bottom),
            drive: DriveSpec::Fixed,
        },
        WallSpec {
            name: "top".into(),
            center: (0.5 * w, h),
            normal: (0.0, -1.0),
            length: len,
            material: m(&b.top),
            drive: DriveSpec::Fixed,
        },
    ]
}

pub fn drive_of(d: &DriveSpec) -> WallDrive {
    match *d {
        DriveSpec::Fixed => WallDrive::Fixed,
        DriveSpec::Velocity((x, y)) => WallDrive::Velocity(DVec2::new(x, y)),
        DriveSpec::Servo {
            stress,
            gain,
            max_speed,
        } => WallDrive::Servo {
            stress,
            gain,
            max_speed,
        },
    }
}

/// Create the world's resources, walls and particles.
pub fn build_world(
    scene: &Scene,
    base_dir: &Path,
    registry: &Registry,
) -> Result<World, SetupError> {
    build_world_with(scene, base_dir, registry, None)
}

/// [`build_world`], or with `restored` particles (a checkpoint's, in their
/// table order) instead of the scene's source: then neither the packing file
/// nor the generator is used, the start-inside-the-walls check and the time
/// step estimate are skipped (the checkpoint carries the clock) and the
/// Verlet skin is left to the checkpoint.
pub fn build_world_with(
    scene: &Scene,
    base_dir: &Path,
    registry: &Registry,
    restored: Option<Vec<ParticleBundle>>,
) -> Result<World, SetupError> {
    let mut world = World::new();
    let materials = materials_of(scene);
    let mut interactions = interaction_table(scene, &materials, registry)?;
    insert_resources(&mut world, scene, &materials);
    let box_dims = spawn_walls(&mut world, scene, &materials)?;
    let is_restore = restored.is_some();
    let mean_r = if let Some(list) = restored {
        world.spawn_batch(list);
        0.0
    } else {
        spawn_scene_particles(&mut world, scene, base_dir, &materials, box_dims)?
    };
    if !is_restore {
        check_inside_walls(&mut world)?;
    }
    check_laws(&mut world, &interactions, &materials)?;
    for k in interactions.pair.iter_mut() {
        if *k == u16::MAX {
            *k = 0;
        }
    }
    world.insert_resource(interactions);
    let mut broad = BroadPhase::new(scene.schedule.skin * mean_r.max(1e-9));
    broad.certificates = scene.schedule.separation_certificates;
    world.insert_resource(broad);

    if !is_restore {
        let dt = time_step(&mut world, &scene.time_step)?;
        world.resource_mut::<Clock>().dt = dt;
    }
    Ok(world)
}

/// The scene's materials, in its order.
fn materials_of(scene: &Scene) -> Materials {
    Materials {
        list: scene
            .materials
            .iter()
            .map(|m| Material {
                name: m.name.clone(),
                density: m.density,
            })
            .collect(),
    }
}

/// The laws of `interactions`, and for each pair of materials its law
/// (`u16::MAX`: none yet).
fn interaction_table(
    scene: &Scene,
    materials: &Materials,
    registry: &Registry,
) -> Result<Interactions, SetupError> {
    let nm = materials.list.len();
    let mut interactions = Interactions {
        laws: Vec::new(),
        pair: vec![u16::MAX; nm * nm],
        materials: nm,
    };
    let index = |name: &str| {
        materials
            .index_of(name)
            .map(usize::from)
            .ok_or_else(|| SetupError::UnknownMaterial {
                field: Some("interactions"),
                name: name.to_string(),
            })
    };
    for it in &scene.interactions {
        let law = registry.laws.build(&it.law, &it.params)?;
        let i = index(&it.materials.0)?;
        let j = index(&it.materials.1)?;
        let k = interactions.laws.len() as u16;
        interactions.laws.push(law);
        interactions.pair[i * nm + j] = k;
        interactions.pair[j * nm + i] = k;
    }
    Ok(interactions)
}

/// Writes the resources every world has: materials, settings, clock,
/// energy, run control, gravity, the body and wall tables, the workers,
/// contact records and the fused-law switch.
fn insert_resources(world: &mut World, scene: &Scene, materials: &Materials) {
    world.insert_resource(materials.clone());
    world.insert_resource(Settings {
        thickness: scene.thickness,
        local_damping: scene.damping.local,
        threads: scene.schedule.threads,
    });
    world.insert_resource(Clock {
        dt: 0.0,
        time: 0.0,
        step: 0,
    });
    world.insert_resource(Energy::default());
    world.insert_resource(RunControl::default());
    world.insert_resource(Gravity::default());
    let mut bodies = Bodies::default();
    bodies.scalar_narrow_phase = !scene.schedule.contact_lanes;
    world.insert_resource(bodies);
    world.insert_resource(WallBodies::default());
    world.insert_resource(Workers::new(scene.schedule.threads));
    let between = |s: &crate::scene::schema::SystemSpec| {
        use crate::core::SimSet;
        matches!(
            SimSet::from_name(&s.stage),
            Ok(SimSet::Detect | SimSet::ContactLaw)
        )
    };
    world.insert_resource(crate::stages::contact_law::records::ContactRecords {
        policy: scene.schedule.contact_records,
        user_systems: !scene.systems.is_empty(),
        ..Default::default()
    });
    world.insert_resource(crate::stages::contact_law::FusedLaw {
        enabled: scene.schedule.fuse_contact_passes && !scene.systems.iter().any(between),
        ..Default::default()
    });
}

/// Spawns the walls (box or list); the box's width and height if a box.
fn spawn_walls(
    world: &mut World,
    scene: &Scene,
    materials: &Materials,
) -> Result<Option<(f64, f64)>, SetupError> {
    let walls = match &scene.walls {
        WallsSpec::Box(b) => box_walls(b),
        WallsSpec::List(l) => l.clone(),
    };
    let box_dims = match &scene.walls {
        WallsSpec::Box(b) => Some((b.width, b.height)),
        _ => None,
    };
    for (k, w) in walls.iter().enumerate() {
        let n = DVec2::new(w.normal.0, w.normal.1).normalize();
        let mat = materials
            .index_of(&w.material)
            .ok_or_else(|| SetupError::UnknownMaterial {
                field: Some("walls"),
                name: w.material.clone(),
            })?;
        let loaded = match (box_dims, w.name.as_str()) {
            (Some((_, h)), "left" | "right") => h,
            (Some((wd, _)), "bottom" | "top") => wd,
            _ => w.length,
        };
        let bundle: WallBundle = (
            Wall {
                name: w.name.clone(),
                index: k as u32,
                center: DVec2::new(w.center.0, w.center.1),
                normal: n,
                half_length: 0.5 * w.length,
            },
            drive_of(&w.drive),
            WallMotion::default(),
            WallLoad {
                loaded_length: loaded,
                ..Default::default()
            },
            MaterialId(mat),
        );
        world.spawn(bundle);
    }
    Ok(box_dims)
}

/// Spawns the scene's particles (list, packing file or generation); their
/// mean equivalent radius.
fn spawn_scene_particles(
    world: &mut World,
    scene: &Scene,
    base_dir: &Path,
    materials: &Materials,
    box_dims: Option<(f64, f64)>,
) -> Result<f64, SetupError> {
    let mut mean_r = 0.0;
    match &scene.particles {
        ParticleSource::List(list) => {
            let mut out = Vec::new();
            for p in list {
                let shape = shape_of(&p.shape)?;
                mean_r += shape.equivalent_radius() / list.len() as f64;
                out.push(NewParticle {
                    shape,
                    pos: DVec2::new(p.pos.0, p.pos.1),
                    angle: p.angle,
                    velocity: DVec2::new(p.velocity.0, p.velocity.1),
                    spin: p.spin,
                    material: materials.index_of(&p.material).unwrap_or(0),
                    size_class: p.size_class,
                });
            }
            spawn_particles(world, out, scene.thickness, SpawnOrder::Given);
        }
        ParticleSource::Packing {
            file,
            material,
            size_split,
        } => {
            let path = base_dir.join(file);
            let disks = read_packing(&path)?;
            let (rmin, rmax) = disks.iter().fold((f64::INFINITY, 0.0f64), |(a, b), d| {
                (a.min(d.1), b.max(d.1))
            });
            let split = size_split.unwrap_or(0.5 * (rmin + rmax));
            let mat = materials.index_of(material).unwrap_or(0);
            mean_r = disks.iter().map(|d| d.1).sum::<f64>() / disks.len() as f64;
            let out = disks
                .into_iter()
                .map(|(pos, r)| NewParticle {
                    shape: Shape::Disk { radius: r },
                    pos,
                    angle: 0.0,
                    velocity: DVec2::ZERO,
                    spin: 0.0,
                    material: mat,
                    size_class: u8::from(r > split),
                })
                .collect();
            spawn_particles(world, out, scene.thickness, SpawnOrder::Cell);
        }
        ParticleSource::Generate(g) => {
            let (w, h) = box_dims.ok_or(SetupError::GenerateNeedsBox)?;
            let placed = crate::setup::generate::place(g, materials, w, h, scene.seed)?;
            mean_r = placed
                .iter()
                .map(|p| p.shape.equivalent_radius())
                .sum::<f64>()
                / placed.len().max(1) as f64;
            spawn_particles(world, placed, scene.thickness, SpawnOrder::Cell);
        }
    }
    Ok(mean_r)
}

/// Every particle must start inside the walls.
fn check_inside_walls(world: &mut World) -> Result<(), SetupError> {
    let walls: Vec<Wall> = world.query::<&Wall>().iter(world).cloned().collect();
    let mut q = world.query::<(&Particle, &Pose, &ShapeComp)>();
    for (p, pose, shape) in q.iter(world) {
        for w in &walls {
            let along = (pose.pos - w.center).dot(w.tangent()).abs();
            if along <= w.half_length && w.distance(pose.pos) < -shape.0.bounding_radius() {
                return Err(SetupError::OutsideWall {
                    id: p.id,
                    x: pose.pos.x,
                    y: pose.pos.y,
                    wall: w.name.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Every pair of materials that can meet (particle–particle,
/// particle–wall) needs a law.
fn check_laws(
    world: &mut World,
    interactions: &Interactions,
    materials: &Materials,
) -> Result<(), SetupError> {
    let nm = materials.list.len();
    let particle_mats: std::collections::BTreeSet<u16> = world
        .query_filtered::<&MaterialId, With<Particle>>()
        .iter(world)
        .map(|m| m.0)
        .collect();
    let wall_mats: std::collections::BTreeSet<u16> = world
        .query_filtered::<&MaterialId, With<Wall>>()
        .iter(world)
        .map(|m| m.0)
        .collect();
    for &i in &particle_mats {
        for &j in particle_mats.iter().chain(&wall_mats) {
            if interactions.pair[i as usize * nm + j as usize] == u16::MAX {
                return Err(SetupError::NoLaw {
                    a: materials.list[i as usize].name.clone(),
                    b: materials.list[j as usize].name.clone(),
                });
            }
        }
    }
    Ok(())
}

/// Critical time step √(m/k) of the most critical body against the stiffest
/// partner it can meet (another particle of any material, or a wall), for
/// translation and rotation (k_t·r² against the inertia).
pub fn critical_time_step(world: &mut World) -> f64 {
    let thickness = world.resource::<Settings>().thickness;
    let mut seen: Vec<(f64, u16, f64, f64)> = Vec::new();
    let mut q = world.query::<(&ShapeComp, &MassProps, &MaterialId)>();
    for (s, m, mat) in q.iter(world) {
        let r = s.0.bounding_radius();
        if !seen
            .iter()
            .any(|x| x.0 == r && x.1 == mat.0 && x.2 == m.mass)
        {
            seen.push((r, mat.0, m.mass, m.inertia));
        }
    }
    let walls: Vec<u16> = world
        .query::<(&Wall, &MaterialId)>()
        .iter(world)
        .map(|(_, m)| m.0)
        .collect();
    let inter = world.resource::<Interactions>();
    let mut dt = f64::INFINITY;
    for &(r, mat, mass, inertia) in &seen {
        let mut partners: Vec<(f64, u16)> = seen.iter().map(|x| (x.0, x.1)).collect();
        partners.extend(walls.iter().map(|&m| (f64::INFINITY, m)));
        for (rb, mb) in partners {
            let law = inter.law(inter.law_index(mat, mb));
            let (kn, kt) = law.stiffness_estimate(r, rb, thickness);
            if kn > 0.0 {
                dt = dt.min((mass / kn).sqrt());
            }
            if kt > 0.0 {
                dt = dt.min((inertia / (kt * r * r)).sqrt());
            }
        }
    }
    dt
}

fn time_step(world: &mut World, spec: &TimeStep) -> Result<f64, SetupError> {
    let crit = critical_time_step(world);
    match *spec {
        TimeStep::Auto { safety } => {
            if crit.is_finite() {
                Ok(safety * crit)
            } else {
                Err(SetupError::NoStiffness)
            }
        }
        TimeStep::Fixed(dt) => {
            if crit.is_finite() && dt > crit {
                Err(SetupError::AboveCritical { dt, critical: crit })
            } else {
                Ok(dt)
            }
        }
    }
}
