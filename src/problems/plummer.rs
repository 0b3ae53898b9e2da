//! `frozenflux problem plummer`: a collisionless Plummer sphere (G = M = a = 1) must stay in
//! equilibrium. Measured: the 10/25/50/75/90% Lagrangian radii over several dynamical times
//! (their largest relative deviation from the initial value) and the total-energy drift.
//!
//! Integration: kick–drift–kick leapfrog with one global step `timestep.max_dt` (default 0.01,
//! ~1/150 of the half-mass dynamical time t_dyn = (r_h³/GM)^½ ≈ 1.49), gravity from the solver
//! selected by `[gravity]` (default: tree, relative criterion). `--n` sets the particle number
//! (default 10⁴), `--t-end` the end time (default 15 ≈ 10 t_dyn).
//!
//! Writes `energies.csv`, `lagrangian.csv` (t, r10, r25, r50, r75, r90), `lagrangian.png`,
//! `final.csv` and `summary.json`.

use super::nbody::Bodies;
use super::output::{write_energies, write_final_csv, EnergyRow, Summary};
use crate::config::{Config, Solver};
use crate::gravity::samples::plummer_sphere;
use crate::gravity::{assign_softening, potential_energy, solver_from_config, TreeParams};
use crate::io::atomic_write;
use crate::particles::Particles;
use anyhow::Context;
use std::fmt::Write as _;
use std::path::Path;

/// Mass fractions of the Lagrangian radii.
pub const FRACTIONS: [f64; 5] = [0.1, 0.25, 0.5, 0.75, 0.9];

/// The problem's parameter defaults (overridable with `--set`).
pub const DEFAULTS: &str = "[run]\nunits = \"dimensionless\"\ncosmological = false\nname = \"plummer\"\nt_end = 15.0\n\
[gravity]\nsolver = \"tree\"\nsoftening_dm = 0.01\n[timestep]\nmax_dt = 0.01\n";

/// Radii enclosing the mass fractions [`FRACTIONS`] about the centre of mass.
pub fn lagrangian_radii(p: &Particles) -> [f64; 5] {
    let mt: f64 = p.mass.iter().sum();
    let mut com = [0.0; 3];
    for i in 0..p.len() {
        for c in 0..3 {
            com[c] += p.mass[i] * p.pos[i][c] / mt;
        }
    }
    let mut r: Vec<(f64, f64)> = (0..p.len())
        .map(|i| {
            let d = [p.pos[i][0] - com[0], p.pos[i][1] - com[1], p.pos[i][2] - com[2]];
            ((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt(), p.mass[i])
        })
        .collect();
    r.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = [0.0; 5];
    let (mut m, mut k) = (0.0, 0);
    for (ri, mi) in r {
        m += mi;
        while k < 5 && m >= FRACTIONS[k] * mt {
            out[k] = ri;
            k += 1;
        }
    }
    out
}

/// Kinetic energy Σ ½ m v².
pub fn kinetic_energy(p: &Particles) -> f64 {
    (0..p.len()).map(|i| 0.5 * p.mass[i] * (p.vel[i][0].powi(2) + p.vel[i][1].powi(2) + p.vel[i][2].powi(2))).sum()
}

/// Run the problem.
pub fn run(args: &super::ProblemArgs) -> anyhow::Result<Summary> {
    let t0 = std::time::Instant::now();
    let mut cfg = Config::from_str_with(DEFAULTS, "<plummer defaults>", &args.sets)?;
    if let Some(t) = args.t_end {
        cfg.run.t_end = t;
    }
    let n = args.n.unwrap_or(10_000);
    anyhow::ensure!(n >= 2, "plummer needs at least 2 particles (--n)");
    let mut p = plummer_sphere(n, 1.0, 0.0, cfg.run.seed);
    assign_softening(&mut p, &cfg.gravity);
    let solver = solver_from_config(&cfg.gravity, 1.0).context("plummer needs gravity (gravity.solver)")?;
    let name = solver.name();
    let tree = (cfg.gravity.solver == Solver::Tree).then(|| TreeParams::from_config(&cfg.gravity, 1.0));
    let comm = crate::parallel::world();
    let mut bodies = Bodies::new(comm, p, solver, tree);
    log::info!("plummer: N = {n}, {name}{}", if bodies.is_cut() { ", domains cut among the ranks" } else { "" });
    let dt = cfg.timestep.max_dt;
    let steps = (cfg.run.t_end / dt).ceil() as usize;
    let dt = cfg.run.t_end / steps as f64;
    let out_every = ((0.1 / dt).round() as usize).max(1);

    let (mut acc, mut pot) = (Vec::new(), Vec::new());
    let mut interactions = bodies.forces(comm, &mut acc, &mut pot);
    let mut energies = Vec::new();
    let mut lagr = Vec::new();
    let record = |t: f64, p: &Particles, e: &mut Vec<EnergyRow>, l: &mut Vec<(f64, [f64; 5])>| {
        e.push(EnergyRow {
            t,
            kinetic: kinetic_energy(p),
            potential: potential_energy(p, &p.pot),
            ..Default::default()
        });
        l.push((t, lagrangian_radii(p)));
    };
    record(0.0, &bodies.gathered(comm, &acc, &pot), &mut energies, &mut lagr);
    for step in 1..=steps {
        kick_drift(&mut bodies.p, &acc, dt);
        interactions += bodies.forces(comm, &mut acc, &mut pot);
        kick(&mut bodies.p, &acc, 0.5 * dt);
        if step % out_every == 0 || step == steps {
            record(step as f64 * dt, &bodies.gathered(comm, &acc, &pot), &mut energies, &mut lagr);
        }
    }
    let p = bodies.gathered(comm, &acc, &pot);

    std::fs::create_dir_all(&args.out)?;
    write_energies(&args.out, &energies)?;
    write_final_csv(&args.out, &p, &[], 1.0)?;
    let mut csv = String::from("t,r10,r25,r50,r75,r90\n");
    for (t, r) in &lagr {
        let _ = writeln!(csv, "{t},{},{},{},{},{}", r[0], r[1], r[2], r[3], r[4]);
    }
    atomic_write(&args.out.join("lagrangian.csv"), csv.as_bytes())?;
    plot_lagrangian(&args.out.join("lagrangian.png"), &lagr)?;

    let mut summary = Summary { problem: "plummer".into(), n_particles: n, ..Default::default() };
    let mut dev = serde_json::Map::new();
    for (k, f) in FRACTIONS.iter().enumerate() {
        let r0 = lagr[0].1[k];
        let max = lagr.iter().map(|(_, r)| (r[k] / r0 - 1.0).abs()).fold(0.0, f64::max);
        dev.insert(format!("r{:.0}", f * 100.0), max.into());
    }
    let e0 = energies[0].total();
    let drift = energies.iter().map(|e| (e.total() / e0 - 1.0).abs()).fold(0.0, f64::max);
    summary.extra.insert("lagrangian_radius_max_rel_deviation".into(), dev.into());
    summary.extra.insert("energy_max_rel_drift".into(), drift.into());
    summary
        .extra
        .insert("interactions_per_particle_per_step".into(), (interactions as f64 / (n * (steps + 1)) as f64).into());
    summary.extra.insert("solver".into(), name.into());
    Ok(summary.finish(cfg.run.t_end, steps as u64, t0, &args.out)?)
}

fn kick(p: &mut Particles, acc: &[[f64; 3]], dt: f64) {
    for (v, a) in p.vel.iter_mut().zip(acc) {
        for c in 0..3 {
            v[c] += a[c] * dt;
        }
    }
}

/// Half kick with `acc`, then a full drift.
fn kick_drift(p: &mut Particles, acc: &[[f64; 3]], dt: f64) {
    kick(p, acc, 0.5 * dt);
    for (x, v) in p.pos.iter_mut().zip(&p.vel) {
        for c in 0..3 {
            x[c] += v[c] * dt;
        }
    }
}

fn plot_lagrangian(path: &Path, lagr: &[(f64, [f64; 5])]) -> anyhow::Result<()> {
    let series: Vec<(String, Vec<(f64, f64)>)> = FRACTIONS
        .iter()
        .enumerate()
        .map(|(k, f)| (format!("{:.0}% mass", f * 100.0), lagr.iter().map(|(t, r)| (*t, r[k])).collect()))
        .collect();
    crate::gravity::plot::line_plot(path, "Plummer sphere: Lagrangian radii", "t", "r", &series, true)
}
