//! The fast polygon narrow phase must reproduce the original one to round-off.
//!
//! `cases()` builds a deterministic set of polygon pairs: random convex pairs,
//! random hexagon pairs (shallow and deep, with and without a previous normal)
//! and every candidate hexagon pair of the bench scene
//! `benches/data/shear_start_hexagons_hertz.ron` (after one step, and with the
//! hexagons slightly turned), plus polygon–wall cases. Every case
//! records its `ContactPoint`. With `GRAINBOX_EQUIV_WRITE=path` the test
//! writes them (reference, from the old code); with `GRAINBOX_EQUIV_READ=path`
//! it compares the current code with that file (relative 1e-12).
use std::f64::consts::PI;
use std::path::Path;

use glam::DVec2;
use grainbox::Simulation;
use grainbox::registry::Registry;
use grainbox::scene;
use grainbox::shape::polygon::{polygon_polygon_rot, polygon_wall};
use grainbox::shape::{ContactPoint, ConvexPolygon, OverlapMeasure, Shape};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn random_convex(rng: &mut Rng, max_sides: usize) -> ConvexPolygon {
    let n = 3 + (rng.next() * (max_sides - 2) as f64) as usize;
    let mut angles: Vec<f64> = (0..n).map(|_| rng.range(0.0, 2.0 * PI)).collect();
    angles.sort_by(f64::total_cmp);
    let r = rng.range(0.5, 1.5);
    let v = angles
        .iter()
        .map(|a| DVec2::from_angle(*a) * r * rng.range(0.8, 1.0))
        .collect();
    ConvexPolygon::from_vertices(v)
        .map(|p| p.with_overlap(OverlapMeasure::Winkler))
        .unwrap_or_else(|_| {
            ConvexPolygon::regular(n.max(3), 1.0)
                .unwrap()
                .with_overlap(OverlapMeasure::Winkler)
        })
}

/// Every case's result, in a fixed order.
fn cases() -> Vec<Option<ContactPoint>> {
    let mut out = Vec::new();
    let mut rng = Rng(12345);
    let hex = ConvexPolygon::regular(6, 1.0)
        .unwrap()
        .with_overlap(OverlapMeasure::Winkler);
    for k in 0..6000 {
        let (a, b) = if k % 3 == 0 {
            (random_convex(&mut rng, 9), random_convex(&mut rng, 9))
        } else {
            (hex.clone(), hex.clone())
        };
        let ta = rng.range(-PI, PI);
        let tb = rng.range(-PI, PI);
        let dir = DVec2::from_angle(rng.range(-PI, PI));
        let reach = a.bounding_radius() + b.bounding_radius();
        let dist = if k % 2 == 0 {
            rng.range(0.85, 1.0) * reach
        } else {
            rng.range(0.3, 1.0) * reach
        };
        let pa = DVec2::new(rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
        let pb = pa + dir * dist;
        let prev = (k % 4 == 1).then(|| DVec2::from_angle(dir.to_angle() + rng.range(-0.3, 0.3)));
        out.push(polygon_polygon_rot(
            pa,
            DVec2::from_angle(ta),
            &a,
            pb,
            DVec2::from_angle(tb),
            &b,
            prev,
        ));
        if k % 5 == 0 {
            let n = DVec2::from_angle(rng.range(-PI, PI));
            let c = pa - n * rng.range(0.5, 1.2) * a.bounding_radius();
            let half = if k % 2 == 0 {
                f64::INFINITY
            } else {
                rng.range(0.2, 3.0)
            };
            out.push(polygon_wall(pa, ta, &a, c, n, DVec2::new(n.y, -n.x), half));
        }
    }
    bench_scene_cases(&mut out);
    out
}

/// Every hexagon pair within reach in the bench scene after one step (the
/// jammed start of shear, before round-off differences between versions of
/// the narrow phase could grow), and again with every hexagon turned by a small
/// pseudo-random angle.
fn bench_scene_cases(out: &mut Vec<Option<ContactPoint>>) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/data/shear_start_hexagons_hertz.ron");
    let loaded = scene::load(&path, &[]).unwrap();
    let mut sim = Simulation::new(&loaded, &Registry::default()).unwrap();
    // One step fills the bodies; its round-off is far below the tolerance.
    sim.step();
    let b = sim.world.resource::<grainbox::model::Bodies>();
    let n = b.len();
    let mut rng = Rng(777);
    for jitter in [0.0, 0.01] {
        let rot: Vec<DVec2> = b
            .state
            .iter()
            .map(|s| DVec2::from_angle(s.angle + jitter * rng.range(-1.0, 1.0)))
            .collect();
        for i in 0..n {
            for j in i + 1..n {
                let (Shape::Polygon(pa), Shape::Polygon(pb)) = (&*b.shape[i], &*b.shape[j]) else {
                    continue;
                };
                let reach = pa.bounding_radius() + pb.bounding_radius();
                if b.pos(i).distance_squared(b.pos(j)) >= reach * reach {
                    continue;
                }
                let d = (b.pos(j) - b.pos(i)).normalize();
                for prev in [None, Some(d)] {
                    out.push(polygon_polygon_rot(
                        b.pos(i),
                        rot[i],
                        pa,
                        b.pos(j),
                        rot[j],
                        pb,
                        prev,
                    ));
                }
            }
        }
    }
}

fn encode(cs: &[Option<ContactPoint>]) -> String {
    let mut s = String::new();
    for c in cs {
        match c {
            None => s.push_str("-\n"),
            Some(c) => s.push_str(&format!(
                "{:e} {:e} {:e} {:e} {:e} {:e} {:e} {:e}\n",
                c.normal.x,
                c.normal.y,
                c.overlap,
                c.point.x,
                c.point.y,
                c.curvature_a,
                c.curvature_b,
                c.force_scale
            )),
        }
    }
    s
}

/// A tool more than a test: it needs a dump written by another commit, so
/// it is ignored by default (run with `--ignored` and one of the variables);
/// the fingerprint test below is what the suite checks.
#[test]
#[ignore = "needs GRAINBOX_EQUIV_WRITE or GRAINBOX_EQUIV_READ (a dump of another commit)"]
fn fast_narrow_phase_matches_reference_dump() {
    let cs = cases();
    if let Ok(p) = std::env::var("GRAINBOX_EQUIV_WRITE") {
        std::fs::write(p, encode(&cs)).unwrap();
        return;
    }
    let p = std::env::var("GRAINBOX_EQUIV_READ").expect(
        "set GRAINBOX_EQUIV_READ=path of a dump (or GRAINBOX_EQUIV_WRITE=path to write one)",
    );
    let text = std::fs::read_to_string(p).unwrap();
    let reference: Vec<&str> = text.lines().collect();
    assert_eq!(reference.len(), cs.len());
    let (mut worst, mut bad, mut some) = (0.0f64, 0, 0);
    let mut worst_random = 0.0f64;
    for (k, (line, c)) in reference.iter().zip(&cs).enumerate() {
        let new = encode(&[*c]);
        let new = new.trim_end();
        if *line == "-" || new == "-" {
            if *line != new {
                bad += 1;
                eprintln!("case {k}: reference {line}, new {new}");
            }
            continue;
        }
        some += 1;
        let r: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        let q: Vec<f64> = new.split(' ').map(|x| x.parse().unwrap()).collect();
        // Scale: overlap relative to itself, point relative to the body size.
        let scale = [1.0, 1.0, r[2].abs(), 1.0, 1.0, 1.0, 1.0, r[7].abs()];
        let mut e = 0.0f64;
        for i in 0..8 {
            if r[i].is_infinite() && q[i] == r[i] {
                continue;
            }
            let s = if i == 3 || i == 4 { r[5] } else { scale[i] };
            e = e.max((r[i] - q[i]).abs() / s.max(1e-300));
        }
        if k < 7200 {
            worst_random = worst_random.max(e);
        }
        if e > 1e-10 {
            bad += 1;
            eprintln!("case {k}: rel error {e:e}\n  ref {line}\n  new {new}");
        }
        worst = worst.max(e);
    }
    eprintln!(
        "{} cases, {some} contacts, worst relative difference {worst:e} (random pairs {worst_random:e}), {bad} mismatches",
        cs.len()
    );
    assert_eq!(bad, 0);
}

/// Without a reference dump, the cases are checked against a fingerprint of
/// the dump written with the clipping code of 0d6be51: the number of
/// contacts and four sums over them (overlap, force scale, |point.x|,
/// |normal.y|), to 1e-9 relative. A change of any contact beyond round-off
/// (or a contact found or lost) moves them.
#[test]
fn narrow_phase_matches_the_clipping_code_fingerprint() {
    let cs = cases();
    let found: Vec<&ContactPoint> = cs.iter().flatten().collect();
    assert_eq!(
        found.len(),
        23_309,
        "contacts found among {} cases",
        cs.len()
    );
    let sum = |f: &dyn Fn(&ContactPoint) -> f64| -> f64 {
        found.iter().map(|c| f(c)).filter(|x| x.is_finite()).sum()
    };
    let expected = [
        ("overlap", sum(&|c| c.overlap), 1.631_893_281_933_931_4e3),
        (
            "force_scale",
            sum(&|c| c.force_scale),
            1.379_035_157_943_982e4,
        ),
        (
            "|point.x|",
            sum(&|c| c.point.x.abs()),
            1.467_379_471_480_742_2e4,
        ),
        (
            "|normal.y|",
            sum(&|c| c.normal.y.abs()),
            1.474_740_508_621_959_6e4,
        ),
    ];
    for (name, got, want) in expected {
        let rel = (got - want).abs() / want;
        assert!(
            rel < 1e-9,
            "Σ {name} = {got:e}, 0d6be51: {want:e} (rel {rel:e})"
        );
    }
}
