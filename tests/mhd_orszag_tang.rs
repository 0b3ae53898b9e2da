//! Orszag–Tang vortex: the 2D grid reference on an exact solution, and SPMHD at small N against it.
//!
//! The ignored tests are the measurements of docs/validation/orszag-tang.md:
//! `cargo test --release --test mhd_orszag_tang -- --ignored --nocapture`.

use frozenflux::problems::mhd_grid2d::{alfven_error, alfven_wave, Options, Solver};
use frozenflux::problems::mhd_reference::{Flux, Limiter};
use frozenflux::problems::orszag_tang;
use frozenflux::problems::{run_problem, ProblemArgs};
use std::time::Instant;

mod results;

fn alfven_l1(n: usize, opts: Options) -> (f64, f64) {
    let mut s = Solver::new(n, 5.0 / 3.0, |x, y| alfven_wave(x, y, 0.1), opts).unwrap();
    s.advance_to(1.0 / 5f64.sqrt()).unwrap(); // one period
    alfven_error(&s, 0.1)
}

#[test]
fn grid_solver_alfven_wave_converges_at_second_order() {
    // exact nonlinear solution oblique to the grid: L1(B_⊥) must fall at ≈ 2nd order
    let e16 = alfven_l1(16, Options::default()).0;
    let e32 = alfven_l1(32, Options::default()).0;
    let order = (e16 / e32).log2();
    // measured: docs/validation/orszag-tang.md
    // (measured 2.13; a first-order scheme gives ≈ 1)
    assert!(order > 1.8, "order {order} (L1 {e16:.3e} → {e32:.3e})");
    assert!(e32 < 6.5e-3, "L1(B_perp) at 32² = {e32:.3e} (measured 5.86e-3)");
}

#[test]
fn grid_solver_minmod_is_more_diffusive_than_mc() {
    // minmod is more diffusive than MC on a smooth wave: a sanity check that the limiter matters
    let mc = alfven_l1(24, Options::default()).0;
    let mm = alfven_l1(24, Options { limiter: Limiter::Minmod, ..Options::default() }).0;
    assert!(mc < mm, "MC {mc:.3e} vs minmod {mm:.3e}");
}

#[test]
fn grid_solver_conserves_energy_on_orszag_tang() {
    // conservative fluxes on a periodic grid: total energy to round-off, while a fifth of the
    // kinetic energy is turned into heat and field by t = 0.2
    let mut s = Solver::new(32, orszag_tang::GAMMA, orszag_tang::initial, Options::default()).unwrap();
    let e0 = s.energies();
    s.advance_to(0.2).unwrap();
    let e1 = s.energies();
    assert!(((e1.total() - e0.total()) / e0.total()).abs() < 1e-12, "{e0:?} → {e1:?}");
    assert!(e1.kinetic < 0.95 * e0.kinetic, "{e0:?} → {e1:?}");
}

/// The Alfvén-wave convergence table of docs/orszag-tang.md §1, written to
/// validation/results/ot_grid_alfven.json.
#[test]
#[ignore = "measurement (release): Alfvén-wave convergence table"]
fn measure_alfven_convergence() {
    use results::col;
    let mut rows = Vec::new();
    let (mut prev_hlld, mut prev_hll): (Option<f64>, Option<f64>) = (None, None);
    for n in [16, 32, 64, 128] {
        let t0 = Instant::now();
        let (eb, ev) = alfven_l1(n, Options { flux: Flux::Hlld, ..Options::default() });
        let (eb_hll, _) = alfven_l1(n, Options { flux: Flux::Hll, ..Options::default() });
        let order = |prev: Option<f64>, e: f64| prev.map(|p| (p / e).log2());
        println!(
            "alfven n={n} HLLD L1(B_perp)={eb:.4e} L1(v_z)={ev:.4e} HLL L1(B_perp)={eb_hll:.4e} wall={:.2}s",
            t0.elapsed().as_secs_f64()
        );
        rows.push(vec![
            format!("{n}²").into(),
            eb.into(),
            order(prev_hlld, eb).into(),
            ev.into(),
            eb_hll.into(),
            order(prev_hll, eb_hll).into(),
        ]);
        (prev_hlld, prev_hll) = (Some(eb), Some(eb_hll));
    }
    results::write(
        "ot_grid_alfven",
        "cargo test --release --test mhd_orszag_tang -- --ignored --nocapture measure_alfven",
        &[
            col("cells", ""),
            col("L1(B_⊥) HLLD", ".2e"),
            col("order", ".2f"),
            col("L1(v_z) HLLD", ".2e"),
            col("L1(B_⊥) HLL", ".2e"),
            col("order", ".2f"),
        ],
        rows,
        "Circularly polarised Alfvén wave, wave vector 2π(1, 2), after one period t = 1/√5; L1 against the \
         initial state; order = log2(L1(n/2)/L1(n)).",
    );
}

/// The grid Orszag–Tang self-convergence tables of docs/orszag-tang.md §1 (differences of each
/// grid against the finest, energies and the GLM residual at t = 0.5), written to
/// validation/results/ot_grid_convergence.json and ot_grid_energies.json; `OT_GRID_OUT=DIR`
/// also writes the cuts of every grid (`DIR/grid_cuts_N.csv`, the files of data/orszag-tang).
#[test]
#[ignore = "measurement (release): grid Orszag–Tang self-convergence, writes cuts"]
fn measure_grid_orszag_tang() {
    use results::col;
    let sizes: Vec<usize> = std::env::var("OT_GRID_SIZES")
        .unwrap_or_else(|_| "128,256,512".into())
        .split(',')
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let out = std::env::var("OT_GRID_OUT").ok();
    let mut sols = Vec::new();
    let mut energy_rows = Vec::new();
    for &n in &sizes {
        let t0 = Instant::now();
        let e0 = Solver::new(n, orszag_tang::GAMMA, orszag_tang::initial, Options::default()).unwrap().energies();
        let s = orszag_tang::reference(n, 0.5).unwrap();
        let wall = t0.elapsed().as_secs_f64();
        let e = s.energies();
        println!(
            "grid n={n} steps={} wall={wall:.1}s E_kin={:.5} E_th={:.5} E_mag={:.5} E_tot={:.6} dx|divB|/|B|={:.3e}",
            s.steps(),
            e.kinetic,
            e.thermal,
            e.magnetic,
            e.total(),
            s.mean_div_b_rel()
        );
        for (t, e) in [("0", e0), ("0.5", e)] {
            let de = if t == "0" { None } else { Some((e.total() - e0.total()) / e0.total()) };
            energy_rows.push(vec![
                format!("{n}²").into(),
                t.into(),
                e.kinetic.into(),
                e.thermal.into(),
                e.magnetic.into(),
                e.total().into(),
                de.into(),
                if t == "0" { None } else { Some(s.mean_div_b_rel()) }.into(),
            ]);
        }
        if let Some(dir) = &out {
            let mut csv = String::from("y,x,rho,p,bmag\n");
            for yc in orszag_tang::CUTS {
                for i in 0..n {
                    let x = (i as f64 + 0.5) / n as f64;
                    let w = s.sample(x, yc);
                    let bm = (w.b[0] * w.b[0] + w.b[1] * w.b[1] + w.b[2] * w.b[2]).sqrt();
                    csv.push_str(&format!("{yc},{x},{:.6e},{:.6e},{:.6e}\n", w.rho, w.p, bm));
                }
            }
            std::fs::write(format!("{dir}/grid_cuts_{n}.csv"), csv).unwrap();
        }
        sols.push((n, s, wall));
    }
    // differences of each against the finest, along the cuts (at 1024 points) and over the map
    let (nf, fine, _) = sols.last().unwrap();
    let mut rows = Vec::new();
    for (n, s, wall) in &sols {
        let mut row: Vec<serde_json::Value> = vec![format!("{n}²").into()];
        if n == nf {
            row.push("–".into());
            row.extend(std::iter::repeat_n(serde_json::Value::Null, 6));
        } else {
            row.push(format!("{nf}²").into());
            for yc in orszag_tang::CUTS {
                let m = 1024;
                let (mut dr, mut dp) = (0.0, 0.0);
                for i in 0..m {
                    let x = (i as f64 + 0.5) / m as f64;
                    let (a, b) = (s.sample(x, yc), fine.sample(x, yc));
                    dr += (a.rho - b.rho).abs();
                    dp += (a.p - b.p).abs();
                }
                println!("cut y={yc}: L1(rho) {n} vs {nf} = {:.4e}, L1(p) = {:.4e}", dr / m as f64, dp / m as f64);
                row.extend([(dr / m as f64).into(), (dp / m as f64).into()]);
            }
            let (mut dr, mut dp) = (0.0, 0.0);
            for j in 0..*n {
                for i in 0..*n {
                    let (x, y) = ((i as f64 + 0.5) / *n as f64, (j as f64 + 0.5) / *n as f64);
                    let (a, b) = (s.cell(i, j), fine.sample(x, y));
                    dr += (a.rho - b.rho).abs();
                    dp += (a.p - b.p).abs();
                }
            }
            let c = (n * n) as f64;
            println!("map: L1(rho) {n} vs {nf} = {:.4e}, L1(p) = {:.4e}", dr / c, dp / c);
            row.extend([(dr / c).into(), (dp / c).into()]);
        }
        row.extend([s.steps().into(), (*wall).into()]);
        rows.push(row);
    }
    let threads = rayon::current_num_threads();
    let command = "RAYON_NUM_THREADS=1 OT_GRID_OUT=target/ot-grid cargo test --release --test mhd_orszag_tang \
                   -- --ignored --nocapture measure_grid";
    results::write(
        "ot_grid_convergence",
        command,
        &[
            col("grid", ""),
            col("vs", ""),
            col("L1 ρ cut 0.3125", ".2e"),
            col("L1 p cut 0.3125", ".2e"),
            col("L1 ρ cut 0.4277", ".2e"),
            col("L1 p cut 0.4277", ".2e"),
            col("L1 ρ map", ".2e"),
            col("L1 p map", ".2e"),
            col("steps", "d"),
            col("wall s", ".0f"),
        ],
        rows,
        &format!(
            "t = 0.5; cuts sampled at 1024 points, map at the coarse cell centres. Wall seconds with {threads} \
             thread(s) on the shared machine (other jobs running): indicative only."
        ),
    );
    results::write(
        "ot_grid_energies",
        command,
        &[
            col("grid", ""),
            col("t", ""),
            col("E_kin", ".5f"),
            col("E_th", ".5f"),
            col("E_mag", ".5f"),
            col("E_total", ".6f"),
            col("ΔE/E", "+.1e"),
            col("Δx|∇·B|/|B|", ".2g"),
        ],
        energy_rows,
        "Cell sums; Δx|∇·B|/|B| (mean over the cells, central differences) is the GLM residual.",
    );
}

fn run_ot(n: usize, sets: &[&str]) -> (frozenflux::problems::output::Summary, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let args = ProblemArgs {
        n: Some(n),
        t_end: None,
        out: dir.path().to_path_buf(),
        sets: sets.iter().map(|s| s.to_string()).collect(),
    };
    (run_problem("orszag-tang", &args).unwrap(), dir)
}

#[test]
fn orszag_tang_small_n_against_grid() {
    // 24² particles against the 96² grid at t = 0.5 (docs/validation/orszag-tang.md).
    // Measured (release): L1 map ρ 0.0355, p 0.0420, |B| 0.0739; cut y = 0.4277 ρ 0.0289;
    // E_mag 0.0702 (grid 0.0595); ΔE/E 7.5e-3. The same flow without MHD (mhd.enabled = false:
    // no magnetic force, no induction) gives 0.056, 0.069, 0.127, 0.079, E_mag 0.0396; with the
    // resistivity α_B = 1 (field diffused away) 0.052, 0.070, 0.25, 0.072, E_mag 0.0022.
    let (s, dir) = run_ot(24, &[]);
    let m = &s.norms["L1_map"];
    let c = &s.norms["L1_cut_0.4277"];
    assert!(m["rho"] < 0.043, "L1 map rho {}", m["rho"]);
    assert!(m["p"] < 0.05, "L1 map p {}", m["p"]);
    assert!(m["bmag"] < 0.09, "L1 map |B| {}", m["bmag"]);
    assert!(c["rho"] < 0.045, "L1 cut 0.4277 rho {}", c["rho"]);
    let em = s.extra["energies_final"]["magnetic"].as_f64().unwrap();
    let eg = s.extra["grid_energies_final"]["magnetic"].as_f64().unwrap();
    assert!(em > 0.85 * eg && em < 1.3 * eg, "magnetic energy {em} vs grid {eg}");
    let de = s.extra["energy_rel_change"].as_f64().unwrap();
    assert!(de.abs() < 0.015, "energy drift {de}");
    for f in ["final.csv", "summary.json", "energies.csv", "divb.csv", "cuts.csv", "cuts.png", "density_sph.png"] {
        assert!(dir.path().join(f).exists(), "{f} missing");
    }
}
