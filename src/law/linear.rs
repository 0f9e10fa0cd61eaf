//! `linear` and `rolling_linear`: PFC's linear model with the deformability
//! method (kn = A·E*/L, A = 2·r·t, r = min(R1,R2), L = R1+R2; ball–wall
//! r = L = R1), ks = kn/kratio, incremental Coulomb shear, optional dashpots
//! (full mode: the dashpot acts while the bodies overlap, so the total normal
//! force may be slightly tensile just before separation, as PFC's default
//! dashpot mode 0), and for `rolling_linear` the rolling-resistance spring.
use super::params::{ParamReader, non_negative, positive};
use super::rolling::{dashpot, rolling, tangential};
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
        if let Some(k) = self.kn {
            return k;
        }
        let (r, l) = if r_b.is_finite() && r_a.is_finite() {
            (r_a.min(r_b), r_a + r_b)
        } else {
            let r = r_a.min(r_b);
            (r, r)
        };
        2.0 * r * thickness * self.emod / l
    }
}

impl ContactLaw for Linear {
    fn name(&self) -> &str {
        self.name
    }

    fn compute(&self, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
        let kn = self.normal_stiffness(input.curvature_a, input.curvature_b, input.thickness);
        let ks = kn / self.kratio;
        let cn = dashpot(self.normal_damping, input.effective_mass, kn);
        let elastic = kn * input.overlap;
        let fn_total = elastic - cn * input.normal_velocity;
        let cs = dashpot(self.shear_damping, input.effective_mass, ks);
        let (ft, sliding) = tangential(input, history, ks, cs, self.friction, elastic.max(0.0));
        let mr = rolling(input, history, ks, self.rolling_friction, elastic.max(0.0));
        ContactOutput {
            normal: fn_total,
            tangential: ft,
            rolling: mr,
            stiffness: kn,
            sliding,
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
