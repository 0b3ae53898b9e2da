//! Tree force errors against direct summation (the GRAPE reference) on a uniform sphere and a
//! Plummer sphere: median and 99th percentile of |Δa|/|a| at default settings.
//!
//! `cargo test --release --test gravity_accuracy -- --ignored --nocapture` prints the
//! accuracy/cost curve over the opening parameter rendered in docs/validation/gravity.md
//! (validation/results/gravity_accuracy_*.json).

use frozenflux::config::{GravityConfig, Opening};
use frozenflux::gravity::samples::{plummer_sphere, uniform_sphere};
use frozenflux::gravity::{compute_all, DirectSum, GravitySolver, SofteningKernel, TreeGravity, TreeParams};
use frozenflux::particles::{Kind, Particles};

mod results;

/// Sorted relative errors |a − a_ref| / |a_ref|.
fn rel_errors(a: &[[f64; 3]], r: &[[f64; 3]]) -> Vec<f64> {
    let mut e: Vec<f64> = a
        .iter()
        .zip(r)
        .map(|(x, y)| {
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            d / (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt()
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

fn pct(e: &[f64], q: f64) -> f64 {
    e[((e.len() - 1) as f64 * q).round() as usize]
}

/// (median, p99, interactions per particle) of a tree solver against the reference, with the
/// relative criterion measured on its second call (|a_old| from the first), as in a run.
fn measure(p: &Particles, reference: &[[f64; 3]], params: TreeParams) -> (f64, f64, f64) {
    let (med, p99, _, ipp) = measure_with_max(p, reference, params);
    (med, p99, ipp)
}

/// `measure` and the largest error of the same call.
fn measure_with_max(p: &Particles, reference: &[[f64; 3]], params: TreeParams) -> (f64, f64, f64, f64) {
    let mut t = TreeGravity::new(params);
    let mut a = compute_all(&mut t, p).0;
    if params.opening == Opening::Relative {
        a = compute_all(&mut t, p).0;
    }
    let e = rel_errors(&a, reference);
    (pct(&e, 0.5), pct(&e, 0.99), e[e.len() - 1], t.interactions() as f64 / p.len() as f64)
}

fn defaults() -> TreeParams {
    TreeParams::from_config(&GravityConfig::default(), 1.0)
}

fn samples(n: usize) -> Vec<(&'static str, Particles)> {
    // Softening ~ 1/20 of the mean interparticle distance at the half-mass radius.
    vec![
        ("uniform sphere", uniform_sphere(n, 1.0, 1.0, 0.002, Kind::DarkMatter, 42)),
        ("plummer sphere", plummer_sphere(n, 1.0, 0.002, 43)),
    ]
}

#[test]
fn default_settings_meet_the_error_targets() {
    for (name, p) in samples(10_000) {
        let (reference, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let (med, p99, ipp) = measure(&p, &reference, defaults());
        println!("{name}: median {med:.2e}, p99 {p99:.2e}, {ipp:.0} interactions/particle");
        assert!(med <= 1e-3, "{name}: median {med}");
        assert!(p99 <= 1e-2, "{name}: 99th percentile {p99}");
        // A tree that opened everything would pass trivially: require real savings.
        assert!(ipp < 0.25 * p.len() as f64, "{name}: {ipp} interactions per particle");
    }
}

#[test]
fn geometric_criterion_error_falls_with_theta() {
    let p = plummer_sphere(6000, 1.0, 0.002, 44);
    let (reference, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
    let mut last = f64::INFINITY;
    for theta in [1.0, 0.7, 0.5, 0.3] {
        let (med, p99, _) = measure(&p, &reference, TreeParams { opening: Opening::Geometric, theta, ..defaults() });
        assert!(p99 < last, "θ = {theta}: p99 {p99} not below {last}");
        last = p99;
        // Quadrupole order: median error ~ θ⁴ at most a few 1e-3 for θ = 0.5.
        if theta <= 0.5 {
            assert!(med < 2e-3, "θ = {theta}: median {med}");
        }
    }
}

#[test]
fn spline_kernel_tree_matches_spline_direct() {
    let p = plummer_sphere(6000, 1.0, 0.01, 45);
    let (reference, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Spline), &p);
    let (med, p99, _) = measure(&p, &reference, TreeParams { kernel: SofteningKernel::Spline, ..defaults() });
    assert!(med <= 1e-3 && p99 <= 1e-2, "median {med}, p99 {p99}");
}

#[test]
fn tree_potential_energy_matches_direct() {
    let p = plummer_sphere(8000, 1.0, 0.002, 46);
    let (_, pd) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
    let (_, pt) = compute_all(&mut TreeGravity::new(defaults()), &p);
    let (wd, wt) = (frozenflux::gravity::potential_energy(&p, &pd), frozenflux::gravity::potential_energy(&p, &pt));
    // Plummer sphere: W = −3π/32 ≈ −0.2945 (finite-N and truncation change it by ~1%).
    assert!((wd / (-3.0 * std::f64::consts::PI / 32.0) - 1.0).abs() < 0.03, "W_direct = {wd}");
    assert!((wt / wd - 1.0).abs() < 1e-4, "W_tree = {wt}, W_direct = {wd}");
}

/// The accuracy/cost tables of docs/validation/gravity.md (one per sphere), written to
/// validation/results/gravity_accuracy_{uniform,plummer}.json (printed, not asserted):
/// `cargo test --release --test gravity_accuracy -- --ignored --nocapture`.
#[test]
#[ignore]
fn accuracy_cost_curve() {
    use results::col;
    let n: usize = std::env::var("N").ok().and_then(|s| s.parse().ok()).unwrap_or(20_000);
    for ((name, p), file) in samples(n).into_iter().zip(["gravity_accuracy_uniform", "gravity_accuracy_plummer"]) {
        let (reference, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        println!("\n{name}, N = {n}");
        let mut rows = Vec::new();
        let default_alpha = defaults().err_tol_force_acc;
        let relative = [0.05, 0.02, 0.01, 0.005, 0.0025, 0.001, 0.0005].map(|alpha| {
            let label = if alpha == default_alpha { "relative (default)" } else { "relative" };
            (label, format!("α = {alpha}"), TreeParams { err_tol_force_acc: alpha, ..defaults() })
        });
        let geometric = [1.0, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3].map(|theta| {
            ("geometric", format!("θ = {theta}"), TreeParams { opening: Opening::Geometric, theta, ..defaults() })
        });
        for (criterion, parameter, prm) in relative.into_iter().chain(geometric) {
            let (med, p99, max, ipp) = measure_with_max(&p, &reference, prm);
            println!("| {criterion} | {parameter} | {med:.2e} | {p99:.2e} | {max:.2e} | {ipp:.0} |");
            rows.push(vec![criterion.into(), parameter.into(), med.into(), p99.into(), max.into(), ipp.into()]);
        }
        results::write(
            file,
            "cargo test --release --test gravity_accuracy -- --ignored --nocapture",
            &[
                col("criterion", ""),
                col("parameter", ""),
                col("median", ".2e"),
                col("99th pct", ".2e"),
                col("max", ".2e"),
                col("interactions/particle", ".0f"),
            ],
            rows,
            &format!("{name}, N = {n}; |a_tree − a_direct| / |a_direct| per particle."),
        );
    }
}
