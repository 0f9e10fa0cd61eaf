//! The cohesive linear contact law of the examples (`custom_law.rs`,
//! `custom_cli.rs`): `my_law`, a linear spring–dashpot with Coulomb friction
//! and a constant cohesive pull `cohesion` (N) while the bodies overlap.
use grainbox::law::params::{ParamReader, non_negative, positive};
use grainbox::law::rolling::{dashpot, tangential};
use grainbox::law::{ContactInput, ContactLaw, ContactOutput, LawParams};
use grainbox::model::ContactHistory;

/// Linear spring with constant cohesion. Parameters live in the law
/// instance (one per material pair); per-contact state in `ContactHistory`.
#[derive(Clone, Debug)]
pub struct CohesiveLinear {
    kn: f64,
    kratio: f64,
    friction: f64,
    cohesion: f64,
    damping: f64,
}

impl CohesiveLinear {
    pub fn from_params(p: &LawParams) -> Result<Self, String> {
        let name = "my_law";
        // ParamReader reports missing and unknown parameters by name.
        let mut r = ParamReader::new(name, p);
        let kn = positive(name, "kn", r.required("kn")?)?;
        let kratio = positive(name, "kratio", r.optional("kratio", 2.0))?;
        let friction = non_negative(name, "friction", r.optional("friction", 0.0))?;
        let cohesion = non_negative(name, "cohesion", r.optional("cohesion", 0.0))?;
        let damping = non_negative(name, "damping", r.optional("damping", 0.0))?;
        r.finish(&[])?;
        Ok(Self {
            kn,
            kratio,
            friction,
            cohesion,
            damping,
        })
    }
}

impl ContactLaw for CohesiveLinear {
    fn name(&self) -> &str {
        "my_law"
    }

    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
        let elastic = self.kn * input.overlap.max(0.0);
        let cn = dashpot(self.damping, input.effective_mass, self.kn);
        // Normal force on body b along +normal; negative = attraction.
        let normal = elastic - cn * input.normal_velocity - self.cohesion;
        // The built-in incremental shear spring with its Coulomb cap; the
        // shear force is kept in `history.shear` along perp(normal).
        let ks = self.kn / self.kratio;
        let (tangential, sliding) = tangential(input, history, ks, 0.0, self.friction, elastic);
        ContactOutput {
            normal,
            tangential,
            rolling: 0.0,
            // dFn/dδ, used by servo walls.
            stiffness: self.kn,
            sliding,
        }
    }

    fn stiffness_estimate(&self, _r_a: f64, _r_b: f64, _thickness: f64) -> (f64, f64) {
        (self.kn, self.kn / self.kratio)
    }

    fn friction(&self) -> f64 {
        self.friction
    }

    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
    }
}
