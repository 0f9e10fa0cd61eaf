//! Stage 5, `Damping`: Cundall local damping per degree of freedom,
//! `F ← F − α·|F|·sign(v)`, with the on-step velocity estimate
//! `v + F/m·dt/2` (YADE) so that a body at rest under load is not locked.
use bevy_ecs::prelude::*;

use rayon::prelude::*;

use crate::core::{PARTICLE_BLOCK, SimSet, Workers};
use crate::model::*;

pub struct DampingPlugin;

impl crate::core::StagePlugin for DampingPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(local_damping.in_set(SimSet::Damping));
    }
}

/// `α·|F|·sign(v)` is written `copysign(α·|F|, v)`: the same number for
/// v ≠ 0 (multiplying by ±1 is exact), without `signum`'s NaN branch; v = 0
/// leaves F as it is. (A NaN v, which the guards stop on, now gives a
/// finite F instead of NaN.)
#[inline]
fn damp(f: f64, v_half: f64, inv_m: f64, dt: f64, alpha: f64) -> f64 {
    let v = v_half + 0.5 * f * inv_m * dt;
    let damped = f - (alpha * f.abs()).copysign(v);
    if v != 0.0 { damped } else { f }
}

/// Reads `Velocity`, `MassProps`, [`Settings`], [`Clock`], [`Workers`];
/// writes `Load` and [`Energy::damped`].
///
/// Runs in one range of particles per thread
/// ([`Workers::particles_per_task`]); the energy removed is summed per
/// [`PARTICLE_BLOCK`] and the blocks' sums in order, so it does not depend
/// on the thread count.
pub fn local_damping(
    settings: Res<Settings>,
    clock: Res<Clock>,
    workers: Res<Workers>,
    mut energy: ResMut<Energy>,
    mut q: Query<(&Velocity, &MassProps, &mut Load)>,
    mut lost: Local<Vec<f64>>,
) {
    let alpha = settings.local_damping;
    if alpha <= 0.0 {
        return;
    }
    let dt = clock.dt;
    for (vel, mass, mut load) in q
        .contiguous_iter_mut()
        .expect("particle components are table-stored")
    {
        // Nothing reads change ticks of the hot components: skip marking them.
        let load: &mut [Load] = load.bypass_change_detection();
        let per = workers.particles_per_task(vel.len());
        lost.clear();
        lost.resize(vel.len().div_ceil(PARTICLE_BLOCK), 0.0);
        workers.install(|| {
            vel.par_chunks(per)
                .zip(mass.par_chunks(per))
                .zip(load.par_chunks_mut(per))
                .zip(lost.par_chunks_mut(per / PARTICLE_BLOCK))
                .for_each(|(((vel, mass), load), lost)| {
                    for (((vel, mass), load), lost) in vel
                        .chunks(PARTICLE_BLOCK)
                        .zip(mass.chunks(PARTICLE_BLOCK))
                        .zip(load.chunks_mut(PARTICLE_BLOCK))
                        .zip(lost)
                    {
                        *lost = damp_chunk(vel, mass, load, dt, alpha);
                    }
                })
        });
        energy.damped += lost.iter().sum::<f64>();
    }
}

/// Damp a chunk of particles; the energy it removes.
fn damp_chunk(vel: &[Velocity], mass: &[MassProps], load: &mut [Load], dt: f64, alpha: f64) -> f64 {
    let mut lost = 0.0;
    for ((v, m), load) in vel.iter().zip(mass).zip(load) {
        let fx = damp(load.force.x, v.lin.x, m.inv_mass, dt, alpha);
        let fy = damp(load.force.y, v.lin.y, m.inv_mass, dt, alpha);
        let tz = damp(load.torque, v.ang, m.inv_inertia, dt, alpha);
        lost += ((load.force.x - fx) * v.lin.x
            + (load.force.y - fy) * v.lin.y
            + (load.torque - tz) * v.ang)
            .abs()
            * dt;
        load.force.x = fx;
        load.force.y = fy;
        load.torque = tz;
    }
    lost
}
