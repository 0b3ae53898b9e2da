//! The two-sample KS test against scipy.stats.ks_2samp (vectors made by
//! tests/data/analysis_ks_scipy.py, scipy version recorded in the JSON), and its p-values on
//! samples drawn from one distribution (uniform p) and from two (small p).

use frozenflux::analysis::stats::{ks_2samp, percentile};

#[test]
fn ks_matches_scipy_ks_2samp() {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/analysis_ks_scipy.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = v["cases"].as_array().unwrap();
    assert!(cases.len() >= 8);
    for c in cases {
        let a: Vec<f64> = c["a"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let b: Vec<f64> = c["b"].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
        let r = ks_2samp(&a, &b).unwrap();
        let (d, p) = (c["d"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        println!("{}: D {} vs {d}, p {:.10e} vs {p:.10e}", c["name"], r.d, r.p);
        assert!((r.d - d).abs() < 1e-12, "{}: D {} vs scipy {d}", c["name"], r.d);
        assert!((r.p - p).abs() < 1e-6, "{}: p {} vs scipy {p}", c["name"], r.p);
        assert!(r.exact);
    }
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
    for seed in 0..40 {
        p_same.push(ks_2samp(&draw(200, seed, 1.0), &draw(200, 1000 + seed, 1.0)).unwrap().p);
        p_diff.push(ks_2samp(&draw(200, seed, 1.0), &draw(200, 1000 + seed, 2.0)).unwrap().p);
    }
    // same distribution: the p-values are uniform (median ≈ 0.5, about 10% below 0.1)
    let below = |v: &[f64], x: f64| v.iter().filter(|p| **p < x).count();
    let med_same = percentile(&p_same, 50.0);
    let med_diff = percentile(&p_diff, 50.0);
    println!("median p: same {med_same:.3} ({} of 40 below 0.1), different {med_diff:.2e}", below(&p_same, 0.1));
    assert!(med_same > 0.3 && med_same < 0.7, "median p for one distribution {med_same}");
    assert!(below(&p_same, 0.1) <= 10, "{p_same:?}");
    assert!(med_diff < 1e-3 && below(&p_diff, 0.05) >= 38, "{p_diff:?}");
}
