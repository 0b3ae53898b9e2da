//! Paper Table 1 and §4.2: the divergence of the cluster's field, measured the paper's way.
//!
//! The paper extrapolates the particle field to grid points (eq. 4), differentiates it there
//! and quotes the 25/50/75 percentiles of |∇·B| in G cm⁻¹ (Table 1: medians 2.1×10⁻³⁵,
//! 1.4×10⁻³⁴, 1.7×10⁻³³ at z = 1.7, 0.9, 0), compares the median with B/l for the field's
//! correlation length l (50–70 kpc, B/l ~ 5×10⁻³⁰ G cm⁻¹: three orders of magnitude above), and
//! the share of the virial sphere's volume held by the particles with the largest 10% of |∇·B|
//! (~3%). The grid is not specified in the paper; here it is a cube of side 2 R200 with
//! `n` points per side, and only points inside R200 enter the percentiles. Its cell is recorded:
//! the grid estimate of ∇·B of a particle field depends on it.
//!
//! Each row also carries the estimators' floor ([`DivBFloor`]): the same statistics for exactly
//! divergence-free fields on the same particles. On the paper-size cluster the grid statistic of
//! such fields is as large as that of the simulated field (median/(B/l) 0.1–0.8), so the grid
//! numbers alone cannot tell a divergent field from a clean one; the particle estimate
//! h|∇·B|/|B| can, and both are reported.

use crate::mhd::divb::{correlation_length, extrapolate, grid_divergence, particle_stats, percentiles, Grid};
use crate::mhd::pair::Vec3;
use crate::particles::Particles;
use crate::units::UnitSystem;
use serde::Serialize;

/// One row of Table 1 for one snapshot (cgs and kpc).
#[derive(Debug, Clone, Serialize)]
pub struct DivBRow {
    /// Grid points inside R200 that entered the percentiles.
    pub n_points: usize,
    /// Grid cell [physical kpc].
    pub grid_cell_kpc: f64,
    /// 25th, 50th, 75th percentile of |∇·B| on the grid inside R200 [G cm⁻¹].
    pub abs_div_b_g_per_cm: [f64; 3],
    /// RMS |B| on the grid inside R200 [G].
    pub b_rms_gauss: f64,
    /// Correlation length of the gridded field [physical kpc] (`mhd::divb::correlation_length`).
    pub corr_length_kpc: f64,
    /// B_rms / l [G cm⁻¹].
    pub b_over_l_g_per_cm: f64,
    /// Median |∇·B| over B_rms / l (paper: ~10⁻³).
    pub median_over_b_over_l: f64,
    /// Gas particles inside R200.
    pub n_particles: usize,
    /// Share of the virial volume (Σ m/ρ inside R200) held by the particles with the largest
    /// 10% of |∇·B| (paper: ~3%).
    pub top10_volume_fraction: f64,
    /// Median SPH h|∇·B|/|B| of the gas inside R200 (the density loop's estimator with the
    /// default SPH parameters, re-evaluated here so that [`DivBFloor::sph_solenoidal`] is
    /// measured the same way).
    pub sph_h_div_b_over_b: f64,
    /// What the same estimators report for fields without any divergence on the same particles.
    pub floor: DivBFloor,
}

/// The estimators' floor: Table 1's statistics for two exactly divergence-free fields put on
/// the snapshot's own particles (positions, masses, densities, h), with the rms of the
/// snapshot's field. A measured ∇·B at or below these is no evidence of a divergent field; the
/// grid estimate of eq. (4) is not zero for them because Σ_b (m_b/ρ_b) W(r − r_b, h_b) is not a
/// partition of unity on disordered particles and the grid cell can exceed h in the core.
#[derive(Debug, Clone, Serialize)]
pub struct DivBFloor {
    /// Median grid |∇·B| of the uniform field B_rms x̂, over the snapshot field's B_rms/l.
    pub grid_uniform: f64,
    /// Median grid |∇·B| of B_rms √(2/3) (sin k y′, sin k z′, sin k x′) (x′ = x − centre,
    /// k = π/(2l): the snapshot field's rms and correlation length), over B_rms/l.
    pub grid_solenoidal: f64,
    /// Median SPH h|∇·B|/|B| inside R200 of that solenoidal field.
    pub sph_solenoidal: f64,
}

/// Grid statistics of one field: percentiles of |∇·B| at the points inside the sphere, the rms
/// field there and its correlation length.
struct GridField {
    n_points: usize,
    abs_div: [f64; 3],
    b_rms: f64,
    l: f64,
}

fn grid_field(p: &Particles, b: &[Vec3], grid: &Grid, inside: &dyn Fn(Vec3) -> bool) -> Option<GridField> {
    let n = grid.n[0];
    let f = extrapolate(p, b, grid);
    let point = |k: usize| grid.point(k % n, (k / n) % n, k / (n * n));
    let div: Vec<f64> =
        grid_divergence(&f, grid).into_iter().filter(|(k, _)| inside(point(*k))).map(|(_, d)| d.abs()).collect();
    let b2: Vec<f64> = (0..f.len()).filter(|&k| inside(point(k))).map(|k| f[k].iter().map(|x| x * x).sum()).collect();
    if div.is_empty() || b2.is_empty() {
        return None;
    }
    let pa = percentiles(&div, &[25.0, 50.0, 75.0]);
    let b_rms = (b2.iter().sum::<f64>() / b2.len() as f64).sqrt();
    Some(GridField { n_points: div.len(), abs_div: [pa[0], pa[1], pa[2]], b_rms, l: correlation_length(&f, grid) })
}

/// Median SPH h|∇·B|/|B| of field `b` at the gas particles `idx` (density loop with the default
/// SPH parameters and its ∇·B hook; `tree` over all gas, open boundary).
fn sph_relative_divergence(p: &Particles, tree: &crate::tree::Tree, b: &[Vec3], idx: &[usize]) -> f64 {
    use crate::sph::density::{density_with, DensityInput};
    let ng = p.n_gas();
    let par = crate::sph::SphParams::from_config(&crate::config::SphConfig::default(), p.dim);
    let inp = DensityInput { pos: &p.pos[..ng], vel: &p.vel[..ng], mass: &p.mass[..ng], h: &p.gas.h[..ng] };
    let h0 = crate::sph::density::initial_h(&p.pos[..ng], &par);
    let res = density_with(&par, tree, &inp, &crate::mhd::hooks::DivB { b }, idx, h0);
    let rel: Vec<f64> = idx
        .iter()
        .zip(&res)
        .filter_map(|(&i, r)| {
            let bn = b[i].iter().map(|x| x * x).sum::<f64>().sqrt();
            (bn > 0.0).then(|| r.h * r.extra.abs() / bn)
        })
        .collect();
    percentiles(&rel, &[50.0])[0]
}

/// Table 1 quantities of the gas field inside the sphere of radius `r200` about `centre`
/// (code units of `units`), from a grid of `n` points per side of the cube 2 r200, with the
/// estimators' floor on the same particles ([`DivBFloor`]). `None` when the sphere holds no gas
/// or no field.
pub fn virial_divb(p: &Particles, units: &UnitSystem, centre: [f64; 3], r200: f64, n: usize) -> Option<DivBRow> {
    let inside = |x: Vec3| (0..3).map(|c| (x[c] - centre[c]).powi(2)).sum::<f64>() < r200 * r200;
    let idx: Vec<usize> = (0..p.n_gas()).filter(|&i| inside(p.pos[i])).collect();
    if idx.is_empty() || r200 <= 0.0 || n < 4 {
        return None;
    }
    let lo = [centre[0] - r200, centre[1] - r200, centre[2] - r200];
    let grid = Grid::cube(lo, 2.0 * r200, n, 3);
    let field = grid_field(p, &p.gas.b[..p.n_gas()], &grid, &inside)?;
    if field.b_rms.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let (gauss, cm) = (units.magnetic_gauss(), units.length_cm);
    let kpc = units.length_cm / crate::units::cgs::KPC;
    let b_over_l = field.b_rms / field.l;
    let to_cgs = gauss / cm;
    let ratio = |g: Option<GridField>| g.map_or(f64::NAN, |g| g.abs_div[1] / b_over_l);
    let uniform = vec![[field.b_rms, 0.0, 0.0]; p.n_gas()];
    let solenoidal = solenoidal_field(p, centre, field.b_rms, field.l);
    // one neighbour tree for both SPH estimates (the field's and the reference's)
    let ng = p.n_gas();
    let tree = crate::tree::Tree::build(&p.pos[..ng], &vec![0.0; ng], None, crate::tree::Boundary::open());
    Some(DivBRow {
        n_points: field.n_points,
        grid_cell_kpc: grid.cell * kpc,
        abs_div_b_g_per_cm: field.abs_div.map(|d| d * to_cgs),
        b_rms_gauss: field.b_rms * gauss,
        corr_length_kpc: field.l * kpc,
        b_over_l_g_per_cm: b_over_l * to_cgs,
        median_over_b_over_l: field.abs_div[1] / b_over_l,
        n_particles: idx.len(),
        top10_volume_fraction: particle_stats(p, Some(&idx)).top10_volume_fraction,
        sph_h_div_b_over_b: sph_relative_divergence(p, &tree, &p.gas.b[..ng], &idx),
        floor: DivBFloor {
            grid_uniform: ratio(grid_field(p, &uniform, &grid, &inside)),
            grid_solenoidal: ratio(grid_field(p, &solenoidal, &grid, &inside)),
            sph_solenoidal: sph_relative_divergence(p, &tree, &solenoidal, &idx),
        },
    })
}

/// The divergence-free field b_rms √(2/3) (sin k y′, sin k z′, sin k x′), x′ = x − centre,
/// k = π/(2l), at the gas particles: rms b_rms and correlation length l.
fn solenoidal_field(p: &Particles, centre: Vec3, b_rms: f64, l: f64) -> Vec<Vec3> {
    let (k, amp) = (std::f64::consts::PI / (2.0 * l), b_rms * (2.0f64 / 3.0).sqrt());
    p.pos[..p.n_gas()]
        .iter()
        .map(|x| {
            let d = [x[0] - centre[0], x[1] - centre[1], x[2] - centre[2]];
            [amp * (k * d[1]).sin(), amp * (k * d[2]).sin(), amp * (k * d[0]).sin()]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mhd::divb::tests::lattice;

    /// Gas on a 24³ lattice filling the unit cube, field B = (x, y, −2z) (divergence-free) or
    /// (x, y, z) (∇·B = 3): the grid estimate must tell them apart by orders of magnitude and
    /// get the divergent one right in the interior.
    #[test]
    fn divergence_free_and_divergent_fields_are_told_apart() {
        let units = UnitSystem::cluster();
        let (c, r) = ([0.5; 3], 0.3);
        let free = virial_divb(&lattice(24, |x| [x[0], x[1], -2.0 * x[2]]), &units, c, r, 24).unwrap();
        let div = virial_divb(&lattice(24, |x| [x[0], x[1], x[2]]), &units, c, r, 24).unwrap();
        let exact = 3.0 * units.magnetic_gauss() / units.length_cm;
        assert!((div.abs_div_b_g_per_cm[1] / exact - 1.0).abs() < 0.05, "{:?} vs {exact:e}", div.abs_div_b_g_per_cm);
        assert!(free.abs_div_b_g_per_cm[1] < 1e-2 * exact, "{:?}", free.abs_div_b_g_per_cm);
        assert!(free.n_points > 100 && free.n_particles > 100);
        // the SPH estimate is exact for linear fields on a lattice: 3h/|B| against zero
        assert!(
            div.sph_h_div_b_over_b > 0.1 && free.sph_h_div_b_over_b < 1e-6 * div.sph_h_div_b_over_b,
            "{div:?} {free:?}"
        );
        // the floor of divergence-free fields lies far below the divergent field's statistic
        for f in [&div.floor, &free.floor] {
            assert!(f.grid_uniform < 1e-2 * div.median_over_b_over_l, "{f:?} vs {}", div.median_over_b_over_l);
            assert!(f.grid_solenoidal < 0.1 * div.median_over_b_over_l, "{f:?} vs {}", div.median_over_b_over_l);
            assert!(f.sph_solenoidal < 0.1 * div.sph_h_div_b_over_b, "{f:?}");
        }
    }
}
