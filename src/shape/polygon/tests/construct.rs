//! Construction and closed-form geometry of convex polygons.
use super::*;

#[test]
fn hexagon_area_inertia_closed_form() {
    let r = 0.37;
    let h = ConvexPolygon::regular(6, r).unwrap();
    assert!(close(h.area(), 2.0 * 3f64.sqrt() * r * r, 1e-14));
    assert!(close(h.inertia_per_mass(), 5.0 / 9.0 * r * r, 1e-14));
    assert!(close(h.inscribed_radius(), r, 1e-14));
    assert!(close(h.bounding_radius(), r / (PI / 6.0).cos(), 1e-14));
    // side 2r/√3
    assert!(close(
        (h.vertices[1] - h.vertices[0]).length(),
        2.0 * r / 3f64.sqrt(),
        1e-14
    ));
    // flat face down: face 0 normal is −y
    let n0 = h.face_normal(0);
    assert!(close(n0.x, 0.0, 1e-15) && close(n0.y, -1.0, 1e-15));
    assert!(h.centroid().length() < 1e-15);
}

#[test]
fn regular_ngon_closed_forms_and_64gon_vs_disk() {
    for &n in &[3usize, 4, 5, 6, 8, 17, 64] {
        let r = 1.3;
        let p = ConvexPolygon::regular(n, r).unwrap();
        let t = PI / n as f64;
        let area = n as f64 * r * r * t.tan();
        let ipm = r * r * (2.0 + (2.0 * t).cos()) / (6.0 * t.cos() * t.cos());
        assert!(close(p.area(), area, 1e-12 * area), "n={n}");
        assert!(close(p.inertia_per_mass(), ipm, 1e-12 * ipm), "n={n}");
    }
    let r = 1.0;
    let p = ConvexPolygon::regular(64, r).unwrap();
    let rc = p.bounding_radius();
    // vs circumscribed disk (radius = circumradius) and inscribed disk
    let rel = |x: f64, y: f64| (x - y).abs() / y;
    assert!(rel(p.area(), PI * rc * rc) < 2e-3);
    assert!(rel(p.inertia_per_mass(), 0.5 * rc * rc) < 2e-3);
    assert!(rel(p.area(), PI * r * r) < 2e-3);
    assert!(rel(p.inertia_per_mass(), 0.5 * r * r) < 2e-3);
}

#[test]
fn regular_rejects_bad_input() {
    assert!(
        ConvexPolygon::regular(2, 1.0)
            .unwrap_err()
            .contains("at least 3")
    );
    assert!(
        ConvexPolygon::regular(65, 1.0)
            .unwrap_err()
            .contains("at most")
    );
    assert!(ConvexPolygon::regular(6, 0.0).is_err());
    assert!(ConvexPolygon::regular(6, f64::NAN).is_err());
}

#[test]
fn from_vertices_validation_and_recentring() {
    let cw = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(0.0, 1.0),
        DVec2::new(1.0, 1.0),
        DVec2::new(1.0, 0.0),
    ];
    let e = ConvexPolygon::from_vertices(cw).unwrap_err();
    assert!(e.contains("clockwise"), "{e}");
    let dart = vec![
        DVec2::new(0.0, 0.0),
        DVec2::new(2.0, 1.0),
        DVec2::new(0.0, 2.0),
        DVec2::new(0.5, 1.0),
    ];
    let e = ConvexPolygon::from_vertices(dart).unwrap_err();
    assert!(e.contains("not convex"), "{e}");
    // pentagram: all turns one way but winds twice
    let star: Vec<DVec2> = (0..5)
        .map(|i| DVec2::from_angle(i as f64 * 4.0 * PI / 5.0))
        .collect();
    let e = ConvexPolygon::from_vertices(star).unwrap_err();
    assert!(e.contains("not convex"), "{e}");
    let e = ConvexPolygon::from_vertices(vec![DVec2::ZERO, DVec2::X]).unwrap_err();
    assert!(e.contains("at least 3"), "{e}");
    let e = ConvexPolygon::from_vertices(vec![DVec2::ZERO, DVec2::X, 2.0 * DVec2::X]).unwrap_err();
    assert!(e.contains("degenerate"), "{e}");
    // offset square with a duplicate and a collinear vertex
    let p = ConvexPolygon::from_vertices(vec![
        DVec2::new(3.0, 5.0),
        DVec2::new(4.0, 5.0),
        DVec2::new(5.0, 5.0),
        DVec2::new(5.0, 7.0),
        DVec2::new(5.0, 7.0),
        DVec2::new(3.0, 7.0),
    ])
    .unwrap();
    assert_eq!(p.len(), 4);
    assert!(p.centroid().length() < 1e-14);
    assert!(close(p.area(), 4.0, 1e-14));
    assert!(close(p.vertices[0].x, -1.0, 1e-14) && close(p.vertices[0].y, -1.0, 1e-14));
    assert!(close(p.inscribed_radius(), 1.0, 1e-14));
}

#[test]
fn world_vertices_and_normals() {
    let s = square(1.0);
    let mut out = Vec::new();
    s.world_vertices(DVec2::new(10.0, 0.0), PI / 2.0, &mut out);
    // (-1,-1) rotated 90° → (1,-1)
    assert!((out[0] - DVec2::new(11.0, -1.0)).length() < 1e-14);
    let normals: Vec<DVec2> = s.face_normals().collect();
    assert!((normals[0] - DVec2::new(0.0, -1.0)).length() < 1e-15);
    assert!((normals[1] - DVec2::new(1.0, 0.0)).length() < 1e-15);
    let scaled = s.scaled(2.0);
    assert!(close(scaled.area(), 16.0, 1e-13));
}
