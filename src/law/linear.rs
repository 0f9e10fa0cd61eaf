//! `linear` and `rolling_linear`: PFC's linear model with the deformability
//! method (kn = A·E*/L, A = 2·r·t, r = min(R1,R2), L = R1+R2; ball–wall
//! r = L = R1), ks = kn/kratio, incremental Coulomb shear, optional dashpots
//! (full mode: the dashpot acts while the bodies overlap, so the total normal
//! force may be slightly tensile just before separation, as PFC's default
//! dashpot mode 0), and for `rolling_linear` the rolling-resistance spring.
use super::params::{ParamReader, non_negative, positive};
use super::rolling::{rolling, tangential};
use super::{ContactInput, ContactLaw, ContactOutput, LawParams};
use crate::model::ContactHistory;

#[derive(Clone, Debug)]
pub struct Linear {
    name: &'static str,
    /// Effective modulus E* (Pa); ignored when `kn` is set.
    pub emod: f64,
    /// Fixed normal stiffness (N/m), overriding the deformability method.
    pub kn: Option<f64>,
    pub kratio: f64,
    pub friction: f64,
    pub rolling_friction: f64,
    pub normal_damping: f64,
    pub shear_damping: f64,
}

impl Linear {
    pub fn from_params(name: &'static str, p: &LawParams) -> Result<Self, String> {
        let mut r = ParamReader::new(name, p);
        let kn = p.get("kn").copied();
        let emod = if kn.is_some() {
            r.optional("emod", 0.0)
        } else {
            positive(name, "emod", r.required("emod")?)?
        };
        if let Some(k) = kn {
            positive(name, "kn", k)?;
        }
        let kratio = positive(name, "kratio", r.optional("kratio", 2.0))?;
        let friction = non_negative(name, "friction", r.optional("friction", 0.0))?;
        let rolling_friction = if name == "rolling_linear" {
            non_negative(name, "rolling_friction", r.required("rolling_friction")?)?
        } else {
            0.0
        };
        let normal_damping =
            non_negative(name, "normal_damping", r.optional("normal_damping", 0.0))?;
        let shear_damping = non_negative(name, "shear_damping", r.optional("shear_damping", 0.0))?;
        if normal_damping >= 1.0 {
            return Err(format!(
                "law `{name}`: `normal_damping` is a damping ratio and must be < 1, got {normal_damping}"
            ));
        }
        r.finish(&["kn"])?;
        Ok(Self {
            name,
            emod,
            kn,
            kratio,
            friction,
            rolling_friction,
            normal_damping,
            shear_damping,
        })
    }

    fn normal_stiffness(&self, r_a: f64, r_b: f64, thickness: f64) -> f64 {
        match self.kn {
            Some(k) => k,
            None => deformability(self.emod, r_a, r_b, thickness),
        }
    }
}

/// The law's constants for one evaluation (hoisted out of a batch).
#[derive(Clone, Copy, Debug)]
struct Consts {
    kn: Option<f64>,
    emod: f64,
    kratio: f64,
    /// cn = c_cn·√(m*·kn): c_cn = 2βn.
    c_cn: f64,
    /// cs = c_cs·√(m*·kn): c_cs = 2βs/√kratio (ks = kn/kratio).
    c_cs: f64,
    damped: bool,
    friction: f64,
    rolling_friction: f64,
}

impl Linear {
    fn consts(&self) -> Consts {
        let c_cn = if self.normal_damping > 0.0 {
            2.0 * self.normal_damping
        } else {
            0.0
        };
        let c_cs = if self.shear_damping > 0.0 {
            2.0 * self.shear_damping / self.kratio.sqrt()
        } else {
            0.0
        };
        Consts {
            kn: self.kn,
            emod: self.emod,
            kratio: self.kratio,
            c_cn,
            c_cs,
            damped: c_cn > 0.0 || c_cs > 0.0,
            friction: self.friction,
            rolling_friction: self.rolling_friction,
        }
    }
}

/// One contact: one square root for both dashpots (√(m*·kn)).
#[inline(always)]
fn eval(k: &Consts, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
    let kn = match k.kn {
        Some(kn) => kn,
        None => deformability(
            k.emod,
            input.curvature_a,
            input.curvature_b,
            input.thickness,
        ),
    };
    let ks = kn / k.kratio;
    let (cn, cs) = if k.damped {
        let sm = (input.effective_mass * kn).sqrt();
        (k.c_cn * sm, k.c_cs * sm)
    } else {
        (0.0, 0.0)
    };
    let elastic = kn * input.overlap;
    let fn_total = elastic - cn * input.normal_velocity;
    let (ft, sliding) = tangential(input, history, ks, cs, k.friction, elastic.max(0.0));
    let mr = rolling(input, history, ks, k.rolling_friction, elastic.max(0.0));
    ContactOutput {
        normal: fn_total,
        tangential: ft,
        rolling: mr,
        stiffness: kn,
        sliding,
    }
}

/// kn = 2·r·t·E*/L, r = min(R1, R2), L = R1 + R2 (ball–wall r = L = R1).
#[inline(always)]
fn deformability(emod: f64, r_a: f64, r_b: f64, thickness: f64) -> f64 {
    let (r, l) = if r_b.is_finite() && r_a.is_finite() {
        (r_a.min(r_b), r_a + r_b)
    } else {
        let r = r_a.min(r_b);
        (r, r)
    };
    2.0 * r * thickness * emod / l
}

impl ContactLaw for Linear {
    fn name(&self) -> &str {
        self.name
    }

    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
        eval(&self.consts(), input, history)
    }

    fn compute_batch(
        &self,
        inputs: &[ContactInput],
        histories: &mut [ContactHistory],
        out: &mut [ContactOutput],
    ) {
        let k = self.consts();
        for ((input, history), o) in inputs.iter().zip(histories).zip(out) {
            *o = eval(&k, input, history);
        }
    }

    fn stiffness_estimate(&self, r_a: f64, r_b: f64, thickness: f64) -> (f64, f64) {
        let kn = self.normal_stiffness(r_a, r_b, thickness);
        (kn, kn / self.kratio)
    }

    fn friction(&self) -> f64 {
        self.friction
    }
    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
    }
}
