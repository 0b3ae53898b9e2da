//! Exact restart (issue 14): a run stopped at a checkpoint and continued with `run --restart`
//! writes the same bytes, snapshot for snapshot, as a run that was never stopped — for a hydro
//! run with the tree's refresh and relative criterion (GADGET-2's gassphere), an MHD run with
//! divergence cleaning (toy cluster) and a cosmological zoom run. Also: SIGTERM writes a
//! checkpoint and exits cleanly, and a SIGKILL in the middle of a snapshot or checkpoint write
//! leaves the previous files intact and the restart still exact.

mod results;
use frozenflux::config::Config;
use frozenflux::run::{run, RunOptions, Stopped};
use std::path::{Path, PathBuf};

/// The exact-restart table of docs/validation/run.md (`python3 validation/test_tables.py
/// run_restart_tests`): one row per test below, written after its byte-for-byte comparison.
const TABLE: results::Table = results::Table {
    name: "run_restart_tests",
    columns: &[("run", ""), ("set-up", ""), ("steps", "d"), ("stopped at step", ""), ("outputs compared", "")],
    rows: &["hydro", "mhd", "cosmological", "extension"],
    notes: "",
};

/// `--set` overrides as the set-up column shows them.
fn shown(list: &[&str]) -> String {
    list.iter().map(|s| format!("`{s}`")).collect::<Vec<_>>().join(", ")
}

/// Record the row of one stopped-and-restarted run.
fn restart_row(key: &str, run: &str, setup: String, steps: u64, stopped: String, files: usize) {
    results::row(
        &TABLE,
        key,
        vec![
            run.into(),
            setup.into(),
            (steps as f64).into(),
            stopped.into(),
            format!("{files} files byte-identical").into(),
        ],
    );
}

fn example(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("examples").join(name)
}

fn sets(list: &[&str]) -> Vec<String> {
    list.iter().map(|s| s.to_string()).collect()
}

/// One `run` in this process; the parameter text written into snapshots is fixed, so runs that
/// differ only in `run.max_steps` can be compared byte for byte.
fn run_here(out: &Path, params: &Path, set: &[String], restart: bool) -> anyhow::Result<frozenflux::run::RunReport> {
    let cfg = Config::load(Some(params), set)?;
    let opts = RunOptions {
        out: out.to_path_buf(),
        restart,
        quiet: true,
        base_dir: params.parent().unwrap().to_path_buf(),
        params_text: "restart test".into(),
    };
    run(&cfg, &opts)
}

/// Every output file of a run directory (snapshots, halo catalogues, energies), sorted by name.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

/// Asserts that the two directories hold the same files, byte for byte; returns their number.
fn assert_same_outputs(a: &Path, b: &Path) -> usize {
    let (oa, ob) = (outputs(a), outputs(b));
    let names = |o: &[(String, Vec<u8>)]| o.iter().map(|x| x.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&oa), names(&ob), "the same files");
    for ((name, x), (_, y)) in oa.iter().zip(&ob) {
        assert!(x == y, "{name} differs between the uninterrupted and the restarted run");
    }
    oa.len()
}

/// Uninterrupted run vs the same run stopped by `run.max_steps = stop_at` and restarted
/// (with the limit lifted); returns the steps of the uninterrupted run and the number of output
/// files compared. With `mid_block`, the stop must fall inside a block of several occupied time bins.
fn stop_and_restart_is_exact(params: &Path, common: &[&str], stop_at: u64, mid_block: bool) -> (u64, usize) {
    let (straight, stopped) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let report = run_here(straight.path(), params, &sets(common), false).unwrap();
    assert!(report.steps > stop_at, "the run must outlast the stop ({} steps)", report.steps);

    let mut limited = sets(common);
    limited.push(format!("run.max_steps={stop_at}"));
    let err = run_here(stopped.path(), params, &limited, false).unwrap_err();
    let stop = err.downcast_ref::<Stopped>().unwrap_or_else(|| panic!("stopped by max_steps, got {err:#}"));
    assert_eq!(stop.steps, stop_at);
    let saved = frozenflux::io::checkpoint::Record::read(&stop.checkpoint).unwrap();
    let integ = saved.record("integrator").unwrap();
    if mid_block {
        assert!(integ.has("block"), "the stop falls inside a block");
        let mut bins = integ.u8s("bin", None).unwrap().to_vec();
        bins.sort_unstable();
        bins.dedup();
        assert!(bins.len() >= 2, "several time bins occupied: {bins:?}");
    }
    // still limited: stops again at once, at the same place
    let again = run_here(stopped.path(), params, &limited, true).unwrap_err();
    assert_eq!(again.downcast_ref::<Stopped>().map(|s| s.steps), Some(stop_at));

    let mut unlimited = sets(common);
    unlimited.push("run.max_steps=0".into());
    let rest = run_here(stopped.path(), params, &unlimited, true).unwrap();
    assert_eq!(rest.steps, report.steps, "same number of steps in all");
    let files = assert_same_outputs(straight.path(), stopped.path());
    (report.steps, files)
}

#[test]
fn hydro_gassphere_restart_is_bit_identical() {
    // Tree gravity with the relative criterion, grad-h SPH, hierarchical time bins (a small
    // Courant factor spreads the particles over several bins), stopped inside a block. The tree
    // is rebuilt only after 5 N force evaluations and refreshed in between, so its kept structure
    // is part of the state (with the default 0.1 every call of this all-active run rebuilds).
    let common = ["run.t_end=0.4", "output.n_snapshots=1", "timestep.courant=0.05", "gravity.tree_rebuild_fraction=5"];
    const STOP: u64 = 27;
    let (steps, files) = stop_and_restart_is_exact(&example("gadget2-gassphere.toml"), &common, STOP, true);
    restart_row(
        "hydro",
        "hydro",
        format!(
            "`examples/gadget2-gassphere.toml` (1,472 gas, grad-h, tree with relative criterion) with {}: \
             the particles spread over several time bins",
            shown(&common)
        ),
        steps,
        format!("{STOP}, inside a block (asserted)"),
        files,
    );
}

#[test]
fn mhd_with_cleaning_restart_is_bit_identical() {
    let common = [
        "ic.n_high_res=600",
        "ic.b_grid=16",
        "mhd.cleaning=true",
        "run.t_end=0.004",
        "output.n_snapshots=2",
        "gravity.solver=tree",
        // blocks of 2e-4: ten sub-targets per output interval, so the stop falls mid-run
        "timestep.max_dt=0.0002",
    ];
    const STOP: u64 = 5;
    let (steps, files) = stop_and_restart_is_exact(&example("dbl99-toy-cluster.toml"), &common, STOP, false);
    let setup = format!("`examples/dbl99-toy-cluster.toml` with {}", shown(&common));
    restart_row("mhd", "MHD + cleaning", setup, steps, STOP.to_string(), files);
}

#[test]
fn cosmological_zoom_restart_is_bit_identical() {
    // a tiny zoom centred on the highest peak: this tests restart, not site selection (the
    // mass-targeted site finds none at 300 cells)
    let common = [
        "ic.n_high_res=300",
        "ic.n_boundary=300",
        "ic.b_grid=16",
        "cosmology.z_final=11",
        "output.n_snapshots=2",
        "ic.resim_select=\"highest-peak\"",
    ];
    const STOP: u64 = 5;
    let (steps, files) = stop_and_restart_is_exact(&example("dbl99-chaotic-small.toml"), &common, STOP, false);
    restart_row(
        "cosmological",
        "cosmological",
        format!("`examples/dbl99-chaotic-small.toml` (zoom, chaotic seed field, z = 15 →) with {}", shown(&common)),
        steps,
        STOP.to_string(),
        files,
    );
}

/// The CLI on the gassphere example with a checkpoint after every sub-target (so a kill always
/// has a recent checkpoint to fall back to).
fn cli_run(out: &Path, restart: bool) -> std::process::Command {
    let mut c = std::process::Command::new(env!("CARGO_BIN_EXE_frozenflux"));
    c.args(["-q", "run"]).arg(example("gadget2-gassphere.toml")).arg("--out").arg(out);
    for s in ["run.t_end=0.12", "output.n_snapshots=3", "output.checkpoint_minutes=1e-9", "output.force=false"] {
        c.args(["--set", s]);
    }
    if restart {
        c.arg("--restart");
    }
    c
}

fn cli_straight() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    let out = cli_run(dir.path(), false).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    dir
}

fn cli_restart(dir: &Path) {
    let out = cli_run(dir, true).output().unwrap();
    assert!(out.status.success(), "restart failed: {}", String::from_utf8_lossy(&out.stderr));
}

fn wait_for(path: &Path, child: &mut std::process::Child) {
    let t0 = std::time::Instant::now();
    while !path.exists() {
        assert!(child.try_wait().unwrap().is_none(), "the run ended before {} appeared", path.display());
        assert!(t0.elapsed().as_secs() < 600, "{} never appeared", path.display());
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
}

fn kill(child: &std::process::Child, signal: &str) {
    let st = std::process::Command::new("kill").arg(format!("-{signal}")).arg(child.id().to_string()).status();
    assert!(st.unwrap().success());
}

#[cfg(unix)]
#[test]
fn sigterm_writes_a_checkpoint_and_the_restart_is_exact() {
    use std::os::unix::process::ExitStatusExt;
    let straight = cli_straight();
    let dir = tempfile::tempdir().unwrap();
    let mut child = cli_run(dir.path(), false).stderr(std::process::Stdio::piped()).spawn().unwrap();
    wait_for(&dir.path().join("snap_001.hdf5"), &mut child);
    kill(&child, "TERM");
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(128 + 15), "exit status 143 after SIGTERM; {:?} {stderr}", out.status.signal());
    assert!(stderr.contains("stopped by SIGTERM") && stderr.contains("--restart"), "{stderr}");
    assert!(!dir.path().join("snap_003.hdf5").exists(), "stopped before the end");
    cli_restart(dir.path());
    assert_same_outputs(straight.path(), dir.path());
}

/// SIGKILL while the N-th write of `file` sits complete in its temporary file, not yet renamed:
/// the previous version survives, and the restart is still exact.
#[cfg(unix)]
fn sigkill_mid_write(file: &str, nth: usize, straight: &Path) {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let mut child = cli_run(dir.path(), false)
        .env("FROZENFLUX_PAUSE_BEFORE_RENAME", format!("{file}:{nth}"))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let line = stderr.lines().map(|l| l.unwrap()).find(|l| l.starts_with("paused before rename: ")).expect("paused");
    let tmp = PathBuf::from(line.trim_start_matches("paused before rename: "));
    kill(&child, "KILL");
    child.wait().unwrap();
    assert!(tmp.exists(), "the complete temporary file is there");
    match file {
        "checkpoint.bin" => {
            let ck = dir.path().join("restart/checkpoint.bin");
            assert!(frozenflux::io::checkpoint::Record::read(&ck).is_ok(), "the previous checkpoint is intact");
        }
        _ => {
            assert!(!dir.path().join(file).exists(), "{file} not yet in place");
            let prev = dir.path().join("snap_001.hdf5");
            assert_eq!(std::fs::read(&prev).unwrap(), std::fs::read(straight.join("snap_001.hdf5")).unwrap());
        }
    }
    cli_restart(dir.path());
    assert!(!tmp.exists(), "the restart removed the stale temporary file");
    assert_same_outputs(straight, dir.path());
}

#[cfg(unix)]
#[test]
fn sigkill_during_snapshot_or_checkpoint_writes_keeps_the_previous_files() {
    let straight = cli_straight();
    sigkill_mid_write("snap_002.hdf5", 1, straight.path());
    // three sub-targets per output interval (0.06 / max_dt 0.02), a checkpoint at each: the
    // 4th write is the first of the second interval, between snap_001 and snap_002
    sigkill_mid_write("checkpoint.bin", 4, straight.path());
}

#[test]
fn extending_a_finished_run_matches_a_straight_run() {
    // The measurement at small scale: run to T, restart extended to 2T with twice the
    // snapshots (the same output times up to T), against a straight run to 2T.
    let params = example("gadget2-gassphere.toml");
    let (straight, extended) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (first, second) = (["run.t_end=0.03", "output.n_snapshots=2"], ["run.t_end=0.06", "output.n_snapshots=4"]);
    let report = run_here(straight.path(), &params, &sets(&second), false).unwrap();
    let part = run_here(extended.path(), &params, &sets(&first), false).unwrap();
    run_here(extended.path(), &params, &sets(&second), true).unwrap();
    let files = assert_same_outputs(straight.path(), extended.path());
    restart_row(
        "extension",
        "extension",
        format!(
            "gassphere with {}, then `--restart` with {}, against a straight run with {}",
            shown(&first),
            shown(&second),
            shown(&second)
        ),
        report.steps,
        format!("{} (end of the first run)", part.steps),
        files,
    );
}

/// Particles in a periodic unit box with a deterministic scatter.
fn box_particles(n: usize, shift: f64) -> frozenflux::particles::Particles {
    use frozenflux::particles::{Kind, Particles};
    let mut p = Particles::new(3);
    let mut x = 0.123_f64;
    let mut next = || {
        x = (x * 3.7 + 0.31).fract();
        x
    };
    for i in 0..n {
        let pos = [next(), next(), next()];
        p.push(Kind::DarkMatter, i as u64, 1.0 / n as f64, pos, [0.0; 3]);
        p.softening[i] = 0.01;
    }
    for (i, x) in p.pos.iter_mut().enumerate() {
        x[0] = (x[0] + shift * (i % 7) as f64).rem_euclid(1.0);
    }
    p
}

fn forces(
    g: &mut dyn frozenflux::gravity::GravitySolver,
    p: &frozenflux::particles::Particles,
    active: &[usize],
) -> Vec<u64> {
    let (mut acc, mut pot) = (vec![[0.0; 3]; active.len()], vec![0.0; active.len()]);
    g.compute(p, active, &mut acc, &mut pot);
    acc.iter().flatten().chain(&pot).map(|x| x.to_bits()).collect()
}

#[test]
fn tree_and_treepm_state_round_trips_exactly() {
    use frozenflux::gravity::{GravitySolver, TreeGravity, TreeParams, TreePm, TreePmParams};
    use frozenflux::io::checkpoint::Record;
    let tree = TreeParams { rebuild_fraction: 10.0, ..TreeParams::new(1.0) };
    let pm = TreePmParams { tree, box_size: 1.0, pm_grid: 32, asmth: 1.25, rcut: 4.5, pm_min_active: 0.5 };
    let make_tree = move || -> Box<dyn GravitySolver> { Box::new(TreeGravity::new(tree)) };
    let make_pm = move || -> Box<dyn GravitySolver> { Box::new(TreePm::new(pm)) };
    let solvers: [&dyn Fn() -> Box<dyn GravitySolver>; 2] = [&make_tree, &make_pm];
    let (p0, p1, p2) = (box_particles(600, 0.0), box_particles(600, 0.002), box_particles(600, 0.004));
    let all: Vec<usize> = (0..600).collect();
    let few: Vec<usize> = (0..600).step_by(10).collect();
    for make in solvers {
        let mut a = make();
        forces(a.as_mut(), &p0, &all); // build (and mesh solve)
        forces(a.as_mut(), &p1, &few); // refresh only, mesh kept
        let saved = Record::decode(&a.save_state().encode()).unwrap();
        let mut b = make();
        b.restore_state(&saved, &p1).unwrap();
        let expected = forces(a.as_mut(), &p2, &few);
        assert_eq!(forces(b.as_mut(), &p2, &few), expected, "restored solver, same bits");
        assert_ne!(forces(make().as_mut(), &p2, &few), expected, "a fresh solver differs: the state matters");
    }
}
