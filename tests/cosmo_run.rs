//! A cosmological run in CI (issue 11, item 8): the demo's zoom generator at reduced size, run
//! from z = 15 to 0 through the `run` driver, with what must hold at any resolution:
//! - the run reaches z = 0 and writes its snapshots and halo catalogues;
//! - the seed field on the gas at z_init is the requested ⟨B²⟩^½ = 1 nG (comoving);
//! - the energy ledger of the isolated sphere closes: K + U + W + E_B stays within 1% of |W| at
//!   the start (Newtonian energy of an isolated system; the total itself is a near-cancellation
//!   of K and W, ~2% of |W|, so it is not the scale; measured 0.1%);
//! - the main halo at z = 0 is clean: at most 1% of its M200 in boundary particles;
//! - the run analyses its own snapshots at the end (`analysis.after_run`), as the demo does.
//!
//! Flux freezing itself is tested against analytic answers in `tests/flux_freezing.rs`; at this
//! resolution every gas particle is compressed at some time, so no "never compressed" gas
//! exists to test it on here (docs/validation/cluster.md).

use frozenflux::config::Config;
use frozenflux::io::read_snapshot;
use frozenflux::run::{run, RunOptions};

fn csv_column(text: &str, name: &str) -> Vec<f64> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name} in {header:?}"));
    lines.map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect()
}

#[test]
fn reduced_zoom_runs_to_z0_clean_with_a_closed_energy_ledger() {
    let dir = tempfile::tempdir().unwrap();
    // run.seed = 5: a realisation whose 512-cell region holds a site the zoom accepts (the
    // default seed's does not at this size; it is refused with the numbers)
    let set: Vec<String> =
        ["ic.n_high_res=512", "ic.n_boundary=512", "ic.b_kind=chaotic", "output.n_snapshots=3", "run.seed=5"]
            .iter()
            .map(|s| s.to_string())
            .collect();
    let cfg = Config::load(None, &set).unwrap();
    let opts = RunOptions {
        out: dir.path().to_path_buf(),
        restart: false,
        quiet: true,
        base_dir: dir.path().to_path_buf(),
        params_text: cfg.to_commented_toml(),
    };
    let report = run(&cfg, &opts).unwrap();
    assert_eq!(report.snapshots.len(), 4, "z_init + 3 outputs");

    let (first, meta0) = read_snapshot(&report.snapshots[0]).unwrap();
    let (last, meta1) = read_snapshot(&report.snapshots[3]).unwrap();
    assert!((meta0.redshift - 15.0).abs() < 1e-9 && meta1.redshift.abs() < 1e-9, "z = 15 → 0");
    assert_eq!(first.n_gas(), last.n_gas());

    // seed: rms of the comoving field B a² over the gas particles (the reader gives code units)
    let gauss = meta0.units.magnetic_gauss();
    let a0 = 1.0 / 16.0;
    let ms: f64 =
        first.gas.b.iter().map(|b| b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sum::<f64>() / first.n_gas() as f64;
    let rms_comoving = ms.sqrt() * gauss * a0 * a0;
    assert!((rms_comoving / 1e-9 - 1.0).abs() < 1e-3, "seed ⟨B²⟩^½ = {rms_comoving:e} G comoving, asked 1e-9");

    let energies = std::fs::read_to_string(dir.path().join("energies.csv")).unwrap();
    let total = csv_column(&energies, "total");
    let w0 = csv_column(&energies, "potential")[0];
    let e0 = total[0];
    let worst = total.iter().map(|e| (e - e0).abs() / w0.abs()).fold(0.0, f64::max);
    assert!(worst < 0.01, "energy ledger: max |E − E0|/|W0| = {worst}");

    let halos = std::fs::read_to_string(dir.path().join("halos_003.csv")).unwrap();
    let frac = csv_column(&halos, "m200_boundary_frac");
    let m200 = csv_column(&halos, "m200_msun");
    println!("main halo M200 = {:.3e} Msun, boundary fraction {:.2e}; energy drift {worst:.2e}", m200[0], frac[0]);
    assert!(frac[0] <= 0.01, "main halo contaminated: {} of M200 in boundary particles", frac[0]);

    // analysis.after_run: the run analysed its own snapshots (what the demo shows its user)
    let an = dir.path().join("analysis");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(an.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["snapshots"].as_array().map(|a| a.len()), Some(4), "every snapshot analysed");
    for f in ["fig2_growth.png", "snap_003/rm_z.png", "snap_003/fig3_bslice_z.png"] {
        assert!(an.join(f).exists(), "analysis/{f} missing");
    }
}
