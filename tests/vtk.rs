//! VTK snapshot series: outline files, the `.pvd` collections of a run (one dataset per tracks
//! frame, εs as time) and their rebuilding on resume, read back with a small XML parser.
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use grainbox::post::vtk::{BodySnapshot, ForceLine, bodies_vtp_string, force_lines_vtp_string};

// ------------------------------------------------------------ a small XML reader

/// An XML element: name, attributes, text and children.
#[derive(Debug, Default)]
struct Element {
    name: String,
    attrs: HashMap<String, String>,
    text: String,
    children: Vec<Element>,
}

impl Element {
    fn attr(&self, k: &str) -> &str {
        self.attrs
            .get(k)
            .map(String::as_str)
            .unwrap_or_else(|| panic!("<{}> has no {k}", self.name))
    }
    fn num(&self, k: &str) -> usize {
        self.attr(k).parse().expect("a count")
    }
    fn child(&self, name: &str) -> &Element {
        self.children
            .iter()
            .find(|c| c.name == name)
            .unwrap_or_else(|| panic!("<{}> has no <{name}>", self.name))
    }
    /// The DataArray named `name` in this block, as numbers.
    fn array(&self, name: &str) -> Option<Vec<f64>> {
        let a = self
            .children
            .iter()
            .find(|c| c.attrs.get("Name").map(String::as_str) == Some(name))?;
        Some(
            a.text
                .split_whitespace()
                .map(|v| v.parse().expect("a number"))
                .collect(),
        )
    }
}

fn parse_attrs(tag: &str) -> (String, HashMap<String, String>) {
    let name: String = tag
        .chars()
        .take_while(|c| !c.is_whitespace() && *c != '/')
        .collect();
    let mut attrs = HashMap::new();
    let mut rest = &tag[name.len()..];
    while let Some(eq) = rest.find("=\"") {
        let key = rest[..eq].trim().to_string();
        let end = rest[eq + 2..].find('"').expect("a closed attribute") + eq + 2;
        attrs.insert(key, rest[eq + 2..end].to_string());
        rest = &rest[end + 1..];
    }
    assert!(
        rest.trim().trim_end_matches('/').trim().is_empty(),
        "junk in <{tag}>"
    );
    (name, attrs)
}

/// Parse a whole document (declaration skipped) into its root element; panics on bad XML.
fn parse_xml(s: &str) -> Element {
    let mut stack: Vec<Element> = vec![Element::default()];
    let mut rest = s;
    while let Some(i) = rest.find('<') {
        stack.last_mut().unwrap().text.push_str(&rest[..i]);
        let j = rest[i..].find('>').expect("a closed tag") + i;
        let tag = &rest[i + 1..j];
        rest = &rest[j + 1..];
        if tag.starts_with('?') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let done = stack.pop().unwrap();
            assert_eq!(done.name, name.trim(), "mismatched closing tag");
            stack.last_mut().expect("one root").children.push(done);
        } else {
            let (name, attrs) = parse_attrs(tag);
            let e = Element {
                name,
                attrs,
                ..Default::default()
            };
            if tag.ends_with('/') {
                stack.last_mut().unwrap().children.push(e);
            } else {
                stack.push(e);
            }
        }
    }
    assert_eq!(stack.len(), 1, "unclosed elements");
    let mut top = stack.pop().unwrap();
    assert_eq!(top.children.len(), 1, "one root element");
    top.children.pop().unwrap()
}

fn read_xml(path: &Path) -> Element {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    parse_xml(&text)
}

fn piece(doc: &Element) -> &Element {
    assert_eq!(doc.attr("type"), "PolyData");
    doc.child("PolyData").child("Piece")
}

// ------------------------------------------------------------ outline files

fn hexagon(cx: f64, cy: f64, r: f64) -> Vec<[f64; 2]> {
    (0..6)
        .map(|k| {
            let a = std::f64::consts::FRAC_PI_3 * k as f64;
            [cx + r * a.cos(), cy + r * a.sin()]
        })
        .collect()
}

/// Two disks and two hexagons, the hexagons listed first.
fn mixed() -> BodySnapshot {
    let mut vertices = hexagon(0.0, 0.0, 0.01);
    vertices.extend(hexagon(0.03, 0.0, 0.006));
    BodySnapshot {
        id: vec![10, 11, 12, 13],
        x: vec![0.0, 0.03, 0.0, 0.02],
        y: vec![0.0, 0.0, 0.02, 0.02],
        radius: vec![0.01, 0.006, 0.005, 0.003],
        rotation: vec![0.1, -0.2, 0.3, std::f64::consts::PI],
        angle: vec![0.0; 4],
        velocity: vec![[0.1, 0.0]; 4],
        spin: vec![1.0; 4],
        size_class: vec![1, 0, 1, 0],
        sides: vec![6, 6, 0, 0],
        vertices,
        band: Some(vec![true, false, false, true]),
    }
}

#[test]
fn polygons_are_cells_through_their_vertices_and_disks_are_points() {
    let b = mixed();
    let doc = parse_xml(&bodies_vtp_string(&b).unwrap());
    let p = piece(&doc);
    assert_eq!(p.num("NumberOfPoints"), 2 + 12);
    assert_eq!((p.num("NumberOfVerts"), p.num("NumberOfPolys")), (2, 2));
    let cells = p.child("CellData");
    // Disks first (vertex cells), then polygons.
    assert_eq!(cells.array("id").unwrap(), vec![12.0, 13.0, 10.0, 11.0]);
    assert_eq!(cells.array("sides").unwrap(), vec![0.0, 0.0, 6.0, 6.0]);
    assert_eq!(cells.array("band").unwrap(), vec![0.0, 1.0, 1.0, 0.0]);
    assert_eq!(cells.array("rotation_deg").unwrap()[1], 180.0);
    assert_eq!(cells.array("velocity").unwrap().len(), 3 * 4);
    for name in ["size_class", "radius", "angle_deg", "spin"] {
        assert_eq!(cells.array(name).map(|a| a.len()), Some(4), "{name}");
    }
    // Point data: the particle's values at each point, radius 0 at polygon vertices.
    let points = p.child("PointData");
    let r = points.array("radius").unwrap();
    assert_eq!(r.len(), 14);
    assert_eq!(&r[..2], &[0.005, 0.003]);
    assert!(r[2..].iter().all(|&v| v == 0.0));
    assert_eq!(points.array("id").unwrap()[2..8], [10.0; 6]);
    let xyz = p.child("Points").array("Points").unwrap();
    assert_eq!(xyz.len(), 3 * 14);
    assert_eq!(&xyz[..3], &[0.0, 0.02, 0.0]);
    assert_eq!(&xyz[6..9], &[0.01, 0.0, 0.0], "the first hexagon vertex");
    let polys = p.child("Polys");
    assert_eq!(polys.array("offsets").unwrap(), vec![8.0, 14.0]);
    assert_eq!(polys.array("connectivity").unwrap().first(), Some(&2.0));
    assert_eq!(
        p.child("Verts").array("connectivity").unwrap(),
        vec![0.0, 1.0]
    );
}

#[test]
fn polygons_only_have_no_point_data_and_bad_outlines_are_errors() {
    let mut b = mixed();
    b.sides = vec![6, 6, 3, 3];
    b.vertices
        .extend([[0.0, 0.02], [0.001, 0.02], [0.0, 0.021]]);
    b.vertices
        .extend([[0.02, 0.02], [0.021, 0.02], [0.02, 0.021]]);
    let doc = parse_xml(&bodies_vtp_string(&b).unwrap());
    let p = piece(&doc);
    assert_eq!((p.num("NumberOfPoints"), p.num("NumberOfPolys")), (18, 4));
    assert!(p.child("PointData").children.is_empty());
    b.vertices.pop();
    let e = bodies_vtp_string(&b).unwrap_err().to_string();
    assert!(e.contains("17 polygon vertices"), "{e}");
    let mut b = mixed();
    b.sides[3] = 2;
    b.vertices.extend([[0.0, 0.0], [1.0, 0.0]]);
    let e = bodies_vtp_string(&b).unwrap_err().to_string();
    assert!(e.contains("particle 13"), "{e}");
    let mut b = mixed();
    b.spin.pop();
    assert!(bodies_vtp_string(&b).is_err());
}

#[test]
fn force_lines_join_centres_with_their_forces() {
    let lines = [ForceLine {
        i: 0,
        j: 2,
        normal: 3.5,
        tangential: -0.5,
    }];
    let doc = parse_xml(&force_lines_vtp_string(&[7, 8, 9], &[0.0; 3], &[1.0; 3], &lines).unwrap());
    let p = piece(&doc);
    assert_eq!((p.num("NumberOfPoints"), p.num("NumberOfLines")), (3, 1));
    let cells = p.child("CellData");
    assert_eq!(cells.array("normal_force").unwrap(), vec![3.5]);
    assert_eq!(cells.array("tangential_force").unwrap(), vec![-0.5]);
    assert_eq!(
        p.child("Lines").array("connectivity").unwrap(),
        vec![0.0, 2.0]
    );
    let bad = [ForceLine { j: 3, ..lines[0] }];
    assert!(force_lines_vtp_string(&[7, 8, 9], &[0.0; 3], &[1.0; 3], &bad).is_err());
}

// ------------------------------------------------------------ a run's series

const SETS: &[&str] = &[
    "protocol.target_deviatoric_strain=0.03",
    "output.report=false",
    "output.checkpoint_every=1000",
];

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("grainbox-vtk-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn grainbox(args: &[String]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_grainbox"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("cannot start grainbox");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn run_args(out: &Path) -> Vec<String> {
    let mut a: Vec<String> = ["run", "scenes/quick_disks_hertz.ron", "--quiet", "--out"]
        .map(String::from)
        .into();
    a.push(out.display().to_string());
    for s in SETS {
        a.extend(["--set".to_string(), s.to_string()]);
    }
    a
}

/// The uninterrupted run (once per test binary).
fn reference() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = temp_dir("reference");
        grainbox(&run_args(&dir));
        dir
    })
}

/// Rows of a CSV file per value of its first column (`frame`), with the second (εs).
fn csv_frames(path: &Path) -> BTreeMap<u32, (f64, usize)> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut out = BTreeMap::new();
    for line in text.lines().skip(1) {
        let mut f = line.split(',');
        let k: u32 = f.next().unwrap().parse().unwrap();
        let es: f64 = f.next().unwrap().parse().unwrap();
        out.entry(k).or_insert((es, 0)).1 += 1;
    }
    out
}

/// The (time, file) entries of a collection.
fn collection(path: &Path) -> Vec<(f64, String)> {
    let doc = read_xml(path);
    assert_eq!(doc.attr("type"), "Collection");
    doc.child("Collection")
        .children
        .iter()
        .map(|d| {
            (
                d.attr("timestep").parse().unwrap(),
                d.attr("file").to_string(),
            )
        })
        .collect()
}

#[test]
fn the_collection_lists_every_tracks_frame_with_its_strain() {
    let dir = reference();
    let snaps = dir.join("snapshots");
    let frames = csv_frames(&dir.join("tracks.csv"));
    let contacts = csv_frames(&dir.join("contacts.csv"));
    assert!(frames.len() >= 4, "{} frames", frames.len());
    let list = collection(&snaps.join("particles.pvd"));
    assert_eq!(list.len(), frames.len(), "one dataset per tracks frame");
    assert!(list.windows(2).all(|w| w[1].0 > w[0].0), "times increase");
    for ((t, file), (k, (es, n))) in list.iter().zip(&frames) {
        assert_eq!(file, &format!("frame_{k:04}.vtp"));
        assert_eq!(t, es, "the time value is the frame's εs");
        let doc = read_xml(&snaps.join(file));
        let p = piece(&doc);
        // Disks: one point and one vertex cell per particle.
        assert_eq!(p.num("NumberOfPoints"), *n, "{file}");
        assert_eq!(p.num("NumberOfVerts"), *n, "{file}");
        assert_eq!(p.child("CellData").array("id").unwrap().len(), *n);
    }
    let lines = collection(&snaps.join("contacts.pvd"));
    assert_eq!(lines.len(), frames.len());
    for ((_, file), (k, _)) in lines.iter().zip(&frames) {
        let doc = read_xml(&snaps.join(file));
        let want = contacts.get(k).map_or(0, |c| c.1);
        assert_eq!(piece(&doc).num("NumberOfLines"), want, "{file}");
    }
    for f in ["final_state.vtp", "final_state_contacts.vtp"] {
        read_xml(&snaps.join(f));
    }
    let names: Vec<String> = std::fs::read_dir(&snaps)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert!(
        !names.iter().any(|n| n.contains("tmp")),
        "leftovers: {names:?}"
    );
}

#[test]
fn a_resumed_run_keeps_the_frames_written_before_the_checkpoint() {
    let dir = temp_dir("resume");
    let reference = reference();
    let frames = csv_frames(&reference.join("tracks.csv"));
    let history = std::fs::read_to_string(reference.join("history.csv")).unwrap();
    let shear: Vec<u64> = history
        .lines()
        .filter(|l| l.split(',').nth(2) == Some("shear"))
        .filter_map(|l| l.split(',').next()?.parse().ok())
        .collect();
    // Stop half-way through shear, between two checkpoints.
    let stop = (shear[0] + shear[shear.len() - 1]) / 2 / 1000 * 1000 + 500;
    let mut args = run_args(&dir);
    args.extend(["--max-steps".into(), stop.to_string()]);
    grainbox(&args);
    let snaps = dir.join("snapshots");
    let partial = collection(&snaps.join("particles.pvd"));
    assert!(
        !partial.is_empty() && partial.len() < frames.len(),
        "{} of {} frames before the stop",
        partial.len(),
        frames.len()
    );
    grainbox(&[
        "run".into(),
        "--resume".into(),
        dir.display().to_string(),
        "--quiet".into(),
    ]);
    for f in ["particles.pvd", "contacts.pvd"] {
        let a = std::fs::read(reference.join("snapshots").join(f)).unwrap();
        let b = std::fs::read(snaps.join(f)).unwrap();
        assert!(a == b, "{f} differs from the uninterrupted run's");
    }
    for (_, file) in collection(&snaps.join("particles.pvd")) {
        let a = std::fs::read(reference.join("snapshots").join(&file)).unwrap();
        let b = std::fs::read(snaps.join(&file)).unwrap();
        assert!(a == b, "{file} differs from the uninterrupted run's");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
