//! Periodic TreePM gravity against the Ewald-summed direct periodic force (src/gravity/ewald.rs):
//! force-error percentiles on a uniform random and a clustered periodic sample, the force of a
//! pair across the split radius r_s, and the config entry point.
//!
//! `cargo test --release --test gravity_periodic periodic_tables -- --ignored --nocapture` writes
//! the tables of docs/validation/gravity.md ("Periodic boxes") to validation/results/ (the same
//! measurements the tests assert); `accuracy_table_over_mesh_size` (ignored) prints an accuracy
//! table over mesh size and r_s at N = 16384.

use frozenflux::config::{GravityConfig, Opening, Solver};
use frozenflux::gravity::ewald::ewald_all;
use frozenflux::gravity::{compute_all, GravitySolver, TreeParams, TreePm, TreePmParams};
use frozenflux::particles::{Kind, Particles};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

mod results;

const L: f64 = 1.0;

fn rel_errors(a: &[[f64; 3]], r: &[[f64; 3]]) -> Vec<f64> {
    let mut e: Vec<f64> = a
        .iter()
        .zip(r)
        .map(|(x, y)| {
            let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
            d / (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt()
        })
        .collect();
    e.sort_by(f64::total_cmp);
    e
}

fn pct(e: &[f64], q: f64) -> f64 {
    e[((e.len() - 1) as f64 * q).round() as usize]
}

fn particles(pos: Vec<[f64; 3]>) -> Particles {
    let n = pos.len();
    let mut p = Particles::new(3);
    for (i, x) in pos.into_iter().enumerate() {
        p.push(Kind::DarkMatter, i as u64, 1.0 / n as f64, x, [0.0; 3]);
    }
    p
}

/// `n` particles uniformly random in the unit periodic box.
fn uniform(n: usize, seed: u64) -> Particles {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    particles((0..n).map(|_| [rng.random::<f64>(), rng.random::<f64>(), rng.random::<f64>()]).collect())
}

/// The clustered periodic box of [`frozenflux::gravity::samples::clustered_box`].
fn clustered(n: usize, seed: u64) -> Particles {
    frozenflux::gravity::samples::clustered_box(n, seed)
}

fn treepm(pm_grid: usize, opening: Opening) -> TreePm {
    treepm_with(pm_grid, opening, 1.25, 4.5)
}

fn treepm_with(pm_grid: usize, opening: Opening, asmth: f64, rcut: f64) -> TreePm {
    let tree = TreeParams { opening, ..TreeParams::new(1.0) };
    TreePm::new(TreePmParams { tree, box_size: L, pm_grid, asmth, rcut, pm_min_active: 0.0 })
}

/// (median, p99, max) relative error of TreePM against Ewald, relative criterion measured on the
/// second call as in a run.
fn measure_with(p: &Particles, reference: &[[f64; 3]], mut s: TreePm) -> (f64, f64, f64, f64) {
    compute_all(&mut s, p);
    let (a, _) = compute_all(&mut s, p);
    let e = rel_errors(&a, reference);
    (pct(&e, 0.5), pct(&e, 0.99), e[e.len() - 1], s.interactions() as f64 / p.len() as f64)
}

/// The TreePM-against-Ewald cases of docs/validation/gravity.md: (sample, its particles, r_s in
/// mesh cells, asserted median and 99th-percentile bounds). GADGET-2's split (r_s = 1.25 cells,
/// cut-off 4.5 r_s) on a clustered box; on an unclustered one the net forces are small sums of
/// large pair terms, so the mesh's CIC error near r_s weighs more: there r_s = 2 cells meets the
/// same targets (both are measured and recorded).
fn ewald_cases() -> Vec<(&'static str, Particles, f64, f64, f64)> {
    vec![
        ("clustered (8 Plummer clumps, a = 0.02 L, + uniform half)", clustered(4096, 2), 1.25, 5e-3, 2e-2),
        ("uniform random", uniform(4096, 1), 1.25, 1e-2, 5e-2),
        ("uniform random", uniform(4096, 1), 2.0, 5e-3, 2e-2),
    ]
}

/// TreePM (64³ mesh, r_s = `asmth` cells, cut-off 4.5 r_s) against Ewald: force (median, p99,
/// max, interactions per particle) and the potential's median and 99th percentile of
/// |ΔΦ|/⟨|Φ|⟩ (TreePM's potential against the zero-mean Ewald potential).
fn treepm_vs_ewald(p: &Particles, asmth: f64) -> ([f64; 4], [f64; 2]) {
    let (reference, ref_pot) = ewald_all(&p.pos, &p.mass, L, 1.0);
    let (med, p99, max, ipp) = measure_with(p, &reference, treepm_with(64, Opening::Relative, asmth, 4.5));
    let (_, pot) = compute_all(&mut treepm_with(64, Opening::Relative, asmth, 4.5), p);
    let scale = ref_pot.iter().map(|f| f.abs()).sum::<f64>() / ref_pot.len() as f64;
    let mut de: Vec<f64> = pot.iter().zip(&ref_pot).map(|(a, b)| (a - b).abs() / scale).collect();
    de.sort_by(f64::total_cmp);
    ([med, p99, max, ipp], [pct(&de, 0.5), pct(&de, 0.99)])
}

#[test]
fn treepm_matches_ewald_on_uniform_and_clustered_boxes() {
    for (name, p, asmth, med_max, p99_max) in ewald_cases() {
        let ([med, p99, max, ipp], [pot_med, pot_p99]) = treepm_vs_ewald(&p, asmth);
        println!("{name}, r_s = {asmth} cells: median {med:.2e}, p99 {p99:.2e}, max {max:.2e}, {ipp:.0} interactions/particle");
        assert!(med < med_max && p99 < p99_max, "{name}: median {med}, p99 {p99}");
        // Potentials: TreePM's agrees with the zero-mean Ewald potential up to the mesh's error.
        println!("{name}: potential median |ΔΦ|/⟨|Φ|⟩ {pot_med:.2e}, p99 {pot_p99:.2e}");
        assert!(pot_med < 1e-2, "{name}: potential median {pot_med}");
    }
}

/// Separations of the pair-force measurement, in units of r_s: 4.4 and 4.6 on either side of
/// the cut-off at 4.5 (a pair exactly at it falls on either side by rounding).
const PAIR_SEPARATIONS: [f64; 11] = [0.1, 0.3, 0.6, 1.0, 1.5, 2.0, 3.0, 4.4, 4.6, 6.0, 8.0];

/// Mean and largest relative error of the TreePM force (32³ mesh, r_s = 1.25 cells, geometric
/// opening) of a unit mass on a light test particle at `x` r_s along a generic direction, against
/// Ewald, over 16 placements relative to the mesh.
fn pair_force_error(x: f64) -> (f64, f64) {
    let n = 32;
    let rs = 1.25 * L / n as f64;
    let dir = {
        let d = [0.48, 0.6, 0.64];
        let m: f64 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        [d[0] / m.sqrt(), d[1] / m.sqrt(), d[2] / m.sqrt()]
    };
    let r = x * rs;
    let mut errs = Vec::new();
    for k in 0..16 {
        let o = [0.3 + 0.0137 * k as f64, 0.41 + 0.0291 * k as f64, 0.77 - 0.0173 * k as f64];
        let t =
            [(o[0] + r * dir[0]).rem_euclid(L), (o[1] + r * dir[1]).rem_euclid(L), (o[2] + r * dir[2]).rem_euclid(L)];
        let mut p = Particles::new(3);
        p.push(Kind::DarkMatter, 0, 1.0, o, [0.0; 3]);
        p.push(Kind::DarkMatter, 1, 1e-10, t, [0.0; 3]);
        let (reference, _) = ewald_all(&p.pos, &p.mass, L, 1.0);
        let mut s = treepm(n, Opening::Geometric);
        let (a, _) = compute_all(&mut s, &p);
        errs.push(rel_errors(&a[1..], &reference[1..])[0]);
    }
    (errs.iter().sum::<f64>() / errs.len() as f64, errs.iter().cloned().fold(0.0, f64::max))
}

#[test]
fn pair_force_across_the_split_radius() {
    // The total (tree + mesh) force matches Ewald through the region where the split hands over
    // from the tree (r ≪ r_s) to the mesh (r ≫ r_s).
    let mut worst: f64 = 0.0;
    for x in PAIR_SEPARATIONS {
        let (mean, max) = pair_force_error(x);
        println!("r = {x:4.1} r_s: mean rel. error {mean:.2e}, max {max:.2e}");
        worst = worst.max(mean);
        // Below r_s the tree's exact short-range pair term dominates; the mesh's CIC error enters
        // at r ~ r_s … a few r_s; far out the mesh alone carries the force.
        assert!(mean < 2e-2 && max < 5e-2, "r = {x} r_s: mean {mean}, max {max}");
    }
    assert!(worst > 1e-4, "an error of exactly zero would mean the test compares a solver with itself");
}

#[test]
fn config_builds_treepm_and_refuses_bad_boxes() {
    let mut cfg = GravityConfig { solver: Solver::Treepm, pm_grid: 32, ..Default::default() };
    assert!(frozenflux::gravity::solver_for_box(&cfg, 1.0, 0.0).is_err(), "no box size");
    let s = frozenflux::gravity::solver_for_box(&cfg, 1.0, 10.0).unwrap().unwrap();
    assert!(s.name().starts_with("treepm"), "{}", s.name());
    cfg.pm_grid = 8;
    cfg.rcut = 9.0;
    assert!(frozenflux::gravity::solver_for_box(&cfg, 1.0, 10.0).is_err(), "cut-off too large for the box");
    cfg.pm_grid = 33;
    cfg.rcut = 4.5;
    assert!(frozenflux::gravity::solver_for_box(&cfg, 1.0, 10.0).is_err(), "odd mesh");
}

#[test]
fn bit_identical_for_one_and_two_threads() {
    let p = clustered(2000, 5);
    let run = |threads| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut s = treepm(32, Opening::Relative);
            compute_all(&mut s, &p);
            compute_all(&mut s, &p)
        })
    };
    assert!(run(1) == run(2));
}

#[test]
#[ignore = "accuracy table for docs/validation/gravity.md (release, ~1 min)"]
fn accuracy_table_over_mesh_size() {
    for (name, p) in [("uniform", uniform(16384, 11)), ("clustered", clustered(16384, 12))] {
        let (reference, _) = ewald_all(&p.pos, &p.mass, L, 1.0);
        for (pm_grid, asmth) in [(32, 1.25), (64, 1.25), (128, 1.25), (64, 2.0)] {
            let t = std::time::Instant::now();
            let (med, p99, max, ipp) =
                measure_with(&p, &reference, treepm_with(pm_grid, Opening::Relative, asmth, 4.5));
            println!(
                "| {name} | 16384 | {pm_grid}³ | {asmth} | {med:.2e} | {p99:.2e} | {max:.2e} | {ipp:.0} | {:.2} |",
                t.elapsed().as_secs_f64() / 2.0
            );
        }
    }
}

/// Linear growth in comoving integration: a lattice with one small-amplitude Zel'dovich plane
/// wave (growing mode: displacement ψ = A sin(kq) x̂, peculiar velocity a H f ψ) in a periodic
/// ΛCDM box, integrated with TreePM from `a0` to `a1`; returns (measured amplitude ratio,
/// D(a1)/D(a0)).
fn zeldovich_growth(mode: f64, a0: f64, a1: f64) -> (f64, f64) {
    use frozenflux::config::Config;
    use frozenflux::cosmology::Cosmology;
    use frozenflux::integrate::{Boundary, Comoving, Integrator};
    use frozenflux::units::UnitSystem;
    let units = UnitSystem::cluster();
    let cosmo = Cosmology::new(0.3, 0.7, 0.7).unwrap();
    let l = 100_000.0; // comoving kpc
    let ng = 16usize;
    let dq = l / ng as f64;
    let m = cosmo.rho_mean_matter0(&units) * l * l * l / (ng * ng * ng) as f64;
    let k = 2.0 * std::f64::consts::PI * mode / l;
    let amp = 0.01 / k; // δ = k A = 1%
    let (hub, f) = (cosmo.hubble_rate(a0, &units), cosmo.growth_rate(a0));
    let mut p = Particles::new(3);
    for a in 0..ng {
        for b in 0..ng {
            for c in 0..ng {
                let q = [(a as f64 + 0.5) * dq, (b as f64 + 0.5) * dq, (c as f64 + 0.5) * dq];
                let psi = amp * (k * q[0]).sin();
                let x = [a0 * (q[0] + psi), a0 * q[1], a0 * q[2]];
                let id = p.len() as u64;
                p.push(Kind::DarkMatter, id, m, x, [a0 * hub * f * psi, 0.0, 0.0]);
            }
        }
    }
    p.softening.iter_mut().for_each(|e| *e = dq / 20.0);
    let mut cfg = Config::default();
    let (t0, t1) = (cosmo.time(a0, &units), cosmo.time(a1, &units));
    cfg.run.t_begin = t0;
    cfg.timestep.max_dt = (t1 - t0) / 64.0;
    let tree = TreeParams::new(units.g);
    let solver =
        TreePm::new(TreePmParams { tree, box_size: l, pm_grid: 32, asmth: 1.25, rcut: 4.5, pm_min_active: 0.1 });
    let mut integ = Integrator::new(p, &cfg, Some(Box::new(solver)), Boundary::open())
        .unwrap()
        .with_comoving(Comoving { cosmo, h0: cosmo.h0_code(&units), box_size: l })
        .unwrap();
    integ.advance_to(t1).unwrap();
    // Least-squares amplitude of the x displacement against sin(k q) (ids give q).
    let q = integ.particles();
    let (mut num, mut den) = (0.0, 0.0);
    for i in 0..q.len() {
        let id = q.id[i] as usize;
        let qx = ((id / (ng * ng)) as f64 + 0.5) * dq;
        let mut d = q.pos[i][0] - qx;
        d -= l * (d / l).round();
        num += d * (k * qx).sin();
        den += (k * qx).sin().powi(2);
    }
    (num / den / amp, cosmo.growth(a1) / cosmo.growth(a0))
}

/// Relative tolerance on the growth of the Zel'dovich modes.
const GROWTH_TOL: f64 = 1e-2;

#[test]
fn comoving_zeldovich_mode_grows_as_the_linear_growth_factor() {
    for mode in [1.0, 2.0] {
        let (measured, want) = zeldovich_growth(mode, 0.1, 0.5);
        println!("mode {mode}: amplitude grew by {measured:.5}, D(0.5)/D(0.1) = {want:.5}");
        assert!((measured / want - 1.0).abs() < GROWTH_TOL, "mode {mode}: {measured} vs {want}");
    }
}

/// The TreePM and comoving-growth tables of docs/validation/gravity.md ("Periodic boxes"),
/// written to validation/results/gravity_treepm_ewald.json, gravity_treepm_pair.json and
/// gravity_comoving_growth.json (the same measurements the tests above assert):
/// `cargo test --release --test gravity_periodic periodic_tables -- --ignored --nocapture`.
#[test]
#[ignore = "tables for docs/validation/gravity.md (release, ~1 min)"]
fn periodic_tables() {
    use results::col;
    const COMMAND: &str = "cargo test --release --test gravity_periodic periodic_tables -- --ignored --nocapture";
    let mut rows = Vec::new();
    for (name, p, asmth, _, _) in ewald_cases() {
        let ([med, p99, max, ipp], [pot_med, _]) = treepm_vs_ewald(&p, asmth);
        println!("| {name} | {asmth} | {med:.2e} | {p99:.2e} | {max:.2e} | {ipp:.0} | {pot_med:.1e} |");
        rows.push(vec![name.into(), asmth.into(), med.into(), p99.into(), max.into(), ipp.into(), pot_med.into()]);
    }
    results::write(
        "gravity_treepm_ewald",
        COMMAND,
        &[
            col("sample", ""),
            col("r_s (cells)", ".3g"),
            col("median |Δa|/|a|", ".2e"),
            col("99th pct", ".2e"),
            col("max", ".2e"),
            col("interactions/particle", ".0f"),
            col("potential: median |ΔΦ|/⟨|Φ|⟩", ".1e"),
        ],
        rows,
        "N = 4096, unit box, G = 1, no softening, relative opening α = 0.005 on the second call, 64³ mesh, \
         cut-off 4.5 r_s; reference: the Ewald sum of src/gravity/ewald.rs.",
    );
    let rows = PAIR_SEPARATIONS
        .iter()
        .map(|&x| {
            let (mean, max) = pair_force_error(x);
            println!("r = {x} r_s: mean {mean:.2e}, max {max:.2e}");
            vec![x.into(), mean.into(), max.into()]
        })
        .collect();
    results::write(
        "gravity_treepm_pair",
        COMMAND,
        &[col("r / r_s", ".3g"), col("mean rel. error", ".2e"), col("max rel. error", ".2e")],
        rows,
        "A unit mass and a light test particle, 32³ mesh, r_s = 1.25 cells, geometric opening; mean and max \
         over 16 placements relative to the mesh.",
    );
    let rows = [1.0, 2.0]
        .into_iter()
        .map(|mode| {
            let (measured, want) = zeldovich_growth(mode, 0.1, 0.5);
            println!("mode {mode}: {measured:.5} vs {want:.5}");
            let err = 100.0 * (measured / want - 1.0);
            vec![
                mode.into(),
                measured.into(),
                want.into(),
                err.into(),
                (0.01 * measured * 100.0).into(),
                (100.0 * GROWTH_TOL).into(),
            ]
        })
        .collect();
    results::write(
        "gravity_comoving_growth",
        COMMAND,
        &[
            col("mode (wavelengths per box)", ".0f"),
            col("measured growth", ".5f"),
            col("D ratio", ".5f"),
            col("error %", "+.2f"),
            col("δ at a = 0.5 %", ".1f"),
            col("tolerance %", ".0f"),
        ],
        rows,
        "16³ lattice, 100 Mpc ΛCDM box, one Zel'dovich plane wave of δ = 1% at a = 0.1, TreePM 32³, comoving KDK \
         to a = 0.5; measured growth = least-squares displacement amplitude ratio; δ at a = 0.5 = 1% × that ratio.",
    );
}
