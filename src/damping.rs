//! Stage 5, `Damping`: Cundall local damping per degree of freedom,
//! `F ← F − α·|F|·sign(v)`, with the on-step velocity estimate
//! `v + F/m·dt/2` (YADE) so that a body at rest under load is not locked.
use bevy_ecs::prelude::*;

use crate::model::*;
use crate::schedule::SimSet;

pub struct DampingPlugin;

impl crate::schedule::StagePlugin for DampingPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems(local_damping.in_set(SimSet::Damping));
    }
}

#[inline]
fn damp(f: f64, v_half: f64, inv_m: f64, dt: f64, alpha: f64) -> f64 {
    let v = v_half + 0.5 * f * inv_m * dt;
    if v == 0.0 {
        f
    } else {
        f - alpha * f.abs() * v.signum()
    }
}

/// Reads `Velocity`, `MassProps`, [`Settings`], [`Clock`]; writes `Load`
/// and [`Energy::damped`].
pub fn local_damping(
    settings: Res<Settings>,
    clock: Res<Clock>,
    mut energy: ResMut<Energy>,
    mut q: Query<(&Velocity, &MassProps, &mut Load)>,
) {
    let alpha = settings.local_damping;
    if alpha <= 0.0 {
        return;
    }
    let dt = clock.dt;
    let mut lost = 0.0;
    for (v, m, mut load) in &mut q {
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
    energy.damped += lost;
}
