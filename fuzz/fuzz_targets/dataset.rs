//! The dataset parsers: `dataset.ron` text, and a `history.csv` read as
//! shear curves. Any input gives a value or an error, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // First byte chooses the parser.
    let Some((&which, rest)) = data.split_first() else {
        return;
    };
    if which % 2 == 0 {
        if let Ok(text) = std::str::from_utf8(rest) {
            let _ = grainbox::diagnose::dataset::parse_spec(text, "fuzz");
        }
    } else {
        thread_local! {
            static PATH: std::path::PathBuf = std::env::temp_dir()
                .join(format!("grainbox-fuzz-history-{}.csv", std::process::id()));
        }
        PATH.with(|p| {
            if std::fs::write(p, rest).is_ok() {
                let _ = grainbox::diagnose::dataset::load_curves(p);
            }
        });
    }
});
