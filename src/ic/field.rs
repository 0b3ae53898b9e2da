//! Gaussian random fields on a periodic FFT grid: scalar density fields, divergence-free vector
//! fields, Lagrangian displacements (Zel'dovich and 2LPT), power-spectrum measurement and
//! periodic trilinear (cloud-in-cell) sampling.
//!
//! Fourier convention (see [`fft`](super::fft)): f(x) = Σ_k f_k e^{ik·x} over the grid modes,
//! with ⟨|f_k|²⟩ = P(|k|)/V for a spectrum P defined by ⟨f_k f*_k'⟩ = (2π)³P δ_D; then
//! ⟨f²⟩ = Σ_k P/V and σ² = (1/2π²)∫k²P dk in the continuum limit.
//!
//! Random numbers: the unit complex Gaussian of the mode with integer wave vector m = (mx, my, mz)
//! is a hash of (seed, m, component) — a counter-based stream. It is therefore independent of the
//! number of threads *and of the grid size*: two grids of the same box and seed share every mode
//! they both resolve, which is what the resimulation path needs (same large-scale modes, added
//! small-scale power). Hermitian symmetry f_{−m} = f_m* is built in: only one member of each
//! ±m pair draws numbers, the other is its conjugate. Nyquist modes (any |m_i| = n/2) are zero.

use super::fft::{self, freq, nh, C64};
use rayon::prelude::*;
use std::f64::consts::PI;

/// A periodic cube of `n³` cells of side `box_size` (any length unit; k is in its inverse).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Cells per side.
    pub n: usize,
    /// Side length.
    pub box_size: f64,
}

impl Grid {
    /// A grid; `n` must be at least 4 and `box_size` positive.
    pub fn new(n: usize, box_size: f64) -> Self {
        assert!(n >= 4 && box_size > 0.0, "grid needs n >= 4 and a positive box");
        Self { n, box_size }
    }
    /// Cell size.
    pub fn cell(&self) -> f64 {
        self.box_size / self.n as f64
    }
    /// Fundamental wavenumber 2π/L.
    pub fn k_fund(&self) -> f64 {
        2.0 * PI / self.box_size
    }
    /// Nyquist wavenumber π n / L.
    pub fn k_nyquist(&self) -> f64 {
        PI * self.n as f64 / self.box_size
    }
    /// Volume.
    pub fn volume(&self) -> f64 {
        self.box_size.powi(3)
    }
    /// Number of real cells.
    pub fn len(&self) -> usize {
        self.n * self.n * self.n
    }
    /// Always false (a grid has at least 4³ cells).
    pub fn is_empty(&self) -> bool {
        false
    }
    /// Integer wave vector of half-spectrum index (ix, iy, iz).
    pub fn mode(&self, ix: usize, iy: usize, iz: usize) -> [i64; 3] {
        [freq(ix, self.n), freq(iy, self.n), iz as i64]
    }
    /// True for a mode with a Nyquist component (set to zero by the generators).
    pub fn is_nyquist(&self, m: [i64; 3]) -> bool {
        self.n.is_multiple_of(2) && m.iter().any(|&c| c.unsigned_abs() as usize == self.n / 2)
    }
    /// Wave vector (2π/L)·m.
    pub fn k_vec(&self, m: [i64; 3]) -> [f64; 3] {
        let kf = self.k_fund();
        [kf * m[0] as f64, kf * m[1] as f64, kf * m[2] as f64]
    }
    /// Multiplicity of half-spectrum column iz in the full k sum (1 for kz = 0 and Nyquist, else 2).
    pub fn weight(&self, iz: usize) -> f64 {
        if iz == 0 || (self.n.is_multiple_of(2) && iz == self.n / 2) {
            1.0
        } else {
            2.0
        }
    }
    /// Every half-spectrum mode in storage order as (flat index, integer wave vector, weight in
    /// the full k sum), the k = 0 mode included.
    pub fn half_modes(&self) -> impl Iterator<Item = (usize, [i64; 3], f64)> + '_ {
        let (n, nhz) = (self.n, nh(self.n));
        (0..n * n * nhz).map(move |j| {
            let (ix, iy, iz) = (j / (n * nhz), (j / nhz) % n, j % nhz);
            (j, self.mode(ix, iy, iz), self.weight(iz))
        })
    }
}

fn splitmix(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform in (0, 1) from a 64-bit hash.
fn unit(h: u64) -> f64 {
    ((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64
}

/// True for the member of a ±m pair that draws the random numbers.
fn canonical(m: [i64; 3]) -> bool {
    m[2] > 0 || (m[2] == 0 && (m[1] > 0 || (m[1] == 0 && m[0] > 0)))
}

/// Unit complex Gaussian ⟨|c|²⟩ = 1 of mode `m`, component `comp`, with c(−m) = c(m)* and c(0) = 0.
pub fn mode_gaussian(seed: u64, m: [i64; 3], comp: u64) -> C64 {
    if m == [0, 0, 0] {
        return C64::new(0.0, 0.0);
    }
    let (mm, conj) = if canonical(m) { (m, false) } else { ([-m[0], -m[1], -m[2]], true) };
    let mut h = splitmix(seed ^ 0x5EED_F1E1_D000_0000);
    for v in [mm[0] as u64, mm[1] as u64, mm[2] as u64, comp] {
        h = splitmix(h ^ v);
    }
    let (u1, u2) = (unit(splitmix(h)), unit(splitmix(h ^ 0xA5A5_A5A5_A5A5_A5A5)));
    let r = (-2.0 * u1.ln()).sqrt();
    let c = C64::new(r * (2.0 * PI * u2).cos(), r * (2.0 * PI * u2).sin()) / 2f64.sqrt();
    if conj {
        c.conj()
    } else {
        c
    }
}

/// Run `f(index, mode)` over every half-spectrum coefficient, in parallel over x planes.
fn fill_spectrum(grid: &Grid, out: &mut [C64], f: impl Fn([i64; 3]) -> C64 + Sync) {
    let (n, nhz) = (grid.n, nh(grid.n));
    out.par_chunks_mut(n * nhz).enumerate().for_each(|(ix, slab)| {
        for iy in 0..n {
            for iz in 0..nhz {
                slab[iy * nhz + iz] = f(grid.mode(ix, iy, iz));
            }
        }
    });
}

/// True when mode `m` is generated: not k = 0, not Nyquist, and k_min ≤ |k| ≤ k_max.
fn allowed(grid: &Grid, m: [i64; 3], k_min: f64, k_max: f64) -> Option<f64> {
    if m == [0, 0, 0] || grid.is_nyquist(m) {
        return None;
    }
    let k = norm(grid.k_vec(m));
    (k >= k_min && k <= k_max).then_some(k)
}

/// Euclidean length.
pub fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Half spectrum f_k = sqrt(P(|k|)/V)·c_k of a Gaussian scalar field with spectrum `p`, modes
/// with |k| outside [k_min, k_max] set to zero.
pub fn gaussian_scalar_spectrum(
    grid: &Grid,
    seed: u64,
    p: impl Fn(f64) -> f64 + Sync,
    k_min: f64,
    k_max: f64,
) -> Vec<C64> {
    let mut out = vec![C64::new(0.0, 0.0); grid.n * grid.n * nh(grid.n)];
    fill_spectrum(grid, &mut out, |m| scalar_mode(grid, seed, &p, k_min, k_max, m));
    out
}

/// The coefficient of mode `m` in [`gaussian_scalar_spectrum`]: sqrt(P(|k|)/V)·c_m inside the
/// band, else zero. A pure function of the mode, so any share of the spectrum can be filled alone.
pub fn scalar_mode(grid: &Grid, seed: u64, p: &impl Fn(f64) -> f64, k_min: f64, k_max: f64, m: [i64; 3]) -> C64 {
    match allowed(grid, m, k_min, k_max) {
        Some(k) => mode_gaussian(seed, m, 0) * (p(k) / grid.volume()).sqrt(),
        None => C64::new(0.0, 0.0),
    }
}

/// Half spectra of a Gaussian, divergence-free vector field: B_k = sqrt(P/2V)(1 − k̂k̂)·g with g
/// three unit complex Gaussians, so k·B_k = 0 and ⟨|B_k|²⟩ = P(|k|)/V (total over components).
pub fn gaussian_divfree_spectrum(
    grid: &Grid,
    seed: u64,
    p: impl Fn(f64) -> f64 + Sync,
    k_min: f64,
    k_max: f64,
) -> [Vec<C64>; 3] {
    let v = grid.volume();
    let len = grid.n * grid.n * nh(grid.n);
    let mut all = vec![[C64::new(0.0, 0.0); 3]; len];
    let (n, nhz) = (grid.n, nh(grid.n));
    all.par_chunks_mut(n * nhz).enumerate().for_each(|(ix, slab)| {
        for iy in 0..n {
            for iz in 0..nhz {
                let m = grid.mode(ix, iy, iz);
                let Some(k) = allowed(grid, m, k_min, k_max) else { continue };
                let kv = grid.k_vec(m);
                let kh = [kv[0] / k, kv[1] / k, kv[2] / k];
                let amp = (p(k) / (2.0 * v)).sqrt();
                let g = [mode_gaussian(seed, m, 1), mode_gaussian(seed, m, 2), mode_gaussian(seed, m, 3)];
                let kg = g[0] * kh[0] + g[1] * kh[1] + g[2] * kh[2];
                let cell = &mut slab[iy * nhz + iz];
                for c in 0..3 {
                    cell[c] = (g[c] - kg * kh[c]) * amp;
                }
            }
        }
    });
    let comp = |c: usize| all.par_iter().map(|v| v[c]).collect::<Vec<_>>();
    [comp(0), comp(1), comp(2)]
}

/// ⟨f²⟩ expected from spectrum `p` on this grid: Σ_k P(|k|)/V over the generated modes.
pub fn expected_mean_square(grid: &Grid, p: impl Fn(f64) -> f64 + Sync, k_min: f64, k_max: f64) -> f64 {
    let (n, nhz) = (grid.n, nh(grid.n));
    let s: f64 = (0..n)
        .into_par_iter()
        .map(|ix| {
            let mut s = 0.0;
            for iy in 0..n {
                for iz in 0..nhz {
                    if let Some(k) = allowed(grid, grid.mode(ix, iy, iz), k_min, k_max) {
                        s += grid.weight(iz) * p(k);
                    }
                }
            }
            s
        })
        .collect::<Vec<_>>()
        .iter()
        .sum();
    s / grid.volume()
}

/// Real-space field of a half spectrum built with the f(x) = Σ f_k e^{ik·x} convention.
pub fn to_real(spec: Vec<C64>, grid: &Grid) -> Vec<f64> {
    fft::c2r(spec, grid.n)
}

/// Fourier coefficients f_k = F_k/n³ of a real field.
pub fn to_spectrum(field: &[f64], grid: &Grid) -> Vec<C64> {
    let n3 = grid.len() as f64;
    let mut c = fft::r2c(field, grid.n);
    c.par_iter_mut().for_each(|v| *v /= n3);
    c
}

/// One bin of a measured power spectrum.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PowerBin {
    /// Mean |k| of the modes in the bin.
    pub k: f64,
    /// Measured P = V⟨|f_k|²⟩.
    pub p: f64,
    /// Number of modes counted (both members of each ±k pair).
    pub modes: f64,
}

/// Shell-averaged power V⟨|f_k|²⟩ of a half spectrum in `nbins` linear bins of width k_f from
/// k_f/2 (bin i holds k_f(i+½) ≤ |k| < k_f(i+3/2)), up to the Nyquist wavenumber.
pub fn measure_power(spec: &[C64], grid: &Grid, nbins: usize) -> Vec<PowerBin> {
    let (n, nhz) = (grid.n, nh(grid.n));
    let kf = grid.k_fund();
    let mut sum = vec![(0.0, 0.0, 0.0); nbins];
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..nhz {
                let m = grid.mode(ix, iy, iz);
                if m == [0, 0, 0] || grid.is_nyquist(m) {
                    continue;
                }
                let k = norm(grid.k_vec(m));
                let b = (k / kf - 0.5).floor();
                if b < 0.0 || b as usize >= nbins {
                    continue;
                }
                let w = grid.weight(iz);
                let s = &mut sum[b as usize];
                s.0 += w * k;
                s.1 += w * spec[(ix * n + iy) * nhz + iz].norm_sqr();
                s.2 += w;
            }
        }
    }
    sum.into_iter()
        .filter(|s| s.2 > 0.0)
        .map(|(k, p, c)| PowerBin { k: k / c, p: p / c * grid.volume(), modes: c })
        .collect()
}

/// Top-hat variance σ²(R) = Σ_k |f_k|² W²(kR) of a realised half spectrum.
pub fn sigma2_tophat_of_spectrum(spec: &[C64], grid: &Grid, r: f64) -> f64 {
    let mut s = 0.0;
    for (j, m, wt) in grid.half_modes().filter(|(_, m, _)| *m != [0, 0, 0]) {
        s += tophat_term(grid, m, wt, spec[j], r);
    }
    s
}

/// The term of mode `m` (weight `wt` in the full k sum, coefficient `c`) in
/// [`sigma2_tophat_of_spectrum`]: wt |c|² W²(kR), zero for k = 0.
pub fn tophat_term(grid: &Grid, m: [i64; 3], wt: f64, c: C64, r: f64) -> f64 {
    if m == [0, 0, 0] {
        return 0.0;
    }
    let w = crate::cosmology::power::top_hat_window(norm(grid.k_vec(m)) * r);
    wt * c.norm_sqr() * w * w
}

/// Multiply a half spectrum by a real isotropic window `w(|k|)` (a convolution in real space).
pub fn apply_window(spec: &mut [C64], grid: &Grid, w: impl Fn(f64) -> f64 + Sync) {
    let (n, nhz) = (grid.n, nh(grid.n));
    spec.par_chunks_mut(n * nhz).enumerate().for_each(|(ix, slab)| {
        for iy in 0..n {
            for iz in 0..nhz {
                slab[iy * nhz + iz] *= w(norm(grid.k_vec(grid.mode(ix, iy, iz))));
            }
        }
    });
}

/// Multiply a half spectrum by exp(−k²R²/2) (Gaussian smoothing of radius R).
pub fn smooth_gaussian(spec: &mut [C64], grid: &Grid, r: f64) {
    apply_window(spec, grid, |k| (-0.5 * k * k * r * r).exp());
}

/// Multiply a half spectrum by the top-hat window W(kR) (mean over spheres of radius R).
pub fn smooth_top_hat(spec: &mut [C64], grid: &Grid, r: f64) {
    apply_window(spec, grid, |k| crate::cosmology::power::top_hat_window(k * r));
}

/// Spectrum of `g(k)·spec` for a per-mode complex factor `g(k⃗)`.
fn mapped(spec: &[C64], grid: &Grid, g: impl Fn([f64; 3]) -> C64 + Sync) -> Vec<C64> {
    let (n, nhz) = (grid.n, nh(grid.n));
    let mut out = vec![C64::new(0.0, 0.0); spec.len()];
    out.par_chunks_mut(n * nhz).enumerate().for_each(|(ix, slab)| {
        for iy in 0..n {
            for iz in 0..nhz {
                let m = grid.mode(ix, iy, iz);
                if m == [0, 0, 0] {
                    continue;
                }
                let j = iy * nhz + iz;
                slab[j] = g(grid.k_vec(m)) * spec[ix * n * nhz + j];
            }
        }
    });
    out
}

/// Zel'dovich displacement ψ at unit growth: ψ_k = i k⃗ δ_k / k², so ∇·ψ = −δ.
pub fn zeldovich_displacement(delta: &[C64], grid: &Grid) -> [Vec<f64>; 3] {
    let comp = |c: usize| to_real(mapped(delta, grid, |k| zeldovich_factor(k, c)), grid);
    [comp(0), comp(1), comp(2)]
}

/// ψ_k/δ_k of component `c` of the Zel'dovich displacement: i k_c / k².
pub fn zeldovich_factor(k: [f64; 3], c: usize) -> C64 {
    C64::new(0.0, k[c] / (k[0] * k[0] + k[1] * k[1] + k[2] * k[2]))
}

/// Second-order Lagrangian potential gradient ∇φ⁽²⁾ at unit linear growth, with
/// ∇²φ⁽²⁾ = Σ_{i<j} (φ,ii φ,jj − φ,ij²) and ∇²φ⁽¹⁾ = δ. The 2LPT displacement is
/// x = q + D ψ + D₂ ∇φ⁽²⁾ with D₂ ≈ −(3/7) D² Ω_m^{−1/143} (Bouchet et al. 1995).
pub fn second_order_gradient(delta: &[C64], grid: &Grid) -> [Vec<f64>; 3] {
    let k2 = |k: [f64; 3]| k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
    // φ,ij = k_i k_j δ_k / k² (since φ_k = −δ_k/k²).
    let d = |i: usize, j: usize| to_real(mapped(delta, grid, |k| C64::new(k[i] * k[j] / k2(k), 0.0)), grid);
    let (p00, p11, p22) = (d(0, 0), d(1, 1), d(2, 2));
    let (p01, p02, p12) = (d(0, 1), d(0, 2), d(1, 2));
    let src: Vec<f64> = (0..grid.len())
        .into_par_iter()
        .map(|i| {
            p00[i] * p11[i] + p00[i] * p22[i] + p11[i] * p22[i] - p01[i] * p01[i] - p02[i] * p02[i] - p12[i] * p12[i]
        })
        .collect();
    let s = to_spectrum(&src, grid);
    // ∇φ2: φ2_k = −S_k/k², gradient i k φ2_k.
    let comp = |c: usize| to_real(mapped(&s, grid, |k| C64::new(0.0, -k[c] / k2(k))), grid);
    [comp(0), comp(1), comp(2)]
}

/// Spectral divergence check of a vector field given in real space: returns
/// (max_x |∇·B|, rms |∇B|) with both derivatives taken spectrally; rms |∇B|² = Σ_k k²|B_k|² is
/// the scale a divergence must be compared with (their ratio is round-off for a solenoidal field).
pub fn spectral_divergence(b: &[Vec<f64>; 3], grid: &Grid) -> (f64, f64) {
    let s = [to_spectrum(&b[0], grid), to_spectrum(&b[1], grid), to_spectrum(&b[2], grid)];
    let (n, nhz) = (grid.n, nh(grid.n));
    let mut div = vec![C64::new(0.0, 0.0); s[0].len()];
    let mut grad2 = 0.0;
    for ix in 0..n {
        for iy in 0..n {
            for iz in 0..nhz {
                let k = grid.k_vec(grid.mode(ix, iy, iz));
                let j = (ix * n + iy) * nhz + iz;
                div[j] = (s[0][j] * k[0] + s[1][j] * k[1] + s[2][j] * k[2]) * C64::new(0.0, 1.0);
                let kk = k[0] * k[0] + k[1] * k[1] + k[2] * k[2];
                grad2 += grid.weight(iz) * kk * (s[0][j].norm_sqr() + s[1][j].norm_sqr() + s[2][j].norm_sqr());
            }
        }
    }
    let max_div = to_real(div, grid).iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (max_div, grad2.sqrt())
}

/// Periodic trilinear (cloud-in-cell) interpolation of a real grid field at `x` (grid length
/// units; node (i, j, k) sits at (i, j, k)·cell).
pub fn sample_cic(field: &[f64], grid: &Grid, x: [f64; 3]) -> f64 {
    let n = grid.n;
    cic(grid, x, |ix, iy, iz| field[(ix * n + iy) * n + iz])
}

/// Periodic trilinear interpolation at `x` of the node values `at(ix, iy, iz)`: the arithmetic of
/// [`sample_cic`] for any storage of the grid (e.g. a rank's slab of it).
pub fn cic(grid: &Grid, x: [f64; 3], at: impl Fn(usize, usize, usize) -> f64) -> f64 {
    let n = grid.n;
    let (i0, f) = cic_cell(grid, x);
    let mut s = 0.0;
    for (dx, wx) in [(0, 1.0 - f[0]), (1, f[0])] {
        for (dy, wy) in [(0, 1.0 - f[1]), (1, f[1])] {
            for (dz, wz) in [(0, 1.0 - f[2]), (1, f[2])] {
                s += wx * wy * wz * at((i0[0] + dx) % n, (i0[1] + dy) % n, (i0[2] + dz) % n);
            }
        }
    }
    s
}

/// The lower CIC node of `x` (periodic) and the fractions of a cell above it.
pub fn cic_cell(grid: &Grid, x: [f64; 3]) -> ([usize; 3], [f64; 3]) {
    let n = grid.n;
    let mut i0 = [0usize; 3];
    let mut f = [0.0; 3];
    for c in 0..3 {
        let u = (x[c] / grid.cell()).rem_euclid(n as f64);
        let fl = u.floor();
        i0[c] = fl as usize % n;
        f[c] = u - fl;
    }
    (i0, f)
}

/// Sample a 3-component grid field at many positions (parallel, order-preserving).
pub fn sample_vector(field: &[Vec<f64>; 3], grid: &Grid, pos: &[[f64; 3]]) -> Vec<[f64; 3]> {
    pos.par_iter()
        .map(|&x| [sample_cic(&field[0], grid, x), sample_cic(&field[1], grid, x), sample_cic(&field[2], grid, x)])
        .collect()
}

/// A Gaussian, divergence-free random vector field on a grid, ready to sample.
///
/// `p(k)` is the spectrum (⟨|B_k|²⟩ = P/V summed over components; any normalisation), `k_min`,
/// `k_max` the band. When `rms` is `Some`, the amplitude is rescaled so that the *expected*
/// ⟨|B|²⟩ (from the spectrum, not the realisation) equals rms²; the realised grid mean then
/// scatters about it by cosmic variance.
pub fn divergence_free_field(
    grid: &Grid,
    seed: u64,
    p: impl Fn(f64) -> f64 + Sync,
    k_min: f64,
    k_max: f64,
    rms: Option<f64>,
) -> [Vec<f64>; 3] {
    let scale = match rms {
        Some(r) => {
            let e = expected_mean_square(grid, &p, k_min, k_max);
            if e > 0.0 {
                r * r / e
            } else {
                0.0
            }
        }
        None => 1.0,
    };
    let [bx, by, bz] = gaussian_divfree_spectrum(grid, seed, |k| scale * p(k), k_min, k_max);
    [to_real(bx, grid), to_real(by, grid), to_real(bz, grid)]
}

/// Mean-square transfer of trilinear (CIC) interpolation for one Fourier mode of wave vector `k`
/// on a grid of cell `cell`, averaged over uniformly distributed sample positions:
/// ⟨|interpolant|²⟩/|B_k|² = Π_i (2 + cos(k_i Δ))/3. (Per axis, the interpolant of e^{ikx} at
/// fraction u of a cell is (1−u) + u e^{ikΔ} times the node value; |·|² averaged over u gives
/// (2 + cos kΔ)/3.) It is 1 for k → 0, 5/6 for a mode along an axis spanning 6 cells.
pub fn cic_transfer(k: [f64; 3], cell: f64) -> f64 {
    k.iter().map(|&kc| (2.0 + (kc * cell).cos()) / 3.0).product()
}

/// Spectral statistics of a grid vector field (see [`spectral_stats`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpectralStats {
    /// Fraction of ⟨|B|²⟩ that CIC interpolation at uniformly distributed positions keeps:
    /// Σ_k |B_k|² T(k) / Σ_k |B_k|², T = [`cic_transfer`].
    pub cic_kept: f64,
    /// Integral-scale correlation length l = (π/2) Σ_k |B_k|²/|k| / Σ_k |B_k|² (k ≠ 0; the
    /// definition of `mhd::divb::correlation_length`: π/(2k₀) for a single mode).
    pub corr_length: f64,
}

/// CIC kept fraction and correlation length of a grid field from its realised spectrum.
pub fn spectral_stats(field: &[Vec<f64>; 3], grid: &Grid) -> SpectralStats {
    let s = [to_spectrum(&field[0], grid), to_spectrum(&field[1], grid), to_spectrum(&field[2], grid)];
    let (mut kept, mut over_k, mut all) = (0.0, 0.0, 0.0);
    for (j, m, w) in grid.half_modes().filter(|(_, m, _)| *m != [0, 0, 0]) {
        let p = w * (s[0][j].norm_sqr() + s[1][j].norm_sqr() + s[2][j].norm_sqr());
        let k = grid.k_vec(m);
        kept += p * cic_transfer(k, grid.cell());
        over_k += p / norm(k);
        all += p;
    }
    if all > 0.0 {
        SpectralStats { cic_kept: kept / all, corr_length: 0.5 * PI * over_k / all }
    } else {
        SpectralStats { cic_kept: 1.0, corr_length: f64::INFINITY }
    }
}

/// Number of grid modes (both members of each ±k pair) the generators fill for the band
/// [k_min, k_max]: k ≠ 0, no Nyquist component.
pub fn band_modes(grid: &Grid, k_min: f64, k_max: f64) -> usize {
    let count: f64 =
        grid.half_modes().filter(|(_, m, _)| allowed(grid, *m, k_min, k_max).is_some()).map(|(_, _, w)| w).sum();
    count as usize
}

/// Mean of |v|² over a 3-component grid field.
pub fn mean_square(field: &[Vec<f64>; 3]) -> f64 {
    let n = field[0].len() as f64;
    (0..3).map(|c| field[c].iter().map(|v| v * v).sum::<f64>()).sum::<f64>() / n
}

/// Least-squares slope of ln P against ln k for the bins with k_lo ≤ k ≤ k_hi.
pub fn log_slope(bins: &[PowerBin], k_lo: f64, k_hi: f64) -> f64 {
    let pts: Vec<(f64, f64)> =
        bins.iter().filter(|b| b.k >= k_lo && b.k <= k_hi && b.p > 0.0).map(|b| (b.k.ln(), b.p.ln())).collect();
    let nn = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / nn, pts.iter().map(|p| p.1).sum::<f64>() / nn);
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    sxy / sxx
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_wave_spectrum(grid: &Grid, m: [i64; 3], amp: f64, axis_sin: bool) -> Vec<C64> {
        let n = grid.n;
        let mut r = vec![0.0; grid.len()];
        for ix in 0..n {
            for iy in 0..n {
                for iz in 0..n {
                    let x = [ix, iy, iz].map(|i| i as f64 * grid.cell());
                    let k = grid.k_vec(m);
                    let ph = k[0] * x[0] + k[1] * x[1] + k[2] * x[2];
                    r[(ix * n + iy) * n + iz] = amp * if axis_sin { ph.sin() } else { ph.cos() };
                }
            }
        }
        to_spectrum(&r, grid)
    }

    #[test]
    fn zeldovich_of_a_plane_wave_is_analytic() {
        // δ = A cos(k x) ⇒ ψ_x = −(A/k) sin(k x), ψ_y = ψ_z = 0.
        let g = Grid::new(16, 10.0);
        let a = 0.3;
        let spec = plane_wave_spectrum(&g, [2, 0, 0], a, false);
        let psi = zeldovich_displacement(&spec, &g);
        let k = g.k_fund() * 2.0;
        let n = g.n;
        let mut err = 0.0f64;
        for ix in 0..n {
            let want = -(a / k) * (k * ix as f64 * g.cell()).sin();
            for j in 0..n * n {
                let i = ix * n * n + j;
                err = err.max((psi[0][i] - want).abs()).max(psi[1][i].abs()).max(psi[2][i].abs());
            }
        }
        assert!(err < 1e-13, "max error {err}");
    }

    #[test]
    fn second_order_of_two_crossed_waves_is_analytic() {
        // δ = A cos kx + B cos ky ⇒ S = AB cos kx cos ky, ∂xφ2 = AB sin kx cos ky /(2k).
        let g = Grid::new(16, 1.0);
        let (a, b) = (0.2, 0.5);
        let mut spec = plane_wave_spectrum(&g, [1, 0, 0], a, false);
        let s2 = plane_wave_spectrum(&g, [0, 1, 0], b, false);
        for (x, y) in spec.iter_mut().zip(&s2) {
            *x += *y;
        }
        let grad = second_order_gradient(&spec, &g);
        let k = g.k_fund();
        let n = g.n;
        let mut err = 0.0f64;
        for ix in 0..n {
            for iy in 0..n {
                let (x, y) = (ix as f64 * g.cell(), iy as f64 * g.cell());
                let want = a * b * (k * x).sin() * (k * y).cos() / (2.0 * k);
                for iz in 0..n {
                    err = err.max((grad[0][(ix * n + iy) * n + iz] - want).abs());
                }
            }
        }
        assert!(err < 1e-12, "max error {err}");
        // A single plane wave has no second-order term.
        let one = second_order_gradient(&plane_wave_spectrum(&g, [3, 0, 0], 0.4, true), &g);
        assert!(one.iter().flatten().all(|v| v.abs() < 1e-13));
    }

    #[test]
    fn modes_are_hermitian_and_grid_independent() {
        let m = [3, -2, 0];
        let c = mode_gaussian(7, m, 0);
        assert_eq!(mode_gaussian(7, [-3, 2, 0], 0), c.conj());
        assert_ne!(mode_gaussian(8, m, 0), c);
        // Same seed and box, two resolutions: the shared modes are identical.
        let p = |k: f64| k.powi(-2);
        let (g1, g2) = (Grid::new(16, 100.0), Grid::new(32, 100.0));
        let (s1, s2) = (gaussian_scalar_spectrum(&g1, 5, p, 0.0, 1e9), gaussian_scalar_spectrum(&g2, 5, p, 0.0, 1e9));
        let idx = |g: &Grid, m: [i64; 3]| {
            let w = |v: i64| v.rem_euclid(g.n as i64) as usize;
            (w(m[0]) * g.n + w(m[1])) * nh(g.n) + m[2] as usize
        };
        for m in [[1, 2, 3], [-7, 5, 0], [0, -1, 7], [4, 4, 4]] {
            assert_eq!(s1[idx(&g1, m)], s2[idx(&g2, m)], "mode {m:?}");
        }
    }

    #[test]
    fn spectral_stats_of_one_mode_are_analytic() {
        // B = ŷ cos(k0 x), k0 = 3 k_f: l = π/(2 k0), CIC keeps (2 + cos k0Δ)/3.
        let g = Grid::new(16, 32.0);
        let k0 = 3.0 * g.k_fund();
        let by = to_real(plane_wave_spectrum(&g, [3, 0, 0], 1.0, false), &g);
        let f = [vec![0.0; g.len()], by, vec![0.0; g.len()]];
        let st = spectral_stats(&f, &g);
        assert!((st.corr_length - PI / (2.0 * k0)).abs() < 1e-12, "{}", st.corr_length);
        assert!((st.cic_kept - (2.0 + (k0 * g.cell()).cos()) / 3.0).abs() < 1e-12, "{}", st.cic_kept);
        assert!((cic_transfer([0.0, 0.0, 2.0 * PI / 6.0], 1.0) - 5.0 / 6.0).abs() < 1e-15);
    }

    #[test]
    fn cic_interpolates_linear_functions_exactly_between_nodes() {
        let g = Grid::new(8, 8.0);
        let n = g.n;
        let mut f = vec![0.0; g.len()];
        for ix in 0..n {
            for iy in 0..n {
                for iz in 0..n {
                    f[(ix * n + iy) * n + iz] = ix as f64 + 2.0 * iy as f64 - iz as f64;
                }
            }
        }
        let v = sample_cic(&f, &g, [2.25, 3.5, 4.75]);
        assert!((v - (2.25 + 7.0 - 4.75)).abs() < 1e-12);
        // periodic wrap: halfway between node 7 and node 0
        assert!((sample_cic(&f, &g, [7.5, 0.0, 0.0]) - 3.5).abs() < 1e-12);
    }
}
