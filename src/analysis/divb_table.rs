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

use crate::mhd::divb::{correlation_length, extrapolate_field, grid_divergence, particle_stats, percentiles, Grid};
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
}

/// Table 1 quantities of the gas field inside the sphere of radius `r200` about `centre`
/// (code units of `units`), from a grid of `n` points per side of the cube 2 r200. `None` when
/// the sphere holds no gas or no field.
pub fn virial_divb(p: &Particles, units: &UnitSystem, centre: [f64; 3], r200: f64, n: usize) -> Option<DivBRow> {
    let inside = |x: [f64; 3]| (0..3).map(|c| (x[c] - centre[c]).powi(2)).sum::<f64>() < r200 * r200;
    let idx: Vec<usize> = (0..p.n_gas()).filter(|&i| inside(p.pos[i])).collect();
    if idx.is_empty() || r200 <= 0.0 || n < 4 {
        return None;
    }
    let lo = [centre[0] - r200, centre[1] - r200, centre[2] - r200];
    let grid = Grid::cube(lo, 2.0 * r200, n, 3);
    let f = extrapolate_field(p, &grid);
    let point = |k: usize| grid.point(k % n, (k / n) % n, k / (n * n));
    let div: Vec<f64> =
        grid_divergence(&f, &grid).into_iter().filter(|(k, _)| inside(point(*k))).map(|(_, d)| d.abs()).collect();
    let b2: Vec<f64> = (0..f.len()).filter(|&k| inside(point(k))).map(|k| f[k].iter().map(|x| x * x).sum()).collect();
    if div.is_empty() || b2.is_empty() {
        return None;
    }
    let (gauss, cm) = (units.magnetic_gauss(), units.length_cm);
    let kpc = units.length_cm / crate::units::cgs::KPC;
    let pa = percentiles(&div, &[25.0, 50.0, 75.0]);
    let b_rms = (b2.iter().sum::<f64>() / b2.len() as f64).sqrt();
    let l = correlation_length(&f, &grid);
    let b_over_l = b_rms * gauss / (l * cm);
    let to_cgs = gauss / cm;
    Some(DivBRow {
        n_points: div.len(),
        grid_cell_kpc: grid.cell * kpc,
        abs_div_b_g_per_cm: [pa[0] * to_cgs, pa[1] * to_cgs, pa[2] * to_cgs],
        b_rms_gauss: b_rms * gauss,
        corr_length_kpc: l * kpc,
        b_over_l_g_per_cm: b_over_l,
        median_over_b_over_l: pa[1] * to_cgs / b_over_l,
        n_particles: idx.len(),
        top10_volume_fraction: particle_stats(p, Some(&idx)).top10_volume_fraction,
    })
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
    }
}
