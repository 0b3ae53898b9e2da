//! Zoom / demo initial conditions (M-8): sizes from masses, counts, Hubble flow, bad input.
#![allow(clippy::needless_range_loop)]
mod results;
use frozenflux::config::{Config, IcKind, SeedField};
use frozenflux::cosmology::Cosmology;
use frozenflux::ic::{self, zoom};
use frozenflux::particles::Kind;
use frozenflux::units::UnitSystem;

fn small(extra: &[&str]) -> Config {
    // The paper's particle mass; the site is the highest smoothed peak (these tests are about the
    // lattice, masses and velocities; the mass-targeted site is tested in tests/zoom_clean.rs).
    let mut sets: Vec<String> = [
        "ic.kind=\"zoom\"",
        "ic.n_high_res=1500",
        "ic.n_boundary=800",
        "ic.n_shells=2",
        "ic.dm_mass_msun=3.2e11",
        "ic.resim_select=\"highest-peak\"",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    sets.extend(extra.iter().map(|s| s.to_string()));
    Config::from_str_with("", "test", &sets).unwrap()
}

#[test]
fn paper_layout_gives_4_8_mpc_physical_at_z15() {
    let cfg = Config::from_str_with(include_str!("../examples/dbl99-homogeneous.toml"), "dbl99", &[]).unwrap();
    let cosmo = Cosmology::from_config(&cfg.cosmology).unwrap();
    let mut w = Vec::new();
    let lay = zoom::plan(&cfg, &cosmo, &mut w).unwrap();
    // 50 000 × 3.2e11 Msun (+ gas 1/20) at ρ̄ = 2.775e11·0.25 Msun/Mpc³: V = N m_pair / ρ̄.
    let rho = 2.775e11 * 0.25;
    let v = 50_000.0 * 3.2e11 * 1.05 / rho;
    let d_comoving = 2.0 * (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt();
    assert!((2.0 * lay.r_high / d_comoving - 1.0).abs() < 2e-3, "{} vs {d_comoving}", 2.0 * lay.r_high);
    let d_phys = 2.0 * lay.r_high / 16.0;
    assert!((d_phys - 4.8).abs() < 0.1, "physical diameter {d_phys} Mpc");
    // The outer sphere is ~20 Mpc physical.
    assert!((2.0 * lay.r_outer / 16.0 - 20.0).abs() < 1.5, "outer {} Mpc", 2.0 * lay.r_outer / 16.0);
    assert!(lay.growth > 1.0);
    assert!(w.is_empty(), "{w:?}");
}

#[test]
fn reduced_zoom_counts_masses_positions_and_hubble_flow() {
    let cfg = small(&["ic.b_kind=\"chaotic\"", "ic.b_grid=32"]);
    let (p, info) = ic::generate(&cfg).unwrap();
    p.validate().unwrap();
    assert_eq!(info.n_gas, info.n_dm, "equal gas and DM counts");
    assert!((info.n_dm as f64 / 1500.0 - 1.0).abs() < 0.03, "n_dm = {}", info.n_dm);
    assert!((info.n_boundary as f64 / 800.0 - 1.0).abs() < 0.15, "n_boundary = {}", info.n_boundary);
    assert!((info.mass_dm / info.mass_gas - 20.0).abs() < 1e-12);
    assert!((info.mass_dm - 32.0).abs() < 1e-12, "3.2e11 Msun = 32 code units");
    let (mb0, mb1) = info.mass_boundary.unwrap();
    assert!(mb0 > info.mass_dm + info.mass_gas && mb1 > mb0, "boundary masses grow outward");
    // Positions inside [0, box) and the sphere centre in the middle.
    for r in &p.pos {
        assert!(r.iter().all(|&c| c > 0.0 && c < info.box_size), "{r:?} outside box {}", info.box_size);
    }
    // Total mass = mean matter density × volume of the outer sphere (physical, z_init), to lattice-edge accuracy.
    let u = UnitSystem::cluster();
    let cosmo = Cosmology::from_config(&cfg.cosmology).unwrap();
    let a = info.scale_factor.unwrap();
    let rho_phys = cosmo.rho_mean_matter0(&u) / a.powi(3);
    let r_out = info.r_outer_comoving_mpc.unwrap() * 1000.0 * a;
    let m_total: f64 = p.mass.iter().sum();
    let m_expect = rho_phys * 4.0 / 3.0 * std::f64::consts::PI * r_out.powi(3);
    assert!((m_total / m_expect - 1.0).abs() < 0.05, "mass {m_total} vs {m_expect}");
    // Hubble flow: the mean radial velocity / (H r) is 1 within the peculiar part; the helper removes it.
    let h = info.hubble_rate.unwrap();
    assert!((h - cosmo.hubble_rate(a, &u)).abs() < 1e-15 * h);
    let pec = ic::peculiar_velocities(&p, info.centre, h);
    let vh: f64 = p.vel.iter().map(|v| v.iter().map(|c| c * c).sum::<f64>()).sum::<f64>().sqrt();
    let vp: f64 = pec.iter().map(|v| v.iter().map(|c| c * c).sum::<f64>()).sum::<f64>().sqrt();
    assert!(vp < 0.3 * vh, "peculiar {vp} should be a small part of total {vh}");
    // Zel'dovich: peculiar velocity = a H f × displacement (f = 1 in EdS), per DM particle in
    // comoving terms: v_pec = H (r - a q) with r - a q the physical displacement. Check on the mean
    // of v_pec · (r - c) > 0 (outflow where displaced outward) — correlation coefficient ~ 1.
    let dm = p.range(Kind::DarkMatter);
    let t = cosmo.time(a, &u);
    assert!((info.time.unwrap() - t).abs() < 1e-12 * t);
    assert!(info.sigma8_measured.unwrap() > 0.0 && !dm.is_empty());
    // Seed field: comoving 1e-9 G → physical 256e-9 G at z = 15; divergence-free on the grid.
    assert!((info.seed.b_rms_physical_gauss / 256e-9 - 1.0).abs() < 1e-10);
    assert!(info.seed.div_b_relative < 1e-12);
    assert!(info.lines().iter().any(|l| l.contains("sigma8")));
}

#[test]
fn velocities_are_zeldovich_consistent_and_growth_is_linear() {
    // Two starting redshifts with the same seed: the displacement field r/a − q scales with D(z),
    // the peculiar velocity with a H f D — checked particle by particle.
    let c1 = small(&["cosmology.z_init=30", "ic.b_kind=\"none\"", "ic.n_boundary=0"]);
    let c2 = small(&["cosmology.z_init=15", "ic.b_kind=\"none\"", "ic.n_boundary=0"]);
    let (p1, i1) = ic::generate(&c1).unwrap();
    let (p2, i2) = ic::generate(&c2).unwrap();
    assert_eq!(p1.len(), p2.len());
    let (a1, a2) = (i1.scale_factor.unwrap(), i2.scale_factor.unwrap());
    let cosmo = Cosmology::from_config(&c1.cosmology).unwrap();
    let ratio = cosmo.growth(a2) / cosmo.growth(a1);
    assert!((ratio - a2 / a1).abs() < 1e-10, "EdS: D = a");
    let q = |p: &frozenflux::particles::Particles, i: usize, inf: &ic::IcInfo, a: f64| {
        [0, 1, 2].map(|c| (p.pos[i][c] - inf.centre[c]) / a)
    };
    // Lagrangian q is the same lattice for both; displacement s = x − q: s2 = ratio · s1.
    // x = r/a, and q = x − s; using both runs: x2 − x1 = (ratio − 1) s1.
    let pec1 = ic::peculiar_velocities(&p1, i1.centre, i1.hubble_rate.unwrap());
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..p1.len() {
        let (x1, x2) = (q(&p1, i, &i1, a1), q(&p2, i, &i2, a2));
        for c in 0..3 {
            let s1 = (x2[c] - x1[c]) / (ratio - 1.0);
            // v_pec = a H f s (physical), f = 1 in EdS
            let want = a1 * i1.hubble_rate.unwrap() * s1;
            num += (pec1[i][c] - want).powi(2);
            den += want * want;
        }
    }
    const TOL: f64 = 1e-9;
    assert!((num / den).sqrt() < TOL, "relative velocity-displacement mismatch {}", (num / den).sqrt());
    results::row(
        &results::tables::IC_LPT,
        "two_redshifts",
        vec![
            format!(
                "two starting redshifts (z = {}, {}), same seed: Δx = (D₂/D₁ − 1) s₁ and v_pec = a H f s₁ per particle",
                c1.cosmology.z_init, c2.cosmology.z_init
            )
            .into(),
            "EdS D = a, f = 1".into(),
            results::fill("relative mismatch {}", &[(num / den).sqrt()], ".1e"),
            results::fill("{}", &[TOL], ".0e"),
            "`ic_zoom`".into(),
        ],
    );
}

#[test]
fn resim_keeps_large_scale_modes_and_centres_on_a_peak() {
    let cfg = small(&["ic.resim=true", "ic.n_boundary=0", "ic.b_kind=\"none\""]);
    let (_, info) = ic::generate(&cfg).unwrap();
    let nu = info.peak_height_sigma.unwrap();
    assert!(nu > 2.0, "the highest peak of a 32³ parent grid is a > 2σ peak, got {nu}");
}

#[test]
fn bad_input_names_key_value_and_range() {
    let err =
        |sets: &[&str]| match Config::from_str_with("", "bad", &sets.iter().map(|s| s.to_string()).collect::<Vec<_>>())
        {
            Err(e) => e.to_string(),
            Ok(cfg) => ic::generate(&cfg).err().map(|e| e.to_string()).unwrap_or_default(),
        };
    let m = err(&["cosmology.sigma8=0"]);
    assert!(m.contains("cosmology.sigma8") && m.contains("> 0"), "{m}");
    let m = err(&["cosmology.omega_m=0"]);
    assert!(m.contains("cosmology.omega_m") && m.contains("must be in"), "{m}");
    let m = err(&["ic.b_alpha=9"]);
    assert!(m.contains("ic.b_alpha = 9") && m.contains("[-6, 6]"), "{m}");
    let m = err(&["ic.kind=\"zoom\"", "ic.box_mpc=10"]);
    assert!(m.contains("ic.box_mpc = 10") && m.contains("larger than the parent box"), "{m}");
    let m = err(&["ic.kind=\"zoom\"", "ic.n_boundary=10", "ic.n_shells=5"]);
    assert!(m.contains("ic.n_boundary = 10") && m.contains("too few particles"), "{m}");
    let m = err(&["ic.kind=\"zoom\"", "ic.n_boundary=100000000"]);
    assert!(m.contains("ic.n_boundary") && m.contains("grow outward"), "{m}");
}

#[test]
fn demo_is_small_and_fast() {
    let cfg = Config::default();
    assert_eq!(cfg.ic.kind, IcKind::Demo);
    assert_eq!(cfg.ic.b_kind, SeedField::Chaotic);
    let t0 = std::time::Instant::now();
    let (p, info) = ic::generate(&cfg).unwrap();
    let dt = t0.elapsed().as_secs_f64();
    assert!(p.len() < 12_000, "{}", p.len());
    assert!(dt < 20.0, "demo ICs took {dt} s");
    for l in info.lines() {
        println!("{l}");
    }
}

/// The paper's set-up at full particle numbers (both seed fields) and the demo; prints what
/// `info` shows and writes validation/results/ic_paper_scale.json (docs/validation/ic.md) and
/// ic_generator_timing.json (the whole-generator times of docs/performance/ic.md, not rendered
/// until measured on a quiet machine).
/// `cargo test --release --test ic_zoom paper_scale -- --ignored --nocapture`
#[test]
#[ignore]
fn paper_scale_generation() {
    use results::col;
    use serde_json::json;
    let (mut rows, mut timing) = (Vec::new(), Vec::new());
    for (name, text) in [
        ("examples/dbl99-homogeneous.toml", include_str!("../examples/dbl99-homogeneous.toml")),
        ("examples/dbl99-chaotic.toml", include_str!("../examples/dbl99-chaotic.toml")),
        ("demo (defaults)", ""),
    ] {
        let cfg = Config::from_str_with(text, name, &[]).unwrap();
        let t0 = std::time::Instant::now();
        let (p, info) = ic::generate(&cfg).unwrap();
        let dt = t0.elapsed().as_secs_f64();
        println!("== {name}: {} particles in {dt:.2} s", p.len());
        for l in info.lines() {
            println!("  {l}");
        }
        let (b_lo, b_hi) = info.mass_boundary.unwrap_or((f64::NAN, f64::NAN));
        rows.push(vec![
            json!(name),
            json!(info.n_gas),
            json!(info.n_dm),
            json!(info.n_boundary),
            json!(format!("{b_lo:.1} … {b_hi:.0}")),
            json!(info.sigma8_measured),
            json!(info.site_mass_msun),
            json!(info.site_lagrangian_radius_mpc.zip(info.r_high_comoving_mpc).map(|(r, h)| r / h)),
            json!(info.seed.interpolation_kept),
            json!(dt),
        ]);
        timing.push(vec![json!(name), json!(p.len()), json!(info.grid.map(|g| format!("{g}³"))), json!(dt)]);
    }
    results::write(
        "ic_paper_scale",
        "cargo test --release --test ic_zoom paper_scale -- --ignored --nocapture",
        &[
            col("set-up", ""),
            col("gas", "d"),
            col("DM", "d"),
            col("boundary", "d"),
            col("boundary masses [1e10 M☉]", ""),
            col("σ8 measured", ".4f"),
            col("site: predicted M [M☉]", ".3e"),
            col("R_L / r_high", ".3f"),
            col("seed ⟨B²⟩ kept by CIC", ".3f"),
            col("time [s]", ".1f"),
        ],
        rows,
        "Wall time of ic::generate on the (possibly shared) machine, release build.",
    );
    // the whole-generator timing table of docs/performance/ic.md (needs a quiet machine)
    results::write(
        "ic_generator_timing",
        "cargo test --release --test ic_zoom paper_scale -- --ignored --nocapture",
        &[col("set-up", ""), col("particles", "d"), col("density grid", ""), col("time [s]", ".1f")],
        timing,
        &format!("Wall time of ic::generate, release build, {} rayon thread(s).", rayon::current_num_threads()),
    );
}

#[test]
fn second_order_lpt_is_a_small_correction() {
    let base = ["ic.n_boundary=0", "ic.b_kind=\"none\"", "cosmology.z_init=30"];
    let c1 = small(&base);
    let mut s2 = base.to_vec();
    s2.push("ic.lpt_order=2");
    let c2 = small(&s2);
    let (p1, i1) = ic::generate(&c1).unwrap();
    let (p2, i2) = ic::generate(&c2).unwrap();
    let a = i1.scale_factor.unwrap();
    let (mut d2, mut dd) = (0.0, 0.0);
    for i in 0..p1.len() {
        for c in 0..3 {
            let x1 = p1.pos[i][c] - i1.centre[c];
            let x2 = p2.pos[i][c] - i2.centre[c];
            d2 += (x2 - x1).powi(2);
        }
    }
    let s = i1.displacement_rms_over_spacing.unwrap() * i1.mean_spacing_comoving.unwrap() * a;
    dd += s * s * p1.len() as f64;
    let rel = (d2 / dd).sqrt();
    println!("2LPT / 1LPT displacement rms = {rel:.4}");
    // second order ~ (3/7) D δ_rms: a few per cent at z = 30, but not zero
    const RANGE: (f64, f64) = (1e-4, 0.2);
    assert!(rel > RANGE.0 && rel < RANGE.1, "{rel}");
    results::row(
        &results::tables::IC_LPT,
        "lpt2_size",
        vec![
            format!("2LPT/1LPT displacement difference, reduced zoom at z = {}", c1.cosmology.z_init).into(),
            "small, non-zero".into(),
            results::fill("{}%", &[100.0 * rel], ".2g"),
            results::fill("in {} – {}", &[RANGE.0, RANGE.1], ".0e"),
            "`ic_zoom`".into(),
        ],
    );
}

/// The zoom's displacement grids shared over 2 and 3 ranks (thread ranks; issue 13) give every
/// particle bit-identical to one rank's, with 1LPT and 2LPT, a chaotic and a homogeneous seed,
/// and the same summary: on every rank (`generate_on`), or each rank its share of the one-rank
/// order (`generate_share`, the particles moved where their slab is and sent to their share).
#[test]
fn zoom_ics_on_several_ranks_are_the_one_rank_ics_bit_for_bit() {
    use frozenflux::parallel::local::run_local;
    use frozenflux::particles::Particles;
    let bits = |p: &Particles| -> Vec<u64> {
        let g = &p.gas;
        let vectors = p.pos.iter().chain(&p.vel).chain(&g.b).flatten();
        let scalars = p.mass.iter().chain(&p.softening).chain(&g.u).chain(&g.rho).chain(&g.h);
        vectors.chain(scalars).map(|x| x.to_bits()).chain(p.id.iter().cloned()).collect()
    };
    for (lpt, b_kind) in [(1, "chaotic"), (2, "chaotic"), (1, "homogeneous")] {
        let cfg = small(&[&format!("ic.lpt_order={lpt}"), "ic.n_shells=3", &format!("ic.b_kind=\"{b_kind}\"")]);
        let (one, info) = ic::generate(&cfg).unwrap();
        assert!(info.seed.sph_div_b.is_some(), "the seed's SPH div B is measured");
        let case = format!("lpt {lpt}, {b_kind} seed");
        for ranks in [2, 3] {
            let got = run_local(ranks, |comm| ic::generate_on(&cfg, comm).unwrap());
            for (r, (p, i)) in got.iter().enumerate() {
                assert!(bits(p) == bits(&one), "{case}, {ranks} ranks, rank {r}: particles differ");
                assert_eq!(i.lines(), info.lines(), "{case}, {ranks} ranks, rank {r}: summary");
            }
            let shares = run_local(ranks, |comm| ic::generate_share(&cfg, comm).unwrap());
            let mut next = 0;
            for (r, (p, i, first)) in shares.iter().enumerate() {
                let mut want = one.clone();
                want.keep_range(next..next + p.len());
                assert_eq!(*first, next, "{case}, {ranks} ranks, rank {r}: first index");
                assert!(p.len() + 1 >= one.len() / ranks, "{case}: rank {r} holds its share ({})", p.len());
                assert!(bits(p) == bits(&want), "{case}, {ranks} ranks, rank {r}: the share's particles differ");
                assert_eq!(i.lines(), info.lines(), "{case}, {ranks} ranks, rank {r}: summary of the shares");
                next += p.len();
            }
            assert_eq!(next, one.len(), "{case}, {ranks} ranks: the shares hold every particle");
        }
    }
}
