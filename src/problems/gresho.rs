//! Gresho–Chan (1990) vortex in 2D: a steady, pressure-supported vortex (ρ = 1, γ = 5/3) in a
//! periodic unit box, on a square lattice of `--n` particles per side. Exact solution: the
//! initial state, v_φ(r) = 5r (r < 0.2), 2 − 5r (0.2 ≤ r < 0.4), 0 beyond. It tests what Sod does
//! not: shear flow, angular-momentum transport by the viscosity and the Balsara switch.
//! L1 = mean |v_φ,i − v_φ(r_i)| over particles with r < 0.5 at t (default 1).

#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::output::Summary;
use super::shock_tube::{plot_panels, Panel};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::particles::{Kind, Particles};
use crate::sph::SphParams;
use anyhow::Context;
use std::collections::BTreeMap;
use std::time::Instant;

/// Problem defaults (TOML).
pub const DEFAULTS: &str = "[run]\nname = \"gresho\"\nunits = \"dimensionless\"\ncosmological = false\ndim = 2\n\
t_end = 1.0\n[sph]\ngamma = 1.6666666666666667\n[timestep]\nmax_dt = 0.01\n";

/// Default particles per side.
pub const DEFAULT_N: usize = 50;

/// Exact azimuthal velocity.
pub fn v_phi(r: f64) -> f64 {
    if r < 0.2 {
        5.0 * r
    } else if r < 0.4 {
        2.0 - 5.0 * r
    } else {
        0.0
    }
}

/// Exact pressure.
pub fn pressure(r: f64) -> f64 {
    if r < 0.2 {
        5.0 + 12.5 * r * r
    } else if r < 0.4 {
        9.0 + 12.5 * r * r - 20.0 * r + 4.0 * (5.0 * r).ln()
    } else {
        3.0 + 4.0 * 2f64.ln()
    }
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let cfg = Config::from_str_with(DEFAULTS, "<problem gresho defaults>", &args.sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 8, "--n (particles per side) must be at least 8");
    anyhow::ensure!(cfg.run.dim == 2, "gresho is a 2D problem");
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    let gamma = cfg.sph.gamma;
    let par = SphParams::from_config(&cfg.sph, 2);
    let dx = 1.0 / n as f64;
    let m = dx * dx;
    let mut p = Particles::new(2);
    let mut id = 0u64;
    for i in 0..n {
        for j in 0..n {
            let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0];
            let (ddx, ddy) = (x[0] - 0.5, x[1] - 0.5);
            let r = (ddx * ddx + ddy * ddy).sqrt();
            let vp = v_phi(r);
            let v = if r > 0.0 { [-vp * ddy / r, vp * ddx / r, 0.0] } else { [0.0; 3] };
            p.push(Kind::Gas, id, m, x, v);
            p.gas.u[id as usize] = pressure(r) / ((gamma - 1.0) * 1.0);
            id += 1;
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    log::info!("gresho: {} particles, {}", p.len(), par.describe());
    let mut integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0, 1.0, 1.0]))?;
    let rows = super::evolve_and_write(&mut integ, t_end, 20, &args.out, 1.0)?;
    let pr = integ.pressure();
    let parts = integ.particles();
    let ng = parts.n_gas();
    let mut rs = vec![0.0; ng];
    let mut vps = vec![0.0; ng];
    let (mut l1v, mut cnt) = (0.0, 0usize);
    for i in 0..ng {
        let (ddx, ddy) = (parts.pos[i][0] - 0.5, parts.pos[i][1] - 0.5);
        let r = (ddx * ddx + ddy * ddy).sqrt();
        let v = parts.vel[i];
        rs[i] = r;
        vps[i] = if r > 0.0 { (-v[0] * ddy + v[1] * ddx) / r } else { 0.0 };
        if r < 0.5 {
            l1v += (vps[i] - v_phi(r)).abs();
            cnt += 1;
        }
    }
    let mut norms = BTreeMap::new();
    let mut l1n = BTreeMap::new();
    l1n.insert("vphi".to_string(), l1v / cnt.max(1) as f64);
    norms.insert("L1".to_string(), l1n);
    let rr: Vec<f64> = (0..=500).map(|i| i as f64 * 0.5 / 500.0).collect();
    let sel: Vec<usize> = (0..ng).filter(|&i| rs[i] < 0.5).collect();
    let panels = vec![
        Panel {
            name: "azimuthal velocity".into(),
            points: sel.iter().map(|&i| (rs[i], vps[i])).collect(),
            reference: rr.iter().map(|&r| (r, v_phi(r))).collect(),
        },
        Panel {
            name: "pressure".into(),
            points: sel.iter().map(|&i| (rs[i], pr[i])).collect(),
            reference: rr.iter().map(|&r| (r, pressure(r))).collect(),
        },
    ];
    plot_panels(&args.out.join("profiles.png"), &format!("Gresho vortex, {n}^2, t = {t_end}"), &panels)?;
    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let mut extra = serde_json::Map::new();
    extra.insert("n_per_side".into(), n.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert("scheme".into(), par.describe().into());
    let summary = Summary { problem: "gresho".into(), n_particles: ng, norms, extra, ..Default::default() };
    Ok(summary.finish(integ.time(), integ.steps(), start, &args.out)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gresho_pressure_balances_centrifugal_force() {
        // dP/dr = ρ v_φ²/r
        for i in 1..48 {
            let r = i as f64 * 0.01 + 0.003;
            let e = 1e-6;
            let dpdr = (pressure(r + e) - pressure(r - e)) / (2.0 * e);
            let v = v_phi(r);
            assert!((dpdr - v * v / r).abs() < 1e-5, "r={r}: {dpdr} vs {}", v * v / r);
        }
    }
}
