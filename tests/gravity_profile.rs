//! Fixed gravity workloads for instruction-count profiles (callgrind) and the force-error table
//! of docs/performance/gravity.md.
//!
//! Profile (the counts after `measured` is entered, i.e. without set-up and warm-up call):
//! ```text
//! cargo test --release --test gravity_profile --no-run   # prints the binary path
//! GRAVITY_PROFILE=tree-all valgrind --tool=callgrind \
//!     --zero-before='gravity_profile::measured' --callgrind-out-file=cg.out \
//!     target/release/deps/gravity_profile-HASH profile --ignored --exact --test-threads=1
//! ```
//! Workloads (`GRAVITY_PROFILE`): `tree-all`, `tree-inner`, `tree-sparse`, `treepm-all`,
//! `treepm-inner` (see [`workload`]); `GRAVITY_GROUP_SIZE` overrides the walk group size (isolated tree only: TreePM's is fixed by `TreePm::new`), `GRAVITY_ALPHA` the relative criterion's α. Errors (written to
//! validation/results/gravity_profile_errors.json): `cargo test --release --test gravity_profile
//! error_table -- --ignored --nocapture`. The default (non-ignored) test runs every workload
//! once at a small size as a smoke test of the same code path.
//!
//! The profiled test runs entirely inside a one-thread rayon pool: the parallel loops then run
//! on the thread that does the serial work, and no idle worker spins while it does (under
//! callgrind, whose threads are serialised, a spinning worker adds instruction counts that
//! depend on the scheduling, not on the code).

use frozenflux::config::GravityConfig;
use frozenflux::gravity::ewald::ewald_all;
use frozenflux::gravity::samples::{clustered_box, plummer_sphere};
use frozenflux::gravity::{compute_all, DirectSum, GravitySolver, SofteningKernel, TreeGravity, TreeParams};
use frozenflux::gravity::{TreePm, TreePmParams};
use frozenflux::particles::Particles;

mod results;

/// Particles of the profile workloads.
const N: usize = 20_000;

/// A solver, its particles, and the active sets of the measured calls.
struct Workload {
    particles: Particles,
    solver: Box<dyn GravitySolver>,
    calls: Vec<Vec<usize>>,
    periodic: bool,
}

/// Indices of the `frac` of particles closest to `centre` (the dense core, where hierarchical
/// time steps make particles active most often), in storage order.
fn innermost(p: &Particles, centre: [f64; 3], frac: f64, box_size: Option<f64>) -> Vec<usize> {
    let d2 = |x: &[f64; 3]| {
        (0..3)
            .map(|c| {
                let mut d = x[c] - centre[c];
                if let Some(l) = box_size {
                    d -= l * (d / l).round();
                }
                d * d
            })
            .sum::<f64>()
    };
    let mut idx: Vec<usize> = (0..p.len()).collect();
    idx.sort_by(|&a, &b| d2(&p.pos[a]).total_cmp(&d2(&p.pos[b])).then(a.cmp(&b)));
    idx.truncate((frac * p.len() as f64).round() as usize);
    idx.sort_unstable();
    idx
}

/// The named workload with `n` particles.
///
/// * `tree-*`: Plummer sphere (isolated tree, default `[gravity]` settings, ε = 0.01 (10⁴/N)^⅓).
///   `all`: one call with every particle active; `inner`: 10 calls with the innermost 1% active;
///   `sparse`: 10 calls with every 100th particle active (spread over the whole sphere).
/// * `treepm-*`: the clustered periodic box, TreePM with a 64³ mesh (default split and cut-off);
///   `all` as above, `inner`: 10 calls with the 1% closest to the first clump centre.
///
/// `GRAVITY_GROUP_SIZE` sets the walk group size of the isolated tree (TreePM's is fixed:
/// `TreePm::new` sets it to `TREEPM_GROUP_SIZE`).
fn workload(name: &str, n: usize) -> Workload {
    let group = std::env::var("GRAVITY_GROUP_SIZE")
        .ok()
        .map(|g| g.parse().unwrap_or_else(|_| panic!("GRAVITY_GROUP_SIZE = {g}: want a count")));
    workload_with_group(name, n, group)
}

/// [`workload`] with the walk group size `group` (None: the default).
fn workload_with_group(name: &str, n: usize, group: Option<usize>) -> Workload {
    let cfg = GravityConfig::default();
    let mut tree_params = TreeParams::from_config(&cfg, 1.0);
    if let Some(g) = group {
        tree_params.group_size = g;
    }
    if let Ok(a) = std::env::var("GRAVITY_ALPHA") {
        tree_params.err_tol_force_acc = a.parse().unwrap_or_else(|_| panic!("GRAVITY_ALPHA = {a}: want a number"));
    }
    let (tree, shape) = name.split_once('-').unwrap_or_else(|| panic!("workload {name}: want tree-* or treepm-*"));
    let (particles, solver, periodic): (Particles, Box<dyn GravitySolver>, bool) = match tree {
        "tree" => {
            (plummer_sphere(n, 1.0, 0.01 * (1e4 / n as f64).cbrt(), 1), Box::new(TreeGravity::new(tree_params)), false)
        }
        "treepm" => {
            let params = TreePmParams {
                tree: tree_params,
                box_size: 1.0,
                pm_grid: 64,
                asmth: cfg.asmth,
                rcut: cfg.rcut,
                pm_min_active: cfg.pm_min_active,
            };
            (clustered_box(n, 3), Box::new(TreePm::new(params)), true)
        }
        _ => panic!("workload {name}: unknown solver {tree}"),
    };
    let (centre, box_size) = if periodic { ([0.01, 0.5, 0.99], Some(1.0)) } else { ([0.0; 3], None) };
    let calls = match shape {
        "all" => vec![(0..n).collect()],
        "inner" => vec![innermost(&particles, centre, 0.01, box_size); 10],
        "sparse" => vec![(0..n).step_by(100).collect(); 10],
        _ => panic!("workload {name}: unknown active set {shape}"),
    };
    Workload { particles, solver, calls, periodic }
}

/// One call with all particles active: the tree and |a_old| a run has after its first step.
fn warm_up(w: &mut Workload) {
    compute_all(w.solver.as_mut(), &w.particles);
}

/// The measured calls (callgrind: `--zero-before` this function); returns the last call's
/// accelerations and the interactions of all calls.
#[inline(never)]
fn measured(w: &mut Workload) -> (Vec<[f64; 3]>, u64) {
    let (mut acc, mut inter) = (Vec::new(), 0);
    for active in &w.calls {
        acc = vec![[0.0; 3]; active.len()];
        let mut pot = vec![0.0; active.len()];
        w.solver.compute(&w.particles, active, &mut acc, &mut pot);
        inter += w.solver.interactions();
    }
    (acc, inter)
}

#[test]
#[ignore = "profile workload: run the binary under callgrind (see the module docs)"]
fn profile() {
    let name = std::env::var("GRAVITY_PROFILE").unwrap_or_else(|_| "tree-all".into());
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let (w, acc, inter) = pool.install(|| {
        let mut w = workload(&name, N);
        warm_up(&mut w);
        let (acc, inter) = measured(&mut w);
        (w, acc, inter)
    });
    let evals: usize = w.calls.iter().map(Vec::len).sum();
    println!("{name}: {evals} force evaluations, {inter} interactions, a[0] = {:?}", acc[0]);
}

/// Sorted relative errors |a − a_ref| / |a_ref|.
fn rel_errors(a: &[[f64; 3]], r: &[[f64; 3]]) -> Vec<f64> {
    let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let mut e: Vec<f64> =
        a.iter().zip(r).map(|(x, y)| norm([x[0] - y[0], x[1] - y[1], x[2] - y[2]]) / norm(*y)).collect();
    e.sort_by(f64::total_cmp);
    e
}

fn pct(e: &[f64], q: f64) -> f64 {
    e[((e.len() - 1) as f64 * q).round() as usize]
}

/// The force-error table of docs/performance/gravity.md: |Δa|/|a| of the last measured call of
/// every workload against direct summation (tree) or Ewald (TreePM), for the walk group sizes 1
/// (per-particle walk), the default and 16 (TreePM: its fixed `TREEPM_GROUP_SIZE` only), written to
/// validation/results/gravity_profile_errors.json.
#[test]
#[ignore = "force-error table of docs/performance/gravity.md (release, ~2 min)"]
fn error_table() {
    use frozenflux::gravity::tree::DEFAULT_GROUP_SIZE;
    use frozenflux::gravity::TREEPM_GROUP_SIZE;
    use results::col;
    let mut references: Vec<(bool, Vec<[f64; 3]>)> = Vec::new();
    let mut rows = Vec::new();
    for name in ["tree-all", "tree-inner", "tree-sparse", "treepm-all", "treepm-inner"] {
        let groups: &[usize] =
            if name.starts_with("treepm") { &[TREEPM_GROUP_SIZE] } else { &[1, DEFAULT_GROUP_SIZE, 16] };
        for &group in groups {
            let mut w = workload_with_group(name, N, Some(group));
            let periodic = w.periodic;
            if !references.iter().any(|(p, _)| *p == periodic) {
                let p = &w.particles;
                let r = if periodic {
                    ewald_all(&p.pos, &p.mass, 1.0, 1.0).0
                } else {
                    compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), p).0
                };
                references.push((periodic, r));
            }
            let reference = &references.iter().find(|(p, _)| *p == periodic).unwrap().1;
            warm_up(&mut w);
            let (acc, inter) = measured(&mut w);
            let last = w.calls.last().unwrap();
            let want: Vec<[f64; 3]> = last.iter().map(|&i| reference[i]).collect();
            let e = rel_errors(&acc, &want);
            let evals: usize = w.calls.iter().map(Vec::len).sum();
            let label = match (periodic, group == DEFAULT_GROUP_SIZE) {
                (true, _) => format!("{group} (fixed)"),
                (false, true) => format!("{group} (default)"),
                (false, false) => group.to_string(),
            };
            let (med, p99, max, ipa) = (pct(&e, 0.5), pct(&e, 0.99), e[e.len() - 1], inter as f64 / evals as f64);
            println!("| {name} | {label} | {} | {med:.2e} | {p99:.2e} | {max:.2e} | {ipa:.0} |", last.len());
            rows.push(vec![
                name.into(),
                label.into(),
                last.len().into(),
                med.into(),
                p99.into(),
                max.into(),
                ipa.into(),
            ]);
        }
    }
    results::write(
        "gravity_profile_errors",
        "cargo test --release --test gravity_profile error_table -- --ignored --nocapture",
        &[
            col("workload", ""),
            col("walk group size", ""),
            col("active", "d"),
            col("median", ".2e"),
            col("99th pct", ".2e"),
            col("max", ".2e"),
            col("interactions/active", ".0f"),
        ],
        rows,
        &format!(
            "N = {N}; last measured call of each workload; reference: direct summation (tree), Ewald (TreePM). \
             TreePM walks in groups of {TREEPM_GROUP_SIZE} (set by `TreePm::new`)."
        ),
    );
}

#[test]
fn workloads_run() {
    for name in ["tree-all", "tree-inner", "tree-sparse", "treepm-all", "treepm-inner"] {
        let mut w = workload(name, 2000);
        warm_up(&mut w);
        let (acc, inter) = measured(&mut w);
        assert_eq!(acc.len(), w.calls.last().unwrap().len(), "{name}");
        assert!(inter > 0 && acc.iter().all(|a| a.iter().all(|c| c.is_finite())), "{name}");
    }
}
