//! Contact laws, LAMMPS `pair granular` style: a law is a normal sub-model,
//! a tangential sub-model and a rolling sub-model, chosen by name; its
//! parameters live in the law instance, its per-contact state in
//! [`crate::model::ContactHistory`]. A law never looks at shapes: it gets a
//! [`ContactInput`].

pub mod hertz_mindlin;
pub mod interactions;
pub mod linear;
pub mod params;
pub mod registry;
pub mod rolling;

use crate::model::ContactHistory;
pub use interactions::Interactions;
pub use params::LawParams;
pub use registry::{LawFactory, LawRegistry};

/// What a law sees of one contact.
#[derive(Clone, Copy, Debug)]
pub struct ContactInput {
    /// Overlap (m), > 0 in contact. With `schedule.fuse_contact_passes` a
    /// law also sees, once, a contact that has just separated (last step's
    /// geometry); that contact is then despawned with what the law wrote.
    pub overlap: f64,
    /// Relative normal velocity (m/s) of b with respect to a along the
    /// normal; negative when approaching.
    pub normal_velocity: f64,
    /// Relative tangential velocity at the contact point (m/s) of b w.r.t. a
    /// along the tangent `perp(normal)`.
    pub tangential_velocity: f64,
    /// Relative angular velocity ω_b − ω_a (rad/s).
    pub relative_spin: f64,
    /// Radii of curvature of the two surfaces (m; `f64::INFINITY` for a wall).
    pub curvature_a: f64,
    pub curvature_b: f64,
    /// Effective mass m_a m_b/(m_a+m_b) (kg; m_a for a wall).
    pub effective_mass: f64,
    /// Body thickness (m).
    pub thickness: f64,
    pub dt: f64,
    /// Whether b is a wall.
    pub wall: bool,
}

impl ContactInput {
    /// Smaller of the two radii (wall: the particle's).
    pub fn min_radius(&self) -> f64 {
        self.curvature_a.min(self.curvature_b)
    }
    /// R1 + R2, or R1 for a wall (PFC's deformability convention).
    pub fn sum_radius(&self) -> f64 {
        if self.curvature_b.is_finite() && self.curvature_a.is_finite() {
            self.curvature_a + self.curvature_b
        } else {
            self.min_radius()
        }
    }
    /// Effective radius R1R2/(R1+R2), or R1 for a wall.
    pub fn effective_radius(&self) -> f64 {
        harmonic(self.curvature_a, self.curvature_b)
    }
}

/// R1R2/(R1+R2) with infinite radii handled (flat surfaces).
#[inline]
pub fn harmonic(r1: f64, r2: f64) -> f64 {
    match (r1.is_finite(), r2.is_finite()) {
        (true, true) => r1 * r2 / (r1 + r2),
        (true, false) => r1,
        (false, true) => r2,
        (false, false) => f64::INFINITY,
    }
}

/// What a law returns: normal force (repulsive when positive; the built-in laws
/// do not clamp it, so a dashpot can make it slightly attractive just
/// before separation), tangential force and rolling moment on body b, and the current normal tangent stiffness dFn/dδ.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactOutput {
    pub normal: f64,
    pub tangential: f64,
    pub rolling: f64,
    pub stiffness: f64,
    pub sliding: bool,
}

/// A contact law. Implementations must be deterministic and free of side
/// effects other than on `history`.
pub trait ContactLaw: Send + Sync + 'static {
    /// Registered name (as scenes spell it).
    fn name(&self) -> &str;
    /// Forces for one contact; updates the history in place.
    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput;
    /// Forces for a run of contacts of this law: `out[k]` and `histories[k]`
    /// for `inputs[k]` (the three slices have the same length). The default
    /// calls [`ContactLaw::compute`] for each (statically dispatched, so it
    /// inlines); a law may override it to hoist its constants, but each
    /// contact's result must not depend on the others in the batch (the
    /// batches depend on the thread count).
    fn compute_batch(
        &self,
        inputs: &[ContactInput],
        histories: &mut [ContactHistory],
        out: &mut [ContactOutput],
    ) {
        for ((input, history), o) in inputs.iter().zip(histories).zip(out) {
            *o = self.compute(input, history);
        }
    }
    /// Upper estimate of the normal and tangential stiffness (N/m) of a
    /// contact between surfaces of radii `r_a`, `r_b` (INFINITY for a wall),
    /// used for the critical time step.
    fn stiffness_estimate(&self, r_a: f64, r_b: f64, thickness: f64) -> (f64, f64);
    /// Coulomb friction coefficient (the protocol may switch it, e.g. to zero
    /// during sample generation).
    fn friction(&self) -> f64;
    fn set_friction(&mut self, mu: f64);
}
