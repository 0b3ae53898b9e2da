//! A zoom clean by construction (issue 11, item 2): the site selection's collapse mass against
//! an analytic profile, the Lagrangian-radius margin that refuses a region too small for the
//! requested halo, and the boundary-mass fraction of halos with known boundary content.
use frozenflux::analysis::halos::{self, find_halos};
use frozenflux::config::Config;
use frozenflux::ic::field::{self, Grid};
use frozenflux::ic::site::{self, SiteRequest};
use frozenflux::ic::{self, zoom};
use std::f64::consts::PI;

/// Top-hat mean of δ = A exp(−r²/2s²) over a sphere of radius R about its centre.
fn gaussian_blob_top_hat(a: f64, s: f64, r: f64) -> f64 {
    let x = r / s;
    let inner = (PI / 2.0).sqrt() * libm_erf(x / 2f64.sqrt()) - x * (-0.5 * x * x).exp();
    a * 3.0 / (x * x * x) * inner
}

/// erf by its series / continued fraction (Abramowitz & Stegun 7.1.26 is too coarse here).
fn libm_erf(x: f64) -> f64 {
    // Taylor series, converges fast for the x ≤ 4 used here
    let mut term = x;
    let mut sum = x;
    for n in 1..200 {
        term *= -x * x / n as f64;
        sum += term / (2 * n + 1) as f64;
    }
    2.0 / PI.sqrt() * sum
}

/// A periodic grid holding Gaussian blobs (amplitude, width, centre) minus their mean, as a spectrum.
fn blobs(grid: &Grid, list: &[(f64, f64, [f64; 3])]) -> (Vec<frozenflux::ic::fft::C64>, f64) {
    let n = grid.n;
    let l = grid.box_size;
    let mut f = vec![0.0; grid.len()];
    for (i, v) in f.iter_mut().enumerate() {
        let x = [(i / (n * n)) as f64, ((i / n) % n) as f64, (i % n) as f64].map(|c| c * grid.cell());
        for (a, s, c) in list {
            let r2: f64 = (0..3).map(|m| (x[m] - c[m] - l * ((x[m] - c[m]) / l).round()).powi(2)).sum();
            *v += a * (-r2 / (2.0 * s * s)).exp();
        }
    }
    let mean = f.iter().sum::<f64>() / f.len() as f64;
    f.iter_mut().for_each(|v| *v -= mean);
    (field::to_spectrum(&f, grid), mean)
}

/// Bisection for the analytic collapse radius δ_TH(R) − mean = δ_c of one blob.
fn analytic_collapse_radius(a: f64, s: f64, mean: f64, dc: f64) -> f64 {
    let (mut lo, mut hi) = (0.1 * s, 20.0 * s);
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if gaussian_blob_top_hat(a, s, mid) - mean > dc {
            lo = mid
        } else {
            hi = mid
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn site_mass_is_the_spherical_collapse_mass_of_an_analytic_peak() {
    let grid = Grid::new(64, 128.0);
    let rho = 1.0;
    let (a, s, c) = (6.0, 4.0, [40.3, 71.6, 90.2]);
    let (spec, mean) = blobs(&grid, &[(a, s, c)]);
    let r_exact = analytic_collapse_radius(a, s, mean, site::DELTA_COLLAPSE);
    let m_exact = site::lagrangian_mass(r_exact, rho);
    let req = SiteRequest {
        m_min: 0.3 * m_exact,
        m_max: 3.0 * m_exact,
        rho_mean: rho,
        delta_c: site::DELTA_COLLAPSE,
        r_search_max: 30.0,
        r_high: 10.0,
    };
    let got = site::select_site(&spec, &grid, &req).unwrap();
    println!("blob: collapse radius exact {r_exact:.3}, selected {:.3} at {:?}", got.r_lagrangian, got.centre);
    // Discrete top-hat (grid window, 40 log-spaced radii): the radius to 2 %, the centre to a quarter cell.
    assert!((got.r_lagrangian / r_exact - 1.0).abs() < 0.02, "{} vs {r_exact}", got.r_lagrangian);
    assert!((0..3).all(|m| (got.centre[m] - c[m]).abs() < 0.25 * grid.cell()), "{:?}", got.centre);
}

#[test]
fn a_peak_inside_a_bigger_collapse_is_not_a_site() {
    let grid = Grid::new(64, 128.0);
    let rho = 1.0;
    // A small blob 9 units from a big one: inside the big one's Lagrangian sphere (radius ~15).
    let big = (4.0, 9.0, [60.0, 60.0, 60.0]);
    let small = (6.0, 3.0, [69.0, 60.0, 60.0]);
    let (spec, mean) = blobs(&grid, &[big, small]);
    let r_small = analytic_collapse_radius(small.0, small.1, mean, site::DELTA_COLLAPSE);
    let m_small = site::lagrangian_mass(r_small, rho);
    let req = SiteRequest {
        m_min: 0.3 * m_small,
        m_max: 3.0 * m_small,
        rho_mean: rho,
        delta_c: site::DELTA_COLLAPSE,
        r_search_max: 40.0,
        r_high: 10.0,
    };
    let big_rc = site::collapse_radii(&spec, &grid, &req, &[big.2])[0].unwrap();
    assert!(big_rc > 9.0 && site::lagrangian_mass(big_rc, rho) > req.m_max, "big blob collapses to R = {big_rc}");
    let err = site::select_site(&spec, &grid, &req).unwrap_err().to_string();
    assert!(err.contains("at least as massive") && err.contains("ic.target_mass_min_msun"), "{err}");
    // Far from the big one, the same small blob is a site.
    let (spec, _) = blobs(&grid, &[big, (small.0, small.1, [10.0, 10.0, 110.0])]);
    let got = site::select_site(&spec, &grid, &req).unwrap();
    assert!((got.centre[0] - 10.0).abs() < 1.0 && (got.centre[2] - 110.0).abs() < 1.0, "{:?}", got.centre);
}

#[test]
fn chosen_site_fits_inside_the_high_resolution_sphere_and_the_highest_peak_does_not() {
    // The demo itself (8 000 high-resolution particles, ICs in a second): the generator's choice must
    // predict a halo in the target range whose Lagrangian radius is within the margin, while the
    // old highest-peak site (what made today's demo cluster mostly boundary mass) exceeds it.
    let cfg = Config::from_str_with("", "test", &["ic.b_kind=\"none\"".into()]).unwrap();
    let (_, info) = ic::generate(&cfg).unwrap();
    let (lo, hi) = info.target_mass_msun.unwrap();
    let m = info.site_mass_msun.unwrap();
    let r_l = info.site_lagrangian_radius_mpc.unwrap();
    let r_high = info.r_high_comoving_mpc.unwrap();
    assert!((lo..=hi).contains(&m), "predicted {m:e} outside {lo:e}..{hi:e}");
    assert!(r_l <= cfg.ic.lagrangian_margin * r_high, "R_L {r_l} vs r_high {r_high}");
    // ρ̄ = 2.775e11 hubble² Msun/Mpc³ is rounded to 4 digits here: agreement to 1e-3.
    assert!((site::lagrangian_radius(m, 2.775e11 * 0.25) - r_l).abs() < 1e-3 * r_l);
    // Today's contaminated demo geometry (the paper's particle mass in 4096 cells, r_high = 16.8
    // Mpc) with the old highest-peak site: its predicted collapse radius exceeds r_high (its
    // z = 0 halo was more than half boundary mass, R_L ~ 21 Mpc measured).
    let old = Config::from_str_with(
        "",
        "test",
        &["ic.dm_mass_msun=3.2e11".into(), "ic.resim_select=\"highest-peak\"".into()],
    )
    .unwrap();
    let cosmo = frozenflux::cosmology::Cosmology::from_config(&old.cosmology).unwrap();
    let lay = zoom::plan(&old, &cosmo, &mut Vec::new()).unwrap();
    let power = frozenflux::cosmology::power::PowerSpectrum::from_config(&old.cosmology).unwrap();
    let pg = Grid::new(old.ic.resim_parent_grid.min(lay.grid), lay.box_mpc);
    let spec = field::gaussian_scalar_spectrum(&pg, old.run.seed, |k| power.p(k), 0.0, f64::INFINITY);
    let mut g = spec.clone();
    field::smooth_gaussian(&mut g, &pg, 0.5 * lay.r_high);
    let real = field::to_real(g, &pg);
    let imax = (0..real.len()).max_by(|&a, &b| real[a].total_cmp(&real[b])).unwrap();
    let n = pg.n;
    let x = [imax / (n * n), (imax / n) % n, imax % n].map(|i| i as f64 * pg.cell());
    let m_fit = site::lagrangian_mass(old.ic.lagrangian_margin * lay.r_high, lay.rho_mean);
    let req = SiteRequest {
        m_min: 0.25 * m_fit,
        m_max: m_fit,
        rho_mean: lay.rho_mean,
        delta_c: site::DELTA_COLLAPSE,
        r_search_max: lay.r_outer,
        r_high: lay.r_high,
    };
    let r_peak = site::collapse_radii(&spec, &pg, &req, &[x])[0].unwrap_or(0.0);
    println!(
        "demo: chosen R_L {r_l:.2} of r_high {r_high:.2} Mpc; old highest peak R_L {r_peak:.2} of r_high {:.2}",
        lay.r_high
    );
    assert!(
        r_peak > lay.r_high,
        "the highest peak collapses beyond the high-resolution sphere: {r_peak} vs {}",
        lay.r_high
    );
}

#[test]
fn a_region_too_small_for_the_requested_halo_is_refused_with_numbers() {
    let sets: Vec<String> =
        ["ic.kind=\"zoom\"", "ic.dm_mass_msun=3.2e11", "ic.target_mass_max_msun=1e15", "ic.b_kind=\"none\""]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let cfg = Config::from_str_with("", "zoom.toml", &sets).unwrap();
    let err = ic::generate(&cfg).unwrap_err().to_string();
    println!("{err}");
    // The paper's particle mass in the demo's 4096 cells: R_L(1e15) = 15.10 Mpc > 0.55 × 16.79 Mpc.
    // The message names key, value, the radii and what is allowed.
    assert!(err.contains("ic.target_mass_max_msun = 1.0000e15"), "{err}");
    assert!(err.contains("15.10 comoving Mpc") && err.contains("ic.lagrangian_margin"), "{err}");
    assert!(err.contains("allowed: target_mass_max_msun <=") && err.contains("ic.n_high_res >="), "{err}");
    // The n_high_res it names is enough.
    let n_need: usize = err
        .split("ic.n_high_res >= ")
        .nth(1)
        .unwrap()
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap();
    let cosmo = frozenflux::cosmology::Cosmology::from_config(&cfg.cosmology).unwrap();
    let mut ok = cfg.clone();
    ok.ic.n_high_res = n_need;
    ok.ic.n_boundary = 0; // the boundary-count limits are separate checks
    assert!(zoom::plan(&ok, &cosmo, &mut Vec::new()).is_ok());
    let mut bad = cfg.clone();
    bad.ic.target_mass_min_msun = 2e15;
    bad.ic.target_mass_max_msun = 1e14;
    let err = zoom::plan(&bad, &cosmo, &mut Vec::new()).unwrap_err().to_string();
    assert!(err.contains("ic.target_mass_min_msun = 2.0000e15") && err.contains("empty"), "{err}");
}

/// A lattice ball of `n_side`³ cells (radius `r`) of high-resolution particles, centred at `c`.
fn ball(c: [f64; 3], r: f64, n_side: i64) -> Vec<[f64; 3]> {
    let d = 2.0 * r / n_side as f64;
    let mut v = Vec::new();
    for i in 0..n_side {
        for j in 0..n_side {
            for k in 0..n_side {
                let q = [i, j, k].map(|t| (t as f64 + 0.5) * d - r);
                if q.iter().map(|x| x * x).sum::<f64>() < r * r {
                    v.push([c[0] + q[0], c[1] + q[1], c[2] + q[2]]);
                }
            }
        }
    }
    v
}

#[test]
fn boundary_fraction_of_halos_with_known_boundary_content() {
    // Two dense balls of high-resolution particles (mass 1) far apart. Halo A holds 3 boundary
    // particles of mass 40 well inside; halo B none; 5 boundary particles far from both. Halo C,
    // a heap of 64 boundary particles with a few high-resolution ones, has the largest M200 but
    // the least high-resolution mass: it is listed, last, with its fraction.
    let (ca, cb, cc) = ([0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [0.0, 100.0, 0.0]);
    let mut pos = ball(ca, 2.0, 16);
    let na = pos.len();
    pos.extend(ball(cb, 1.5, 12));
    let nb = pos.len() - na;
    pos.extend(ball(cc, 0.4, 4));
    let n_high = pos.len();
    let nc = n_high - na - nb;
    let mut mass = vec![1.0; n_high];
    for k in 0..3 {
        pos.push([0.4 * k as f64 - 0.4, 0.3, -0.2]);
        mass.push(40.0);
    }
    for k in 0..5 {
        pos.push([50.0, 40.0 + 3.0 * k as f64, 0.0]);
        mass.push(40.0);
    }
    let heap = ball(cc, 1.0, 5);
    let n_heap = heap.len();
    pos.extend(heap);
    mass.extend(vec![40.0; n_heap]);
    // ρ_crit such that 200 ρ_crit is a tenth of ball B's density: both R200 exceed the balls,
    // and neither reaches the far boundary particles.
    let rho_b = nb as f64 / (4.0 / 3.0 * PI * 1.5f64.powi(3));
    let rho_crit = rho_b / 2000.0;
    let h = find_halos(&pos, &mass, n_high, 0.3, None, rho_crit, 5);
    assert_eq!(h.len(), 3, "{h:?}");
    let m_c = 40.0 * n_heap as f64 + nc as f64;
    assert!(h[2].m200 > h[0].m200, "C is the heaviest in M200: {} vs {}", h[2].m200, h[0].m200);
    assert!((h[2].boundary_frac - 40.0 * n_heap as f64 / m_c).abs() < 1e-12, "C: {}", h[2].boundary_frac);
    let m_a = na as f64 + 120.0;
    let expect_a = 120.0 / m_a;
    assert!((h[0].boundary_frac - expect_a).abs() < 1e-12, "A: {} vs {expect_a}", h[0].boundary_frac);
    assert!((2.0..40.0).contains(&h[0].r200) && (1.5..40.0).contains(&h[1].r200));
    assert_eq!(h[1].boundary_frac, 0.0);
    // The catalogue column (appended last) and the warning.
    let csv = halos::halos_csv(&h, 1.0, 1.0);
    let mut lines = csv.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("id,x_kpc,y_kpc,z_kpc,r200_kpc,m200_msun,n_particles,")
            && header.ends_with(",m200_boundary_frac")
    );
    let col: f64 = lines.next().unwrap().rsplit(',').next().unwrap().parse().unwrap();
    assert!((col - expect_a).abs() < 1e-6 * expect_a);
    let w = halos::contamination_warning(&h, 0.01, 1.0).unwrap();
    assert!(w.contains("main halo contaminated") && w.contains("analysis.max_boundary_frac = 0.01"), "{w}");
    assert!(halos::contamination_warning(&h, 0.5, 1.0).is_none());
    assert!(halos::contamination_warning(&h[1..], 0.0, 1.0).is_none(), "a clean halo never warns");
}
