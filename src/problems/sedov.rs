//! Sedov–Taylor blast wave in 3D: E = 1 injected (kernel-weighted, into the particles nearest the
//! centre) in a uniform cold medium ρ = 1, γ = 5/3, periodic unit box on a cubic lattice of
//! `--n` particles per side. Compared with the self-similar solution ([`super::sedov_exact`]):
//! shock radius (outer half-maximum of the radially binned density) and the density profile.

use super::output::Summary;
use super::sedov_exact::Sedov;
use super::shock_tube::{plot_panels, Panel};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::kernel::Kernel;
use crate::particles::{Kind, Particles};
use crate::sph::SphParams;
use anyhow::Context;
use std::collections::BTreeMap;
use std::time::Instant;

/// Problem defaults (TOML).
pub const DEFAULTS: &str = "[run]\nname = \"sedov\"\nunits = \"dimensionless\"\ncosmological = false\ndim = 3\n\
t_end = 0.1\n[sph]\ngamma = 1.6666666666666667\n[timestep]\nmax_dt = 0.005\n";

/// Default particles per side.
pub const DEFAULT_N: usize = 24;

/// Blast energy and ambient density and pressure.
const E_BLAST: f64 = 1.0;
const RHO0: f64 = 1.0;
const P0: f64 = 1e-6;

/// Radially binned mean density; returns (r_mid, mean ρ) for non-empty bins.
fn radial_profile(r: &[f64], q: &[f64], dr: f64, rmax: f64) -> Vec<(f64, f64)> {
    let nb = (rmax / dr).ceil() as usize;
    let mut s = vec![0.0; nb];
    let mut c = vec![0usize; nb];
    for (ri, qi) in r.iter().zip(q) {
        let b = (ri / dr) as usize;
        if b < nb {
            s[b] += qi;
            c[b] += 1;
        }
    }
    (0..nb).filter(|&b| c[b] > 0).map(|b| ((b as f64 + 0.5) * dr, s[b] / c[b] as f64)).collect()
}

/// Shock radius from a binned profile: outermost crossing of (ρ_peak + ρ₀)/2 beyond the peak.
pub fn shock_radius_from_profile(prof: &[(f64, f64)], rho0: f64) -> f64 {
    let (ipk, &(_, pk)) = prof.iter().enumerate().max_by(|a, b| a.1 .1.total_cmp(&b.1 .1)).unwrap_or((0, &(0.0, rho0)));
    let half = 0.5 * (pk + rho0);
    for k in ipk..prof.len().saturating_sub(1) {
        let (r0, q0) = prof[k];
        let (r1, q1) = prof[k + 1];
        if q0 >= half && q1 < half {
            return r0 + (q0 - half) / (q0 - q1) * (r1 - r0);
        }
    }
    prof.get(ipk).map(|p| p.0).unwrap_or(0.0)
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let cfg = Config::from_str_with(DEFAULTS, "<problem sedov defaults>", &args.sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 8, "--n (particles per side) must be at least 8");
    anyhow::ensure!(cfg.run.dim == 3, "sedov is a 3D problem");
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    let gamma = cfg.sph.gamma;
    let par = SphParams::from_config(&cfg.sph, 3);
    let dx = 1.0 / n as f64;
    let m = RHO0 * dx * dx * dx;
    let mut p = Particles::new(3);
    let u0 = P0 / ((gamma - 1.0) * RHO0);
    let c = [0.5; 3];
    // kernel-weighted energy injection over the particles within 2h₀ of the centre
    let h0 = 0.5 * (par.n_target / par.kernel.unit_ball()).cbrt() * dx;
    let k = Kernel::new(par.kernel.kind, 3);
    let mut weights = Vec::new();
    let mut id = 0u64;
    for i in 0..n {
        for j in 0..n {
            for l in 0..n {
                let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, (l as f64 + 0.5) * dx];
                p.push(Kind::Gas, id, m, x, [0.0; 3]);
                let r = ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2)).sqrt();
                weights.push(k.w(r, h0));
                id += 1;
            }
        }
    }
    let wsum: f64 = weights.iter().sum();
    for (i, w) in weights.iter().enumerate() {
        p.gas.u[i] = u0 + E_BLAST * w / (wsum * m);
    }
    drop(weights); // 8 bytes per particle, not needed during the run
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    log::info!("sedov: {} particles, {}", p.len(), par.describe());
    let integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0; 3]))?;
    let mut integ = super::on_domains(integ, &cfg, None)?;
    let p0 = integ.momentum();
    let rows = super::evolve_and_write(&mut integ, t_end, 20, &args.out, 1.0)?;
    let p1 = integ.momentum();
    // cut: the particles are gathered onto rank 0, which analyses and reports; the other
    // ranks end with a bare summary (not written: only rank 0 writes)
    let Some(parts) = integ.whole_on_root() else {
        let bare = Summary { problem: "sedov".into(), ..Default::default() };
        return Ok(bare.finish(integ.time(), integ.steps(), start, &args.out)?);
    };
    let pressure = integ.pressure_of(&parts);

    let exact = Sedov::new(gamma);
    let r_exact = exact.shock_radius(E_BLAST, RHO0, t_end);
    let ng = parts.n_gas();
    let mut rs = Vec::with_capacity(ng);
    let mut vr = Vec::with_capacity(ng);
    for i in 0..ng {
        let d = [parts.pos[i][0] - c[0], parts.pos[i][1] - c[1], parts.pos[i][2] - c[2]];
        let r = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let v = parts.vel[i];
        rs.push(r);
        vr.push(if r > 0.0 { (v[0] * d[0] + v[1] * d[1] + v[2] * d[2]) / r } else { 0.0 });
    }
    let rho = &parts.gas.rho;
    let prof = radial_profile(&rs, rho, 0.5 * dx, 0.6);
    let r_sim = shock_radius_from_profile(&prof, RHO0);
    let r_err = (r_sim - r_exact) / r_exact;
    let (mut l1r, mut nl) = (0.0, 0usize);
    for i in 0..ng {
        if rs[i] < 1.2 * r_exact {
            l1r += (rho[i] - exact.sample(E_BLAST, RHO0, t_end, rs[i]).0).abs();
            nl += 1;
        }
    }
    let mut norms = BTreeMap::new();
    let mut l1n = BTreeMap::new();
    l1n.insert("rho".to_string(), l1r / nl.max(1) as f64);
    norms.insert("L1".to_string(), l1n);

    // (the tabulated solution is inaccurate for ξ < 0.02, where ρ → 0 and c² → ∞; not plotted)
    let rr: Vec<f64> = (10..=500).map(|i| i as f64 * 0.5 / 500.0).collect();
    let stride = (ng / 20000).max(1);
    let mk = |name: &str, q: &dyn Fn(usize) -> f64, ex: &dyn Fn((f64, f64, f64)) -> f64| Panel {
        name: name.to_string(),
        points: (0..ng).step_by(stride).filter(|&i| rs[i] < 0.5).map(|i| (rs[i], q(i))).collect(),
        reference: rr.iter().map(|&r| (r, ex(exact.sample(E_BLAST, RHO0, t_end, r)))).collect(),
    };
    let panels = vec![
        mk("density", &|i| rho[i], &|s| s.0),
        mk("radial velocity", &|i| vr[i], &|s| s.1),
        mk("pressure", &|i| pressure[i], &|s| s.2),
        Panel {
            name: "binned density".into(),
            points: prof.clone(),
            reference: rr.iter().map(|&r| (r, exact.sample(E_BLAST, RHO0, t_end, r).0)).collect(),
        },
    ];
    plot_panels(&args.out.join("profiles.png"), &format!("Sedov 3D, {n}^3, t = {t_end}"), &panels)?;

    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let mut extra = serde_json::Map::new();
    extra.insert("n_per_side".into(), n.into());
    extra.insert("gamma".into(), gamma.into());
    extra.insert("shock_radius".into(), r_sim.into());
    extra.insert("shock_radius_exact".into(), r_exact.into());
    extra.insert("shock_radius_rel_error".into(), r_err.into());
    extra.insert("xi0".into(), exact.xi0.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert(
        "momentum_change".into(),
        (p1[0].abs() + p1[1].abs() + p1[2].abs() - p0.iter().map(|v| v.abs()).sum::<f64>()).into(),
    );
    extra.insert("scheme".into(), par.describe().into());
    let summary = Summary { problem: "sedov".into(), n_particles: ng, norms, extra, ..Default::default() };
    Ok(summary.finish(integ.time(), integ.steps(), start, &args.out)?)
}
