//! The zoom IC's displacement field against what Lagrangian perturbation theory and Gaussian
//! statistics require (M-7), with bounds a broken 2LPT or a mis-normalised field would fail:
//! - 2LPT: x = q + D ψ1 + D2 ψ2 with D2 = −(3/7) D² Ω_m^{−1/143}, and peculiar velocity
//!   a H (f1 D ψ1 + f2 D2 ψ2) with f2 = 2 Ω_m^{6/11}. So (i) the 2LPT − 1LPT position difference
//!   Δr = a D2 ψ2 scales as a D² (physical): between z_init = 30 and 60 its rms grows by
//!   (a ratio)(D ratio)², and relative to the 1LPT displacement a D ψ1 by the D ratio; (ii) the velocity difference is
//!   Δv = H Δr (Hubble flow of the shifted position) + f2 H Δr, i.e. exactly (1 + f2) H Δr
//!   particle by particle (3 H Δr in EdS), while the 1LPT peculiar velocity is f1 H × displacement.
//!   The analytic second-order term itself (zero for one plane wave, AB sin kx cos ky/(k1²+k2²)
//!   for two crossed waves) is unit-tested on the field in `src/ic/field.rs`.
//! - σ8 of the realisation against the requested value: the realised σ8² within 4 standard
//!   deviations of cosmic variance (computed mode by mode for the box, each |δ_k|² exponentially
//!   distributed) of the grid expectation, and that within 1% of the request.
#![allow(clippy::needless_range_loop)]
mod results;
use frozenflux::config::Config;
use frozenflux::cosmology::power::{top_hat_window, PowerSpectrum};
use frozenflux::cosmology::Cosmology;
use frozenflux::ic::fft::nh;
use frozenflux::ic::field::Grid;
use frozenflux::ic::{self, IcInfo};
use frozenflux::particles::Particles;

/// A small zoom sphere without boundary shells or seed field, at `z_init`, LPT order `order`,
/// with extra `--set`s.
fn zoom_with(z_init: f64, order: u32, extra: &[&str]) -> (Particles, IcInfo, Config) {
    let mut sets: Vec<String> = [
        "ic.kind=\"zoom\"".to_string(),
        "ic.n_high_res=1500".into(),
        "ic.n_boundary=0".into(),
        "ic.b_kind=\"none\"".into(),
        // the paper's particle mass, highest-peak site: this file tests LPT, not site selection
        "ic.dm_mass_msun=3.2e11".into(),
        "ic.resim_select=\"highest-peak\"".into(),
        format!("cosmology.z_init={z_init}"),
        format!("ic.lpt_order={order}"),
    ]
    .to_vec();
    sets.extend(extra.iter().map(|s| s.to_string()));
    let cfg = Config::from_str_with("", "ic_lpt", &sets).unwrap();
    let (p, info) = ic::generate(&cfg).unwrap();
    (p, info, cfg)
}

fn zoom(z_init: f64, order: u32) -> (Particles, IcInfo, Config) {
    zoom_with(z_init, order, &[])
}

/// Positions relative to the sphere centre (the box is sized from the particles, so the two runs'
/// centres may differ).
fn rel(p: &Particles, info: &IcInfo) -> Vec<[f64; 3]> {
    p.pos.iter().map(|x| [0, 1, 2].map(|c| x[c] - info.centre[c])).collect()
}

struct Lpt {
    /// rms |Δr| of 2LPT − 1LPT [kpc physical].
    d2_rms: f64,
    /// rms 1LPT displacement |r − a q| [kpc physical], from its velocity: v_pec = f1 H × displacement.
    d1_rms: f64,
    /// max over particles of |Δv − (1 + f2) H Δr| / ((1 + f2) H rms|Δr|).
    vel_err: f64,
    /// f2 fitted from Σ Δv·Δr / (H Σ |Δr|²) − 1.
    f2_fit: f64,
    /// f2 = 2 Ω_m(a)^{6/11}, D(a), a and Ω_m(a) of the background.
    f2: f64,
    growth: f64,
    a: f64,
    omega: f64,
}

fn lpt(z_init: f64) -> Lpt {
    let (p1, i1, cfg) = zoom(z_init, 1);
    let (p2, i2, _) = zoom(z_init, 2);
    let (x1, x2) = (rel(&p1, &i1), rel(&p2, &i2));
    let h = i1.hubble_rate.unwrap();
    let cosmo = Cosmology::from_config(&cfg.cosmology).unwrap();
    let a = i1.scale_factor.unwrap();
    let f1 = cosmo.growth_rate(a);
    let f2 = 2.0 * cosmo.omega_m_at(a).powf(6.0 / 11.0);
    let n = p1.len();
    let (mut s_dr2, mut s_dvdr, mut s_d1) = (0.0, 0.0, 0.0);
    let mut dr = vec![[0.0; 3]; n];
    let mut dv = vec![[0.0; 3]; n];
    for i in 0..n {
        for c in 0..3 {
            dr[i][c] = x2[i][c] - x1[i][c];
            dv[i][c] = p2.vel[i][c] - p1.vel[i][c];
            s_dr2 += dr[i][c] * dr[i][c];
            s_dvdr += dv[i][c] * dr[i][c];
            let pec = p1.vel[i][c] - h * x1[i][c];
            s_d1 += (pec / (f1 * h)).powi(2);
        }
    }
    let d2_rms = (s_dr2 / n as f64).sqrt();
    let mut vel_err = 0.0f64;
    for i in 0..n {
        for c in 0..3 {
            vel_err = vel_err.max((dv[i][c] - (1.0 + f2) * h * dr[i][c]).abs() / ((1.0 + f2) * h * d2_rms));
        }
    }
    Lpt {
        d2_rms,
        d1_rms: (s_d1 / n as f64).sqrt(),
        vel_err,
        f2_fit: s_dvdr / (h * s_dr2) - 1.0,
        f2,
        growth: i1.growth_factor.unwrap(),
        a,
        omega: cosmo.omega_m_at(a),
    }
}

#[test]
fn second_order_term_grows_as_d_squared_with_velocity_factor_f2() {
    let (early, late) = (lpt(60.0), lpt(30.0));
    let d_ratio = late.growth / early.growth;
    let r2 = late.d2_rms / early.d2_rms;
    let r_rel = (late.d2_rms / late.d1_rms) / (early.d2_rms / early.d1_rms);
    println!(
        "z = 30: |Δr| rms {:.4e} kpc, 1LPT {:.4e} kpc (ratio {:.4}); z = 60: ratio {:.4}",
        late.d2_rms,
        late.d1_rms,
        late.d2_rms / late.d1_rms,
        early.d2_rms / early.d1_rms
    );
    println!("D(30)/D(60) = {d_ratio:.4}: 2LPT term grew {r2:.4}, relative to the 1LPT displacement {r_rel:.4}");
    println!(
        "velocity: f2 fitted {:.5} / {:.5} vs 2Ω^(6/11) = {:.5}; max per-particle error {:.2e} / {:.2e}",
        late.f2_fit, early.f2_fit, late.f2, late.vel_err, early.vel_err
    );
    // Δr = a·D2·ψ2 (physical) with D2 ∝ D² Ω_m^{−1/143}; the 1LPT displacement is a·D·ψ1, so
    // their ratio scales as D Ω_m^{−1/143}; ψ1, ψ2 are the same fields at both redshifts.
    let omega_f = (late.omega / early.omega).powf(-1.0 / 143.0);
    let want2 = late.a / early.a * d_ratio * d_ratio * omega_f;
    const TOL: f64 = 1e-6;
    assert!((r2 / want2 - 1.0).abs() < TOL, "2LPT term ∝ a D²: grew {r2}, expected {want2}");
    assert!((r_rel / (d_ratio * omega_f) - 1.0).abs() < TOL, "2LPT/1LPT ∝ D: {r_rel} vs {d_ratio}");
    for l in [&early, &late] {
        assert!((l.f2_fit / l.f2 - 1.0).abs() < TOL, "f2 {} vs {}", l.f2_fit, l.f2);
        assert!(l.vel_err < TOL, "per-particle velocity error {}", l.vel_err);
        // size: (3/7) D δ_rms on the grid scale; a few per cent at z = 30, not zero
        assert!(l.d2_rms / l.d1_rms > 1e-3 && l.d2_rms / l.d1_rms < 0.1);
    }
    results::row(
        &results::tables::IC_LPT,
        "lpt2_growth",
        vec![
            "2LPT − 1LPT position difference Δr of the reduced zoom, z_init = 30 vs 60, same seed".into(),
            results::fill(
                "grows as a·D²·Ω_m^{{−1/143}} ({}×); relative to the 1LPT displacement as D ({}×)",
                &[want2, d_ratio * omega_f],
                ".4f",
            ),
            results::fill(
                "{}× and {}× (relative errors {}, {})",
                &[r2, r_rel, (r2 / want2 - 1.0).abs(), (r_rel / (d_ratio * omega_f) - 1.0).abs()],
                ".4g",
            ),
            results::fill("{}", &[TOL], ".0e"),
            "`ic_lpt`".into(),
        ],
    );
    results::row(
        &results::tables::IC_LPT,
        "lpt2_velocity",
        vec![
            "2LPT − 1LPT velocity difference, per particle (z = 30 / 60)".into(),
            results::fill("Δv = (1 + f₂) H Δr, f₂ = 2Ω_m^{{6/11}} (= {} here)", &[late.f2], ".5f"),
            results::fill(
                "fitted f₂ / f₂ − 1 = {} / {}; max per-particle error {} / {}",
                &[late.f2_fit / late.f2 - 1.0, early.f2_fit / early.f2 - 1.0, late.vel_err, early.vel_err],
                ".1e",
            ),
            results::fill("{}", &[TOL], ".0e"),
            "`ic_lpt`".into(),
        ],
    );
}

#[test]
fn sigma8_of_the_realisation_within_cosmic_variance_of_the_request() {
    // the reduced zoom's own box (24 Mpc, 16³) holds only a fifth of σ8: embed it in a 400 Mpc
    // parent grid of 96³, which holds the modes σ8 is made of (k ≈ 0.1–0.4 Mpc⁻¹)
    let (_, info, cfg) = zoom_with(15.0, 1, &["ic.box_mpc=400", "ic.grid=96"]);
    let grid = Grid::new(info.grid.unwrap(), info.box_mpc.unwrap());
    let power = PowerSpectrum::from_config(&cfg.cosmology).unwrap();
    let r8 = 8.0 / cfg.cosmology.hubble;
    // σ² = Σ_half w |δ_k|² W² with |δ_k|² exponential of mean P/V: each half-spectrum mode adds
    // variance 2 w (P W²/V)² (w = 2: independent of its conjugate; w = 1: the pair is in the half)
    let (n, nhz) = (grid.n, nh(grid.n));
    let (mut mean, mut var) = (0.0, 0.0);
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..nhz {
                let m = grid.mode(ix, iy, iz);
                if m == [0, 0, 0] || grid.is_nyquist(m) {
                    continue;
                }
                let k = grid.k_vec(m).iter().map(|c| c * c).sum::<f64>().sqrt();
                let x = power.p(k) * top_hat_window(k * r8).powi(2) / grid.volume();
                mean += grid.weight(iz) * x;
                var += 2.0 * grid.weight(iz) * x * x;
            }
        }
    }
    let (input, measured, expected) =
        (info.sigma8_input.unwrap(), info.sigma8_measured.unwrap(), info.sigma8_grid_expected.unwrap());
    let sd = var.sqrt();
    println!(
        "box {:.1} Mpc, {n}³: σ8 input {input}, grid expectation {expected:.4} (here {:.4}), realised {measured:.4}; \
         cosmic variance of σ8² {:.2}%",
        grid.n as f64 * grid.cell(),
        mean.sqrt(),
        100.0 * sd / mean
    );
    const SIGMAS: f64 = 4.0;
    const TOL_GRID: f64 = 0.01;
    assert!((mean.sqrt() / expected - 1.0).abs() < 1e-6, "grid expectation {expected} vs {}", mean.sqrt());
    assert!((measured * measured - mean).abs() < SIGMAS * sd, "σ8² {} vs {mean} ± {sd}", measured * measured);
    // the box's modes hold σ8 but for k < 2π/L and k > k_Nyquist (docs/validation/ic.md, ic_lpt_tests)
    assert!((expected / input - 1.0).abs() < TOL_GRID, "grid expectation {expected} vs input {input}");
    results::row(
        &results::tables::IC_LPT,
        "sigma8",
        vec![
            format!(
                "σ8 of the zoom's realisation in a {:.0} Mpc, {n}³ parent grid (`ic.box_mpc`, `ic.grid`)",
                grid.n as f64 * grid.cell()
            )
            .into(),
            results::fill(
                "grid expectation {} (input {}); cosmic variance of σ8², mode by mode: σ = {}% of σ8²",
                &[expected, input, 100.0 * sd / mean],
                ".5g",
            ),
            results::fill("realised {} ({}σ)", &[measured, (measured * measured - mean) / sd], ".4f"),
            results::fill(
                "expectation within {}% of the input; realised σ8² within {}σ",
                &[100.0 * TOL_GRID, SIGMAS],
                ".3g",
            ),
            "`ic_lpt`".into(),
        ],
    );
}
