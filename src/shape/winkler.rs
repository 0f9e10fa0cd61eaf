//! The elastic-foundation (Winkler) potential of a polygon overlap, for
//! [`super::OverlapMeasure::Winkler`].
//!
//! The overlap region of two convex bodies is cut by the chord q₁q₂ joining
//! the two points where their boundaries cross. Let X run along the chord
//! and g(X) be the thickness of the region across it. The contact is a bed
//! of springs along the chord: its energy is proportional to
//! W = ∫ g(X)² dX. The overlap handed to the law is δ = √(W/ℓ), ℓ a length
//! fixed per pair, so that a face pressed flat on a face by d gives
//! δ = d·√(L/ℓ) ≈ d, and the linear law's energy ½kδ² is exactly the bed's.
//! A tilt θ of that face adds s³θ²/12 to W (the rotational stiffness of a
//! real face contact), a corner entering a face gives F ∝ d² (linear law)
//! and the force resultant sits where the bed pushes hardest.
//!
//! W is a C¹ function of the configuration, and its gradient with respect
//! to the subject body's pose is exact, so the force is the exact gradient
//! of the energy. It is computed in closed form: for a triangular region
//! (a corner in a face) W = (2A)²/(3L), for the quadrilateral of a face
//! across a face (one corner of each body inside the other) W is the
//! integral of two tents over the chord, and for the trapezoid of a face
//! in a face (two corners of one body inside the other) the integral of
//! the polyline through the two corners, each differentiated through the
//! points that define it; any other region goes through a sweep
//! that accumulates, with W, its first variation under the subject's
//! motion (a boundary integral) and under the chord frame's turn. The
//! crossings slide along the clipper's lines. The narrow phase calls the
//! closed forms directly when it recognises their regions without
//! clipping ([`triangle_potential`], [`quad_delta`],
//! [`trapezoid_potential`], see `super::corner`). The forward-mode
//! dual-number first version (`reference::potential_dual`, test builds
//! only) is the reference the unit tests compare these with.
//!
//! The crossings, the chord frame, the triangle's and the quadrilateral's
//! closed forms, `pose_gradient` and `finish` are written once over
//! [`Real`]: the scalar path runs them on `f64`, `super::noted4` on four
//! contacts at once in vector lanes, with the same bits.
use glam::DVec2;

use super::fixed::FixedVec;
use super::num::{Mask, Real, Vector};

#[cfg(test)]
mod reference;
#[cfg(test)]
pub(crate) use reference::potential_dual;

/// δ and its gradient with respect to the subject's pose.
#[derive(Clone, Copy, Debug)]
pub struct Potential {
    /// δ = √(W/ℓ).
    pub overlap: f64,
    /// ∂δ/∂x of the subject.
    pub grad: DVec2,
    /// |∂δ/∂x|.
    pub grad_len: f64,
    /// 1/|∂δ/∂x|.
    pub inv_grad_len: f64,
    /// ∂δ/∂θ of the subject about its centroid.
    pub grad_turn: f64,
    /// The point on the line of action nearest to the chord midpoint.
    pub point: DVec2,
}

/// [`Potential`] over [`Real`] (one contact or four lanes).
#[derive(Clone, Copy, Debug)]
pub(super) struct Delta<T: Real> {
    pub overlap: T,
    pub grad: T::V,
    pub grad_len: T,
    pub inv_grad_len: T,
    pub grad_turn: T,
    pub point: T::V,
}

impl From<Delta<f64>> for Potential {
    #[inline(always)]
    fn from(d: Delta<f64>) -> Self {
        Potential {
            overlap: d.overlap,
            grad: d.grad,
            grad_len: d.grad_len,
            inv_grad_len: d.inv_grad_len,
            grad_turn: d.grad_turn,
            point: d.point,
        }
    }
}

/// The overlap region as the clipper left it: vertices (counter-clockwise),
/// and for the edge leaving each vertex whether it lies on the clipper and
/// the index of the face it lies on (subject face or clipper line).
pub struct Region<'a> {
    pub v: &'a [DVec2],
    pub on_clip: &'a [bool],
    pub edge: &'a [u16],
}

/// W and ∂W/∂pose (x, y, θ about the subject's centroid).
type Variation = (f64, [f64; 3]);

/// The Winkler potential of `region`; `subject` are the subject's vertices
/// (same frame as the region), `centre` its centroid, `lines[f]` = (outward
/// normal n, offset c) of clipper face f (n·x ≤ c inside), `ell` the
/// reference length ℓ. `None` when the region has no single chord (nested
/// bodies, several chords in deep overlaps) or is degenerate. `C` bounds
/// the number of region vertices (the clip buffer's capacity).
///
/// The gradient is in closed form: W = (2A)²/(3L) for a triangle
/// (`triangle`), two tents over the chord for the quadrilateral of a face
/// across a face (`quad`), the polyline of a face in a face
/// (`trapezoid`), each differentiated through its defining points;
/// otherwise (`general`) the shape derivative of W under the subject's
/// rigid motion (a boundary integral over the subject's part of the
/// region's boundary) plus the turn of the chord frame. The crossings
/// slide along the clipper's lines. The sweep's values use the arithmetic
/// of `potential_dual`'s value parts (the same W to round-off); the
/// closed forms agree with it to round-off (≈ 1e-12 relative).
pub fn potential<const C: usize>(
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
    let (start, end) = chord_ends(&region.on_clip[..k])?;
    let (x1, x2) = (
        crossing_at(region, subject, lines, start)?,
        crossing_at(region, subject, lines, end)?,
    );
    let ch = ChordFrame::new(&x1, &x2, &mut true)?;
    let (w, gw) = if let Some(r) = closed(region, subject, centre, &x1, &x2, &ch, start, end) {
        r
    } else {
        let (t, inv) = (ch.t, ch.inv);
        general::<C>(region, subject, centre, &x1, &x2, t, inv, start, end)?
    };
    finish(w, gw, &x1, &x2, centre, ell, &mut true).map(Potential::from)
}

/// The region's vertices where the boundary passes from the subject to
/// the clipper (q1: the clipper run starts) and back (q2), from `on_clip`
/// (whether the edge leaving each vertex is the clipper's); `None` unless
/// there is exactly one clipper run.
#[inline(always)]
fn chord_ends(on_clip: &[bool]) -> Option<(usize, usize)> {
    let k = on_clip.len();
    if k <= 32 {
        // Bit masks: bit j of `prev` is on_clip[j − 1] (cyclically).
        let mut mask = 0u32;
        for (j, &c) in on_clip.iter().enumerate() {
            mask |= u32::from(c) << j;
        }
        let full = u32::MAX >> (32 - k);
        let prev = ((mask << 1) | (mask >> (k - 1))) & full;
        let (starts, ends) = (mask & !prev, !mask & prev);
        if starts.count_ones() != 1 {
            return None;
        }
        Some((
            starts.trailing_zeros() as usize,
            ends.trailing_zeros() as usize,
        ))
    } else {
        let (mut start, mut end, mut runs) = (0, 0, 0);
        let mut cin = on_clip[k - 1];
        for (j, &cout) in on_clip.iter().enumerate() {
            if cin != cout {
                if cout {
                    start = j;
                    runs += 1;
                } else {
                    end = j;
                }
            }
            cin = cout;
        }
        if runs != 1 {
            return None;
        }
        Some((start, end))
    }
}

/// W and ∂W/∂pose in closed form when the region (chord ends `start`,
/// `end`) is a triangle, the quadrilateral of a face across a face or the
/// trapezoid of a face in a face whose corners project inside the chord;
/// `None` otherwise (the sweep decides).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn closed(
    region: &Region,
    subject: &[DVec2],
    centre: DVec2,
    x1: &Crossing,
    x2: &Crossing,
    ch: &ChordFrame<f64>,
    start: usize,
    end: usize,
) -> Option<Variation> {
    let m = subject.len();
    match region.v.len() {
        3 => {
            // The corner: the vertex that is neither crossing. Its in- and
            // out-edges are both the subject's or both the clipper's.
            let j = 3 - start - end;
            let moving = !region.on_clip[j];
            let p = if moving {
                subject[wrap_index(region.edge[j] as usize, m)]
            } else {
                region.v[j]
            };
            triangle(centre, x1, x2, ch, p, moving, &mut true)
        }
        4 => {
            // q1, C, q2, S: the clipper's corner after q1, the subject's
            // after q2.
            let jc = if start == 3 { 0 } else { start + 1 };
            let js = if end == 3 { 0 } else { end + 1 };
            if jc == end && !region.on_clip[js] {
                // q1, q2, S1, S2: the subject's face in the clipper's.
                let s2 = if js == 3 { 0 } else { js + 1 };
                let p1 = subject[wrap_index(region.edge[js] as usize, m)];
                let p2 = subject[wrap_index(region.edge[s2] as usize, m)];
                trapezoid(centre, x1, x2, ch, p1, p2, true)
            } else if js == start && region.on_clip[jc] {
                // q1, C1, C2, q2: the clipper's face in the subject's.
                let c2 = if jc == 3 { 0 } else { jc + 1 };
                trapezoid(centre, x1, x2, ch, region.v[jc], region.v[c2], false)
            } else if jc == end || js == start || !region.on_clip[jc] || region.on_clip[js] {
                None
            } else {
                let sv = subject[wrap_index(region.edge[js] as usize, m)];
                quad(centre, x1, x2, ch, region.v[jc], sv, &mut true)
            }
        }
        _ => None,
    }
}

/// A subject vertex or face index `i < 2m` taken modulo `m`.
#[inline(always)]
fn wrap_index(i: usize, m: usize) -> usize {
    if i >= m { i - m } else { i }
}

/// The chord q1 → q2: the chord, its length, inverse length and unit
/// direction.
struct ChordFrame<T: Real> {
    chord: T::V,
    len: T,
    inv: T,
    t: T::V,
}

impl<T: Real> ChordFrame<T> {
    /// The frame of the chord between two crossings; `None` (or the lane
    /// cleared in `held`) when they coincide.
    #[inline(always)]
    fn new(x1: &Crossing<T>, x2: &Crossing<T>, held: &mut T::Mask) -> Option<Self> {
        let chord = x2.q - x1.q;
        let ll = chord.x() * chord.x() + chord.y() * chord.y();
        // (1/L² finite; chords shorter than 1.5e-154 count as none.)
        ll.ge(T::splat(f64::MIN_POSITIVE)).require(held)?;
        // 1/L = L·(1/L²): the root and the division run side by side
        // instead of one after the other.
        let len = ll.sqrt();
        let inv = len * (T::splat(1.0) / ll);
        Some(Self {
            chord,
            len,
            inv,
            t: T::V::new(chord.x() * inv, chord.y() * inv),
        })
    }
}

/// The Winkler potential of a triangular region: the corner `p` of the
/// subject (`moving`) or of the clipper in a face of the other body,
/// between the crossings `x1` (where the subject's boundary leaves the
/// clipper) and `x2` (where it enters); `centre` is the subject's centroid
/// and `ell` the reference length. The same value as [`potential`] gives
/// for that region; `None` when the corner overhangs an end of the chord
/// ([`potential`] then sweeps) or the region is degenerate.
#[inline(always)]
pub fn triangle_potential(
    x1: &Crossing,
    x2: &Crossing,
    p: DVec2,
    moving: bool,
    centre: DVec2,
    ell: f64,
) -> Option<Potential> {
    triangle_delta(x1, x2, p, moving, centre, ell, &mut true).map(Potential::from)
}

/// [`triangle_potential`] over [`Real`]: `None` for one value, or the
/// lanes where it is undefined cleared in `held`.
#[inline(always)]
pub(super) fn triangle_delta<T: Real>(
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    p: T::V,
    moving: bool,
    centre: T::V,
    ell: T,
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    let ch = ChordFrame::new(x1, x2, held)?;
    let (w, gw) = triangle(centre, x1, x2, &ch, p, moving, held)?;
    finish(w, gw, x1, x2, centre, ell, held)
}

/// The Winkler potential of the quadrilateral region (x1, c, x2, sv) of a
/// face across a face: `c` the clipper's corner inside the subject, `sv`
/// the subject's corner inside the clipper, between the crossings `x1`
/// (where the subject's boundary leaves the clipper) and `x2`; `centre` is
/// the subject's centroid and `ell` the reference length. The same value
/// as [`potential`] gives for that region; `None` (or the lanes cleared in
/// `held`) when a corner overhangs an end of the chord or the region is
/// degenerate.
#[inline(always)]
pub(super) fn quad_delta<T: Real>(
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    c: T::V,
    sv: T::V,
    centre: T::V,
    ell: T,
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    let ch = ChordFrame::new(x1, x2, held)?;
    let (w, gw) = quad(centre, x1, x2, &ch, c, sv, held)?;
    finish(w, gw, x1, x2, centre, ell, held)
}

/// The Winkler potential of the trapezoidal region of a face in a face:
/// the corners `p1`, `p2` of one body's face (the subject's when `moving`)
/// inside a face of the other, between the crossings `x1` (where the
/// subject's boundary leaves the clipper) and `x2`; `centre` is the
/// subject's centroid and `ell` the reference length. The same value as
/// [`potential`] gives for that region; `None` when a corner overhangs an
/// end of the chord or the region is degenerate.
#[inline(always)]
pub fn trapezoid_potential(
    x1: &Crossing,
    x2: &Crossing,
    p1: DVec2,
    p2: DVec2,
    moving: bool,
    centre: DVec2,
    ell: f64,
) -> Option<Potential> {
    let ch = ChordFrame::new(x1, x2, &mut true)?;
    let (w, gw) = trapezoid(centre, x1, x2, &ch, p1, p2, moving)?;
    finish(w, gw, x1, x2, centre, ell, &mut true).map(Potential::from)
}

/// δ = √(W/ℓ), its gradient from ∂W/∂pose `gw`, and the point on the line
/// of action nearest to the chord midpoint; `None` (or the lanes cleared
/// in `held`) for a degenerate W.
#[inline(always)]
fn finish<T: Real>(
    w: T,
    gw: [T; 3],
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    centre: T::V,
    ell: T,
    held: &mut T::Mask,
) -> Option<Delta<T>> {
    let zero = T::splat(0.0);
    w.gt(zero).require(held)?;
    let (q1, q2) = (x1.q, x2.q);
    // δ = √(W/ℓ), k = ½/(ℓδ) = ½/√y with y = Wℓ (so dδ = dW·k), g =
    // |∂δ/∂x| = √gg·k with gg = |∂W/∂x|², 1/g = 2√y/√gg; by 1/√y = √y·(1/y):
    // two roots and two divisions, all ready as soon as W and ∂W are, run
    // side by side instead of in a chain of four.
    let y = w * ell;
    let gg = gw[0] * gw[0] + gw[1] * gw[1];
    let (root_y, root_gg) = (y.sqrt(), gg.sqrt());
    let (inv_y, inv_gg) = (T::splat(1.0) / y, T::splat(1.0) / gg);
    let k = T::splat(0.5) * root_y * inv_y;
    let overlap = w * root_y * inv_y;
    let grad = T::V::new(gw[0] * k, gw[1] * k);
    let grad_turn = gw[2] * k;
    let g = root_gg * k;
    let inv_g = T::splat(2.0) * root_y * root_gg * inv_gg;
    // One condition (one branch for one value): its parts are all ready
    // together.
    (g.gt(zero)
        & grad.is_finite()
        & grad_turn.is_finite()
        & overlap.is_finite()
        & inv_g.is_finite())
    .require(held)?;
    let mid = (q1 + q2).scale(T::splat(0.5));
    // (point − centre) × grad = grad_turn, nearest to the chord midpoint:
    // mid + perp(grad/g)·μ with μ = ((mid − centre) × grad − grad_turn)/g.
    let mu = ((mid - centre).perp_dot(grad) - grad_turn) * inv_g;
    Some(Delta {
        overlap,
        grad,
        grad_len: g,
        inv_grad_len: inv_g,
        grad_turn,
        point: mid + grad.perp().scale(mu * inv_g),
    })
}

/// W and ∂W/∂pose of any region with one chord: the sweep in the chord
/// frame (t, perp(t)) anchored at q1, plus the frame's turn.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn general<const C: usize>(
    region: &Region,
    subject: &[DVec2],
    centre: DVec2,
    x1: &Crossing,
    x2: &Crossing,
    t: DVec2,
    inv: f64,
    start: usize,
    end: usize,
) -> Option<Variation> {
    let k = region.v.len();
    let m = subject.len();
    let wrap = |i: usize| if i >= m { i - m } else { i };
    let (on_clip, edge) = (&region.on_clip[..k], &region.edge[..k]);
    let (q1, q2) = (x1.q, x2.q);
    let nn = DVec2::new(-t.y, t.x);
    // Chord-frame coordinates of the region's vertices.
    let mut xs = FixedVec::<f64, C>::new();
    let mut ys = FixedVec::<f64, C>::new();
    let mut h = k - 1;
    for j in 0..k {
        let p = if j == start {
            q1
        } else if j == end {
            q2
        } else if on_clip[j] {
            region.v[j]
        } else {
            // A subject vertex (the edges on both sides are the subject's).
            subject[wrap(edge[j] as usize)]
        };
        debug_assert!(j == start || j == end || on_clip[h] == on_clip[j]);
        h = j;
        let r = p - q1;
        xs.push(r.x * t.x + r.y * t.y);
        ys.push(r.x * nn.x + r.y * nn.y);
    }
    let s = sweep(&xs, &ys, on_clip)?;
    let w = s.w;
    // ∂W/∂pose at a fixed chord frame: the subject's pieces of the boundary
    // move with the body (translation: the chord-frame components of e_x,
    // e_y; rotation about the centroid: (P − C) × N = P × N − C × N).
    let rc = centre - q1;
    let cc = DVec2::new(rc.x * t.x + rc.y * t.y, rc.x * nn.x + rc.y * nn.y);
    let fixed = [
        s.ta.x * t.x + s.ta.y * nn.x,
        s.ta.x * t.y + s.ta.y * nn.y,
        s.tb - cc.perp_dot(s.ta),
    ];
    // The frame turns by dφ = t × (dq2 − dq1) / L; turning the frame by dφ
    // turns the region by −dφ in it, which changes W by −dφ · `all_b`.
    // A crossing q of the subject edge e with the clipper line n·x = c
    // slides along that line as the subject moves (velocity v(q) at q):
    // dq = τ (perp(e)·v(q)) / (perp(e)·τ), τ = perp(n), so
    // t × dq = (t·n)/(e·n) · (perp(e)·v): for v = e_x, e_y, perp(q − centre)
    // perp(e)·v = −e.y, e.x, e·(q − centre).
    let turn = |x: &Crossing| {
        let alpha = (t.x * x.n.x + t.y * x.n.y) * x.inv_den;
        let e = x.e;
        [-e.y * alpha, e.x * alpha, e.dot(x.q - centre) * alpha]
    };
    let (d1, d2) = (turn(x1), turn(x2));
    let mut gw = [0.0; 3];
    for i in 0..3 {
        let dphi = (d2[i] - d1[i]) * inv;
        gw[i] = fixed[i] - dphi * s.all_b;
    }
    Some((w, gw))
}

/// W and ∂W/∂pose of a triangular region q1, P, q2 (a corner of one body
/// in a face of the other) whose corner P projects inside the chord: g is a
/// tent over the chord, W = ∫g² = (2A)²/(3L) with 2A = (q2 − q1) × (P − q1)
/// (the area is frame-free and the X extent is L), so
/// dW = (2A/3L)·(2 d(2A) − (2A/L) dL). `None` (the sweep decides; for
/// lanes, the lane cleared in `held`) when P overhangs an end of the chord.
/// `p` is the corner, `moving` whether it is the subject's.
#[inline(always)]
fn triangle<T: Real>(
    centre: T::V,
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    ch: &ChordFrame<T>,
    p: T::V,
    moving: bool,
    held: &mut T::Mask,
) -> Option<(T, [T; 3])> {
    let zero = T::splat(0.0);
    let (t, len, chord) = (ch.t, ch.len, ch.chord);
    let rp = p - x1.q;
    let xp = rp.x() * t.x() + rp.y() * t.y();
    (xp.gt(zero) & xp.lt(len)).require(held)?;
    let cr = chord.perp_dot(rp);
    let (f, g) = (cr * (ch.inv * T::splat(1.0 / 3.0)), cr * ch.inv);
    let w = cr * f;
    // dW = f (2 d(2A) − g dL), d(2A) = dchord × rp + chord × (dP − dq1),
    // dL = t·dchord, dchord = dq2 − dq1: with R = (rp.y, −rp.x) (d × rp =
    // d·R) and Pc = perp(chord) (chord × d = d·Pc), dW = dq2·G2 + dq1·G1 +
    // dP·Gp, G2 = f (2R − g t), G1 = −G2 − 2f Pc, Gp = 2f Pc.
    let r = -rp.perp();
    let pc = chord.perp();
    let g2 = (r.scale(T::splat(2.0)) - t.scale(g)).scale(f);
    let gp = pc.scale(T::splat(2.0) * f);
    let g1 = -g2 - gp;
    let corner = [(p, gp)];
    let gw = pose_gradient(x1, x2, centre, g1, g2, if moving { &corner } else { &[] });
    Some((w, gw))
}

#[cfg(test)]
thread_local! {
    /// Test builds: trapezoids this thread took in closed form (not handed
    /// to the sweep for an overhang).
    pub(super) static TRAPEZOIDS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// W and ∂W/∂pose of a trapezoidal region q1, P1, P2, q2 (two corners of
/// one body on the same side of the chord: a face lying in a face of the
/// other body) whose corners project inside the chord. With
/// d = (q2 − q1)·(P − q1) = L·X and A = (q2 − q1) × (P − q1) = L·h for
/// each corner (abscissae in order, d1 ≤ d2), g is the polyline 0, h1, h2,
/// 0 over X = 0, X1, X2, L, so
/// W = ∫g² = (X2 h1² + (X2 − X1) h1 h2 + (L − X1) h2²)/3 = N/(3L³),
/// N = d2 A1² + (d2 − d1) A1 A2 + (L² − d1) A2²,
/// dW = dN/(3L³) − 3W dL/L (the triangle's W when P1 = P2). `None` (the
/// sweep decides) when a corner overhangs an end of the chord.
/// `moving`: the corners are the subject's.
#[inline(always)]
fn trapezoid(
    centre: DVec2,
    x1: &Crossing,
    x2: &Crossing,
    ch: &ChordFrame<f64>,
    p1: DVec2,
    p2: DVec2,
    moving: bool,
) -> Option<Variation> {
    let q1 = x1.q;
    let t = ch.t;
    let chord = ch.chord;
    let ll = chord.dot(chord);
    let (mut u1, mut u2) = (p1 - q1, p2 - q1);
    let (mut d1, mut d2) = (chord.dot(u1), chord.dot(u2));
    let (mut c1, mut c2) = (p1, p2);
    if d1 > d2 {
        (u1, u2, d1, d2, c1, c2) = (u2, u1, d2, d1, c2, c1);
    }
    if !(d1 > 0.0 && d2 < ll) {
        return None;
    }
    let (a1, a2) = (chord.perp_dot(u1), chord.perp_dot(u2));
    #[cfg(test)]
    TRAPEZOIDS.with(|t| t.set(t.get() + 1));
    let n = d2 * a1 * a1 + (d2 - d1) * a1 * a2 + (ll - d1) * a2 * a2;
    // 1/(3L³) by the chord frame's 1/L (no division).
    let k = ch.inv * ch.inv * ch.inv * (1.0 / 3.0);
    let w = n * k;
    // dN = dd2 (a1² + a1 a2) − dd1 (a1 a2 + a2²) + da1 (2 d2 a1 + (d2 − d1) a2)
    //      + da2 ((d2 − d1) a1 + 2 (L² − d1) a2) + dL² a2²,
    // dd_j = dchord·u_j + chord·du_j, da_j = dchord·U_j + du_j·Pc
    // (U_j = (u_j.y, −u_j.x), Pc = perp(chord)), dL² = 2 chord·dchord,
    // du_j = dP_j − dq1, dchord = dq2 − dq1; dW = k dN − 3W dL/L.
    let (cd2, cd1) = (a1 * a1 + a1 * a2, -(a1 * a2 + a2 * a2));
    let ca1 = 2.0 * d2 * a1 + (d2 - d1) * a2;
    let ca2 = (d2 - d1) * a1 + 2.0 * (ll - d1) * a2;
    let cl = a2 * a2;
    let (uu1, uu2) = (-u1.perp(), -u2.perp());
    let pc = chord.perp();
    let gc = (u2 * cd2 + u1 * cd1 + uu1 * ca1 + uu2 * ca2 + chord * (2.0 * cl)) * k
        - t * (3.0 * w * ch.inv);
    let gu1 = (chord * cd1 + pc * ca1) * k;
    let gu2 = (chord * cd2 + pc * ca2) * k;
    let g1 = -gc - gu1 - gu2;
    let corners = [(c1, gu1), (c2, gu2)];
    let points: &[_] = if moving { &corners } else { &[] };
    let gw = pose_gradient(x1, x2, centre, g1, gc, points);
    Some((w, gw))
}

/// ∂W/∂pose (x, y, θ about `centre`) of a W whose first variation is
/// `g1·dq1 + g2·dq2 + Σ gp·dP` over the crossings q1, q2 and the subject's
/// points P of `points` ((P, gp) pairs; empty when the subject has none in
/// W). A crossing q of the subject edge e with the clipper line n·x = c
/// slides along that line: dq = τ β, τ = perp(n), β = perp(e)·v(q)/(e·n)
/// for v = e_x, e_y, perp(q − centre), i.e. β = (−e.y, e.x, e·(q −
/// centre))/(e·n); a subject point moves by e_x, e_y, perp(P − centre).
/// (W's response to the three motions is linear, so each variation is
/// folded into one coefficient vector first and projected once.)
#[inline(always)]
fn pose_gradient<T: Real>(
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    centre: T::V,
    g1: T::V,
    g2: T::V,
    points: &[(T::V, T::V)],
) -> [T; 3] {
    let along = |x: &Crossing<T>, g: T::V| {
        // τ·g = n.x g.y − n.y g.x, over e·n.
        let (n, e) = (x.n, x.e);
        let a = (n.x() * g.y() - n.y() * g.x()) * x.inv_den;
        [-e.y() * a, e.x() * a, e.dot(x.q - centre) * a]
    };
    let (b1, b2) = (along(x1, g1), along(x2, g2));
    let mut gw = [b1[0] + b2[0], b1[1] + b2[1], b1[2] + b2[2]];
    for &(p, gp) in points {
        gw[0] = gw[0] + gp.x();
        gw[1] = gw[1] + gp.y();
        gw[2] = gw[2] + (p - centre).perp_dot(gp);
    }
    gw
}

/// W and ∂W/∂pose of a quadrilateral region q1, C, q2, S (C a clipper
/// vertex, S a subject vertex, on opposite sides of the chord: a face
/// crossing a face, each body's corner inside the other) whose corners
/// project inside the chord. Over the chord g = h_C T_C + h_S T_S (tents
/// peaking at X_C, X_S), so with P = (q2 − q1) × (C − q1) and
/// Q = (q2 − q1) × (S − q1) (opposite signs, h = |P|/L, |Q|/L)
/// W = (P² + Q²)/(3L) − 2PQ·I/L², I = ∫T_C T_S dX
/// = L (2bL − a² − b²) / (6b (L − a)) with a ≤ b the two abscissae.
/// `None` (the sweep decides; for lanes, the lane cleared in `held`) for
/// an overhang. `c` is the clipper's corner, `sv` the subject's.
#[inline(always)]
fn quad<T: Real>(
    centre: T::V,
    x1: &Crossing<T>,
    x2: &Crossing<T>,
    ch: &ChordFrame<T>,
    c: T::V,
    sv: T::V,
    held: &mut T::Mask,
) -> Option<(T, [T; 3])> {
    let (zero, s) = (T::splat(0.0), T::splat);
    let (t, len, chord) = (ch.t, ch.len, ch.chord);
    let (uc, us) = (c - x1.q, sv - x1.q);
    let xc = uc.x() * t.x() + uc.y() * t.y();
    let xs = us.x() * t.x() + us.y() * t.y();
    (xc.gt(zero) & xc.lt(len) & xs.gt(zero) & xs.lt(len)).require(held)?;
    let (p, q) = (chord.perp_dot(uc), chord.perp_dot(us));
    let c_lo = xc.le(xs);
    let (lo, hi) = (T::select(c_lo, xc, xs), T::select(c_lo, xs, xc));
    let nq = s(2.0) * hi * len - lo * lo - hi * hi;
    let dd = len - lo;
    // Three reciprocals (side by side) instead of seventeen divisions:
    // 0 < lo ≤ hi < L, so L − a > 0 and N ≥ 2b(L − b) > 0.
    let inv = ch.inv;
    let (inv_nq, inv_dd, inv_hi) = (s(1.0) / nq, s(1.0) / dd, s(1.0) / hi);
    let i = len * nq * s(1.0 / 6.0) * inv_hi * inv_dd;
    // ∂I/∂L, ∂I/∂a, ∂I/∂b from ln I = ln L + ln N − ln 6b − ln(L − a).
    let i_l = i * (inv + s(2.0) * hi * inv_nq - inv_dd);
    let i_lo = i * (s(-2.0) * lo * inv_nq + inv_dd);
    let i_hi = i * ((s(2.0) * len - s(2.0) * hi) * inv_nq - inv_hi);
    let (i_c, i_s) = (T::select(c_lo, i_lo, i_hi), T::select(c_lo, i_hi, i_lo));
    let (inv3, inv_l2) = (inv * s(1.0 / 3.0), inv * inv);
    let (pp_qq, pq) = (p * p + q * q, p * q);
    let w = pp_qq * inv3 - s(2.0) * pq * i * inv_l2;
    let w_p = s(2.0) * p * inv3 - s(2.0) * q * i * inv_l2;
    let w_q = s(2.0) * q * inv3 - s(2.0) * p * i * inv_l2;
    let kpq = s(-2.0) * pq * inv_l2;
    let w_l = -pp_qq * inv3 * inv + s(4.0) * pq * i * inv_l2 * inv + kpq * i_l;
    let (w_c, w_s) = (kpq * i_c, kpq * i_s);
    // dp = dchord·UC + duc·Pc, dq = dchord·US + dus·Pc (UC = (uc.y, −uc.x),
    // US likewise, Pc = perp(chord)), dL = t·dchord, dX_c = duc·chord/L +
    // dchord·(uc − X_c t)/L (S likewise), with dchord = dq2 − dq1,
    // duc = −dq1 (C is the clipper's), dus = dS − dq1.
    let pc = chord.perp();
    let (ucc, usc) = (-uc.perp(), -us.perp());
    let gc = ucc.scale(w_p)
        + usc.scale(w_q)
        + t.scale(w_l)
        + (uc - t.scale(xc)).scale(w_c * inv)
        + (us - t.scale(xs)).scale(w_s * inv);
    let guc = pc.scale(w_p) + chord.scale(w_c * inv);
    let gus = pc.scale(w_q) + chord.scale(w_s * inv);
    let g1 = -gc - guc - gus;
    let gw = pose_gradient(x1, x2, centre, g1, gc, &[(sv, gus)]);
    Some((w, gw))
}

/// A crossing of the region's boundary: the point, the subject edge
/// vector e it lies on, the clipper line's normal n and 1/(e·n).
pub struct Crossing<T: Real = f64> {
    q: T::V,
    e: T::V,
    n: T::V,
    inv_den: T,
}

impl Crossing {
    /// The crossing point.
    #[inline(always)]
    pub fn point(&self) -> DVec2 {
        self.q
    }
}

/// The crossing at region vertex `j` (where the boundary passes between a
/// subject edge and a clipper line), with the arithmetic of `crossing`'s
/// value part.
#[inline(always)]
fn crossing_at(
    region: &Region,
    subject: &[DVec2],
    lines: &[(DVec2, f64)],
    j: usize,
) -> Option<Crossing> {
    let k = region.v.len();
    let h = if j == 0 { k - 1 } else { j - 1 };
    let (ein, eout) = (region.edge[h] as usize, region.edge[j] as usize);
    let (e, f) = if region.on_clip[h] {
        (eout, ein)
    } else {
        (ein, eout)
    };
    crossing_of(subject, e, *lines.get(f)?)
}

/// The crossing of the subject's edge `e` (from vertex e to e + 1, indices
/// modulo the subject's size) with the clipper line n·x = c; `None` when
/// they are parallel.
#[inline(always)]
pub fn crossing_of(subject: &[DVec2], e: usize, line: (DVec2, f64)) -> Option<Crossing> {
    let m = subject.len();
    edge_crossing(
        subject[wrap_index(e, m)],
        subject[wrap_index(e + 1, m)],
        line,
    )
}

/// The crossing of the subject's edge from `p0` to `p1` with the clipper
/// line n·x = c; `None` when they are parallel.
#[inline(always)]
pub fn edge_crossing(p0: DVec2, p1: DVec2, (n, c): (DVec2, f64)) -> Option<Crossing> {
    crossing(p0, p1, (n, c), &mut true)
}

/// [`edge_crossing`] over [`Real`]: `None` for one value, or the lanes
/// where the edge is parallel to the line cleared in `held`.
#[inline(always)]
pub(super) fn crossing<T: Real>(
    p0: T::V,
    p1: T::V,
    (n, c): (T::V, T),
    held: &mut T::Mask,
) -> Option<Crossing<T>> {
    let e = p1 - p0;
    let den = e.x() * n.x() + e.y() * n.y();
    (!den.abs().lt(T::splat(1e-300))).require(held)?;
    let num = c - (p0.x() * n.x() + p0.y() * n.y());
    let inv_den = T::splat(1.0) / den;
    let s = num * inv_den;
    Some(Crossing {
        q: T::V::new(p0.x() + e.x() * s, p0.y() + e.y() * s),
        e,
        n,
        inv_den,
    })
}

/// What [`sweep`] integrates over the region's boundary (chord frame).
struct Sweep {
    /// W = ∫ g(X)² dX.
    w: f64,
    /// Σ over the subject's boundary pieces of ∫ 2g N dλ: ∂W under a
    /// translation of the subject (N = the piece's outward normal × length).
    ta: DVec2,
    /// Σ over the subject's pieces of ∫ 2g (P × N) dλ: ∂W under a turn of
    /// the subject about the frame origin.
    tb: f64,
    /// The same over every piece: ∂W under a turn of the whole region
    /// about the frame origin.
    all_b: f64,
}

/// W = ∫ g(X)² dX over a convex polygon given counter-clockwise in (X, Y),
/// g(X) the length of its cut at abscissa X: a sweep over the lower chain
/// (leftmost → rightmost, counter-clockwise) and the upper chain (the same
/// ends, clockwise), g piecewise linear between breakpoints; `on_clip[e]`
/// tells whether edge e (from vertex e to e + 1) is the clipper's (fixed)
/// or the subject's (moving with it).
///
/// The first variation of W when the boundary moves with velocity v is
/// δW = ∮ 2 g(X) (v·n) ds (moving a piece of the upper chain by v·n ds
/// raises Y_u by v·n ds/dX over dX, and δ(g²) = 2g δg). Over a slab
/// [X₀, X₁] a boundary piece is straight, with total normal N (outward
/// normal × length) and g linear in λ = (X − X₀)/(X₁ − X₀); for a
/// translation v the integral is (g₀ + g₁) N·v, for a unit turn about the
/// origin (v = perp(P)) it is ∫ 2g (P × N) dλ
/// = ((2g₀ + g₁) h₀ + (g₀ + 2g₁) h₁)/3 with h = P × N at the slab's ends.
/// Same breakpoints and value arithmetic as `thickness_squared_integral`
/// (the dual-number version).
#[inline]
fn sweep(xs: &[f64], ys: &[f64], on_clip: &[bool]) -> Option<Sweep> {
    let k = xs.len();
    let (mut lo, mut hi) = (0, 0);
    for j in 1..k {
        if xs[j] < xs[lo] {
            lo = j;
        }
        if xs[j] > xs[hi] {
            hi = j;
        }
    }
    if lo == hi {
        return None;
    }
    let next = |j: usize| if j + 1 == k { 0 } else { j + 1 };
    let prev = |j: usize| if j == 0 { k - 1 } else { j - 1 };
    let (mut a, mut b) = (lo, lo); // current vertex on the lower / upper chain
    let x0v = xs[lo];
    // Skip vertical edges at the left end.
    while a != hi && xs[next(a)] <= x0v {
        a = next(a);
    }
    while b != hi && xs[prev(b)] <= x0v {
        b = prev(b);
    }
    let mut x0 = xs[lo];
    let (mut yl0, mut yu0) = (ys[a], ys[b]);
    let mut w = 0.0;
    let (mut ta, mut tb, mut all_b) = (DVec2::ZERO, 0.0, 0.0);
    let mut guard = 0;
    while a != hi && b != hi {
        guard += 1;
        if guard > 2 * k + 2 {
            return None;
        }
        let (na, nb) = (next(a), prev(b));
        let x1 = if xs[na] <= xs[nb] { xs[na] } else { xs[nb] };
        let yl1 = if xs[na] <= x1 {
            ys[na]
        } else {
            interpolate_f(xs, ys, a, na, x1)
        };
        let yu1 = if xs[nb] <= x1 {
            ys[nb]
        } else {
            interpolate_f(xs, ys, b, nb, x1)
        };
        let (g0, g1) = (yu0 - yl0, yu1 - yl1);
        let dx = x1 - x0;
        w += dx * (g0 * g0 + g0 * g1 + g1 * g1) * (1.0 / 3.0);
        // The lower piece (edge a, traversed left to right) and the upper
        // piece (edge nb, traversed right to left): N = (ΔY, −ΔX) along the
        // traversal, N_l = (Δl, −dx), N_u = (−Δu, dx). Over both pieces
        // h_l + h_u = Y_u Δu − Y_l Δl at each end (the X terms cancel).
        let (c0, c1) = (2.0 * g0 + g1, g0 + 2.0 * g1);
        let (dl, du) = (yl1 - yl0, yu1 - yu0);
        all_b += (du * (c0 * yu0 + c1 * yu1) - dl * (c0 * yl0 + c1 * yl1)) * (1.0 / 3.0);
        let gs = g0 + g1;
        if !on_clip[a] {
            let n = DVec2::new(dl, -dx);
            ta += n * gs;
            tb += (c0 * (x0 * n.y - yl0 * dl) + c1 * (x1 * n.y - yl1 * dl)) * (1.0 / 3.0);
        }
        if !on_clip[nb] {
            let n = DVec2::new(-du, dx);
            ta += n * gs;
            tb += (c0 * (x0 * dx + yu0 * du) + c1 * (x1 * dx + yu1 * du)) * (1.0 / 3.0);
        }
        x0 = x1;
        yl0 = yl1;
        yu0 = yu1;
        if xs[na] <= x1 {
            a = na;
            while a != hi && xs[next(a)] <= x1 {
                a = next(a);
            }
            yl0 = ys[a];
        }
        if xs[nb] <= x1 {
            b = nb;
            while b != hi && xs[prev(b)] <= x1 {
                b = prev(b);
            }
            yu0 = ys[b];
        }
    }
    Some(Sweep { w, ta, tb, all_b })
}

/// The ordinate at abscissa `x` on the edge from vertex `i` to vertex `j`
/// (that of `j` for a vertical edge).
#[inline(always)]
fn interpolate_f(xs: &[f64], ys: &[f64], i: usize, j: usize, x: f64) -> f64 {
    let dx = xs[j] - xs[i];
    if dx <= 0.0 {
        return ys[j];
    }
    ys[i] + (ys[j] - ys[i]) * ((x - xs[i]) / dx)
}
