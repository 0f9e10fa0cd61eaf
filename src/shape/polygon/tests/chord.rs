//! The `Chord` contact: area gradient, shapes, degenerate cases and walls.
use super::*;

fn chord(p: &ConvexPolygon) -> ConvexPolygon {
    p.clone().with_overlap(OverlapMeasure::Chord)
}

#[test]
fn chord_force_is_the_area_gradient() {
    // Finite differences of the overlap area A: moving b by dx changes A
    // by −L n·dx, turning b by dθ about its centroid by −L (m − c_b)×n dθ
    // (and turning a about its own centroid by +L (m − c_a)×n dθ), with
    // L n = the chord vector and m the contact point.
    let mut rng = Rng(0xfeed_f00d);
    let mut checked = 0;
    for _ in 0..3000 {
        let a = chord(&random_convex(&mut rng, 12));
        let b = chord(&random_convex(&mut rng, 12));
        let pa = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let pb = pa + DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.5, 3.5);
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let Some(c) = polygon_polygon(pa, aa, &a, pb, ab, &b, None) else {
            continue;
        };
        let area = overlap_area(pa, aa, &a, pb, ab, &b);
        // Skip the nested fallback (the area does not change under
        // translation, there is no chord).
        if area < 1e-6 || (area - a.area().min(b.area())).abs() < 1e-9 {
            continue;
        }
        let ln = c.normal * (area / c.overlap);
        if c.overlap
            >= CHORD_DEPTH_CAP * brute_min_depth(pa, aa, &a, pb, ab, &b).unwrap() * (1.0 - 1e-9)
        {
            continue; // capped: deep overlap, A/L not the overlap
        }
        let h = 1e-6;
        let f = |pa: DVec2, aa: f64, pb: DVec2, ab: f64| overlap_area(pa, aa, &a, pb, ab, &b);
        let dx = (f(pa, aa, pb + DVec2::X * h, ab) - f(pa, aa, pb - DVec2::X * h, ab)) / (2.0 * h);
        let dy = (f(pa, aa, pb + DVec2::Y * h, ab) - f(pa, aa, pb - DVec2::Y * h, ab)) / (2.0 * h);
        let dtb = (f(pa, aa, pb, ab + h) - f(pa, aa, pb, ab - h)) / (2.0 * h);
        let dta = (f(pa, aa + h, pb, ab) - f(pa, aa - h, pb, ab)) / (2.0 * h);
        let scale = ln.length().max(1e-3);
        let tol = 1e-6 * scale + 1e-7;
        assert!(
            (DVec2::new(dx, dy) + ln).length() < tol,
            "{dx} {dy} vs {ln:?}"
        );
        assert!(
            (dtb + (c.point - pb).perp_dot(ln)).abs() < tol * 3.0,
            "{dtb}"
        );
        assert!(
            (dta - (c.point - pa).perp_dot(ln)).abs() < tol * 3.0,
            "{dta}"
        );
        checked += 1;
    }
    assert!(checked > 500, "{checked}");
}

#[test]
fn chord_contact_shapes() {
    let h = chord(&ConvexPolygon::regular(6, 1.0).unwrap());
    let rc = h.bounding_radius();
    let d = 1e-3;
    // Head-on corner–corner: diamond overlap with diagonals d and √3 d,
    // normal along the line of centres, point on it, A/L = d/2.
    let c = polygon_polygon(
        DVec2::ZERO,
        0.0,
        &h,
        DVec2::new(2.0 * rc - d, 0.0),
        0.0,
        &h,
        None,
    )
    .unwrap();
    assert!((c.normal - DVec2::X).length() < 1e-9, "{:?}", c.normal);
    assert!(close(c.overlap, 0.5 * d, 1e-9));
    assert!((c.point - DVec2::new(rc - 0.5 * d, 0.0)).length() < 1e-12);
    // ... the same with any prev normal: no hysteresis, no flip.
    for prev in [DVec2::from_angle(0.5), DVec2::from_angle(-0.5), -DVec2::X] {
        let c2 = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &h,
            DVec2::new(2.0 * rc - d, 0.0),
            0.0,
            &h,
            Some(prev),
        )
        .unwrap();
        assert!((c2.normal - c.normal).length() < 1e-9);
        assert!(close(c2.overlap, c.overlap, 1e-15));
        assert!((c2.point - c.point).length() < 1e-15);
    }
    // Face to face, offset: the chord joins the ends of the overlap, its
    // midpoint is the middle of the common face.
    let s = chord(&square(1.0));
    let c = polygon_polygon(
        DVec2::ZERO,
        0.0,
        &s,
        DVec2::new(0.4, 2.0 - d),
        0.0,
        &s,
        None,
    )
    .unwrap();
    let l = (1.6f64 * 1.6 + d * d).sqrt();
    assert!(close(c.overlap, 1.6 * d / l, 1e-12));
    assert!(
        (c.normal - DVec2::new(d, 1.6) / l).length() < 1e-9,
        "{:?}",
        c.normal
    );
    assert!((c.point - DVec2::new(0.2, 1.0 - 0.5 * d)).length() < 1e-12);
    // Swap symmetry.
    let c2 = polygon_polygon(
        DVec2::new(0.4, 2.0 - d),
        0.0,
        &s,
        DVec2::ZERO,
        0.0,
        &s,
        None,
    )
    .unwrap();
    assert!((c2.normal + c.normal).length() < 1e-12);
    assert!(close(c2.overlap, c.overlap, 1e-15) && (c2.point - c.point).length() < 1e-14);
    // A corner entering a face: chord on the face, A/L = depth/2.
    let c = polygon_polygon(
        DVec2::ZERO,
        PI / 4.0,
        &s,
        DVec2::new(0.1, 2f64.sqrt() + 1.0 - d),
        0.0,
        &s,
        None,
    )
    .unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-9);
    assert!(close(c.overlap, 0.5 * d, 1e-12));
    assert!((c.point - DVec2::new(0.0, 2f64.sqrt() - d)).length() < 1e-12);
}

#[test]
fn chord_degenerate_cases_are_finite_and_continuous() {
    let h = chord(&ConvexPolygon::regular(6, 1.0).unwrap());
    let s = chord(&square(1.0));
    let rc = h.bounding_radius();
    let ok = |c: &ContactPoint| {
        c.normal.is_finite()
            && (c.normal.length() - 1.0).abs() < 1e-12
            && c.overlap.is_finite()
            && c.overlap >= 0.0
            && c.point.is_finite()
    };
    // First touch: the normal tends to the SAT normal, the overlap to 0.
    for d in [1e-3, 1e-6, 1e-9, 1e-12, 1e-15] {
        // corner–corner, slightly off the line of centres
        let c = polygon_polygon(
            DVec2::ZERO,
            0.0,
            &h,
            DVec2::new(2.0 * rc - d, 0.3 * d),
            0.0,
            &h,
            Some(DVec2::X),
        );
        if let Some(c) = c {
            assert!(ok(&c), "{c:?}");
            assert!(c.overlap <= 2.0 * d + 1e-15);
        }
        // corner on a face
        let c = polygon_polygon(
            DVec2::ZERO,
            PI / 4.0,
            &s,
            DVec2::new(0.1, 2f64.sqrt() + 1.0 - d),
            0.0,
            &s,
            None,
        );
        if let Some(c) = c {
            assert!(ok(&c), "{c:?}");
            assert!((c.normal - DVec2::Y).length() < 1e-6, "{d}: {:?}", c.normal);
            assert!(c.overlap <= 2.0 * d + 1e-15);
        }
    }
    // A vertex exactly on the other's edge, and exactly coincident faces.
    for pb in [
        DVec2::new(0.0, 2.0),
        DVec2::new(1.0, 2.0),
        DVec2::new(2.0, 2.0),
        DVec2::new(0.5, 1.5),
    ] {
        if let Some(c) = polygon_polygon(DVec2::ZERO, 0.0, &s, pb, 0.0, &s, None) {
            assert!(ok(&c), "{pb}: {c:?}");
        }
    }
    let c = polygon_polygon(
        DVec2::ZERO,
        0.0,
        &s,
        DVec2::new(0.0, 2.0 - 1e-3),
        0.0,
        &s,
        None,
    )
    .unwrap();
    assert!(ok(&c) && (c.normal - DVec2::Y).length() < 1e-12 && close(c.overlap, 1e-3, 1e-12));
    // Nested (a small square inside a big one, and concentric): SAT fallback.
    let small = chord(&square(0.2));
    for off in [DVec2::ZERO, DVec2::new(0.3, 0.1), DVec2::new(0.0, 0.79)] {
        let c = polygon_polygon(DVec2::ZERO, 0.0, &s, off, 0.3, &small, None).unwrap();
        assert!(ok(&c), "{c:?}");
        let c2 = polygon_polygon(DVec2::ZERO, 0.0, &s, off, 0.3, &small, None).unwrap();
        assert_eq!(c, c2);
        let c3 = polygon_polygon(off, 0.3, &small, DVec2::ZERO, 0.0, &s, None).unwrap();
        assert!(ok(&c3), "{c3:?}");
    }
    // Identical placement.
    let c = polygon_polygon(DVec2::ZERO, 0.0, &h, DVec2::ZERO, 0.0, &h, None).unwrap();
    assert!(ok(&c), "{c:?}");
    // Random deep and shallow overlaps: always finite.
    let mut rng = Rng(5);
    for _ in 0..20000 {
        let a = chord(&random_convex(&mut rng, 10));
        let b = chord(&random_convex(&mut rng, 10));
        let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(0.0, 3.0);
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        if let Some(c) = polygon_polygon(DVec2::ZERO, aa, &a, pb, ab, &b, None) {
            assert!(ok(&c), "{c:?}");
            let d = brute_min_depth(DVec2::ZERO, aa, &a, pb, ab, &b).unwrap_or(0.0);
            assert!(c.overlap <= CHORD_DEPTH_CAP * d * (1.0 + 1e-12) + 1e-15);
        }
    }
}

#[test]
fn chord_mean_depth_against_sat_depth() {
    // How close the guard cap comes to binding: (A/L) / SAT depth over
    // shallow random contacts (overlap area below 2 % of the smaller
    // polygon), and for hexagons of the scenes' two sizes.
    let mut rng = Rng(77);
    let ratio = |rng: &mut Rng, a: &ConvexPolygon, b: &ConvexPolygon, dist: (f64, f64)| {
        let pb = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(dist.0, dist.1);
        let (aa, ab) = (rng.range(-4.0, 4.0), rng.range(-4.0, 4.0));
        let c = polygon_polygon(DVec2::ZERO, aa, a, pb, ab, b, None)?;
        let area = overlap_area(DVec2::ZERO, aa, a, pb, ab, b);
        if area > 0.02 * a.area().min(b.area()) {
            return None;
        }
        let d = brute_min_depth(DVec2::ZERO, aa, a, pb, ab, b).unwrap();
        Some(c.overlap / d)
    };
    let (mut n, mut worst) = (0, 0.0f64);
    for _ in 0..40000 {
        let a = chord(&random_convex(&mut rng, 12));
        let b = chord(&random_convex(&mut rng, 12));
        if let Some(x) = ratio(&mut rng, &a, &b, (0.5, 3.5)) {
            worst = worst.max(x);
            n += 1;
        }
    }
    let (h5, h3) = (
        chord(&ConvexPolygon::regular(6, 5.0).unwrap()),
        chord(&ConvexPolygon::regular(6, 3.0).unwrap()),
    );
    let (mut nh, mut worst_h) = (0, 0.0f64);
    for k in 0..40000 {
        let (a, b, lo) = match k % 3 {
            0 => (&h5, &h5, 10.0),
            1 => (&h5, &h3, 8.0),
            _ => (&h3, &h3, 6.0),
        };
        if let Some(x) = ratio(&mut rng, a, b, (lo - 0.5, lo + 3.0)) {
            worst_h = worst_h.max(x);
            nh += 1;
        }
    }
    println!(
        "shallow chord contacts: {n} random, largest (A/L)/depth_SAT = {worst:.4}; {nh} hexagon pairs, largest {worst_h:.4}"
    );
    assert!(n > 500 && nh > 5000, "{n} {nh}");
    assert!(worst < 0.8 * CHORD_DEPTH_CAP, "{worst}");
    assert!(worst_h <= 1.0, "{worst_h}");
}

#[test]
fn chord_polygon_wall() {
    let r = 0.5;
    let h = chord(&ConvexPolygon::regular(6, r).unwrap());
    let delta = 1e-3;
    // Flat face: point on the wall line below the centroid, A/L ≈ δ.
    let c = polygon_wall(
        DVec2::new(0.3, r - delta),
        0.0,
        &h,
        DVec2::ZERO,
        DVec2::Y,
        DVec2::X,
        10.0,
    )
    .unwrap();
    assert!((c.normal + DVec2::Y).length() < 1e-15);
    assert!(
        (c.point - DVec2::new(0.3, 0.0)).length() < 1e-12,
        "{:?}",
        c.point
    );
    let s = 2.0 * r / 3f64.sqrt();
    let (b1, b2) = (s, s + 2.0 * delta / 3f64.sqrt());
    assert!(close(c.overlap, 0.5 * (b1 + b2) * delta / b2, 1e-12));
    // Corner: triangle, A/L = δ/2, point on the line above the corner.
    let rc = h.bounding_radius();
    let c = polygon_wall(
        DVec2::new(0.3, rc - delta),
        PI / 6.0,
        &h,
        DVec2::ZERO,
        DVec2::Y,
        DVec2::X,
        10.0,
    )
    .unwrap();
    assert!(close(c.overlap, 0.5 * delta, 1e-12));
    assert!((c.point - DVec2::new(0.3, 0.0)).length() < 1e-12);
    // Tilted by θ: the force through the chord midpoint is the exact area
    // gradient in rotation too.
    let (y, th) = (r - delta, 2e-3);
    let area = |y: f64, th: f64| {
        let mut b1 = ClipBuf::<12>::new();
        let mut b2 = ClipBuf::<12>::new();
        b1.load(h.world_vertices_iter(DVec2::new(0.3, y), th));
        clip_half_plane(&b1, DVec2::Y, 0.0, 0, &mut b2);
        polygon_area(b2.as_slice())
    };
    let c = polygon_wall(
        DVec2::new(0.3, y),
        th,
        &h,
        DVec2::ZERO,
        DVec2::Y,
        DVec2::X,
        10.0,
    )
    .unwrap();
    let l = area(y, th) / c.overlap;
    let e = 1e-7;
    let dth = (area(y, th + e) - area(y, th - e)) / (2.0 * e);
    let dy = (area(y + e, th) - area(y - e, th)) / (2.0 * e);
    assert!(close(dy, -l, 1e-6 * l), "{dy} vs {l}");
    let lever = (c.point - DVec2::new(0.3, y)).perp_dot(c.normal * l);
    assert!(close(dth, lever, 1e-8), "{dth} vs {lever}");
    // Over the segment end: chord limited to the segment.
    let c = polygon_wall(
        DVec2::new(10.0, r - delta),
        0.0,
        &h,
        DVec2::ZERO,
        DVec2::Y,
        DVec2::X,
        10.0,
    )
    .unwrap();
    assert!(c.point.x < 10.0 && c.point.x > 10.0 - 0.5 * s);
    assert!(c.overlap.is_finite() && c.overlap > 0.0 && c.overlap <= delta);
    // Just touching: finite.
    for d in [1e-9, 1e-13, 1e-16] {
        if let Some(c) = polygon_wall(
            DVec2::new(0.0, rc - d),
            PI / 6.0,
            &h,
            DVec2::ZERO,
            DVec2::Y,
            DVec2::X,
            10.0,
        ) {
            assert!(c.overlap.is_finite() && c.overlap <= d && c.point.is_finite());
        }
    }
}
