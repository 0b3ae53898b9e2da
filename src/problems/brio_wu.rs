//! Brio & Wu (1988) MHD shock tube (M-11), and the shared driver of the 1.5D MHD tubes.
//!
//! [0,1], interface 0.5, γ = 2, B_x = 0.75, (ρ, p, B_y) = (1, 1, 1) | (0.125, 0.1, −1), t = 0.1,
//! fields in Heaviside–Lorentz units (magnetic pressure B²/2) as Brio & Wu state them: the input
//! is multiplied by √(4π) into the code's Gaussian field and divided back on output.
//! Equal-mass particles, `--n` in the dense half (400 = the paper's 400 grid points), fixed
//! particles beyond both ends carrying the lattice density (shock_tube::setup).
//!
//! Reference: the finite-volume HLLD solver of [`super::mhd_reference`] at min(10⁴, 25 n) cells.
//! Reported: L1 = mean |q_i − q_ref(x_i)| of ρ, v_x, v_y, B_y, p over the moving particles with
//! x ∈ [0.05, 0.95]; wave positions (equivalent-step position of each wave in a window around
//! it, SPH vs reference, also in units of the local h); the oscillation behind the slow
//! (magnetic) shock (max and RMS |v_y − v_y,ref| on the post-shock plateau); energy conservation.
//!
//! Problem defaults: the Lorentz force eq. (9) as the paper's tests, plus artificial resistivity
//! α_B = 1 (beyond the paper: without it the transverse field is undamped and the light side is
//! very noisy, see docs/validation/mhd.md); viscosity α = 1, β = 2 (Balsara on, though in 1D
//! ∇×v = 0). The paper's own configuration: `--set mhd.resistivity=false`; `--set mhd.force=tensor`,
//! `--set mhd.resistivity=true`, `--set mhd.transverse_viscosity=1`, `--set sph.conductivity=1`,
//! `--set sph.grad_h=true` switch the options on.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::mhd_reference::{self as fv, Flux, Limiter, Profile};
use super::output::Summary;
use super::shock_tube::{l1, plot_panels, setup, Panel, State, Tube, TubeSpec};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::particles::Particles;
use crate::sph::SphParams;
use anyhow::Context;
use std::collections::BTreeMap;
use std::time::Instant;

/// Problem defaults (TOML); `--set` overrides are applied on top.
pub const DEFAULTS: &str = "[run]\nname = \"brio-wu\"\nunits = \"dimensionless\"\ncosmological = false\ndim = 1\n\
t_end = 0.1\n[sph]\ngamma = 2.0\n[mhd]\nforce = \"lorentz\"\nresistivity = true\n[timestep]\nmax_dt = 0.005\n";

/// Default resolution: particles in the dense half (the paper's 400).
pub const DEFAULT_N: usize = 400;

/// A wave whose position is measured: quantity, window.
#[derive(Debug, Clone, Copy)]
pub struct Wave {
    /// Name in summary.json.
    pub name: &'static str,
    /// Which quantity: 0 ρ, 1 v_x, 2 v_y, 3 B_y, 4 p.
    pub q: usize,
    /// Window [lo, hi] holding the wave and nothing else.
    pub lo: f64,
    /// Window end.
    pub hi: f64,
}

/// Everything a 1.5D MHD tube problem needs.
#[derive(Debug, Clone)]
pub struct MhdTube {
    /// Problem name.
    pub name: &'static str,
    /// The Riemann problem (Heaviside–Lorentz units, the FV reference's convention).
    pub tube: fv::Tube,
    /// Simulated domain of the particles (may be wider than the tube, to keep walls away).
    pub domain: (f64, f64),
    /// Particles in the dense half at the paper's spacing 0.5/n is `dense_per_n × n`.
    pub dense_per_n: usize,
    /// Waves to locate.
    pub waves: Vec<Wave>,
    /// Post-shock plateau [lo, hi] where the oscillation is measured.
    pub plateau: (f64, f64),
}

/// The Brio–Wu set-up.
pub fn brio_wu() -> MhdTube {
    MhdTube {
        name: "brio-wu",
        tube: fv::Tube::brio_wu(),
        domain: (0.0, 1.0),
        dense_per_n: 1,
        waves: vec![
            Wave { name: "fast_rarefaction_left", q: 0, lo: 0.25, hi: 0.45 },
            Wave { name: "compound", q: 3, lo: 0.44, hi: 0.52 },
            Wave { name: "contact", q: 0, lo: 0.52, hi: 0.61 },
            Wave { name: "slow_shock", q: 0, lo: 0.61, hi: 0.72 },
            Wave { name: "fast_rarefaction_right", q: 3, lo: 0.78, hi: 0.93 },
        ],
        plateau: (0.67, 0.82),
    }
}

fn quantity(w: &fv::Prim, q: usize) -> f64 {
    [w.rho, w.vx, w.vy, w.by, w.p][q]
}

/// Equivalent-step position of a monotone transition of samples (x sorted) in [lo, hi]:
/// lo + ∫ (q − q_hi)/(q_lo − q_hi) dx, with q_lo, q_hi the values at the window ends.
pub fn step_position(xq: &[(f64, f64)], lo: f64, hi: f64, q_lo: f64, q_hi: f64) -> f64 {
    let pts: Vec<(f64, f64)> = xq.iter().copied().filter(|(x, _)| *x >= lo && *x <= hi).collect();
    if pts.len() < 2 || q_lo == q_hi {
        return f64::NAN;
    }
    let f = |q: f64| (q - q_hi) / (q_lo - q_hi);
    // trapezoid with the window ends pinned to their plateau values
    let mut s = (pts[0].0 - lo) * 1.0;
    for k in 1..pts.len() {
        s += 0.5 * (f(pts[k - 1].1) + f(pts[k].1)) * (pts[k].0 - pts[k - 1].0);
    }
    lo + s
}

/// Run problem `name` with set-up `t` and write the output contract.
pub fn run_tube(t: &MhdTube, args: &ProblemArgs, defaults: &str) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let (cfg, n, t_end) = configure(t, args, defaults)?;
    let par = SphParams::from_config(&cfg.sph, 1);
    let tube = tube_particles(t, n, &par, cfg.sph.gamma);
    let fixed = tube.fixed.clone();
    let n_fixed = fixed.iter().filter(|f| **f).count();
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut integ = Integrator::new(tube.particles, &cfg, None, Boundary::open())?.with_fixed(fixed.clone())?;
    log::info!(
        "{}: {} particles ({} fixed), {}; {}",
        t.name,
        integ.particles().len(),
        n_fixed,
        par.describe(),
        integ.mhd_params().map(|m| m.describe()).unwrap_or_default()
    );
    let rows = super::evolve_and_write(&mut integ, t_end, 20, &args.out, 1.0 / s4pi())?;
    let pressure = integ.pressure();
    let parts = integ.particles();

    // reference
    let cells = (25 * n).min(10_000);
    let reference: Profile = fv::solve(&t.tube, cells, t_end, Flux::Hlld, Limiter::Mc, 0.5)
        .with_context(|| format!("finite-volume reference of {}", t.name))?;
    let end = EndState::new(parts, &pressure, &fixed, reference);
    let mut norms = BTreeMap::new();
    norms.insert("L1".to_string(), end.l1_norms());
    let title = format!("{}, n = {n}, t = {t_end}", t.name);
    plot_panels(&args.out.join("profiles.png"), &title, &end.profile_panels(&t.tube))?;

    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let mut extra = serde_json::Map::new();
    extra.insert("gamma".into(), cfg.sph.gamma.into());
    extra.insert("n_dense".into(), (n * t.dense_per_n).into());
    extra.insert("n_fixed".into(), n_fixed.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert(
        "magnetic_energy_rel_change".into(),
        ((rows[rows.len() - 1].magnetic - rows[0].magnetic) / rows[0].magnetic).into(),
    );
    extra.insert("reference_cells".into(), cells.into());
    extra.insert("waves".into(), end.wave_positions(&t.waves).into());
    extra.insert("oscillation".into(), end.plateau_oscillation(t.plateau).into());
    extra.insert("scheme".into(), par.describe().into());
    extra.insert("mhd_scheme".into(), integ.mhd_params().map(|m| m.describe()).unwrap_or_default().into());
    let summary =
        Summary { problem: t.name.into(), n_particles: parts.len() - n_fixed, norms, extra, ..Default::default() };
    Ok(summary.finish(integ.time(), integ.steps(), start, &args.out)?)
}

/// √(4π): a Heaviside–Lorentz field × √(4π) is the code's Gaussian field.
fn s4pi() -> f64 {
    (4.0 * std::f64::consts::PI).sqrt()
}

/// The configuration (`defaults` + `--set`), dense-half resolution and end time, checked: 1D,
/// the tube's γ, MHD on, n ≥ 16.
fn configure(t: &MhdTube, args: &ProblemArgs, defaults: &str) -> anyhow::Result<(Config, usize, f64)> {
    let cfg = Config::from_str_with(defaults, &format!("<problem {} defaults>", t.name), &args.sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 16, "--n must be at least 16");
    let t_end = args.t_end.unwrap_or(t.tube.t_end);
    anyhow::ensure!(cfg.run.dim == 1, "{} is a 1D problem (run.dim = {})", t.name, cfg.run.dim);
    anyhow::ensure!(
        (cfg.sph.gamma - t.tube.gamma).abs() < 1e-12,
        "{} needs sph.gamma = {} (got {})",
        t.name,
        t.tube.gamma,
        cfg.sph.gamma
    );
    anyhow::ensure!(cfg.mhd.enabled, "{} needs mhd.enabled = true", t.name);
    Ok((cfg, n, t_end))
}

/// The particles of tube `t` (Gaussian field) with `n × dense_per_n` in the dense half; the
/// moving particles start with the lattice density too (setup gives it to the fixed ones;
/// P = (γ−1) u ρ_lattice = P_nominal), so the initial energies include their field energy.
fn tube_particles(t: &MhdTube, n: usize, par: &SphParams, gamma: f64) -> Tube {
    let s4pi = s4pi();
    let st = |w: &fv::Prim| State {
        rho: w.rho,
        v: [w.vx, w.vy, w.vz],
        p: w.p,
        b: [t.tube.bx * s4pi, w.by * s4pi, w.bz * s4pi],
    };
    let (x0, x1) = t.domain;
    let spec = TubeSpec {
        left: st(&t.tube.left),
        right: st(&t.tube.right),
        x0,
        x1,
        xc: t.tube.x_interface,
        n_dense: n * t.dense_per_n,
        n_fixed: 8,
    };
    let mut tube = setup(&spec, par);
    for i in 0..tube.particles.n_gas() {
        if tube.particles.gas.rho[i] <= 0.0 {
            let p_nom = if tube.particles.pos[i][0] < spec.xc { spec.left.p } else { spec.right.p };
            tube.particles.gas.rho[i] = p_nom / ((gamma - 1.0) * tube.particles.gas.u[i]);
        }
    }
    tube
}

/// Names (summary.json) of the compared quantities, in [`quantity`]'s order.
const NAMES: [&str; 5] = ["rho", "vx", "vy", "By", "p"];

/// The particles at t_end next to the finite-volume reference: what the comparisons share.
struct EndState<'a> {
    /// Positions and (ρ, v_x, v_y, B_y, p) of every particle (field in Heaviside–Lorentz units).
    xs: Vec<f64>,
    qs: [Vec<f64>; 5],
    fixed: &'a [bool],
    /// Indices of the moving particles.
    moving: Vec<usize>,
    parts: &'a Particles,
    reference: Profile,
}

impl<'a> EndState<'a> {
    /// The compared quantities of `parts` (with their `pressure`) and the `reference`.
    fn new(parts: &'a Particles, pressure: &[f64], fixed: &'a [bool], reference: Profile) -> Self {
        let xs: Vec<f64> = parts.pos.iter().map(|x| x[0]).collect();
        let g = &parts.gas;
        let qs: [Vec<f64>; 5] = [
            g.rho.clone(),
            parts.vel.iter().map(|v| v[0]).collect(),
            parts.vel.iter().map(|v| v[1]).collect(),
            g.b.iter().map(|b| b[1] / s4pi()).collect(),
            pressure.to_vec(),
        ];
        let moving: Vec<usize> = (0..xs.len()).filter(|&i| !fixed[i]).collect();
        EndState { xs, qs, fixed, moving, parts, reference }
    }

    /// The reference's quantity `k` at `x`.
    fn reference_at(&self, x: f64, k: usize) -> f64 {
        quantity(&self.reference.sample(x), k)
    }

    /// L1 norm of each quantity over the moving particles in [0.05, 0.95].
    fn l1_norms(&self) -> BTreeMap<String, f64> {
        let mut l1n = BTreeMap::new();
        for (k, name) in NAMES.iter().enumerate() {
            l1n.insert(
                name.to_string(),
                l1(&self.xs, &self.qs[k], self.fixed, 0.05, 0.95, |x| self.reference_at(x, k)),
            );
        }
        l1n
    }

    /// The equivalent-step position of each wave in SPH and reference, their offset in units
    /// of the local smoothing length.
    fn wave_positions(&self, waves: &[Wave]) -> serde_json::Map<String, serde_json::Value> {
        let (xs, moving) = (&self.xs, &self.moving);
        let mut out = serde_json::Map::new();
        for w in waves {
            let q_lo = self.reference_at(w.lo, w.q);
            let q_hi = self.reference_at(w.hi, w.q);
            let ref_pts: Vec<(f64, f64)> =
                self.reference.x.iter().zip(&self.reference.w).map(|(x, p)| (*x, quantity(p, w.q))).collect();
            let sph_pts: Vec<(f64, f64)> = moving.iter().map(|&i| (xs[i], self.qs[w.q][i])).collect();
            let xr = step_position(&ref_pts, w.lo, w.hi, q_lo, q_hi);
            let xsph = step_position(&sph_pts, w.lo, w.hi, q_lo, q_hi);
            let near = moving.iter().min_by(|&&i, &&j| (xs[i] - xr).abs().total_cmp(&(xs[j] - xr).abs()));
            let h = near.map(|&i| self.parts.gas.h[i]).unwrap_or(f64::NAN);
            out.insert(
                w.name.into(),
                serde_json::json!({"x_ref": xr, "x_sph": xsph, "dx": xsph - xr, "dx_over_h": (xsph - xr) / h, "h": h}),
            );
        }
        out
    }

    /// Oscillation behind the slow shock: max and rms deviation of each quantity from the
    /// reference on the post-shock `plateau`.
    fn plateau_oscillation(&self, plateau: (f64, f64)) -> serde_json::Map<String, serde_json::Value> {
        let xs = &self.xs;
        let mut osc = serde_json::Map::new();
        let on_plateau: Vec<usize> =
            self.moving.iter().copied().filter(|&i| xs[i] >= plateau.0 && xs[i] <= plateau.1).collect();
        for (k, name) in NAMES.iter().enumerate() {
            let d: Vec<f64> = on_plateau.iter().map(|&i| (self.qs[k][i] - self.reference_at(xs[i], k)).abs()).collect();
            let max = d.iter().copied().fold(0.0, f64::max);
            let rms = (d.iter().map(|x| x * x).sum::<f64>() / d.len().max(1) as f64).sqrt();
            osc.insert(name.to_string(), serde_json::json!({"max": max, "rms": rms}));
        }
        osc
    }

    /// `profiles.png`'s panels: each quantity and B_z of the moving particles inside the tube,
    /// against the reference sampled at 2001 points.
    fn profile_panels(&self, tube: &fv::Tube) -> Vec<Panel> {
        let xs = &self.xs;
        let xr: Vec<f64> = (0..=2000).map(|i| tube.x0 + (tube.x1 - tube.x0) * i as f64 / 2000.0).collect();
        let sel: Vec<usize> = self.moving.iter().copied().filter(|&i| xs[i] >= tube.x0 && xs[i] <= tube.x1).collect();
        let labels = ["density", "velocity x", "velocity y", "B_y", "pressure"];
        (0..5)
            .map(|k| Panel {
                name: labels[k].to_string(),
                points: sel.iter().map(|&i| (xs[i], self.qs[k][i])).collect(),
                reference: xr.iter().map(|&x| (x, self.reference_at(x, k))).collect(),
            })
            .chain(std::iter::once(Panel {
                name: "B_z".into(),
                points: sel.iter().map(|&i| (xs[i], self.parts.gas.b[i][2] / s4pi())).collect(),
                reference: xr.iter().map(|&x| (x, self.reference.sample(x).bz)).collect(),
            }))
            .collect()
    }
}

/// Run Brio–Wu and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    run_tube(&brio_wu(), args, DEFAULTS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_position_of_a_sharp_and_a_linear_step() {
        let sharp: Vec<(f64, f64)> = (0..101).map(|i| (i as f64 / 100.0, if i < 37 { 2.0 } else { 1.0 })).collect();
        assert!((step_position(&sharp, 0.0, 1.0, 2.0, 1.0) - 0.365).abs() < 1e-12);
        let ramp: Vec<(f64, f64)> = (0..101).map(|i| (i as f64 / 100.0, 1.0 - i as f64 / 100.0)).collect();
        assert!((step_position(&ramp, 0.0, 1.0, 1.0, 0.0) - 0.5).abs() < 1e-12);
    }
}
