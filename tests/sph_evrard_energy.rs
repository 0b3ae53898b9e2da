//! Total energy of the Evrard (1988) collapse over the whole run, t = 0 → 3 — infall, bounce
//! (t ≈ 1.2) and the virialising shock — at GADGET-2's size (N = 1,472, `problem evrard`: GADGET-2's
//! stretched-lattice sphere with its `gassphere.param` settings and SPH formulation). The start
//! alone (t ≤ 0.3, `tests/gravity_plummer.rs`) says nothing about the shock, where the grad-h
//! and viscous heating terms of du/dt carry the energy.
//!
//! Measured (docs/validation/gadget2.md, `evrard_energy_table`): max |ΔE|/|E0| = 1.50e-2 with the
//! correct scheme (705 steps, 56 s wall in the test profile); GADGET-2 itself gives 2.7e-2 on this
//! file. Broken on scratch edits of `src/sph/pair.rs` (not committed): the grad-h factor Ω dropped
//! from du/dt only → 7.06e-2; the viscous heating ½Π v·∇W dropped from du/dt → 2.9 (and the bounce
//! moves to t = 2.12). The bound 3e-2 lies between the correct scheme and the subtler break.

use frozenflux::problems::{run_problem, ProblemArgs};

mod results;

/// Tolerance on max |ΔE|/|E0| over t = 0 → 3.
const TOL: f64 = 0.03;

/// (max |ΔE|/|E0|, ΔE/|E0| at the end, steps, time of maximum compression) of `problem evrard`
/// with `--set` overrides.
fn evrard(sets: &[&str]) -> (f64, f64, u64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let args = ProblemArgs {
        n: None,
        t_end: Some(3.0),
        out: dir.path().to_path_buf(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
    };
    let s = serde_json::to_value(run_problem("evrard", &args).unwrap()).unwrap();
    let e0 = s["energy_first_output"].as_f64().unwrap();
    let text = std::fs::read_to_string(dir.path().join("energies.csv")).unwrap();
    let last: Vec<f64> = text.lines().last().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let end = (last[last.len() - 1] - e0) / e0.abs();
    (
        s["energy_max_rel_drift"].as_f64().unwrap(),
        end,
        s["steps"].as_u64().unwrap(),
        s["max_compression_t"].as_f64().unwrap(),
    )
}

#[test]
fn evrard_collapse_conserves_energy_through_the_bounce_to_t3() {
    let (drift, end, steps, t_peak) = evrard(&[]);
    println!("N = 1472, t = 0 → 3: max |ΔE|/|E0| = {drift:.3e}, end {end:+.3e}, {steps} steps, peak at t = {t_peak}");
    assert!((t_peak - 1.15).abs() < 0.1, "the bounce happened at t = {t_peak}");
    assert!(drift < TOL, "max |ΔE|/|E0| = {drift} over t = 0 → 3");
}

/// The energy table of docs/validation/gadget2.md, written to
/// validation/results/evrard_energy.json (minutes: the paper scheme takes ~6× the steps):
/// `cargo test --test sph_evrard_energy -- --ignored --nocapture`.
#[test]
#[ignore]
fn evrard_energy_table() {
    let mut rows = Vec::new();
    for (name, sets) in [
        ("GADGET-2 formulation (problem defaults: grad-h, signal-velocity α = 0.8)", vec![]),
        (
            "paper SPH (symmetrised kernel, Monaghan α = 1, β = 2)",
            vec!["sph.grad_h=false", "sph.viscosity=\"monaghan\"", "sph.alpha=1.0", "sph.beta=2.0"],
        ),
    ] {
        let (drift, end, steps, t_peak) = evrard(&sets);
        println!("{name}: {drift:.3e} {end:+.3e} {steps} {t_peak}");
        rows.push(vec![name.into(), drift.into(), end.into(), steps.into(), t_peak.into()]);
    }
    use results::col;
    results::write(
        "evrard_energy",
        "cargo test --test sph_evrard_energy -- --ignored --nocapture",
        &[
            col("scheme (N = 1,472, t = 0 → 3)", ""),
            col("max |ΔE|/|E0|", ".2e"),
            col("ΔE/|E0| at t = 3", "+.2e"),
            col("steps", "d"),
            col("t of max compression", ".2f"),
        ],
        rows,
        "GADGET-2.0.7 on its own gassphere file: max |ΔE|/|E0| = 2.7e-2.",
    );
}
