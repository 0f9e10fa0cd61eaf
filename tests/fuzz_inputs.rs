//! Property test: mutated scenes (random bytes, truncations, swapped types,
//! extreme numbers) give an error or a valid simulation, never a panic.
//! `GRAINBOX_FUZZ_CASES=100000 cargo test --release --test fuzz_inputs`
//! runs a long campaign; the suite runs a short one.
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use grainbox::Registry;
use grainbox::Simulation;
use grainbox::scene::{self, LoadedScene};

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

const TOKENS: &[&str] = &[
    "1e308",
    "-1e308",
    "NaN",
    "inf",
    "-0.0",
    "0",
    "-1",
    "1e-300",
    "\"x\"",
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "Some(",
    "true",
    "Disk(radius: 0.0)",
    "Regular(sides: 2, inscribed_radius: 0.003)",
    "Fixed(1.0)",
    "{\"emod\": -5}",
    "18446744073709551615",
    "\u{fffd}",
    "//",
    "/*",
];

fn mutate(text: &str, rng: &mut Rng) -> String {
    let mut s: Vec<char> = text.chars().collect();
    for _ in 0..1 + rng.below(3) {
        if s.is_empty() {
            break;
        }
        let i = rng.below(s.len());
        match rng.below(6) {
            0 => s.truncate(i),
            1 => {
                s.remove(i);
            }
            2 => s.insert(i, char::from_u32((rng.next() % 128) as u32).unwrap_or('x')),
            3 | 4 => {
                let tok: Vec<char> = TOKENS[rng.below(TOKENS.len())].chars().collect();
                // Replace a number-like run at i with the token.
                let mut j = i;
                while j < s.len() && (s[j].is_ascii_alphanumeric() || s[j] == '.' || s[j] == '-') {
                    j += 1;
                }
                s.splice(i..j, tok);
            }
            _ => {
                let j = rng.below(s.len());
                s.swap(i, j);
            }
        }
    }
    s.into_iter().collect()
}

fn try_scene(text: &str, steps: u32) {
    let Ok(scene) = scene::parse(text, "fuzz") else {
        return;
    };
    let loaded = LoadedScene {
        scene,
        base_dir: PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes"),
    };
    let Ok(mut sim) = Simulation::new(&loaded, &Registry::default()) else {
        return;
    };
    for _ in 0..steps {
        sim.step();
        if sim.stop_reason().is_some() {
            break;
        }
    }
}

#[test]
fn mutated_scenes_never_panic() {
    let cases: usize = std::env::var("GRAINBOX_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1500);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let seeds: Vec<String> = [
        "quick_gas.ron",
        "quick_disks_linear.ron",
        "quick_disks_rolling.ron",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
    .collect();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
    let mut panics = Vec::new();
    for k in 0..cases {
        let text = mutate(&seeds[k % seeds.len()], &mut rng);
        // Build every valid variant; step the small ones a little.
        let steps = if k % seeds.len() == 0 { 50 } else { 0 };
        if catch_unwind(AssertUnwindSafe(|| try_scene(&text, steps))).is_err() {
            panics.push(text);
        }
    }
    std::panic::set_hook(hook);
    assert!(
        panics.is_empty(),
        "{} of {cases} mutated scenes panicked; first:\n{}",
        panics.len(),
        panics[0]
    );
}

#[test]
fn mutated_packing_files_never_panic() {
    let mut rng = Rng(12345);
    let base = "id,x,y,radius\n0,0.01,0.01,0.003\n1,0.02,0.01,0.005\n2,0.03,0.03,0.003\n";
    let dir = std::env::temp_dir().join(format!("grainbox_fuzz_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene_text = |file: &str| {
        format!(
            r#"(name: "p", materials: [(name: "al", density: 2710.0)],
               interactions: [(materials: ("al", "al"), law: "linear", params: {{"emod": 2e7}})],
               particles: Packing(file: "{file}", material: "al"),
               walls: Box((width: 0.05, height: 0.05, material: "al")), protocol: Run(steps: 20))"#
        )
    };
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut panics = Vec::new();
    for k in 0..300 {
        let csv = mutate(base, &mut rng);
        let f = dir.join(format!("p{k}.csv"));
        std::fs::write(&f, csv).unwrap();
        let text = scene_text(f.to_str().unwrap());
        if let Err(e) = catch_unwind(AssertUnwindSafe(|| try_scene(&text, 20))) {
            let msg = e
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()));
            panics.push(format!(
                "{:?}: {}",
                std::fs::read_to_string(&f).unwrap(),
                msg.unwrap_or_default()
            ));
        }
    }
    std::panic::set_hook(hook);
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        panics.is_empty(),
        "mutated packing files panicked: {panics:#?}"
    );
}

#[test]
fn mutated_sweep_files_never_panic() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/study");
    let seeds: Vec<String> = ["seed_study_quick.ron", "seed_study.ron"]
        .iter()
        .map(|f| std::fs::read_to_string(dir.join(f)).unwrap())
        .collect();
    let hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));
    let mut rng = Rng(0x5EED_5EED);
    let (mut panics, mut parsed) = (Vec::new(), 0);
    for k in 0..3000 {
        let text = mutate(&seeds[k % seeds.len()], &mut rng);
        let run = || {
            grainbox::sweep::spec::parse(&text, "fuzz").map(|spec| {
                let _ = grainbox::sweep::spec::validate(&spec);
                grainbox::sweep::spec::to_ron(&spec)
            })
        };
        match catch_unwind(AssertUnwindSafe(run)) {
            Err(_) => panics.push(text),
            Ok(Ok(_)) => parsed += 1,
            Ok(Err(e)) => assert!(
                e.starts_with("fuzz:"),
                "a sweep error names its file first: {e}"
            ),
        }
    }
    std::panic::set_hook(hook);
    assert!(
        panics.is_empty(),
        "mutated sweep files panicked; first:\n{}",
        panics[0]
    );
    // The mutations must leave some files valid, or the test only sees syntax errors.
    assert!(
        parsed > 100,
        "only {parsed} of 3000 mutated sweep files parsed"
    );
}
