//! The observers' toy cluster: β-model gas sphere, isothermal, B ∝ n_e^η random field.
use frozenflux::config::Config;
use frozenflux::ic::{self, toy::beta_model_ne};
use frozenflux::units::{cgs, mu_ionised, temperature_k, UnitSystem};
mod results;
use results::{fill, nums, row, Table};

/// The test-summary table of docs/validation/ic.md (`python3 validation/test_tables.py
/// ic_toy_cluster_tests`), written by the test below next to its assertions.
const TABLE: Table = Table {
    name: "ic_toy_cluster_tests",
    columns: &[("check", ""), ("measured", ""), ("tolerance", "")],
    rows: &["fractions", "mass", "temperature", "field", "divergence"],
    notes: "",
};

fn cfg() -> Config {
    let text = include_str!("../examples/dbl99-toy-cluster.toml");
    Config::from_str_with(text, "toy", &["ic.n_high_res=6000".into(), "ic.b_grid=48".into()]).unwrap()
}

#[test]
fn toy_cluster_follows_the_beta_model() {
    let c = cfg();
    let (p, info) = ic::generate(&c).unwrap();
    p.validate().unwrap();
    assert!((info.n_gas as f64 / 6000.0 - 1.0).abs() < 0.05);
    let ic = &c.ic;
    let centre = info.centre;
    let r: Vec<f64> = p.pos.iter().map(|x| (0..3).map(|k| (x[k] - centre[k]).powi(2)).sum::<f64>().sqrt()).collect();
    assert!(r.iter().all(|&v| v <= ic.toy_r_max_kpc * (1.0 + 1e-9)));
    assert!(p.pos.iter().flatten().all(|&v| v > 0.0 && v < info.box_size));
    // Enclosed-mass fraction against the analytic β = 2/3 profile: M(<x) ∝ x − atan x.
    let xm = ic.toy_r_max_kpc / ic.toy_r_core_kpc;
    const TOL_FRACTION: f64 = 0.02;
    const TOL_MASS: f64 = 1e-6;
    const TOL_T: f64 = 1e-12;
    const TOL_FIELD: f64 = 0.25;
    const TOL_DIV: f64 = 1e-12;
    let fracs = [0.1, 0.3, 0.6];
    let (mut gots, mut wants) = (Vec::new(), Vec::new());
    for frac in fracs {
        let rr = frac * ic.toy_r_max_kpc;
        let x = rr / ic.toy_r_core_kpc;
        let want = (x - x.atan()) / (xm - xm.atan());
        let got = r.iter().filter(|&&v| v < rr).count() as f64 / r.len() as f64;
        assert!((got - want).abs() < TOL_FRACTION, "M(<{rr})/M: {got} vs {want}");
        gots.push(got);
        wants.push(want);
    }
    row(
        &TABLE,
        "fractions",
        vec![
            format!(
                "enclosed particle fraction at 0.1, 0.3, 0.6 R_max ({} gas particles) vs (x − atan x)/(x_max − atan x_max), β = {:.4}",
                info.n_gas, ic.toy_beta
            )
            .into(),
            fill(
                "{}, {}, {} (analytic {}, {}, {})",
                &[gots[0], gots[1], gots[2], wants[0], wants[1], wants[2]],
                ".4f",
            ),
            fill("{}", &[TOL_FRACTION], ".3g"),
        ],
    );
    // Total mass = ∫ ρ dV of the model.
    let u = UnitSystem::cluster();
    let rho0 = ic.toy_n_e0 * 2.0 * cgs::M_P / 1.76 / u.density_cgs();
    let m_model = 4.0 * std::f64::consts::PI * rho0 * ic.toy_r_core_kpc.powi(3) * (xm - xm.atan());
    let mass_err = (p.mass.iter().sum::<f64>() / m_model - 1.0).abs();
    assert!(mass_err < TOL_MASS);
    row(
        &TABLE,
        "mass",
        vec![
            "total particle mass vs 4πρ0 r_c³(x_max − atan x_max)".into(),
            fill("relative error {}", &[mass_err], ".1e"),
            fill("{}", &[TOL_MASS], ".0e"),
        ],
    );
    // Isothermal at toy_t_kelvin.
    let t = temperature_k(p.gas.u[0] * u.specific_energy_cgs(), c.sph.gamma, mu_ionised(0.76));
    assert!((t / ic.toy_t_kelvin - 1.0).abs() < TOL_T);
    row(
        &TABLE,
        "temperature",
        vec![
            "temperature from u".into(),
            fill("T/T_requested − 1 = {} (T = {} K)", &[t / ic.toy_t_kelvin - 1.0, ic.toy_t_kelvin], ".1e"),
            fill("{}", &[TOL_T], ".0e"),
        ],
    );
    // B / (n_e/n_e0)^η has the same rms in the core and at large radius (≈ B0, cosmic variance).
    let rms_in = |lo: f64, hi: f64| {
        let (mut s, mut n) = (0.0, 0.0);
        for (i, &ri) in r.iter().enumerate() {
            if ri >= lo && ri < hi {
                let f = (beta_model_ne(ri, ic.toy_n_e0, ic.toy_r_core_kpc, ic.toy_beta) / ic.toy_n_e0).powf(ic.toy_eta);
                s += p.gas.b[i].iter().map(|b| (b / f).powi(2)).sum::<f64>();
                n += 1.0;
            }
        }
        (s / n).sqrt() * u.magnetic_gauss()
    };
    let (core, outer) = (rms_in(0.0, 300.0), rms_in(600.0, 1500.0));
    println!("toy: B0 = {:.3e} G, rms unscaled field core {core:.3e}, outskirts {outer:.3e}", ic.toy_b0_gauss);
    assert!((core / ic.toy_b0_gauss - 1.0).abs() < TOL_FIELD && (outer / ic.toy_b0_gauss - 1.0).abs() < TOL_FIELD);
    row(
        &TABLE,
        "field",
        vec![
            "rms of B/(n_e/n_e0)^η, core (r < 300 kpc) / outskirts (600–1500 kpc)".into(),
            fill("{} / {} G for B0 = {} G", &[core, outer, ic.toy_b0_gauss], ".3g"),
            fill("{}% (cosmic variance of a red spectrum)", &[100.0 * TOL_FIELD], ".3g"),
        ],
    );
    assert!(info.seed.div_b_relative < TOL_DIV);
    row(
        &TABLE,
        "divergence",
        vec![
            format!("seed grid ({}³) max|∇·B|, relative", c.ic.b_grid).into(),
            nums(&[info.seed.div_b_relative], ".1e", ""),
            fill("{}", &[TOL_DIV], ".0e"),
        ],
    );
}

#[test]
fn toy_cluster_bad_keys() {
    let text = include_str!("../examples/dbl99-toy-cluster.toml");
    let c = Config::from_str_with(text, "toy", &["ic.b_lambda_min_kpc=600".into()]).unwrap();
    let m = ic::generate(&c).unwrap_err().to_string();
    assert!(m.contains("ic.b_lambda_min_kpc = 600") && m.contains("below ic.b_lambda_max_kpc"), "{m}");
    let m = Config::from_str_with(text, "toy", &["ic.toy_beta=5".into()]).unwrap_err().to_string();
    assert!(m.contains("ic.toy_beta") && m.contains("[0.1, 3]"), "{m}");
}
