//! `hertz_mindlin`: PFC's Hertz model. R̂ = 2R1R2/(R1+R2) (ball–wall 2R1),
//! hn = 2G√(2R̂)/(3(1−ν)), Fn = hn·δ^1.5; tangent shear stiffness
//! ks = 2(G²·3(1−ν)·R̂)^(1/3)/(2−ν)·Fn^(1/3) (initial Mindlin stiffness, no
//! partial slip), incremental Coulomb shear; optional dashpots by damping
//! ratio on the tangent stiffness; optional rolling resistance.
use glam::DVec2;

use super::params::{ParamReader, non_negative, positive};
use super::rolling::{rolling, tangential};
use super::{ContactInput, ContactLaw, ContactOutput, LawParams};
use crate::model::ContactHistory;

#[derive(Clone, Debug)]
pub struct HertzMindlin {
    pub shear_modulus: f64,
    pub poisson: f64,
    pub friction: f64,
    pub rolling_friction: f64,
    pub normal_damping: f64,
    pub shear_damping: f64,
    /// Reference overlap ratio δ/R̂ for the stiffness estimate (time step).
    pub reference_overlap: f64,
}

impl HertzMindlin {
    pub fn from_params(p: &LawParams) -> Result<Self, String> {
        let name = "hertz_mindlin";
        let mut r = ParamReader::new(name, p);
        let shear_modulus = positive(name, "shear_modulus", r.required("shear_modulus")?)?;
        let poisson = r.required("poisson")?;
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(format!(
                "law `{name}`: `poisson` must lie in (-1, 0.5), got {poisson}"
            ));
        }
        let friction = non_negative(name, "friction", r.optional("friction", 0.0))?;
        let rolling_friction = non_negative(
            name,
            "rolling_friction",
            r.optional("rolling_friction", 0.0),
        )?;
        let normal_damping =
            non_negative(name, "normal_damping", r.optional("normal_damping", 0.0))?;
        let shear_damping = non_negative(name, "shear_damping", r.optional("shear_damping", 0.0))?;
        if normal_damping >= 1.0 {
            return Err(format!(
                "law `{name}`: `normal_damping` is a damping ratio and must be < 1, got {normal_damping}"
            ));
        }
        let reference_overlap = positive(
            name,
            "reference_overlap",
            r.optional("reference_overlap", 0.01),
        )?;
        r.finish(&[])?;
        Ok(Self {
            shear_modulus,
            poisson,
            friction,
            rolling_friction,
            normal_damping,
            shear_damping,
            reference_overlap,
        })
    }

    /// R̂ = 2R1R2/(R1+R2), 2R1 against a wall.
    #[inline]
    pub fn r_hat(r_a: f64, r_b: f64) -> f64 {
        2.0 * super::harmonic(r_a, r_b)
    }

    /// hn = 2G√(2R̂)/(3(1−ν)).
    pub fn hn(&self, r_hat: f64) -> f64 {
        2.0 * self.shear_modulus * (2.0 * r_hat).sqrt() / (3.0 * (1.0 - self.poisson))
    }

    /// Tangent shear stiffness at normal force `fn_` (PFC's form).
    pub fn ks(&self, r_hat: f64, fn_: f64) -> f64 {
        let g = self.shear_modulus;
        let nu = self.poisson;
        2.0 * (g * g * 3.0 * (1.0 - nu) * r_hat).cbrt() / (2.0 - nu) * fn_.max(0.0).cbrt()
    }

    /// The same stiffness from the overlap: with Fn = hn·δ^1.5 the PFC form
    /// reduces to ks = 2√2·G·√(R̂·δ)/(2−ν) (= 8G*a, a = √(R*δ)); no cube roots.
    #[inline]
    pub fn ks_from_overlap(&self, r_hat: f64, overlap: f64) -> f64 {
        2.0 * std::f64::consts::SQRT_2 * self.shear_modulus * (r_hat * overlap.max(0.0)).sqrt()
            / (2.0 - self.poisson)
    }
}

/// The law's constants for one evaluation (hoisted out of a batch).
#[derive(Clone, Copy, Debug)]
struct Consts {
    /// hn·√δ = c_a·√(R̂δ): c_a = 2√2·G/(3(1−ν)).
    c_a: f64,
    /// ks = c_ks·√(R̂δ): c_ks = 2√2·G/(2−ν).
    c_ks: f64,
    /// cn = c_cn·√(m*·√(R̂δ)): c_cn = 2βn·√(1.5·c_a) (dashpot on kn = 1.5·c_a·√(R̂δ)).
    c_cn: f64,
    /// cs = c_cs·√(m*·√(R̂δ)): c_cs = 2βs·√c_ks.
    c_cs: f64,
    damped: bool,
    friction: f64,
    rolling_friction: f64,
}

impl HertzMindlin {
    fn consts(&self) -> Consts {
        let g = self.shear_modulus;
        let nu = self.poisson;
        let c_a = 2.0 * std::f64::consts::SQRT_2 * g / (3.0 * (1.0 - nu));
        let c_ks = 2.0 * std::f64::consts::SQRT_2 * g / (2.0 - nu);
        let c_cn = if self.normal_damping > 0.0 {
            2.0 * self.normal_damping * (1.5 * c_a).sqrt()
        } else {
            0.0
        };
        let c_cs = if self.shear_damping > 0.0 {
            2.0 * self.shear_damping * c_ks.sqrt()
        } else {
            0.0
        };
        Consts {
            c_a,
            c_ks,
            c_cn,
            c_cs,
            damped: c_cn > 0.0 || c_cs > 0.0,
            friction: self.friction,
            rolling_friction: self.rolling_friction,
        }
    }
}

/// One contact. With q = √(R̂δ): hn·√δ = c_a·q, Fn_el = c_a·q·δ,
/// kn = 1.5·c_a·q, ks = c_ks·q, and both dashpots c = 2β√(m*·k) share
/// √(m*·q): two square roots per contact.
#[inline(always)]
fn eval(k: &Consts, input: &ContactInput, history: &mut ContactHistory) -> ContactOutput {
    let r_hat = HertzMindlin::r_hat(input.curvature_a, input.curvature_b);
    let d = input.overlap.max(0.0);
    let q = (r_hat * d).sqrt();
    let sm = if k.damped {
        (input.effective_mass * q).sqrt()
    } else {
        0.0
    };
    eval_with(k, input, history, q, sm)
}

/// [`eval`] given q = √(R̂δ) and sm = √(m*·q) (0 when undamped).
#[inline(always)]
fn eval_with(
    k: &Consts,
    input: &ContactInput,
    history: &mut ContactHistory,
    q: f64,
    sm: f64,
) -> ContactOutput {
    let d = input.overlap.max(0.0);
    let a = k.c_a * q;
    let elastic = a * d;
    let kn = 1.5 * a;
    let ks = k.c_ks * q;
    let (cn, cs) = if k.damped {
        (k.c_cn * sm, k.c_cs * sm)
    } else {
        (0.0, 0.0)
    };
    let fn_total = elastic - cn * input.normal_velocity;
    let (ft, sliding) = tangential(input, history, ks, cs, k.friction, elastic);
    let mr = rolling(input, history, ks, k.rolling_friction, elastic);
    ContactOutput {
        normal: fn_total,
        tangential: ft,
        rolling: mr,
        stiffness: kn,
        sliding,
    }
}

/// q = √(R̂δ) and sm = √(m*·q) of two contacts at once: one two-lane
/// division and two two-lane square roots (IEEE-exact like the scalar
/// ones, so the same bits) instead of a division and two square roots
/// per contact. A lane with a flat surface (infinite radius) takes the
/// scalar R̂.
#[inline(always)]
fn roots2(k: &Consts, x: &ContactInput, y: &ContactInput) -> ([f64; 2], [f64; 2]) {
    let (ra, rb) = (
        DVec2::new(x.curvature_a, y.curvature_a),
        DVec2::new(x.curvature_b, y.curvature_b),
    );
    let mut harm = (ra * rb) / (ra + rb);
    if !(ra.is_finite() && rb.is_finite()) {
        harm = DVec2::new(
            super::harmonic(x.curvature_a, x.curvature_b),
            super::harmonic(y.curvature_a, y.curvature_b),
        );
    }
    let d = DVec2::new(x.overlap.max(0.0), y.overlap.max(0.0));
    let q = sqrt2((2.0 * harm) * d);
    let sm = if k.damped {
        sqrt2(DVec2::new(x.effective_mass, y.effective_mass) * q)
    } else {
        DVec2::ZERO
    };
    (q.to_array(), sm.to_array())
}

/// Both lanes' square roots (one `sqrtpd`: LLVM pairs the two lanes).
#[inline(always)]
fn sqrt2(v: DVec2) -> DVec2 {
    DVec2::new(v.x.sqrt(), v.y.sqrt())
}

impl ContactLaw for HertzMindlin {
    fn name(&self) -> &str {
        "hertz_mindlin"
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
        let pairs = inputs.len() / 2;
        for i in 0..pairs {
            let (x, y) = (&inputs[2 * i], &inputs[2 * i + 1]);
            let (q, sm) = roots2(&k, x, y);
            out[2 * i] = eval_with(&k, x, &mut histories[2 * i], q[0], sm[0]);
            out[2 * i + 1] = eval_with(&k, y, &mut histories[2 * i + 1], q[1], sm[1]);
        }
        if inputs.len() % 2 == 1 {
            let last = inputs.len() - 1;
            out[last] = eval(&k, &inputs[last], &mut histories[last]);
        }
    }

    fn stiffness_estimate(&self, r_a: f64, r_b: f64, _thickness: f64) -> (f64, f64) {
        let r_hat = Self::r_hat(r_a, r_b);
        let hn = self.hn(r_hat);
        let d = self.reference_overlap * r_hat;
        let fn_ = hn * d.powf(1.5);
        (1.5 * hn * d.sqrt(), self.ks(r_hat, fn_))
    }

    fn friction(&self) -> f64 {
        self.friction
    }
    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The batch (two contacts at a time, `roots2`) gives the bits of
    /// one contact at a time, for odd and even batches, with wall lanes
    /// (infinite radius) and with and without dashpots.
    #[test]
    fn batch_matches_single_contacts_bit_for_bit() {
        for damping in [0.0, 0.05] {
            let p: LawParams = [
                ("shear_modulus".to_string(), 26e9),
                ("poisson".to_string(), 0.3),
                ("friction".to_string(), 0.2),
                ("normal_damping".to_string(), damping),
                ("shear_damping".to_string(), damping),
            ]
            .into();
            let law = HertzMindlin::from_params(&p).unwrap();
            let inputs: Vec<ContactInput> = (0..7)
                .map(|k| {
                    let x = k as f64;
                    ContactInput {
                        overlap: if k == 3 { -1e-6 } else { 1e-6 * (1.0 + x) },
                        normal_velocity: 0.01 * (x - 3.0),
                        tangential_velocity: 0.02 * (2.0 - x),
                        relative_spin: 0.1 * x,
                        curvature_a: 1e-3 * (1.0 + 0.1 * x),
                        curvature_b: if k % 3 == 1 {
                            f64::INFINITY
                        } else {
                            2e-3 / (1.0 + x)
                        },
                        effective_mass: 1e-3 * (2.0 + x),
                        thickness: 0.05,
                        dt: 1e-6,
                        wall: k % 3 == 1,
                    }
                })
                .collect();
            let start = |k: usize| ContactHistory {
                shear: if k == 5 { 1.0 } else { 1e-3 * k as f64 },
                ..Default::default()
            };
            for n in [1, 2, 6, 7] {
                let mut hist: Vec<ContactHistory> = (0..n).map(start).collect();
                let mut out = vec![law.compute(&inputs[0], &mut start(0)); n];
                law.compute_batch(&inputs[..n], &mut hist, &mut out);
                for k in 0..n {
                    let mut h = start(k);
                    let one = law.compute(&inputs[k], &mut h);
                    let bits = |o: &ContactOutput| {
                        [o.normal, o.tangential, o.rolling, o.stiffness].map(f64::to_bits)
                    };
                    assert_eq!(bits(&out[k]), bits(&one), "n {n} contact {k}");
                    assert_eq!(out[k].sliding, one.sliding, "n {n} contact {k}");
                    assert_eq!(hist[k], h, "n {n} contact {k}");
                }
            }
        }
    }

    #[test]
    fn shear_stiffness_forms_agree() {
        let p: LawParams = [
            ("shear_modulus".to_string(), 26e9),
            ("poisson".to_string(), 0.3),
        ]
        .into();
        let law = HertzMindlin::from_params(&p).unwrap();
        for (r_hat, d) in [(0.003, 1e-5), (0.006, 3e-5), (0.01, 2e-7)] {
            let fn_ = law.hn(r_hat) * f64::powf(d, 1.5);
            let a = law.ks(r_hat, fn_);
            let b = law.ks_from_overlap(r_hat, d);
            assert!((a - b).abs() < 1e-9 * a, "{a} vs {b}");
        }
    }
}
