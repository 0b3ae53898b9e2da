//! Particle-mesh (PM) long-range gravity of TreePM in a periodic cube (GADGET-2's scheme).
//!
//! 1. **Assignment**: cloud-in-cell (CIC) of the particle masses onto an n³ mesh of spacing
//!    Δ = L/n (mesh points at integer multiples of Δ), giving the density ρ.
//! 2. **Poisson in Fourier space** with the long-range Green's function
//!    φ̂(k) = −4πG ρ̂(k) exp(−k² r_s²) / k² (k = 0 dropped: the mean density is neutralised),
//!    deconvolved by the CIC window twice (assignment and interpolation), i.e. divided by
//!    Π_i sinc⁴(k_i Δ/2) as GADGET-2 does.
//! 3. **Forces** by four-point finite differences of the mesh potential,
//!    ∂φ/∂x ≈ [⅔(φ_{i+1} − φ_{i−1}) − 1/12 (φ_{i+2} − φ_{i−2})] / Δ, evaluated at the eight mesh
//!    points of each target's CIC stencil and interpolated with the CIC weights (so no force
//!    meshes are stored), and the potential interpolated the same way.
//!
//! The 3D FFT is a real-to-complex transform along z (realfft) followed by complex transforms
//! along y and x (rustfft); every line is transformed by one thread, the assignment is
//! sequential, so results are bit-identical for any number of threads.
//!
//! The mesh is single precision (`f32`), as GADGET-2's: the mesh force is a smooth long-range
//! field whose own error is the CIC interpolation's (~10⁻³ at kΔ = 0.2, see the tests), far above
//! f32's 6 × 10⁻⁸, and the mesh is the largest array of a periodic run. The Green's function is
//! computed in f64 and stored rounded; interpolation reads the mesh into f64.

use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

pub mod slab;
pub use slab::SlabPm;

/// A periodic PM solver for the long-range part of the TreePM split.
pub struct PmMesh {
    n: usize,
    box_size: f64,
    g: f64,
    /// Green's function × deconvolution × 1/n³ for |k_x|, |k_y| ≤ n/2 and k_z ≤ n/2 (in units of
    /// the fundamental mode; (n/2+1)³ values): it depends on the wave vector only through k² and
    /// the three sinc factors, all even, so the negative frequencies share these values (a quarter
    /// of the memory of a full n × n × (n/2+1) table; the same numbers).
    green: Vec<f32>,
    r2c: Arc<dyn RealToComplex<f32>>,
    c2r: Arc<dyn ComplexToReal<f32>>,
    fwd: Arc<dyn Fft<f32>>,
    inv: Arc<dyn Fft<f32>>,
    /// The long-range potential of the last solve, in the padded layout of the solve's buffer:
    /// line (i, j) holds its n values at `(i n + j) (n + 2)` (see [`PmMesh::solve`]).
    phi: Vec<f32>,
}

impl std::fmt::Debug for PmMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PmMesh").field("n", &self.n).field("box_size", &self.box_size).finish()
    }
}

/// f32 values as little-endian bytes, borrowed on little-endian machines (no copy at the peak
/// of a checkpoint write).
fn le_bytes(v: &[f32]) -> std::borrow::Cow<'_, [u8]> {
    if cfg!(target_endian = "little") {
        std::borrow::Cow::Borrowed(bytemuck::cast_slice(v))
    } else {
        std::borrow::Cow::Owned(v.iter().flat_map(|x| x.to_le_bytes()).collect())
    }
}

/// The f32 values of [`le_bytes`].
fn from_le_bytes(bytes: &[u8]) -> Vec<f32> {
    bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
}

#[inline]
pub(super) fn cell(x: f64, inv_dx: f64, n: usize) -> (usize, f64) {
    let u = x * inv_dx;
    let i = u.floor();
    let f = u - i;
    (((i as i64).rem_euclid(n as i64)) as usize, f)
}

impl PmMesh {
    /// A mesh of `n`³ points (n even, ≥ 8) over a periodic cube of side `box_size`, split scale
    /// `rs`, gravitational constant `g`.
    pub fn new(n: usize, box_size: f64, rs: f64, g: f64) -> Self {
        assert!(n >= 8 && n.is_multiple_of(2), "PM mesh size must be even and ≥ 8");
        let nz = n / 2 + 1;
        let mut green = vec![0.0; nz * nz * nz];
        let kf = 2.0 * std::f64::consts::PI / box_size;
        let norm = 1.0 / (n * n * n) as f64;
        let sinc = |i: i64| {
            if i == 0 {
                1.0
            } else {
                let x = std::f64::consts::PI * i as f64 / n as f64;
                x.sin() / x
            }
        };
        for ix in 0..nz {
            for iy in 0..nz {
                for iz in 0..nz {
                    let (a, b, c) = (ix as i64, iy as i64, iz as i64);
                    if a == 0 && b == 0 && c == 0 {
                        continue;
                    }
                    let k2 = kf * kf * (a * a + b * b + c * c) as f64;
                    let w = sinc(a) * sinc(b) * sinc(c);
                    let w4 = w * w * w * w;
                    green[(ix * nz + iy) * nz + iz] =
                        (-4.0 * std::f64::consts::PI * g * (-k2 * rs * rs).exp() / k2 / w4 * norm) as f32;
                }
            }
        }
        let mut rp = RealFftPlanner::<f32>::new();
        let mut cp = FftPlanner::<f32>::new();
        PmMesh {
            n,
            box_size,
            g,
            green,
            r2c: rp.plan_fft_forward(n),
            c2r: rp.plan_fft_inverse(n),
            fwd: cp.plan_fft_forward(n),
            inv: cp.plan_fft_inverse(n),
            phi: Vec::new(),
        }
    }

    /// Mesh points per side.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The long-range potential of the last [`PmMesh::solve`] as little-endian f32 bytes of the
    /// padded lines (n × n lines of n + 2 values, x-major; empty before a solve). What a
    /// checkpoint stores: on little-endian machines it borrows the mesh (no copy at the peak).
    pub fn potential_bytes(&self) -> std::borrow::Cow<'_, [u8]> {
        le_bytes(&self.phi)
    }

    /// Replace the mesh potential by one saved with [`PmMesh::potential_bytes`] (bit-exact).
    pub fn set_potential_bytes(&mut self, bytes: &[u8]) -> Result<(), String> {
        let len = self.n * self.n * (self.n + 2) * 4;
        if !bytes.is_empty() && bytes.len() != len {
            return Err(format!("PM potential has {} bytes, the {}³ mesh needs {len}", bytes.len(), self.n));
        }
        self.phi = from_le_bytes(bytes);
        Ok(())
    }

    /// Replace the mesh potential by n³ values widened to f64 (x-major, unpadded: the layout of
    /// checkpoints written before [`PmMesh::potential_bytes`]; narrowing back is exact).
    pub fn set_potential(&mut self, phi: &[f64]) -> Result<(), String> {
        let n3 = self.n * self.n * self.n;
        if !phi.is_empty() && phi.len() != n3 {
            return Err(format!("PM potential has {} values, the {}³ mesh needs {n3}", phi.len(), self.n));
        }
        let n = self.n;
        self.phi = phi.chunks(n).flat_map(|line| line.iter().map(|&v| v as f32).chain([0.0, 0.0])).collect();
        Ok(())
    }

    /// Gravitational constant the mesh was built with.
    pub fn g(&self) -> f64 {
        self.g
    }

    /// Assign the masses, solve for the long-range potential on the mesh (kept until the next call).
    /// Positions must lie in `[0, box_size)` (they are wrapped if not).
    ///
    /// One buffer of n × n lines of n + 2 reals serves the whole solve (FFTW's in-place r2c
    /// layout): the density is assigned to the first n reals of each line, each line is replaced
    /// by its n/2 + 1 complex z-modes, the complex passes, the Green's function and the inverse
    /// run on the buffer viewed as complex numbers, and each line comes back as n reals of
    /// potential. The padded buffer is kept as the potential (no second mesh at the peak).
    pub fn solve(&mut self, pos: &[[f64; 3]], mass: &[f64]) {
        let mut buf = std::mem::take(&mut self.phi);
        self.assign(pos, mass, &mut buf);
        self.forward_z(&mut buf);
        let spec: &mut [Complex<f32>] = bytemuck::cast_slice_mut(&mut buf);
        self.complex_passes(spec, false);
        self.apply_green(spec);
        self.complex_passes(spec, true);
        self.inverse_z(&mut buf);
        self.phi = buf;
    }

    /// Cloud-in-cell density of the masses into the first n reals of each padded line of `buf`
    /// (resized to n² (n + 2) and zeroed first).
    fn assign(&self, pos: &[[f64; 3]], mass: &[f64], buf: &mut Vec<f32>) {
        buf.clear();
        buf.resize(self.n * self.n * (self.n + 2), 0.0);
        self.assign_planes(pos.iter().zip(mass).map(|(x, &m)| (*x, m)), 0..self.n, buf);
    }

    /// Cloud-in-cell assignment of `(position, mass)` pairs, in their order, into the x-planes
    /// `planes` held by `buf` (padded lines, plane `planes.start` first); contributions to other
    /// planes are skipped. Every cell receives its contributions in the order of the pairs, so
    /// a slab of the mesh filled from the pairs that touch it equals the whole mesh's planes.
    pub(super) fn assign_planes(
        &self,
        pairs: impl Iterator<Item = ([f64; 3], f64)>,
        planes: std::ops::Range<usize>,
        buf: &mut [f32],
    ) {
        let (n, np) = (self.n, self.n + 2);
        let inv_dx = n as f64 / self.box_size;
        let vol = (self.box_size / n as f64).powi(3);
        for (x, m) in pairs {
            let (i, fx) = cell(x[0], inv_dx, n);
            let (j, fy) = cell(x[1], inv_dx, n);
            let (k, fz) = cell(x[2], inv_dx, n);
            let w = m / vol;
            for (a, wa) in [(i, 1.0 - fx), ((i + 1) % n, fx)] {
                if !planes.contains(&a) {
                    continue;
                }
                let a = a - planes.start;
                for (b, wb) in [(j, 1.0 - fy), ((j + 1) % n, fy)] {
                    for (c, wc) in [(k, 1.0 - fz), ((k + 1) % n, fz)] {
                        buf[(a * n + b) * np + c] += (w * wa * wb * wc) as f32;
                    }
                }
            }
        }
    }

    /// r2c along z, line by line in place: n reals in, n/2 + 1 complex modes out.
    pub(super) fn forward_z(&self, buf: &mut [f32]) {
        let (n, r2c) = (self.n, &self.r2c);
        buf.par_chunks_mut(n + 2).for_each_init(
            || (vec![0.0; n], r2c.make_output_vec(), r2c.make_scratch_vec()),
            |(re, out, scr), line| {
                re.copy_from_slice(&line[..n]);
                r2c.process_with_scratch(re, out, scr).expect("FFT lengths fixed at construction");
                line.copy_from_slice(bytemuck::cast_slice(out));
            },
        );
    }

    /// Multiply the spectrum by the Green's function (the table row of each line's |k_x|, |k_y|).
    fn apply_green(&self, spec: &mut [Complex<f32>]) {
        let (n, nz) = (self.n, self.n / 2 + 1);
        spec.par_chunks_mut(nz).enumerate().for_each(|(line, s)| {
            let row = self.green_row(line / n, line % n);
            s.iter_mut().zip(row).for_each(|(s, g)| *s *= *g);
        });
    }

    /// The Green's function of the modes (k_x, k_y, 0..=n/2) for mesh indices `ix`, `iy`.
    pub(super) fn green_row(&self, ix: usize, iy: usize) -> &[f32] {
        let (n, nz) = (self.n, self.n / 2 + 1);
        let fold = |i: usize| i.min(n - i);
        &self.green[(fold(ix) * nz + fold(iy)) * nz..][..nz]
    }

    /// c2r along z, line by line in place: n/2 + 1 modes in, n reals out (the padding zeroed).
    pub(super) fn inverse_z(&self, buf: &mut [f32]) {
        let (n, nz, c2r) = (self.n, self.n / 2 + 1, &self.c2r);
        buf.par_chunks_mut(n + 2).for_each_init(
            || (c2r.make_input_vec(), vec![0.0; n], c2r.make_scratch_vec()),
            |(inp, re, scr), line| {
                inp.copy_from_slice(bytemuck::cast_slice(line));
                // The x/y transforms leave round-off in the (real) DC and Nyquist terms.
                inp[0].im = 0.0;
                inp[nz - 1].im = 0.0;
                c2r.process_with_scratch(inp, re, scr).expect("FFT lengths fixed at construction");
                line[..n].copy_from_slice(re);
                line[n..].fill(0.0);
            },
        );
    }

    /// Complex FFTs along y (within each x-plane) then x (row by row), or the inverse
    /// in reverse order.
    fn complex_passes(&self, spec: &mut [Complex<f32>], inverse: bool) {
        if inverse {
            self.x_pass(spec, inverse);
            self.y_pass(spec, inverse);
        } else {
            self.y_pass(spec, inverse);
            self.x_pass(spec, inverse);
        }
    }

    /// Complex FFTs along y of every x-plane of `spec` (any number of whole planes).
    pub(super) fn y_pass(&self, spec: &mut [Complex<f32>], inverse: bool) {
        let n = self.n;
        let nz = n / 2 + 1;
        let fft = if inverse { &self.inv } else { &self.fwd };
        spec.par_chunks_mut(n * nz).for_each(|plane| {
            let mut line = vec![Complex::new(0.0, 0.0); n];
            let mut scr = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
            for iz in 0..nz {
                for iy in 0..n {
                    line[iy] = plane[iy * nz + iz];
                }
                fft.process_with_scratch(&mut line, &mut scr);
                for iy in 0..n {
                    plane[iy * nz + iz] = line[iy];
                }
            }
        });
    }

    fn x_pass(&self, spec: &mut [Complex<f32>], inverse: bool) {
        let n = self.n;
        let nz = n / 2 + 1;
        let plane = n * nz;
        // One y-row at a time: gather its nz columns along x (n × nz values), transform them in
        // parallel, scatter back; needs only a row-sized buffer instead of a transposed mesh.
        let mut buf = vec![Complex::new(0.0, 0.0); n * nz];
        for iy in 0..n {
            for iz in 0..nz {
                for ix in 0..n {
                    buf[iz * n + ix] = spec[ix * plane + iy * nz + iz];
                }
            }
            buf.par_chunks_mut(n).for_each_init(Vec::new, |scr, col| self.x_line(col, scr, inverse));
            for iz in 0..nz {
                for ix in 0..n {
                    spec[ix * plane + iy * nz + iz] = buf[iz * n + ix];
                }
            }
        }
    }

    /// The complex FFT along x of one column (n values, in place); the one-rank mesh and the
    /// slabs' columns both go through it.
    pub(super) fn x_line(&self, col: &mut [Complex<f32>], scratch: &mut Vec<Complex<f32>>, inverse: bool) {
        let fft = if inverse { &self.inv } else { &self.fwd };
        scratch.resize(fft.get_inplace_scratch_len(), Complex::new(0.0, 0.0));
        fft.process_with_scratch(col, scratch);
    }

    /// Long-range acceleration and potential at `x` from the last [`solve`](Self::solve).
    pub fn interpolate(&self, x: [f64; 3]) -> ([f64; 3], f64) {
        let (n, phi) = (self.n, &self.phi);
        self.interpolate_with(x, |a, b, c| f64::from(phi[(a * n + b) * (n + 2) + c]))
    }

    /// [`PmMesh::interpolate`] reading the potential at mesh point (a, b, c) through `at`
    /// (the slab version reads its own planes and their ghosts).
    pub(super) fn interpolate_with(&self, x: [f64; 3], at: impl Fn(usize, usize, usize) -> f64) -> ([f64; 3], f64) {
        let n = self.n;
        let dx = self.box_size / n as f64;
        let inv_dx = 1.0 / dx;
        let (i, fx) = cell(x[0], inv_dx, n);
        let (j, fy) = cell(x[1], inv_dx, n);
        let (k, fz) = cell(x[2], inv_dx, n);
        let p = |i: usize, d: i64| ((i as i64 + d).rem_euclid(n as i64)) as usize;
        let (mut acc, mut pot) = ([0.0; 3], 0.0);
        for (a, wa) in [(i, 1.0 - fx), (p(i, 1), fx)] {
            for (b, wb) in [(j, 1.0 - fy), (p(j, 1), fy)] {
                for (c, wc) in [(k, 1.0 - fz), (p(k, 1), fz)] {
                    let w = wa * wb * wc;
                    let d =
                        |f1: f64, fm1: f64, f2: f64, fm2: f64| (2.0 / 3.0 * (f1 - fm1) - (f2 - fm2) / 12.0) * inv_dx;
                    let gx = d(at(p(a, 1), b, c), at(p(a, -1), b, c), at(p(a, 2), b, c), at(p(a, -2), b, c));
                    let gy = d(at(a, p(b, 1), c), at(a, p(b, -1), c), at(a, p(b, 2), c), at(a, p(b, -2), c));
                    let gz = d(at(a, b, p(c, 1)), at(a, b, p(c, -1)), at(a, b, p(c, 2)), at(a, b, p(c, -2)));
                    acc[0] -= w * gx;
                    acc[1] -= w * gy;
                    acc[2] -= w * gz;
                    pot += w * at(a, b, c);
                }
            }
        }
        (acc, pot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A restored potential gives the same forces bit for bit, from the checkpoint's f32 bytes
    /// and from the f64 layout of older checkpoints; wrong sizes are refused.
    #[test]
    fn saved_potential_restores_bit_exactly() {
        let (n, l) = (16usize, 1.0);
        let pos: Vec<[f64; 3]> = (0..300)
            .map(|i| {
                let t = i as f64;
                [(0.37 * t).fract(), (0.61 * t + 0.1).fract(), (0.83 * t + 0.2).fract()]
            })
            .collect();
        let mass = vec![1.0 / 300.0; 300];
        let mut pm = PmMesh::new(n, l, 1.25 / n as f64, 1.0);
        pm.solve(&pos, &mass);
        let bytes = pm.potential_bytes().into_owned();
        let widened: Vec<f64> = pm.phi.chunks(n + 2).flat_map(|line| &line[..n]).map(|&v| f64::from(v)).collect();
        let mut from_bytes = PmMesh::new(n, l, 1.25 / n as f64, 1.0);
        from_bytes.set_potential_bytes(&bytes).unwrap();
        let mut from_f64 = PmMesh::new(n, l, 1.25 / n as f64, 1.0);
        from_f64.set_potential(&widened).unwrap();
        for x in pos.iter().step_by(7) {
            let want = pm.interpolate(*x);
            assert_eq!(from_bytes.interpolate(*x), want);
            assert_eq!(from_f64.interpolate(*x), want);
        }
        assert!(from_bytes.set_potential_bytes(&bytes[4..]).is_err());
        assert!(from_f64.set_potential(&widened[1..]).is_err());
    }

    /// Largest error of the x-acceleration, relative to the amplitude, for a plane-wave density
    /// of `mode` wavelengths per box on a 32³ mesh, sampled at 200 scattered points.
    fn plane_wave_error(mode: f64) -> f64 {
        // A density ρ = ρ0 (1 + δ cos(2π m x / L)) realised by a mass-weighted lattice (two
        // particles per mesh cell and axis) has the exact long-range field
        // a_x = −4πG ρ0 δ sin(kx)/k · exp(−k² rs²), a_y = a_z = 0.
        let (l, n, rs, g) = (1.0, 32usize, 1.25 / 32.0, 1.0);
        let mut pm = PmMesh::new(n, l, rs, g);
        let np = 64usize;
        let delta = 0.01;
        let k = 2.0 * std::f64::consts::PI * mode / l;
        let mut pos = Vec::new();
        let mut mass = Vec::new();
        for a in 0..np {
            for b in 0..np {
                for c in 0..np {
                    let x = [(a as f64 + 0.5) / np as f64, (b as f64 + 0.5) / np as f64, (c as f64 + 0.5) / np as f64];
                    mass.push((1.0 + delta * (k * x[0]).cos()) / (np * np * np) as f64);
                    pos.push(x);
                }
            }
        }
        pm.solve(&pos, &mass);
        let amp = 4.0 * std::f64::consts::PI * g * delta / k * (-k * k * rs * rs).exp();
        let mut err: f64 = 0.0;
        for q in 0..200 {
            let x =
                [(q as f64 * 0.6180339887).fract(), (q as f64 * 0.41421356).fract(), (q as f64 * 0.7320508).fract()];
            let (a, _) = pm.interpolate(x);
            let want = -amp * (k * x[0]).sin();
            err = err.max((a[0] - want).abs()).max(a[1].abs()).max(a[2].abs());
        }
        err / amp
    }

    #[test]
    fn plane_wave_densities_give_the_smoothed_analytic_force() {
        // CIC interpolation errors scale as (kΔ)²: ~0.2% at kΔ = 0.2, ~1% at kΔ = 0.4.
        let (e1, e2) = (plane_wave_error(1.0), plane_wave_error(2.0));
        assert!(e1 < 3e-3, "mode 1: {e1}");
        assert!(e2 < 1.2e-2, "mode 2: {e2}");
        assert!(e2 > 2.0 * e1, "error should grow with k: {e1} {e2}");
    }
}
