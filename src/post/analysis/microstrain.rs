//! Delaunay micro-strain (Catalano et al. 2014, 2D) and shear band membership.
//!
//! The centres of the reference state ([`Reference`]: by default the later state, as YADE's
//! `TesselationWrapper` does) are triangulated (Delaunay, `spade`). In each triangle the
//! displacement field between the two states is interpolated linearly, so its gradient
//! G = ∂u/∂X is constant: G = [u1−u0, u2−u0]·[X1−X0, X2−X0]⁻¹ with X the reference positions.
//! The small strain is the symmetric part of G, reported **compression positive** like
//! `history.csv`: ε = −(G + Gᵀ)/2. Each particle gets the area-weighted mean of the strains of
//! its kept triangles. Sliver rule: see [`SliverRule`].
use super::tracks::Frame;
use crate::post::AnalysisError;
use serde::Serialize;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

/// How a 2D strain tensor (ε11, ε22, ε12) is reduced to one local deviatoric strain.
/// With ε1, ε2 the principal strains, d = ε1 − ε2 and εv = ε1 + ε2.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum StrainConvention {
    /// YADE's "Strain_deviator" (`KinematicLocalisationAnalyser::DefToFile`, used by
    /// `TesselationWrapper.defToVtk*` and hence by the study): the Frobenius norm of the
    /// deviator of the 3×3 strain, deviator taken with tr/3. A 2D field is plane strain
    /// (ε33 = ε13 = ε23 = 0), so √(e:e) = √((2/3)(ε11² + ε22² − ε11ε22) + 2ε12²)
    /// = √(d²/2 + εv²/6): (ε1 − ε2)/√2 for isochoric shear, plus a volumetric part because
    /// ε33 = 0 is not deviatoric in 3D. Default: the study's convention.
    #[default]
    PlaneStrainDeviatorNorm,
    /// ε1 − ε2 = 2·√(((ε11−ε22)/2)² + ε12²): consistent with the macroscopic εs = ε1 − ε3
    /// (a homogeneous sample then has local strain = macroscopic Δεs).
    PrincipalDifference,
    /// Maximum shear strain (ε1 − ε2)/2 = √(((ε11−ε22)/2)² + ε12²) (= √J2 in 2D).
    MaxShear,
    /// Norm of the 2D deviatoric tensor (tr/2) √(e:e) = √(2·J2) = (ε1 − ε2)/√2.
    DeviatoricNorm,
}

impl StrainConvention {
    /// Reduce a strain (ε11, ε22, ε12) to the local deviatoric strain of this convention.
    pub fn apply(self, e: [f64; 3]) -> f64 {
        let q = (0.5 * (e[0] - e[1])).hypot(e[2]);
        match self {
            StrainConvention::PlaneStrainDeviatorNorm => {
                let v = e[0] + e[1];
                (2.0 * q * q + v * v / 6.0).sqrt()
            }
            StrainConvention::PrincipalDifference => 2.0 * q,
            StrainConvention::MaxShear => q,
            StrainConvention::DeviatoricNorm => std::f64::consts::SQRT_2 * q,
        }
    }
}

/// The configuration the triangulation, the gradient and the area weights refer to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum Reference {
    /// The later state: ε = −sym(∂u/∂x) with x the later positions (Eulerian). YADE
    /// triangulates its state 1, the deformed one (`computeParticlesDeformation` works on
    /// `TS1->tesselation()`), so this is the study's choice and the default.
    #[default]
    Later,
    /// The earlier state: ε = −sym(∂u/∂X) with X the earlier positions (Lagrangian).
    Earlier,
}

/// Which triangles are dropped before averaging (all tests are on the reference state).
/// A triangle is dropped if any holds:
/// - `drop_hull` and it has an edge on the convex hull (the long, flat triangles along walls);
/// - its quality q = 4√3·A/(a²+b²+c²) (1 for equilateral, → 0 for flat) is below `min_quality`;
/// - its longest edge exceeds `max_edge_factor` × the median edge length of all triangles;
/// - its area exceeds `max_area_factor` × the median triangle area.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SliverRule {
    /// Drop triangles with an edge on the convex hull.
    pub drop_hull: bool,
    /// Minimum quality 4√3·A/Σℓ².
    pub min_quality: f64,
    /// Maximum longest edge relative to the median edge length.
    pub max_edge_factor: f64,
    /// Maximum area relative to the median area.
    pub max_area_factor: f64,
}

impl Default for SliverRule {
    fn default() -> Self {
        SliverRule {
            drop_hull: true,
            min_quality: 0.1,
            max_edge_factor: 3.0,
            max_area_factor: 6.0,
        }
    }
}

/// Options of [`microstrain`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MicrostrainOptions {
    /// Reduction to a scalar deviatoric strain.
    pub convention: StrainConvention,
    /// Configuration of the triangulation and the gradient.
    pub reference: Reference,
    /// Sliver rule.
    pub sliver: SliverRule,
}

/// Per-particle micro-strain.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Microstrain {
    /// Area-weighted strain (ε11, ε22, ε12), compression positive; None if no kept triangle.
    pub strain: Vec<Option<[f64; 3]>>,
    /// Local deviatoric strain in the chosen convention; None if no kept triangle.
    pub deviatoric: Vec<Option<f64>>,
    /// Triangles in the triangulation.
    pub triangles: usize,
    /// Triangles kept by the sliver rule.
    pub triangles_kept: usize,
}

struct Vtx {
    p: Point2<f64>,
    idx: usize,
}
impl HasPosition for Vtx {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Micro-strain from positions `earlier` to `later` (same particles, same order), on the
/// configuration `opts.reference`.
/// Errors on length mismatch, non-finite coordinates, or fewer than 3 points.
pub fn microstrain(
    earlier: &[[f64; 2]],
    later: &[[f64; 2]],
    opts: &MicrostrainOptions,
) -> Result<Microstrain, AnalysisError> {
    check_points(earlier, later)?;
    let mut m = match opts.reference {
        Reference::Earlier => microstrain_on(earlier, later, &opts.sliver)?,
        Reference::Later => {
            // Triangulated on the later state with the reverse displacement −u: its gradient
            // is −∂u/∂x, so the strain changes sign.
            let mut m = microstrain_on(later, earlier, &opts.sliver)?;
            for e in m.strain.iter_mut().flatten() {
                *e = e.map(|c| -c);
            }
            m
        }
    };
    m.deviatoric = m
        .strain
        .iter()
        .map(|e| e.map(|e| opts.convention.apply(e)))
        .collect();
    Ok(m)
}

/// Micro-strain triangulated on `earlier` (the reference), displacements to `later`; the
/// deviatoric values are left empty.
fn microstrain_on(
    earlier: &[[f64; 2]],
    later: &[[f64; 2]],
    rule: &SliverRule,
) -> Result<Microstrain, AnalysisError> {
    let n = earlier.len();
    let tris = triangles(earlier)?;
    let edges: Vec<f64> = tris.iter().flat_map(|t| t.edges).collect();
    let med_edge = median(edges);
    let med_area = median(tris.iter().map(|t| t.area).collect());
    let mut sum = vec![[0.0f64; 3]; n];
    let mut wsum = vec![0.0f64; n];
    let mut kept = 0;
    for t in &tris {
        if (rule.drop_hull && t.hull)
            || t.quality < rule.min_quality
            || t.longest > rule.max_edge_factor * med_edge
            || t.area > rule.max_area_factor * med_area
            || t.area <= 0.0
        {
            continue;
        }
        let Some(e) = triangle_strain(t, earlier, later) else {
            continue;
        };
        kept += 1;
        for &i in &t.v {
            for k in 0..3 {
                sum[i][k] += t.area * e[k];
            }
            wsum[i] += t.area;
        }
    }
    let strain: Vec<Option<[f64; 3]>> = (0..n)
        .map(|i| (wsum[i] > 0.0).then(|| sum[i].map(|s| s / wsum[i])))
        .collect();
    Ok(Microstrain {
        strain,
        deviatoric: Vec::new(),
        triangles: tris.len(),
        triangles_kept: kept,
    })
}

/// The two position sets have the same length, at least 3 points, all finite.
fn check_points(earlier: &[[f64; 2]], later: &[[f64; 2]]) -> Result<(), AnalysisError> {
    let n = earlier.len();
    if later.len() != n {
        return Err(AnalysisError::Frames(format!(
            "microstrain: {n} earlier positions but {} later",
            later.len()
        )));
    }
    if n < 3 {
        return Err(AnalysisError::Frames(format!(
            "microstrain: need at least 3 particles, got {n}"
        )));
    }
    if let Some(i) = (0..n).find(|&i| {
        !(earlier[i][0].is_finite()
            && earlier[i][1].is_finite()
            && later[i][0].is_finite()
            && later[i][1].is_finite())
    }) {
        return Err(AnalysisError::Frames(format!(
            "microstrain: particle {i} has a non-finite position"
        )));
    }
    Ok(())
}

/// A Delaunay triangle of the reference positions with the geometry the sliver rule needs.
struct Triangle {
    /// Particle indices of the corners.
    v: [usize; 3],
    /// On the convex hull.
    hull: bool,
    area: f64,
    /// 4√3·area / Σ edge² (1 for an equilateral triangle).
    quality: f64,
    longest: f64,
    /// The three edge lengths.
    edges: [f64; 3],
}

/// The Delaunay triangles of `earlier`, in the triangulation's face order.
fn triangles(earlier: &[[f64; 2]]) -> Result<Vec<Triangle>, AnalysisError> {
    let mut tri: DelaunayTriangulation<Vtx> = DelaunayTriangulation::new();
    for (idx, p) in earlier.iter().enumerate() {
        tri.insert(Vtx {
            p: Point2::new(p[0], p[1]),
            idx,
        })
        .map_err(|e| {
            AnalysisError::Frames(format!(
                "microstrain: cannot triangulate particle {idx}: {e:?}"
            ))
        })?;
    }
    let mut tris = Vec::new();
    for f in tri.inner_faces() {
        let vs = f.vertices();
        let v = [vs[0].data().idx, vs[1].data().idx, vs[2].data().idx];
        let hull = f.adjacent_edges().iter().any(|e| e.rev().face().is_outer());
        let p = v.map(|i| earlier[i]);
        let l2 = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2);
        let (a2, b2, c2) = (l2(p[0], p[1]), l2(p[1], p[2]), l2(p[2], p[0]));
        let area = 0.5
            * ((p[1][0] - p[0][0]) * (p[2][1] - p[0][1])
                - (p[2][0] - p[0][0]) * (p[1][1] - p[0][1]))
                .abs();
        let s = a2 + b2 + c2;
        let quality = if s > 0.0 {
            4.0 * 3f64.sqrt() * area / s
        } else {
            0.0
        };
        let longest = a2.max(b2).max(c2).sqrt();
        tris.push(Triangle {
            v,
            hull,
            area,
            quality,
            longest,
            edges: [a2.sqrt(), b2.sqrt(), c2.sqrt()],
        });
    }
    Ok(tris)
}

/// The uniform strain (εxx, εyy, εxy; compression positive) of triangle `t` from
/// `earlier` to `later`; None for a degenerate triangle.
fn triangle_strain(t: &Triangle, earlier: &[[f64; 2]], later: &[[f64; 2]]) -> Option<[f64; 3]> {
    let [i0, i1, i2] = t.v;
    let (x0, x1, x2) = (earlier[i0], earlier[i1], earlier[i2]);
    let u = |i: usize| [later[i][0] - earlier[i][0], later[i][1] - earlier[i][1]];
    let (u0, u1, u2) = (u(i0), u(i1), u(i2));
    // D = [X1−X0, X2−X0] (columns), Du = [u1−u0, u2−u0]; G = Du·D⁻¹.
    let (d11, d21, d12, d22) = (x1[0] - x0[0], x1[1] - x0[1], x2[0] - x0[0], x2[1] - x0[1]);
    let det = d11 * d22 - d12 * d21;
    if det.abs() < 1e-300 {
        return None;
    }
    let inv = [[d22 / det, -d12 / det], [-d21 / det, d11 / det]];
    let du = [
        [u1[0] - u0[0], u2[0] - u0[0]],
        [u1[1] - u0[1], u2[1] - u0[1]],
    ];
    let g = |r: usize, c: usize| du[r][0] * inv[0][c] + du[r][1] * inv[1][c];
    Some([-g(0, 0), -g(1, 1), -0.5 * (g(0, 1) + g(1, 0))])
}

/// Options of the shear band identification. The defaults are the study's: the strain is
/// incremental between the frames nearest εs = 16 % and 20 % (the two states given to YADE;
/// not the total strain since the start of shear), reduced with YADE's deviator norm
/// ([`StrainConvention::PlaneStrainDeviatorNorm`]) on the later configuration
/// ([`Reference::Later`]), and a particle is in the band above 5 %.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BandOptions {
    /// εs of the earlier frame (nearest frame is used), default 0.16.
    pub from_strain: f64,
    /// εs of the later frame (nearest frame is used), default 0.20.
    pub to_strain: f64,
    /// Local deviatoric strain threshold for band membership, default 0.05.
    pub threshold: f64,
    /// Micro-strain options (convention, reference configuration, sliver rule).
    pub micro: MicrostrainOptions,
}

impl Default for BandOptions {
    fn default() -> Self {
        BandOptions {
            from_strain: 0.16,
            to_strain: 0.20,
            threshold: 0.05,
            micro: MicrostrainOptions::default(),
        }
    }
}

/// Shear band membership of the particles present in both frames.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ShearBand {
    /// Particle ids (those present in both frames, in the later frame's order).
    pub id: Vec<u64>,
    /// Local deviatoric strain between the frames (None where no triangle was kept).
    pub deviatoric: Vec<Option<f64>>,
    /// Band membership: deviatoric strain > threshold (None counts as outside).
    pub in_band: Vec<bool>,
    /// Fraction of the matched particles inside the band.
    pub fraction: f64,
    /// Threshold used.
    pub threshold: f64,
    /// Convention used.
    pub convention: StrainConvention,
    /// Configuration the strain was computed on.
    pub reference: Reference,
    /// εs of the earlier and later frames.
    pub strains: [f64; 2],
    /// Frame numbers of the earlier and later frames.
    pub frames: [i64; 2],
    /// Triangles in the triangulation / kept.
    pub triangles: [usize; 2],
}

impl ShearBand {
    /// Band membership by particle id.
    pub fn membership(&self) -> std::collections::HashMap<u64, bool> {
        self.id
            .iter()
            .copied()
            .zip(self.in_band.iter().copied())
            .collect()
    }
}

/// Shear band from two frames: micro-strain from `earlier` to `later`, particles matched by id.
pub fn shear_band(
    earlier: &Frame,
    later: &Frame,
    threshold: f64,
    opts: &MicrostrainOptions,
) -> Result<ShearBand, AnalysisError> {
    let idx = earlier.index_by_id();
    let mut ids = Vec::new();
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for j in 0..later.len() {
        if let Some(&i) = idx.get(&later.id[j]) {
            ids.push(later.id[j]);
            a.push([earlier.x[i], earlier.y[i]]);
            b.push([later.x[j], later.y[j]]);
        }
    }
    if ids.len() < 3 {
        return Err(AnalysisError::Frames(format!(
            "shear band: frames {} and {} share only {} particle ids",
            earlier.frame,
            later.frame,
            ids.len()
        )));
    }
    let m = microstrain(&a, &b, opts)?;
    let in_band: Vec<bool> = m
        .deviatoric
        .iter()
        .map(|d| d.is_some_and(|d| d > threshold))
        .collect();
    let fraction = in_band.iter().filter(|&&x| x).count() as f64 / ids.len() as f64;
    Ok(ShearBand {
        id: ids,
        deviatoric: m.deviatoric,
        in_band,
        fraction,
        threshold,
        convention: opts.convention,
        reference: opts.reference,
        strains: [earlier.deviatoric_strain, later.deviatoric_strain],
        frames: [earlier.frame, later.frame],
        triangles: [m.triangles, m.triangles_kept],
    })
}

/// Pick the (earlier, later) frame indices for the band: the frames nearest `from` and `to`.
/// If both are the same frame (a short run), the later is the last frame and the earlier the
/// frame nearest `last εs − (to − from)` among the frames before it.
pub fn select_band_frames(
    frames: &[Frame],
    from: f64,
    to: f64,
) -> Result<(usize, usize), AnalysisError> {
    if frames.len() < 2 {
        return Err(AnalysisError::Frames(format!(
            "shear band: need at least 2 frames, got {}",
            frames.len()
        )));
    }
    let (i, j) = (
        super::tracks::nearest_frame(frames, from).unwrap_or(0),
        super::tracks::nearest_frame(frames, to).unwrap_or(frames.len() - 1),
    );
    if i < j {
        return Ok((i, j));
    }
    let j = frames.len() - 1;
    let target = frames[j].deviatoric_strain - (to - from);
    let i = super::tracks::nearest_frame(&frames[..j], target).unwrap_or(0);
    Ok((i, j))
}

/// Shear band from a run's frames with [`BandOptions`].
pub fn shear_band_from_frames(
    frames: &[Frame],
    opts: &BandOptions,
) -> Result<ShearBand, AnalysisError> {
    let (i, j) = select_band_frames(frames, opts.from_strain, opts.to_strain)?;
    shear_band(&frames[i], &frames[j], opts.threshold, &opts.micro)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(k: i64, eps: f64) -> Frame {
        Frame {
            frame: k,
            deviatoric_strain: eps,
            ..Frame::default()
        }
    }

    #[test]
    fn band_frames_nearest_and_short_runs() {
        let f: Vec<Frame> = (0..=20).map(|k| frame(k, k as f64 / 100.0)).collect();
        assert_eq!(select_band_frames(&f, 0.16, 0.20).unwrap(), (16, 20));
        // A run that stopped at 10 %: last frame and the one 4 % before it.
        assert_eq!(select_band_frames(&f[..11], 0.16, 0.20).unwrap(), (6, 10));
        assert!(select_band_frames(&f[..1], 0.16, 0.20).is_err());
    }

    #[test]
    fn conventions_scale() {
        let e = [0.03, -0.01, 0.0];
        assert!((StrainConvention::PrincipalDifference.apply(e) - 0.04).abs() < 1e-15);
        assert!((StrainConvention::MaxShear.apply(e) - 0.02).abs() < 1e-15);
        // 3D deviator of diag(0.03, −0.01, 0): mean 0.02/3, √Σ(εi − mean)².
        let m: f64 = 0.02 / 3.0;
        let yade = ((0.03 - m).powi(2) + (-0.01 - m).powi(2) + m * m).sqrt();
        assert!((StrainConvention::PlaneStrainDeviatorNorm.apply(e) - yade).abs() < 1e-15);
    }
}
