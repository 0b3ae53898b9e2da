//! Halo finder validation: FOF against brute force, SO M200/R200 of a sampled NFW halo.

mod results;
use frozenflux::analysis::halos::{find_halos, fof, fof_brute_force, so_radius};
use frozenflux::units::UnitSystem;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use results::{fill, Table};

fn clustered(n: usize, seed: u64, size: f64) -> Vec<[f64; 3]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<[f64; 3]> = (0..6)
        .map(|_| [rng.random_range(0.0..size), rng.random_range(0.0..size), rng.random_range(0.0..size)])
        .collect();
    (0..n)
        .map(|i| {
            if i % 3 == 0 {
                [rng.random_range(0.0..size), rng.random_range(0.0..size), rng.random_range(0.0..size)]
            } else {
                let c = centres[i % 6];
                let s = 0.02 * size * (1 + i % 4) as f64;
                let mut x = [0.0; 3];
                for k in 0..3 {
                    let g: f64 = rng.sample(rand_distr::StandardNormal);
                    x[k] = (c[k] + s * g).rem_euclid(size);
                }
                x
            }
        })
        .collect()
}

/// The test-summary table of docs/validation/analysis.md (`python3 validation/test_tables.py
/// analysis_halos_tests`): one row per check, written next to its assertion.
const TABLE: Table = Table {
    name: "analysis_halos_tests",
    columns: &[("check", ""), ("set-up", ""), ("measured", ""), ("tolerance", "")],
    rows: &["fof", "nfw_so", "nfw_finder"],
    notes: "",
};

#[test]
fn fof_equals_brute_force() {
    const N: usize = 2500;
    const B: f64 = 0.2;
    let cases = [(1, false), (2, true), (3, true)];
    let mut groups = Vec::new();
    for (seed, periodic) in cases {
        let size = 100.0;
        let pos = clustered(N, seed, size);
        let link = B * size / (N as f64).cbrt();
        let box_size = periodic.then_some(size);
        let a = fof(&pos, link, box_size, 1);
        let b = fof_brute_force(&pos, link, box_size, 1);
        assert_eq!(a, b, "seed {seed} periodic {periodic}");
        assert!(a[0].len() > 20, "the test set must contain real groups");
        assert!(a.len() > 50);
        groups.push(a.len() as f64);
    }
    results::row(
        &TABLE,
        "fof",
        vec![
            "FOF = brute force".into(),
            format!(
                "{N} clustered points (6 Gaussian blobs + uniform background), b = {B} of the mean spacing, \
                 open and periodic boxes, {} seeds",
                cases.len()
            )
            .into(),
            fill("group lists identical (cell-list FOF vs O(N²) union–find; {}, {}, {} groups)", &groups, ".0f"),
            "exact".into(),
        ],
    );
}

/// μ(x) = ln(1+x) − x/(1+x).
fn mu(x: f64) -> f64 {
    (1.0 + x).ln() - x / (1.0 + x)
}

#[test]
fn sampled_nfw_halo_has_its_m200() {
    let u = UnitSystem::cluster();
    let rho_c = u.critical_density(u.hubble_code(0.7));
    let m200 = 1e4; // 1e14 M☉
    let c = 5.0;
    let r200 = (3.0 * m200 / (800.0 * std::f64::consts::PI * rho_c)).cbrt();
    let rs = r200 / c;
    let xmax = 2.0 * c;
    let n = 100_000;
    let mtot = m200 * mu(xmax) / mu(c);
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut pos = Vec::with_capacity(n);
    let offset = [1000.0, 2000.0, 1500.0];
    for _ in 0..n {
        // invert μ(x)/μ(xmax) = U by bisection
        let target = rng.random::<f64>() * mu(xmax);
        let (mut lo, mut hi) = (0.0, xmax);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if mu(mid) < target {
                lo = mid
            } else {
                hi = mid
            }
        }
        let r = 0.5 * (lo + hi) * rs;
        let ct: f64 = rng.random_range(-1.0..1.0);
        let ph: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let st = (1.0 - ct * ct).sqrt();
        pos.push([offset[0] + r * st * ph.cos(), offset[1] + r * st * ph.sin(), offset[2] + r * ct]);
    }
    let mass = vec![mtot / n as f64; n];
    // SO about the true centre
    let (r, m, _) = so_radius(&pos, &mass, offset, 200.0 * rho_c).unwrap();
    println!("NFW SO at true centre: R200 {r:.2} (exact {r200:.2}), M200 {m:.1} (exact {m200})");
    const TOL_M: f64 = 0.02;
    const TOL_R: f64 = 0.01;
    const TOL_CENTRE: f64 = 0.02;
    assert!((m / m200 - 1.0).abs() < TOL_M);
    let setup = format!(
        "{} particles, M200 = {:.0e} M☉, c = {c}, sampled to {} R200, ρ_crit for h = 0.7",
        n,
        m200 * 1e10,
        xmax / c
    );
    results::row(
        &TABLE,
        "nfw_so",
        vec![
            "NFW M200 (SO at the true centre)".into(),
            setup.into(),
            fill(
                "M200 = {} M☉ ({}%), R200 = {} vs {} kpc ({}%)",
                &[m * 1e10, 100.0 * (m / m200 - 1.0), r, r200, 100.0 * (r / r200 - 1.0)],
                ".4g",
            ),
            fill("{}% (M)", &[100.0 * TOL_M], ".3g"),
        ],
    );
    // full finder: FOF + shrinking sphere + SO
    let spacing = (r200 * r200 * r200 * 64.0 / n as f64).cbrt();
    let halos = find_halos(&pos, &mass, n, 0.2 * spacing, None, rho_c, 11);
    let h = &halos[0];
    let off: f64 = (0..3).map(|k| (h.centre[k] - offset[k]).powi(2)).sum::<f64>().sqrt();
    println!("NFW finder: R200 {:.2}, M200 {:.1}, centre offset {off:.2} kpc, {} halos", h.r200, h.m200, halos.len());
    assert!((h.m200 / m200 - 1.0).abs() < TOL_M, "M200 {} vs {m200}", h.m200);
    assert!((h.r200 / r200 - 1.0).abs() < TOL_R);
    assert!(off < TOL_CENTRE * r200);
    results::row(
        &TABLE,
        "nfw_finder",
        vec![
            "NFW M200 (full finder: FOF + shrinking sphere + SO)".into(),
            "same".into(),
            fill(
                "M200 = {} M☉ ({}%), R200 {}%, centre offset {} kpc ({} R200)",
                &[h.m200 * 1e10, 100.0 * (h.m200 / m200 - 1.0), 100.0 * (h.r200 / r200 - 1.0), off, off / r200],
                ".3g",
            ),
            fill("{}% (M), {}% (R), {} R200 (centre)", &[100.0 * TOL_M, 100.0 * TOL_R, TOL_CENTRE], ".3g"),
        ],
    );
}
