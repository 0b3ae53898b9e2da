//! The command-line contract: params round trip, validation messages, info, convert, refusals.

mod results;
use std::path::PathBuf;
use std::process::Command;

/// The command-line table of docs/validation/analysis.md (`python3 validation/test_tables.py
/// analysis_cli_tests`): rows written by the `analyse` tests below after their assertions.
const ANALYSE_TABLE: results::Table = results::Table {
    name: "analysis_cli_tests",
    columns: &[("check", ""), ("measured", "")],
    rows: &["default_framing", "gas_only", "flags", "params", "nbody"],
    notes: "",
};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frozenflux"))
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("data/gadget2-examples/ICs").join(format!("{name}_littleendian.dat"))
}

#[test]
fn params_prints_a_file_that_checks() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin().arg("params").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("[sph]") && text.contains("# Adiabatic index"));
    let f = dir.path().join("p.toml");
    std::fs::write(&f, &text).unwrap();
    let chk = bin().args(["params", "--check"]).arg(&f).output().unwrap();
    assert!(chk.status.success(), "{}", String::from_utf8_lossy(&chk.stderr));
}

#[test]
fn params_check_refuses_unknown_key_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, "[sph]\ngamma = 1.4\nneighbours = 50\n[gravity]\nsoftening_gas = -1.0\n").unwrap();
    let chk = bin().args(["params", "--check"]).arg(&f).output().unwrap();
    assert!(!chk.status.success());
    let err = String::from_utf8(chk.stderr).unwrap();
    assert!(err.contains("bad.toml:3: sph.neighbours"), "{err}");
    assert!(err.contains("unknown key"), "{err}");
    assert!(err.contains("bad.toml:5: gravity.softening_gas = -1"), "{err}");
    assert!(err.contains(">= 0"), "{err}");
}

#[test]
fn info_prints_counts_of_the_gadget2_examples() {
    for (name, want) in [
        ("gassphere", vec!["1472"]),
        ("galaxy", vec!["40000", "20000", "60000 in total"]),
        ("lcdm_gas", vec!["32768", "65536 in total", "z = 10"]),
    ] {
        let out = bin().arg("info").arg(example(name)).output().unwrap();
        assert!(out.status.success());
        let text = String::from_utf8(out.stdout).unwrap();
        for w in want {
            assert!(text.contains(w), "{name}: {w} missing in\n{text}");
        }
    }
}

#[test]
fn convert_refuses_to_overwrite_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("gs.hdf5");
    let ok = bin().arg("convert").arg(example("gassphere")).arg(&out).output().unwrap();
    assert!(ok.status.success());
    let before = std::fs::read(&out).unwrap();
    let again = bin().arg("convert").arg(example("galaxy")).arg(&out).output().unwrap();
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("refusing to overwrite"));
    assert_eq!(std::fs::read(&out).unwrap(), before);
    let forced = bin().arg("convert").arg(example("galaxy")).arg(&out).arg("--force").output().unwrap();
    assert!(forced.status.success());
}

#[test]
fn run_refuses_a_directory_with_snapshots() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("snap_000.hdf5");
    std::fs::write(&snap, b"precious").unwrap();
    let out = bin().arg("run").arg("--out").arg(dir.path()).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("refusing to overwrite"));
    assert_eq!(std::fs::read(&snap).unwrap(), b"precious");
}

#[test]
fn unknown_problem_lists_known_ones() {
    let out = bin().args(["problem", "no-such-test"]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("sod"));
}

#[test]
fn run_from_gadget_file_then_restart_to_a_later_time() {
    let dir = tempfile::tempdir().unwrap();
    let ex = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/gadget2-gassphere.toml");
    let common = ["--set", "output.n_snapshots=2", "--set", "output.force=false", "--set", "gravity.solver=direct"];
    let first = bin()
        .arg("-q")
        .arg("run")
        .arg(&ex)
        .arg("--out")
        .arg(dir.path())
        .args(common)
        .args(["--set", "run.t_end=0.04"])
        .output()
        .unwrap();
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    for k in 0..=2 {
        assert!(dir.path().join(format!("snap_{k:03}.hdf5")).exists());
    }
    let snap1 = std::fs::read(dir.path().join("snap_001.hdf5")).unwrap();
    // Continue from the checkpoint to t = 0.08: outputs at 0.0, 0.04, 0.08 → only snap_002 is new.
    let second = bin()
        .arg("-q")
        .arg("run")
        .arg(&ex)
        .arg("--out")
        .arg(dir.path())
        .arg("--restart")
        .args(common)
        .args(["--set", "run.t_end=0.08", "--set", "output.n_snapshots=2"])
        .output()
        .unwrap();
    assert!(second.status.success(), "{}", String::from_utf8_lossy(&second.stderr));
    assert_eq!(std::fs::read(dir.path().join("snap_001.hdf5")).unwrap(), snap1, "earlier snapshot untouched");
    let (p, meta) = frozenflux::io::read_any(&dir.path().join("snap_002.hdf5")).unwrap();
    assert!((meta.time - 0.08).abs() < 1e-9, "{}", meta.time);
    assert_eq!(p.len(), 1472);
    let energies = std::fs::read_to_string(dir.path().join("energies.csv")).unwrap();
    let last: Vec<f64> = energies.lines().last().unwrap().split(',').map(|x| x.parse().unwrap()).collect();
    assert!((last[0] - 0.08).abs() < 1e-9);
    // Evrard sphere starts at E = -0.652 + 0.05 with G = 1; energy stays close while nothing collapses.
    assert!((last[5] + 0.602).abs() < 0.01, "total energy {}", last[5]);
}

#[path = "analysis_support/mod.rs"]
mod analysis_support;

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A summary.json; for `analyse` of one snapshot, that snapshot's entry.
fn json(path: &std::path::Path) -> serde_json::Value {
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    match v.get("snapshots") {
        Some(s) => s[0].clone(),
        None => v,
    }
}

#[test]
fn params_demo_prints_the_file_run_uses_without_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = bin().args(["params", "--demo"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.starts_with("# The built-in demo"), "{text}");
    let cfg = frozenflux::config::Config::from_str_with(&text, "demo.toml", &[]).unwrap();
    assert_eq!(cfg, frozenflux::config::Config::load(None, &[]).unwrap(), "the demo file is what `run` runs");
    let f = dir.path().join("demo.toml");
    std::fs::write(&f, &text).unwrap();
    assert!(bin().args(["params", "--check"]).arg(&f).output().unwrap().status.success());
}

#[test]
fn problem_help_is_the_problems_own() {
    let help = |name: &str| {
        let o = bin().args(["problem", name, "--help"]).output().unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        String::from_utf8(o.stdout).unwrap()
    };
    let sod = help("sod");
    assert!(sod.contains("Sod (1978)") && sod.contains("particles in the dense half") && sod.contains("exact Riemann"));
    let plummer = help("plummer");
    assert!(plummer.contains("Plummer sphere") && plummer.contains("number of particles (default 10000)"));
    assert!(plummer.contains("Lagrangian radii") && !plummer.contains("Sod"));
    for text in [&sod, &plummer] {
        assert!(text.contains("--t-end") && text.contains("--set"), "generic options listed too:\n{text}");
    }
    let all = bin().args(["problem", "--help"]).output().unwrap();
    let all = String::from_utf8(all.stdout).unwrap();
    for name in frozenflux::problems::PROBLEMS.iter().map(|p| p.name) {
        assert!(all.contains(name), "{name} missing in\n{all}");
    }
    let bad = bin().args(["problem", "nope", "--help"]).output().unwrap();
    assert!(!bad.status.success() && stderr(&bad).contains("known problems: sod"));
}

#[test]
fn problem_honours_run_threads() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin()
        .args(["problem", "sod", "--n", "40", "--t-end", "0.01", "--set", "run.threads=1", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("1 thread(s)"), "{}", stderr(&o));
    let bad = bin().args(["problem", "sod", "--set", "run.threads=-2", "--out"]).arg(dir.path()).output().unwrap();
    assert!(!bad.status.success() && stderr(&bad).contains("run.threads"), "{}", stderr(&bad));
}

#[test]
fn output_redshifts_outside_the_run_are_refused_by_value() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("z.toml");
    std::fs::write(
        &f,
        "[run]\ncosmological = true\n[cosmology]\nz_init = 15.0\n[output]\nredshifts = [20.0, 0.5, 0.5]\n",
    )
    .unwrap();
    let o = bin().args(["params", "--check"]).arg(&f).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("z.toml:6: output.redshifts = [20.0, 0.5, 0.5]: 20 is outside the run's range"), "{e}");
    assert!(e.contains("cosmology.z_final = 0 <= z < cosmology.z_init = 15"), "{e}");
    assert!(e.contains("0.5 is listed twice"), "{e}");
    let run = bin().arg("run").arg(&f).arg("--out").arg(dir.path().join("o")).output().unwrap();
    assert!(!run.status.success() && stderr(&run).contains("20 is outside"), "{}", stderr(&run));
    assert!(!dir.path().join("o/snap_000.hdf5").exists());
}

#[test]
fn cleaning_in_a_comoving_periodic_run_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let ex = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples/gadget2-lcdm_gas.toml");
    let o = bin().arg("run").arg(&ex).args(["--set", "mhd.cleaning=true", "--out"]).arg(dir.path()).output().unwrap();
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("mhd.cleaning = true") && e.contains("periodic comoving") && e.contains("comoving factors"),
        "{e}"
    );
}

/// A magnetised β-model cluster (gas only, 7,208 particles) written as a snapshot; with
/// `dm_factor > 0` a dark-matter particle of `dm_factor` times the gas mass sits beside each gas one.
fn toy_snapshot(path: &std::path::Path, meta: &frozenflux::io::SnapshotMeta, dm_factor: f64) {
    use analysis_support::*;
    let rmax = 360.0;
    let rho = beta_model(2e-2, 100.0, 2.0 / 3.0, rmax);
    let mut p = lattice([-rmax; 3], [rmax; 3], 30.0, 1.2, rho, random_field(b_code(2.0), 60.0, 300.0, 20, 7));
    if dm_factor > 0.0 {
        for i in 0..p.n_gas() {
            let (x, m) = (p.pos[i], p.mass[i]);
            p.push(
                frozenflux::particles::Kind::DarkMatter,
                100_000 + i as u64,
                dm_factor * m,
                [x[0] + 15.0, x[1], x[2]],
                [0.0; 3],
            );
        }
    }
    frozenflux::io::write_snapshot(path, &p, meta).unwrap();
}

fn eds_meta(z: f64) -> frozenflux::io::SnapshotMeta {
    frozenflux::io::SnapshotMeta {
        cosmological: true,
        time: 1.0 / (1.0 + z),
        redshift: z,
        hubble: 0.5,
        omega_m: 1.0,
        params: frozenflux::config::Config::default_toml(),
        ..Default::default()
    }
}

/// `analyse` with small maps and few beams unless `flags` set them.
fn analyse(snap: &std::path::Path, out: &std::path::Path, flags: &[&str]) -> std::process::Output {
    let mut cmd = bin();
    cmd.arg("-q").arg("analyse").arg(snap).arg("--out").arg(out).args(flags);
    for (k, v) in [("--pixels", "32"), ("--beams", "100")] {
        if !flags.contains(&k) {
            cmd.args([k, v]);
        }
    }
    cmd.output().unwrap()
}

#[test]
fn analyse_flags_frame_the_maps() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("toy.hdf5");
    toy_snapshot(&snap, &eds_meta(0.0), 5.0);
    // default framing: 1.2 R200 of the main halo
    let o = analyse(&snap, &dir.path().join("a"), &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&dir.path().join("a/summary.json"));
    let r200 = s["r200_kpc"].as_f64().unwrap();
    const TOL_FRAME: f64 = 1e-9;
    let width = s["map_width_kpc"].as_f64().unwrap();
    assert!((width - 1.2 * r200).abs() < TOL_FRAME * r200, "{s}");
    results::row(
        &ANALYSE_TABLE,
        "default_framing",
        vec![
            "default framing = 1.2 R200 of the main halo (with dark matter)".into(),
            results::fill(
                "map side {} kpc = {} R200 (R200 = {} kpc; asserted to {})",
                &[width, width / r200, r200, TOL_FRAME],
                ".6g",
            ),
        ],
    );
    // a gas-only object has no virial R200: one Abell radius (1.5/h Mpc = 3 Mpc for h = 0.5)
    let gas_only = dir.path().join("gas.hdf5");
    toy_snapshot(&gas_only, &eds_meta(0.0), 0.0);
    let o = analyse(&gas_only, &dir.path().join("g"), &["--axes", "z"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&dir.path().join("g/summary.json"));
    assert_eq!(s["map_width_kpc"].as_f64().unwrap(), 3000.0, "{}", s["map_width_rule"]);
    results::row(
        &ANALYSE_TABLE,
        "gas_only",
        vec![
            "gas-only object (no virial R200)".into(),
            results::fill(
                "map side = one Abell radius = {} kpc (h = 0.5)",
                &[s["map_width_kpc"].as_f64().unwrap()],
                ".0f",
            ),
        ],
    );
    // explicit width, centre, one axis, top-hat beam
    let o = analyse(
        &snap,
        &dir.path().join("b"),
        &["--width", "0.5 Mpc", "--centre", "10,0,-10", "--axes", "z", "--beam", "tophat", "--beam-width", "20"],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&dir.path().join("b/summary.json"));
    assert_eq!(s["map_width_kpc"].as_f64().unwrap(), 500.0);
    assert_eq!(s["map_centre_kpc"], serde_json::json!([10.0, 0.0, -10.0]));
    assert_eq!(s["axes"].as_array().unwrap().len(), 1);
    assert_eq!(s["beam"]["shape"], "tophat");
    assert!(dir.path().join("b/sigma_z.fits").exists() && !dir.path().join("b/sigma_x.fits").exists());
    let centre: Vec<f64> = s["map_centre_kpc"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    results::row(
        &ANALYSE_TABLE,
        "flags",
        vec![
            "`--width \"0.5 Mpc\" --centre 10,0,-10 --axes z --beam tophat --beam-width 20`".into(),
            results::fill(
                "side {} kpc, centre ({}, {}, {}), only z maps, top-hat beam in summary",
                &[s["map_width_kpc"].as_f64().unwrap(), centre[0], centre[1], centre[2]],
                ".6g",
            ),
        ],
    );
    // the same from a parameter file
    let f = dir.path().join("an.toml");
    std::fs::write(&f, "[analysis]\nmap_width = \"2 abell\"\naxes = [\"x\"]\naxis = \"x\"\n").unwrap();
    let o = analyse(&snap, &dir.path().join("c"), &["--params", f.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let s = json(&dir.path().join("c/summary.json"));
    assert_eq!(s["map_width_kpc"].as_f64().unwrap(), 2.0 * 3000.0);
    assert_eq!(s["primary_axis"], "x");
    assert!(dir.path().join("c/fig3_bslice_x.png").exists());
    results::row(
        &ANALYSE_TABLE,
        "params",
        vec![
            "`--params` with `map_width = \"2 abell\"`, `axis = \"x\"`".into(),
            results::fill("side {} kpc, slice `fig3_bslice_x.png`", &[s["map_width_kpc"].as_f64().unwrap()], ".0f"),
        ],
    );
}

#[test]
fn analyse_refuses_bad_options_by_key_value_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("toy.hdf5");
    toy_snapshot(&snap, &eds_meta(0.0), 0.0);
    for (flags, want) in [
        (vec!["--pixels", "2"], "analysis.pixels = 2: must be in [8, 16384]"),
        (vec!["--width", "3 parsec"], "analysis.map_width = \"3 parsec\""),
        (vec!["--axes", "x,w"], "analysis.axes"),
        (vec!["--centre", "1,2"], "three finite numbers"),
        (vec!["--halo", "9"], "analysis.halo = 9: the catalogue has"),
        (vec!["--beam", "square"], "analysis.beam"),
    ] {
        let o = analyse(&snap, &dir.path().join("x"), &flags);
        assert!(!o.status.success(), "{flags:?} accepted");
        assert!(stderr(&o).contains(want), "{flags:?}: {}", stderr(&o));
    }
    let f = dir.path().join("bad.toml");
    std::fs::write(&f, "[analysis]\npixels = 64\nhydrogen_fraction = 2.0\n").unwrap();
    let o = analyse(&snap, &dir.path().join("x"), &["--params", f.to_str().unwrap()]);
    assert!(stderr(&o).contains("bad.toml:3: analysis.hydrogen_fraction = 2.0: must be in [0, 1]"), "{}", stderr(&o));
}

#[test]
fn analyse_as_z0_rereads_a_z1_output_the_papers_way() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("z1.hdf5");
    toy_snapshot(&snap, &eds_meta(1.0), 5.0);
    let plain = analyse(&snap, &dir.path().join("plain"), &[]);
    assert!(plain.status.success(), "{}", stderr(&plain));
    let o = analyse(&snap, &dir.path().join("z0"), &["--as-z0"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (json(&dir.path().join("plain/summary.json")), json(&dir.path().join("z0/summary.json")));
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} in {v}"));
    assert_eq!(f(&a, "redshift"), 1.0);
    assert_eq!(f(&b, "redshift"), 0.0);
    // EdS: H(z) = H0 (1+z)^{3/2}, so hubble 0.5 → 0.5·2^{3/2}; Ω unchanged; D(z)/D(0) = 1/(1+z)
    let h = 0.5 * 2f64.powf(1.5);
    let z0 = &b["as_z0"];
    assert!((f(z0, "hubble_as_z0") / h - 1.0).abs() < 1e-12, "{z0}");
    assert!((f(z0, "omega_m_as_z0") - 1.0).abs() < 1e-12 && f(z0, "omega_lambda_as_z0") == 0.0);
    assert!((f(z0, "normalisation_factor_D_z_over_D_0") - 0.5).abs() < 1e-6, "{z0}");
    assert!((f(z0, "sigma8_as_z0") - 0.6).abs() < 1e-6, "{z0}");
    // the Abell radius 1.5/h Mpc follows the new h; ρ_crit = 3H(z)²/8πG, hence R200 and M200, do not move
    assert!((f(&a, "abell_radius_kpc") - 3000.0).abs() < 1e-9);
    assert!((f(&b, "abell_radius_kpc") - 1500.0 / h).abs() < 1e-9);
    for k in ["m200_msun", "r200_kpc", "rho_crit_code"] {
        assert!((f(&a, k) / f(&b, k) - 1.0).abs() < 1e-12, "{k}: {} vs {}", f(&a, k), f(&b, k));
    }
    // thermal and synchrotron emission are local; the inverse-Compton check sees the z = 0 CMB
    let (ea, eb) = (&a["emission"], &b["emission"]);
    assert_eq!(f(ea, "l_thermal_0p1_2p4kev_erg_s"), f(eb, "l_thermal_0p1_2p4kev_erg_s"));
    assert_eq!(f(ea, "l_sync_1p4ghz_erg_s_hz"), f(eb, "l_sync_1p4ghz_erg_s_hz"));
    assert!(f(eb, "l_ic_0p1_2p4kev_erg_s") < f(ea, "l_ic_0p1_2p4kev_erg_s"));
    // a non-cosmological snapshot has no redshift to re-read
    let flat = dir.path().join("flat.hdf5");
    toy_snapshot(&flat, &frozenflux::io::SnapshotMeta { hubble: 0.5, ..Default::default() }, 0.0);
    let o = analyse(&flat, &dir.path().join("flat"), &["--as-z0"]);
    assert!(!o.status.success() && stderr(&o).contains("not cosmological"), "{}", stderr(&o));
}

#[test]
fn analyse_an_nbody_snapshot_gives_its_halo_catalogue_and_dm_map() {
    let dir = tempfile::tempdir().unwrap();
    let snap = dir.path().join("galaxy.hdf5");
    assert!(bin().arg("convert").arg(example("galaxy")).arg(&snap).output().unwrap().status.success());
    let o = bin().arg("-q").arg("analyse").arg(&snap).arg("--out").arg(dir.path().join("a")).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let halos = std::fs::read_to_string(dir.path().join("a/halos.csv")).unwrap();
    assert!(halos.lines().count() >= 2, "{halos}");
    let s = json(&dir.path().join("a/summary.json"));
    assert_eq!(s["n_gas"], 0);
    assert!(s["m200_msun"].as_f64().unwrap() > 0.0 && s["gas_products_skipped"].is_string(), "{s}");
    assert!(!dir.path().join("a/sigma_z.fits").exists());
    // the collisionless view: a dark-matter surface density map
    for f in ["a/dm_sigma_z.fits", "a/dm_sigma_z.png"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
    results::row(
        &ANALYSE_TABLE,
        "nbody",
        vec![
            "N-body snapshot (GADGET-2 `galaxy`, collisionless particles only)".into(),
            results::fill(
                "`halos.csv` ({} halos) and `summary.json` (M200 = {} M☉, `gas_products_skipped`), no gas maps; \
                 a dark-matter surface density map `dm_sigma_z`",
                &[(halos.lines().count() - 1) as f64, s["m200_msun"].as_f64().unwrap()],
                ".3g",
            ),
        ],
    );
}
