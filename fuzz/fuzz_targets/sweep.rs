//! The sweep-file parser and validator: any text gives a sweep or an error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = grainbox::sweep::spec::parse(text, "fuzz") {
        let _ = grainbox::sweep::spec::validate(&spec);
        let _ = grainbox::sweep::spec::to_ron(&spec);
    }
});
