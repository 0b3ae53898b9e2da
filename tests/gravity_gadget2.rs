//! GADGET-2's `gassphere` example through our integrator with a counting gravity solver: the
//! numbers of docs/performance/gravity.md and docs/validation/gadget2.md (steps, force evaluations,
//! energy conservation, CPU s; validation/results/gravity_gadget2_gassphere.json).
//!
//! `cargo test --release --test gravity_gadget2 -- --ignored --nocapture` (t = 0 → 3).
//! The default test runs the first 0.2 time units and checks energy conservation there.

use frozenflux::config::Config;
use frozenflux::gravity::{assign_softening, solver_from_config, GravitySolver};
use frozenflux::integrate::{Boundary, Integrator};
use frozenflux::particles::Particles;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

mod results;

/// Wraps a solver and counts particle force evaluations (active particles summed over calls).
struct Counting {
    inner: Box<dyn GravitySolver>,
    evaluations: Arc<AtomicU64>,
    interactions: Arc<AtomicU64>,
}

impl GravitySolver for Counting {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn compute(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) {
        self.inner.compute(p, active, acc, pot);
        self.evaluations.fetch_add(active.len() as u64, Ordering::Relaxed);
        self.interactions.fetch_add(self.inner.interactions(), Ordering::Relaxed);
    }
    fn interactions(&self) -> u64 {
        self.inner.interactions()
    }
}

fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |k: usize| fields.get(k).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

/// Energies (t, E, W, U) over a run.
type EnergyTrace = Vec<(f64, f64, f64, f64)>;

/// Run gassphere to `t_end`; returns (steps, evaluations, interactions, energies).
fn gassphere(t_end: f64) -> (u64, u64, u64, EnergyTrace) {
    gassphere_with(t_end, &[])
}

/// `gassphere` with `--set` overrides of examples/gadget2-gassphere.toml.
fn gassphere_with(t_end: f64, sets: &[&str]) -> (u64, u64, u64, EnergyTrace) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
    let cfg = Config::load(Some(&root.join("examples/gadget2-gassphere.toml")), &sets).unwrap();
    let (mut p, _) =
        frozenflux::io::read_any(&root.join("data/gadget2-examples/ICs/gassphere_littleendian.dat")).unwrap();
    assign_softening(&mut p, &cfg.gravity);
    let (ev, it) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let solver = Counting {
        inner: solver_from_config(&cfg.gravity, 1.0).unwrap(),
        evaluations: ev.clone(),
        interactions: it.clone(),
    };
    let mut integ = Integrator::new(p, &cfg, Some(Box::new(solver)), Boundary::open()).unwrap();
    let mut rows = Vec::new();
    let n_out = (t_end / 0.01).round() as usize;
    for k in 1..=n_out {
        integ.advance_to(t_end * k as f64 / n_out as f64).unwrap();
        let e = integ.energies();
        rows.push((e.t, e.total(), e.potential, e.thermal));
    }
    (integ.steps(), ev.load(Ordering::Relaxed), it.load(Ordering::Relaxed), rows)
}

#[test]
fn gassphere_start_conserves_energy() {
    let (steps, evals, _, rows) = gassphere(0.2);
    assert!(steps > 0 && evals >= 1472);
    let e0 = rows[0].1;
    // GADGET-2's E0 = −0.602164 for this file (u = 0.05, W = −0.652164 with its spline softening).
    assert!((e0 / -0.602164 - 1.0).abs() < 1e-3, "E0 = {e0}");
    let drift = rows.iter().map(|r| (r.1 - e0).abs()).fold(0.0, f64::max) / e0.abs();
    assert!(drift < 1e-3, "energy drift {drift}");
}

/// Maximum compression against GADGET-2's own run of this file with the same settings (t ≈ 1.15,
/// W = −1.993, U = 1.279): with GADGET-2's formulation (grad-h, signal-velocity viscosity) we
/// measure t = 1.17, W = −2.000, U = 1.301. The paper's symmetrised-kernel SPH compresses
/// further (W = −2.21), which this test would catch.
#[test]
fn gassphere_peak_matches_gadget2() {
    let (_, _, _, rows) = gassphere(1.3);
    let peak = rows.iter().cloned().fold(rows[0], |a, r| if r.2 < a.2 { r } else { a });
    assert!((peak.0 - 1.15).abs() <= 0.04, "time of maximum compression {}", peak.0);
    assert!((peak.2 / -1.993 - 1.0).abs() < 0.015, "W at peak {}", peak.2);
    assert!((peak.3 / 1.279 - 1.0).abs() < 0.03, "U at peak {}", peak.3);
}

/// The full gassphere runs, t = 0 → 3, of the side-by-side tables in docs/validation/gadget2.md
/// and docs/performance/gravity.md, written to validation/results/gravity_gadget2_gassphere.json
/// (a few minutes in release: the paper-SPH run takes ~6× the steps):
/// `cargo test --release --test gravity_gadget2 -- --ignored --nocapture`.
#[test]
#[ignore]
fn gassphere_full_run_numbers() {
    let mut table = Vec::new();
    for (name, sets) in [
        ("GADGET-2 formulation (examples/gadget2-gassphere.toml)", vec![]),
        (
            "paper SPH, session-1 settings (symmetrised kernel, Monaghan α = 0.8, β = 1.6, courant 0.1)",
            vec![
                "sph.grad_h=false",
                "sph.viscosity=\"monaghan\"",
                "sph.alpha=0.8",
                "sph.beta=1.6",
                "timestep.courant=0.1",
            ],
        ),
    ] {
        let (c0, t0) = (cpu_seconds(), std::time::Instant::now());
        let (steps, evals, inter, rows) = gassphere_with(3.0, &sets);
        let (cpu, wall) = (cpu_seconds() - c0, t0.elapsed().as_secs_f64());
        let e0 = rows[0].1;
        let drift = rows.iter().map(|r| (r.1 - e0).abs()).fold(0.0, f64::max) / e0.abs();
        let end = (rows[rows.len() - 1].1 - e0) / e0.abs();
        let peak = rows.iter().cloned().fold(rows[0], |a, r| if r.2 < a.2 { r } else { a });
        println!("{name}:");
        println!(
            "steps {steps}, gravity force evaluations {evals}, interactions {inter} ({:.0}/evaluation)",
            inter as f64 / evals as f64
        );
        println!("CPU {cpu:.1} s, wall {wall:.1} s, evaluations per CPU s {:.0}", evals as f64 / cpu);
        println!("E(0.01) {e0:.6}, max |ΔE|/|E0| {drift:.2e}, end ΔE/|E0| {end:.2e}");
        println!("max compression t = {:.2}: W = {:.3}, U = {:.3}", peak.0, peak.2, peak.3);
        table.push(vec![
            name.into(),
            e0.into(),
            drift.into(),
            end.into(),
            peak.0.into(),
            peak.2.into(),
            peak.3.into(),
            steps.into(),
            evals.into(),
            (inter as f64 / evals as f64).into(),
            cpu.into(),
            (evals as f64 / cpu).into(),
        ]);
    }
    use results::col;
    results::write(
        "gravity_gadget2_gassphere",
        "cargo test --release --test gravity_gadget2 -- --ignored --nocapture",
        &[
            col("frozenflux run (GADGET-2's gassphere file, t = 0 → 3)", ""),
            col("E at t = 0.01", ".6f"),
            col("max |ΔE|/|E0|", ".2e"),
            col("ΔE/|E0| at t = 3", "+.2e"),
            col("t of max compression", ".2f"),
            col("W at max compression", ".3f"),
            col("U at max compression", ".3f"),
            col("steps", "d"),
            col("gravity force evaluations", "d"),
            col("interactions per evaluation", ".0f"),
            col("CPU s (process, release test build)", ".1f"),
            col("evaluations per CPU s", ".2g"),
        ],
        table,
        "Energies sampled every 0.01. Shared machine: two long physics runs occupied both cores, \
         so the CPU seconds are if anything high.",
    );
}
