//! The potential contacts (`Conservative`, `Winkler`): the forces are the
//! gradient of the overlap they report.
use super::*;

const POTENTIALS: [OverlapMeasure; 2] = [OverlapMeasure::Conservative, OverlapMeasure::Winkler];

#[test]
fn potential_forces_are_the_gradient_of_the_overlap() {
    for m in POTENTIALS {
        pair_force_is_the_gradient_of_the_overlap(m);
    }
}

#[test]
fn potential_wall_forces_are_the_gradient_of_the_overlap() {
    for m in POTENTIALS {
        wall_force_is_the_gradient_of_the_overlap(m);
    }
}

fn pair_force_is_the_gradient_of_the_overlap(measure: OverlapMeasure) {
    let conservative = |p: &ConvexPolygon| p.clone().with_overlap(measure);
    // The contact reports δ and a generalised force: moving b by dx
    // changes δ by −s n·dx, turning b by dθ about its centroid by
    // −(p − c_b) × s n dθ, turning a by +(p − c_a) × s n dθ (s the force
    // scale, n the normal, p the point). Checked against finite
    // differences of δ itself, for random convex pairs and hexagons.
    let mut rng = Rng(0x5eed_cafe);
    let (mut checked, mut worst) = (0, 0.0f64);
    for k in 0..6000 {
        let (a, b) = if k % 2 == 0 {
            (
                conservative(&random_convex(&mut rng, 12)),
                conservative(&random_convex(&mut rng, 12)),
            )
        } else {
            let h = conservative(&ConvexPolygon::regular(6, 1.0).unwrap());
            (h.clone(), h)
        };
        let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let reach = a.bounding_radius() + b.bounding_radius();
        let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.6, 1.0) * reach;
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let Some(c) = polygon_polygon(pa, aa, &a, pb, ab, &b, None) else {
            continue;
        };
        if c.force_scale == 1.0 {
            continue; // fallback (nested or degenerate)
        }
        let delta = |pa: DVec2, aa: f64, pb: DVec2, ab: f64| {
            polygon_polygon(pa, aa, &a, pb, ab, &b, None)
                .filter(|c| c.force_scale != 1.0)
                .map(|c| c.overlap)
        };
        let h = 1e-7 * reach;
        let g = c.normal * c.force_scale;
        let expect = [
            -g.x,
            -g.y,
            -(c.point - pb).perp_dot(g),
            (c.point - pa).perp_dot(g),
        ];
        let got = [
            smooth_derivative(|e| delta(pa, aa, pb + DVec2::X * e, ab), h),
            smooth_derivative(|e| delta(pa, aa, pb + DVec2::Y * e, ab), h),
            smooth_derivative(|e| delta(pa, aa, pb, ab + e), 1e-7),
            smooth_derivative(|e| delta(pa, aa + e, pb, ab), 1e-7),
        ];
        if got.iter().any(|g| g.is_none()) {
            continue;
        }
        for (i, (e, g)) in expect.iter().zip(got).enumerate() {
            let g = g.unwrap();
            let err = (e - g).abs() / (c.force_scale * reach.max(1.0));
            worst = worst.max(err);
            assert!(err < 1e-5, "component {i}: {e} vs {g} ({c:?})");
        }
        checked += 1;
    }
    println!("{measure:?} gradient: {checked} pairs, worst relative error {worst:.1e}");
    assert!(checked > 1000, "{checked}");
}

fn wall_force_is_the_gradient_of_the_overlap(measure: OverlapMeasure) {
    let conservative = |p: &ConvexPolygon| p.clone().with_overlap(measure);
    let mut rng = Rng(0xa11_3a11);
    let mut checked = 0;
    for k in 0..3000 {
        let poly = if k % 2 == 0 {
            conservative(&random_convex(&mut rng, 12))
        } else {
            conservative(&ConvexPolygon::regular(6, 1.0).unwrap())
        };
        let r = poly.bounding_radius();
        let p = DVec2::new(rng.range(-1.0, 1.0), rng.range(0.2, 1.0) * r);
        let ang = rng.range(-4.0, 4.0);
        let half = if k % 3 == 0 { 1.5 } else { f64::INFINITY };
        let wall = |p: DVec2, ang: f64| {
            polygon_wall(p, ang, &poly, DVec2::ZERO, DVec2::Y, DVec2::X, half)
                .filter(|c| c.force_scale != 1.0)
        };
        let Some(c) = wall(p, ang) else { continue };
        let delta = |p: DVec2, ang: f64| wall(p, ang).map(|c| c.overlap);
        let g = c.normal * c.force_scale;
        let expect = [g.x, g.y, (c.point - p).perp_dot(g)];
        let got = [
            smooth_derivative(|e| delta(p + DVec2::X * e, ang), 1e-7),
            smooth_derivative(|e| delta(p + DVec2::Y * e, ang), 1e-7),
            smooth_derivative(|e| delta(p, ang + e), 1e-7),
        ];
        if got.iter().any(|g| g.is_none()) {
            continue;
        }
        for (i, (e, g)) in expect.iter().zip(got).enumerate() {
            let g = g.unwrap();
            assert!(
                (e - g).abs() < 1e-5 * c.force_scale * r.max(1.0),
                "component {i}: {e} vs {g} ({c:?})"
            );
        }
        checked += 1;
    }
    assert!(checked > 500, "{checked}");
}
