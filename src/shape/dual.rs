//! Forward-mode dual numbers with three partial derivatives, for exact
//! gradients of contact potentials with respect to one body's pose
//! (x, y, θ). Only the operations the narrow phase needs.
use std::ops::{Add, Div, Mul, Neg, Sub};

use glam::DVec2;

/// A value and its partial derivatives ∂/∂x, ∂/∂y, ∂/∂θ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct D3 {
    pub v: f64,
    pub d: [f64; 3],
}

impl D3 {
    /// A constant (zero derivatives).
    pub const fn cst(v: f64) -> Self {
        Self { v, d: [0.0; 3] }
    }

    pub fn sqrt(self) -> Self {
        let r = self.v.sqrt();
        let k = 0.5 / r;
        Self {
            v: r,
            d: self.d.map(|x| x * k),
        }
    }

    #[inline(always)]
    fn map2(self, o: Self, v: f64, da: f64, db: f64) -> Self {
        Self {
            v,
            d: [
                da * self.d[0] + db * o.d[0],
                da * self.d[1] + db * o.d[1],
                da * self.d[2] + db * o.d[2],
            ],
        }
    }
}

impl Add for D3 {
    type Output = D3;
    fn add(self, o: D3) -> D3 {
        self.map2(o, self.v + o.v, 1.0, 1.0)
    }
}

impl Sub for D3 {
    type Output = D3;
    fn sub(self, o: D3) -> D3 {
        self.map2(o, self.v - o.v, 1.0, -1.0)
    }
}

impl Mul for D3 {
    type Output = D3;
    fn mul(self, o: D3) -> D3 {
        self.map2(o, self.v * o.v, o.v, self.v)
    }
}

impl Div for D3 {
    type Output = D3;
    fn div(self, o: D3) -> D3 {
        // One division: d(a/b) = da/b − (a/b)·db/b.
        let r = 1.0 / o.v;
        let q = self.v / o.v;
        self.map2(o, q, r, -q * r)
    }
}

impl Mul<f64> for D3 {
    type Output = D3;
    fn mul(self, k: f64) -> D3 {
        D3 {
            v: self.v * k,
            d: self.d.map(|x| x * k),
        }
    }
}

impl Neg for D3 {
    type Output = D3;
    fn neg(self) -> D3 {
        self * -1.0
    }
}

/// A 2D point whose coordinates are [`D3`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3 {
    pub x: D3,
    pub y: D3,
}

impl V3 {
    pub const fn cst(p: DVec2) -> Self {
        Self {
            x: D3::cst(p.x),
            y: D3::cst(p.y),
        }
    }

    /// A point of a rigid body with centroid `centre`, as a function of the
    /// body's pose: ∂/∂x = (1, 0), ∂/∂y = (0, 1), ∂/∂θ = perp(p − centre).
    pub fn body_point(p: DVec2, centre: DVec2) -> Self {
        let r = p - centre;
        Self {
            x: D3 {
                v: p.x,
                d: [1.0, 0.0, -r.y],
            },
            y: D3 {
                v: p.y,
                d: [0.0, 1.0, r.x],
            },
        }
    }

    pub fn value(self) -> DVec2 {
        DVec2::new(self.x.v, self.y.v)
    }

    pub fn dot(self, o: V3) -> D3 {
        self.x * o.x + self.y * o.y
    }

    /// Dot product with a constant vector.
    pub fn dot_c(self, n: DVec2) -> D3 {
        self.x * n.x + self.y * n.y
    }

    pub fn length(self) -> D3 {
        self.dot(self).sqrt()
    }

    /// Rotated by +90°.
    pub fn perp(self) -> V3 {
        V3 {
            x: -self.y,
            y: self.x,
        }
    }

    pub fn scale(self, k: D3) -> V3 {
        V3 {
            x: self.x * k,
            y: self.y * k,
        }
    }
}

impl Add for V3 {
    type Output = V3;
    fn add(self, o: V3) -> V3 {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
        }
    }
}

impl Sub for V3 {
    type Output = V3;
    fn sub(self, o: V3) -> V3 {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derivatives_match_closed_forms() {
        let x = D3 {
            v: 2.0,
            d: [1.0, 0.0, 0.0],
        };
        let y = D3 {
            v: 3.0,
            d: [0.0, 1.0, 0.0],
        };
        let f = (x * y + x / y).sqrt() - y * 0.5;
        // f = sqrt(xy + x/y) − y/2
        let s = (6.0f64 + 2.0 / 3.0).sqrt();
        assert!((f.v - (s - 1.5)).abs() < 1e-15);
        assert!((f.d[0] - (3.0 + 1.0 / 3.0) / (2.0 * s)).abs() < 1e-14);
        assert!((f.d[1] - ((2.0 - 2.0 / 9.0) / (2.0 * s) - 0.5)).abs() < 1e-14);
        assert_eq!(f.d[2], 0.0);
        let p = V3::body_point(DVec2::new(1.0, 2.0), DVec2::new(0.5, 0.5));
        assert_eq!(p.x.d, [1.0, 0.0, -1.5]);
        assert_eq!(p.y.d, [0.0, 1.0, 0.5]);
    }
}
