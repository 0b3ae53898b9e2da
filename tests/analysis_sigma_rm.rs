//! σ_RM(r) of the toy cluster (`ic.kind = "toy-cluster"`, β-model + Gaussian random field) against
//! the analytic expectation (Felten 1996; Murgia et al. 2004; Enßlin & Vogt 2003):
//! σ²_RM(r⊥) = K² ⟨B_z²⟩ λ_RM ∫ n_e² dl, with ∫ n_e² dl = n0² r_c √π Γ(3β−½)/Γ(3β) (1+r²/r_c²)^(½−3β)
//! and the RM correlation length λ_RM = (3π/2) ∫ ε(k)/k dk / ∫ ε(k) dk, ε = k² P(k) (η = 0).

use frozenflux::analysis::gas::gas_physics;
use frozenflux::analysis::maps;
use frozenflux::analysis::projection::MapGeometry;
use frozenflux::config::Config;
use frozenflux::units::{rm_factor_rad_m2, UnitSystem};
use statrs::function::gamma::gamma;

mod results;

/// (r, measured σ_RM, analytic σ_RM) in 75 kpc annuli over the three axes, for one realisation
/// of `n` particles with the field on a `grid`³ mesh.
fn run(seed: u64, n: usize, grid: usize) -> Vec<(f64, f64, f64)> {
    let (rc, rmax, n0, b0, beta, lmin, lmax, alpha) = (150.0, 1500.0, 3e-3, 3e-6, 2.0 / 3.0, 150.0, 600.0, -11.0 / 3.0);
    let text = format!(
        "[run]\nseed = {seed}\n[ic]\nkind = \"toy-cluster\"\nn_high_res = {n}\nb_kind = \"chaotic\"\nb_alpha = {alpha}\n\
         b_grid = {grid}\nb_lambda_min_kpc = {lmin}\nb_lambda_max_kpc = {lmax}\ntoy_r_core_kpc = {rc}\ntoy_r_max_kpc = {rmax}\n\
         toy_n_e0 = {n0}\ntoy_b0_gauss = {b0}\ntoy_eta = 0.0\ntoy_beta = {beta}\n"
    );
    let cfg = Config::from_str_with(&text, "sigma_rm.toml", &[]).unwrap();
    let (p, _) = frozenflux::ic::generate(&cfg).unwrap();
    let g = gas_physics(&p, &UnitSystem::cluster(), 0.76, 5.0 / 3.0);
    let c = [1.01 * rmax; 3];
    // realised volume-weighted ⟨B_i²⟩/3 inside r < R/2
    let (mut sv, mut sb) = (0.0, 0.0);
    for j in 0..g.pos.len() {
        let r2: f64 = (0..3).map(|k| (g.pos[j][k] - c[k]).powi(2)).sum();
        if r2 < 0.25 * rmax * rmax {
            sv += g.vol[j];
            sb += g.vol[j] * g.b_ug[j].iter().map(|x| x * x).sum::<f64>() / 3.0;
        }
    }
    let bz2 = sb / sv;
    let (kmin, kmax) = (std::f64::consts::TAU / lmax, std::f64::consts::TAU / lmin);
    let int = |e: f64| (kmax.powf(e + 1.0) - kmin.powf(e + 1.0)) / (e + 1.0);
    let lam = 1.5 * std::f64::consts::PI * int(alpha + 1.0) / int(alpha + 2.0);
    let shape = rc * std::f64::consts::PI.sqrt() * gamma(3.0 * beta - 0.5) / gamma(3.0 * beta);
    let mut out = Vec::new();
    let nb = 8;
    let mut acc = vec![(0.0, 0usize); nb];
    for axis in 0..3 {
        let geom = MapGeometry::new(axis, c, 1200.0, 120);
        let rm = maps::rotation_measure(&g, &geom);
        for j in 0..120 {
            for i in 0..120 {
                let r = geom.pixel_radius(i, j);
                let k = (r / 75.0) as usize;
                if k < nb {
                    acc[k].0 += rm.at(i, j).powi(2);
                    acc[k].1 += 1;
                }
            }
        }
    }
    for (k, a) in acc.iter().enumerate() {
        let r = (k as f64 + 0.5) * 75.0;
        let pred =
            rm_factor_rad_m2() * n0 * (bz2 * lam * shape).sqrt() * (1.0 + r * r / (rc * rc)).powf(0.25 - 1.5 * beta);
        out.push((r, (a.0 / a.1 as f64).sqrt(), pred));
    }
    println!("seed {seed}: λ_RM = {lam:.1} kpc, <B_z²>^½ = {:.3} µG", bz2.sqrt());
    out
}

/// Mean σ_meas/σ_analytic over the annuli outside r_c, where each 75 kpc annulus over 3 axes
/// holds ≳ 10 RM patches (λ_RM ≈ 270 kpc) per realisation.
fn outer_mean(run: &[(f64, f64, f64)]) -> f64 {
    let outer: Vec<f64> = run.iter().filter(|x| x.0 > 150.0).map(|x| x.1 / x.2).collect();
    outer.iter().sum::<f64>() / outer.len() as f64
}

#[test]
fn sigma_rm_profile_small_version() {
    // One realisation at 6·10⁴ particles and a 64³ field grid (seconds). Measured mean ratio over
    // r > r_c: 0.924 (the 3·10⁵-particle, 3-seed run below: 0.942; single seeds there 0.90–0.97).
    // n_e from hydrogen only (14% low) gives 0.80 and fails; so would a wrong RM constant or B
    // component.
    let r = run(1, 60_000, 64);
    let mean = outer_mean(&r);
    for x in &r {
        println!("r = {:6.1} kpc: σ_RM {:8.2} analytic {:8.2} ratio {:.3}", x.0, x.1, x.2, x.1 / x.2);
    }
    println!("mean ratio for r > r_c: {mean:.3}");
    assert!((mean - 1.0).abs() < 0.15, "mean σ_RM ratio {mean}");
}

/// The table of docs/validation/analysis.md, written to validation/results/analysis_sigma_rm.json
/// (≈ 1 min in release, a few in the test profile:
/// `cargo test --test analysis_sigma_rm -- --ignored --nocapture`).
#[test]
#[ignore]
fn sigma_rm_profile_of_toy_cluster_matches_analytic() {
    let runs: Vec<Vec<(f64, f64, f64)>> = [1, 2, 3].iter().map(|&s| run(s, 300_000, 128)).collect();
    let mut rows = Vec::new();
    for k in 0..runs[0].len() {
        let r = runs[0][k].0;
        let ratios: Vec<f64> = runs.iter().map(|x| x[k].1 / x[k].2).collect();
        let mean = ratios.iter().sum::<f64>() / ratios.len() as f64;
        println!("r = {r:6.1} kpc: σ_RM/σ_analytic = {ratios:?} → mean {mean:.3}");
        if r > 150.0 {
            assert!((mean - 1.0).abs() < 0.25, "r = {r}: seed-averaged ratio {mean}");
        }
        let mut row = vec![serde_json::json!(r), serde_json::json!(runs[0][k].2)];
        row.extend(ratios.iter().map(|x| serde_json::json!(x)));
        row.push(serde_json::json!(mean));
        rows.push(row);
    }
    let mean = runs.iter().map(|r| outer_mean(r)).sum::<f64>() / runs.len() as f64;
    println!("mean ratio for r > r_c: {mean:.3}");
    assert!((mean - 1.0).abs() < 0.1, "mean σ_RM ratio {mean}");
    use results::col;
    results::write(
        "analysis_sigma_rm",
        "cargo test --test analysis_sigma_rm -- --ignored --nocapture",
        &[
            col("r [kpc]", ".1f"),
            col("σ_analytic, seed 1 [rad m⁻²]", ".1f"),
            col("σ_meas/σ_analytic seed 1", ".2f"),
            col("seed 2", ".2f"),
            col("seed 3", ".2f"),
            col("seed mean", ".2f"),
        ],
        rows,
        &format!(
            "Mean over r > r_c and 3 seeds: {mean:.3} (asserted: within 10%; each seed-averaged radius within 25%)."
        ),
    );
}
