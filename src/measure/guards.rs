//! Numerical guards: stop the run with a diagnosis on NaN/inf, excessive
//! overlap, or a particle that escaped the walls.
use bevy_ecs::prelude::*;

use super::Observables;
use crate::model::*;

/// Overlap beyond this fraction of the radius stops the run.
pub const MAX_OVERLAP_RATIO: f64 = 0.5;

/// Reads poses, velocities, [`Observables`], walls; writes [`RunControl`].
pub fn check_state(
    mut control: ResMut<RunControl>,
    obs: Res<Observables>,
    clock: Res<Clock>,
    particles: Query<(&Particle, &Pose, &Velocity)>,
    walls: Query<&Wall>,
) {
    if control.stop.is_some() {
        return;
    }
    // Cheap check every step; the full scan every 100 steps.
    let bad_energy = !obs.kinetic_energy.is_finite();
    if !bad_energy && obs.max_overlap_ratio <= MAX_OVERLAP_RATIO && !clock.step.is_multiple_of(100)
    {
        return;
    }
    for (p, pose, v) in &particles {
        if !(pose.pos.is_finite()
            && pose.angle.is_finite()
            && v.lin.is_finite()
            && v.ang.is_finite())
        {
            fail(
                &mut control,
                format!(
                    "step {}: particle {} has a non-finite position or velocity; likely cause: time step too large for the stiffness (try a smaller time_step safety) or a servo gain too high",
                    clock.step, p.index
                ),
            );
            return;
        }
        for w in &walls {
            let t = w.tangent();
            let along = (pose.pos - w.center).dot(t).abs();
            if along <= w.half_length && w.distance(pose.pos) < -0.5 * w.half_length.min(1.0) {
                fail(
                    &mut control,
                    format!(
                        "step {}: particle {} escaped through wall `{}` (at {:?}); likely cause: time step too large or walls moving too fast",
                        clock.step, p.index, w.name, pose.pos
                    ),
                );
                return;
            }
        }
    }
    if obs.max_overlap_ratio > MAX_OVERLAP_RATIO {
        fail(
            &mut control,
            format!(
                "step {}: a contact overlaps by {:.0} % of the particle radius; likely cause: stiffness too low for the load, time step too large, or a servo gain too high",
                clock.step,
                100.0 * obs.max_overlap_ratio
            ),
        );
    }
}

fn fail(control: &mut RunControl, msg: String) {
    control.stop = Some(msg);
    control.failed = true;
}
