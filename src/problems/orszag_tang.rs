//! Orszag & Tang (1979) vortex in 2D (M-11): the standard nonlinear SPMHD test of shocks
//! interacting with a strong, tangled field.
//!
//! Periodic unit square, γ = 5/3, ρ = 25/(36π), p = 5/(12π), v = (−sin 2πy, sin 2πx),
//! B = B₀(−sin 2πy, sin 4πx) with B₀ = 1/√(4π) in Heaviside–Lorentz units (the Athena set-up;
//! multiplied by √(4π) into the code's Gaussian field, so B = (−sin 2πy, sin 4πx) inside, and
//! divided back on output). Square lattice of `--n` particles per side, equal masses; t = 0.5.
//!
//! Reference: the 2D finite-volume GLM-HLLD solver [`super::mhd_grid2d`] at
//! [`reference_cells`]`(n)` cells per side (4n, between 64 and 256), run in the same call.
//! Reported (summary.json): L1 = mean |q_SPH − q_grid| of ρ and p along the standard cuts
//! y = 0.3125 and y = 0.4277 (at the reference's cell centres in x), and of ρ, p and |B| over the
//! whole map (the particles SPH-interpolated onto the reference's cell centres, [`interpolate`]);
//! the relative change of the total energy; the mean h|∇·B|/|B| of the particles at each output
//! (`divb.csv`) and the grid's Δx|∇·B|/|B| at the end.
//! Files: the output contract, `cuts.csv`, `divb.csv`, `cuts.png` and maps `density_sph.png`,
//! `density_grid.png`, `pressure_sph.png`, `pressure_grid.png`, `bmag_sph.png`, plus
//! `density_sph_t0.25.png` on the way.
//!
//! Problem defaults (why, see docs/validation/orszag-tang.md): the tensor force eq. (13) with the
//! Børve tensile correction (the tensor form conserves energy and momentum; the Børve term guards
//! against the tensile instability where β < 1 at the cost of a small energy error), **no**
//! artificial resistivity (its signal speed is the fast speed, so α_B = 1 diffuses the field of
//! this smooth-then-shocked flow away: the magnetic energy at t = 0.5 falls to a tenth of the
//! grid's), viscosity α = 1, β = 2 with the Balsara switch; the fast magnetosonic speed enters the
//! viscosity and the Courant condition as always with MHD. The paper's strong-field choice is
//! `--set mhd.force=lorentz`; `--set mhd.enabled=false` runs the same flow without any MHD (a
//! check that the comparison sees the magnetic terms).
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::mhd_grid2d::{Options, Solver, State};
use super::output::{write_energies, write_final_csv, Summary};
use super::shock_tube::{plot_panels, Panel};
use super::ProblemArgs;
use crate::config::Config;
use crate::integrate::{Boundary, Integrator};
use crate::kernel::Kernel;
use crate::particles::{Kind, Particles};
use crate::plot::{map_png, Colormap, MapImage, Scale};
use crate::sph::SphParams;
use crate::tree::Tree;
use anyhow::Context;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Problem defaults (TOML); `--set` overrides are applied on top.
pub const DEFAULTS: &str = "[run]\nname = \"orszag-tang\"\nunits = \"dimensionless\"\ncosmological = false\n\
dim = 2\nt_end = 0.5\n[sph]\ngamma = 1.6666666666666667\n[mhd]\nforce = \"tensor\"\n\
tensile_correction = \"borve\"\nresistivity = false\n[timestep]\nmax_dt = 0.0125\n";

/// Default particles per side.
pub const DEFAULT_N: usize = 64;

/// Adiabatic index.
pub const GAMMA: f64 = 5.0 / 3.0;

/// The standard cuts y = const (Athena's test page; Londrillo & Del Zanna 2000 use 0.4277).
pub const CUTS: [f64; 2] = [0.3125, 0.4277];

/// Outputs (energies, ∇·B) per run.
const N_OUT: usize = 20;

/// Initial state at (x, y), Heaviside–Lorentz field.
pub fn initial(x: f64, y: f64) -> State {
    let b0 = 1.0 / (4.0 * PI).sqrt();
    State {
        rho: 25.0 / (36.0 * PI),
        v: [-(2.0 * PI * y).sin(), (2.0 * PI * x).sin(), 0.0],
        b: [-b0 * (2.0 * PI * y).sin(), b0 * (4.0 * PI * x).sin(), 0.0],
        p: 5.0 / (12.0 * PI),
    }
}

/// Cells per side of the grid reference for `n` particles per side: 4n within [64, 256] (the
/// 256² solution differs from the 512² one by far less than the SPMHD errors at n ≤ 128, see
/// docs/validation/orszag-tang.md).
pub fn reference_cells(n: usize) -> usize {
    (4 * n).clamp(64, 256)
}

/// Run the grid reference of Orszag–Tang on `cells²` cells to `t_end`.
pub fn reference(cells: usize, t_end: f64) -> anyhow::Result<Solver> {
    let mut s = Solver::new(cells, GAMMA, initial, Options::default())?;
    s.advance_to(t_end).with_context(|| format!("Orszag–Tang grid reference at {cells}²"))?;
    Ok(s)
}

/// The particles on an `n × n` lattice (Gaussian field).
pub fn setup(n: usize) -> Particles {
    let dx = 1.0 / n as f64;
    let s4pi = (4.0 * PI).sqrt();
    let mut p = Particles::new(2);
    let mut id = 0u64;
    for j in 0..n {
        for i in 0..n {
            let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, 0.0];
            let s = initial(x[0], x[1]);
            p.push(Kind::Gas, id, s.rho * dx * dx, x, s.v);
            let k = id as usize;
            p.gas.u[k] = s.p / ((GAMMA - 1.0) * s.rho);
            // the nominal density until the first density loop, so that the energies at t = 0
            // include the field (the lattice sum differs from it by < 1e-3)
            p.gas.rho[k] = s.rho;
            p.gas.b[k] = [s.b[0] * s4pi, s.b[1] * s4pi, s.b[2] * s4pi];
            id += 1;
        }
    }
    p
}

/// SPH interpolation (normalised: Σ_j V_j A_j W_j / Σ_j V_j W_j, V = m/ρ, W with h_j) of
/// density, pressure and |B| (in the particles' field unit times `b_scale`) at 2D `points` of
/// the periodic unit square. Each point sums its neighbours in tree order (deterministic).
pub fn interpolate(
    p: &Particles,
    kernel: Kernel,
    pressure: &[f64],
    b_scale: f64,
    points: &[[f64; 2]],
) -> Vec<[f64; 3]> {
    let ng = p.n_gas();
    let g = &p.gas;
    let radius: Vec<f64> = (0..ng).map(|i| 2.0 * g.h[i]).collect();
    let tree = Tree::build(&p.pos[..ng], &radius, None, Boundary::periodic([1.0, 1.0, 1.0]));
    points
        .par_iter()
        .map(|xy| {
            let mut s = [0.0; 4];
            tree.for_each_symmetric([xy[0], xy[1], 0.0], 0.0, |hit| {
                let j = hit.j;
                let w = kernel.w(hit.r, g.h[j]) * p.mass[j] / g.rho[j];
                let b = g.b[j];
                s[0] += w * g.rho[j];
                s[1] += w * pressure[j];
                s[2] += w * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt() * b_scale;
                s[3] += w;
            });
            if s[3] > 0.0 {
                [s[0] / s[3], s[1] / s[3], s[2] / s[3]]
            } else {
                [f64::NAN; 3]
            }
        })
        .collect()
}

fn grid_points(m: usize) -> Vec<[f64; 2]> {
    let d = 1.0 / m as f64;
    (0..m * m).map(|c| [((c % m) as f64 + 0.5) * d, ((c / m) as f64 + 0.5) * d]).collect()
}

fn draw_map(path: &Path, data: &[f64], m: usize, title: &str, label: &str, lo: f64, hi: f64) -> anyhow::Result<()> {
    map_png(
        path,
        &MapImage {
            data,
            n: m,
            extent: ((0.0, 1.0), (0.0, 1.0)),
            title: title.into(),
            labels: ("x".into(), "y".into()),
            bar_label: label.into(),
            cmap: Colormap::Heat,
            scale: Scale::Linear(lo, hi),
            overlays: vec![],
        },
    )
    .map_err(|e| anyhow::anyhow!(e))
}

/// Run the problem and write the output contract.
pub fn run(args: &ProblemArgs) -> anyhow::Result<Summary> {
    let start = Instant::now();
    let (cfg, n, t_end) = configure(args)?;
    let par = SphParams::from_config(&cfg.sph, 2);
    std::fs::create_dir_all(&args.out).with_context(|| format!("creating {}", args.out.display()))?;
    let ev = evolve(args, &cfg, &par, n, t_end)?;
    let pressure = ev.integ.pressure();
    let parts = ev.integ.particles();
    write_final_csv(&args.out, parts, &pressure, 1.0 / s4pi())?;
    write_energies(&args.out, &ev.rows)?;
    crate::io::atomic_write(&args.out.join("divb.csv"), ev.divb_csv.as_bytes())?;
    let sph_wall = start.elapsed().as_secs_f64();

    // grid reference
    let t_ref = Instant::now();
    let cells = reference_cells(n);
    let grid = reference(cells, t_end)?;
    let ref_wall = t_ref.elapsed().as_secs_f64();
    log::info!("orszag-tang: grid reference {cells}² in {ref_wall:.1} s ({} steps)", grid.steps());

    let cmp =
        Comparison { out: &args.out, parts, kernel: par.kernel, pressure: &pressure, grid: &grid, cells, n, t_end };
    let map = cmp.whole_map();
    let mut norms = BTreeMap::new();
    norms.insert("L1_map".to_string(), map.l1);
    cmp.cuts(&mut norms)?;
    cmp.maps(&map.sph, &map.refq)?;
    let summary = Summary {
        problem: "orszag-tang".into(),
        n_particles: parts.n_gas(),
        norms,
        extra: summary_extra(&ev, &grid, &par, n, cells, ref_wall, sph_wall),
        ..Default::default()
    };
    Ok(summary.finish(ev.integ.time(), ev.integ.steps(), start, &args.out)?)
}

/// √(4π): a Heaviside–Lorentz field × √(4π) is the code's Gaussian field.
fn s4pi() -> f64 {
    (4.0 * PI).sqrt()
}

/// The configuration (problem defaults + `--set`), particles per side and end time, checked:
/// 2D, γ = 5/3, n ≥ 8, t_end > 0 (a run without MHD is warned about).
fn configure(args: &ProblemArgs) -> anyhow::Result<(Config, usize, f64)> {
    let cfg = Config::from_str_with(DEFAULTS, "<problem orszag-tang defaults>", &args.sets)?;
    let n = args.n.unwrap_or(DEFAULT_N);
    anyhow::ensure!(n >= 8, "--n (particles per side) must be at least 8");
    anyhow::ensure!(cfg.run.dim == 2, "orszag-tang is a 2D problem (run.dim = {})", cfg.run.dim);
    anyhow::ensure!((cfg.sph.gamma - GAMMA).abs() < 1e-12, "orszag-tang needs sph.gamma = 5/3 (got {})", cfg.sph.gamma);
    if !cfg.mhd.enabled {
        log::warn!("orszag-tang with mhd.enabled = false: the field is carried but exerts no force and is not induced");
    }
    let t_end = args.t_end.unwrap_or(cfg.run.t_end);
    anyhow::ensure!(t_end > 0.0 && t_end.is_finite(), "t_end must be positive (got {t_end})");
    Ok((cfg, n, t_end))
}

/// The SPMHD run: the integrator at t_end, its energies at each of the `N_OUT` outputs (and
/// t = 0), and the particles' h|∇·B|/|B| at each output (CSV text and (t, mean) series).
struct Evolved {
    integ: Integrator,
    rows: Vec<crate::integrate::EnergyRow>,
    divb_csv: String,
    divb_series: Vec<[f64; 2]>,
}

/// Integrate the `n × n` lattice to `t_end` in `N_OUT` outputs, recording energies and ∇·B at
/// each, and drawing the SPH density map at t = 0.25 on the way.
fn evolve(args: &ProblemArgs, cfg: &Config, par: &SphParams, n: usize, t_end: f64) -> anyhow::Result<Evolved> {
    let integ = Integrator::new(setup(n), cfg, None, Boundary::periodic([1.0, 1.0, 1.0]))?;
    log::info!(
        "orszag-tang: {n}² particles, {}; {}",
        par.describe(),
        integ.mhd_params().map(|m| m.describe()).unwrap_or_default()
    );
    let mut ev = Evolved {
        rows: vec![integ.energies()],
        divb_csv: String::from("t,mean_h_divb_over_b,median_h_divb_over_b,max_h_divb_over_b\n"),
        divb_series: Vec::new(),
        integ,
    };
    let map_m = 256;
    for k in 1..=N_OUT {
        let t = t_end * k as f64 / N_OUT as f64;
        ev.integ.advance_to(t)?;
        ev.rows.push(ev.integ.energies());
        ev.record_divb();
        if (t - 0.25).abs() < 1e-12 && k < N_OUT {
            let integ = &ev.integ;
            let d = interpolate(integ.particles(), par.kernel, &integ.pressure(), 1.0 / s4pi(), &grid_points(map_m));
            let rho: Vec<f64> = d.iter().map(|q| q[0]).collect();
            let title = format!("SPMHD density, {n}², t = 0.25");
            draw_map(&args.out.join("density_sph_t0.25.png"), &rho, map_m, &title, "ρ", 0.05, 0.5)?;
        }
    }
    Ok(ev)
}

impl Evolved {
    /// The particles' mean, median and max h|∇·B|/|B| now, into `divb.csv` and the series.
    fn record_divb(&mut self) {
        let integ = &self.integ;
        let st = crate::mhd::divb::particle_stats(integ.particles(), None);
        let _ = writeln!(
            self.divb_csv,
            "{},{},{},{}",
            integ.time(),
            st.mean_h_div_b_over_b,
            st.h_div_b_over_b[1],
            st.max_h_div_b_over_b
        );
        self.divb_series.push([integ.time(), st.mean_h_div_b_over_b]);
    }
}

/// The SPMHD end state against the grid reference: what the comparisons share.
struct Comparison<'a> {
    out: &'a Path,
    parts: &'a Particles,
    kernel: Kernel,
    pressure: &'a [f64],
    grid: &'a Solver,
    /// Reference cells per side; particles per side.
    cells: usize,
    n: usize,
    t_end: f64,
}

/// (ρ, p, |B|) at the reference's cell centres: SPH-interpolated and the reference's, and the
/// L1 norms of their differences.
struct WholeMap {
    sph: Vec<[f64; 3]>,
    refq: Vec<[f64; 3]>,
    l1: BTreeMap<String, f64>,
}

/// |B| of a grid state.
fn b_magnitude(w: &State) -> f64 {
    (w.b[0] * w.b[0] + w.b[1] * w.b[1] + w.b[2] * w.b[2]).sqrt()
}

impl Comparison<'_> {
    /// SPH-interpolated (ρ, p, |B|) at the reference's cell centres, the reference's own, and
    /// the L1 norms of their differences over the whole map.
    fn whole_map(&self) -> WholeMap {
        let cells = self.cells;
        let pts = grid_points(cells);
        let sph = interpolate(self.parts, self.kernel, self.pressure, 1.0 / s4pi(), &pts);
        let refq: Vec<[f64; 3]> = (0..cells * cells)
            .map(|c| {
                let w = self.grid.cell(c % cells, c / cells);
                [w.rho, w.p, b_magnitude(&w)]
            })
            .collect();
        let mut l1_map = BTreeMap::new();
        for (k, name) in ["rho", "p", "bmag"].iter().enumerate() {
            let e = sph.iter().zip(&refq).map(|(a, b)| (a[k] - b[k]).abs()).sum::<f64>() / (cells * cells) as f64;
            l1_map.insert(name.to_string(), e);
        }
        WholeMap { sph, refq, l1: l1_map }
    }

    /// The standard cuts y = const ([`CUTS`]): `cuts.csv`, `cuts.png` and the L1 norms of ρ and
    /// p along each (into `norms`).
    fn cuts(&self, norms: &mut BTreeMap<String, BTreeMap<String, f64>>) -> anyhow::Result<()> {
        let cells = self.cells;
        let mut csv = String::from("y,x,rho_sph,p_sph,bmag_sph,rho_grid,p_grid,bmag_grid\n");
        let mut panels = Vec::new();
        for &yc in &CUTS {
            let xs: Vec<f64> = (0..cells).map(|i| (i as f64 + 0.5) / cells as f64).collect();
            let line: Vec<[f64; 2]> = xs.iter().map(|&x| [x, yc]).collect();
            let s = interpolate(self.parts, self.kernel, self.pressure, 1.0 / s4pi(), &line);
            let r: Vec<State> = xs.iter().map(|&x| self.grid.sample(x, yc)).collect();
            for i in 0..cells {
                let (si, ri) = (s[i], &r[i]);
                let _ = writeln!(
                    csv,
                    "{yc},{},{},{},{},{},{},{}",
                    xs[i],
                    si[0],
                    si[1],
                    si[2],
                    ri.rho,
                    ri.p,
                    b_magnitude(ri)
                );
            }
            let mut l1 = BTreeMap::new();
            l1.insert("rho".to_string(), (0..cells).map(|i| (s[i][0] - r[i].rho).abs()).sum::<f64>() / cells as f64);
            l1.insert("p".to_string(), (0..cells).map(|i| (s[i][1] - r[i].p).abs()).sum::<f64>() / cells as f64);
            norms.insert(format!("L1_cut_{yc}"), l1);
            for (k, name) in ["density", "pressure"].iter().enumerate() {
                panels.push(Panel {
                    name: format!("{name} at y = {yc}"),
                    points: (0..cells).step_by((cells / 256).max(1)).map(|i| (xs[i], s[i][k])).collect(),
                    reference: (0..cells).map(|i| (xs[i], if k == 0 { r[i].rho } else { r[i].p })).collect(),
                });
            }
        }
        crate::io::atomic_write(&self.out.join("cuts.csv"), csv.as_bytes())?;
        let (n, t_end) = (self.n, self.t_end);
        let title = format!("Orszag-Tang t = {t_end}: SPMHD {n}² (points) vs grid {cells}² (line)");
        plot_panels(&self.out.join("cuts.png"), &title, &panels)
    }

    /// The maps at t_end: density and pressure of SPMHD and grid, SPMHD |B|.
    fn maps(&self, sph: &[[f64; 3]], refq: &[[f64; 3]]) -> anyhow::Result<()> {
        let (n, cells, t_end) = (self.n, self.cells, self.t_end);
        let col = |q: &[[f64; 3]], k: usize| q.iter().map(|v| v[k]).collect::<Vec<f64>>();
        let maps = [
            ("density_sph.png", col(sph, 0), format!("SPMHD density, {n}², t = {t_end}"), "ρ", 0.05, 0.5),
            ("density_grid.png", col(refq, 0), format!("grid density, {cells}², t = {t_end}"), "ρ", 0.05, 0.5),
            ("pressure_sph.png", col(sph, 1), format!("SPMHD pressure, {n}², t = {t_end}"), "p", 0.0, 0.7),
            ("pressure_grid.png", col(refq, 1), format!("grid pressure, {cells}², t = {t_end}"), "p", 0.0, 0.7),
            ("bmag_sph.png", col(sph, 2), format!("SPMHD |B|, {n}², t = {t_end}"), "|B|", 0.0, 0.7),
        ];
        for (file, data, title, label, lo, hi) in &maps {
            draw_map(&self.out.join(file), data, cells, title, label, *lo, *hi)?;
        }
        Ok(())
    }
}

/// The problem-specific part of summary.json: energy conservation, final energies of SPMHD and
/// grid, ∇·B of both, the reference's size and cost, and the schemes.
fn summary_extra(
    ev: &Evolved,
    grid: &Solver,
    par: &SphParams,
    n: usize,
    cells: usize,
    ref_wall: f64,
    sph_wall: f64,
) -> serde_json::Map<String, serde_json::Value> {
    let (rows, integ) = (&ev.rows, &ev.integ);
    let e0 = rows[0].total();
    let e1 = rows[rows.len() - 1].total();
    let ge = grid.energies();
    let mut extra = serde_json::Map::new();
    extra.insert("n_per_side".into(), n.into());
    extra.insert("energy_rel_change".into(), ((e1 - e0) / e0).into());
    extra.insert(
        "energies_final".into(),
        serde_json::json!({"kinetic": rows[N_OUT].kinetic, "thermal": rows[N_OUT].thermal, "magnetic": rows[N_OUT].magnetic}),
    );
    extra.insert(
        "grid_energies_final".into(),
        serde_json::json!({"kinetic": ge.kinetic, "thermal": ge.thermal, "magnetic": ge.magnetic}),
    );
    extra.insert("mean_h_divb_over_b".into(), serde_json::json!(ev.divb_series));
    extra.insert("grid_mean_dx_divb_over_b".into(), grid.mean_div_b_rel().into());
    extra.insert("reference_cells".into(), cells.into());
    extra.insert("reference_steps".into(), grid.steps().into());
    extra.insert("reference_wall_s".into(), ref_wall.into());
    extra.insert("sph_wall_s".into(), sph_wall.into());
    extra.insert("scheme".into(), par.describe().into());
    extra.insert("mhd_scheme".into(), integ.mhd_params().map(|m| m.describe()).unwrap_or_default().into());
    extra
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_state_is_the_standard_one() {
        // β = 2p/B² = 10/3 at B² = 2B₀²·½ averages; sound speed² γp/ρ = 1; ∇·B = 0 analytically
        let s = initial(0.25, 0.0);
        assert!((GAMMA * s.p / s.rho - 1.0).abs() < 1e-12);
        assert!((s.v[1] - 1.0).abs() < 1e-15 && s.v[0].abs() < 1e-15);
        let p = setup(16);
        let m: f64 = p.mass.iter().sum();
        assert!((m - 25.0 / (36.0 * PI)).abs() < 1e-14);
        // Gaussian field inside: B_x = −sin 2πy exactly
        let k = 5 * 16 + 3;
        assert!((p.gas.b[k][0] + (2.0 * PI * p.pos[k][1]).sin()).abs() < 1e-14);
    }
}
