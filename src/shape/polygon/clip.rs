//! Sutherland–Hodgman clipping of one convex polygon by another (or by a
//! wall's lines), and what the overlap region it leaves measures: its chord
//! and its mean depth.
use std::mem::MaybeUninit;

use glam::DVec2;

use crate::shape::fixed::FixedVec;
use crate::shape::winkler;

/// Fixed-capacity vertex buffer for clipping. The intersection of two convex
/// polygons with n and m vertices has at most n + m vertices, and each
/// Sutherland–Hodgman step adds at most one vertex, so a capacity of
/// 2·N + 2 suffices for polygons of up to N vertices.
///
/// `on_clip[k]` records where the edge from vertex k to vertex k + 1 comes
/// from: `true` if it lies on a clipping line (the boundary of the clipper),
/// `false` if it is a piece of an edge of the subject. The chord of
/// [`OverlapMeasure::Chord`](super::OverlapMeasure::Chord) is read off these flags.
///
/// `edge[k]` is the index of the face that edge lies on: a face of the
/// subject when `on_clip[k]` is false, of the clipper otherwise. The
/// provenance of each vertex of [`OverlapMeasure::Winkler`](super::OverlapMeasure::Winkler) (subject
/// vertex, clipper vertex or face crossing) is read off both.
pub(super) struct ClipBuf<const C: usize> {
    v: [MaybeUninit<DVec2>; C],
    on_clip: [MaybeUninit<bool>; C],
    edge: [MaybeUninit<u16>; C],
    pub(super) len: usize,
}

impl<const C: usize> ClipBuf<C> {
    /// An empty buffer; the storage is left uninitialised (only the first
    /// `len` entries are ever read), so a pair does not pay for zeroing it.
    #[inline(always)]
    pub(super) fn new() -> Self {
        Self {
            v: [const { MaybeUninit::uninit() }; C],
            on_clip: [const { MaybeUninit::uninit() }; C],
            edge: [const { MaybeUninit::uninit() }; C],
            len: 0,
        }
    }
    /// Append a vertex. The capacity bounds convex inputs (see above), so a
    /// full buffer is a bug: a debug assertion, and the vertex is not
    /// stored when it is.
    #[inline(always)]
    fn push(&mut self, p: DVec2, on_clip: bool, edge: u16) {
        debug_assert!(self.len < C, "clip buffer of capacity {C} full");
        if self.len < C {
            self.v[self.len] = MaybeUninit::new(p);
            self.on_clip[self.len] = MaybeUninit::new(on_clip);
            self.edge[self.len] = MaybeUninit::new(edge);
            self.len += 1;
        }
    }
    /// Write entry `i` (without touching `len`; the clip loops keep the
    /// count in a register and set `len` once) and return the next index.
    /// `i` must be below the capacity, as for [`ClipBuf::push`].
    #[inline(always)]
    fn put(&mut self, i: usize, p: DVec2, on_clip: bool, edge: u16) -> usize {
        debug_assert!(i < C, "clip buffer of capacity {C} full");
        if i < C {
            self.v[i] = MaybeUninit::new(p);
            self.on_clip[i] = MaybeUninit::new(on_clip);
            self.edge[i] = MaybeUninit::new(edge);
            i + 1
        } else {
            i
        }
    }
    /// Load a subject polygon: edge k runs from vertex k to vertex k + 1.
    pub(super) fn load(&mut self, subject: impl IntoIterator<Item = DVec2>) {
        self.len = 0;
        for (k, p) in subject.into_iter().enumerate() {
            self.push(p, false, k as u16);
        }
    }
    /// The first `len` entries of `buf`.
    #[inline(always)]
    fn init<T>(buf: &[MaybeUninit<T>; C], len: usize) -> &[T] {
        // SAFETY: `push` writes every entry below `len` (and `len ≤ C`);
        // `MaybeUninit<T>` has the layout of `T`.
        unsafe { std::slice::from_raw_parts(buf.as_ptr().cast::<T>(), len) }
    }
    #[inline(always)]
    pub(super) fn as_slice(&self) -> &[DVec2] {
        Self::init(&self.v, self.len)
    }
    /// `on_clip` of each edge.
    #[inline(always)]
    pub(super) fn tags(&self) -> &[bool] {
        Self::init(&self.on_clip, self.len)
    }
    /// `edge` (face index) of each edge.
    #[inline(always)]
    pub(super) fn edges(&self) -> &[u16] {
        Self::init(&self.edge, self.len)
    }
    /// The region with its edge provenance, as [`winkler::potential`] reads it.
    pub(super) fn winkler_region(&self) -> winkler::Region<'_> {
        winkler::Region {
            v: self.as_slice(),
            on_clip: self.tags(),
            edge: self.edges(),
        }
    }
}

/// Sutherland–Hodgman step: keep the part of `input` with `nrm·x ≤ d`
/// (clipper face `face`). Edge provenance: an entry point starts the rest
/// of the entering edge, a kept vertex keeps its edge, an exit point starts
/// an edge on the clip line.
pub(super) fn clip_half_plane<const C: usize>(
    input: &ClipBuf<C>,
    nrm: DVec2,
    d: f64,
    face: u16,
    out: &mut ClipBuf<C>,
) {
    let mut dist = FixedVec::<f64, C>::new();
    for p in input.as_slice() {
        dist.push(nrm.dot(*p) - d);
    }
    clip_half_plane_dist(input, &dist, face as usize, out);
}

/// [`clip_half_plane`] with the vertices' signed distances `dist` to the
/// line given (positive outside).
#[inline(always)]
fn clip_half_plane_dist<const C: usize>(
    input: &ClipBuf<C>,
    dist: &[f64],
    face: usize,
    out: &mut ClipBuf<C>,
) {
    out.len = 0;
    let k = input.len;
    if k == 0 {
        return;
    }
    let face = face as u16;
    let (v, tags, edges) = (input.as_slice(), input.tags(), input.edges());
    let mut prev = v[k - 1];
    let (mut tag_prev, mut edge_prev) = (tags[k - 1], edges[k - 1]);
    let mut dp = dist[k - 1];
    let mut n = 0;
    for i in 0..k {
        let cur = v[i];
        let (tag_cur, edge_cur) = (tags[i], edges[i]);
        let dc = dist[i];
        if dc <= 0.0 {
            if dp > 0.0 {
                n = out.put(
                    n,
                    prev + (cur - prev) * (dp / (dp - dc)),
                    tag_prev,
                    edge_prev,
                );
            }
            n = out.put(n, cur, tag_cur, edge_cur);
        } else if dp <= 0.0 {
            n = out.put(n, prev + (cur - prev) * (dp / (dp - dc)), true, face);
        }
        prev = cur;
        tag_prev = tag_cur;
        edge_prev = edge_cur;
        dp = dc;
    }
    out.len = n;
}

/// Intersection of convex `subject` with a convex clipper given by its
/// face lines (`lines[i]` = (outward normal, offset) of clipper face i, same
/// frame, counter-clockwise), starting with clipper face `start`. Returns
/// the buffer holding the result.
pub(super) fn clip_convex<'a, const C: usize>(
    subject: &[DVec2],
    lines: &[(DVec2, f64)],
    start: usize,
    b1: &'a mut ClipBuf<C>,
    b2: &'a mut ClipBuf<C>,
) -> &'a ClipBuf<C> {
    let n = lines.len();
    let k = subject.len();
    // The first (reference-face) clip reads the subject directly: vertex i
    // starts the subject's edge i.
    b1.len = 0;
    if k == 0 {
        return b1;
    }
    let (nrm, d) = lines[start];
    let mut prev = subject[k - 1];
    let mut dp = nrm.dot(prev) - d;
    let mut e_prev = k - 1;
    let mut len = 0;
    for (i, &cur) in subject.iter().enumerate() {
        let dc = nrm.dot(cur) - d;
        if dc <= 0.0 {
            if dp > 0.0 {
                let q = prev + (cur - prev) * (dp / (dp - dc));
                len = b1.put(len, q, false, e_prev as u16);
            }
            len = b1.put(len, cur, false, i as u16);
        } else if dp <= 0.0 {
            let q = prev + (cur - prev) * (dp / (dp - dc));
            len = b1.put(len, q, true, start as u16);
        }
        prev = cur;
        dp = dc;
        e_prev = i;
    }
    b1.len = len;
    if b1.len == 0 {
        return b1;
    }
    let (mut src, mut dst) = (b1, b2);
    // Bounding box of the region after the first clip; the region only
    // shrinks, so it stays valid and lets faces far from the sliver be
    // skipped with one dot product (a face whose line leaves the whole box
    // inside cuts nothing).
    let (mut lo, mut hi) = (src.as_slice()[0], src.as_slice()[0]);
    for p in &src.as_slice()[1..] {
        // Plain comparisons (minsd/maxsd; the vertices are finite).
        lo.x = if p.x < lo.x { p.x } else { lo.x };
        lo.y = if p.y < lo.y { p.y } else { lo.y };
        hi.x = if p.x > hi.x { p.x } else { hi.x };
        hi.y = if p.y > hi.y { p.y } else { hi.y };
    }
    let (centre, half) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    let slack = 1e-12 * (half.x + half.y + centre.abs().max_element());
    for s in 1..n {
        let i = if start + s >= n {
            start + s - n
        } else {
            start + s
        };
        let (nrm, d) = lines[i];
        if nrm.dot(centre) + nrm.abs().dot(half) + slack <= d {
            continue;
        }
        // Signed distances of the vertices to the line, reused by the clip.
        let mut dist = FixedVec::<f64, C>::new();
        let mut outside = false;
        for p in src.as_slice() {
            let x = nrm.dot(*p) - d;
            outside |= x > 0.0;
            dist.push(x);
        }
        if !outside {
            continue;
        }
        clip_half_plane_dist(src, &dist, i, dst);
        std::mem::swap(&mut src, &mut dst);
        if src.len == 0 {
            break;
        }
    }
    src
}

/// The chord of an overlap region (see [`OverlapMeasure::Chord`](super::OverlapMeasure::Chord)).
pub(super) struct Chord {
    /// ∫ n ds over the clipper's boundary inside the subject, n the
    /// clipper's outward normal: L × the unit chord normal (out of the
    /// clipper) for a single chord of length L. It is the gradient of the
    /// overlap area with respect to a translation of the clipper.
    pub(super) n_len: DVec2,
    /// A point on the line of action of the area gradient: the chord
    /// midpoint for a single chord.
    pub(super) point: DVec2,
    /// Area of the region.
    pub(super) area: f64,
}

/// The chord of an overlap region from its edge provenance: the edges
/// flagged `on_clip` are the pieces of the clipper's boundary inside the
/// subject; each maximal run of them spans one chord (for two convex
/// polygons in a shallow contact there is exactly one). Moving the clipper
/// by dx changes the area by `n_len·dx`, rotating it by dθ about a point c
/// changes it by `(point − c) × n_len dθ` (the integrand r × n ds of a
/// boundary piece is the exact differential −d(|r − c|²/2), so it only
/// depends on the run's end points). `None` when no edge, or every edge,
/// comes from the clipper (one polygon inside the other: the area does not
/// change under translation and there is no chord), or the region is
/// degenerate.
pub(super) fn chord_of<const C: usize>(region: &ClipBuf<C>) -> Option<Chord> {
    let k = region.len;
    if k < 3 {
        return None;
    }
    let v = region.as_slice();
    let tag = region.tags();
    let o = v[0];
    let (mut area2, mut c, mut ends, mut runs) = (0.0, DVec2::ZERO, DVec2::ZERO, 0usize);
    for i in 0..k {
        let j = if i + 1 == k { 0 } else { i + 1 };
        let (p, q) = (v[i] - o, v[j] - o);
        area2 += p.perp_dot(q);
        if tag[i] {
            c += q - p;
            if !tag[if i == 0 { k - 1 } else { i - 1 }] {
                ends += p;
                runs += 1;
            }
            if !tag[j] {
                ends += q;
            }
        }
    }
    if runs == 0 || !(area2 > 0.0) {
        return None;
    }
    let g = o + ends / (2 * runs) as f64;
    let n_len = DVec2::new(c.y, -c.x);
    let mut point = g;
    if runs > 1 {
        // Several chords (deep overlaps): the point on the line of action
        // nearest to the mean of the chord ends, from the moment about it.
        let mut m = 0.0;
        for i in 0..k {
            if tag[i] {
                let j = if i + 1 == k { 0 } else { i + 1 };
                m -= 0.5 * ((v[j] - g).length_squared() - (v[i] - g).length_squared());
            }
        }
        let l2 = n_len.length_squared();
        if l2 > 0.0 {
            point = g + DVec2::new(n_len.y, -n_len.x) * (m / l2);
        }
    }
    Some(Chord {
        n_len,
        point,
        area: 0.5 * area2,
    })
}

/// Mean depth of an overlap region: area / extent along the tangent.
pub(super) fn mean_depth(region: &[DVec2], nrm: DVec2) -> Option<f64> {
    let t = DVec2::new(-nrm.y, nrm.x);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut area2 = 0.0;
    for (i, v) in region.iter().enumerate() {
        let w = region[(i + 1) % region.len()];
        area2 += v.perp_dot(w);
        let s = v.dot(t);
        lo = lo.min(s);
        hi = hi.max(s);
    }
    let len = hi - lo;
    let area = 0.5 * area2.abs();
    (len > 0.0 && area > 0.0).then(|| area / len)
}
