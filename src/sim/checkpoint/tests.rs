//! The file's framing refuses old, foreign and damaged files with a clear
//! message; a state round-trips bit for bit, NaN payloads and −0.0
//! included.
use std::path::Path;

use glam::DVec2;

use super::state::*;
use super::*;
use crate::model::*;
use crate::protocol::Phase;
use crate::protocol::tracks::TrackRow;
use crate::shape::{ContactPoint, ConvexPolygon, OverlapMeasure, Shape};
use crate::stages::measure::Observables;
use crate::stages::measure::history::Row;
use crate::stages::measure::observables::WallReading;

/// A quiet NaN with a payload, a signalling NaN and a negative NaN.
const NAN_BITS: [u64; 3] = [
    0x7ff8_0000_dead_beef,
    0x7ff0_0000_0000_0001,
    0xfff8_0000_0000_0042,
];

fn nan(k: usize) -> f64 {
    f64::from_bits(NAN_BITS[k])
}

fn particle(index: u32, shape: Shape) -> ParticleBundle {
    (
        Particle {
            index,
            id: 7 - index,
        },
        ShapeComp(shape),
        Pose {
            pos: DVec2::new(-0.0, nan(0)),
            angle: f64::MIN_POSITIVE / 4.0,
        },
        Velocity {
            lin: DVec2::new(nan(1), -0.0),
            ang: f64::NEG_INFINITY,
        },
        Load {
            force: DVec2::new(1e-300, -1e300),
            torque: nan(2),
        },
        MassProps {
            mass: 0.1,
            inertia: 0.2,
            inv_mass: 10.0,
            inv_inertia: 5.0,
        },
        MaterialId(0),
        SizeClass(1),
        Rotation {
            cumulative: -0.0,
            origin: DVec2::new(0.1 + 0.2, 1.0 / 3.0),
        },
    )
}

fn wall() -> WallState {
    WallState {
        wall: Wall {
            name: "bottom".into(),
            index: 0,
            center: DVec2::new(0.0, -0.0),
            normal: DVec2::Y,
            half_length: 0.5,
        },
        drive: WallDrive::Servo {
            stress: 1e5,
            gain: nan(0),
            max_speed: -0.0,
        },
        motion: WallMotion {
            velocity: DVec2::new(nan(2), 0.0),
            displacement: DVec2::ZERO,
            servo_integral: -0.0,
        },
        load: WallLoad {
            force: DVec2::new(-0.0, nan(1)),
            normal_force: 1.0,
            tangential_force: -1.0,
            stiffness: 1e7,
            contacts: 3,
            loaded_length: 1.0,
            sum_normal: 2.0,
            sum_tangential: -0.0,
            samples: 9,
        },
        material: MaterialId(0),
    }
}

fn contact(a: u32, b: Other) -> ContactBundle {
    (
        ContactPair {
            a,
            b,
            law: 0,
            hint: 3,
        },
        ContactGeometry(ContactPoint {
            normal: DVec2::new(-0.0, 1.0),
            overlap: nan(0),
            point: DVec2::new(0.25, -0.0),
            curvature_a: f64::INFINITY,
            curvature_b: 1e-3,
            force_scale: 0.5,
        }),
        ContactHistory {
            shear: -0.0,
            rolling: nan(1),
            extra: [nan(2), -0.0],
        },
        ContactForce {
            normal: 1.0,
            tangential: -0.0,
            rolling: 0.0,
            stiffness: 1e6,
            force: DVec2::new(nan(0), -0.0),
            sliding: true,
        },
    )
}

/// A small state with every kind of entry and odd floating-point values.
fn sample_state() -> State {
    let hexagon = ConvexPolygon::regular(6, 0.01)
        .unwrap()
        .with_overlap(OverlapMeasure::Winkler);
    let shapes = [
        Shape::Disk { radius: -0.0 },
        Shape::Polygon(Box::new(hexagon)),
    ];
    let observables = Observables {
        phase: "shear".into(),
        kinetic_energy: nan(0),
        contacts: 2,
        walls: vec![WallReading {
            name: "top".into(),
            position: -0.0,
            normal_stress: nan(1),
            ..Default::default()
        }],
        porosity: -0.0,
        ..Default::default()
    };
    State {
        clock: Clock {
            dt: 1e-6,
            time: 0.1 + 0.2,
            step: u64::MAX,
        },
        energy: Energy {
            kinetic: -0.0,
            damped: nan(2),
        },
        control: RunControl {
            stop: Some("step limit".into()),
            failed: false,
        },
        gravity: DVec2::new(-0.0, -9.81),
        friction: vec![0.5, -0.0, nan(1)],
        particles: (0..2)
            .map(|i| ParticleState::from(particle(i, shapes[i as usize].clone())))
            .collect(),
        walls: vec![wall()],
        contacts: vec![
            ContactState::from(contact(0, Other::Particle(1))),
            ContactState::from(contact(1, Other::Wall(0))),
        ],
        broad: BroadState {
            skin: nan(0),
            dirty: true,
            rebuilds: 12,
            candidates: vec![CandidateState {
                a: 0,
                b: Other::Particle(1),
                contact: Some(0),
            }],
            built_pos: vec![DVec2::new(-0.0, nan(2))],
            built_walls: vec![],
            built_bound: vec![-0.0],
        },
        protocol: ProtocolSaved {
            phase: Phase::Shear,
            phase_start: 5,
            entered: true,
            log: vec![(5, "shear starts".into())],
            friction: vec![-0.0],
            expansion: Some(ExpansionSaved {
                full: vec![(shapes[0].clone(), nan(0)), (shapes[1].clone(), -0.0)],
                scale: 0.5,
                steps_done: 3,
            }),
            walls: Some([0, 0, 0, 0]),
            h0: -0.0,
            w0: nan(1),
            axial_rate: 1.0,
            mean_diameter: 0.01,
            density: 2650.0,
            last: Some((nan(2), -0.0)),
            peak_ratio: f64::INFINITY,
            custom: vec![7, 0, 255],
        },
        observables,
        history: HistorySaved {
            header: vec!["step".into(), "time".into()],
            rows: vec![Row {
                step: 1,
                time: -0.0,
                phase: "shear".into(),
                values: vec![nan(0), -0.0],
            }],
            written: 100,
            error: None,
        },
        tracks: TracksSaved {
            enabled: true,
            rows: vec![TrackRow {
                frame: 1,
                deviatoric_strain: -0.0,
                id: 2,
                size_class: 1,
                x: nan(1),
                y: 0.5,
                radius: 0.01,
                rotation: -0.0,
                sides: 6,
                angle: nan(2),
            }],
            next_frame: 2,
            written: 200,
            contacts_written: 3,
            contact_lines: 4,
            error: Some("disk full".into()),
        },
    }
}

fn quick_scene() -> crate::scene::Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/quick_disks_hertz.ron");
    crate::scene::load(&path, &[]).unwrap().scene
}

fn parse_error(bytes: &[u8]) -> String {
    match parse(bytes) {
        Ok(_) => panic!("a bad checkpoint was accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn state_round_trips_bit_for_bit() {
    let a = sample_state();
    let bytes = a.encode();
    let mut b = State::decode(&bytes).unwrap();
    assert!(
        b.encode() == bytes,
        "the decoded state re-encodes differently"
    );
    let bits = |v: f64| v.to_bits();
    assert_eq!(bits(b.clock.time), bits(0.1 + 0.2));
    assert_eq!(bits(b.energy.kinetic), bits(-0.0));
    assert_eq!(bits(b.energy.damped), NAN_BITS[2]);
    assert_eq!(bits(b.friction[1]), bits(-0.0));
    assert_eq!(bits(b.friction[2]), NAN_BITS[1]);
    assert_eq!(bits(b.broad.skin), NAN_BITS[0]);
    assert_eq!(bits(b.observables.kinetic_energy), NAN_BITS[0]);
    assert_eq!(bits(b.observables.walls[0].normal_stress), NAN_BITS[1]);
    assert_eq!(bits(b.history.rows[0].values[0]), NAN_BITS[0]);
    assert_eq!(bits(b.tracks.rows[0].angle), NAN_BITS[2]);
    assert_eq!(bits(b.protocol.last.unwrap().0), NAN_BITS[2]);
    let (_, shape, pose, vel, load, ..) = b.take_particles().remove(0);
    assert!(matches!(shape.0, Shape::Disk { radius } if bits(radius) == bits(-0.0)));
    assert_eq!(bits(pose.pos.x), bits(-0.0));
    assert_eq!(bits(pose.pos.y), NAN_BITS[0]);
    assert_eq!(bits(vel.lin.x), NAN_BITS[1]);
    assert_eq!(bits(load.torque), NAN_BITS[2]);
    let (_, geometry, history, _) = ContactBundle::from(b.contacts.remove(0));
    assert_eq!(bits(geometry.0.overlap), NAN_BITS[0]);
    assert_eq!(bits(history.extra[0]), NAN_BITS[2]);
}

#[test]
fn a_file_round_trips_and_damage_is_refused() {
    let scene = quick_scene();
    let state = sample_state();
    let bytes = file_bytes(&scene, &state);
    let (header, payload) = parse(&bytes).unwrap();
    assert_eq!(
        (header.format, header.step, header.scene_hash),
        (FORMAT_VERSION, u64::MAX, scene_hash(&scene))
    );
    assert_eq!(header.scene_name, scene.name);
    assert!(payload == state.encode(), "the payload is not the state");
    let dir = std::env::temp_dir().join(format!("grainbox-ckpt-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = write(&dir, &bytes).unwrap();
    assert_eq!(path, dir.join(FILE_NAME));
    assert!(read(&dir).unwrap() == bytes);
    std::fs::remove_dir_all(&dir).unwrap();
    let missing = read(&dir).unwrap_err().to_string();
    assert!(missing.contains("no checkpoint in"), "{missing}");
    let mut flipped = bytes.clone();
    flipped[bytes.len() / 2] ^= 1;
    assert!(parse_error(&flipped).contains("checksum mismatch"));
    assert!(parse_error(&bytes[..bytes.len() - 1]).contains("truncated"));
    assert!(parse_error(&bytes[..20]).contains("header is incomplete"));
    assert!(parse_error(&[&bytes[..], b"x"].concat()).contains("corrupted"));
}

#[test]
fn old_format_and_garbage_are_refused_with_what_to_do() {
    // The previous layout: magic, format 4, then its own header.
    let mut old = b"GRAINBOXCKPT".to_vec();
    old.extend_from_slice(&4u32.to_le_bytes());
    old.extend_from_slice(&[5, 0, 0, 0, 0, 0, 0, 0]);
    old.extend_from_slice(b"0.1.0 and the rest of an old checkpoint");
    let e = parse_error(&old);
    assert!(
        e.contains("older grainbox")
            && e.contains("format version 4")
            && e.contains(&format!("reads format version {FORMAT_VERSION}"))
            && e.contains("without --resume"),
        "{e}"
    );
    let mut newer = old.clone();
    newer[12] = 99;
    let e = parse_error(&newer);
    assert!(
        e.contains("newer grainbox") && e.contains("format version 99"),
        "{e}"
    );
    for garbage in [
        &b"hello, this is not a checkpoint"[..],
        &b"GRAINBOX-CKPT-NOT"[..],
        &[0xff; 64][..],
    ] {
        let e = parse_error(garbage);
        assert!(e.contains("not a grainbox checkpoint"), "{e}");
    }
    for short in [&b""[..], &b"GRAINBOX"[..], &b"GRAINBOXCKPT\x05"[..]] {
        let e = parse_error(short);
        assert!(e.contains("truncated"), "{e}");
    }
    // A payload that is not a state.
    let e = State::decode(&[0xff; 40]).err().unwrap().to_string();
    assert!(e.contains("cannot be decoded"), "{e}");
    let mut extra = sample_state().encode();
    extra.push(0);
    let e = State::decode(&extra).err().unwrap().to_string();
    assert!(e.contains("1 unexpected bytes"), "{e}");
}
