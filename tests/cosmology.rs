//! The background cosmology and the linear power spectrum against closed forms, an independent
//! growth ODE and hand values: the two check tables of docs/validation/ic.md
//! (`python3 validation/test_tables.py ic_cosmology_tests ic_power_tests`), each row written by
//! the test that asserts it. (The unit tests of `src/cosmology/` check the same relations inside
//! the crate; these use only the public API.)

mod results;

use frozenflux::config::CosmologyConfig;
use frozenflux::cosmology::power::{bbks_transfer, eisenstein_hu, sigma2_tophat, PowerSpectrum, Transfer};
use frozenflux::cosmology::Cosmology;
use frozenflux::units::{cgs, UnitSystem};
use results::{fill, num, row, Table};
use std::f64::consts::PI;

const COSMOLOGY: Table = Table {
    name: "ic_cosmology_tests",
    columns: &[("check", ""), ("reference", ""), ("measured", ""), ("tolerance", "")],
    rows: &["eds", "eds_time", "eds_age", "rho_crit", "lcdm_age", "growth_ode", "growth_known"],
    notes: "Test: `cargo test --test cosmology`.",
};

const POWER: Table = Table {
    name: "ic_power_tests",
    columns: &[("check", ""), ("reference", ""), ("measured", ""), ("tolerance", "")],
    rows: &["white_noise", "k_minus_2", "power_law", "bbks", "eh_vs_bbks", "sigma8"],
    notes: "Test: `cargo test --test cosmology`.",
};

/// |x/y − 1|.
fn rel(x: f64, y: f64) -> f64 {
    (x / y - 1.0).abs()
}

#[test]
fn eds_closed_forms() {
    let c = Cosmology::eds(0.5);
    const TOL: f64 = 1e-11;
    const TOL_F: f64 = 1e-10;
    const TOL_INVERSE: f64 = 1e-12;
    let scale_factors = [1e-3f64, 0.0625, 0.3, 1.0, 2.0];
    let (mut worst, mut worst_f, mut worst_inv) = (0.0f64, 0.0f64, 0.0f64);
    for &a in &scale_factors {
        // H0 t = (2/3) a^{3/2}, D = a, f = 1.
        for e in [rel(c.age_h0(a), 2.0 / 3.0 * a.powf(1.5)), rel(c.growth_eds_norm(a), a), rel(c.growth(a), a)] {
            assert!(e < TOL, "a = {a}: {e:e}");
            worst = worst.max(e);
        }
        let ef = rel(c.growth_rate(a), 1.0);
        assert!(ef < TOL_F, "a = {a}: f − 1 = {ef:e}");
        worst_f = worst_f.max(ef);
        let ei = rel(c.a_of_age_h0(c.age_h0(a)), a);
        assert!(ei < TOL_INVERSE, "a = {a}: a(t(a)) {ei:e}");
        worst_inv = worst_inv.max(ei);
    }
    row(
        &COSMOLOGY,
        "eds",
        vec![
            "EdS H0 t = (2/3)a^{3/2}, D = a, f = 1, a(t(a)) = a (a = 1e-3 … 2)".into(),
            "closed form".into(),
            fill("largest relative error {} (t, D), {} (f), {} (a(t(a)))", &[worst, worst_f, worst_inv], ".1e"),
            fill("{}, {}, {} rel", &[TOL, TOL_F, TOL_INVERSE], ".0e"),
        ],
    );
    // a ∝ t^{2/3}: doubling t multiplies a by 2^{2/3}.
    let u = UnitSystem::cluster();
    let t1 = c.time(0.1, &u);
    let e = rel(c.a_of_time(2.0 * t1, &u), 0.1 * 2f64.powf(2.0 / 3.0));
    const TOL_T: f64 = 1e-12;
    assert!(e < TOL_T, "{e:e}");
    row(
        &COSMOLOGY,
        "eds_time",
        vec![
            "EdS a ∝ t^{2/3}: a(2 t(0.1)) = 0.1·2^{2/3}".into(),
            "closed form".into(),
            fill("relative error {}", &[e], ".1e"),
            num(TOL_T, ".0e"),
        ],
    );
    // Age of EdS with H0 = 50: 2/(3 H0).
    let gyr = 1e9 * cgs::YEAR / u.time_s();
    let age = c.time(1.0, &u) / gyr;
    const REF_AGE: f64 = 13.04; // 2/(3 H0) for H0 = 50 km/s/Mpc, in Gyr (to four digits)
    const TOL_AGE: f64 = 1e-3;
    assert!(rel(age, REF_AGE) < TOL_AGE, "age {age} Gyr");
    row(
        &COSMOLOGY,
        "eds_age",
        vec![
            "EdS age, H0 = 50".into(),
            fill("2/(3H0) = {} Gyr", &[REF_AGE], ".2f"),
            fill("{} Gyr", &[age], ".4f"),
            num(TOL_AGE, ".0e"),
        ],
    );
    // ρ_crit(z) = ρ_crit,0 (1+z)³ in EdS.
    let e = rel(c.rho_crit(15.0, &u), c.rho_crit(0.0, &u) * 16f64.powi(3));
    const TOL_RHO: f64 = 1e-12;
    assert!(e < TOL_RHO, "{e:e}");
    row(
        &COSMOLOGY,
        "rho_crit",
        vec![
            "ρ_crit(z) = ρ_crit,0 (1+z)³ (EdS, z = 15)".into(),
            "closed form".into(),
            fill("relative error {}", &[e], ".1e"),
            num(TOL_RHO, ".0e"),
        ],
    );
}

#[test]
fn flat_lcdm_age_closed_form() {
    let (om, ol) = (0.3f64, 0.7f64);
    let c = Cosmology::new(om, ol, 0.7).unwrap();
    const TOL: f64 = 1e-11;
    let mut worst = 0.0f64;
    for &a in &[0.01f64, 0.2, 0.5, 1.0, 1.5] {
        let exact = 2.0 / (3.0 * ol.sqrt()) * ((ol / om).sqrt() * a.powf(1.5)).asinh();
        for e in [rel(c.age_h0(a), exact), rel(c.a_of_age_h0(exact), a)] {
            assert!(e < TOL, "a = {a}: {e:e}");
            worst = worst.max(e);
        }
    }
    row(
        &COSMOLOGY,
        "lcdm_age",
        vec![
            "flat ΛCDM (0.3, 0.7) t(a) = 2/(3√Ω_Λ) asinh(√(Ω_Λ/Ω_m) a^{3/2}) and its inverse, a = 0.01 … 1.5".into(),
            "closed form".into(),
            fill("largest relative error {}", &[worst], ".1e"),
            num(TOL, ".0e"),
        ],
    );
}

/// Growth ODE D'' + (3/a + E'/E) D' − 3Ω_m/(2a⁵E²) D = 0, integrated by RK4 in ln a from the
/// growing mode D = a at a = 1e-4: an independent check of the Heath integral and of f.
fn growth_ode(c: &Cosmology, a_end: f64) -> (f64, f64) {
    let n = 20000;
    let (x0, x1) = (1e-4f64.ln(), a_end.ln());
    let dx = (x1 - x0) / n as f64;
    // y = (D, dD/dln a); d²D/dlna² = −(2 + dlnE/dlna) D' + 1.5 Ω_m(a) D.
    let rhs = |x: f64, y: [f64; 2]| {
        let a = x.exp();
        [y[1], -(2.0 + c.dlne_dlna(a)) * y[1] + 1.5 * c.omega_m_at(a) * y[0]]
    };
    let mut y = [1e-4, 1e-4];
    let mut x = x0;
    for _ in 0..n {
        let k1 = rhs(x, y);
        let k2 = rhs(x + 0.5 * dx, [y[0] + 0.5 * dx * k1[0], y[1] + 0.5 * dx * k1[1]]);
        let k3 = rhs(x + 0.5 * dx, [y[0] + 0.5 * dx * k2[0], y[1] + 0.5 * dx * k2[1]]);
        let k4 = rhs(x + dx, [y[0] + dx * k3[0], y[1] + dx * k3[1]]);
        for i in 0..2 {
            y[i] += dx / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        x += dx;
    }
    (y[0], y[1] / y[0])
}

#[test]
fn growth_matches_ode_for_lcdm_open_and_closed() {
    const TOL: f64 = 2e-4;
    let models = [(0.3, 0.7), (0.3, 0.0), (1.5, 0.2), (0.25, 0.6)];
    let (mut worst_d, mut worst_f) = (0.0f64, 0.0f64);
    for (om, ol) in models {
        let c = Cosmology::new(om, ol, 0.7).unwrap();
        for &a in &[0.1, 0.5, 1.0] {
            let (d, f) = growth_ode(&c, a);
            let (ed, ef) = (rel(c.growth_eds_norm(a), d), rel(c.growth_rate(a), f));
            assert!(ed < TOL && ef < TOL, "({om}, {ol}), a = {a}: D {ed:e}, f {ef:e}");
            worst_d = worst_d.max(ed);
            worst_f = worst_f.max(ef);
        }
        assert!(rel(c.growth(1.0), 1.0) < 1e-14);
    }
    let list = models.iter().map(|(m, l)| format!("({m},{l})")).collect::<Vec<_>>().join(", ");
    row(
        &COSMOLOGY,
        "growth_ode",
        vec![
            format!("D(a), f(a) for (Ω_m, Ω_Λ) = {list}, a = 0.1, 0.5, 1").into(),
            "RK4 of the growth ODE from a = 1e-4".into(),
            fill("largest relative error {} (D), {} (f)", &[worst_d, worst_f], ".1e"),
            num(TOL, ".0e"),
        ],
    );
    // Known values: flat ΛCDM Ω_m = 0.3 has D(1)/a→0 normalisation 0.779 and f ≈ Ω_m^0.55.
    let c = Cosmology::new(0.3, 0.7, 0.7).unwrap();
    const D1: f64 = 0.779; // literature value (to three digits)
    const TOL_D1: f64 = 2e-3;
    const TOL_F1: f64 = 1e-2;
    let (d1, f1) = (c.growth_eds_norm(1.0), c.growth_rate(1.0));
    assert!(rel(d1, D1) < TOL_D1, "D(1) {d1}");
    assert!(rel(f1, 0.3f64.powf(0.55)) < TOL_F1, "f(1) {f1}");
    row(
        &COSMOLOGY,
        "growth_known",
        vec![
            "flat Ω_m = 0.3: D(1)/a_early, f(1)".into(),
            fill("literature {}; Ω_m^0.55 = {}", &[D1, 0.3f64.powf(0.55)], ".4g"),
            fill("{}, {}", &[d1, f1], ".4f"),
            fill("{}, {}", &[TOL_D1, TOL_F1], ".0e"),
        ],
    );
}

#[test]
fn top_hat_integral_closed_forms() {
    // White noise: σ² = 1/V exactly (Parseval); P ∝ k⁻²: σ² = (1/2π²R)·9π/15. The k⁻² case
    // misses ∫₀^{x0} W² dx ≈ x0 = 1e-5 below the lower limit (5e-6 relative); white noise
    // converges slowly (tail ~ 9/(2x) beyond x = 1e4, ~1e-4 relative after the oscillation average).
    const TOL_WHITE: f64 = 2e-3;
    const TOL_K2: f64 = 1e-5;
    const TOL_SLOPE: f64 = 1e-6;
    let (mut worst_white, mut worst_k2) = (0.0f64, 0.0f64);
    for &r in &[0.5, 8.0, 30.0] {
        let v = 4.0 / 3.0 * PI * r * r * r;
        let ew = rel(sigma2_tophat(|_| 1.0, r), 1.0 / v);
        let ek = rel(sigma2_tophat(|k| k.powi(-2), r), 9.0 * PI / 15.0 / (2.0 * PI * PI * r));
        assert!(ew < TOL_WHITE && ek < TOL_K2, "R = {r}: white {ew:e}, k⁻² {ek:e}");
        worst_white = worst_white.max(ew);
        worst_k2 = worst_k2.max(ek);
    }
    row(
        &POWER,
        "white_noise",
        vec![
            "σ² of white noise P = 1, R = 0.5, 8, 30 Mpc".into(),
            "1/V (Parseval)".into(),
            fill("largest relative error {}", &[worst_white], ".1e"),
            fill("{} (slow oscillatory tail)", &[TOL_WHITE], ".0e"),
        ],
    );
    row(
        &POWER,
        "k_minus_2",
        vec![
            "σ² of P = k⁻², same radii".into(),
            "9π/15 /(2π²R)".into(),
            fill("largest relative error {}", &[worst_k2], ".1e"),
            fill("{} (truncation at x = 1e-5 is 5e-6)", &[TOL_K2], ".0e"),
        ],
    );
    // Power law P ∝ kⁿ: σ ∝ R^{-(n+3)/2}.
    let s1 = sigma2_tophat(|k| k.powf(-1.5), 4.0);
    let s2 = sigma2_tophat(|k| k.powf(-1.5), 8.0);
    let exponent = (s1 / s2).ln() / 2f64.ln() / 2.0;
    assert!(rel(exponent, 0.75) < TOL_SLOPE, "exponent {exponent}");
    row(
        &POWER,
        "power_law",
        vec![
            "power law P ∝ k^{-1.5}: σ ∝ R^{-(n+3)/2}, R = 4 and 8 Mpc".into(),
            "exponent 0.75".into(),
            fill("{} (relative error {})", &[exponent, rel(exponent, 0.75)], ".2g"),
            num(TOL_SLOPE, ".0e"),
        ],
    );
}

#[test]
fn bbks_hand_value() {
    // Hand evaluation at q = 1: ln(3.34)/2.34 · (1+3.89+16.1²+5.46³+6.71⁴)^{-1/4} = 0.07322.
    const HAND: f64 = 0.07322;
    const TOL: f64 = 2e-4;
    let t = bbks_transfer(1.0);
    assert!(rel(t, HAND) < TOL, "T(1) = {t}");
    assert!(rel(bbks_transfer(1e-6), 1.0) < 1e-5);
    row(
        &POWER,
        "bbks",
        vec![
            "BBKS T(q = 1)".into(),
            fill("hand evaluation {}", &[HAND], ".5f"),
            fill("{}", &[t], ".6f"),
            num(TOL, ".0e"),
        ],
    );
}

#[test]
fn eh_no_wiggle_is_close_to_bbks_without_baryons() {
    // EH98 fig. 1/eq. 29: the zero-baryon limit matches BBKS of Γ = Ω_m h over the
    // cluster-relevant range.
    let h = 0.5;
    let eh = PowerSpectrum::unnormalised(eisenstein_hu(1.0, 1e-6, h), 1.0, h);
    let bb = PowerSpectrum::unnormalised(Transfer::Bbks { gamma: 0.5 }, 1.0, h);
    const TOL: f64 = 0.12;
    let mut worst = 0.0f64;
    let ks: Vec<f64> = (0..30).map(|i| 0.005 * 1.25f64.powi(i)).collect();
    for &k in &ks {
        let (a, b) = (eh.transfer_at(k), bb.transfer_at(k));
        assert!(rel(a, b) < TOL, "k = {k}: EH {a} vs BBKS {b}");
        worst = worst.max(rel(a, b));
    }
    row(
        &POWER,
        "eh_vs_bbks",
        vec![
            fill("EH98 no-wiggle (Ω_b → 0) vs BBKS Γ = 0.5, k = {}–{} Mpc⁻¹", &[ks[0], ks[ks.len() - 1]], ".2g"),
            "the zero-baryon limit of EH98 is BBKS with Γ = Ω_m h (EH98 fig. 1)".into(),
            fill("largest |T_EH/T_BBKS − 1| = {}%", &[100.0 * worst], ".2g"),
            fill("{}%", &[100.0 * TOL], ".3g"),
        ],
    );
}

#[test]
fn sigma8_normalisation() {
    let cfg = CosmologyConfig::default();
    let p = PowerSpectrum::from_config(&cfg).unwrap();
    const TOL: f64 = 1e-10;
    let e = rel(p.sigma8(), cfg.sigma8);
    assert!(e < TOL, "σ8 {} vs {}", p.sigma8(), cfg.sigma8);
    row(
        &POWER,
        "sigma8",
        vec![
            "σ8 normalisation (the default BBKS model)".into(),
            fill("σ(8/hubble Mpc) = σ8 = {}", &[cfg.sigma8], ".3g"),
            fill("relative error {}", &[e], ".1e"),
            num(TOL, ".0e"),
        ],
    );
}
