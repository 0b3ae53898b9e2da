//! `frozenflux problem evrard`: adiabatic collapse of a cold gas sphere (Evrard 1988), M = R =
//! G = 1, ρ ∝ 1/r, u = 0.05, γ = 5/3, t = 0 → 3, with SPH + self-gravity.
//!
//! The sphere is GADGET-2's construction ([`evrard_sphere`]: a stretched cubic lattice); `--n`
//! is the approximate particle number (default 1472 as GADGET-2's `gassphere`). Gravity and SPH
//! settings follow GADGET-2's `gassphere.param` and formulation (spline softening ε = 0.004,
//! relative opening 0.005, 50 neighbours, grad-h SPH with the signal-velocity viscosity α = 0.8,
//! Courant 0.1 in GADGET-2's convention = 0.4 in ours), all overridable with `--set`.
//!
//! Writes `energies.csv` (every 0.01), `energies.png`, `final.csv`, `summary.json` with the
//! total-energy drift and the time, potential and thermal energy of maximum compression, and
//! GADGET-2's published values for comparison.

use super::output::{write_energies, write_final_csv, EnergyRow, Summary};
use crate::config::Config;
use crate::config::Solver;
use crate::gravity::samples::evrard_sphere;
use crate::gravity::{assign_softening, solver_from_config, TreeParams};
use crate::integrate::{Boundary, Integrator};
use anyhow::Context;

/// The problem's parameter defaults (overridable with `--set`).
pub const DEFAULTS: &str = "[run]\nunits = \"dimensionless\"\ncosmological = false\nname = \"evrard\"\nt_end = 3.0\n\
[sph]\nn_neighbours = 50.0\nviscosity = \"signal-velocity\"\nalpha = 0.8\ngrad_h = true\n\
[gravity]\nsolver = \"tree\"\nsoftening_kernel = \"spline\"\nsoftening_gas = 0.004\n\
[timestep]\ncourant = 0.4\neta_acc = 0.05\nmax_dt = 0.02\n";

/// Run the problem.
pub fn run(args: &super::ProblemArgs) -> anyhow::Result<Summary> {
    let t0 = std::time::Instant::now();
    let mut cfg = Config::from_str_with(DEFAULTS, "<evrard defaults>", &args.sets)?;
    if let Some(t) = args.t_end {
        cfg.run.t_end = t;
    }
    let n = args.n.unwrap_or(1472);
    anyhow::ensure!(n >= 100, "evrard needs at least 100 particles (--n)");
    let mut p = evrard_sphere(n, 0.0);
    p.gas.u.iter_mut().for_each(|u| *u = 0.05);
    assign_softening(&mut p, &cfg.gravity);
    let n = p.len();
    let solver = solver_from_config(&cfg.gravity, 1.0).context("evrard needs gravity (gravity.solver)")?;
    log::info!("evrard: N = {n}, {}", solver.name());
    let tree = (cfg.gravity.solver == Solver::Tree).then(|| TreeParams::from_config(&cfg.gravity, 1.0));
    let integ = Integrator::new(p, &cfg, Some(solver), Boundary::open())?;
    let mut integ = super::on_domains(integ, &cfg, tree)?;
    let n_out = (cfg.run.t_end / 0.01).round().max(1.0) as usize;
    let mut rows: Vec<EnergyRow> = Vec::with_capacity(n_out);
    for k in 1..=n_out {
        integ.advance_to(cfg.run.t_end * k as f64 / n_out as f64)?;
        rows.push(integ.energies());
    }
    std::fs::create_dir_all(&args.out)?;
    write_energies(&args.out, &rows)?;
    // (cut: gathered onto rank 0 alone, which writes)
    if let Some(whole) = integ.whole_on_root() {
        write_final_csv(&args.out, &whole, &integ.pressure_of(&whole), 1.0)?;
    }
    let series: Vec<(String, Vec<(f64, f64)>)> = [
        ("kinetic", rows.iter().map(|r| (r.t, r.kinetic)).collect::<Vec<_>>()),
        ("thermal", rows.iter().map(|r| (r.t, r.thermal)).collect()),
        ("potential", rows.iter().map(|r| (r.t, r.potential)).collect()),
        ("total", rows.iter().map(|r| (r.t, r.total())).collect()),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    crate::gravity::plot::line_plot(&args.out.join("energies.png"), "Evrard collapse", "t", "energy", &series, false)?;

    let e0 = rows[0].total();
    let drift = rows.iter().map(|r| (r.total() - e0).abs()).fold(0.0, f64::max) / e0.abs();
    let peak = rows.iter().fold(rows[0], |a, r| if r.potential < a.potential { *r } else { a });
    let mut s = Summary { problem: "evrard".into(), n_particles: n, ..Default::default() };
    let x = &mut s.extra;
    x.insert("energy_first_output".into(), e0.into());
    x.insert("energy_max_rel_drift".into(), drift.into());
    x.insert("max_compression_t".into(), peak.t.into());
    x.insert("max_compression_potential".into(), peak.potential.into());
    x.insert("max_compression_thermal".into(), peak.thermal.into());
    x.insert(
        "gadget2_gassphere".into(),
        serde_json::json!({"E0": -0.602164, "max_compression_t": 1.15, "potential": -1.993, "thermal": 1.279, "drift": 0.027}),
    );
    Ok(s.finish(cfg.run.t_end, integ.steps(), t0, &args.out)?)
}
