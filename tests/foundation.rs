//! Units and the HDF5 snapshot round trip against their references: the table of
//! docs/validation/foundation.md (`python3 validation/test_tables.py foundation_tests`), each row
//! written by the test that asserts it. (The unit tests of `src/units.rs` and `src/io/snapshot.rs`
//! check the same relations inside the crate; these use only the public API.)

mod results;

use frozenflux::io::{self, SnapshotMeta};
use frozenflux::particles::{Kind, Particles};
use frozenflux::units::{cgs, electron_density_cgs, mu_ionised, rm_factor_rad_m2, temperature_k, UnitSystem};
use results::{fill, row, Table};
use std::f64::consts::PI;

const TABLE: Table = results::tables::FOUNDATION;

/// |x/y − 1|.
fn rel(x: f64, y: f64) -> f64 {
    (x / y - 1.0).abs()
}

#[test]
fn rm_factor_is_812() {
    // The paper's eq. (1) quotes 812 rad m⁻²; we derive it from e, m_e, c.
    const PAPER: f64 = 812.0;
    const TOL: f64 = 1e-3;
    let k = rm_factor_rad_m2();
    assert!(rel(k, PAPER) < TOL, "{k}");
    row(
        &TABLE,
        "rm_factor",
        vec![
            "RM factor of eq. (1) from e³/(2π m_e² c⁴) (CODATA e, m_e, c and the IAU kpc)".into(),
            fill("paper: {} rad m⁻²", &[PAPER], ".0f"),
            fill("{}", &[k], ".2f"),
            fill("{}", &[TOL], ".0e"),
        ],
    );
}

#[test]
fn gravitational_constant_in_cluster_units() {
    // GADGET-2 prints G = 43007.1 for kpc, 1e10 Msun, km/s (its M_sun = 1.989e33 g and
    // G = 6.672e-8 cgs; ours are the IAU 2015 M_sun and CODATA G).
    const GADGET2: f64 = 43007.1;
    const TOL: f64 = 2e-4;
    let u = UnitSystem::cluster();
    assert!(rel(u.g, GADGET2) < TOL, "G = {}", u.g);
    row(
        &TABLE,
        "gravity",
        vec![
            "G in kpc, 10¹⁰ M☉, km/s".into(),
            fill("GADGET-2 prints {} (M☉ = 1.989e33 g, G = 6.672e-8 cgs)", &[GADGET2], ".6g"),
            fill("{} with the IAU 2015 M☉ and CODATA G", &[u.g], ".7g"),
            fill("{} (relative difference {})", &[TOL, rel(u.g, GADGET2)], ".1e"),
        ],
    );
}

#[test]
fn magnetic_unit_gives_magnetic_pressure() {
    let u = UnitSystem::cluster();
    // 1 µG in code units, then B²/8π back in erg/cm³ must equal (1e-6)²/8π.
    let b_code = 1e-6 / u.magnetic_gauss();
    let p_code = b_code * b_code / (8.0 * PI);
    const TOL: f64 = 1e-12;
    let e = rel(p_code * u.pressure_cgs(), 1e-12 / (8.0 * PI));
    assert!(e < TOL, "{e:e}");
    row(
        &TABLE,
        "magnetic",
        vec![
            "magnetic field unit".into(),
            "B²/8π in erg cm⁻³".into(),
            fill("code B²/8π × P_unit = (1 µG)²/8π to {}; 1 code unit = {} µG", &[e, 1e6 * u.magnetic_gauss()], ".5g"),
            fill("{}", &[TOL], ".0e"),
        ],
    );
}

#[test]
fn critical_density_today() {
    // ρ_crit = 2.775e11 h² M☉/Mpc³ = 27.75 h² (1e10 M☉)/Mpc³ ... in code units per kpc³.
    const REF: f64 = 2.775e11; // h² M☉ Mpc⁻³
    const TOL: f64 = 1e-3;
    let u = UnitSystem::cluster();
    let rho = u.critical_density(u.hubble_code(1.0)) * 1e10 * 1e9;
    assert!(rel(rho, REF) < TOL, "{rho}");
    row(
        &TABLE,
        "rho_crit",
        vec![
            "ρ_crit(z=0)".into(),
            fill("{} h² M☉ Mpc⁻³", &[REF], ".4g"),
            fill("{} h² M☉ Mpc⁻³", &[rho], ".5g"),
            fill("{}", &[TOL], ".0e"),
        ],
    );
}

#[test]
fn electron_density_and_temperature() {
    let x = 0.76;
    const TOL: f64 = 1e-12;
    const MU: f64 = 0.5882; // 4/(3 + 5X) to four digits
    const TOL_MU: f64 = 1e-3;
    let ne = electron_density_cgs(cgs::M_P, x);
    assert!(rel(ne, (1.0 + x) / 2.0) < TOL, "{ne}");
    assert!(rel(mu_ionised(x), MU) < TOL_MU);
    assert!(rel(mu_ionised(x), 4.0 / (3.0 + 5.0 * x)) < TOL);
    // 1 keV gas: u = 3/2 kT/(μ m_p)
    let t = 1.160_45e7;
    let u_cgs = 1.5 * cgs::K_B * t / (mu_ionised(x) * cgs::M_P);
    let et = rel(temperature_k(u_cgs, 5.0 / 3.0, mu_ionised(x)), t);
    assert!(et < TOL, "{et:e}");
    row(
        &TABLE,
        "gas",
        vec![
            "n_e, μ of ionised gas (X = 0.76), T(u) of 1 keV gas".into(),
            "n_e = (1+X)/2 per m_p of gas, μ = 4/(3+5X), T = (2/3)μ m_p u/k".into(),
            fill(
                "relative errors {} (n_e), {} (μ), {} (T); μ = {}",
                &[rel(ne, (1.0 + x) / 2.0), rel(mu_ionised(x), 4.0 / (3.0 + 5.0 * x)), et, mu_ionised(x)],
                ".4g",
            ),
            fill("{}", &[TOL], ".0e"),
        ],
    );
}

/// Five gas, three dark-matter and one boundary particle with every gas field set.
fn sample() -> Particles {
    let mut p = Particles::new(3);
    for i in 0..5u64 {
        let x = i as f64;
        p.push(Kind::Gas, i + 1, 0.1 + x, [x, 2.0 * x + 0.3, -x], [1.0, x, 0.5]);
    }
    for i in 0..3u64 {
        p.push(Kind::DarkMatter, 100 + i, 2.0, [i as f64 * 1.7, 0.0, 1.0], [0.0, -3.0, 1.0]);
    }
    p.push(Kind::Boundary, 999, 50.0, [10.0, 10.0, 10.0], [0.0; 3]);
    for i in 0..5 {
        p.gas.u[i] = 0.5 + i as f64;
        p.gas.rho[i] = 1.5 * (i + 1) as f64;
        p.gas.h[i] = 0.25 * (i + 1) as f64;
        p.gas.b[i] = [1e-3 * i as f64, -2e-3, 3e-4];
        p.gas.div_b[i] = 1e-6 * i as f64;
    }
    p
}

#[test]
fn snapshot_round_trips() {
    let p = sample();
    let meta = SnapshotMeta { time: 0.2, units: UnitSystem::dimensionless(), ..Default::default() };
    let (q, _) = io::snapshot::decode_bytes(io::snapshot::encode(&p, &meta).unwrap()).unwrap();
    assert!(p == q, "non-cosmological round trip changed the particles");
    row(
        &TABLE,
        "round_trip",
        vec![
            format!("HDF5 snapshot round trip, non-cosmological, code units ({} particles, all gas fields)", p.len())
                .into(),
            "bit-for-bit".into(),
            "identical `Particles` after write + read".into(),
            "exact".into(),
        ],
    );
    let cosmo = SnapshotMeta {
        time: 0.5,
        redshift: 1.0,
        cosmological: true,
        hubble: 0.5,
        omega_m: 1.0,
        box_size: 100.0,
        ..Default::default()
    };
    let (q, m2) = io::snapshot::decode_bytes(io::snapshot::encode(&p, &cosmo).unwrap()).unwrap();
    assert!(m2.cosmological);
    const TOL: f64 = 1e-14;
    let mut worst = 0.0f64;
    for i in 0..p.len() {
        for c in 0..3 {
            let (x, y) = (p.pos[i][c], q.pos[i][c]);
            assert!((x - y).abs() <= TOL * x.abs().max(1.0), "{x} {y}");
            worst = worst.max((x - y).abs() / x.abs().max(1.0));
        }
        assert!((p.mass[i] - q.mass[i]).abs() <= TOL * p.mass[i]);
        worst = worst.max((p.mass[i] - q.mass[i]).abs() / p.mass[i]);
    }
    assert_eq!(p.id, q.id);
    row(
        &TABLE,
        "round_trip_cosmological",
        vec![
            "HDF5 round trip, cosmological (a = 0.5, h = 0.5)".into(),
            "comoving kpc/h storage".into(),
            fill("largest relative change of positions and masses {} (one multiply and divide)", &[worst], ".1e"),
            fill("{}", &[TOL], ".0e"),
        ],
    );
}
