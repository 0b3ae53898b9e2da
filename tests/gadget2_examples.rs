//! The GADGET-2 example ICs read with the numbers in data/gadget2-examples/README.md.

mod results;
use frozenflux::io;
use frozenflux::particles::Kind;
use std::path::PathBuf;

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/gadget2-examples/ICs").join(format!("{name}_littleendian.dat"))
}

#[test]
fn gassphere() {
    let (p, meta) = io::read_any(&example("gassphere")).unwrap();
    assert_eq!(p.count(Kind::Gas), 1472);
    assert_eq!(p.len(), 1472);
    const TOL_M: f64 = 1e-7;
    const TOL_SUM: f64 = 1e-4;
    const TOL_U: f64 = 1e-7;
    const TOL_R: f64 = 1e-3;
    assert!((p.mass[0] - 6.793e-4).abs() < TOL_M);
    assert!((p.total_mass(Kind::Gas) - 1.0).abs() < TOL_SUM);
    assert!(p.gas.u.iter().all(|&u| (u - 0.05).abs() < TOL_U));
    assert!(p.vel.iter().all(|v| *v == [0.0; 3]));
    assert_eq!(p.id.first(), Some(&1));
    assert_eq!(p.id.last(), Some(&1472));
    let rmax = p.pos.iter().map(|x| x.iter().map(|c| c.abs()).fold(0.0, f64::max)).fold(0.0, f64::max);
    assert!((rmax - 0.927).abs() < TOL_R);
    assert!(!meta.cosmological);
    results::row(
        &results::tables::FOUNDATION,
        "gassphere",
        vec![
            "GADGET-2 example ICs: gassphere".into(),
            "`data/gadget2-examples/README.md`: 1472 gas, m = 6.793e-4, Σm = 1, u = 0.05, ids 1…1472, |x| ≤ 0.927"
                .into(),
            results::fill(
                "{} gas, m = {}, Σm = {}, u = {}, |x|_max = {}",
                &[p.len() as f64, p.mass[0], p.total_mass(Kind::Gas), p.gas.u[0], rmax],
                ".4g",
            ),
            results::fill("counts exact; m {}, Σm {}, u {}, |x| {} (absolute)", &[TOL_M, TOL_SUM, TOL_U, TOL_R], ".0e"),
        ],
    );
}

#[test]
fn galaxy() {
    let (p, _) = io::read_any(&example("galaxy")).unwrap();
    assert_eq!(p.count(Kind::DarkMatter), 40000);
    assert_eq!(p.count(Kind::Boundary), 20000); // GADGET type 2 (disk) → PartType2
    const TOL_M: f64 = 1e-8;
    const TOL_SUM: (f64, f64) = (0.01, 0.001);
    assert!((p.mass[0] - 1.04634e-3).abs() < TOL_M);
    assert!((p.total_mass(Kind::DarkMatter) - 41.85).abs() < TOL_SUM.0);
    assert!((p.total_mass(Kind::Boundary) - 4.650).abs() < TOL_SUM.1);
    assert!((p.mass[40000] - 2.3252e-4).abs() < TOL_M);
    results::row(
        &results::tables::FOUNDATION,
        "galaxy",
        vec![
            "GADGET-2 example ICs: galaxy".into(),
            "40000 halo + 20000 disk, m = 1.04634e-3 / 2.3252e-4, Σm = 41.85 / 4.650".into(),
            results::fill(
                "{} + {}, m = {} / {}, Σm = {} / {}",
                &[
                    p.count(Kind::DarkMatter) as f64,
                    p.count(Kind::Boundary) as f64,
                    p.mass[0],
                    p.mass[40000],
                    p.total_mass(Kind::DarkMatter),
                    p.total_mass(Kind::Boundary),
                ],
                ".6g",
            ),
            results::fill("counts exact; m {}, Σm {} / {} (absolute)", &[TOL_M, TOL_SUM.0, TOL_SUM.1], ".0e"),
        ],
    );
}

#[test]
fn lcdm_gas() {
    let (p, meta) = io::read_any(&example("lcdm_gas")).unwrap();
    assert_eq!(p.count(Kind::Gas), 32768);
    assert_eq!(p.count(Kind::DarkMatter), 32768);
    const TOL_M: (f64, f64) = (1e-4, 1e-3);
    const TOL_A: f64 = 1e-6;
    assert!((p.mass[0] - 4.23508).abs() < TOL_M.0);
    assert!((p.mass[40000] - 27.528).abs() < TOL_M.1);
    assert!(meta.cosmological);
    assert!((meta.time - 0.0909091).abs() < TOL_A);
    assert!((meta.redshift - 10.0).abs() < 1e-9);
    // comoving coordinates within [0, 50000) kpc/h; physical = comoving × a (h taken as 1)
    let xmax = p.pos.iter().map(|x| x[0].max(x[1]).max(x[2])).fold(0.0, f64::max);
    assert!(xmax < 50000.0 * meta.time && xmax > 0.9 * 50000.0 * meta.time);
    assert!(p.gas.u.iter().all(|&u| u == 0.0));
    results::row(
        &results::tables::FOUNDATION,
        "lcdm_gas",
        vec![
            "GADGET-2 example ICs: lcdm_gas".into(),
            "32768 gas + 32768 DM, m = 4.23508 / 27.528, a = 0.0909091 (z = 10), 50 Mpc/h box".into(),
            results::fill(
                "{} + {}, m = {} / {}, a = {}, largest comoving coordinate {} kpc/h",
                &[
                    p.count(Kind::Gas) as f64,
                    p.count(Kind::DarkMatter) as f64,
                    p.mass[0],
                    p.mass[40000],
                    meta.time,
                    xmax / meta.time,
                ],
                ".6g",
            ),
            results::fill(
                "counts exact; m {} / {}, a {} (absolute); box 0.9–1 × 50000 kpc/h",
                &[TOL_M.0, TOL_M.1, TOL_A],
                ".0e",
            ),
        ],
    );
}

#[test]
fn convert_round_trip_keeps_counts_masses_ids() {
    let (p, meta) = io::read_any(&example("lcdm_gas")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("lcdm.hdf5");
    io::write_snapshot(&out, &p, &meta).unwrap();
    let (q, m2) = io::read_any(&out).unwrap();
    assert_eq!(p.id, q.id);
    assert_eq!(p.kind, q.kind);
    assert_eq!(m2.time, meta.time);
    for i in (0..p.len()).step_by(997) {
        assert!((p.mass[i] - q.mass[i]).abs() <= 1e-14 * p.mass[i]);
        for c in 0..3 {
            assert!((p.pos[i][c] - q.pos[i][c]).abs() <= 1e-12 * p.pos[i][c].abs().max(1.0));
            assert!((p.vel[i][c] - q.vel[i][c]).abs() <= 1e-12 * p.vel[i][c].abs().max(1.0));
        }
    }
}
