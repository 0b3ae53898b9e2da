//! Sod (1978) shock tube: [0,1], interface 0.5, ρ_L=1, p_L=1, ρ_R=0.125, p_R=0.1, γ=1.4, t=0.2.
//!
//! 1D (default): equal-mass particles, `--n` in the dense half, fixed particles beyond both ends.
//! `--set run.dim=3`: the same tube in 3D, periodic in all directions — x ∈ [0,2) holds the tube
//! and its mirror image (interfaces at 0.5 and 1.5), cross-section a few particle spacings wide,
//! lattices of spacing Δ_L, Δ_R = 2 Δ_L (density ratio 8).
//!
//! Compared with the exact Riemann solution ([`super::riemann_exact`]); L1 = mean |q_i − q_exact|
//! over the particles with x ∈ [0.05, 0.95].
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::output::Summary;
use super::riemann_exact::{Prim, Riemann};
use super::shock_tube::{l1, plot_panels, setup, Panel, State, TubeSpec};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::particles::{Kind, Particles};
use crate::sph::SphParams;
use anyhow::Context;
use std::collections::BTreeMap;
use std::time::Instant;

/// Problem defaults (TOML); `--set` overrides are applied on top.
pub const DEFAULTS: &str = "[run]\nname = \"sod\"\nunits = \"dimensionless\"\ncosmological = false\ndim = 1\n\
t_end = 0.2\n[sph]\ngamma = 1.4\n[timestep]\nmax_dt = 0.01\n";

/// Default resolution: particles in the dense half.
pub const DEFAULT_N: usize = 400;

/// Default resolution of the 3D tube: x-layers in the dense half (8 × 8 particles each).
pub const DEFAULT_N_3D: usize = 100;

/// Build the configuration of the problem from its defaults and the user's overrides.
pub fn config(args: &ProblemArgs) -> anyhow::Result<Config> {
    Ok(Config::from_str_with(DEFAULTS, "<problem sod defaults>", &args.sets)?)
}

/// 3D periodic double tube: returns particles and box.
fn setup_3d(n_dense: usize, gamma: f64) -> (Particles, [f64; 3]) {
    // dense side: n_dense per 0.5 along x → Δ_L = 0.5/n; right Δ_R = 2 Δ_L (ρ ratio 8 in 3D)
    let dl = 0.5 / n_dense as f64;
    let dr = 2.0 * dl;
    let ny = 8usize; // cross-section: 8 × 8 dense cells, 4 × 4 light cells
    let ly = ny as f64 * dl;
    let m = 1.0 * dl * dl * dl;
    let mut p = Particles::new(3);
    let mut id = 0u64;
    let mut push = |p: &mut Particles, x: f64, d: f64, rho: f64, pr: f64| {
        let n = (ly / d).round() as usize;
        for j in 0..n {
            for k in 0..n {
                p.push(Kind::Gas, id, m, [x, (j as f64 + 0.5) * d, (k as f64 + 0.5) * d], [0.0; 3]);
                let i = p.n_gas() - 1;
                p.gas.u[i] = pr / ((gamma - 1.0) * rho);
                id += 1;
            }
        }
    };
    // left (dense) region: [1.5, 2.5) wrapped, i.e. [0, 0.5) ∪ [1.5, 2)
    for i in 0..2 * n_dense {
        let x = (1.5 + (i as f64 + 0.5) * dl) % 2.0;
        push(&mut p, x, dl, 1.0, 1.0);
    }
    let nr = (1.0 / dr).round() as usize;
    for i in 0..nr {
        push(&mut p, 0.5 + (i as f64 + 0.5) * dr, dr, 0.125, 0.1);
    }
    (p, [2.0, ly, ly])
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let cfg = config(args)?;
    let dim = cfg.run.dim;
    let n = args.n.unwrap_or(if dim == 3 { DEFAULT_N_3D } else { DEFAULT_N });
    anyhow::ensure!(n >= 8, "--n must be at least 8");
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    anyhow::ensure!(dim == 1 || dim == 3, "sod runs in 1D or 3D (run.dim = {dim})");
    let gamma = cfg.sph.gamma;
    let par = SphParams::from_config(&cfg.sph, dim);
    let (parts, fixed, boundary) = if dim == 1 {
        let s = |rho, p| State { rho, v: [0.0; 3], p, b: [0.0; 3] };
        let spec =
            TubeSpec { left: s(1.0, 1.0), right: s(0.125, 0.1), x0: 0.0, x1: 1.0, xc: 0.5, n_dense: n, n_fixed: 8 };
        let t = setup(&spec, &par);
        (t.particles, t.fixed, Boundary::open())
    } else {
        let (p, l) = setup_3d(n, gamma);
        let nf = p.len();
        (p, vec![false; nf], Boundary::periodic(l))
    };
    let n_fixed = fixed.iter().filter(|f| **f).count();
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    log::info!("sod {dim}D: {} particles ({} fixed), {}", parts.len(), n_fixed, par.describe());
    let mut integ = Integrator::new(parts, &cfg, None, boundary)?.with_fixed(fixed.clone())?;
    let p0 = integ.momentum();
    let rows = super::evolve_and_write(&mut integ, t_end, 40, &args.out, 1.0)?;
    let p1 = integ.momentum();
    let pressure = integ.pressure();
    let parts = integ.particles();

    let exact = Riemann::solve(Prim { rho: 1.0, v: 0.0, p: 1.0 }, Prim { rho: 0.125, v: 0.0, p: 0.1 }, gamma)
        .context("Sod Riemann problem has no solution")?;
    let sample = |x: f64| exact.sample((x - 0.5) / t_end);
    let xs: Vec<f64> = parts.pos.iter().map(|x| x[0]).collect();
    let vx: Vec<f64> = parts.vel.iter().map(|v| v[0]).collect();
    let rho = &parts.gas.rho;
    let mut norms = BTreeMap::new();
    let mut l1n = BTreeMap::new();
    l1n.insert("rho".to_string(), l1(&xs, rho, &fixed, 0.05, 0.95, |x| sample(x).rho));
    l1n.insert("vx".to_string(), l1(&xs, &vx, &fixed, 0.05, 0.95, |x| sample(x).v));
    l1n.insert("p".to_string(), l1(&xs, &pressure, &fixed, 0.05, 0.95, |x| sample(x).p));
    norms.insert("L1".to_string(), l1n);

    // profiles: in 3D only the particles of the first tube copy, x in [0,1]
    let sel: Vec<usize> = (0..xs.len()).filter(|&i| !fixed[i] && xs[i] <= 1.0).collect();
    let xr: Vec<f64> = (0..=1000).map(|i| i as f64 / 1000.0).collect();
    let mk = |name: &str, q: &dyn Fn(usize) -> f64, r: &dyn Fn(Prim) -> f64| Panel {
        name: name.to_string(),
        points: sel.iter().map(|&i| (xs[i], q(i))).collect(),
        reference: xr.iter().map(|&x| (x, r(sample(x)))).collect(),
    };
    let panels = vec![
        mk("density", &|i| rho[i], &|s| s.rho),
        mk("velocity", &|i| vx[i], &|s| s.v),
        mk("pressure", &|i| pressure[i], &|s| s.p),
        mk("internal energy", &|i| parts.gas.u[i], &|s| s.p / ((gamma - 1.0) * s.rho)),
    ];
    plot_panels(&args.out.join("profiles.png"), &format!("Sod {dim}D, n = {n}, t = {t_end}"), &panels)?;

    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let mut extra = serde_json::Map::new();
    extra.insert("dim".into(), dim.into());
    extra.insert("gamma".into(), gamma.into());
    extra.insert("n_dense".into(), n.into());
    extra.insert("n_fixed".into(), n_fixed.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert("momentum_change".into(), (p1[0] - p0[0]).into());
    extra.insert("scheme".into(), par.describe().into());
    let summary =
        Summary { problem: "sod".into(), n_particles: parts.len() - n_fixed, norms, extra, ..Default::default() };
    Ok(summary.finish(integ.time(), integ.steps(), start, &args.out)?)
}
