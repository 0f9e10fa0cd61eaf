//! Observables of the current state.
use bevy_ecs::prelude::*;

use crate::model::*;

/// One wall's readings.
#[derive(Clone, Debug, Default)]
pub struct WallReading {
    pub name: String,
    /// Position of the wall centre along its normal axis (m).
    pub position: f64,
    /// Normal and tangential stress (Pa) over the loaded length × thickness.
    pub normal_stress: f64,
    pub shear_stress: f64,
    pub normal_force: f64,
    pub tangential_force: f64,
}

/// What the `Measure` stage computes each step (the protocol fills the
/// strain and principal-stress parts).
#[derive(Resource, Clone, Debug, Default)]
pub struct Observables {
    pub phase: String,
    pub kinetic_energy: f64,
    pub contacts: usize,
    pub particle_contacts: usize,
    /// Coordination number 2·C_pp/N.
    pub coordination: f64,
    /// Mechanical coordination (2C − N1)/(N − N0 − N1).
    pub mech_coordination: f64,
    /// Mean |net contact force| / mean |contact force|.
    pub unbalanced_ratio: f64,
    pub max_overlap_ratio: f64,
    pub walls: Vec<WallReading>,
    pub axial_strain: f64,
    pub lateral_strain: f64,
    pub sigma1: f64,
    pub sigma3: f64,
    pub rm_deg: f64,
    pub inertial_number: f64,
    pub porosity: f64,
}

impl Observables {
    pub fn deviatoric_strain(&self) -> f64 {
        self.axial_strain - self.lateral_strain
    }
    pub fn volumetric_strain(&self) -> f64 {
        self.axial_strain + self.lateral_strain
    }
    pub fn stress_ratio(&self) -> f64 {
        if self.sigma3 != 0.0 {
            self.sigma1 / self.sigma3
        } else {
            0.0
        }
    }
}

/// Reads `Velocity`, `MassProps`, contacts, [`Bodies`]; writes
/// [`Observables`] (energy, coordination, unbalanced force) and
/// [`Energy::kinetic`].
pub fn measure_state(
    mut obs: ResMut<Observables>,
    mut energy: ResMut<Energy>,
    bodies: Res<Bodies>,
    particles: Query<(&Velocity, &MassProps)>,
    contacts: Query<(&ContactPair, &ContactForce, &ContactGeometry)>,
    mut counts: Local<Vec<u32>>,
) {
    let mut ke = 0.0;
    for (v, m) in &particles {
        ke += 0.5 * m.mass * v.lin.length_squared() + 0.5 * m.inertia * v.ang * v.ang;
    }
    energy.kinetic = ke;
    obs.kinetic_energy = ke;
    let n = bodies.len();
    counts.clear();
    counts.resize(n, 0);
    let (mut c_all, mut c_pp, mut sum_f) = (0usize, 0usize, 0.0);
    let mut max_ov = 0.0f64;
    for (pair, f, g) in &contacts {
        c_all += 1;
        sum_f += f.force.length();
        // Overlap relative to the smaller body (a wall's radius is infinite).
        let ra = g.0.curvature_a.min(g.0.curvature_b);
        max_ov = max_ov.max(g.0.overlap / ra);
        counts[pair.a as usize] += 1;
        if let Other::Particle(j) = pair.b {
            c_pp += 1;
            counts[j as usize] += 1;
        }
    }
    obs.contacts = c_all;
    obs.particle_contacts = c_pp;
    obs.max_overlap_ratio = max_ov;
    obs.coordination = if n > 0 {
        2.0 * c_pp as f64 / n as f64
    } else {
        0.0
    };
    let n0 = counts.iter().filter(|&&c| c == 0).count();
    let n1 = counts.iter().filter(|&&c| c == 1).count();
    let total: u32 = counts.iter().sum();
    let denom = n as f64 - n0 as f64 - n1 as f64;
    obs.mech_coordination = if denom > 0.0 {
        (total as f64 - n1 as f64) / denom
    } else {
        0.0
    };
    let mean_c = if c_all > 0 { sum_f / c_all as f64 } else { 0.0 };
    let mean_net = if n > 0 {
        bodies.force.iter().map(|f| f.length()).sum::<f64>() / n as f64
    } else {
        0.0
    };
    obs.unbalanced_ratio = if mean_c > 0.0 { mean_net / mean_c } else { 0.0 };
}

/// Reads `Wall`, `WallLoad` (the force sums since the last sample, then
/// resets them), [`Settings`]; writes [`Observables::walls`] with the mean
/// stresses over the interval.
pub fn measure_walls(
    mut obs: ResMut<Observables>,
    settings: Res<Settings>,
    mut walls: Query<(&Wall, &mut WallLoad)>,
) {
    let mut list: Vec<(u32, WallReading)> = walls
        .iter_mut()
        .map(|(w, mut l)| {
            let area = (l.loaded_length * settings.thickness).max(1e-300);
            let k = l.samples.max(1) as f64;
            let (fn_, ft) = if l.samples > 0 {
                (l.sum_normal / k, l.sum_tangential / k)
            } else {
                (l.normal_force, l.tangential_force)
            };
            l.sum_normal = 0.0;
            l.sum_tangential = 0.0;
            l.samples = 0;
            let axis = if w.normal.x.abs() > w.normal.y.abs() {
                w.center.x
            } else {
                w.center.y
            };
            (
                w.index,
                WallReading {
                    name: w.name.clone(),
                    position: axis,
                    normal_stress: fn_ / area,
                    shear_stress: ft / area,
                    normal_force: fn_,
                    tangential_force: ft,
                },
            )
        })
        .collect();
    list.sort_by_key(|x| x.0);
    obs.walls = list.into_iter().map(|x| x.1).collect();
}
