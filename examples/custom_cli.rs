//! A downstream `grainbox` binary with its own contact law: every subcommand
//! (`run`, `check`, `list`, `diagnose`, `report`) knows `my_law`.
//!
//! `my_law` is the cohesive linear spring of `examples/custom_law.rs`
//! (Fn = kn·δ − cn·vn − Fc, Coulomb-capped shear spring ks = kn/kratio).
//!
//! ```text
//! cargo run --release --example custom_cli -- list
//! cargo run --release --example custom_cli -- run examples/scenes/cohesive_pair.ron --out runs/pair
//! ```
use std::process::ExitCode;

use grainbox::law::params::{ParamReader, non_negative, positive};
use grainbox::law::rolling::{dashpot, tangential};
use grainbox::law::{ContactInput, ContactLaw, ContactOutput, LawParams};
use grainbox::model::ContactHistory;
use grainbox::registry::Registry;

/// Linear spring with constant cohesion `cohesion` (N) while the bodies overlap.
#[derive(Clone, Debug)]
struct CohesiveLinear {
    kn: f64,
    kratio: f64,
    friction: f64,
    cohesion: f64,
    damping: f64,
}

impl CohesiveLinear {
    fn from_params(p: &LawParams) -> Result<Self, String> {
        let mut r = ParamReader::new("my_law", p);
        let law = Self {
            kn: positive("my_law", "kn", r.required("kn")?)?,
            kratio: positive("my_law", "kratio", r.optional("kratio", 2.0))?,
            friction: non_negative("my_law", "friction", r.optional("friction", 0.0))?,
            cohesion: non_negative("my_law", "cohesion", r.optional("cohesion", 0.0))?,
            damping: non_negative("my_law", "damping", r.optional("damping", 0.0))?,
        };
        r.finish(&[])?;
        Ok(law)
    }
}

impl ContactLaw for CohesiveLinear {
    fn name(&self) -> &str {
        "my_law"
    }

    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
        let elastic = self.kn * input.overlap.max(0.0);
        let cn = dashpot(self.damping, input.effective_mass, self.kn);
        let ks = self.kn / self.kratio;
        let (tangential, sliding) = tangential(input, history, ks, 0.0, self.friction, elastic);
        ContactOutput {
            normal: elastic - cn * input.normal_velocity - self.cohesion,
            tangential,
            rolling: 0.0,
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

fn main() -> ExitCode {
    let mut registry = Registry::default();
    registry
        .laws
        .register("my_law", |p| Ok(Box::new(CohesiveLinear::from_params(p)?)));
    grainbox::cli::main_with(registry)
}
