//! Numerical guards: stop the run with a diagnosis on NaN/inf, excessive
//! overlap, runaway motion (kinetic energy explosion), or a particle that
//! escaped the walls.
use bevy_ecs::prelude::*;

use super::Observables;
use crate::model::*;

/// Overlap beyond this fraction of the radius stops the run.
pub const MAX_OVERLAP_RATIO: f64 = 0.5;

/// A particle that moves more than this fraction of its (bounding) radius in
/// one step, or turns more than this many radians in one step, is running
/// away: no contact can be resolved at that speed, and the kinetic energy is
/// exploding. (A quasi-static test moves ~1e-6 r per step.)
pub const MAX_STEP_MOTION: f64 = 0.1;

/// Reads poses, velocities, shapes, [`Observables`], walls; writes [`RunControl`].
pub fn check_state(
    mut control: ResMut<RunControl>,
    obs: Res<Observables>,
    clock: Res<Clock>,
    particles: Query<(&Particle, &Pose, &Velocity, &ShapeComp)>,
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
    for (p, pose, v, shape) in &particles {
        if !(pose.pos.is_finite()
            && pose.angle.is_finite()
            && v.lin.is_finite()
            && v.ang.is_finite())
        {
            fail(
                &mut control,
                format!(
                    "step {}: particle {} has a non-finite position or velocity; likely cause: time step too large for the stiffness (try a smaller time_step safety) or a servo gain too high",
                    clock.step, p.id
                ),
            );
            return;
        }
        let r = shape.0.bounding_radius();
        let (moved, turned) = (v.lin.length() * clock.dt, v.ang.abs() * clock.dt);
        if moved > MAX_STEP_MOTION * r || turned > MAX_STEP_MOTION {
            fail(
                &mut control,
                format!(
                    "step {}: particle {} runs away ({:.3e} m/s = {:.2} radii per step, spin {:.3e} rad/s = {:.2} rad per step; kinetic energy {:.3e} J); likely cause: a contact feeding energy in (polygon overlap measure, see systems_docs/shapes.md), a time step too large for the stiffness, or a wall or servo driven too fast",
                    clock.step,
                    p.id,
                    v.lin.length(),
                    moved / r,
                    v.ang,
                    turned,
                    obs.kinetic_energy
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
                        clock.step, p.id, w.name, pose.pos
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
