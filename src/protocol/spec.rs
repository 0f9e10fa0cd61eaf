//! What a protocol is asked to do (CONTRACT: the scene's `protocol:` field).
use serde::{Deserialize, Serialize};

/// Default servo gain g of a stress-servo wall.
pub const DEFAULT_SERVO_GAIN: f64 = 0.5;

fn default_gain() -> f64 {
    DEFAULT_SERVO_GAIN
}
fn default_equilibrium() -> f64 {
    1e-3
}

/// What the run does.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub enum Protocol {
    /// Run a fixed number of steps, or for a duration (s).
    Run {
        #[serde(default)]
        steps: Option<u64>,
        #[serde(default)]
        duration: Option<f64>,
    },
    /// The seed study's biaxial test.
    Biaxial(BiaxialSpec),
    /// A protocol of the registry by name, e.g.
    /// `Named(name: "oedometer", params: {"stages": [1e4, 2e4]})`.
    Named {
        name: String,
        #[serde(default)]
        params: super::registry::ProtocolParams,
    },
}

impl Default for Protocol {
    fn default() -> Self {
        Protocol::Run {
            steps: Some(1000),
            duration: None,
        }
    }
}

fn default_strain() -> f64 {
    0.2
}
fn default_i() -> Option<f64> {
    Some(1e-4)
}
fn default_tol() -> f64 {
    0.01
}
fn default_track_interval() -> f64 {
    0.01
}

/// Which walls σ1 and σ3 are read from.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
pub enum StressSource {
    /// As the apparatus: axial = mean of top and bottom, lateral = right.
    #[default]
    Apparatus,
    /// The moving walls only: axial = top, lateral = right.
    MovingWalls,
    /// Means of both opposite walls.
    AllWalls,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BiaxialSpec {
    /// σ3 (Pa): isotropic confinement and lateral stress during shear.
    pub confining_stress: f64,
    /// Interparticle friction used during generation (zero in the study).
    #[serde(default)]
    pub generation_friction: f64,
    /// Stop shearing at this deviatoric strain εs = ε1 − ε3.
    #[serde(default = "default_strain")]
    pub target_deviatoric_strain: f64,
    /// Target inertial number I = ε̇s·d·√(ρ/p) that sets the strain rate.
    #[serde(default = "default_i")]
    pub inertial_number: Option<f64>,
    /// Explicit axial strain rate (1/s), overriding the inertial number.
    #[serde(default)]
    pub strain_rate: Option<f64>,
    #[serde(default = "default_gain")]
    pub servo_gain: f64,
    /// Relative stress tolerance for the isotropic state.
    #[serde(default = "default_tol")]
    pub stress_tolerance: f64,
    /// Equilibrium when the unbalanced-force ratio is below this.
    #[serde(default = "default_equilibrium")]
    pub equilibrium_ratio: f64,
    /// A `tracks.csv` frame every this much εs.
    #[serde(default = "default_track_interval")]
    pub track_interval: f64,
    #[serde(default)]
    pub stress_source: StressSource,
    /// Give up a phase after this many steps.
    #[serde(default = "default_phase_limit")]
    pub max_phase_steps: u64,
}

fn default_phase_limit() -> u64 {
    200_000
}
