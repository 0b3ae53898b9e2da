//! Test-summary tables whose rows come from more than one test binary: one definition here, so
//! the binaries cannot disagree on the columns or the row order.

use super::Table;

/// docs/validation/ic.md, Lagrangian displacements: rows from tests/ic_zoom.rs and tests/ic_lpt.rs
/// (`python3 validation/test_tables.py ic_lpt_tests`).
pub const IC_LPT: Table = Table {
    name: "ic_lpt_tests",
    columns: &[("check", ""), ("reference", ""), ("measured", ""), ("tolerance", ""), ("test", "")],
    rows: &["two_redshifts", "lpt2_size", "lpt2_growth", "lpt2_velocity", "sigma8"],
    notes: "",
};

/// docs/validation/foundation.md: rows from tests/foundation.rs and tests/gadget2_examples.rs
/// (`python3 validation/test_tables.py foundation_tests`).
pub const FOUNDATION: Table = Table {
    name: "foundation_tests",
    columns: &[("check", ""), ("reference", ""), ("measured", ""), ("tolerance", "")],
    rows: &[
        "rm_factor",
        "gravity",
        "magnetic",
        "rho_crit",
        "gas",
        "round_trip",
        "round_trip_cosmological",
        "gassphere",
        "galaxy",
        "lcdm_gas",
    ],
    notes: "Tests: `cargo test --test foundation --test gadget2_examples`.",
};
