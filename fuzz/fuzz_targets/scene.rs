//! The scene parser and validator: any text gives a scene or an error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(scene) = grainbox::scene::parse(text, "fuzz") {
        let _ = grainbox::scene::validate::validate(&scene, &grainbox::Registry::default());
        let _ = grainbox::scene::to_ron(&scene);
    }
});
