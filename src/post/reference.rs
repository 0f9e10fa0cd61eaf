//! The seed study's numbers: its five models, the quantities it reports and
//! the experiment's and PFC's values of each, with the confining pressures
//! they hold at. The run report ([`super::report`]) sets one run beside
//! them; `grainbox study` sets a sweep's means beside them.

/// The five models of the seed study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Model {
    /// Disks, Hertz–Mindlin (Table 1).
    DisksHertz,
    /// Hexagons, Hertz–Mindlin (Table 1).
    HexagonsHertz,
    /// Disks, linear, μr = 0 (Table 2).
    DisksLinear,
    /// Disks, linear with rolling resistance μr = 0.2 imitating hexagons (Table 2).
    DisksRolling,
    /// Hexagons, linear (Appendix A).
    HexagonsLinear,
}

impl Model {
    /// The models in the study's order.
    pub const ALL: [Model; 5] = [
        Model::DisksHertz,
        Model::HexagonsHertz,
        Model::DisksLinear,
        Model::DisksRolling,
        Model::HexagonsLinear,
    ];

    /// Short name (the `model` column, plot file names).
    pub fn key(self) -> &'static str {
        match self {
            Model::DisksHertz => "disks_hertz",
            Model::HexagonsHertz => "hexagons_hertz",
            Model::DisksLinear => "disks_linear",
            Model::DisksRolling => "disks_rolling",
            Model::HexagonsLinear => "hexagons_linear",
        }
    }

    /// Readable name.
    pub fn label(self) -> &'static str {
        match self {
            Model::DisksHertz => "disks, Hertz–Mindlin",
            Model::HexagonsHertz => "hexagons, Hertz–Mindlin",
            Model::DisksLinear => "disks, linear, μr = 0",
            Model::DisksRolling => "disks, linear, μr = 0.2 (rolling resistance)",
            Model::HexagonsLinear => "hexagons, linear",
        }
    }

    /// Where the study gives the model's parameters.
    pub fn source(self) -> &'static str {
        match self {
            Model::DisksHertz | Model::HexagonsHertz => "Table 1",
            Model::DisksLinear | Model::DisksRolling => "Table 2",
            Model::HexagonsLinear => "Appendix A",
        }
    }

    /// The model of a scene name such as `quick_disks_hertz` or
    /// `biaxial_hexagons_linear` (None for a scene outside the study).
    pub fn of_scene(name: &str) -> Option<Model> {
        let rest = name
            .strip_prefix("quick_")
            .or_else(|| name.strip_prefix("biaxial_"))?;
        Model::ALL.into_iter().find(|m| {
            rest == m.key()
                || rest
                    .strip_prefix(m.key())
                    .is_some_and(|tail| tail.starts_with('_'))
        })
    }

    /// The study's numbers for this model.
    pub fn reference(self) -> &'static Reference {
        &REFERENCES[self as usize]
    }
}

/// The confining pressures σ3 of the study's tests (Pa).
pub const STUDY_PRESSURES: [f64; 3] = [19_600.0, 39_200.0, 58_800.0];

/// The study's pressure within 1 % of `sigma3` (Pa), if any.
pub fn study_pressure(sigma3: f64) -> Option<f64> {
    STUDY_PRESSURES
        .into_iter()
        .find(|p| (sigma3 - p).abs() <= 0.01 * p)
}

/// What a reference value of the study stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Basis {
    /// The mean over the three confining pressures.
    MeanOverPressures,
    /// One test at this σ3 (Pa).
    At(f64),
}

/// One quantity of the table.
#[derive(Clone, Copy, Debug)]
pub struct Quantity {
    /// Column prefix in `study.csv`.
    pub key: &'static str,
    /// The `summary.json` key that holds grainbox's value.
    pub summary: &'static str,
    /// Readable name.
    pub label: &'static str,
    /// What the study's value stands for.
    pub basis: Basis,
}

/// The table's quantities, in column order. The study gives (σ1/σ3)cs for
/// the three pressures together and its rotations (Figs. 7–16, at the end
/// of shear, εs ≈ 20 %) at σ3 = 39.2 kPa.
pub const QUANTITIES: [Quantity; 5] = [
    Quantity {
        key: "cs_ratio",
        summary: "critical_stress_ratio",
        label: "(σ1/σ3)cs",
        basis: Basis::MeanOverPressures,
    },
    Quantity {
        key: "rm_all",
        summary: "rm_total_deg",
        label: "r_m all (°)",
        basis: Basis::At(39_200.0),
    },
    Quantity {
        key: "rm_inside",
        summary: "rm_inside_band_deg",
        label: "r_m inside band (°)",
        basis: Basis::At(39_200.0),
    },
    Quantity {
        key: "rm_outside",
        summary: "rm_outside_band_deg",
        label: "r_m outside band (°)",
        basis: Basis::At(39_200.0),
    },
    Quantity {
        key: "rm_small_big",
        summary: "rotation_ratio_small_big",
        label: "r_m small / r_m big",
        basis: Basis::At(39_200.0),
    },
];

/// The numbers one model is compared with, in [`QUANTITIES`] order; None
/// where the study reports none.
#[derive(Clone, Copy, Debug)]
pub struct Reference {
    pub model: Model,
    /// Which experiment (aluminium rods) the model is compared with.
    pub experiment_name: &'static str,
    /// That experiment's numbers.
    pub experiment: [Option<f64>; 5],
    /// The study's PFC model.
    pub pfc: [Option<f64>; 5],
}

/// The circle experiment: (σ1/σ3)cs as the mean of the three pressures,
/// r_m at εs ≈ 20 % (all, inside, outside the band), r_m small / big.
const CIRCLES_EXPERIMENT: [Option<f64>; 5] =
    [Some(1.80), Some(18.6), Some(26.6), Some(15.4), Some(1.7)];
/// The hexagon experiment (r_m outside the band not reported).
const HEXAGONS_EXPERIMENT: [Option<f64>; 5] = [Some(2.54), Some(9.7), Some(11.9), None, Some(1.1)];

/// The numbers reported by the seed study (experiment / PFC), as gathered
/// in `PHYSICS.md`, "Reference numbers reported by the seed study" and the
/// lines after it on the linear model: Table 1 (Hertz–Mindlin disks and
/// hexagons), Table 2 (linear disks with μr = 0 and μr = 0.2) and
/// Appendix A (linear hexagons). The disks with rolling resistance imitate
/// hexagons and are compared, as in the study, with the hexagon experiment;
/// for them and for the linear hexagons the study gives (σ1/σ3)cs only
/// (their rotations are described, not quantified).
pub const REFERENCES: [Reference; 5] = [
    Reference {
        model: Model::DisksHertz,
        experiment_name: "circle rods",
        experiment: CIRCLES_EXPERIMENT,
        pfc: [Some(1.76), Some(21.6), Some(29.2), None, Some(1.8)],
    },
    Reference {
        model: Model::HexagonsHertz,
        experiment_name: "hexagon rods",
        experiment: HEXAGONS_EXPERIMENT,
        pfc: [Some(2.52), Some(10.5), Some(15.8), None, Some(1.3)],
    },
    Reference {
        model: Model::DisksLinear,
        experiment_name: "circle rods",
        experiment: CIRCLES_EXPERIMENT,
        pfc: [Some(1.83), Some(22.1), Some(32.6), Some(15.1), None],
    },
    Reference {
        model: Model::DisksRolling,
        experiment_name: "hexagon rods",
        experiment: HEXAGONS_EXPERIMENT,
        pfc: [Some(2.49), None, None, None, None],
    },
    Reference {
        model: Model::HexagonsLinear,
        experiment_name: "hexagon rods",
        experiment: HEXAGONS_EXPERIMENT,
        pfc: [Some(2.80), None, None, None, None],
    },
];

/// (value − reference) / reference, in % (None without both or for a zero reference).
pub fn difference_pct(value: Option<f64>, reference: Option<f64>) -> Option<f64> {
    let (v, r) = (value?, reference?);
    (r != 0.0 && v.is_finite()).then(|| 100.0 * (v - r) / r)
}
