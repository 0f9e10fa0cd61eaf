//! Polygon–wall and polygon–disk contacts.
use super::*;

/// [`polygon_wall`] against the floor: the segment along x through the
/// origin, facing +y, 10 each way.
fn on_floor(p: DVec2, angle: f64, h: &ConvexPolygon) -> Option<ContactPoint> {
    polygon_wall(p, angle, h, DVec2::ZERO, DVec2::Y, DVec2::X, 10.0)
}

#[test]
fn polygon_wall_on_a_face_and_a_corner() {
    let r = 0.5;
    let h = ConvexPolygon::regular(6, r).unwrap();
    let delta = 1e-3;
    // resting on a flat face: point straight below the centroid
    let c = on_floor(DVec2::new(0.3, r - delta), 0.0, &h).unwrap();
    assert!((c.normal - DVec2::new(0.0, -1.0)).length() < 1e-15);
    assert!(close(c.overlap, delta, 1e-14));
    assert!(close(c.point.x, 0.3, 1e-12), "{:?}", c.point);
    // trapezoid sliver: width s at y = −δ, s + 2δ/√3 at y = 0
    let (b1, b2) = (
        2.0 * r / 3f64.sqrt(),
        2.0 * r / 3f64.sqrt() + 2.0 * delta / 3f64.sqrt(),
    );
    let yc = -delta + delta * (b1 + 2.0 * b2) / (3.0 * (b1 + b2));
    assert!(close(c.point.y, yc, 1e-12), "{:?} vs {yc}", c.point);
    assert!(c.curvature_b.is_infinite() && close(c.curvature_a, h.bounding_radius(), 0.0));
    // on a corner (rotated 30°): triangle sliver, centroid at depth/3
    let rc = h.bounding_radius();
    let c = on_floor(DVec2::new(0.3, rc - delta), PI / 6.0, &h).unwrap();
    assert!(close(c.overlap, delta, 1e-12));
    assert!(close(c.point.x, 0.3, 1e-12));
    assert!(close(c.point.y, -delta / 3.0, 1e-9));
    // tilted wall (a ceiling facing down), infinite extent
    let c = polygon_wall(
        DVec2::new(0.0, 5.0 - r + delta),
        0.0,
        &h,
        DVec2::new(7.0, 5.0),
        -DVec2::Y,
        DVec2::X,
        f64::INFINITY,
    )
    .unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-15);
    assert!(close(c.overlap, delta, 1e-12));
    assert!(close(c.point.x, 0.0, 1e-12));
}

#[test]
fn polygon_wall_at_and_beyond_the_segment_ends() {
    let r = 0.5;
    let h = ConvexPolygon::regular(6, r).unwrap();
    let delta = 1e-3;
    // beyond the segment end: no contact; half over the end: clipped
    assert!(on_floor(DVec2::new(12.0, r - delta), 0.0, &h).is_none());
    let c = on_floor(DVec2::new(10.0, r - delta), 0.0, &h).unwrap();
    let s = 2.0 * r / 3f64.sqrt(); // bottom face spans x ∈ [10 − s/2, 10 + s/2]
    // left half of the trapezoid: rectangle + thin triangle
    let (a_rect, x_rect) = (0.5 * s * delta, 10.0 - 0.25 * s);
    let t = delta / 3f64.sqrt();
    let (a_tri, x_tri) = (0.5 * delta * t, 10.0 - 0.5 * s - t / 3.0);
    let xc = (a_rect * x_rect + a_tri * x_tri) / (a_rect + a_tri);
    assert!(close(c.point.x, xc, 1e-12), "{:?} vs {xc}", c.point);
    assert!(close(c.overlap, delta, 1e-12));
    // centroid just beyond the end: the end point pushes on the bottom face
    let c = on_floor(DVec2::new(10.01, r - delta), 0.0, &h).unwrap();
    assert!((c.normal - DVec2::new(0.0, -1.0)).length() < 1e-14);
    assert!(close(c.overlap, delta, 1e-12));
    assert!((c.point - DVec2::new(10.0, -0.5 * delta)).length() < 1e-12);
    assert!(c.curvature_b.is_infinite());
    // ... and near a corner of the hexagon: end point inside, nearest face slanted
    let c = on_floor(DVec2::new(10.0 + h.bounding_radius() - 0.01, 0.0), 0.0, &h).unwrap();
    assert!(
        (c.normal - DVec2::from_angle(-5.0 * PI / 6.0)).length() < 1e-12
            || (c.normal - DVec2::from_angle(5.0 * PI / 6.0)).length() < 1e-12,
        "{:?}",
        c.normal
    );
    assert!(close(c.overlap, 0.01 * (PI / 6.0).cos(), 1e-12));
    // beyond the end with the end point outside the polygon: none
    assert!(on_floor(DVec2::new(10.4, r - delta), 0.0, &h).is_none());
    // far behind the wall: other side, no contact
    assert!(on_floor(DVec2::new(0.0, -0.7), 0.0, &h).is_none());
}

#[test]
fn polygon_disk_cases() {
    let s = square(1.0);
    // face region, centre outside
    let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.2, 1.4), 0.5).unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-15);
    assert!(close(c.overlap, 0.1, 1e-14));
    assert!((c.point - DVec2::new(0.2, 0.95)).length() < 1e-14);
    assert!(close(c.curvature_b, 0.5, 0.0) && close(c.curvature_a, 2f64.sqrt(), 1e-15));
    // vertex region
    let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(1.3, 1.4), 0.6).unwrap();
    assert!((c.normal - DVec2::new(0.6, 0.8)).length() < 1e-14);
    assert!(close(c.overlap, 0.1, 1e-14));
    assert!((c.point - DVec2::new(0.97, 0.96)).length() < 1e-14);
    // centre inside the polygon
    let c = polygon_disk(DVec2::ZERO, 0.0, &s, DVec2::new(0.0, 0.9), 0.2).unwrap();
    assert!((c.normal - DVec2::Y).length() < 1e-15);
    assert!(close(c.overlap, 0.3, 1e-14));
    assert!((c.point - DVec2::new(0.0, 0.85)).length() < 1e-14);
    // rotated and translated polygon: same contact in the rotated frame
    let phi = 1.1;
    let rot = DVec2::from_angle(phi);
    let p = DVec2::new(-3.0, 2.0);
    let c = polygon_disk(p, phi, &s, p + rot.rotate(DVec2::new(1.3, 1.4)), 0.6).unwrap();
    assert!((c.normal - rot.rotate(DVec2::new(0.6, 0.8))).length() < 1e-13);
    assert!(close(c.overlap, 0.1, 1e-13));
    assert!((c.point - (p + rot.rotate(DVec2::new(0.97, 0.96)))).length() < 1e-13);
    // a 64-gon disk stand-in gives nearly the same face contact
    let r = 0.5;
    let g = ConvexPolygon::regular(64, r).unwrap();
    let ctr = DVec2::new(0.2, 1.0 + r - 0.01);
    let cd = polygon_disk(DVec2::ZERO, 0.0, &s, ctr, r).unwrap();
    let cg = polygon_polygon(DVec2::ZERO, 0.0, &s, ctr, 0.0, &g, None).unwrap();
    assert!((cg.normal - cd.normal).length() < 1e-12);
    assert!(close(cg.overlap, cd.overlap, 1e-12)); // flat face of the 64-gon down
    assert!((cg.point - cd.point).length() < 0.01);
}

#[test]
fn polygon_disk_matches_fine_polygon() {
    // Randomised: disk vs a square compared with a 64-gon of the same
    // inscribed radius rotated by a random angle: depth differs by at
    // most circumradius − inscribed radius.
    let s = square(1.0);
    let r = 0.5;
    let g = ConvexPolygon::regular(64, r).unwrap();
    let gap = g.bounding_radius() - r;
    let mut rng = Rng(99);
    let mut n = 0;
    for _ in 0..2000 {
        let ctr = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(1.0, 1.9);
        let ang = rng.range(0.0, 2.0 * PI);
        if let (Some(cd), Some(cg)) = (
            polygon_disk(DVec2::ZERO, 0.0, &s, ctr, r),
            polygon_polygon(DVec2::ZERO, 0.0, &s, ctr, ang, &g, None),
        ) {
            n += 1;
            assert!(cg.overlap >= cd.overlap - 1e-12 && cg.overlap <= cd.overlap + gap + 1e-12);
        }
    }
    assert!(n > 200, "{n}");
}
