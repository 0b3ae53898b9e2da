//! Cost of the gravity solvers: interactions per particle and forces per second.
//!
//! The table in docs/performance/gravity.md is rendered from validation/results/gravity_cost.json,
//! written by
//! `RAYON_NUM_THREADS=1 cargo test --release --test gravity_cost -- --ignored --nocapture`
//! (and `=2`); `SIZES=1e4,1e5,1e6` and `DIRECT=1e4,2e4,5e4` choose the particle numbers.
//! The default run checks that the tree's cost per particle grows like log N, not like N.

use frozenflux::config::GravityConfig;
use frozenflux::gravity::samples::plummer_sphere;
use frozenflux::gravity::tree::Octree;
use frozenflux::gravity::{DirectSum, GravitySolver, SofteningKernel, TreeGravity, TreeParams};
use std::time::Instant;

mod results;

/// CPU seconds (user + system) of this process so far, from /proc/self/stat (Linux), so that
/// the table is not distorted by other jobs on a shared machine; 0 where unavailable.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat.rsplit(')').next().unwrap_or("").split_whitespace().collect();
    let ticks = |k: usize| fields.get(k).and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
    (ticks(11) + ticks(12)) / 100.0
}

fn sizes(var: &str, default: &str) -> Vec<usize> {
    std::env::var(var)
        .unwrap_or_else(|_| default.to_string())
        .split(',')
        .filter_map(|s| s.trim().parse::<f64>().ok())
        .map(|x| x as usize)
        .collect()
}

/// (build s, total s, CPU s, interactions per particle) of one all-active tree force computation with
/// |a_old| known (the second call, as in every step of a run after the first).
fn tree_cost(n: usize) -> (f64, f64, f64, f64) {
    let p = plummer_sphere(n, 1.0, 0.01 * (1e4 / n as f64).cbrt(), 1);
    let mut t = TreeGravity::new(TreeParams::from_config(&GravityConfig::default(), 1.0));
    let active: Vec<usize> = (0..n).collect();
    let (mut acc, mut pot) = (vec![[0.0; 3]; n], vec![0.0; n]);
    t.compute(&p, &active, &mut acc, &mut pot);
    let t0 = Instant::now();
    let tree = Octree::build(&p, 8);
    let build = t0.elapsed().as_secs_f64();
    assert!(tree.n_nodes() > 0);
    let (t0, c0) = (Instant::now(), cpu_seconds());
    t.compute(&p, &active, &mut acc, &mut pot);
    (build, t0.elapsed().as_secs_f64(), cpu_seconds() - c0, t.interactions() as f64 / n as f64)
}

fn direct_cost(n: usize) -> (f64, f64) {
    let p = plummer_sphere(n, 1.0, 0.01, 2);
    let mut d = DirectSum::new(1.0, SofteningKernel::Plummer);
    let active: Vec<usize> = (0..n).collect();
    let (mut acc, mut pot) = (vec![[0.0; 3]; n], vec![0.0; n]);
    let (t0, c0) = (Instant::now(), cpu_seconds());
    d.compute(&p, &active, &mut acc, &mut pot);
    (t0.elapsed().as_secs_f64(), cpu_seconds() - c0)
}

#[test]
fn tree_cost_grows_like_log_n_not_like_n() {
    // A tree walk costs O(log N) interactions per particle, direct summation N − 1. From N = 2,000
    // to 16,000 (Plummer spheres, the same opening criterion) log N grows by 1.27× and N by 8×.
    // Measured: 397 and 598 (×1.51); a walk that opens every node (direct summation) fails both.
    let (build, total, _, small) = tree_cost(2_000);
    let (_, _, _, large) = tree_cost(16_000);
    println!("interactions per particle: N = 2000: {small:.0}, N = 16000: {large:.0} (ratio {:.3})", large / small);
    assert!(build > 0.0 && total > 0.0);
    assert!(large / small < 2.0, "interactions per particle grew {:.2}× for 8× the particles", large / small);
    assert!(large < 0.1 * 16_000.0, "{large} interactions per particle at N = 16,000");
    assert!(direct_cost(500).0 > 0.0);
}

/// The cost table of docs/performance/gravity.md (long, and a timing, so never a CI assertion),
/// written to validation/results/gravity_cost.json (1 thread) or gravity_cost_Nthreads.json:
/// `RAYON_NUM_THREADS=1 SIZES=1e4,1e5,1e6 DIRECT=1e4,2e4,5e4 cargo test --release --test gravity_cost cost_table -- --ignored --nocapture`.
#[test]
#[ignore]
fn cost_table() {
    use results::col;
    let threads = rayon::current_num_threads();
    let (tree_sizes, direct_sizes) = (
        std::env::var("SIZES").unwrap_or_else(|_| "1e4,1e5".into()),
        std::env::var("DIRECT").unwrap_or_else(|_| "1e4,2e4".into()),
    );
    println!("\nthreads = {threads}");
    let mut rows = Vec::new();
    for n in sizes("SIZES", &tree_sizes) {
        let (b, t, c, ipp) = tree_cost(n);
        let nlogn = n as f64 * (n as f64).log2();
        println!("tree {n}: build {b:.3} s, force {t:.3} s wall, {c:.2} CPU s, {ipp:.0} interactions/particle");
        rows.push(vec![
            "tree".into(),
            n.into(),
            b.into(),
            t.into(),
            c.into(),
            ipp.into(),
            (n as f64 / c).into(),
            (c / (ipp * n as f64) * 1e9).into(),
            (c / nlogn * 1e9).into(),
        ]);
    }
    for n in sizes("DIRECT", &direct_sizes) {
        let (t, c) = direct_cost(n);
        println!("direct {n}: force {t:.3} s wall, {c:.2} CPU s");
        rows.push(vec![
            "direct".into(),
            n.into(),
            serde_json::Value::Null,
            t.into(),
            c.into(),
            (n - 1).into(),
            (n as f64 / c).into(),
            (c / (n as f64 * (n - 1) as f64) * 1e9).into(),
            serde_json::Value::Null,
        ]);
    }
    let name = if threads == 1 { "gravity_cost".to_string() } else { format!("gravity_cost_{threads}threads") };
    results::write(
        &name,
        &format!(
            "RAYON_NUM_THREADS={threads} SIZES={tree_sizes} DIRECT={direct_sizes} cargo test --release --test gravity_cost cost_table -- --ignored --nocapture"
        ),
        &[
            col("solver", ""),
            col("N", "d"),
            col("build s (wall)", ".3f"),
            col("force s (wall)", ".3f"),
            col("force CPU s", ".2f"),
            col("interactions/particle", ".0f"),
            col("forces per CPU s", ".2g"),
            col("ns/interaction (CPU)", ".1f"),
            col("CPU/(N log₂N) ns", ".0f"),
        ],
        rows,
        &format!(
            "{threads} thread(s). Shared machine: two long physics runs occupied both cores during the measurement, \
             so the wall columns are inflated; the CPU columns (user + system of the process) are the meaningful ones."
        ),
    );
}
