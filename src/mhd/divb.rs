//! ∇·B diagnostics (M-12, paper section 4.2 and Table 1).
//!
//! - [`particle_stats`]: percentiles of the SPH |∇·B| at particles (`gas.div_b`, filled by the
//!   density loop), h|∇·B|/|B|, and the volume fraction held by the particles with the largest
//!   10% of |∇·B| (the paper's "~3% of the cluster volume").
//! - [`extrapolate_field`]: the field extrapolated to grid points by eq. (4),
//!   ⟨B(r)⟩ = Σ_b m_b B_b/ρ_b W(r − r_b, h_b); [`grid_divergence`]: ∇·B on the grid by second-order
//!   central differences; [`grid_stats`]: percentiles of |∇·B| there, the field's correlation
//!   length l and B_rms/l, the comparison the paper makes (B/l ≈ 10³ × median |∇·B|).
//!
//! Interpretation of "the fraction of the volume occupied by the largest 10% of ∇·B" (the paper
//! does not define it further): the particles in the top decile of |∇·B| and the volume Σ m/ρ
//! they occupy relative to the volume of all selected particles. On a grid of equal cells the
//! same definition would be 10% by construction, so it must be a particle (mass) decile.

use super::pair::{dot, Vec3};
use crate::config::KernelKind;
use crate::kernel::Kernel;
use crate::particles::Particles;
use rustfft::{num_complex::Complex, FftPlanner};
use serde::Serialize;

/// A regular grid of points `origin + cell·(i, j, k)`, `n[d]` points per axis (1 for unused axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Position of point (0, 0, 0).
    pub origin: Vec3,
    /// Spacing.
    pub cell: f64,
    /// Points per axis.
    pub n: [usize; 3],
}

impl Grid {
    /// A periodic-style cube of `n` points per used axis covering [lo, lo + side) with spacing
    /// side/n, in `dim` dimensions (unused axes get one point at `lo`).
    pub fn cube(lo: Vec3, side: f64, n: usize, dim: usize) -> Self {
        let cell = side / n as f64;
        let mut nn = [1; 3];
        for x in nn.iter_mut().take(dim) {
            *x = n;
        }
        Grid { origin: lo, cell, n: nn }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.n[0] * self.n[1] * self.n[2]
    }

    /// True for a grid without points.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Flat index of point (i, j, k) (x fastest).
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        i + self.n[0] * (j + self.n[1] * k)
    }

    /// Position of point (i, j, k).
    pub fn point(&self, i: usize, j: usize, k: usize) -> Vec3 {
        [
            self.origin[0] + self.cell * i as f64,
            self.origin[1] + self.cell * j as f64,
            self.origin[2] + self.cell * k as f64,
        ]
    }
}

/// The gas field extrapolated to the grid points by eq. (4), each particle with its own h
/// (scatter form). Periodic images are not added: put the grid inside the particle volume.
pub fn extrapolate_field(p: &Particles, grid: &Grid) -> Vec<Vec3> {
    extrapolate(p, &p.gas.b, grid)
}

/// [`extrapolate_field`] for a field `b` given per gas particle of `p` (e.g. a reference field
/// on the same particles, to measure the estimator's own floor).
pub fn extrapolate(p: &Particles, b_field: &[Vec3], grid: &Grid) -> Vec<Vec3> {
    let mut out = vec![[0.0; 3]; grid.len()];
    let dim = p.dim.clamp(1, 3);
    let kern = Kernel::new(KernelKind::CubicSpline, dim);
    let g = &p.gas;
    for b in 0..p.n_gas() {
        let h = g.h[b];
        if !(h > 0.0 && g.rho[b] > 0.0) {
            continue;
        }
        let vb = p.mass[b] / g.rho[b];
        let x = p.pos[b];
        let mut lo = [0usize; 3];
        let mut hi = [0usize; 3];
        for d in 0..3 {
            if grid.n[d] == 1 {
                lo[d] = 0;
                hi[d] = 0;
                continue;
            }
            let a = ((x[d] - 2.0 * h - grid.origin[d]) / grid.cell).ceil().max(0.0);
            let e = ((x[d] + 2.0 * h - grid.origin[d]) / grid.cell).floor().min((grid.n[d] - 1) as f64);
            if e < a {
                lo[d] = 1;
                hi[d] = 0;
            } else {
                lo[d] = a as usize;
                hi[d] = e as usize;
            }
        }
        if (0..3).any(|d| lo[d] > hi[d]) {
            continue;
        }
        for k in lo[2]..=hi[2] {
            for j in lo[1]..=hi[1] {
                for i in lo[0]..=hi[0] {
                    let r = grid.point(i, j, k);
                    let mut d2 = 0.0;
                    for d in 0..dim {
                        d2 += (r[d] - x[d]).powi(2);
                    }
                    let wk = kern.w(d2.sqrt(), h);
                    if wk > 0.0 {
                        let o = &mut out[grid.index(i, j, k)];
                        for (oc, bc) in o.iter_mut().zip(b_field[b]) {
                            *oc += vb * bc * wk;
                        }
                    }
                }
            }
        }
    }
    out
}

/// ∇·B at the interior grid points by second-order central differences over the used axes
/// (points on the faces are skipped). Returns (flat index, ∇·B) pairs.
pub fn grid_divergence(f: &[Vec3], grid: &Grid) -> Vec<(usize, f64)> {
    let used: Vec<usize> = (0..3).filter(|&d| grid.n[d] > 2).collect();
    let lo = |d: usize| if grid.n[d] > 2 { 1 } else { 0 };
    let hi = |d: usize| if grid.n[d] > 2 { grid.n[d] - 1 } else { grid.n[d] };
    let mut out = Vec::new();
    for k in lo(2)..hi(2) {
        for j in lo(1)..hi(1) {
            for i in lo(0)..hi(0) {
                let mut div = 0.0;
                for &d in &used {
                    let (mut ip, mut im) = ([i, j, k], [i, j, k]);
                    ip[d] += 1;
                    im[d] -= 1;
                    div += (f[grid.index(ip[0], ip[1], ip[2])][d] - f[grid.index(im[0], im[1], im[2])][d])
                        / (2.0 * grid.cell);
                }
                out.push((grid.index(i, j, k), div));
            }
        }
    }
    out
}

/// Percentiles `qs` (in %, 0–100) of `values` by linear interpolation between order statistics.
/// Non-finite values are ignored; an empty input gives NaN.
pub fn percentiles(values: &[f64], qs: &[f64]) -> Vec<f64> {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    qs.iter()
        .map(|q| {
            if v.is_empty() {
                return f64::NAN;
            }
            let s = (q / 100.0).clamp(0.0, 1.0) * (v.len() - 1) as f64;
            let i = s.floor() as usize;
            let j = (i + 1).min(v.len() - 1);
            v[i] + (s - i as f64) * (v[j] - v[i])
        })
        .collect()
}

/// Integral-scale correlation length of a field on a periodic 3D grid,
/// l = (π/2) Σ_k |B_k|²/|k| / Σ_k |B_k|² (k ≠ 0; Monin & Yaglom's L for isotropic fields, which
/// equals ∫₀^∞ of the normalised longitudinal autocorrelation). A single Fourier mode of wave
/// number k₀ gives π/(2k₀). The mean field (k = 0) is excluded.
pub fn correlation_length(f: &[Vec3], grid: &Grid) -> f64 {
    let n = grid.n;
    let len = grid.len();
    let mut planner = FftPlanner::<f64>::new();
    let mut num = 0.0;
    let mut den = 0.0;
    for c in 0..3 {
        let mut data: Vec<Complex<f64>> = f.iter().map(|b| Complex::new(b[c], 0.0)).collect();
        for axis in 0..3 {
            if n[axis] == 1 {
                continue;
            }
            let fft = planner.plan_fft_forward(n[axis]);
            let stride = [1, n[0], n[0] * n[1]][axis];
            let mut line = vec![Complex::new(0.0, 0.0); n[axis]];
            for start in 0..len {
                // the first point of each line along `axis`
                let coord = (start / stride) % n[axis];
                if coord != 0 {
                    continue;
                }
                for (m, v) in line.iter_mut().enumerate() {
                    *v = data[start + m * stride];
                }
                fft.process(&mut line);
                for (m, v) in line.iter().enumerate() {
                    data[start + m * stride] = *v;
                }
            }
        }
        for k in 0..n[2] {
            for j in 0..n[1] {
                for i in 0..n[0] {
                    let wave = |m: usize, nn: usize| {
                        let m = m as f64;
                        let half = nn as f64 / 2.0;
                        2.0 * std::f64::consts::PI * if m > half { m - nn as f64 } else { m } / (nn as f64 * grid.cell)
                    };
                    let kv = [wave(i, n[0]), wave(j, n[1]), wave(k, n[2])];
                    let kk = dot(kv, kv).sqrt();
                    if kk == 0.0 {
                        continue;
                    }
                    let pw = data[grid.index(i, j, k)].norm_sqr();
                    num += pw / kk;
                    den += pw;
                }
            }
        }
    }
    if den == 0.0 {
        return f64::INFINITY;
    }
    0.5 * std::f64::consts::PI * num / den
}

/// ∇·B statistics of a set of gas particles (paper Table 1 at particles).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParticleDivB {
    /// Number of particles used.
    pub n: usize,
    /// 25th, 50th, 75th percentile of |∇·B| (code units).
    pub abs_div_b: [f64; 3],
    /// 25th, 50th, 75th percentile of h|∇·B|/|B| (particles with B ≠ 0).
    pub h_div_b_over_b: [f64; 3],
    /// Mean of h|∇·B|/|B|.
    pub mean_h_div_b_over_b: f64,
    /// Maximum of h|∇·B|/|B|.
    pub max_h_div_b_over_b: f64,
    /// Mass-weighted mean |B|.
    pub mean_b: f64,
    /// Volume fraction (Σ m/ρ) of the particles holding the largest 10% of |∇·B|.
    pub top10_volume_fraction: f64,
}

/// ∇·B statistics of the gas particles `idx` (all gas when `None`), from `gas.div_b`.
pub fn particle_stats(p: &Particles, idx: Option<&[usize]>) -> ParticleDivB {
    let all: Vec<usize>;
    let idx = match idx {
        Some(i) => i,
        None => {
            all = (0..p.n_gas()).collect();
            &all
        }
    };
    let g = &p.gas;
    let abs: Vec<f64> = idx.iter().map(|&i| g.div_b[i].abs()).collect();
    let rel: Vec<f64> = idx
        .iter()
        .filter_map(|&i| {
            let b = dot(g.b[i], g.b[i]).sqrt();
            (b > 0.0).then(|| g.h[i] * g.div_b[i].abs() / b)
        })
        .collect();
    let pa = percentiles(&abs, &[25.0, 50.0, 75.0]);
    let pr = percentiles(&rel, &[25.0, 50.0, 75.0]);
    let msum: f64 = idx.iter().map(|&i| p.mass[i]).sum();
    let mean_b = idx.iter().map(|&i| p.mass[i] * dot(g.b[i], g.b[i]).sqrt()).sum::<f64>() / msum;
    // top decile by |∇·B| and its volume share
    let mut order: Vec<usize> = idx.to_vec();
    order.sort_by(|&a, &b| g.div_b[b].abs().total_cmp(&g.div_b[a].abs()).then(a.cmp(&b)));
    let n_top = (order.len() as f64 * 0.1).ceil() as usize;
    let vol = |i: &usize| p.mass[*i] / g.rho[*i];
    let v_all: f64 = order.iter().map(vol).sum();
    let v_top: f64 = order.iter().take(n_top).map(vol).sum();
    ParticleDivB {
        n: idx.len(),
        abs_div_b: [pa[0], pa[1], pa[2]],
        h_div_b_over_b: [pr[0], pr[1], pr[2]],
        mean_h_div_b_over_b: if rel.is_empty() { f64::NAN } else { rel.iter().sum::<f64>() / rel.len() as f64 },
        max_h_div_b_over_b: rel.iter().copied().fold(f64::NAN, f64::max),
        mean_b,
        top10_volume_fraction: if v_all > 0.0 { v_top / v_all } else { f64::NAN },
    }
}

/// ∇·B statistics of the field extrapolated to a grid (paper Table 1 and the B/l comparison).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GridDivB {
    /// Interior points used.
    pub n_points: usize,
    /// 25th, 50th, 75th percentile of |∇·B| on the grid.
    pub abs_div_b: [f64; 3],
    /// RMS |B| on the grid.
    pub b_rms: f64,
    /// Correlation length l ([`correlation_length`], grid treated as periodic).
    pub corr_length: f64,
    /// B_rms / l, to compare with the median |∇·B|.
    pub b_over_l: f64,
}

/// Extrapolate the field to `grid` (eq. 4), take ∇·B there and summarise.
pub fn grid_stats(p: &Particles, grid: &Grid) -> GridDivB {
    let f = extrapolate_field(p, grid);
    let div = grid_divergence(&f, grid);
    let abs: Vec<f64> = div.iter().map(|(_, d)| d.abs()).collect();
    let pa = percentiles(&abs, &[25.0, 50.0, 75.0]);
    let b_rms = (f.iter().map(|b| dot(*b, *b)).sum::<f64>() / f.len().max(1) as f64).sqrt();
    let l = correlation_length(&f, grid);
    GridDivB { n_points: div.len(), abs_div_b: [pa[0], pa[1], pa[2]], b_rms, corr_length: l, b_over_l: b_rms / l }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::particles::Kind;
    use approx::assert_relative_eq;
    use std::f64::consts::PI;

    #[test]
    fn percentiles_interpolate() {
        let v = [4.0, 1.0, 3.0, 2.0, 5.0, f64::NAN];
        assert_eq!(percentiles(&v, &[0.0, 25.0, 50.0, 100.0]), vec![1.0, 2.0, 3.0, 5.0]);
        assert_relative_eq!(percentiles(&v, &[37.5])[0], 2.5);
        assert!(percentiles(&[], &[50.0])[0].is_nan());
    }

    #[test]
    fn correlation_length_of_a_single_mode() {
        let n = 16;
        let grid = Grid::cube([0.0; 3], 1.0, n, 3);
        let k0 = 2.0 * PI * 3.0;
        let mut f = vec![[0.0; 3]; grid.len()];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let x = grid.point(i, j, k);
                    f[grid.index(i, j, k)] = [0.3, (k0 * x[0]).sin(), 0.0];
                }
            }
        }
        assert_relative_eq!(correlation_length(&f, &grid), PI / (2.0 * k0), max_relative = 1e-12);
    }

    /// Particles on a cubic lattice filling [0,1)³ with spacing 1/n, B from `b_of`.
    pub(crate) fn lattice(n: usize, b_of: impl Fn(Vec3) -> Vec3) -> Particles {
        let mut p = Particles::new(3);
        let dx = 1.0 / n as f64;
        let mut id = 0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let x = [(i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx, (k as f64 + 0.5) * dx];
                    p.push(Kind::Gas, id, dx * dx * dx, x, [0.0; 3]);
                    let g = id as usize;
                    p.gas.rho[g] = 1.0;
                    p.gas.h[g] = 1.2 * dx;
                    p.gas.b[g] = b_of(x);
                    id += 1;
                }
            }
        }
        p
    }

    #[test]
    fn grid_divergence_separates_solenoidal_from_monopole_fields() {
        // Solenoidal B = (sin 2πy, sin 2πz, sin 2πx) vs the gradient field B = ∇(−cos 2πx)/2π
        // = (sin 2πx, 0, 0) with |∇·B| ~ 2π|B|: eq. (4) + differences must tell them apart.
        let k = 2.0 * PI;
        let sol = lattice(24, |x| [(k * x[1]).sin(), (k * x[2]).sin(), (k * x[0]).sin()]);
        let mono = lattice(24, |x| [(k * x[0]).sin(), 0.0, 0.0]);
        // grid well inside the particle cube (edges lack neighbours)
        let grid = Grid { origin: [0.25, 0.25, 0.25], cell: 0.5 / 16.0, n: [17, 17, 17] };
        let s = grid_stats(&sol, &grid);
        let m = grid_stats(&mono, &grid);
        // measured: median ≈ 2.1e-3 B k (the SPH smoothing error of eq. 4 at h = 1.2Δx), monopole ≈ 0.6 B k
        assert!(s.abs_div_b[1] < 4e-3 * s.b_rms * k, "solenoidal median |div B| = {:?}", s);
        assert!(m.abs_div_b[1] > 0.3 * m.b_rms * k, "monopole median |div B| = {:?}", m);
        // extrapolated field reproduces the input inside the volume to the SPH smoothing error
        let f = extrapolate_field(&sol, &grid);
        let x = grid.point(8, 8, 8);
        let b = f[grid.index(8, 8, 8)];
        let exact = [(k * x[1]).sin(), (k * x[2]).sin(), (k * x[0]).sin()];
        for c in 0..3 {
            assert!((b[c] - exact[c]).abs() < 0.05, "{c}: {} vs {}", b[c], exact[c]);
        }
        // grid ∇·B of an analytic linear field is exact
        let g = Grid::cube([0.0; 3], 1.0, 8, 3);
        let lin: Vec<Vec3> = (0..g.len())
            .map(|i| {
                let x = g.point(i % 8, (i / 8) % 8, i / 64);
                [2.0 * x[0] + x[1], -x[1] + 3.0 * x[2], 0.5 * x[2]]
            })
            .collect();
        for (_, d) in grid_divergence(&lin, &g) {
            assert_relative_eq!(d, 1.5, max_relative = 1e-12);
        }
    }

    #[test]
    fn particle_stats_and_top_decile_volume() {
        let mut p = lattice(10, |_| [1.0, 0.0, 0.0]);
        for i in 0..p.n_gas() {
            p.gas.div_b[i] = i as f64;
        }
        // the 100 particles with the largest |∇·B| are made 4× denser (4× smaller volume)
        for i in 900..1000 {
            p.gas.rho[i] = 4.0;
        }
        let s = particle_stats(&p, None);
        assert_eq!(s.n, 1000);
        assert_relative_eq!(s.abs_div_b[1], 499.5);
        assert_relative_eq!(s.top10_volume_fraction, 25.0 / (900.0 + 25.0), max_relative = 1e-12);
        assert_relative_eq!(s.h_div_b_over_b[1], 0.12 * 499.5, max_relative = 1e-12);
        assert_relative_eq!(s.mean_b, 1.0);
    }
}
