//! Runs shared among MPI ranks (src/parallel): one rank and two ranks give byte-identical
//! outputs; a build without the `mpi` feature refuses mpirun with how to build one that can.
//!
//! The two-rank tests need the feature and Open MPI's `mpirun`:
//! `cargo test --release --features mpi --test mpi` (`.ci/run` does this).

#[cfg(feature = "mpi")]
use std::path::Path;
use std::process::Command;

#[cfg(not(feature = "mpi"))]
fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_frozenflux"))
}

#[cfg(not(feature = "mpi"))]
#[test]
fn a_build_without_mpi_started_by_mpirun_says_how_to_build_one() {
    // what Open MPI's mpirun puts into each rank's environment
    let out = bin().args(["problem", "evrard", "--n", "500"]).env("OMPI_COMM_WORLD_SIZE", "2").output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("built without MPI") && err.contains("--features mpi"), "{err}");
}

/// `frozenflux ARGS` on `ranks` MPI ranks of one thread each, writing into `out`; returns the
/// log (standard error) of a run that must succeed.
#[cfg(feature = "mpi")]
fn run_ranks(ranks: usize, args: &[&str], out: &Path) -> String {
    let (ok, log) = run_ranks_status(ranks, args, out);
    assert!(ok, "{ranks} rank(s): {args:?} failed\n{log}");
    log
}

/// [`run_ranks`] of a run that may fail: whether it succeeded, and its standard output and
/// error.
#[cfg(feature = "mpi")]
fn run_ranks_status(ranks: usize, args: &[&str], out: &Path) -> (bool, String) {
    let exe = env!("CARGO_BIN_EXE_frozenflux");
    let mut cmd = if ranks == 1 {
        Command::new(exe)
    } else {
        let mut c = Command::new("mpirun");
        // root in containers; more ranks than cores; do not spin while waiting
        c.args(["--allow-run-as-root", "--oversubscribe", "-np", &ranks.to_string(), exe]);
        c.env("OMPI_MCA_mpi_yield_when_idle", "1");
        c
    };
    let out_s = out.to_str().unwrap();
    let res = cmd.args(args).args(["--out", out_s, "--set", "run.threads=1"]).output().expect("mpirun runs");
    let (stdout, stderr) = (String::from_utf8_lossy(&res.stdout), String::from_utf8_lossy(&res.stderr));
    (res.status.success(), format!("{stderr}{stdout}"))
}

/// Every file of `a` (top level) has a byte-identical twin in `b`, except those named in `skip`.
#[cfg(feature = "mpi")]
fn assert_same_files(a: &Path, b: &Path, skip: &[&str]) -> usize {
    let mut n = 0;
    for e in std::fs::read_dir(a).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if !p.is_file() || skip.contains(&name.as_str()) {
            continue;
        }
        let other = std::fs::read(b.join(&name)).unwrap_or_else(|_| panic!("{name} missing from the 2-rank run"));
        assert!(std::fs::read(&p).unwrap() == other, "{name} differs between 1 and 2 ranks");
        n += 1;
    }
    n
}

#[cfg(feature = "mpi")]
#[test]
fn evrard_on_two_ranks_is_bit_identical_to_one() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["problem", "evrard", "--n", "2000", "--t-end", "0.3"];
    run_ranks(1, &args, &dir.path().join("one"));
    // the particles cut among the ranks (stage 2, the default), then replicated (stage 1)
    for (layout, cut) in [("true", true), ("false", false)] {
        let two = dir.path().join(format!("two-{layout}"));
        let set = format!("run.domains={layout}");
        let log = run_ranks(2, &[&args[..], &["--set", &set]].concat(), &two);
        assert_eq!(log.contains("the particles are cut among 2 ranks"), cut, "run.domains = {layout}:\n{log}");
        // summary.json holds the wall time
        let n = assert_same_files(&dir.path().join("one"), &two, &["summary.json"]);
        assert!(n >= 2, "final.csv and energies.csv compared");
    }
}

/// Stage 2 without gravity: a Sedov blast in a periodic box, the particles re-cut at every
/// block start, the files those of one rank.
#[cfg(feature = "mpi")]
#[test]
fn sedov_cut_among_two_ranks_is_bit_identical_to_one() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["problem", "sedov", "--n", "14", "--t-end", "0.01"];
    run_ranks(1, &args, &dir.path().join("one"));
    let log = run_ranks(2, &args, &dir.path().join("two"));
    assert!(log.contains("the particles are cut among 2 ranks"), "{log}");
    let n = assert_same_files(&dir.path().join("one"), &dir.path().join("two"), &["summary.json"]);
    assert!(n >= 2, "final.csv and energies.csv compared");
}

/// Stage 2: on two ranks each holds only its domain's particles (the distributed tree, re-cut
/// and migrated at every rebuild); the files are still those of one rank.
#[cfg(feature = "mpi")]
#[test]
fn plummer_cut_into_two_domains_is_bit_identical_to_one_rank() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["problem", "plummer", "--n", "2000", "--t-end", "0.5"];
    run_ranks(1, &args, &dir.path().join("one"));
    run_ranks(2, &args, &dir.path().join("two"));
    let n = assert_same_files(&dir.path().join("one"), &dir.path().join("two"), &["summary.json"]);
    assert!(n >= 3, "final.csv, energies.csv and lagrangian.csv compared");
}

/// The demo cluster (zoom ICs, tree gravity, SPMHD, the physical frame) at reduced size, on 2
/// ranks with its particles cut among them (the default) and replicated: every file one
/// rank's.
#[cfg(feature = "mpi")]
#[test]
fn magnetised_zoom_on_two_ranks_is_bit_identical_to_one() {
    let dir = tempfile::tempdir().unwrap();
    for (layout, cut) in [("true", true), ("false", false)] {
        // (the snapshots hold the parameters: the one-rank run gets the same run.domains)
        let set = format!("run.domains={layout}");
        let args = [&small_zoom()[..], &["--set", &set]].concat();
        let (one, two) = (dir.path().join(format!("one-{layout}")), dir.path().join(format!("two-{layout}")));
        run_ranks(1, &args, &one);
        let log = run_ranks(2, &args, &two);
        assert_eq!(log.contains("the particles are cut among 2 ranks"), cut, "run.domains = {layout}:\n{log}");
        let n = assert_same_files(&one, &two, &[]);
        assert!(n >= 6, "snapshots, halo catalogues and energies compared ({n} files)");
        let ck = |d: &Path, f: &str| std::fs::read(d.join("restart").join(f)).ok();
        if cut {
            // each rank its own checkpoint
            assert!(ck(&two, "checkpoint.0-of-2.bin").is_some() && ck(&two, "checkpoint.1-of-2.bin").is_some());
            assert!(ck(&two, "checkpoint.bin").is_none(), "a cut run writes no one-file checkpoint");
        } else {
            let one = ck(&one, "checkpoint.bin");
            assert!(one.is_some() && one == ck(&two, "checkpoint.bin"), "checkpoints differ between 1 and 2 ranks");
        }
    }
}

/// The reduced demo cluster of the zoom tests.
#[cfg(feature = "mpi")]
fn small_zoom() -> Vec<&'static str> {
    let sets = ["ic.n_high_res=512", "ic.n_boundary=512", "run.seed=5", "analysis.after_run=false"];
    let mut args = vec!["run"];
    sets.iter().for_each(|s| args.extend(["--set", s]));
    args
}

/// `frozenflux ARGS` on 2 ranks into `out`, killed (every process, SIGKILL) once a rank is
/// about to rename its temporary file of `name` into place (`FROZENFLUX_PAUSE_BEFORE_RENAME`).
#[cfg(feature = "mpi")]
fn kill_while_writing(args: &[&str], out: &Path, name: &str) {
    use std::io::BufRead;
    use std::os::unix::process::CommandExt;
    let exe = env!("CARGO_BIN_EXE_frozenflux");
    let mut child = Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-x", "FROZENFLUX_PAUSE_BEFORE_RENAME", "-np", "2", exe])
        .args(args)
        .args(["--out", out.to_str().unwrap(), "--set", "run.threads=1"])
        .env("OMPI_MCA_mpi_yield_when_idle", "1")
        .env("FROZENFLUX_PAUSE_BEFORE_RENAME", name)
        .stderr(std::process::Stdio::piped())
        .process_group(0)
        .spawn()
        .expect("mpirun starts");
    let err = std::io::BufReader::new(child.stderr.take().unwrap());
    let paused = err.lines().map_while(Result::ok).any(|l| l.contains("paused before rename"));
    let group = format!("-{}", child.id());
    Command::new("kill").args(["-KILL", "--", &group]).status().expect("kill runs");
    let _ = child.wait();
    assert!(paused, "the run paused before renaming {name}");
}

/// `frozenflux ARGS` on 2 ranks into `part`, stopped by `run.max_steps = steps` (with the
/// checkpoint set and the message saying how to continue): the snapshots it wrote.
#[cfg(feature = "mpi")]
fn stop_on_two_ranks(args: &[&str], steps: u64, part: &Path) -> Vec<String> {
    let stop = format!("run.max_steps={steps}");
    let (ok, log) = run_ranks_status(2, &[args, &["--set", &stop]].concat(), part);
    assert!(!ok && log.contains("mpirun -np 2 frozenflux run --restart"), "the first part stops:\n{log}");
    std::fs::read_dir(part)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("snap_"))
        .collect()
}

/// The reduced demo cluster cut among 2 ranks, stopped by `run.max_steps` part-way and
/// continued from the ranks' checkpoints on 2 ranks, ends with the files of an uninterrupted
/// one-rank run (the snapshots the first part wrote hold its parameters, with max_steps); a
/// continuation on 3 ranks is refused, saying how many it needs; a continuation killed while its
/// ranks write the next checkpoint set leaves the first part's set to continue from.
#[cfg(feature = "mpi")]
#[test]
fn a_cut_zoom_stopped_on_two_ranks_continues_there_exactly() {
    let dir = tempfile::tempdir().unwrap();
    let args = small_zoom();
    let log = run_ranks(1, &args, &dir.path().join("one"));
    let steps: u64 = log
        .lines()
        .find_map(|l| l.split_once(" steps, ").filter(|(_, r)| r.contains("force evaluations")))
        .and_then(|(l, _)| l.rsplit(' ').next()?.parse().ok())
        .expect("the one-rank log gives the step count");
    let part = dir.path().join("part");
    let written = stop_on_two_ranks(&args, steps * 2 / 5, &part);
    assert!(!written.is_empty() && written.len() < 6, "the stop falls between the first and last snapshot");
    let (ok, log) = run_ranks_status(3, &[&args[..], &["--restart"]].concat(), &part);
    assert!(!ok && log.contains("cut among 2 ranks, not 3: continue it with `mpirun -np 2`"), "3 ranks:\n{log}");
    // a second part killed while rank 1 writes its checkpoint (rank 0's written): the set of
    // the first part is continued
    let stop = format!("run.max_steps={}", steps * 4 / 5);
    kill_while_writing(&[&args[..], &["--set", &stop, "--restart"]].concat(), &part, "checkpoint.1-of-2.bin.new");
    let log = run_ranks(2, &[&args[..], &["--restart"]].concat(), &part);
    assert!(log.contains("continuing from the previous set"), "the killed write's files are set aside:\n{log}");
    let skip: Vec<&str> = written.iter().map(String::as_str).collect();
    let n = assert_same_files(&dir.path().join("one"), &part, &skip);
    assert!(n >= 6, "the later snapshots, the halo catalogues and energies compared ({n} files)");
}

/// GADGET-2's lcdm_gas example (TreePM, comoving, periodic), its first steps, on 2 ranks with
/// its particles cut among them (the default: the short range on the distributed tree, the mesh
/// in slabs) and replicated: every file one rank's. The cut run stopped inside a block continues
/// from its ranks' checkpoints to the same files.
#[cfg(feature = "mpi")]
#[test]
fn periodic_treepm_box_on_two_ranks_is_bit_identical_to_one() {
    let dir = tempfile::tempdir().unwrap();
    let toml = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/gadget2-lcdm_gas.toml");
    let toml = toml.to_str().unwrap();
    let sets = ["cosmology.z_final=8", "output.redshifts=[9,8]", "analysis.after_run=false"];
    let mut args = vec!["run", toml];
    sets.iter().for_each(|s| args.extend(["--set", s]));
    for (layout, cut) in [("true", true), ("false", false)] {
        // (the snapshots hold the parameters: the one-rank run gets the same run.domains)
        let set = format!("run.domains={layout}");
        let args = [&args[..], &["--set", &set]].concat();
        let (one, two) = (dir.path().join(format!("one-{layout}")), dir.path().join(format!("two-{layout}")));
        let log = run_ranks(1, &args, &one);
        assert!(log.contains(" 8 steps, "), "the first 8 steps (some inside a block):\n{log}");
        let log = run_ranks(2, &args, &two);
        assert_eq!(log.contains("the particles are cut among 2 ranks"), cut, "run.domains = {layout}:\n{log}");
        let n = assert_same_files(&one, &two, &[]);
        assert!(n >= 4, "snapshots and energies compared ({n} files)");
    }
    let part = dir.path().join("part");
    let args = [&args[..], &["--set", "run.domains=true"]].concat();
    let written = stop_on_two_ranks(&args, 5, &part);
    run_ranks(2, &[&args[..], &["--restart"]].concat(), &part);
    let skip: Vec<&str> = written.iter().map(String::as_str).collect();
    let n = assert_same_files(&dir.path().join("one-true"), &part, &skip);
    assert!(n >= 2, "the later snapshots and energies compared ({n} files)");
}

/// The distributed gravity tree (MPI stage 2, `gravity::tree::dist`), the slab PM mesh and the
/// SPH loops with ghosts (`sph::ghosts`, hydro and MHD) on two real MPI ranks, each holding only its share:
/// results bit-identical to one rank's (`frozenflux selfcheck`).
#[cfg(feature = "mpi")]
#[test]
fn the_distributed_tree_on_two_ranks_gives_the_one_rank_forces() {
    let exe = env!("CARGO_BIN_EXE_frozenflux");
    let res = Command::new("mpirun")
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2", exe, "selfcheck", "--n", "6000"])
        .env("OMPI_MCA_mpi_yield_when_idle", "1")
        .output()
        .expect("mpirun runs");
    let text = String::from_utf8_lossy(&res.stdout);
    assert!(res.status.success(), "{text}\n{}", String::from_utf8_lossy(&res.stderr));
    assert!(text.contains("on 2 ranks: forces and potentials bit-identical"), "{text}");
    assert!(text.contains("on 2 ranks: long-range forces and potentials bit-identical"), "{text}");
    assert!(text.contains("on 2 ranks: densities and hydro forces bit-identical to one rank"), "{text}");
    assert!(text.contains("on 2 ranks: ∇·B, dB/dt and magnetic forces bit-identical to one rank"), "{text}");
    assert!(text.contains("on 2 ranks: every particle and the energies bit-identical to one rank"), "{text}");
}
