//! Stage 4, `Walls`: wall drives and motion. A servo wall moves along its
//! normal with `v = −g·(F − F*)/(Σk·dt)` (PFC's servo; F the normal load the
//! particles exert, F* = σ*·L·t with L the current loaded length, Σk the sum
//! of its contacts' normal tangent stiffnesses), capped at `max_speed`; with
//! no contact it advances at `max_speed`. A slow integral part (time
//! constant [`SERVO_INTEGRAL_STEPS`] steps) removes the steady lag of the
//! pure proportional servo when the wall must keep moving (a dilating
//! sample): without it σ3 sits above target by ≈ v·Σk·dt/(g·F*), 5 % on the
//! quick scenes.
use bevy_ecs::prelude::*;
use glam::DVec2;

use crate::core::SimSet;
use crate::model::*;

pub struct WallsPlugin;

impl crate::core::StagePlugin for WallsPlugin {
    fn build(&self, schedule: &mut Schedule) {
        schedule.add_systems((servo_walls, move_walls).chain().in_set(SimSet::Walls));
    }
}

/// Time constant (steps) of the servo's integral part.
pub const SERVO_INTEGRAL_STEPS: f64 = 200.0;

/// Proportional velocity of a servo wall along its inward normal (m/s).
pub fn servo_speed(
    measured: f64,
    target: f64,
    stiffness: f64,
    dt: f64,
    gain: f64,
    max_speed: f64,
) -> f64 {
    let v = if stiffness > 0.0 {
        -gain * (measured - target) / (stiffness * dt)
    } else if target > 0.0 {
        max_speed
    } else {
        0.0
    };
    v.clamp(-max_speed, max_speed)
}

/// Reads `Wall`, `WallDrive`, `WallLoad`, [`Clock`], [`Settings`]; writes
/// `WallMotion::velocity`.
pub fn servo_walls(
    clock: Res<Clock>,
    settings: Res<Settings>,
    mut q: Query<(&Wall, &WallDrive, &WallLoad, &mut WallMotion)>,
) {
    for (wall, drive, load, mut motion) in &mut q {
        motion.velocity = match *drive {
            WallDrive::Fixed => DVec2::ZERO,
            WallDrive::Velocity(v) => v,
            WallDrive::Servo {
                stress,
                gain,
                max_speed,
            } => {
                let target = stress * load.loaded_length * settings.thickness;
                let p = servo_speed(
                    load.normal_force,
                    target,
                    load.stiffness,
                    clock.dt,
                    gain,
                    max_speed,
                );
                if load.stiffness > 0.0 {
                    motion.servo_integral = (motion.servo_integral + p / SERVO_INTEGRAL_STEPS)
                        .clamp(-max_speed, max_speed);
                }
                wall.normal * (p + motion.servo_integral).clamp(-max_speed, max_speed)
            }
        };
    }
}

/// Reads `WallMotion::velocity`, [`Clock`]; writes `Wall::center`,
/// `WallMotion::displacement`.
pub fn move_walls(clock: Res<Clock>, mut q: Query<(&mut Wall, &mut WallMotion)>) {
    let dt = clock.dt;
    for (mut wall, mut motion) in &mut q {
        let d = motion.velocity * dt;
        if d != DVec2::ZERO {
            wall.center += d;
            motion.displacement += d;
        }
    }
}
