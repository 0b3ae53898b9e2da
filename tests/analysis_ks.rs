//! The two-sample KS test against scipy.stats.ks_2samp (vectors made by
//! tests/data/analysis_ks_scipy.py, scipy version recorded in the JSON), and its p-values on
//! samples drawn from one distribution (uniform p) and from two (small p).

mod results;
use frozenflux::analysis::stats::{ks_2samp, percentile};
use results::{fill, Table};

/// The test-summary table of docs/validation/analysis.md (`python3 validation/test_tables.py
/// analysis_ks_tests`): one row per check, written next to its assertion.
const TABLE: Table = Table {
    name: "analysis_ks_tests",
    columns: &[("check", ""), ("measured", ""), ("tolerance", "")],
    rows: &["scipy", "same", "different"],
    notes: "",
};

#[test]
fn ks_matches_scipy_ks_2samp() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/analysis_ks_scipy.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.len() >= 8);
    const TOL_D: f64 = 1e-12;
    const TOL_P: f64 = 1e-6;
    let (mut worst_d, mut worst_p, mut worst_rel_p) = (0.0f64, 0.0f64, 0.0f64);
    for c in cases {
        let a: Vec<f64> = c["a"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let b: Vec<f64> = c["b"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let r = ks_2samp(&a, &b).unwrap();
        let (d, p) = (c["d"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        println!("{}: D {} vs {d}, p {:.10e} vs {p:.10e}", c["name"], r.d, r.p);
        assert!((r.d - d).abs() < TOL_D, "{}: D {} vs scipy {d}", c["name"], r.d);
        assert!((r.p - p).abs() < TOL_P, "{}: p {} vs scipy {p}", c["name"], r.p);
        assert!(r.exact);
        worst_d = worst_d.max((r.d - d).abs());
        worst_p = worst_p.max((r.p - p).abs());
        worst_rel_p = worst_rel_p.max((r.p / p - 1.0).abs());
    }
    results::row(
        &TABLE,
        "scipy",
        vec![
            format!(
                "D and exact p vs scipy.stats.ks_2samp, {} cases of tests/data/analysis_ks_scipy.json",
                cases.len()
            )
            .into(),
            fill("largest |ΔD| = {}, |Δp| = {} (relative {})", &[worst_d, worst_p, worst_rel_p], ".1e"),
            fill("D: {}, p: {}", &[TOL_D, TOL_P], ".0e"),
        ],
    );
    assert!(ks_2samp(&[], &[1.0]).is_none());
}

#[test]
fn ks_of_samples_from_one_distribution_is_not_small_and_of_two_is() {
    // 200 exponential draws each: same distribution → p is uniform on [0, 1] (fixed seeds here:
    // p not small); twice the scale → D ≈ 0.25, p ≈ 1e-5.
    use rand::{Rng, SeedableRng};
    let draw = |n: usize, seed: u64, scale: f64| -> Vec<f64> {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| -scale * (1.0 - rng.random::<f64>()).ln()).collect()
    };
    let mut p_same = Vec::new();
    let mut p_diff = Vec::new();
    const PAIRS: u64 = 40;
    const N: usize = 200;
    for seed in 0..PAIRS {
        p_same.push(ks_2samp(&draw(N, seed, 1.0), &draw(N, 1000 + seed, 1.0)).unwrap().p);
        p_diff.push(ks_2samp(&draw(N, seed, 1.0), &draw(N, 1000 + seed, 2.0)).unwrap().p);
    }
    // same distribution: the p-values are uniform (median ≈ 0.5, about 10% below 0.1)
    let below = |v: &[f64], x: f64| v.iter().filter(|p| **p < x).count();
    let med_same = percentile(&p_same, 50.0);
    let med_diff = percentile(&p_diff, 50.0);
    println!("median p: same {med_same:.3} ({} of 40 below 0.1), different {med_diff:.2e}", below(&p_same, 0.1));
    const SAME_MEDIAN: (f64, f64) = (0.3, 0.7);
    const SAME_MAX_BELOW_01: usize = 10;
    const DIFF_MEDIAN_MAX: f64 = 1e-3;
    const DIFF_MIN_BELOW_005: usize = 38;
    assert!(med_same > SAME_MEDIAN.0 && med_same < SAME_MEDIAN.1, "median p for one distribution {med_same}");
    assert!(below(&p_same, 0.1) <= SAME_MAX_BELOW_01, "{p_same:?}");
    assert!(med_diff < DIFF_MEDIAN_MAX && below(&p_diff, 0.05) >= DIFF_MIN_BELOW_005, "{p_diff:?}");
    results::row(
        &TABLE,
        "same",
        vec![
            format!("p of {PAIRS} pairs of {N} + {N} exponential draws, same distribution (p uniform)").into(),
            fill("median p {}, {} of {} below 0.1", &[med_same, below(&p_same, 0.1) as f64, PAIRS as f64], ".3g"),
            fill("median in {}–{}, ≤ {} below 0.1", &[SAME_MEDIAN.0, SAME_MEDIAN.1, SAME_MAX_BELOW_01 as f64], ".3g"),
        ],
    );
    results::row(
        &TABLE,
        "different",
        vec![
            "the same pairs, scale 2 vs 1 (D ≈ 0.25)".into(),
            fill("median p {}, {} of {} below 0.05", &[med_diff, below(&p_diff, 0.05) as f64, PAIRS as f64], ".2g"),
            fill("median < {}, ≥ {} below 0.05", &[DIFF_MEDIAN_MAX, DIFF_MIN_BELOW_005 as f64], ".3g"),
        ],
    );
}
