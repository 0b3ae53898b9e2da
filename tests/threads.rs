//! One thread vs two threads (issue 14): a whole cosmological run — the demo cluster at reduced
//! size, ICs, tree gravity, SPMHD, hierarchical steps, halo catalogues — writes the same bytes.
//! Every parallel loop must therefore be free of order-dependent reductions.

use std::path::Path;
use std::process::Command;

fn run_demo(out: &Path, threads: usize) {
    let status = Command::new(env!("CARGO_BIN_EXE_frozenflux"))
        .env("RAYON_NUM_THREADS", threads.to_string())
        .args(["-q", "run", "--out"])
        .arg(out)
        .args(["--set", "ic.n_high_res=400", "--set", "ic.n_boundary=450", "--set", "ic.b_grid=16"])
        // the highest-peak site: the mass-targeted one finds none at 400 cells
        .args(["--set", "ic.dm_mass_msun=3.2e11", "--set", "ic.resim_select=\"highest-peak\""])
        .args(["--set", "ic.b_kind=\"chaotic\"", "--set", "cosmology.z_final=7", "--set", "output.n_snapshots=2"])
        .status()
        .unwrap();
    assert!(status.success(), "demo run with {threads} thread(s) failed");
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .chain(std::fs::read_dir(dir.join("restart")).unwrap())
        .map(|e| e.unwrap())
        .filter(|e| e.file_type().unwrap().is_file())
        .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
        .collect();
    v.sort();
    v
}

#[test]
fn one_and_two_threads_write_identical_runs() {
    let (one, two) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    run_demo(one.path(), 1);
    run_demo(two.path(), 2);
    let (a, b) = (files(one.path()), files(two.path()));
    assert_eq!(a.iter().map(|f| &f.0).collect::<Vec<_>>(), b.iter().map(|f| &f.0).collect::<Vec<_>>());
    assert!(a.iter().any(|f| f.0 == "snap_002.hdf5") && a.iter().any(|f| f.0 == "checkpoint.bin"));
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs between 1 and 2 threads");
    }
}
