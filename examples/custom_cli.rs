//! A downstream `grainbox` binary with its own contact law: every subcommand
//! (`run`, `check`, `list`, `diagnose`, `report`) knows `my_law`.
//!
//! `my_law` is the cohesive linear spring of `examples/custom_law.rs`
//! (Fn = kn·δ − cn·vn − Fc, Coulomb-capped shear spring ks = kn/kratio).
//!
//! ```text
//! cargo run --release --example custom_cli -- list
//! cargo run --release --example custom_cli -- run examples/scenes/cohesive_pair.ron --out runs/pair
//! ```
use std::process::ExitCode;

use grainbox::registry::Registry;

#[path = "common/cohesive_law.rs"]
mod cohesive_law;
use cohesive_law::CohesiveLinear;

fn main() -> ExitCode {
    let mut registry = Registry::default();
    registry
        .laws
        .register("my_law", |p| Ok(Box::new(CohesiveLinear::from_params(p)?)));
    grainbox::cli::main_with(registry)
}
