//! The `Winkler` contact: closed form against dual numbers, and the corner
//! path, the noted configurations and the lanes against the clip.
use super::*;

/// The closed-form Winkler gradient (`winkler::potential`) against the
/// dual-number one (`winkler::potential_dual`) on the clip regions of
/// random convex pairs and hexagon pairs, shallow to deep.
#[test]
fn winkler_closed_form_matches_dual_numbers() {
    let mut rng = Rng(0x00c1_05ed);
    let (mut checked, mut worst, mut triangles, mut quads) = (0, 0.0f64, 0, 0);
    let mut trapezoids = 0;
    let closed0 = winkler::TRAPEZOIDS.with(|t| t.get());
    for k in 0..20_000 {
        let (a, b) = if k % 2 == 0 {
            (random_convex(&mut rng, 12), random_convex(&mut rng, 12))
        } else {
            let h = ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap();
            (
                h.clone(),
                ConvexPolygon::regular(6, rng.range(0.5, 1.5)).unwrap(),
            )
        };
        let reach = a.bounding_radius() + b.bounding_radius();
        let depth = if k % 3 == 0 { 1e-4 } else { 0.4 };
        let off = DVec2::from_angle(rng.range(0.0, 2.0 * PI)) * rng.range(1.0 - depth, 1.0) * reach;
        let rel = DVec2::from_angle(rng.range(-PI, PI));
        let wb: Vec<DVec2> = b.vertices.iter().map(|v| off + rel.rotate(*v)).collect();
        let lines = a.face_lines();
        let start = facing_face(lines, off);
        let mut b1 = ClipBuf::<130>::new();
        let mut b2 = ClipBuf::<130>::new();
        let region = clip_convex(&wb, lines, start, &mut b1, &mut b2);
        if region.len < 3 {
            continue;
        }
        let ell = a.mean_side().min(b.mean_side());
        let reg = region.winkler_region();
        let new = winkler::potential::<130>(&reg, &wb, off, lines, ell);
        let old = winkler::potential_dual::<130>(&reg, &wb, off, lines, ell);
        let (Some(new), Some(old)) = (new, old) else {
            assert_eq!(new.is_some(), old.is_some(), "case {k}");
            continue;
        };
        let s = old.grad.length();
        let r = a.bounding_radius().max(b.bounding_radius());
        let err = [
            (new.overlap - old.overlap).abs() / old.overlap,
            (new.grad - old.grad).length() / s,
            (new.grad_turn - old.grad_turn).abs() / (s * r),
            (new.point - old.point).length() / r,
        ];
        for (i, e) in err.iter().enumerate() {
            assert!(
                *e < 1e-9,
                "case {k}, component {i}: {e:e}\n{new:?}\n{old:?}"
            );
            worst = worst.max(*e);
        }
        checked += 1;
        triangles += usize::from(region.len == 3);
        quads += usize::from(region.len == 4);
        // One clipper edge or one subject edge: a face in a face.
        let clipper_edges = reg.on_clip.iter().filter(|c| **c).count();
        trapezoids += usize::from(region.len == 4 && clipper_edges != 2);
    }
    println!(
        "closed form vs dual numbers: {checked} regions ({triangles} triangles, {quads} quadrilaterals, {trapezoids} of them a face in a face), worst relative difference {worst:.1e}"
    );
    // The trapezoid's closed form itself ran (not only the sweep after
    // an overhang).
    let closed = winkler::TRAPEZOIDS.with(|t| t.get()) - closed0;
    println!("  faces in faces in closed form: {closed}");
    assert!(
        checked > 5_000 && triangles > 1_000 && trapezoids > 200 && closed > 150,
        "{checked} {triangles} {trapezoids} {closed}"
    );
}

/// The `Winkler` contact with the corner path (`corner::winkler_corner`)
/// against the clip-only reference, on random hexagon pairs and random
/// convex pairs of up to 8 sides, shallow to deep, with and without a
/// previous normal: the same `None`/`Some` and the same contact to 1e-9.
#[test]
fn winkler_corner_path_matches_the_clip() {
    let mut rng = Rng(0x0c07_7e57);
    let (mut contacts, mut corners, mut worst) = (0, 0, 0.0f64);
    let taken0 = corner::counts::get();
    for k in 0..30_000 {
        let (a, b) = winkler_pair(&mut rng, k);
        let reach = a.bounding_radius() + b.bounding_radius();
        let depth = [1e-6, 1e-3, 0.05, 0.4][k % 4];
        let dir = DVec2::from_angle(rng.range(-PI, PI));
        let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        // From the inscribed circles' sum (less `depth`) to the reach.
        let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
        let pb = pa + dir * rng.range(near, reach);
        let (ra, rb) = (
            DVec2::from_angle(rng.range(-PI, PI)),
            DVec2::from_angle(rng.range(-PI, PI)),
        );
        let prev = (k % 5 == 1).then_some(dir);
        let (mut new, mut old) = (ContactPoint::NONE, ContactPoint::NONE);
        let mut gap = 0.0;
        let new = polygon_polygon_n::<8, 18, true>(
            pa, ra, &a, pb, rb, &b, prev, &mut new, &mut gap, &mut 0,
        )
        .then_some(new);
        let old = polygon_polygon_n::<8, 18, false>(
            pa, ra, &a, pb, rb, &b, prev, &mut old, &mut 0.0, &mut 0,
        )
        .then_some(old);
        let (Some(new), Some(old)) = (new, old) else {
            assert_eq!(new, old, "case {k}");
            continue;
        };
        let r = a.bounding_radius().max(b.bounding_radius());
        worst = worst.max(same_contact(k, &new, &old, r));
        assert_eq!(
            (new.curvature_a, new.curvature_b),
            (old.curvature_a, old.curvature_b)
        );
        contacts += 1;
        let inv = DVec2::new(ra.x, -ra.y);
        let (off, rel) = (inv.rotate(pb - pa), inv.rotate(rb));
        let pair = corner::Pair {
            av: &a.vertices,
            a_lines: a.face_lines(),
            bv: &b.vertices,
            b_lines: b.face_lines(),
            off,
            rel,
            ell: a.mean_side().min(b.mean_side()),
        };
        corners += usize::from(matches!(
            corner::winkler_corner(&pair, &mut 0),
            Corner::Contact(_)
        ));
    }
    let taken = corner::counts::get().map(|x| x as i64);
    let taken: Vec<i64> = taken
        .iter()
        .zip(taken0)
        .map(|(t, t0)| t - t0 as i64)
        .collect();
    println!(
        "corner path vs clip: {contacts} contacts ({corners} by the corner path; faces of b / a in a face {} / {}, deeper neighbour of b / a {} / {}), worst relative difference {worst:.1e}",
        taken[0], taken[1], taken[2], taken[3]
    );
    assert!(contacts > 15_000 && corners > 4_000, "{contacts} {corners}");
    // Each later-added configuration decided some contacts
    // (checked against the clip above).
    assert!(taken.iter().all(|t| *t > 20), "{taken:?}");
}

/// The bits of a contact (all its fields).
fn contact_bits(c: &ContactPoint) -> [u64; 8] {
    [
        c.normal.x,
        c.normal.y,
        c.overlap,
        c.point.x,
        c.point.y,
        c.curvature_a,
        c.curvature_b,
        c.force_scale,
    ]
    .map(f64::to_bits)
}

/// The noted configurations four at a time in vector lanes
/// (`noted4::noted_contacts`) against the scalar path: on random
/// hexagon pairs and the next step's pose, a lane holds exactly when the
/// scalar path's note decided the contact by its triangle or
/// quadrilateral, and then with the scalar bits; both kinds of lane
/// (held, fell back) occur for every note kind.
#[test]
fn lanes_give_the_scalar_bits_of_noted_configurations() {
    use crate::shape::noted4::{self, Kind, Lane};
    let bits = contact_bits;
    let mut rng = Rng(0x1a2e_5eed);
    let pool: Vec<ConvexPolygon> = (0..12)
        .map(|_| {
            ConvexPolygon::regular(6, rng.range(0.5, 1.5))
                .unwrap()
                .with_overlap(OverlapMeasure::Winkler)
        })
        .collect();
    // Per kind: the rows waiting, with the scalar path's contact when
    // its note decided it by the triangle or the quadrilateral (None
    // otherwise).
    let mut queues: [Vec<(Lane, Option<ContactPoint>)>; 3] = [vec![], vec![], vec![]];
    let (mut held, mut fell_back) = ([0; 3], [0; 3]);
    for k in 0..40_000 {
        let (a, b) = (&pool[k % 12], &pool[(k / 12 + 5 * k) % 12]);
        let depth = [1e-3, 0.05, 0.2][k % 3];
        let dir = DVec2::from_angle(rng.range(-PI, PI));
        let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
        let reach = a.bounding_radius() + b.bounding_radius();
        let pb = pa + dir * rng.range(near, reach);
        let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
        let (ra, rb) = (DVec2::from_angle(ta), DVec2::from_angle(tb));
        let mut note = 0;
        let mut cp = ContactPoint::NONE;
        if !polygon_polygon_n::<8, 18, true>(
            pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut note,
        ) {
            continue;
        }
        let Some((kind, .., a_corner)) = noted4::lane_kind(
            &crate::shape::Shape::Polygon(Box::new(a.clone())),
            &crate::shape::Shape::Polygon(Box::new(b.clone())),
            note,
        ) else {
            continue;
        };
        // The next step: b moved (up to 2 % of a size: some notes no
        // longer hold, and some pairs part).
        let step = 0.02 * reach * rng.next();
        let pb = pb + DVec2::from_angle(rng.range(-PI, PI)) * step;
        let rb = DVec2::from_angle(tb + rng.range(-0.02, 0.02));
        let trapezoids = super::corner::counts::get();
        let mut h = note;
        let hit =
            polygon_polygon_n::<8, 18, true>(pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut h);
        let by_triangle = hit && h == note && super::corner::counts::get()[..2] == trapezoids[..2];
        let lane = Lane {
            a,
            b,
            pa,
            rot_a: ra,
            pb,
            rot_b: rb,
            corner: (note & 7) as usize,
            a_corner,
        };
        let q = &mut queues[kind as usize];
        q.push((lane, by_triangle.then_some(cp)));
        if q.len() == 4 {
            let rows = std::array::from_fn(|l| q[l].0);
            let mut out = [ContactPoint::NONE; 4];
            let got = noted4::noted_contacts::<6>(kind, &rows, &mut out);
            for (l, (_, want)) in q.iter().enumerate() {
                assert_eq!(
                    got & 1 << l != 0,
                    want.is_some(),
                    "case {k}, lane {l}, {kind:?}"
                );
                if let Some(want) = want {
                    assert_eq!(bits(&out[l]), bits(want), "case {k}, lane {l}, {kind:?}");
                    held[kind as usize] += 1;
                } else {
                    fell_back[kind as usize] += 1;
                }
            }
            q.clear();
        }
    }
    println!("lanes held (B, A, Q) {held:?}, fell back {fell_back:?}");
    for kind in [Kind::B, Kind::A, Kind::Q] {
        assert!(held[kind as usize] > 2_000, "{kind:?}: {held:?}");
        assert!(fell_back[kind as usize] > 100, "{kind:?}: {fell_back:?}");
    }
}

/// The contact's note (`ContactPair::hint`): the configuration that
/// decided a contact, tried first on the next call, gives the contact
/// the search gives. On random hexagon and convex pairs: the same pose
/// again gives the same bits and keeps the note; a pose moved a little
/// gives, where the search decides by the same configuration, the same
/// bits, and otherwise the same contact to 1e-9 (the search clipped
/// what the note found); and any other note, however wrong, is checked
/// before it is used, so it changes the contact by round-off at most.
#[test]
fn noted_configurations_give_the_contact_the_search_gives() {
    let bits = contact_bits;
    let call =
        |pose: (DVec2, DVec2, DVec2, DVec2), a: &ConvexPolygon, b: &ConvexPolygon, note: u8| {
            let (pa, ra, pb, rb) = pose;
            let (mut cp, mut note) = (ContactPoint::NONE, note);
            let hit = polygon_polygon_n::<8, 18, true>(
                pa, ra, a, pb, rb, b, None, &mut cp, &mut 0.0, &mut note,
            );
            (hit.then_some(cp), note)
        };
    let mut rng = Rng(0x4e07_ed00);
    let (mut noted, mut same_path, mut other_path, mut wrong) = (0, 0, 0, 0);
    for k in 0..30_000 {
        let (a, b) = winkler_pair(&mut rng, k);
        let depth = [1e-3, 0.05, 0.2][k % 3];
        let dir = DVec2::from_angle(rng.range(-PI, PI));
        let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let near = (a.inscribed_radius() + b.inscribed_radius()) * (1.0 - depth);
        let reach = a.bounding_radius() + b.bounding_radius();
        let pb = pa + dir * rng.range(near, reach);
        let (ta, tb) = (rng.range(-PI, PI), rng.range(-PI, PI));
        let pose = (pa, DVec2::from_angle(ta), pb, DVec2::from_angle(tb));
        let r = a.bounding_radius().max(b.bounding_radius());
        let (first, h) = call(pose, &a, &b, 0);
        let Some(first) = first else { continue };
        if h == 0 {
            continue;
        }
        noted += 1;
        // The same pose with the note: the same bits, the same note.
        let (again, h2) = call(pose, &a, &b, h);
        assert_eq!(again.map(|c| bits(&c)), Some(bits(&first)), "case {k}");
        assert_eq!(h2, h, "case {k}");
        // The next step's pose: a small move of b.
        let step = 1e-3 * r;
        let moved = (
            pa,
            pose.1,
            pb + DVec2::from_angle(rng.range(-PI, PI)) * step,
            DVec2::from_angle(tb + rng.range(-1e-3, 1e-3)),
        );
        let (searched, hs) = call(moved, &a, &b, 0);
        let (hinted, hh) = call(moved, &a, &b, h);
        match (searched, hinted) {
            (Some(s), Some(t)) if hs == hh && hs != 0 => {
                assert_eq!(bits(&s), bits(&t), "case {k}");
                same_path += 1;
            }
            (Some(s), Some(t)) => {
                same_contact(k, &t, &s, r);
                other_path += 1;
            }
            (s, t) => assert_eq!(s.is_some(), t.is_some(), "case {k}"),
        }
        // A wrong note (any kind, any corners) is checked first.
        let bad = (rng.next() * 255.0) as u8 + 1;
        let (with_bad, _) = call(pose, &a, &b, bad);
        let with_bad =
            with_bad.unwrap_or_else(|| panic!("case {k}: note {bad:#x} lost the contact"));
        if bits(&with_bad) != bits(&first) {
            same_contact(k, &with_bad, &first, r);
            wrong += 1;
        }
    }
    println!(
        "notes: {noted} noted contacts; moved: {same_path} by the same configuration (same bits), {other_path} otherwise (to 1e-9); wrong notes that changed bits: {wrong}"
    );
    assert!(noted > 10_000 && same_path > 8_000, "{noted} {same_path}");
}

/// The `Winkler` polygon–wall contact with the corner path
/// (`corner::winkler_wall`: a corner or a face of the polygon in the
/// wall) against the clip-only reference, on random hexagons and convex
/// polygons of up to 8 sides pressed into a wall segment at random
/// angles and depths, some across the segment's ends: the same
/// `None`/`Some` and the same contact to 1e-9, and both configurations
/// taken by the corner path.
#[test]
fn winkler_wall_corner_path_matches_the_clip() {
    let mut rng = Rng(0x3a11_c0de);
    let (mut contacts, mut corners, mut faces, mut worst) = (0, 0, 0, 0.0f64);
    for k in 0..30_000 {
        let (poly, _) = winkler_pair(&mut rng, k);
        let normal = DVec2::from_angle(rng.range(-PI, PI));
        let tangent = DVec2::new(normal.y, -normal.x);
        // An endless wall every fifth case.
        let half = if k % 5 == 4 { f64::INFINITY } else { 3.0 };
        let wall = DVec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        let r = poly.bounding_radius();
        let depth = [1e-6, 1e-3, 0.05, 0.4][k % 4];
        let along = rng.range(-3.0 - r, 3.0 + r);
        let p =
            wall + tangent * along + normal * rng.range(poly.inscribed_radius() * (1.0 - depth), r);
        // A face nearly flat on the wall every other case.
        let angle = if k % 2 == 0 {
            let face = poly.normals[k % poly.normals.len()];
            face.angle_to(-normal) + rng.range(-1e-2, 1e-2)
        } else {
            rng.range(-PI, PI)
        };
        let rot = DVec2::from_angle(angle);
        let w = (wall, normal, tangent, half);
        let new = polygon_wall_n::<12, true>(p, rot, &poly, w);
        let old = polygon_wall_n::<12, false>(p, rot, &poly, w);
        let (Some(new), Some(old)) = (new, old) else {
            assert_eq!(new, old, "case {k}");
            continue;
        };
        worst = worst.max(same_contact(k, &new, &old, r));
        contacts += 1;
        let subject: Vec<DVec2> = poly.vertices.iter().map(|v| p + rot.rotate(*v)).collect();
        let line = (normal, normal.dot(wall));
        let wt = tangent.dot(wall);
        if corner::winkler_wall(&subject, line, tangent, wt, half, p, poly.mean_side()).is_some() {
            let inside = subject
                .iter()
                .filter(|v| normal.dot(**v) - line.1 <= 0.0)
                .count();
            corners += usize::from(inside == 1);
            faces += usize::from(inside == 2);
        }
    }
    println!(
        "wall corner path vs clip: {contacts} contacts ({corners} corners and {faces} faces by the corner path), worst relative difference {worst:.1e}"
    );
    assert!(
        contacts > 8_000 && corners > 3_000 && faces > 1_500,
        "{contacts} {corners} {faces}"
    );
}
