//! Validation of the SPH line-of-sight projection and the RM map (docs/validation/analysis.md).

mod analysis_support;
mod results;
use analysis_support::*;
use frozenflux::analysis::gas::gas_physics;
use frozenflux::analysis::maps;
use frozenflux::analysis::projection::{project, MapGeometry};
use frozenflux::units::{rm_factor_rad_m2, UnitSystem};
use results::{fill, num, Table};

/// The test-summary table of docs/validation/analysis.md (`python3 validation/test_tables.py
/// analysis_projection_tests`): one row per test below, written next to its assertion.
const TABLE: Table = Table {
    name: "analysis_projection_tests",
    columns: &[("check", ""), ("set-up", ""), ("measured", ".2e"), ("tolerance", ".0e")],
    rows: &["mass", "slab", "beta_model", "pixel_size"],
    notes: "",
};

#[test]
fn projection_conserves_mass_to_round_off_at_every_pixel_size() {
    // random positions, smoothing lengths spanning 1e-4 .. 1 of the map: pixels ≪ h and ≫ h
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let n = 3000;
    let pos: Vec<[f64; 3]> = (0..n)
        .map(|_| [rng.random_range(-30.0..30.0), rng.random_range(-30.0..30.0), rng.random_range(-50.0..50.0)])
        .collect();
    let h: Vec<f64> = (0..n).map(|_| 10f64.powf(rng.random_range(-3.0..1.0))).collect();
    let m: Vec<f64> = (0..n).map(|_| rng.random_range(0.5..2.0)).collect();
    let total: f64 = m.iter().sum();
    const TOL: f64 = 1e-12;
    let pixel_counts = [1, 3, 16, 128, 512];
    let mut errors = Vec::new();
    for pixels in pixel_counts {
        let g = MapGeometry::new(2, [0.0; 3], 100.0, pixels);
        let map = project(&g, &pos, &h, &m);
        let rel = (map.integral() - total).abs() / total;
        assert!(rel < TOL, "pixels={pixels}: relative mass error {rel:e}");
        errors.push(rel);
    }
    let list = pixel_counts.map(|p| p.to_string()).join(", ");
    results::row(
        &TABLE,
        "mass",
        vec![
            "Σm conserved".into(),
            format!("{n} particles, h from 10⁻³ to 10 kpc, 100 kpc map, {list} pixels").into(),
            fill(
                "largest relative error over the pixel sizes {}",
                &[errors.iter().cloned().fold(0.0, f64::max)],
                ".1e",
            ),
            num(TOL, ".0e"),
        ],
    );
}

#[test]
fn uniform_slab_gives_812_ne_b_l() {
    // n_e = 1e-3 cm⁻³, B_z = 1 µG, L = 100 kpc along z → RM = 812 · 0.1 = 81.2 rad/m²
    let (ne, b, d) = (1e-3, 1.0, 5.0);
    let p = lattice([-100.0, -100.0, 0.0], [100.0, 100.0, 100.0], d, 1.2, |_| rho_code(ne), |_| [0.0, 0.0, b_code(b)]);
    let g = gas_physics(&p, &UnitSystem::cluster(), 0.76, 5.0 / 3.0);
    let expect = rm_factor_rad_m2() * ne * b * 100.0;
    const TOL: f64 = 0.01;
    let mut worsts = Vec::new();
    for pixels in [256, 64, 8, 2] {
        // pixel 0.4 kpc ≪ h = 6 kpc ... pixel 50 kpc ≫ h
        let geom = MapGeometry::new(2, [0.0, 0.0, 50.0], 100.0, pixels);
        let rm = maps::rotation_measure(&g, &geom);
        let mut worst: f64 = 0.0;
        for v in &rm.data {
            worst = worst.max((v / expect - 1.0).abs());
        }
        assert!(worst < TOL, "pixels={pixels}: worst relative RM error {worst:e} (expect {expect})");
        println!("slab pixels={pixels}: max |RM/812neBL - 1| = {worst:.2e}");
        worsts.push(worst);
    }
    results::row(
        &TABLE,
        "slab",
        vec![
            "uniform slab".into(),
            format!(
                "lattice d = {d} kpc, h = 1.2 d, n_e = {ne} cm⁻³, B_z = {b} µG, L = 100 kpc; central 100 kpc of a 200 kpc slab; \
                 256, 64, 8, 2 px (pixel = h/15 … 8h)"
            )
            .into(),
            fill("max |RM/(812 n_e B L) − 1| = {} (256 px), {} (64 px), {} (8 px), {} (2 px)", &worsts, ".1e"),
            num(TOL, ".0%"),
        ],
    );
}

/// Analytic RM through a β = 2/3 sphere of radius R with uniform B_z:
/// RM(r) = K n0 B · 2 rc²/a · atan(√(R²−r²)/a), a² = rc² + r².
fn beta_rm(r: f64, n0: f64, b: f64, rc: f64, rmax: f64) -> f64 {
    let a = (rc * rc + r * r).sqrt();
    rm_factor_rad_m2() * n0 * b * 2.0 * rc * rc / a * ((rmax * rmax - r * r).max(0.0).sqrt() / a).atan()
}

#[test]
fn beta_model_sphere_gives_analytic_rm_profile() {
    let (n0, b, rc, rmax, d) = (3e-3, 2.0, 100.0, 300.0, 10.0);
    let p = lattice([-rmax; 3], [rmax; 3], d, 1.2, beta_model(n0, rc, 2.0 / 3.0, rmax), |_| [0.0, 0.0, b_code(b)]);
    let g = gas_physics(&p, &UnitSystem::cluster(), 0.76, 5.0 / 3.0);
    let geom = MapGeometry::new(2, [0.0; 3], 2.0 * rmax, 120);
    let rm = maps::rotation_measure(&g, &geom);
    let mut worst: f64 = 0.0;
    for j in 0..120 {
        for i in 0..120 {
            let r = geom.pixel_radius(i, j);
            if r < 0.7 * rmax {
                let e = beta_rm(r, n0, b, rc, rmax);
                worst = worst.max((rm.at(i, j) / e - 1.0).abs());
            }
        }
    }
    println!("beta model: max |RM/RM_analytic - 1| (r < 0.7 R) = {worst:.2e}");
    const TOL: f64 = 0.02;
    assert!(worst < TOL, "worst relative error {worst:e}");
    results::row(
        &TABLE,
        "beta_model",
        vec![
            "β-model sphere, uniform B".into(),
            format!(
                "β = 2/3, r_c = {rc} kpc, R = {rmax} kpc, n0 = {n0}, B_z = {b} µG, lattice d = {d} kpc ({} particles), 120² px; \
                 analytic RM(r) = K n0 B 2r_c²/a · atan(√(R²−r²)/a), a² = r_c²+r²",
                p.len()
            )
            .into(),
            fill("max relative error for r < 0.7 R: {}", &[worst], ".1e"),
            num(TOL, ".0%"),
        ],
    );
}

#[test]
fn maps_are_independent_of_pixel_size() {
    // the coarse map equals the block average of the fine map (pixels ≪ h vs ≫ h)
    let (n0, b, rc, rmax, d) = (3e-3, 2.0, 60.0, 150.0, 10.0);
    let field = random_field(b_code(b), 30.0, 150.0, 40, 3);
    let p = lattice([-rmax; 3], [rmax; 3], d, 1.2, beta_model(n0, rc, 2.0 / 3.0, rmax), field);
    let g = gas_physics(&p, &UnitSystem::cluster(), 0.76, 5.0 / 3.0);
    let fine_n = 240; // pixel 1.25 kpc, h = 12 kpc
    const TOL: f64 = 5e-3;
    let mut worsts = Vec::new();
    for coarse_n in [12, 4] {
        // pixel 25 kpc ≈ 2h, 75 kpc ≫ h
        let fine = maps::rotation_measure(&g, &MapGeometry::new(2, [0.0; 3], 300.0, fine_n));
        let coarse = maps::rotation_measure(&g, &MapGeometry::new(2, [0.0; 3], 300.0, coarse_n));
        let f = fine_n / coarse_n;
        let scale = coarse.data.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let mut worst: f64 = 0.0;
        for jc in 0..coarse_n {
            for ic in 0..coarse_n {
                let mut s = 0.0;
                for j in jc * f..(jc + 1) * f {
                    for i in ic * f..(ic + 1) * f {
                        s += fine.at(i, j);
                    }
                }
                s /= (f * f) as f64;
                worst = worst.max((coarse.at(ic, jc) - s).abs() / scale);
            }
        }
        println!("pixel-size independence {coarse_n} vs {fine_n}: max |Δ|/max|RM| = {worst:.2e}");
        assert!(worst < TOL, "coarse {coarse_n}: {worst:e}");
        worsts.push(worst);
    }
    results::row(
        &TABLE,
        "pixel_size",
        vec![
            "pixel-size independence".into(),
            format!(
                "β-model with a divergence-free random field (40 modes, 30–150 kpc), h = 1.2 d = {} kpc; \
                 {fine_n}² map block-averaged vs 12² (pixel ≈ 2h) and 4² (pixel ≈ 6h) maps",
                1.2 * d
            )
            .into(),
            fill("max |Δ| / max|RM| = {} (12²) and {} (4²)", &worsts, ".1e"),
            num(TOL, ".0e"),
        ],
    );
}

#[test]
fn projection_and_slice_are_bit_identical_for_any_thread_count() {
    let (n0, b, rc, rmax, d) = (3e-3, 2.0, 60.0, 150.0, 15.0);
    let p = lattice(
        [-rmax; 3],
        [rmax; 3],
        d,
        1.2,
        beta_model(n0, rc, 2.0 / 3.0, rmax),
        random_field(b_code(b), 30.0, 150.0, 20, 5),
    );
    let g = gas_physics(&p, &UnitSystem::cluster(), 0.76, 5.0 / 3.0);
    let geom = MapGeometry::new(1, [3.0, -2.0, 1.0], 280.0, 64);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let rm = maps::rotation_measure(&g, &geom);
            let bx: Vec<f64> = g.b_ug.iter().map(|x| x[0]).collect();
            (rm.data, maps::slice_of(&g, &geom, &bx).data)
        })
    };
    let one = run(1);
    for t in [2, 3, 7] {
        assert!(run(t) == one, "{t} threads differ from 1");
    }
}
