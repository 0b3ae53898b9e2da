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
/// log (standard error).
#[cfg(feature = "mpi")]
fn run_ranks(ranks: usize, args: &[&str], out: &Path) -> String {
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
    assert!(
        res.status.success(),
        "{ranks} rank(s): {args:?} failed\n{}\n{}",
        String::from_utf8_lossy(&res.stdout),
        String::from_utf8_lossy(&res.stderr)
    );
    String::from_utf8_lossy(&res.stderr).into_owned()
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

#[cfg(feature = "mpi")]
#[test]
fn magnetised_zoom_on_two_ranks_is_bit_identical_to_one() {
    // the demo cluster (zoom ICs, tree gravity, SPMHD, comoving) at reduced size
    let dir = tempfile::tempdir().unwrap();
    let args = [
        "run",
        "--set",
        "ic.n_high_res=512",
        "--set",
        "ic.n_boundary=512",
        "--set",
        "run.seed=5",
        "--set",
        "analysis.after_run=false",
    ];
    run_ranks(1, &args, &dir.path().join("one"));
    run_ranks(2, &args, &dir.path().join("two"));
    let n = assert_same_files(&dir.path().join("one"), &dir.path().join("two"), &[]);
    assert!(n >= 6, "snapshots, halo catalogues and energies compared ({n} files)");
    let ck = |d: &str| std::fs::read(dir.path().join(d).join("restart/checkpoint.bin")).unwrap();
    assert!(ck("one") == ck("two"), "checkpoints differ between 1 and 2 ranks");
}

#[cfg(feature = "mpi")]
#[test]
fn periodic_treepm_box_on_two_ranks_is_bit_identical_to_one() {
    // GADGET-2's lcdm_gas example (TreePM, comoving, periodic), its first steps
    let dir = tempfile::tempdir().unwrap();
    let toml = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/gadget2-lcdm_gas.toml");
    let toml = toml.to_str().unwrap();
    let sets = ["cosmology.z_final=9.5", "output.redshifts=[9.5]", "analysis.after_run=false"];
    let mut args = vec!["run", toml];
    sets.iter().for_each(|s| args.extend(["--set", s]));
    run_ranks(1, &args, &dir.path().join("one"));
    run_ranks(2, &args, &dir.path().join("two"));
    let n = assert_same_files(&dir.path().join("one"), &dir.path().join("two"), &[]);
    assert!(n >= 3, "snapshots and energies compared ({n} files)");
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
