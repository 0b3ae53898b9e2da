//! Gaussian random fields (M-7) and seed magnetic fields (M-9): measured spectra against the
//! input within cosmic variance, σ8 of a realisation, ∇·B, slope, ⟨B²⟩, thread independence.

mod results;
use results::{fill, num, nums, row, Table};

/// The test-summary tables of docs/validation/ic.md (`python3 validation/test_tables.py
/// ic_gaussian_field_tests ic_seed_field_tests ic_chaotic_seed_tests`): each row is written by the
/// test that asserts it, next to its assertion.
const GAUSSIAN: Table = Table {
    name: "ic_gaussian_field_tests",
    columns: &[("check", ""), ("measured", ""), ("tolerance", ""), ("test (`cargo test --test ic_field`)", "")],
    rows: &["power", "sigma8", "threads"],
    notes: "",
};
const SEED: Table = Table {
    name: "ic_seed_field_tests",
    columns: &[("check", ""), ("measured", ""), ("tolerance", ".0e")],
    rows: &["divergence", "slope", "energy", "band"],
    notes: "Test: `cargo test --test ic_field chaotic_seed_field_is_solenoidal -- --nocapture`.",
};
const CHAOTIC: Table = Table {
    name: "ic_chaotic_seed_tests",
    columns: &[("check", ""), ("measured", ""), ("asserted", "")],
    rows: &["slope", "outside", "divergence", "kept", "kept_coarse", "rms", "sph_div_b", "refusals"],
    notes: "",
};

use frozenflux::config::CosmologyConfig;
use frozenflux::cosmology::power::{top_hat_window, PowerSpectrum};
use frozenflux::ic::fft::{nh, C64};
use frozenflux::ic::field::{self, Grid};

fn cdm() -> PowerSpectrum {
    PowerSpectrum::from_config(&CosmologyConfig::default()).unwrap()
}

/// Bin-averaged input spectrum over exactly the modes `measure_power` counts.
fn expected_bins(grid: &Grid, p: impl Fn(f64) -> f64, nbins: usize) -> Vec<f64> {
    let n = grid.n;
    let mut exact = vec![C64::new(0.0, 0.0); n * n * nh(n)];
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..nh(n) {
                let k = grid.k_vec(grid.mode(ix, iy, iz));
                let kk = (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt();
                exact[(ix * n + iy) * nh(n) + iz].re = (p(kk) / grid.volume()).sqrt();
            }
        }
    }
    field::measure_power(&exact, grid, nbins).iter().map(|b| b.p).collect()
}

#[test]
fn measured_power_matches_input_within_cosmic_variance() {
    let grid = Grid::new(64, 200.0); // comoving Mpc
    let ps = cdm();
    let spec = field::gaussian_scalar_spectrum(&grid, 42, |k| ps.p(k), 0.0, f64::INFINITY);
    // Go through real space and back: the measurement sees what the particles see.
    let real = field::to_real(spec, &grid);
    let meas = field::measure_power(&field::to_spectrum(&real, &grid), &grid, 40);
    let exp = expected_bins(&grid, |k| ps.p(k), 40);
    let (mut chi2, mut nb, mut worst) = (0.0, 0, 0.0f64);
    const SIGMAS: f64 = 5.0;
    const CHI2: (f64, f64) = (0.6, 1.5);
    const WORST: f64 = 0.1;
    let mut worst_sigmas = 0.0f64;
    for (b, e) in meas.iter().zip(&exp) {
        // modes counts both members of each ±k pair: independent complex modes = modes/2,
        // each |δ_k|² exponential ⇒ relative σ = sqrt(2/modes).
        let sig = (2.0 / b.modes).sqrt();
        let dev = b.p / e - 1.0;
        assert!(dev.abs() < SIGMAS * sig, "k = {:.3}: measured/input − 1 = {dev:.4} > 5σ = {:.4}", b.k, SIGMAS * sig);
        worst_sigmas = worst_sigmas.max(dev.abs() / sig);
        chi2 += (dev / sig).powi(2);
        nb += 1;
        if b.modes >= 1000.0 {
            worst = worst.max(dev.abs());
        }
    }
    let red = chi2 / nb as f64;
    println!("P(k): {nb} bins, reduced chi2 = {red:.3}, max |dev| in bins with >= 1000 modes = {worst:.4}");
    assert!(red > CHI2.0 && red < CHI2.1, "reduced chi² {red}");
    assert!(worst < WORST, "well-sampled bins deviate by {worst}");
    row(
        &GAUSSIAN,
        "power",
        vec![
            format!(
                "P(k) of a {}³, {} Mpc BBKS realisation vs bin-averaged input (through real space and back), {nb} bins",
                grid.n,
                grid.box_size
            )
            .into(),
            fill(
                "largest bin deviation {} σ_cv (σ_cv = √(2/modes)); reduced χ² = {}; max deviation in bins with ≥ 1000 modes {}%",
                &[worst_sigmas, red, 100.0 * worst],
                ".2f",
            ),
            fill("every bin < {} σ_cv; χ² in {}–{}; < {}%", &[SIGMAS, CHI2.0, CHI2.1, 100.0 * WORST], ".3g"),
            "`measured_power -- --nocapture`".into(),
        ],
    );
}

#[test]
fn sigma8_of_a_realisation_matches_the_grid_expectation() {
    // σ8 is set by k ~ 0.1–0.4 Mpc⁻¹: a 400 Mpc box with 128³ cells holds those modes.
    let grid = Grid::new(96, 400.0);
    let ps = cdm();
    let r8 = 8.0 / 0.5;
    let spec = field::gaussian_scalar_spectrum(&grid, 3, |k| ps.p(k), 0.0, f64::INFINITY);
    let measured = field::sigma2_tophat_of_spectrum(&spec, &grid, r8).sqrt();
    let expected =
        field::expected_mean_square(&grid, |k| ps.p(k) * top_hat_window(k * r8).powi(2), 0.0, f64::INFINITY).sqrt();
    println!("sigma8: input 1.2, grid expectation {expected:.4}, realised {measured:.4}");
    // The grid misses k < 2π/400 and k > k_Nyquist: expectation within 3 % of the continuum σ8.
    const TOL: f64 = 0.03;
    let input = CosmologyConfig::default().sigma8;
    assert!((expected / input - 1.0).abs() < TOL, "{expected}");
    assert!((measured / expected - 1.0).abs() < TOL, "{measured} vs {expected}");
    row(
        &GAUSSIAN,
        "sigma8",
        vec![
            format!("σ8 of a {}³, {} Mpc realisation", grid.n, grid.box_size).into(),
            fill("grid expectation {}, realised {} (input {})", &[expected, measured, input], ".5g"),
            fill("{}% (expectation vs input, realised vs expectation)", &[100.0 * TOL], ".3g"),
            "`sigma8 -- --nocapture`".into(),
        ],
    );
}

#[test]
fn fields_are_independent_of_thread_count() {
    let grid = Grid::new(32, 50.0);
    let ps = cdm();
    let make = |threads: usize| {
        rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
            let spec = field::gaussian_scalar_spectrum(&grid, 11, |k| ps.p(k), 0.0, f64::INFINITY);
            let psi = field::zeldovich_displacement(&spec, &grid);
            let b = field::divergence_free_field(&grid, 5, |k| k.powf(5.0 / 3.0), 0.0, f64::INFINITY, Some(1.0));
            (psi, b)
        })
    };
    assert!(make(1) == make(3), "different results with 1 and 3 threads");
    row(
        &GAUSSIAN,
        "threads",
        vec![
            "same seed, 1 vs 3 threads (density spectrum, Zel'dovich field, seed field)".into(),
            "bit-identical".into(),
            "exact".into(),
            "`threads`".into(),
        ],
    );
}

#[test]
fn chaotic_seed_field_is_solenoidal_with_the_right_slope_and_energy() {
    let grid = Grid::new(64, 1000.0); // physical kpc
    let alpha = 5.0 / 3.0;
    let rms = 2.56e-7;
    let b = field::divergence_free_field(&grid, 99, |k| k.powf(alpha), 0.0, f64::INFINITY, Some(rms));
    // ⟨B²⟩ of the realisation vs the requested value: spectrum-based normalisation, so this checks
    // the factors of the Hermitian half spectrum and the transverse projection.
    let ms = field::mean_square(&b);
    println!("<B^2>/target = {:.5}", ms / (rms * rms));
    const TOL_ENERGY: f64 = 0.01;
    const TOL_DIV: f64 = 1e-12;
    const TOL_SLOPE: f64 = 0.05;
    const TOL_OUTSIDE: f64 = 1e-25;
    assert!((ms / (rms * rms) - 1.0).abs() < TOL_ENERGY, "{}", ms / (rms * rms));
    // Spectral divergence at round-off.
    let (div, grad) = field::spectral_divergence(&b, &grid);
    println!("max|div B| / rms|grad B| = {:.3e}", div / grad);
    assert!(div / grad < TOL_DIV, "{}", div / grad);
    row(
        &SEED,
        "divergence",
        vec![
            format!("spectral ∇·B on a {}³ grid: max|∇·B| / rms|∇B|", grid.n).into(),
            fill("{}", &[div / grad], ".1e"),
            num(TOL_DIV, ".0e"),
        ],
    );
    row(
        &SEED,
        "energy",
        vec![
            format!("realised grid ⟨B²⟩ / requested (α = 5/3, {}³)", grid.n).into(),
            fill("{}", &[ms / (rms * rms)], ".5f"),
            num(TOL_ENERGY, ".0%"),
        ],
    );
    // Measured slope of P_B(k) = Σ_c |B_c,k|² V over the resolved range.
    let bins: Vec<Vec<field::PowerBin>> =
        (0..3).map(|c| field::measure_power(&field::to_spectrum(&b[c], &grid), &grid, 60)).collect();
    let total: Vec<field::PowerBin> = (0..bins[0].len())
        .map(|i| field::PowerBin {
            k: bins[0][i].k,
            p: bins[0][i].p + bins[1][i].p + bins[2][i].p,
            modes: bins[0][i].modes,
        })
        .collect();
    let slope = field::log_slope(&total, 3.0 * grid.k_fund(), grid.k_nyquist());
    println!("measured slope {slope:.4} (input {alpha:.4})");
    assert!((slope - alpha).abs() < TOL_SLOPE, "slope {slope}");
    row(
        &SEED,
        "slope",
        vec![
            "measured slope of P_B(k), 3k_f … k_Ny, α = 5/3".into(),
            fill("{}", &[slope], ".4f"),
            fill("±{}", &[TOL_SLOPE], ".3g"),
        ],
    );
    // Band limits are honoured: no power outside [k_min, k_max].
    let (kmin, kmax) = (5.0 * grid.k_fund(), 15.0 * grid.k_fund());
    let band = field::divergence_free_field(&grid, 1, |k| k.powf(-11.0 / 3.0), kmin, kmax, Some(1.0));
    let pb = field::measure_power(&field::to_spectrum(&band[0], &grid), &grid, 40);
    let mut outside = 0.0f64;
    for bin in &pb {
        if bin.k < kmin - grid.k_fund() || bin.k > kmax + grid.k_fund() {
            assert!(bin.p < TOL_OUTSIDE, "power {} at k = {}", bin.p, bin.k);
            outside = outside.max(bin.p);
        }
    }
    row(
        &SEED,
        "band",
        vec![
            "band limits (5–15 k_f, α = −11/3, unit rms): largest shell power outside [k_min, k_max]".into(),
            fill("{}", &[outside], ".1e"),
            fill("< {}", &[TOL_OUTSIDE], ".0e"),
        ],
    );
}

#[test]
fn sampling_the_field_at_nodes_returns_grid_values() {
    let grid = Grid::new(16, 16.0);
    let b = field::divergence_free_field(&grid, 2, |k| k.powi(-2), 0.0, f64::INFINITY, Some(1.0));
    let pos = vec![[3.0, 5.0, 7.0], [15.0, 0.0, 2.0]];
    let s = field::sample_vector(&b, &grid, &pos);
    let idx = |x: [f64; 3]| ((x[0] as usize * 16) + x[1] as usize) * 16 + x[2] as usize;
    for (p, v) in pos.iter().zip(&s) {
        for c in 0..3 {
            assert!((v[c] - b[c][idx(*p)]).abs() < 1e-14);
        }
    }
}

/// Cost of a density field + Zel'dovich displacements (4 FFTs) on 128³ and 256³ grids: the
/// table of docs/performance/ic.md, written to validation/results/ic_field_timing.json.
/// `cargo test --test ic_field timing -- --ignored --nocapture`
#[test]
#[ignore]
fn timing_128_and_256() {
    let ps = cdm();
    let mut rows = Vec::new();
    for n in [128, 256] {
        let grid = Grid::new(n, 2.0 * n as f64);
        let t0 = std::time::Instant::now();
        let spec = field::gaussian_scalar_spectrum(&grid, 1, |k| ps.p(k), 0.0, f64::INFINITY);
        let t1 = t0.elapsed().as_secs_f64();
        let psi = field::zeldovich_displacement(&spec, &grid);
        let t2 = t0.elapsed().as_secs_f64();
        let b = field::divergence_free_field(&grid, 2, |k| k.powf(5.0 / 3.0), 0.0, f64::INFINITY, Some(1.0));
        let t3 = t0.elapsed().as_secs_f64();
        // peak resident set so far (kB), from /proc (Linux)
        let hwm_kb = std::fs::read_to_string("/proc/self/status")
            .ok()
            .and_then(|s| s.lines().find(|l| l.starts_with("VmHWM")).map(|l| l.to_string()))
            .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse::<f64>().ok()));
        println!(
            "n = {n}: spectrum {t1:.2} s, + Zel'dovich (3 c2r) {:.2} s, + seed field (3 c2r) {:.2} s; VmHWM {hwm_kb:?} kB; {}",
            t2 - t1,
            t3 - t2,
            psi[0].len() + b[0].len()
        );
        rows.push(vec![
            format!("{n}³").into(),
            t1.into(),
            (t2 - t1).into(),
            (t3 - t2).into(),
            hwm_kb.map(|kb| kb * 1024.0 / 1e9).into(),
        ]);
    }
    use results::col;
    results::write(
        "ic_field_timing",
        "cargo test --test ic_field timing -- --ignored --nocapture",
        &[
            col("grid", ""),
            col("Gaussian density spectrum [s]", ".2f"),
            col("+ Zel'dovich displacements (3 c2r) [s]", ".2f"),
            col("+ divergence-free seed field (3 c2r + spectrum) [s]", ".2f"),
            col("peak RSS (VmHWM) [GB]", ".2f"),
        ],
        rows,
        &format!(
            "Test profile (opt-level 2), {} rayon threads; wall time of each step on its own (not cumulative). \
             Shared machine: two long physics runs occupied both cores, so the times are upper bounds.",
            rayon::current_num_threads()
        ),
    );
}

// ---------------------------------------------------------------------------------------------
// The chaotic seed of the zoom ICs (issue 11 item 3): band-limited to what the particles resolve.

use frozenflux::config::{Config, IcConfig};
use frozenflux::ic::{self, seed};

/// Power of every grid mode of a vector field: (|k|, Σ_c |B_c,k|² with the ±k multiplicity).
fn mode_powers(b: &[Vec<f64>; 3], grid: &Grid) -> Vec<(f64, f64)> {
    let s: Vec<Vec<C64>> = (0..3).map(|c| field::to_spectrum(&b[c], grid)).collect();
    let (n, nhz) = (grid.n, nh(grid.n));
    let mut out = Vec::with_capacity(s[0].len());
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..nhz {
                let k = grid.k_vec(grid.mode(ix, iy, iz));
                let j = (ix * n + iy) * nhz + iz;
                let p = grid.weight(iz) * (0..3).map(|c| s[c][j].norm_sqr()).sum::<f64>();
                out.push(((k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt(), p));
            }
        }
    }
    out
}

/// Shell-binned total power Σ_c P_c of a vector field (the project's estimator, per component).
fn total_power(b: &[Vec<f64>; 3], grid: &Grid) -> Vec<field::PowerBin> {
    let nb = grid.n;
    let per: Vec<Vec<field::PowerBin>> =
        (0..3).map(|c| field::measure_power(&field::to_spectrum(&b[c], grid), grid, nb)).collect();
    (0..per[0].len())
        .map(|i| field::PowerBin { k: per[0][i].k, p: per[0][i].p + per[1][i].p + per[2][i].p, modes: per[0][i].modes })
        .collect()
}

#[test]
fn chaotic_seed_spectrum_follows_alpha_inside_the_band_and_vanishes_outside() {
    // 128³ over 1280 kpc, gas spacing 20 kpc: λ_min = 4 spacings = 80 kpc = 8 cells (k_max = 16 k_f);
    // λ_max = 1280/3 kpc (k_min = 3 k_f).
    let (side, spacing) = (1280.0, 20.0);
    const TOL_SLOPE: f64 = 0.2;
    const TOL_OUTSIDE: f64 = 1e-20;
    const TOL_DIV: f64 = 1e-12;
    let alphas = [5.0 / 3.0, -11.0 / 3.0];
    let (mut slopes, mut outsides, mut divs) = (Vec::new(), Vec::new(), Vec::new());
    for alpha in alphas {
        let ic = IcConfig { b_grid: 128, b_alpha: alpha, b_lambda_max_kpc: side / 3.0, ..IcConfig::default() };
        let band = seed::resolved_band(&ic, spacing, side).unwrap();
        assert!((band.lambda_min() - 80.0).abs() < 1e-9 && (band.lambda_max() - side / 3.0).abs() < 1e-9);
        let b = seed::Chaotic { band, alpha, seed: 17, rms: 1.0 }.grid_field();
        let grid = band.grid;
        // Outside the band: round-off only.
        let modes = mode_powers(&b, &grid);
        let total: f64 = modes.iter().map(|m| m.1).sum();
        let outside: f64 = modes
            .iter()
            .filter(|(k, _)| *k < band.k_min * (1.0 - 1e-9) || *k > band.k_max * (1.0 + 1e-9))
            .map(|m| m.1)
            .sum();
        // Inside: the fitted slope of the shell-averaged power over the bins wholly inside the band.
        let kf = grid.k_fund();
        let slope = field::log_slope(&total_power(&b, &grid), band.k_min + kf, band.k_max - kf);
        let (div, grad) = field::spectral_divergence(&b, &grid);
        println!(
            "alpha {alpha:+.4}: fitted slope {slope:+.4}, power outside the band / total {:.2e}, \
             max|div B|/rms|grad B| {:.2e}, {} modes",
            outside / total,
            div / grad,
            band.modes()
        );
        assert!((slope - alpha).abs() < TOL_SLOPE, "alpha {alpha}: fitted slope {slope}");
        assert!(outside / total < TOL_OUTSIDE, "power outside the band: {}", outside / total);
        assert!(div / grad < TOL_DIV, "spectral divergence {}", div / grad);
        slopes.push(slope);
        outsides.push(outside / total);
        divs.push(div / grad);
    }
    row(
        &CHAOTIC,
        "slope",
        vec![
            "fitted slope of the shell power inside the band (128³, band 3–16 k_f, bins wholly inside), α = +5/3 / −11/3"
                .into(),
            nums(&slopes, "+.3f", " / "),
            fill("±{}", &[TOL_SLOPE], ".3g"),
        ],
    );
    row(
        &CHAOTIC,
        "outside",
        vec![
            "power outside the band / total, α = +5/3 / −11/3".into(),
            nums(&outsides, ".1e", " / "),
            fill("< {}", &[TOL_OUTSIDE], ".0e"),
        ],
    );
    row(
        &CHAOTIC,
        "divergence",
        vec![
            "spectral max|∇·B| / rms|∇B| of the grid field, α = +5/3 / −11/3".into(),
            nums(&divs, ".1e", " / "),
            fill("< {}", &[TOL_DIV], ".0e"),
        ],
    );
}

/// A small zoom at the paper's particle mass, centred on the highest peak (the seed tests are
/// about the seed, not about the site: the mass-targeted site of the default finds none here).
fn zoom_cfg(extra: &[&str]) -> Config {
    let mut sets: Vec<String> = [
        "ic.kind=\"zoom\"",
        "ic.n_high_res=2000",
        "ic.n_boundary=0",
        "ic.b_kind=\"chaotic\"",
        "ic.dm_mass_msun=3.2e11",
        "ic.resim_select=\"highest-peak\"",
    ]
    .map(String::from)
    .to_vec();
    sets.extend(extra.iter().map(|s| s.to_string()));
    Config::from_str_with("", "seed-test", &sets).unwrap()
}

/// Smallest CIC mean-square transfer over the band's modes: a lower bound of the kept fraction.
fn cic_bound(info: &seed::SeedInfo) -> f64 {
    let ((n, side), (lambda_min, _)) = (info.grid.unwrap(), info.band.unwrap());
    let grid = Grid::new(n, side);
    let k_max = 2.0 * std::f64::consts::PI / lambda_min;
    let m = (k_max / grid.k_fund()).ceil() as i64;
    let mut t = 1.0f64;
    for mx in -m..=m {
        for my in -m..=m {
            for mz in -m..=m {
                let k = grid.k_vec([mx, my, mz]);
                if (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]).sqrt() <= k_max {
                    t = t.min(field::cic_transfer(k, grid.cell()));
                }
            }
        }
    }
    t
}

#[test]
fn particles_keep_most_of_a_seed_that_starts_at_four_spacings() {
    let (_, info) = ic::generate(&zoom_cfg(&[])).unwrap();
    let s = &info.seed;
    let (n, side) = s.grid.unwrap();
    let lambda_min = s.band.unwrap().0;
    assert!((lambda_min / info.mean_spacing - 4.0).abs() < 1e-9, "λ_min = {lambda_min}");
    for l in info.lines() {
        println!("{l}");
    }
    // The same set-up on the coarsest grid allowed (λ_min just above 6 cells).
    let n_min = (6.05 * side / lambda_min).ceil() as usize;
    let (_, coarse) = ic::generate(&zoom_cfg(&[&format!("ic.b_grid={n_min}")])).unwrap();
    const BOUND_SLACK: f64 = 0.02;
    const KEPT_MIN: f64 = 0.8;
    const TOL_EXPECTED: f64 = 0.02;
    const TOL_RMS: f64 = 1e-10;
    let mut worst_rms = 0.0f64;
    for (key, name, s) in [("kept", format!("b_grid {n}"), s), ("kept_coarse", format!("b_grid {n_min}"), &coarse.seed)]
    {
        let (kept, expected, bound) =
            (s.interpolation_kept.unwrap(), s.interpolation_kept_expected.unwrap(), cic_bound(s));
        println!("{name}: kept {kept:.4}, expected from the CIC transfer {expected:.4}, lower bound {bound:.4}");
        // Every band mode keeps at least `bound` (its CIC transfer); sampling the sphere by
        // particles instead of nodes adds ~1 % scatter.
        assert!(kept >= bound - BOUND_SLACK && kept >= KEPT_MIN, "{name}: kept {kept} (bound {bound})");
        assert!((kept - expected).abs() < TOL_EXPECTED, "{name}: kept {kept} vs CIC expectation {expected}");
        // The particle field carries the requested <B²>^½ = 1e-9 G comoving exactly.
        assert!((s.b_rms_comoving_gauss / 1e-9 - 1.0).abs() < TOL_RMS, "{}", s.b_rms_comoving_gauss);
        worst_rms = worst_rms.max((s.b_rms_comoving_gauss / 1e-9 - 1.0).abs());
        let (grid_n, grid_side) = s.grid.unwrap();
        let cells = lambda_min / (grid_side / grid_n as f64);
        let check = if key == "kept" {
            format!(
                "CIC kept, {}-particle zoom, λ_min = 4 spacings, {grid_n}³ ({cells:.3} cells per λ_min)",
                zoom_cfg(&[]).ic.n_high_res
            )
        } else {
            format!("the same on the coarsest allowed grid, {grid_n}³ ({cells:.3} cells)")
        };
        row(
            &CHAOTIC,
            key,
            vec![
                check.into(),
                fill("{} (expected {}; smallest T(k) in the band {})", &[kept, expected, bound], ".3f"),
                fill("≥ min T − {} and ≥ {}; |kept − expected| < {}", &[BOUND_SLACK, KEPT_MIN, TOL_EXPECTED], ".3g"),
            ],
        );
    }
    row(
        &CHAOTIC,
        "rms",
        vec![
            "particle ⟨B²⟩^½ = target (both grids)".into(),
            fill("largest relative error {}", &[worst_rms], ".1e"),
            fill("{}", &[TOL_RMS], ".0e"),
        ],
    );
    assert!(info.lines().iter().any(|l| l.contains("CIC interpolation kept") && l.contains("G physical")));
}

#[test]
fn sph_div_b_at_z_init_is_reported_and_falls_as_the_band_is_resolved() {
    let mut medians = Vec::new();
    let spacings = [2.0, 4.0, 8.0];
    for n in spacings {
        let (_, info) = ic::generate(&zoom_cfg(&[&format!("ic.b_lambda_min_spacings={n}"), "ic.b_grid=96"])).unwrap();
        let d = info.seed.sph_div_b.unwrap();
        println!(
            "lambda_min = {n} spacings: h|div B|/|B| median {:.4}, mean {:.4}, p90 {:.4}, interior median {:.4}; kept {:.4}",
            d.median,
            d.mean,
            d.p90,
            d.median_interior,
            info.seed.interpolation_kept.unwrap()
        );
        medians.push(d.median);
        assert!(info.lines().iter().any(|l| l.contains("h|div B|/|B| median")));
    }
    assert!(medians[0] > medians[1] && medians[1] > medians[2], "{medians:?}");
    // A uniform seed has no SPH divergence at all: the estimator differences B_b − B_a.
    let (_, h) = ic::generate(&zoom_cfg(&["ic.b_kind=\"homogeneous\""])).unwrap();
    let d = h.seed.sph_div_b.unwrap();
    assert_eq!((d.median, d.mean), (0.0, 0.0));
    row(
        &CHAOTIC,
        "sph_div_b",
        vec![
            "SPH median h|∇·B|/|B| at 2, 4, 8 spacings (2000-particle zoom, 96³)".into(),
            nums(&medians, ".3f", ", "),
            "decreasing; homogeneous seed exactly 0".into(),
        ],
    );
}

#[test]
fn a_seed_the_particles_cannot_resolve_is_refused_with_the_numbers() {
    let err = |extra: &[&str]| ic::generate(&zoom_cfg(extra)).err().map(|e| e.to_string()).unwrap_or_default();
    let m = err(&["ic.b_lambda_min_kpc=100"]);
    println!("{m}");
    assert!(
        m.contains("ic.b_lambda_min_kpc = 100") && m.contains("ic.b_lambda_min_spacings = 4") && m.contains(">= 42"),
        "{m}"
    );
    let m = err(&["ic.b_grid=8"]);
    println!("{m}");
    assert!(m.contains("ic.b_grid = 8") && m.contains("needs >= 6") && m.contains("must be >= "), "{m}");
    let m = err(&["ic.b_lambda_min_spacings=500"]);
    println!("{m}");
    assert!(m.contains("ic.b_lambda_min_spacings = 500") && m.contains("holds no mode"), "{m}");
    let m = err(&["ic.b_lambda_max_kpc=300"]);
    println!("{m}");
    assert!(m.contains("ic.b_lambda_max_kpc = 300") && m.contains("band is empty"), "{m}");
    // The explicit override above the limit is accepted; lowering the limit admits shorter waves.
    assert!(err(&["ic.b_lambda_min_kpc=600"]).is_empty());
    assert!(err(&["ic.b_lambda_min_kpc=300", "ic.b_lambda_min_spacings=2.5", "ic.b_grid=96"]).is_empty());
    row(
        &CHAOTIC,
        "refusals",
        vec![
            "refusals (below): λ_min under the limit, too coarse a grid, no mode in the band, an empty band; \
             an override above the limit and a lowered limit"
                .into(),
            "4 refused, 2 accepted".into(),
            "the message names key, value, limit".into(),
        ],
    );
}

#[test]
fn the_ic_command_names_the_file_of_a_refused_seed() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("unresolved-seed.toml");
    std::fs::write(
        &f,
        "[ic]\nkind = \"zoom\"\nn_high_res = 2000\nn_boundary = 0\nb_kind = \"chaotic\"\nb_lambda_min_kpc = 100\n\
         dm_mass_msun = 3.2e11\nresim_select = \"highest-peak\"\n",
    )
    .unwrap();
    let out_file = dir.path().join("ic.hdf5");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_frozenflux"))
        .arg("ic")
        .arg(&f)
        .arg("--out")
        .arg(&out_file)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && !out_file.exists());
    assert!(err.contains("unresolved-seed.toml") && err.contains("ic.b_lambda_min_kpc = 100"), "{err}");
}

/// The chaotic-seed table of docs/validation/ic.md ("Chaotic seed", measured at z_init = 15):
/// band, grid, CIC interpolation and the SPH ∇·B of the particle field for the demo and the
/// paper-size set-ups, written to validation/results/ic_chaotic_seed.json:
/// `cargo test --release --test ic_field chaotic_seed_table -- --ignored --nocapture`.
#[test]
#[ignore = "measurement (release, ~1 min, 0.4 GB): the chaotic-seed table of docs/validation/ic.md"]
fn chaotic_seed_table() {
    use results::col;
    use serde_json::Value;
    let chaotic = include_str!("../examples/dbl99-chaotic.toml");
    let small = include_str!("../examples/dbl99-chaotic-small.toml");
    let demo = "ic.b_kind=\"chaotic\"";
    let cases: [(&str, &str, &[&str]); 8] = [
        ("demo", "", &[demo]),
        ("demo", "", &[demo, "ic.b_lambda_min_spacings=8"]),
        ("demo, `b_grid = 96`", "", &[demo, "ic.b_lambda_min_spacings=2", "ic.b_grid=96"]),
        ("examples/dbl99-chaotic.toml", chaotic, &[]),
        ("dbl99-chaotic", chaotic, &["ic.b_lambda_min_spacings=8"]),
        ("dbl99-chaotic, `b_grid = 160`", chaotic, &["ic.b_lambda_min_spacings=2", "ic.b_grid=160"]),
        ("examples/dbl99-chaotic-small.toml", small, &[]),
        ("demo, homogeneous seed", "", &["ic.b_kind=\"homogeneous\""]),
    ];
    let mut rows = Vec::new();
    for (label, text, sets) in cases {
        let sets: Vec<String> = sets.iter().map(|s| s.to_string()).collect();
        let (_, info) = ic::generate(&Config::from_str_with(text, label, &sets).unwrap()).unwrap();
        let s = &info.seed;
        let d = s.sph_div_b.as_ref().unwrap();
        println!("{label} {sets:?}: {:?}", s.lines());
        let mut row: Vec<Value> = vec![label.into()];
        match (s.band, s.grid, s.gas_spacing) {
            (Some((lmin, _)), Some((n, side)), Some(spacing)) => row.extend([
                (lmin / spacing).into(),
                lmin.into(),
                s.band_modes.into(),
                format!("{n}³").into(),
                (lmin / (side / n as f64)).into(),
            ]),
            _ => row.extend(std::iter::repeat_n(Value::Null, 5)),
        }
        row.extend([
            s.interpolation_kept.into(),
            s.interpolation_kept_expected.into(),
            d.median.into(),
            d.mean.into(),
            d.p90.into(),
            d.median_interior.into(),
            s.corr_length.into(),
            d.median_l.into(),
        ]);
        rows.push(row);
    }
    results::write(
        "ic_chaotic_seed",
        "cargo test --release --test ic_field chaotic_seed_table -- --ignored --nocapture",
        &[
            col("set-up", ""),
            col("λ_min [spacings]", ".3g"),
            col("λ_min [kpc]", ".1f"),
            col("modes", "d"),
            col("grid", ""),
            col("cells per λ_min", ".1f"),
            col("CIC kept", ".3f"),
            col("expected", ".3f"),
            col("h|∇·B|/|B| median", ".3f"),
            col("mean", ".3f"),
            col("p90", ".3f"),
            col("interior median", ".3f"),
            col("l [kpc]", ".1f"),
            col("median l|∇·B|/|B|", ".3f"),
        ],
        rows,
        "At z_init = 15, ⟨B²⟩^½ = 10⁻⁹ G comoving on the particles; λ_min and l physical; CIC kept = particle ⟨B²⟩ \
         after CIC interpolation over the grid's, expected from the CIC transfer; h|∇·B|/|B| from the SPH density \
         loop (the homogeneous seed: exactly 0, the estimator differences B_b − B_a).",
    );
}
