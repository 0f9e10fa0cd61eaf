//! Stage 6, `Integrate`: leap-frog (velocities half a step behind
//! positions): `v ← v + F/m·dt`, `x ← x + v·dt`, `θ ← θ + ω·dt`; then the
//! load accumulators are cleared for the next step and the clock advances.
use bevy_ecs::prelude::*;

use rayon::prelude::*;

use crate::core::{SimSet, Workers};
use crate::model::*;

pub struct IntegratePlugin;

impl crate::core::StagePlugin for IntegratePlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems((leapfrog, advance_clock).chain().in_set(SimSet::Integrate));
    }
}

/// Reads `MassProps`, [`Clock`]; writes `Velocity`, `Pose`, `Rotation`,
/// clears `Load`. Runs over the contiguous component slices of the
/// particle table(s), in parallel chunks on [`Workers`].
#[allow(clippy::type_complexity)]
pub fn leapfrog(
    clock: Res<Clock>,
    workers: Res<Workers>,
    mut q: Query<(
        &MassProps,
        &mut Load,
        &mut Velocity,
        &mut Pose,
        &mut Rotation,
    )>,
) {
    let dt = clock.dt;
    for (mass, mut load, mut vel, mut pose, mut rot) in q
        .contiguous_iter_mut()
        .expect("particle components are table-stored")
    {
        let (load, vel, pose, rot): (&mut [Load], &mut [Velocity], &mut [Pose], &mut [Rotation]) = (
            load.bypass_change_detection(),
            vel.bypass_change_detection(),
            pose.bypass_change_detection(),
            rot.bypass_change_detection(),
        );
        let per = workers.particles_per_task(mass.len());
        workers.install(|| {
            (
                mass.par_chunks(per),
                load.par_chunks_mut(per),
                vel.par_chunks_mut(per),
                pose.par_chunks_mut(per),
                rot.par_chunks_mut(per),
            )
                .into_par_iter()
                .for_each(|(mass, load, vel, pose, rot)| {
                    for ((((m, load), v), pose), rot) in
                        mass.iter().zip(load).zip(vel).zip(pose).zip(rot)
                    {
                        v.lin += load.force * (m.inv_mass * dt);
                        v.ang += load.torque * m.inv_inertia * dt;
                        pose.pos += v.lin * dt;
                        pose.angle += v.ang * dt;
                        rot.cumulative += v.ang * dt;
                        *load = Load::default();
                    }
                })
        });
    }
}

/// Writes [`Clock`]: time += dt, step += 1.
pub fn advance_clock(mut clock: ResMut<Clock>) {
    clock.time += clock.dt;
    clock.step += 1;
}
