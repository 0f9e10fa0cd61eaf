//! The dual-number reference of the Winkler potential (test builds
//! only): forward-mode partials carried through every vertex, the chord
//! frame and the sweep, which the closed forms and the sweep of
//! [`super::potential`] are tested against.
use glam::DVec2;

use super::super::dual::{D3, V3};
use super::super::fixed::FixedVec;
use super::{Potential, Region};

/// The dual-number version of [`super::potential`] (forward-mode partials carried
/// through every vertex, the chord frame and the sweep): the reference the
/// closed form is tested against.
///
/// The Winkler potential of `region`; `subject` are the subject's vertices
/// (same frame as the region), `centre` its centroid, `lines[f]` = (outward
/// normal n, offset c) of clipper face f (n·x ≤ c inside), `ell` the
/// reference length ℓ. `None` when the region has no single chord (nested
/// bodies, several chords in deep overlaps) or is degenerate. `C` bounds
/// the number of region vertices (the clip buffer's capacity).
pub(crate) fn potential_dual<const C: usize>(
    region: &Region,
    subject: &[DVec2],
    centre: DVec2,
    lines: &[(DVec2, f64)],
    ell: f64,
) -> Option<Potential> {
    let k = region.v.len();
    let m = subject.len();
    if k < 3 || m < 3 {
        return None;
    }
    if k > C {
        return None;
    }
    // Subject vertex i (i ≤ m: face m − 1 ends at vertex 0).
    let sv = |i: usize| V3::body_point(subject[if i >= m { i - m } else { i }], centre);
    // Region vertices as functions of the subject's pose.
    let mut p = FixedVec::<V3, C>::new();
    let (mut start, mut end, mut runs) = (None, None, 0);
    for j in 0..k {
        let h = if j == 0 { k - 1 } else { j - 1 };
        let (cin, cout) = (region.on_clip[h], region.on_clip[j]);
        let (ein, eout) = (region.edge[h] as usize, region.edge[j] as usize);
        p.push(match (cin, cout) {
            (false, false) => sv(eout),
            (true, true) => V3::cst(region.v[j]),
            _ => {
                let (e, f) = if cin { (eout, ein) } else { (ein, eout) };
                let (n, c) = *lines.get(f)?;
                let wrap = |i: usize| if i >= m { i - m } else { i };
                let q = crossing(subject[wrap(e)], subject[wrap(e + 1)], centre, n, c)?;
                if cout {
                    start = Some(j);
                    runs += 1;
                } else {
                    end = Some(j);
                }
                q
            }
        });
    }
    let (Some(a), Some(b), 1) = (start, end, runs) else {
        return None;
    };
    let (q1, q2) = (p[a], p[b]);
    let chord = q2 - q1;
    let len = chord.length();
    if !(len.v > 0.0) {
        return None;
    }
    let t = chord.scale(D3::cst(1.0) / len);
    let nn = t.perp();
    // Chord-frame coordinates.
    let mut xs = FixedVec::<D3, C>::new();
    let mut ys = FixedVec::<D3, C>::new();
    for pj in p.iter() {
        let r = *pj - q1;
        xs.push(r.dot(t));
        ys.push(r.dot(nn));
    }
    let w = thickness_squared_integral(&xs, &ys)?;
    if !(w.v > 0.0) {
        return None;
    }
    let delta = (w * (1.0 / ell)).sqrt();
    let grad = DVec2::new(delta.d[0], delta.d[1]);
    let grad_turn = delta.d[2];
    let g = grad.length();
    if !(g > 0.0) || !grad.is_finite() || !grad_turn.is_finite() {
        return None;
    }
    let mid = 0.5 * (q1.value() + q2.value());
    // (point − centre) × grad = grad_turn, nearest to the chord midpoint.
    let mu = ((mid - centre).perp_dot(grad) - grad_turn) / g;
    Some(Potential {
        overlap: delta.v,
        grad,
        grad_len: g,
        inv_grad_len: 1.0 / g,
        grad_turn,
        point: mid + (grad / g).perp() * mu,
    })
}

/// The crossing of the subject's edge p0 → p1 (body points, centroid
/// `centre`) with the clipper line n·x = c, as a function of the subject's
/// pose. The same arithmetic as the dual-number expression
/// `p0 + (p1 − p0)·(c − n·p0)/(n·(p1 − p0))` with [`V3::body_point`]s,
/// without the products by the zero partials (∂(p1 − p0)/∂x = ∂/∂y = 0).
#[inline(always)]
fn crossing(p0: DVec2, p1: DVec2, centre: DVec2, n: DVec2, c: f64) -> Option<V3> {
    let (r0, r1) = (p0 - centre, p1 - centre);
    let e = p1 - p0;
    // ∂/∂θ of p0 and of e (a body point moves by perp(p − centre)).
    let (t0, te) = (
        DVec2::new(-r0.y, r0.x),
        DVec2::new(-r1.y + r0.y, r1.x - r0.x),
    );
    let den = e.x * n.x + e.y * n.y;
    if den.abs() < 1e-300 {
        return None;
    }
    let den_t = te.x * n.x + te.y * n.y;
    let num = c - (p0.x * n.x + p0.y * n.y);
    let num_d = [-n.x, -n.y, -(t0.x * n.x + t0.y * n.y)];
    let r = 1.0 / den;
    let s = num / den;
    let s_d = [num_d[0] * r, num_d[1] * r, num_d[2] * r + (-s * r) * den_t];
    let x = D3 {
        v: p0.x + e.x * s,
        d: [
            1.0 + e.x * s_d[0],
            e.x * s_d[1],
            t0.x + (te.x * s + e.x * s_d[2]),
        ],
    };
    let y = D3 {
        v: p0.y + e.y * s,
        d: [
            e.y * s_d[0],
            1.0 + e.y * s_d[1],
            t0.y + (te.y * s + e.y * s_d[2]),
        ],
    };
    Some(V3 { x, y })
}

/// ∫ g(X)² dX over a convex polygon given counter-clockwise in (X, Y),
/// g(X) the length of its cut at abscissa X: a sweep over the lower chain
/// (leftmost → rightmost, counter-clockwise) and the upper chain (the same
/// ends, clockwise), g piecewise linear between breakpoints.
fn thickness_squared_integral(xs: &[D3], ys: &[D3]) -> Option<D3> {
    let k = xs.len();
    let (mut lo, mut hi) = (0, 0);
    for j in 1..k {
        if xs[j].v < xs[lo].v {
            lo = j;
        }
        if xs[j].v > xs[hi].v {
            hi = j;
        }
    }
    if lo == hi {
        return None;
    }
    let next = |j: usize| if j + 1 == k { 0 } else { j + 1 };
    let prev = |j: usize| if j == 0 { k - 1 } else { j - 1 };
    // Chains as index walks from `lo` to `hi`.
    let (mut a, mut b) = (lo, lo); // current vertex on the lower / upper chain
    let x0v = xs[lo].v;
    // Skip vertical edges at the left end.
    while a != hi && xs[next(a)].v <= x0v {
        a = next(a);
    }
    while b != hi && xs[prev(b)].v <= x0v {
        b = prev(b);
    }
    let mut x0 = xs[lo];
    let (mut yl0, mut yu0) = (ys[a], ys[b]);
    let mut w = D3::cst(0.0);
    let mut guard = 0;
    while a != hi && b != hi {
        guard += 1;
        if guard > 2 * k + 2 {
            return None;
        }
        let (na, nb) = (next(a), prev(b));
        let x1 = if xs[na].v <= xs[nb].v { xs[na] } else { xs[nb] };
        let yl1 = if xs[na].v <= x1.v {
            ys[na]
        } else {
            interpolate(xs, ys, a, na, x1)
        };
        let yu1 = if xs[nb].v <= x1.v {
            ys[nb]
        } else {
            interpolate(xs, ys, b, nb, x1)
        };
        let (g0, g1) = (yu0 - yl0, yu1 - yl1);
        w = w + (x1 - x0) * (g0 * g0 + g0 * g1 + g1 * g1) * (1.0 / 3.0);
        x0 = x1;
        yl0 = yl1;
        yu0 = yu1;
        if xs[na].v <= x1.v {
            a = na;
            while a != hi && xs[next(a)].v <= x1.v {
                a = next(a);
            }
            yl0 = ys[a];
        }
        if xs[nb].v <= x1.v {
            b = nb;
            while b != hi && xs[prev(b)].v <= x1.v {
                b = prev(b);
            }
            yu0 = ys[b];
        }
    }
    Some(w)
}

/// The ordinate at abscissa `x` on the edge from vertex `i` to vertex `j`
/// (that of `j` for a vertical edge).
#[inline(always)]
fn interpolate(xs: &[D3], ys: &[D3], i: usize, j: usize, x: D3) -> D3 {
    let dx = xs[j] - xs[i];
    if dx.v <= 0.0 {
        return ys[j];
    }
    ys[i] + (ys[j] - ys[i]) * ((x - xs[i]) / dx)
}

mod tests {
    use super::*;

    fn d(v: f64) -> D3 {
        D3::cst(v)
    }

    #[test]
    fn thickness_integral_closed_forms() {
        // Rectangle 3 × 2: ∫ 2² dX = 12.
        let (xs, ys) = (
            [d(0.0), d(3.0), d(3.0), d(0.0)],
            [d(0.0), d(0.0), d(2.0), d(2.0)],
        );
        assert!((thickness_squared_integral(&xs, &ys).unwrap().v - 12.0).abs() < 1e-12);
        // Triangle (0,0), (4,0), (0,3): g = 3(1 − X/4), ∫ g² = 9·4/3 = 12.
        let (xs, ys) = ([d(0.0), d(4.0), d(0.0)], [d(0.0), d(0.0), d(3.0)]);
        assert!((thickness_squared_integral(&xs, &ys).unwrap().v - 12.0).abs() < 1e-12);
        // Rhombus with diagonals 4 (along X) and 2: g = 2(1 − |X−2|/2), ∫ g² = 2·(4·2/3) = 16/3.
        let (xs, ys) = (
            [d(0.0), d(2.0), d(4.0), d(2.0)],
            [d(0.0), d(-1.0), d(0.0), d(1.0)],
        );
        assert!((thickness_squared_integral(&xs, &ys).unwrap().v - 16.0 / 3.0).abs() < 1e-12);
    }
}
