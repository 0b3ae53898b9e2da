//! The paper's ∇·B claim (section 2.3/4.2), measured in 3D: a divergence-free field on a
//! perturbed 10³ lattice in a periodic box, stirred by a smooth compressive + shearing flow. The
//! paper says that with the v(∇·B) term of eq. (8) dropped |∇·B| grows at most like |B|, and grows
//! strongly with it. Measured here: NOT reproduced (docs/validation/mhd.md §5) — the median
//! |∇·B|/|B| grows ≈ 6.7× by t = 0.6 without the term and ≈ 7.0× with it. That discrepancy is
//! recorded (printed, and `div_b_claim_table` writes validation/results/mhd_divb_claim.json for
//! the doc table), not asserted. What is asserted is what the equations require:
//! - the dropped form of eq. (12) only sees v_ab, so it is Galilean invariant: the same stirring
//!   inside a bulk flow of 2 c_s gives the same ∇·B growth (measured equal to 1e-13, asserted 1e-6;
//!   an induction using v_a instead of v_ab gives 18.58 vs 17.32 and fails);
//! - the v_a(∇·B)_a term is proportional to a divergence that starts at the discretisation level,
//!   so both forms start from the same state;
//! - ψ cleaning lowers the relative divergence (its purpose).

use frozenflux::config::Config;
use frozenflux::integrate::{Boundary, Integrator};
use frozenflux::mhd::divb::{grid_stats, particle_stats, Grid};
use frozenflux::particles::{Kind, Particles};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;

mod results;

/// Flow amplitude (1: v ≈ 0.5 c_s; 0.2 measured too, see docs/validation/mhd.md).
const AMP: f64 = 1.0;

fn setup(n: usize) -> Particles {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(42);
    let mut p = Particles::new(3);
    let dx = 1.0 / n as f64;
    let k = 2.0 * PI;
    let mut id = 0;
    for i in 0..n {
        for j in 0..n {
            for l in 0..n {
                let mut x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, (l as f64 + 0.5) * dx];
                for c in x.iter_mut() {
                    *c += 0.1 * dx * rng.random_range(-1.0..1.0);
                }
                let v = [
                    AMP * (0.5 * (k * x[1]).sin() + 0.3 * (k * x[0]).sin()),
                    AMP * (0.5 * (k * x[2]).sin() + 0.3 * (k * x[1]).sin()),
                    AMP * (0.5 * (k * x[0]).sin() + 0.3 * (k * x[2]).sin()),
                ];
                p.push(Kind::Gas, id, dx * dx * dx, x, v);
                let g = id as usize;
                p.gas.u[g] = 0.9; // c_s = 1 for γ = 5/3
                                  // ABC-type field: ∇·B = 0 analytically, β ≈ 10
                p.gas.b[g] = [1.2 * (k * x[1] + 0.3).sin(), 1.2 * (k * x[2] + 1.1).sin(), 1.2 * (k * x[0] + 2.0).sin()];
                id += 1;
            }
        }
    }
    p
}

/// SPH and grid ∇·B measures at one time.
#[derive(Debug, Clone, Copy)]
struct Measure {
    /// Median SPH |∇·B| (density loop, difference form).
    div_b: f64,
    /// Mass-weighted mean |B|.
    b: f64,
    /// Median h|∇·B|/|B|.
    rel: f64,
    /// Median |∇·B| of the field extrapolated to a grid by eq. (4) (the paper's estimator).
    grid_div_b: f64,
    /// RMS |B| on that grid.
    grid_b: f64,
}

fn measure(integ: &Integrator) -> Measure {
    let s = particle_stats(integ.particles(), None);
    // interior grid (eq. 4 extrapolation does not wrap; 2h ≈ 0.25 here)
    let grid = Grid::cube([0.3; 3], 0.4, 16, 3);
    let g = grid_stats(integ.particles(), &grid);
    Measure {
        div_b: s.abs_div_b[1],
        b: s.mean_b,
        rel: s.h_div_b_over_b[1],
        grid_div_b: g.abs_div_b[1],
        grid_b: g.b_rms,
    }
}

/// Measures at t = 0.02 and at each of `times`, for `[mhd]` settings `mhd` and a bulk flow
/// `bulk` (in units of c_s, along x) added to the stirring.
fn history(mhd: &str, bulk: f64, times: &[f64]) -> Vec<Measure> {
    let text = format!(
        "[run]\nunits = \"dimensionless\"\ncosmological = false\ndim = 3\n[sph]\ngamma = 1.6666666666666667\n\
         [mhd]\n{mhd}\n[timestep]\nmax_dt = 0.02\n"
    );
    let cfg = Config::from_str_with(&text, "<divb test>", &[]).unwrap();
    let mut p = setup(10);
    for v in p.vel.iter_mut() {
        v[0] += bulk;
    }
    let mut integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0; 3])).unwrap();
    integ.advance_to(0.02).unwrap();
    let mut out = vec![measure(&integ)];
    for &t in times {
        integ.advance_to(t).unwrap();
        out.push(measure(&integ));
    }
    out
}

/// Growth of median |∇·B| / mean |B| (SPH) and of the grid median |∇·B| / B_rms between two measures.
fn growth(a: &Measure, b: &Measure) -> (f64, f64) {
    ((b.div_b / b.b) / (a.div_b / a.b), (b.grid_div_b / b.grid_b) / (a.grid_div_b / a.grid_b))
}

#[test]
fn div_b_growth_with_and_without_the_term_is_recorded() {
    let d = history("div_b_term = false", 0.0, &[0.6]);
    let k = history("div_b_term = true", 0.0, &[0.6]);
    let (dropped, dropped_grid) = growth(&d[0], &d[1]);
    let (kept, kept_grid) = growth(&k[0], &k[1]);
    // the record (docs/validation/mhd.md §5: the paper's "at most like |B|" would be ≤ 1 dropped)
    println!(
        "{}",
        serde_json::json!({
            "t": 0.6, "dropped": {"growth_sph": dropped, "growth_grid": dropped_grid, "mean_b": [d[0].b, d[1].b]},
            "kept": {"growth_sph": kept, "growth_grid": kept_grid, "mean_b": [k[0].b, k[1].b]},
        })
    );
    for g in [dropped, dropped_grid, kept, kept_grid] {
        assert!(g.is_finite() && g > 0.0, "growth {g}");
    }
    // the kept term is ∝ (∇·B)_a, at the discretisation level at the start: same initial state
    assert!((k[0].rel / d[0].rel - 1.0).abs() < 0.05, "start: kept {} vs dropped {}", k[0].rel, d[0].rel);
}

#[test]
fn dropped_form_is_galilean_invariant_and_cleaning_lowers_div_b() {
    // measured (t = 0.3): growth 2.6084 with and without a 2 c_s bulk flow, equal to 1e-13 (the
    // integrator sees only relative velocities: the same steps); median h|∇·B|/|B| 0.0204 with
    // cleaning vs 0.0286 without
    let n = history("div_b_term = false", 0.0, &[0.3]);
    let b = history("div_b_term = false", 2.0, &[0.3]);
    let c = history("cleaning = true", 0.0, &[0.3]);
    let (still, _) = growth(&n[0], &n[1]);
    let (moving, _) = growth(&b[0], &b[1]);
    println!("t = 0.3: growth dropped {still:.4}, dropped in a bulk flow of 2 c_s {moving:.4}");
    println!(
        "median h|divB|/|B| at t = 0.3: no cleaning {:.4}, cleaning {:.4} (t = 0.02: {:.4} / {:.4})",
        n[1].rel, c[1].rel, n[0].rel, c[0].rel
    );
    assert!((moving / still - 1.0).abs() < 1e-6, "bulk flow changes the dropped form: {moving} vs {still}");
    assert!((b[1].rel / n[1].rel - 1.0).abs() < 1e-6, "h|divB|/|B| {} vs {}", b[1].rel, n[1].rel);
    assert!(c[1].rel < 0.85 * n[1].rel, "cleaning {} vs none {}", c[1].rel, n[1].rel);
    assert!((c[0].rel / n[0].rel - 1.0).abs() < 0.05, "same start");
}

/// The table of docs/validation/mhd.md §5, written to validation/results/mhd_divb_claim.json
/// (test profile, a few minutes: `cargo test --test mhd_divb -- --ignored --nocapture`).
#[test]
#[ignore]
fn div_b_claim_table() {
    let times = [0.3, 0.6, 1.2];
    let mut rows = Vec::new();
    for (name, mhd, bulk) in [
        ("term dropped (paper)", "div_b_term = false", 0.0),
        ("term kept", "div_b_term = true", 0.0),
        ("dropped, bulk flow 2 c_s", "div_b_term = false", 2.0),
        ("kept, bulk flow 2 c_s", "div_b_term = true", 2.0),
        ("cleaning σ = 1 (term dropped)", "cleaning = true", 0.0),
        ("kept + cleaning, bulk 2 c_s", "div_b_term = true\ncleaning = true", 2.0),
    ] {
        let h = history(mhd, bulk, &times);
        let mut row = vec![serde_json::json!(name), serde_json::json!(h[0].rel)];
        for m in &h[1..] {
            let (s, g) = growth(&h[0], m);
            row.extend([serde_json::json!(s), serde_json::json!(g), serde_json::json!(m.rel)]);
        }
        println!("{row:?}");
        rows.push(row);
    }
    let div = "h|∇·B|/|B|";
    let mut cols = vec![results::col("run", ""), results::col(format!("{div} t = 0.02"), ".4f")];
    for t in times {
        cols.push(results::col(format!("SPH growth t = {t}"), ".2f"));
        cols.push(results::col(format!("grid growth t = {t}"), ".2f"));
        cols.push(results::col(format!("{div} t = {t}"), ".4f"));
    }
    results::write(
        "mhd_divb_claim",
        "cargo test --test mhd_divb -- --ignored --nocapture",
        &cols,
        rows,
        "Growth = (median |∇·B| / mean |B|)(t) over its value at t = 0.02 (SPH estimator), and the same for the \
         eq. (4) grid estimator (interior [0.3, 0.7]³, 16³ points, median |∇·B| / B_rms).",
    );
}
