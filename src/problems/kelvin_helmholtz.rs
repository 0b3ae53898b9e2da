//! Kelvin–Helmholtz instability in 2D (beyond the paper: shear flows are the paper's field
//! amplifier). Periodic unit square; a dense stripe ρ = 2 (|y − 0.5| < 0.25) moving at v_x = −0.5
//! between ρ = 1 layers at v_x = +0.5, P = 2.5, γ = 5/3; seed v_y = δ sin(4πx) localised at both
//! interfaces. Square lattice of `--n` particles per side, masses ∝ ρ (equal spacing).
//!
//! Measured: the amplitude of the seeded mode, M(t) = 2 |Σ v_y e^{i4πx} w(y)| / Σ w(y) with
//! w = exp(−4π|y − y_interface|) (McNally et al. 2012), and its exponential growth rate from a
//! least-squares fit of ln M over t ∈ [0.1, 0.35], against the linear theory of a sharp
//! interface, σ = k Δv √(ρ₁ρ₂)/(ρ₁+ρ₂) = 5.92.

#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::output::{write_energies, write_final_csv, Summary};
use super::shock_tube::{plot_panels, Panel};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::particles::{Kind, Particles};
use crate::sph::SphParams;
use anyhow::Context;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::time::Instant;

/// Problem defaults (TOML).
pub const DEFAULTS: &str = "[run]\nname = \"kelvin-helmholtz\"\nunits = \"dimensionless\"\ncosmological = false\n\
dim = 2\nt_end = 0.5\n[sph]\ngamma = 1.6666666666666667\n[timestep]\nmax_dt = 0.0125\n";

/// Default particles per side.
pub const DEFAULT_N: usize = 64;

const DELTA: f64 = 0.01;
const K: f64 = 4.0 * PI;

/// Linear growth rate of a sharp shear interface: k Δv √(ρ₁ρ₂)/(ρ₁+ρ₂).
pub fn linear_growth_rate(k: f64, dv: f64, rho1: f64, rho2: f64) -> f64 {
    k * dv * (rho1 * rho2).sqrt() / (rho1 + rho2)
}

/// Amplitude of the seeded mode (McNally et al. 2012).
fn mode_amplitude(p: &Particles) -> f64 {
    let (mut s, mut c, mut d) = (0.0, 0.0, 0.0);
    for i in 0..p.len() {
        let [x, y, _] = p.pos[i];
        let w = if y < 0.5 { (-K * (y - 0.25).abs()).exp() } else { (-K * (y - 0.75).abs()).exp() };
        let vy = p.vel[i][1];
        s += vy * (K * x).sin() * w;
        c += vy * (K * x).cos() * w;
        d += w;
    }
    2.0 * ((s / d).powi(2) + (c / d).powi(2)).sqrt()
}

/// Least-squares slope of ln M against t.
fn fit_rate(ts: &[f64], ms: &[f64], lo: f64, hi: f64) -> f64 {
    let pts: Vec<(f64, f64)> =
        ts.iter().zip(ms).filter(|(t, m)| **t >= lo && **t <= hi && **m > 0.0).map(|(t, m)| (*t, m.ln())).collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), (x, y)| (a + (x - mx) * (y - my), b + (x - mx) * (x - mx)));
    num / den
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let cfg = Config::from_str_with(DEFAULTS, "<problem kelvin-helmholtz defaults>", &args.sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 16 && n.is_multiple_of(4), "--n (particles per side) must be a multiple of 4, at least 16");
    anyhow::ensure!(cfg.run.dim == 2, "kelvin-helmholtz is a 2D problem");
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    let gamma = cfg.sph.gamma;
    let par = SphParams::from_config(&cfg.sph, 2);
    let dx = 1.0 / n as f64;
    let mut p = Particles::new(2);
    let mut id = 0u64;
    for i in 0..n {
        for j in 0..n {
            let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0];
            let inside = (x[1] - 0.5).abs() < 0.25;
            let rho = if inside { 2.0 } else { 1.0 };
            let vx = if inside { -0.5 } else { 0.5 };
            let w = if x[1] < 0.5 { (-K * (x[1] - 0.25).abs()).exp() } else { (-K * (x[1] - 0.75).abs()).exp() };
            let vy = DELTA * (K * x[0]).sin() * w;
            p.push(Kind::Gas, id, rho * dx * dx, x, [vx, vy, 0.0]);
            p.gas.u[id as usize] = 2.5 / ((gamma - 1.0) * rho);
            id += 1;
        }
    }
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    log::info!("kelvin-helmholtz: {} particles, {}", p.len(), par.describe());
    let mut integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0, 1.0, 1.0]))?;
    let mut rows = vec![integ.energies()];
    let mut ts = vec![0.0];
    let mut ms = vec![mode_amplitude(integ.particles())];
    let n_out = 40;
    for k in 1..=n_out {
        let t = t_end * k as f64 / n_out as f64;
        integ.advance_to(t)?;
        rows.push(integ.energies());
        ts.push(t);
        ms.push(mode_amplitude(integ.particles()));
    }
    let pr = integ.pressure();
    let parts = integ.particles();
    write_final_csv(&args.out, parts, &pr, 1.0)?;
    write_energies(&args.out, &rows)?;
    let sigma_lin = linear_growth_rate(K, 1.0, 1.0, 2.0);
    let sigma = fit_rate(&ts, &ms, 0.1, 0.35);
    let m0 = ms[0];
    let panels = vec![
        Panel {
            name: "ln mode amplitude vs t".into(),
            points: ts.iter().zip(&ms).map(|(t, m)| (*t, m.ln())).collect(),
            reference: ts.iter().map(|t| (*t, (m0).ln() + sigma_lin * t)).collect(),
        },
        Panel {
            name: "dense-phase particles (y vs x)".into(),
            points: (0..parts.len())
                .filter(|&i| parts.gas.rho[i] > 1.5)
                .map(|i| (parts.pos[i][0], parts.pos[i][1]))
                .collect(),
            reference: vec![],
        },
    ];
    plot_panels(&args.out.join("growth.png"), &format!("Kelvin-Helmholtz {n}^2"), &panels)?;
    let mut norms = BTreeMap::new();
    let mut g = BTreeMap::new();
    g.insert("sigma".to_string(), sigma);
    g.insert("sigma_linear".to_string(), sigma_lin);
    g.insert("ratio".to_string(), sigma / sigma_lin);
    norms.insert("growth".to_string(), g);
    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let mut extra = serde_json::Map::new();
    extra.insert("n_per_side".into(), n.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert(
        "mode_amplitude".into(),
        serde_json::json!(ts.iter().zip(&ms).map(|(t, m)| [*t, *m]).collect::<Vec<_>>()),
    );
    extra.insert("scheme".into(), par.describe().into());
    let summary =
        Summary { problem: "kelvin-helmholtz".into(), n_particles: parts.len(), norms, extra, ..Default::default() };
    Ok(summary.finish(integ.time(), integ.steps(), start, &args.out)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn growth_rate_formula_and_fit() {
        assert!((linear_growth_rate(4.0 * PI, 1.0, 1.0, 2.0) - 5.9238).abs() < 1e-3);
        let ts: Vec<f64> = (0..20).map(|i| i as f64 * 0.025).collect();
        let ms: Vec<f64> = ts.iter().map(|t| 0.01 * (3.0 * t).exp()).collect();
        assert!((fit_rate(&ts, &ms, 0.1, 0.35) - 3.0).abs() < 1e-12);
    }
}
