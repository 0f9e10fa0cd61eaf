//! Offline analysis layer: micro-strain, shear band, rotation statistics, fabric, VTK, report.
use grainbox::post::analysis::BandOptions;
use grainbox::post::analysis::microstrain::Reference;
use grainbox::post::analysis::{
    Frame, MicrostrainOptions, StrainConvention, fabric_tensor, load_tracks, microstrain, rm_deg,
    rm_sets, rose, rotation_histogram, shear_band, shear_band_from_frames,
};
use std::collections::HashMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Deterministic pseudo-random numbers (SplitMix64).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.next().max(1e-300), self.next());
        (-2.0 * u.ln()).sqrt() * (2.0 * PI * v).cos()
    }
}

/// A random packing: a jittered square lattice of `n × n` centres in [0, size]².
fn packing(n: usize, size: f64, rng: &mut Rng) -> Vec<[f64; 2]> {
    let h = size / n as f64;
    let mut p = Vec::with_capacity(n * n);
    for i in 0..n {
        for j in 0..n {
            p.push([
                (i as f64 + 0.5 + 0.6 * (rng.next() - 0.5)) * h,
                (j as f64 + 0.5 + 0.6 * (rng.next() - 0.5)) * h,
            ]);
        }
    }
    p
}

fn temp_dir(tag: &str) -> PathBuf {
    use std::sync::atomic::{AtomicUsize, Ordering};
    static K: AtomicUsize = AtomicUsize::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let d = std::env::temp_dir().join(format!(
        "grainbox-analysis-{tag}-{}-{nanos}-{}",
        std::process::id(),
        K.fetch_add(1, Ordering::SeqCst)
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cleanup(d: &Path) {
    if std::env::var_os("GRAINBOX_KEEP_TEST_OUTPUT").is_none() {
        let _ = std::fs::remove_dir_all(d);
    } else {
        eprintln!("kept {}", d.display());
    }
}

fn frame_from(frame: i64, eps: f64, pos: &[[f64; 2]], rot: &[f64], radius: f64) -> Frame {
    let n = pos.len();
    Frame {
        frame,
        deviatoric_strain: eps,
        id: (0..n as u64).collect(),
        size_class: (0..n).map(|i| (i % 5 == 0) as u8).collect(),
        x: pos.iter().map(|p| p[0]).collect(),
        y: pos.iter().map(|p| p[1]).collect(),
        radius: (0..n)
            .map(|i| if i % 5 == 0 { 1.5 * radius } else { radius })
            .collect(),
        rotation: rot.to_vec(),
        sides: None,
        angle: None,
    }
}

#[test]
fn homogeneous_strain_is_recovered_exactly() {
    let mut rng = Rng(7);
    let x = packing(40, 0.35, &mut rng);
    // Prescribed strain, compression positive, plus a rigid rotation that must not show up.
    let (e11, e22, e12, w) = (0.01, -0.02, 0.005, 0.003);
    let y: Vec<[f64; 2]> = x
        .iter()
        .map(|p| {
            let ux = -(e11 * p[0] + e12 * p[1]) - w * p[1];
            let uy = -(e12 * p[0] + e22 * p[1]) + w * p[0];
            [p[0] + ux + 0.01, p[1] + uy - 0.02]
        })
        .collect();
    let opts = MicrostrainOptions {
        convention: StrainConvention::PrincipalDifference,
        reference: Reference::Earlier,
        ..Default::default()
    };
    let m = microstrain(&x, &y, &opts).unwrap();
    let with = m.strain.iter().filter(|s| s.is_some()).count();
    assert!(
        with as f64 > 0.95 * x.len() as f64,
        "only {with} of {} have a strain",
        x.len()
    );
    let mut worst = 0.0f64;
    for s in m.strain.iter().flatten() {
        worst = worst
            .max((s[0] - e11).abs())
            .max((s[1] - e22).abs())
            .max((s[2] - e12).abs());
    }
    assert!(worst < 1e-9, "worst strain error {worst:e}");
    let expect = 2.0 * (((e11 - e22) / 2.0f64).powi(2) + e12 * e12).sqrt();
    let d = m
        .deviatoric
        .iter()
        .flatten()
        .fold(0.0f64, |a, &d| a.max((d - expect).abs()));
    assert!(d < 1e-9, "deviatoric error {d:e}");
    // The other conventions are fixed multiples of the default.
    let s = [e11, e22, e12];
    assert!((StrainConvention::MaxShear.apply(s) - expect / 2.0).abs() < 1e-15);
    assert!((StrainConvention::DeviatoricNorm.apply(s) - expect / 2f64.sqrt()).abs() < 1e-15);
    assert!(
        m.triangles_kept < m.triangles,
        "hull triangles must be dropped"
    );
}

/// A triangular lattice of `n × n` points with spacing `h`.
fn lattice(n: usize, h: f64) -> Vec<[f64; 2]> {
    let mut p = Vec::with_capacity(n * n);
    for j in 0..n {
        for i in 0..n {
            let shift = if j % 2 == 1 { 0.5 } else { 0.0 };
            p.push([(i as f64 + shift) * h, j as f64 * h * 0.75f64.sqrt()]);
        }
    }
    p
}

#[test]
fn band_defaults_are_the_studys_yade_convention() {
    let d = BandOptions::default();
    assert_eq!(
        d.micro.convention,
        StrainConvention::PlaneStrainDeviatorNorm
    );
    assert_eq!(d.micro.reference, Reference::Later);
    assert_eq!(
        (d.from_strain, d.to_strain, d.threshold),
        (0.16, 0.20, 0.05)
    );
}

#[test]
fn yade_deviator_norm_of_a_homogeneous_pure_shear() {
    // Biaxial-like pure shear of a lattice: x stretched by (1 + a), y shortened by (1 − b).
    let (a, b) = (0.02, 0.03);
    let x = lattice(20, 1.0);
    let y: Vec<[f64; 2]> = x
        .iter()
        .map(|p| [p[0] * (1.0 + a), p[1] * (1.0 - b)])
        .collect();
    // On the later configuration the gradient is H·F⁻¹ with H = diag(a, −b), F = I + H;
    // compression positive: ε11 = −a/(1+a), ε22 = b/(1−b), ε12 = 0, ε33 = 0 (plane strain).
    let (e11, e22) = (-a / (1.0 + a), b / (1.0 - b));
    let mean = (e11 + e22) / 3.0;
    let yade = ((e11 - mean).powi(2) + (e22 - mean).powi(2) + mean * mean).sqrt();
    let m = microstrain(&x, &y, &MicrostrainOptions::default()).unwrap();
    assert!(m.deviatoric.iter().flatten().count() > 300);
    for (s, d) in m.strain.iter().zip(&m.deviatoric) {
        if let (Some(s), Some(d)) = (s, d) {
            assert!((s[0] - e11).abs() < 1e-12 && (s[1] - e22).abs() < 1e-12 && s[2].abs() < 1e-12);
            assert!((d - yade).abs() < 1e-12, "{d} vs {yade}");
        }
    }
    // On the earlier configuration: ε11 = −a, ε22 = b; the 2D form √((2/3)(ε11²+ε22²−ε11ε22)).
    let opts = MicrostrainOptions {
        reference: Reference::Earlier,
        ..Default::default()
    };
    let m = microstrain(&x, &y, &opts).unwrap();
    let lagrange = ((2.0 / 3.0) * (a * a + b * b + a * b)).sqrt();
    for d in m.deviatoric.iter().flatten() {
        assert!((d - lagrange).abs() < 1e-12, "{d} vs {lagrange}");
    }
    // Isochoric simple shear γ: YADE's value is γ/√2, the principal difference γ.
    let g = 0.04;
    let y: Vec<[f64; 2]> = x.iter().map(|p| [p[0] + g * p[1], p[1]]).collect();
    let m = microstrain(&x, &y, &opts).unwrap();
    for d in m.deviatoric.iter().flatten() {
        assert!((d - g / 2f64.sqrt()).abs() < 1e-12, "{d}");
    }
}

#[test]
fn microstrain_rejects_bad_input() {
    let a = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    assert!(microstrain(&a, &a[..2], &MicrostrainOptions::default()).is_err());
    let b = [[0.0, 0.0], [f64::NAN, 0.0], [0.0, 1.0]];
    assert!(microstrain(&a, &b, &MicrostrainOptions::default()).is_err());
}

/// Displacement of a diagonal band: tangential slip growing linearly across the band.
fn band_field(p: [f64; 2], centre: f64, half: f64, gamma: f64) -> [f64; 2] {
    let s = ((p[1] - centre) - (p[0] - centre)) / 2f64.sqrt();
    let t = [1.0 / 2f64.sqrt(), 1.0 / 2f64.sqrt()];
    let slip = gamma * s.clamp(-half, half);
    [slip * t[0], slip * t[1]]
}

fn in_true_band(p: [f64; 2], centre: f64, half: f64) -> bool {
    (((p[1] - centre) - (p[0] - centre)) / 2f64.sqrt()).abs() < half
}

#[test]
fn diagonal_shear_band_is_detected() {
    let mut rng = Rng(11);
    let x = packing(60, 1.0, &mut rng);
    // Local ε1−ε2 = γ inside, 0 outside; the default (YADE) value is γ/√2; threshold 0.05.
    let (half, gamma) = (0.15, 0.1);
    let y: Vec<[f64; 2]> = x
        .iter()
        .map(|&p| {
            let u = band_field(p, 0.5, half, gamma);
            [p[0] + u[0], p[1] + u[1]]
        })
        .collect();
    // Through the CSV loader: two frames at εs = 16 % and 20 %.
    let dir = temp_dir("band");
    let mut csv = String::from("frame,deviatoric_strain,id,size_class,x,y,radius,rotation\n");
    for (f, eps, pos) in [(16, 0.16, &x), (20, 0.20, &y)] {
        for (i, p) in pos.iter().enumerate() {
            let _ = writeln!(csv, "{f},{eps},{i},0,{},{},0.005,0", p[0], p[1]);
        }
    }
    std::fs::write(dir.join("tracks.csv"), csv).unwrap();
    let frames = load_tracks(&dir.join("tracks.csv")).unwrap();
    assert_eq!(frames.len(), 2);
    let band = shear_band_from_frames(&frames, &BandOptions::default()).unwrap();
    let (mut tp, mut fp, mut fneg) = (0usize, 0usize, 0usize);
    for (k, &id) in band.id.iter().enumerate() {
        let truth = in_true_band(x[id as usize], 0.5, half);
        match (band.in_band[k], truth) {
            (true, true) => tp += 1,
            (true, false) => fp += 1,
            (false, true) => fneg += 1,
            _ => {}
        }
    }
    let precision = tp as f64 / (tp + fp) as f64;
    let recall = tp as f64 / (tp + fneg) as f64;
    assert!(
        precision >= 0.95,
        "precision {precision:.3} (tp {tp}, fp {fp})"
    );
    assert!(recall >= 0.95, "recall {recall:.3} (tp {tp}, fn {fneg})");
    let truth_fraction =
        x.iter().filter(|&&p| in_true_band(p, 0.5, half)).count() as f64 / x.len() as f64;
    assert!(
        (band.fraction - truth_fraction).abs() < 0.03,
        "band fraction {} vs {truth_fraction}",
        band.fraction
    );
    eprintln!(
        "band: precision {precision:.4}, recall {recall:.4}, fraction {:.4} (truth {truth_fraction:.4})",
        band.fraction
    );
    // The max-shear convention is half the principal difference: the same band needs half
    // the threshold.
    let with = |convention| MicrostrainOptions {
        convention,
        ..Default::default()
    };
    let pd = shear_band(
        &frames[0],
        &frames[1],
        0.05,
        &with(StrainConvention::PrincipalDifference),
    );
    let half_band = shear_band(
        &frames[0],
        &frames[1],
        0.025,
        &with(StrainConvention::MaxShear),
    );
    assert_eq!(half_band.unwrap().in_band, pd.unwrap().in_band);
    cleanup(&dir);
}

#[test]
fn tracks_errors_name_file_line_and_column() {
    let dir = temp_dir("bad");
    let p = dir.join("tracks.csv");
    std::fs::write(&p, "frame,deviatoric_strain,id,size_class,x,y,radius,rotation\n0,0,1,0,0.1,0.2,0.01,0\n0,0,2,0,abc,0.2,0.01,0\n").unwrap();
    let e = load_tracks(&p).unwrap_err().to_string();
    assert!(e.contains("tracks.csv:3:5"), "{e}");
    std::fs::write(&p, "frame,id,x\n0,1,0.1\n").unwrap();
    let e = load_tracks(&p).unwrap_err().to_string();
    assert!(e.contains("deviatoric_strain"), "{e}");
    assert!(load_tracks(&dir.join("missing.csv")).is_err());
    cleanup(&dir);
}

/// Inverse-CDF sample of E(θ) = (1/π)(1 + a cos 2(θ − θa)) on [0, π).
fn oriented_normals(n: usize, a: f64, ta: f64) -> Vec<[f64; 2]> {
    let cdf = |t: f64| (t + 0.5 * a * ((2.0 * (t - ta)).sin() + (2.0 * ta).sin())) / PI;
    (0..n)
        .map(|k| {
            let u = (k as f64 + 0.5) / n as f64;
            let (mut lo, mut hi) = (0.0, PI);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if cdf(mid) < u { lo = mid } else { hi = mid }
            }
            let t = 0.5 * (lo + hi);
            // Axial data: flip every other normal.
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            [s * t.cos(), s * t.sin()]
        })
        .collect()
}

#[test]
fn fabric_isotropic_and_oriented() {
    let mut rng = Rng(3);
    let iso: Vec<[f64; 2]> = (0..20000)
        .map(|_| {
            let t = 2.0 * PI * rng.next();
            [t.cos(), t.sin()]
        })
        .collect();
    let f = fabric_tensor(&iso).unwrap();
    assert!(f.anisotropy < 0.05, "isotropic anisotropy {}", f.anisotropy);
    assert!((f.phi[0] + f.phi[1] - 1.0).abs() < 1e-12);

    let ori = oriented_normals(20000, 0.6, 30f64.to_radians());
    let f = fabric_tensor(&ori).unwrap();
    assert!(
        (f.anisotropy - 0.6).abs() < 0.005,
        "anisotropy {}",
        f.anisotropy
    );
    assert!(
        (f.direction.to_degrees() - 30.0).abs() < 0.2,
        "direction {}",
        f.direction.to_degrees()
    );

    let parallel = vec![[0.0, 1.0], [0.0, -1.0], [0.0, 2.0]];
    let f = fabric_tensor(&parallel).unwrap();
    assert!((f.anisotropy - 2.0).abs() < 1e-12);
    assert!((f.direction.to_degrees() - 90.0).abs() < 1e-9);
    assert!(fabric_tensor(&[]).is_none());

    let r = rose(&oriented_normals(20000, 0.6, 35f64.to_radians()), None, 18);
    assert_eq!(r.counts.iter().sum::<usize>(), 20000);
    let peak = r.counts.iter().enumerate().max_by_key(|c| c.1).unwrap().0;
    assert_eq!(peak, 3, "peak bin [30°, 40°) holds the 35° direction");
    let r2 = rose(&[[1.0, 0.1], [-1.0, -0.1]], None, 18);
    assert_eq!(r2.counts[0], 2, "n and −n fall into the same bin");
}

#[test]
fn rm_of_known_rotations() {
    let pos = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [2.0, 2.0]];
    let rot = [0.1, -0.2, 0.3, -0.4, 0.0];
    let mut f = frame_from(0, 0.2, &pos, &rot, 0.01);
    f.size_class = vec![0, 0, 1, 1, 0];
    let band: HashMap<u64, bool> = [(0, false), (1, true), (2, true), (3, false), (4, false)]
        .into_iter()
        .collect();
    let s = rm_sets(&f, Some(&band));
    let deg = 180.0 / PI;
    assert!((s.all.unwrap() - 0.2 * deg).abs() < 1e-12);
    assert!((s.inside.unwrap() - 0.25 * deg).abs() < 1e-12);
    assert!((s.outside.unwrap() - (0.5 / 3.0) * deg).abs() < 1e-12);
    assert!((s.small.unwrap() - 0.1 * deg).abs() < 1e-12);
    assert!((s.big.unwrap() - 0.35 * deg).abs() < 1e-12);
    assert!(rm_deg(&[]).is_none());
    let s = rm_sets(&f, None);
    assert!(s.inside.is_none() && s.outside.is_none());
    let h = rotation_histogram(&rot, -90.0, 90.0, 5.0);
    assert_eq!(h.counts.len(), 36);
    assert_eq!(h.counts.iter().sum::<usize>(), 5);
    let integral: f64 = h.density.iter().map(|d| d * 5.0).sum();
    assert!((integral - 1.0).abs() < 1e-12);
    assert_eq!(
        (h.counts[18], h.counts[19]),
        (1, 1),
        "0 in [0°, 5°), 0.1 rad = 5.7° in [5°, 10°)"
    );
}

fn balanced_xml(s: &str) -> bool {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = s;
    while let Some(i) = rest.find('<') {
        let Some(j) = rest[i..].find('>') else {
            return false;
        };
        let tag = &rest[i + 1..i + j];
        rest = &rest[i + j + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        let name: String = tag
            .trim_start_matches('/')
            .chars()
            .take_while(|c| c.is_alphanumeric())
            .collect();
        if tag.starts_with('/') {
            if stack.pop().as_deref() != Some(name.as_str()) {
                return false;
            }
        } else if !tag.ends_with('/') {
            stack.push(name);
        }
    }
    stack.is_empty()
}

fn attr(s: &str, name: &str) -> Option<usize> {
    let k = s.find(&format!("{name}=\""))? + name.len() + 2;
    s[k..].split('"').next()?.parse().ok()
}

#[test]
fn vtp_is_well_formed() {
    let mut rng = Rng(5);
    let pos = packing(12, 0.35, &mut rng);
    let rot: Vec<f64> = (0..pos.len()).map(|_| rng.normal() * 0.1).collect();
    let mut f = frame_from(3, 0.03, &pos, &rot, 0.005);
    f.sides = Some(vec![6; pos.len()]);
    f.angle = Some(rot.clone());
    let dir = temp_dir("vtk");
    let p = dir.join("snap.vtp");
    let band: HashMap<u64, bool> = f.id.iter().map(|&i| (i, i % 3 == 0)).collect();
    grainbox::post::vtk::write_frame_vtp(&p, &f, Some(&band)).unwrap();
    let s = std::fs::read_to_string(&p).unwrap();
    assert!(s.starts_with("<?xml"));
    assert!(balanced_xml(&s), "unbalanced XML");
    assert_eq!(attr(&s, "NumberOfPoints"), Some(pos.len()));
    for name in ["radius", "rotation", "band", "size_class", "sides", "angle"] {
        assert!(s.contains(&format!("Name=\"{name}\"")), "missing {name}");
    }
    // With velocity and contacts.
    let vel = vec![[0.1, -0.2]; pos.len()];
    let parts = grainbox::post::vtk::VtkParticles {
        id: None,
        x: &f.x,
        y: &f.y,
        radius: &f.radius,
        rotation: &f.rotation,
        size_class: &f.size_class,
        sides: None,
        angle: None,
        velocity: Some(&vel),
        band: None,
    };
    let c = [grainbox::post::vtk::VtkContact {
        i: 0,
        j: 1,
        force: 2.5,
    }];
    let s = grainbox::post::vtk::vtp_string(&parts, &c).unwrap();
    assert!(balanced_xml(&s));
    assert_eq!(attr(&s, "NumberOfLines"), Some(1));
    assert!(s.contains("Name=\"velocity\" NumberOfComponents=\"3\""));
    let bad = [grainbox::post::vtk::VtkContact {
        i: 0,
        j: 100_000,
        force: 1.0,
    }];
    assert!(grainbox::post::vtk::vtp_string(&parts, &bad).is_err());
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains("tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left behind");
    cleanup(&dir);
}

/// A synthetic run directory: history, tracks (hexagons) with one diagonal band, contacts.
fn synthetic_run(dir: &Path, sides: u32) {
    let mut rng = Rng(42);
    let size = 0.35;
    let n = 36;
    let x0 = packing(n, size, &mut rng);
    let r = 0.3 * size / n as f64;
    let np = x0.len();
    let big: Vec<bool> = (0..np).map(|i| i % 5 == 0).collect();
    let noise: Vec<f64> = (0..np).map(|_| rng.normal()).collect();
    let mut tracks =
        String::from("frame,deviatoric_strain,id,size_class,x,y,radius,rotation,sides,angle\n");
    for k in 0..=20 {
        let eps = k as f64 / 100.0;
        for i in 0..np {
            let p = x0[i];
            // Slip in the sense that shortens the sample axially, like the loading.
            let u = band_field(p, 0.5 * size, 0.12 * size, -0.025 * k as f64);
            // Homogeneous pure shear: axial (y) compression εs/2, lateral (x) extension εs/2.
            let (hx, hy) = (
                0.5 * eps * (p[0] - 0.5 * size),
                -0.5 * eps * (p[1] - 0.5 * size),
            );
            let inside = in_true_band(p, 0.5 * size, 0.12 * size);
            let amp = if inside { 0.5 } else { 0.2 } * if big[i] { 0.6 } else { 1.0 };
            let rot = amp * noise[i] * k as f64 / 20.0;
            let rad = if big[i] { 1.4 * r } else { r };
            let _ = writeln!(
                tracks,
                "{k},{eps},{i},{},{},{},{rad},{rot},{sides},{rot}",
                big[i] as u8,
                p[0] + u[0] + hx,
                p[1] + u[1] + hy
            );
        }
    }
    std::fs::write(dir.join("tracks.csv"), tracks).unwrap();
    let mut h = String::from(
        "step,time,phase,axial_strain,lateral_strain,deviatoric_strain,volumetric_strain,sigma1,sigma3,stress_ratio,rm_deg,coordination\n",
    );
    for k in 0..=200 {
        let es = k as f64 / 1000.0;
        let ratio =
            1.0 + 1.0 * (1.0 - (-es / 0.02).exp()) + 0.3 * (-(es - 0.04).powi(2) / 0.0004).exp();
        let ev = 0.004 * (1.0 - (-es / 0.01).exp()) - 0.5 * es.powi(2) * 10.0;
        let _ = writeln!(
            h,
            "{k},{},shear,{},{},{es},{ev},{},{},{ratio},0,4",
            k as f64 * 0.1,
            0.5 * (es + ev),
            0.5 * (ev - es),
            ratio * 39200.0,
            39200.0
        );
    }
    std::fs::write(dir.join("history.csv"), h).unwrap();
    let mut c = String::from("frame,deviatoric_strain,nx,ny,fn\n");
    for (f, eps, a) in [(0, 0.0, 0.05), (20, 0.2, 0.5)] {
        for nrm in oriented_normals(3000, a, PI / 2.0) {
            let _ = writeln!(
                c,
                "{f},{eps},{},{},{}",
                nrm[0],
                nrm[1],
                10.0 + 5.0 * rng.next()
            );
        }
    }
    std::fs::write(dir.join("contacts.csv"), c).unwrap();
    std::fs::write(dir.join("summary.json"), r#"{"critical_stress_ratio": 1.8, "peak_stress_ratio": 2.3, "particles": 1296, "scene": "synthetic <test>"}"#).unwrap();
}

#[test]
fn report_references_every_plot() {
    let dir = temp_dir("report");
    synthetic_run(&dir, 6);
    // A measured dataset with only some curve columns, overlaid.
    let measured = temp_dir("measured");
    std::fs::write(measured.join("dataset.ron"), "(name: \"synthetic\")").unwrap();
    let mut m = String::from("deviatoric_strain,stress_ratio\n");
    for k in 0..=40 {
        let es = k as f64 / 200.0;
        let _ = writeln!(m, "{es},{}", 1.0 + 0.9 * (1.0 - (-es / 0.02).exp()));
    }
    std::fs::write(measured.join("history.csv"), m).unwrap();
    let opts = grainbox::post::report::ReportOptions {
        compare: vec![measured.clone()],
        ..Default::default()
    };
    let html_path = grainbox::post::report::write_report_with(&dir, &opts).unwrap();
    let html = std::fs::read_to_string(&html_path).unwrap();
    let mut srcs = Vec::new();
    let mut rest = html.as_str();
    while let Some(i) = rest.find("<img src=\"") {
        rest = &rest[i + 10..];
        let end = rest.find('"').unwrap();
        srcs.push(rest[..end].to_string());
    }
    assert!(srcs.len() >= 9, "only {} plots: {srcs:?}", srcs.len());
    for s in &srcs {
        let p = dir.join(s);
        assert!(p.is_file(), "{s} referenced but missing");
        assert!(std::fs::metadata(&p).unwrap().len() > 1000, "{s} is tiny");
        assert!(p.with_extension("svg").is_file(), "{s}: no SVG twin");
    }
    let aj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("analysis.json")).unwrap()).unwrap();
    let listed: Vec<String> = aj["plots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        listed, srcs,
        "analysis.json lists the plots the report shows"
    );
    let frac = aj["summary"]["band_fraction"].as_f64().unwrap();
    assert!(frac > 0.1 && frac < 0.35, "band fraction {frac}");
    assert!(
        html.contains("synthetic &lt;test&gt;"),
        "summary.json values are escaped"
    );
    assert!(dir.join("snapshots/analysis_band.vtp").is_file());

    let s = grainbox::post::report::analyse_run(&dir).unwrap();
    assert!((s.band_fraction.unwrap() - frac).abs() < 1e-12);
    let (ins, out) = (
        s.rm_inside_band_deg.unwrap(),
        s.rm_outside_band_deg.unwrap(),
    );
    assert!(ins > 1.8 * out, "inside {ins} outside {out}");
    let ratio = s.rotation_ratio_small_big.unwrap();
    assert!(ratio > 1.3 && ratio < 2.2, "small/big {ratio}");
    cleanup(&dir);
    cleanup(&measured);
}

#[test]
fn report_with_partial_data() {
    // Only a history with two curve columns: one plot, no failure.
    let dir = temp_dir("partial");
    std::fs::write(
        dir.join("history.csv"),
        "deviatoric_strain,volumetric_strain\n0,0\n0.01,0.001\n0.02,0.0005\n",
    )
    .unwrap();
    let html =
        std::fs::read_to_string(grainbox::post::report::write_report(&dir).unwrap()).unwrap();
    assert_eq!(html.matches("<img src=").count(), 1);
    assert!(dir.join("plots/volumetric_strain.png").is_file());
    assert!(
        grainbox::post::report::analyse_run(&dir).is_err(),
        "no tracks.csv: an error, not a panic"
    );
    assert!(grainbox::post::report::write_report(&dir.join("nope")).is_err());
    cleanup(&dir);
}

/// Band fraction and r_m inside/outside under every convention and reference, for the run
/// directories in `GRAINBOX_BAND_RUNS` (`:`-separated; read only). Prints a Markdown table.
/// Run with `cargo test --release --test analysis -- --ignored --nocapture band_conventions`.
#[test]
#[ignore]
fn band_conventions_of_run_dirs() {
    let Some(dirs) = std::env::var_os("GRAINBOX_BAND_RUNS") else {
        eprintln!("GRAINBOX_BAND_RUNS not set");
        return;
    };
    let conventions = [
        StrainConvention::PlaneStrainDeviatorNorm,
        StrainConvention::PrincipalDifference,
        StrainConvention::MaxShear,
        StrainConvention::DeviatoricNorm,
    ];
    println!(
        "| run | convention | reference | band fraction | r_m inside | r_m outside | r_m all |"
    );
    println!("|---|---|---|---|---|---|---|");
    for dir in std::env::split_paths(&dirs) {
        let frames = load_tracks(&dir.join("tracks.csv")).unwrap();
        let name = dir.file_name().unwrap().to_string_lossy().to_string();
        for convention in conventions {
            for reference in [Reference::Later, Reference::Earlier] {
                let mut opts = BandOptions::default();
                opts.micro.convention = convention;
                opts.micro.reference = reference;
                let band = shear_band_from_frames(&frames, &opts).unwrap();
                let f = frames.iter().find(|f| f.frame == band.frames[1]).unwrap();
                let s = rm_sets(f, Some(&band.membership()));
                let show = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.1}"));
                println!(
                    "| {name} | {convention:?} | {reference:?} | {:.3} | {} | {} | {} |",
                    band.fraction,
                    show(s.inside),
                    show(s.outside),
                    show(s.all)
                );
            }
        }
    }
}
