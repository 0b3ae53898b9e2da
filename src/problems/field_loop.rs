//! Field-loop advection (Gardiner & Stone 2005, §5.1) in 2D: a weak magnetic loop carried by a
//! uniform flow through a periodic box — a test of ∇·B control and of numerical resistivity.
//!
//! Set-up (GS05): box [−1, 1] × [−0.5, 0.5] (here shifted to [0, 2] × [0, 1], loop centred at
//! (1, 0.5)), ρ = 1, P = 1, γ = 5/3, v = (2, 1) (|v| = √5 along the box diagonal), A_z = A₀(R − r)
//! for r < R, A₀ = 10⁻³, R = 0.3 (Heaviside–Lorentz, β = 2P/B² = 2·10⁶; the input is multiplied
//! by √4π into the code's Gaussian field and divided back on output). At t = 1 and t = 2 the loop
//! is back at its start: the exact solution at any t is the initial loop translated by v t.
//! Hexagonal lattice of about `--n` particles per unit length (`--set field_loop.lattice=square`
//! for a square one, which is unstable here), equal masses.
//!
//! The field (problem key `--set field_loop.curl=…`):
//! - `analytic` (default): B = ∇×A sampled at the particles, B = A₀(−y/r, x/r) inside R. The SPH
//!   ∇·B of this field is not zero (the tangential jump at r = R and the centre are under-resolved).
//! - `sph`: B = the SPH curl of A_z, (∂_yA, −∂_xA) with the difference gradient
//!   (1/ρ_a) Σ m_b (A_b − A_a) ∇_aW(h_a). On a uniform lattice (uniform h) the SPH difference
//!   operators are discrete convolutions and commute, so the SPH ∇·B of the start is zero to
//!   rounding (unit test).
//!
//! Kernel: Wendland C2 by default. With the paper's cubic spline the lattice (square or
//! hexagonal, N_ngb = 20 or 32) is unstable: the loop's magnetic forces (δv ~ 10⁻⁶) seed a mode
//! that grows to δv ≈ 0.07, δρ ≈ 2% by t = 2 at n = 32 (measured; it never starts without a
//! seed, and does not with Wendland C2). `--set sph.kernel="cubic-spline"` shows it.
//!
//! Measured per output: E_B(t)/E_B(0), E_ψ/E_B(0) (cleaning energy), and over the loop's
//! particles (|B| ≥ 0.1 B₀) the mean, median and max of h|∇·B|/|B| (SPH ∇·B of the density loop);
//! at the end the L1 error of |B| against the translated exact loop (all particles, in units of
//! B₀) and the total-energy change (`energies.csv`: the `magnetic` column includes E_ψ, the part
//! of the conserved energy that cleaning holds; `summary.json` `series` lists E_B and E_ψ apart).
//! Options to compare: `mhd.cleaning`, `mhd.cleaning_sigma`, `mhd.resistivity`,
//! `mhd.resistivity_signal`; `mhd.enabled = false` is the control (the field is then carried by
//! the particles without induction or forces).
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::output::Summary;
use super::shock_tube::{plot_panels, Panel};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::mhd::divb::particle_stats;
use crate::particles::{Kind, Particles};
use crate::sph::density::{density, DensityInput};
use crate::sph::SphParams;
use crate::tree::Tree;
use anyhow::Context;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::time::Instant;

/// Problem defaults (TOML); `--set` overrides are applied on top.
pub const DEFAULTS: &str = "[run]\nname = \"field-loop\"\nunits = \"dimensionless\"\ncosmological = false\n\
dim = 2\nt_end = 2.0\n[sph]\ngamma = 1.6666666666666667\nkernel = \"wendland-c2\"\n[timestep]\nmax_dt = 0.02\n";

/// Default particles per unit length (box 2 × 1: 2n × n particles).
pub const DEFAULT_N: usize = 32;
/// Vector-potential amplitude A₀ (Heaviside–Lorentz).
pub const A0: f64 = 1e-3;
/// Loop radius.
pub const RADIUS: f64 = 0.3;
/// Advection velocity.
pub const VELOCITY: [f64; 3] = [2.0, 1.0, 0.0];
/// Box size.
pub const BOX: [f64; 3] = [2.0, 1.0, 1.0];
const CENTRE: [f64; 2] = [1.0, 0.5];

/// Particle arrangement.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lattice {
    /// Triangular (hexagonal close-packed): rows of spacing 1/n along x, the row spacing √3/(2n)
    /// adjusted to an even number of rows in the box (by ≤ 3% at n ≥ 16): stable.
    Hexagonal,
    /// Square lattice, spacing 1/n: an SPH equilibrium, but unstable — the loop's tiny magnetic
    /// forces seed a lattice instability (measured, docs/validation/mhd.md).
    Square,
}

/// Problem-local settings (`--set field_loop.KEY=VALUE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Options {
    /// `field_loop.curl`: "analytic" or "sph".
    pub curl: Curl,
    /// `field_loop.lattice`: "hexagonal" or "square".
    pub lattice: Lattice,
}

impl Default for Options {
    fn default() -> Self {
        Self { curl: Curl::Analytic, lattice: Lattice::Hexagonal }
    }
}

/// How the initial field is made from A_z.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Curl {
    /// The analytic curl sampled at the particles.
    Analytic,
    /// The SPH (difference) curl of A_z: discretely divergence-free on the lattice.
    Sph,
}

/// Offset of x from the loop centre moved by `shift`, minimum image in the periodic box.
fn offset(x: [f64; 3], shift: [f64; 2]) -> [f64; 2] {
    let mut d = [0.0; 2];
    for c in 0..2 {
        let mut s = x[c] - CENTRE[c] - shift[c];
        s -= BOX[c] * (s / BOX[c]).round();
        d[c] = s;
    }
    d
}

/// A_z of the loop at x (centre moved by `shift`).
pub fn vector_potential(x: [f64; 3], shift: [f64; 2]) -> f64 {
    let d = offset(x, shift);
    let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if r < RADIUS {
        A0 * (RADIUS - r)
    } else {
        0.0
    }
}

/// The exact field ∇×(A_z ẑ) = (∂_yA, −∂_xA) at x (Heaviside–Lorentz; centre moved by `shift`).
pub fn exact_field(x: [f64; 3], shift: [f64; 2]) -> [f64; 3] {
    let d = offset(x, shift);
    let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
    if r < RADIUS && r > 0.0 {
        [-A0 * d[1] / r, A0 * d[0] / r, 0.0]
    } else {
        [0.0; 3]
    }
}

/// Lattice positions filling the periodic box at about `n` particles per unit length.
pub fn lattice(n: usize, kind: Lattice) -> Vec<[f64; 3]> {
    let mut pos = Vec::new();
    match kind {
        Lattice::Square => {
            let dx = 1.0 / n as f64;
            for i in 0..2 * n {
                for j in 0..n {
                    pos.push([(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0]);
                }
            }
        }
        Lattice::Hexagonal => {
            // rows along x at spacing dx; row spacing √3/2 dx rounded to an even row count in y
            let dx = BOX[0] / (BOX[0] * n as f64).round();
            let rows = (2.0 * (BOX[1] / (0.75f64.sqrt() * dx) / 2.0).round()) as usize;
            let dy = BOX[1] / rows as f64;
            let per_row = (BOX[0] / dx).round() as usize;
            for j in 0..rows {
                let off = if j % 2 == 0 { 0.25 } else { 0.75 };
                for i in 0..per_row {
                    pos.push([(i as f64 + off) * dx, (j as f64 + 0.5) * dy, 0.0]);
                }
            }
        }
    }
    pos
}

/// The lattice set-up with the field made by `o.curl` (Gaussian code units: × √4π).
pub fn setup(n: usize, gamma: f64, o: Options, par: &SphParams) -> Particles {
    let pos = lattice(n, o.lattice);
    let m = BOX[0] * BOX[1] / pos.len() as f64;
    let s4pi = (4.0 * PI).sqrt();
    let mut p = Particles::new(2);
    for (id, x) in pos.into_iter().enumerate() {
        p.push(Kind::Gas, id as u64, m, x, VELOCITY);
        p.gas.u[id] = 1.0 / (gamma - 1.0);
        let b = exact_field(x, [0.0; 2]);
        p.gas.b[id] = [b[0] * s4pi, b[1] * s4pi, 0.0];
    }
    if o.curl == Curl::Sph {
        sph_curl(&mut p, par);
    }
    p
}

/// Replace B by the SPH difference curl of A_z × √4π (density loop for h and ρ first).
fn sph_curl(p: &mut Particles, par: &SphParams) {
    let ng = p.n_gas();
    let boundary = Boundary::periodic(BOX);
    let tree = Tree::build(&p.pos, &vec![0.0; ng], None, boundary);
    let inp = DensityInput { pos: &p.pos, vel: &p.vel, mass: &p.mass, h: &p.gas.h };
    let all: Vec<usize> = (0..ng).collect();
    let dens = density(par, &tree, &inp, &all, 1.0 / (ng as f64).sqrt());
    let a: Vec<f64> = p.pos.iter().map(|x| vector_potential(*x, [0.0; 2])).collect();
    let s4pi = (4.0 * PI).sqrt();
    let mut hits = Vec::new();
    for i in 0..ng {
        let h = dens[i].h;
        tree.within(p.pos[i], 2.0 * h, &mut hits);
        let mut grad = [0.0; 2];
        for hit in &hits {
            if hit.j == i || hit.r <= 0.0 {
                continue;
            }
            let gw = par.kernel.grad(hit.dx, hit.r, h);
            for c in 0..2 {
                grad[c] += p.mass[hit.j] * (a[hit.j] - a[i]) * gw[c];
            }
        }
        let rho = dens[i].rho;
        p.gas.b[i] = [s4pi * grad[1] / rho, -s4pi * grad[0] / rho, 0.0];
        p.gas.h[i] = h;
        p.gas.rho[i] = rho;
    }
}

/// ∇·B and energy measures of the loop at one time.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct LoopStats {
    /// Time.
    pub t: f64,
    /// Magnetic energy Σ (m/ρ) B²/8π.
    pub e_b: f64,
    /// Cleaning energy Σ m ψ̃²/8πρ.
    pub e_psi: f64,
    /// Mean h|∇·B|/|B| over the loop particles (|B| ≥ 0.1 B₀).
    pub mean: f64,
    /// Median h|∇·B|/|B| over the loop particles.
    pub median: f64,
    /// Max h|∇·B|/|B| over the loop particles.
    pub max: f64,
    /// Number of loop particles.
    pub n_loop: usize,
}

/// The measures of [`LoopStats`] for the integrator's current state.
pub fn loop_stats(integ: &Integrator) -> LoopStats {
    let p = integ.particles();
    let b0 = A0 * (4.0 * PI).sqrt();
    let idx: Vec<usize> = (0..p.n_gas())
        .filter(|&i| {
            let b = p.gas.b[i];
            (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt() >= 0.1 * b0
        })
        .collect();
    let s = particle_stats(p, Some(&idx));
    LoopStats {
        t: integ.time(),
        e_b: integ.energies().magnetic,
        e_psi: crate::mhd::cleaning_energy(p),
        mean: s.mean_h_div_b_over_b,
        median: s.h_div_b_over_b[1],
        max: s.max_h_div_b_over_b,
        n_loop: idx.len(),
    }
}

/// Split the problem's own `field_loop.KEY=VALUE` settings off the config overrides.
pub fn split_options(sets: &[String]) -> anyhow::Result<(Options, Vec<String>)> {
    let mut o = Options::default();
    let mut rest = Vec::new();
    for s in sets {
        match s.split_once('=') {
            Some((k, v)) if k.trim().starts_with("field_loop.") => {
                let v = v.trim().trim_matches('"');
                match (k.trim(), v) {
                    ("field_loop.curl", "analytic") => o.curl = Curl::Analytic,
                    ("field_loop.curl", "sph") => o.curl = Curl::Sph,
                    ("field_loop.lattice", "hexagonal") => o.lattice = Lattice::Hexagonal,
                    ("field_loop.lattice", "square") => o.lattice = Lattice::Square,
                    (k, v) => anyhow::bail!(
                        "{k} = {v:?}: field-loop knows field_loop.curl = \"analytic\" | \"sph\" and \
                         field_loop.lattice = \"hexagonal\" | \"square\""
                    ),
                }
            }
            _ => rest.push(s.clone()),
        }
    }
    Ok((o, rest))
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let (opts, sets) = split_options(&args.sets)?;
    let cfg = Config::from_str_with(DEFAULTS, "<problem field-loop defaults>", &sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 8, "--n (particles per unit length) must be at least 8");
    anyhow::ensure!(cfg.run.dim == 2, "field-loop is a 2D problem");
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    let par = SphParams::from_config(&cfg.sph, 2);
    let p = setup(n, cfg.sph.gamma, opts, &par);
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let mut integ = Integrator::new(p, &cfg, None, Boundary::periodic(BOX))?;
    log::info!(
        "field-loop: {} particles, {}; {}",
        integ.particles().len(),
        par.describe(),
        integ.mhd_params().map(|m| m.describe()).unwrap_or_default()
    );
    let n_out = 40;
    // t = 0 statistics need the density loop's ∇·B: take them after a zero-length start
    let mut series = Vec::with_capacity(n_out + 1);
    let mut rows = Vec::with_capacity(n_out + 1);
    for k in 0..=n_out {
        let t = t_end * k as f64 / n_out as f64;
        if k == 0 {
            integ.advance_to(1e-9 * t_end)?;
        } else {
            integ.advance_to(t)?;
        }
        series.push(loop_stats(&integ));
        let mut e = integ.energies();
        e.magnetic += crate::mhd::cleaning_energy(integ.particles());
        rows.push(e);
    }
    let s4pi = (4.0 * PI).sqrt();
    super::output::write_final_csv(&args.out, integ.particles(), &integ.pressure(), 1.0 / s4pi)?;
    super::output::write_energies(&args.out, &rows)?;
    let parts = integ.particles();
    let tf = integ.time();
    let shift = [VELOCITY[0] * tf, VELOCITY[1] * tf];
    let ng = parts.n_gas();
    let babs = |b: [f64; 3]| (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
    let l1_b =
        (0..ng).map(|i| (babs(parts.gas.b[i]) / s4pi - babs(exact_field(parts.pos[i], shift))).abs()).sum::<f64>()
            / (ng as f64 * A0);
    let e_b0 = series[0].e_b;
    let time_mean = |f: &dyn Fn(&LoopStats) -> f64| series.iter().map(f).sum::<f64>() / series.len() as f64;

    // figure: energy and ∇·B over time, |B|(r) at the end
    let rads: Vec<(f64, f64)> = (0..ng)
        .map(|i| {
            let d = offset(parts.pos[i], shift);
            ((d[0] * d[0] + d[1] * d[1]).sqrt(), babs(parts.gas.b[i]) / (s4pi * A0))
        })
        .filter(|(r, _)| *r < 0.5)
        .collect();
    let panels = vec![
        Panel {
            name: "E_B(t)/E_B(0)".into(),
            points: series.iter().map(|s| (s.t, s.e_b / e_b0)).collect(),
            reference: vec![(0.0, 1.0), (t_end, 1.0)],
        },
        Panel {
            name: "mean h|divB|/|B| (loop)".into(),
            points: series.iter().map(|s| (s.t, s.mean)).collect(),
            reference: vec![],
        },
        Panel {
            name: "max h|divB|/|B| (loop)".into(),
            points: series.iter().map(|s| (s.t, s.max)).collect(),
            reference: vec![],
        },
        Panel {
            name: "|B|/A0 vs r at t_end".into(),
            points: rads,
            reference: vec![(0.0, 1.0), (RADIUS, 1.0), (RADIUS, 0.0), (0.5, 0.0)],
        },
    ];
    plot_panels(&args.out.join("field_loop.png"), &format!("field loop, n = {n}, t = {tf}"), &panels)?;

    let mut norms = BTreeMap::new();
    let mut l1 = BTreeMap::new();
    l1.insert("B_abs_over_A0".to_string(), l1_b);
    norms.insert("L1".to_string(), l1);
    let mut extra = serde_json::Map::new();
    let last = series[series.len() - 1];
    extra.insert("n_per_length".into(), n.into());
    extra.insert("curl".into(), format!("{:?}", opts.curl).to_lowercase().into());
    extra.insert("lattice".into(), format!("{:?}", opts.lattice).to_lowercase().into());
    extra.insert("magnetic_energy_ratio".into(), (last.e_b / e_b0).into());
    extra.insert("cleaning_energy_ratio".into(), (last.e_psi / e_b0).into());
    extra.insert("h_div_b_over_b_mean_t0".into(), series[0].mean.into());
    extra.insert("h_div_b_over_b_max_t0".into(), series[0].max.into());
    extra.insert("h_div_b_over_b_mean_end".into(), last.mean.into());
    extra.insert("h_div_b_over_b_max_end".into(), last.max.into());
    extra.insert("h_div_b_over_b_mean_time_avg".into(), time_mean(&|s| s.mean).into());
    extra.insert("h_div_b_over_b_max_time_avg".into(), time_mean(&|s| s.max).into());
    let e0 = rows[0].total();
    extra.insert("energy_rel_change".into(), ((rows[rows.len() - 1].total() - e0) / e0).into());
    extra.insert("series".into(), serde_json::to_value(&series)?);
    extra.insert("scheme".into(), par.describe().into());
    extra.insert("mhd_scheme".into(), integ.mhd_params().map(|m| m.describe()).unwrap_or_default().into());
    let summary = Summary { problem: "field-loop".into(), n_particles: ng, norms, extra, ..Default::default() };
    Ok(summary.finish(tf, integ.steps(), start, &args.out)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SphConfig;

    #[test]
    fn exact_field_is_the_curl_of_the_potential() {
        // central differences of A_z against the closed form, away from r = 0 and r = R
        let e = 1e-6;
        for x in [[1.1, 0.6, 0.0], [0.85, 0.3, 0.0], [1.2, 0.45, 0.0], [1.0 + 2.0 - 0.1, 0.5, 0.0]] {
            let b = exact_field(x, [0.0; 2]);
            let dady = (vector_potential([x[0], x[1] + e, 0.0], [0.0; 2])
                - vector_potential([x[0], x[1] - e, 0.0], [0.0; 2]))
                / (2.0 * e);
            let dadx = (vector_potential([x[0] + e, x[1], 0.0], [0.0; 2])
                - vector_potential([x[0] - e, x[1], 0.0], [0.0; 2]))
                / (2.0 * e);
            assert!((b[0] - dady).abs() < 1e-9 && (b[1] + dadx).abs() < 1e-9, "{x:?}: {b:?}");
        }
        // periodic translation: the loop moved by (2, 1) is the same loop
        assert_eq!(exact_field([1.1, 0.6, 0.0], [2.0, 1.0]), exact_field([1.1, 0.6, 0.0], [0.0; 2]));
    }

    #[test]
    fn sph_curl_start_is_discretely_divergence_free() {
        // the density loop's SPH ∇·B of the SPH-curl start vanishes to rounding on the lattice,
        // while that of the sampled analytic curl does not
        let par = SphParams::from_config(&SphConfig::default(), 2);
        let rel = |curl: Curl| {
            let p = setup(16, 5.0 / 3.0, Options { curl, lattice: Lattice::Hexagonal }, &par);
            let ng = p.n_gas();
            let tree = Tree::build(&p.pos, &vec![0.0; ng], None, Boundary::periodic(BOX));
            let inp = DensityInput { pos: &p.pos, vel: &p.vel, mass: &p.mass, h: &p.gas.h };
            let all: Vec<usize> = (0..ng).collect();
            let hook = crate::mhd::hooks::DivB { b: &p.gas.b[..] };
            let d = crate::sph::density::density_with(&par, &tree, &inp, &hook, &all, 0.1);
            let b0 = A0 * (4.0 * PI).sqrt();
            d.iter().map(|r| r.h * r.extra.abs() / b0).fold(0.0, f64::max)
        };
        let sph = rel(Curl::Sph);
        let analytic = rel(Curl::Analytic);
        assert!(sph < 1e-12, "SPH curl: max h|∇·B|/B₀ = {sph}");
        assert!(analytic > 0.05, "analytic curl: max h|∇·B|/B₀ = {analytic}");
    }

    #[test]
    fn problem_keys_are_split_off() {
        let (o, rest) = split_options(&["field_loop.curl=sph".into(), "mhd.cleaning=true".into()]).unwrap();
        assert_eq!(o, Options { curl: Curl::Sph, lattice: Lattice::Hexagonal });
        assert_eq!(rest, vec!["mhd.cleaning=true".to_string()]);
        assert_eq!(split_options(&["field_loop.lattice=\"square\"".into()]).unwrap().0.lattice, Lattice::Square);
        assert!(split_options(&["field_loop.curl=grid".into()]).is_err());
        assert!(split_options(&["field_loop.radius=1".into()]).is_err());
    }
}
