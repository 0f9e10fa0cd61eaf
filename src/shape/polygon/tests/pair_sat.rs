//! Polygon–polygon contacts by the separating-axis test: depth, normal,
//! point, hysteresis against flipping, and the gaps reported when apart.
use super::*;

#[test]
fn square_square_face_contact() {
    let s = square(1.0);
    let delta = 1e-3;
    for &dx in &[0.0, 0.3] {
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &s,
            DVec2::new(dx, 2.0 - delta),
            0.0,
            &s,
            None,
        )
        .unwrap();
        assert!(close(c.overlap, delta, 1e-13));
        assert!((c.normal - DVec2::Y).length() < 1e-14);
        // overlap x ∈ [dx − 1, 1], y ∈ [1 − δ, 1]
        assert!(close(c.point.x, 0.5 * dx, 1e-12), "{:?}", c.point);
        assert!(close(c.point.y, 1.0 - 0.5 * delta, 1e-12), "{:?}", c.point);
        assert!(close(c.curvature_a, 2f64.sqrt(), 1e-14));
    }
    // rotated frame: whole configuration rotated by phi
    let phi = 0.7;
    let rot = DVec2::from_angle(phi);
    let pa = DVec2::new(1.0, -2.0);
    let c = polygon_polygon(
        pa,
        phi,
        &s,
        pa + rot.rotate(DVec2::new(0.3, 2.0 - delta)),
        phi,
        &s,
        None,
    )
    .unwrap();
    assert!(close(c.overlap, delta, 1e-12));
    assert!((c.normal - rot.rotate(DVec2::Y)).length() < 1e-12);
    assert!((c.point - (pa + rot.rotate(DVec2::new(0.15, 1.0 - 0.5 * delta)))).length() < 1e-12);
}

#[test]
fn separated_gives_none() {
    let s = square(1.0);
    let h = ConvexPolygon::regular(6, 1.0).unwrap();
    assert!(polygon_polygon(DVec2::ZERO, 0.0, &s, DVec2::new(2.001, 0.0), 0.0, &s, None).is_none());
    // bounding circles overlap but SAT separates (corner gap)
    assert!(
        polygon_polygon(
            DVec2::ZERO,
            0.0,
            &s,
            DVec2::new(2.05, 2.05),
            0.0,
            &s,
            Some(DVec2::X)
        )
        .is_none()
    );
    // hexagons: flat faces 2r apart
    assert!(
        polygon_polygon(DVec2::ZERO, 0.0, &h, DVec2::new(0.0, 2.0001), 0.0, &h, None).is_none()
    );
    assert!(
        polygon_wall(
            DVec2::new(0.0, 1.0001),
            0.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            5.0
        )
        .is_none()
    );
    assert!(polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(1.6, 1.6), 0.8).is_none());
    assert!(polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.0, 1.5), 0.5).is_none());
}

#[test]
fn sat_walk_matches_brute_force_and_swap_symmetry() {
    let mut rng = Rng(0x1234_5678_9abc_def1);
    let mut contacts = 0;
    for _ in 0..4000 {
        let a = random_convex(&mut rng, 64);
        let b = random_convex(&mut rng, 64);
        let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.5);
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let c1 = polygon_polygon(pa, aa, &a, pb, ab, &b, None);
        let brute = brute_min_depth(pa, aa, &a, pb, ab, &b);
        match (c1, brute) {
            (None, None) => {}
            (Some(c), Some(d)) => {
                contacts += 1;
                assert!(close(c.overlap, d, 1e-12), "{} vs {}", c.overlap, d);
                assert!(close(c.normal.length(), 1.0, 1e-12));
                let c2 = polygon_polygon(pb, ab, &b, pa, aa, &a, None).unwrap();
                assert!((c2.normal + c.normal).length() < 1e-9);
                assert!(close(c2.overlap, c.overlap, 1e-12));
                assert!((c2.point - c.point).length() < 1e-9);
                assert!(close(c2.curvature_a, c.curvature_b, 0.0));
                // translating b out along the normal by the depth separates them
                let pb2 = pb + c.normal * (c.overlap * (1.0 + 1e-9) + 1e-12);
                assert!(brute_min_depth(pa, aa, &a, pb2, ab, &b).is_none());
            }
            (x, y) => panic!("mismatch {x:?} vs {y:?}"),
        }
    }
    assert!(contacts > 1000, "{contacts}");
}

#[test]
fn overlap_point_is_inside_both() {
    let mut rng = Rng(42);
    for _ in 0..2000 {
        let a = random_convex(&mut rng, 12);
        let b = random_convex(&mut rng, 12);
        let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.0);
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        if let Some(c) = polygon_polygon(DVec2::ZERO, aa, &a, pb, ab, &b, None) {
            for (p, ang, poly) in [(DVec2::ZERO, aa, &a), (pb, ab, &b)] {
                let l = inv(DVec2::from_angle(ang)).rotate(c.point - p);
                let out = poly
                    .face_normals()
                    .zip(&poly.vertices)
                    .map(|(nrm, v)| nrm.dot(l - *v))
                    .fold(f64::NEG_INFINITY, f64::max);
                assert!(out < 1e-9, "point outside by {out}");
            }
        }
    }
}

#[test]
fn corner_corner_normal_does_not_flip_with_prev() {
    // Hexagons tip to tip along x: the four candidate axes are at ±30°,
    // with equal depths; without prev the choice is decided by round-off.
    let h = ConvexPolygon::regular(6, 1.0).unwrap();
    let rc = h.bounding_radius();
    let delta = 1e-3;
    let base = DVec2::new(2.0 * rc - delta, 0.0);
    let first = polygon_polygon(DVec2::ZERO, 0.0, &h, base, 0.0, &h, None).unwrap();
    assert!(close(first.normal.x, (PI / 6.0).cos(), 1e-12));
    let mut rng = Rng(7);
    let (mut plus, mut minus) = (0, 0);
    for _ in 0..2000 {
        let eps = 1e-6; // positions perturbed by 1e-3 of the depth
        let pa = DVec2::new(rng.range(-eps, eps), rng.range(-eps, eps));
        let pb = base + DVec2::new(rng.range(-eps, eps), rng.range(-eps, eps));
        let (aa, ab) = (rng.range(-1e-7, 1e-7), rng.range(-1e-7, 1e-7));
        let with = polygon_polygon(pa, aa, &h, pb, ab, &h, Some(first.normal)).unwrap();
        assert!(
            with.normal.dot(first.normal) > 1.0 - 1e-12,
            "{:?}",
            with.normal
        );
        let cp_with_prev = with.point;
        let without = polygon_polygon(pa, aa, &h, pb, ab, &h, None).unwrap();
        if without.normal.y > 0.0 {
            plus += 1;
        } else {
            minus += 1;
        }
        // point is independent of the chosen axis
        assert!((without.point - cp_with_prev).length() < 1e-12);
        // kept depth is within the hysteresis margin of the true minimum
        assert!(with.overlap <= without.overlap * (1.0 + CONTACT_HYSTERESIS));
    }
    // without prev the normal does flip between +30° and −30°
    assert!(plus > 100 && minus > 100, "{plus} {minus}");

    // Squares corner to corner: x- and y-axes tie.
    let s = square(1.0);
    let base = DVec2::new(2.0 - delta, 2.0 - delta);
    for &prev in &[DVec2::X, DVec2::Y] {
        for _ in 0..1000 {
            let pb = base + DVec2::new(rng.range(-1e-6, 1e-6), rng.range(-1e-6, 1e-6));
            let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(prev)).unwrap();
            assert!((c.normal - prev).length() < 1e-12);
            assert!((c.point - DVec2::splat(1.0 - 0.5 * delta)).length() < 2e-6);
        }
    }
}

#[test]
fn hysteresis_releases_when_other_axis_is_clearly_shallower() {
    let s = square(1.0);
    // x depth 1e-3, y depth 0.9e-3 (10 % shallower): switches to y.
    let pb = DVec2::new(2.0 - 1e-3, 2.0 - 0.9e-3);
    let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(DVec2::X)).unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-14);
    assert!(close(c.overlap, 0.9e-3, 1e-14));
    // 0.5 % shallower: keeps x.
    let pb = DVec2::new(2.0 - 1e-3, 2.0 - 0.995e-3);
    let c = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, Some(DVec2::X)).unwrap();
    assert!((c.normal - DVec2::X).length() < 1e-14);
    assert!(close(c.overlap, 1e-3, 1e-14));
    // stale prev (far from every axis within 20°) is ignored
    let c = polygon_polygon(
        DVec2::ZERO,
        0.0,
        &s,
        pb,
        0.0,
        &s,
        Some(DVec2::new(1.0, 1.0).normalize()),
    )
    .unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-14);
}

/// The gap `polygon_polygon_gap` reports for a pair it finds apart is a
/// true lower bound on their distance: it does not exceed the distance
/// between the two boundaries (the least vertex–edge distance), and after
/// random rigid motions of
/// both bodies whose points move less than the gap in all (|Δx| + R|Δθ|
/// each, R the bounding radius), the clip-only reference still finds
/// them apart. Random hexagon and convex pairs near touching, most of
/// them inside each other's bounding circles (so that the gap comes
/// from the corner test's axes).
#[test]
fn reported_gaps_are_lower_bounds_on_the_distance() {
    let mut rng = Rng(0x6a95_0001);
    let (mut apart, mut inside_circles, mut moved_close) = (0, 0, 0);
    for k in 0..40_000 {
        let (a, b) = winkler_pair(&mut rng, k);
        let (ra_, rb_) = (a.bounding_radius(), b.bounding_radius());
        let near = a.inscribed_radius() + b.inscribed_radius();
        let dir = DVec2::from_angle(rng.range(-PI, PI));
        let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let pb = pa + dir * rng.range(near, (ra_ + rb_) * 1.05);
        let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
        let (mut cp, mut gap) = (ContactPoint::NONE, f64::NAN);
        let rot = DVec2::from_angle;
        if polygon_polygon_gap(pa, rot(ta), &a, pb, rot(tb), &b, None, &mut cp, &mut gap) {
            assert_eq!(gap, 0.0, "case {k}");
            continue;
        }
        assert!(gap >= 0.0, "case {k}: gap {gap}");
        if gap == 0.0 {
            continue;
        }
        apart += 1;
        inside_circles += usize::from((pb - pa).length() < ra_ + rb_);
        let world = |p: &ConvexPolygon, at: DVec2, t: f64| -> Vec<DVec2> {
            p.vertices.iter().map(|v| at + rot(t).rotate(*v)).collect()
        };
        let distance = boundary_distance(&world(&a, pa, ta), &world(&b, pb, tb));
        assert!(
            gap <= distance + 1e-12 * (ra_ + rb_),
            "case {k}: gap {gap:e} > distance {distance:e}"
        );
        // Split 0.999 of the gap at random between the four motions.
        let mut w = [0.0; 4];
        for x in &mut w {
            *x = rng.range(0.0, 1.0);
        }
        let sum: f64 = w.iter().sum();
        let budget = w.map(|x| 0.999 * gap * x / sum);
        let shift = |len: f64, rng: &mut Rng| DVec2::from_angle(rng.range(-PI, PI)) * len;
        let (da, db) = (shift(budget[0], &mut rng), shift(budget[1], &mut rng));
        let sign = |rng: &mut Rng| {
            if rng.range(-1.0, 1.0) < 0.0 {
                -1.0
            } else {
                1.0
            }
        };
        let ta2 = ta + sign(&mut rng) * budget[2] / ra_;
        let tb2 = tb + sign(&mut rng) * budget[3] / rb_;
        let (pa2, pb2) = (pa + da, pb + db);
        moved_close += usize::from(polygon_polygon_n::<8, 18, false>(
            pa2,
            rot(ta2),
            &a,
            pb2,
            rot(tb2),
            &b,
            None,
            &mut cp,
            &mut 0.0,
            &mut 0,
        ));
        // The same with b moved straight at a by the whole gap budget.
        let towards = (pa - pb).normalize() * (0.999 * gap);
        moved_close += usize::from(polygon_polygon_n::<8, 18, false>(
            pa,
            rot(ta),
            &a,
            pb + towards,
            rot(tb),
            &b,
            None,
            &mut cp,
            &mut 0.0,
            &mut 0,
        ));
    }
    assert_eq!(moved_close, 0, "pairs that touched within their gap");
    assert!(
        apart > 10_000 && inside_circles > 5_000,
        "{apart} {inside_circles}"
    );
}

/// The least distance between a vertex of one closed polygon and an
/// edge of the other: the distance between two disjoint convex polygons.
fn boundary_distance(x: &[DVec2], y: &[DVec2]) -> f64 {
    let to_edge = |p: DVec2, a: DVec2, b: DVec2| {
        let e = b - a;
        let t = ((p - a).dot(e) / e.length_squared()).clamp(0.0, 1.0);
        (a + e * t - p).length()
    };
    let mut d = f64::INFINITY;
    for (p, q) in [(x, y), (y, x)] {
        for v in p {
            for i in 0..q.len() {
                d = d.min(to_edge(*v, q[i], q[(i + 1) % q.len()]));
            }
        }
    }
    d
}

/// Polygons with the same centre overlap: the corner test must not
/// call them apart along a line of centres of zero length.
#[test]
fn concentric_polygons_touch() {
    let a = ConvexPolygon::regular(6, 1.0)
        .unwrap()
        .with_overlap(OverlapMeasure::Winkler);
    let b = ConvexPolygon::regular(6, 0.8)
        .unwrap()
        .with_overlap(OverlapMeasure::Winkler);
    let p = DVec2::new(0.3, -0.2);
    let (rot_a, rot_b) = (DVec2::from_angle(0.1), DVec2::from_angle(0.4));
    let mut cp = ContactPoint::NONE;
    let mut gap = f64::NAN;
    let touch = polygon_polygon_gap(p, rot_a, &a, p, rot_b, &b, None, &mut cp, &mut gap);
    assert!(touch && gap == 0.0, "{touch} {gap}");
}
