//! The tables of docs/validation/mhd.md §1: the 1D finite-volume MHD reference
//! (`problems::mhd_reference`, HLLD + MUSCL/MC + SSP-RK2, CFL 0.5) on Sod against the exact
//! Riemann solution, its Brio–Wu self-convergence, and the Brio–Wu plateau states of the
//! 10⁴-cell solution the shock-tube problems compare with. The asserted versions are the unit
//! tests `cargo test --lib problems::mhd_reference`; this measurement writes
//! validation/results/mhd_fv_*.json:
//! `cargo test --release --test mhd_fv_reference -- --ignored --nocapture`.

use frozenflux::problems::mhd_reference::{l1, solve, Flux, Limiter, Prim, Tube};
use frozenflux::problems::riemann_exact::{Prim as RPrim, Riemann};
use serde_json::Value;

mod results;

const COMMAND: &str = "cargo test --release --test mhd_fv_reference -- --ignored --nocapture";

/// The L1 sample points of the shock-tube problems: 900 points evenly in x ∈ [0.05, 0.95].
fn sample_points() -> Vec<f64> {
    (0..900).map(|i| 0.05 + 0.9 * (i as f64 + 0.5) / 900.0).collect()
}

fn order(prev: Option<f64>, cur: f64, ratio: f64) -> Value {
    prev.map(|p| (p / cur).ln() / ratio.ln()).into()
}

#[test]
#[ignore = "measurement (release, ~1 min): the finite-volume reference tables of docs/validation/mhd.md §1"]
fn fv_reference_tables() {
    use results::col;
    let xs = sample_points();

    // Sod against the exact solution.
    let tube = Tube::sod();
    let exact = Riemann::solve(RPrim { rho: 1.0, v: 0.0, p: 1.0 }, RPrim { rho: 0.125, v: 0.0, p: 0.1 }, 1.4).unwrap();
    let at = |x: f64| exact.sample((x - tube.x_interface) / tube.t_end);
    let mut rows = Vec::new();
    let mut prev: Option<[f64; 3]> = None;
    for n in [100, 200, 400, 800, 1600] {
        let prof = solve(&tube, n, tube.t_end, Flux::Hlld, Limiter::Mc, 0.5).unwrap();
        let e = [
            l1(&xs, |x| prof.sample(x).rho, |x| at(x).rho),
            l1(&xs, |x| prof.sample(x).vx, |x| at(x).v),
            l1(&xs, |x| prof.sample(x).p, |x| at(x).p),
        ];
        println!("sod {n}: L1 rho {:.3e} v {:.3e} p {:.3e}", e[0], e[1], e[2]);
        let mut row: Vec<Value> = vec![n.into()];
        for k in 0..3 {
            row.push(e[k].into());
            row.push(order(prev.map(|p| p[k]), e[k], 2.0));
        }
        rows.push(row);
        prev = Some(e);
    }
    results::write(
        "mhd_fv_sod",
        COMMAND,
        &[
            col("cells", "d"),
            col("L1(ρ)", ".2e"),
            col("order", ".2f"),
            col("L1(v)", ".2e"),
            col("order", ".2f"),
            col("L1(p)", ".2e"),
            col("order", ".2f"),
        ],
        rows,
        "HLLD, MC limiter, CFL 0.5, t = 0.2, against `problems::riemann_exact`; L1 over 900 points in \
         [0.05, 0.95]; order = log2(L1(n/2)/L1(n)).",
    );

    // Brio–Wu: self-convergence against the 10⁴-cell solution, HLL against HLLD, plateaus.
    let tube = Tube::brio_wu();
    let fine = solve(&tube, 10_000, tube.t_end, Flux::Hlld, Limiter::Mc, 0.5).unwrap();
    let mut rows = Vec::new();
    let mut prev: Option<(usize, f64)> = None;
    for n in [400, 1000, 2500, 5000] {
        let prof = solve(&tube, n, tube.t_end, Flux::Hlld, Limiter::Mc, 0.5).unwrap();
        let e = [
            l1(&xs, |x| prof.sample(x).rho, |x| fine.sample(x).rho),
            l1(&xs, |x| prof.sample(x).by, |x| fine.sample(x).by),
        ];
        println!("brio-wu {n} vs 10^4: L1 rho {:.3e} By {:.3e}", e[0], e[1]);
        let ord = prev.map(|(m, p)| (p / e[0]).ln() / (n as f64 / m as f64).ln());
        rows.push(vec![n.into(), e[0].into(), ord.into(), e[1].into()]);
        prev = Some((n, e[0]));
    }
    let hlld = solve(&tube, 1600, tube.t_end, Flux::Hlld, Limiter::Mc, 0.5).unwrap();
    let hll = solve(&tube, 1600, tube.t_end, Flux::Hll, Limiter::Mc, 0.5).unwrap();
    let d_hll = l1(&xs, |x| hlld.sample(x).rho, |x| hll.sample(x).rho);
    results::write(
        "mhd_fv_brio_wu_convergence",
        COMMAND,
        &[
            col("cells", "d"),
            col("L1(ρ) vs 10⁴ cells", ".2e"),
            col("order ρ", ".2f"),
            col("L1(B_y) vs 10⁴ cells", ".2e"),
        ],
        rows,
        &format!(
            "HLLD, MC, CFL 0.5, t = 0.1; order per cell-count ratio. HLLD against HLL at 1600 cells: \
             L1(ρ) = {d_hll:.2e}."
        ),
    );
    let regions: [(&str, f64); 4] = [
        ("after left fast rarefaction", 0.44),
        ("compound → contact", 0.52),
        ("contact → slow shock", 0.60),
        ("slow shock → right rarefaction", 0.75),
    ];
    let rows = regions
        .iter()
        .map(|&(name, x)| {
            let w: Prim = fine.sample(x);
            vec![format!("{name} (x = {x})").into(), w.rho.into(), w.vx.into(), w.vy.into(), w.by.into(), w.p.into()]
        })
        .collect();
    results::write(
        "mhd_fv_brio_wu_plateaus",
        COMMAND,
        &[col("region", ""), col("ρ", ".4f"), col("v_x", ".4f"), col("v_y", ".4f"), col("B_y", ".4f"), col("p", ".4f")],
        rows,
        "The 10⁴-cell HLLD reference at t = 0.1, sampled (linear interpolation) at x; Heaviside–Lorentz B.",
    );
}
