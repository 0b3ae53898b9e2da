//! 3D real ↔ half-complex FFTs on a periodic cube (realfft along z, rustfft along y and x).
//!
//! Layout: real grid `r[(ix·n + iy)·n + iz]`, half spectrum `c[(ix·n + iy)·nh + iz]` with
//! nh = n/2 + 1. Forward is F_k = Σ_x f(x) e^{−ik·x}; inverse is *unnormalised*,
//! f(x) = Σ_k F_k e^{+ik·x} (the full-k sum implied by the Hermitian half spectrum), so a field
//! built from Fourier coefficients δ_k via [`c2r`] is f(x) = Σ δ_k e^{ik·x} and [`r2c`] of that
//! field returns n³ δ_k. Every line transform is done by one thread; results do not depend on
//! the number of threads.

use rayon::prelude::*;
use realfft::RealFftPlanner;
use rustfft::num_complex::Complex64;
use rustfft::FftPlanner;

/// Complex number type of the spectra.
pub type C64 = Complex64;

/// Number of complex coefficients along the last axis.
pub fn nh(n: usize) -> usize {
    n / 2 + 1
}

/// Signed integer wavenumber of index `i` on an `n`-point axis (0, 1, …, n/2, −n/2+1, …, −1).
pub fn freq(i: usize, n: usize) -> i64 {
    if i <= n / 2 {
        i as i64
    } else {
        i as i64 - n as i64
    }
}

/// The complex FFTs of one kz plane (layout `plane[ix·n + iy]`): along y (contiguous rows), then
/// along x (columns). The slab transforms of [`super::slab`] call this too, so a plane gives
/// the same bits wherever it is transformed.
pub fn plane_xy(plane: &mut [C64], n: usize, fft: &dyn rustfft::Fft<f64>, scratch: &mut Vec<C64>) {
    scratch.resize(fft.get_inplace_scratch_len(), C64::new(0.0, 0.0));
    for row in plane.chunks_mut(n) {
        fft.process_with_scratch(row, scratch);
    }
    let mut line = vec![C64::new(0.0, 0.0); n];
    for iy in 0..n {
        for ix in 0..n {
            line[ix] = plane[ix * n + iy];
        }
        fft.process_with_scratch(&mut line, scratch);
        for ix in 0..n {
            plane[ix * n + iy] = line[ix];
        }
    }
}

/// The complex FFT of length `n` (inverse: unnormalised e^{+ik·x}).
pub fn complex_plan(n: usize, inverse: bool) -> std::sync::Arc<dyn rustfft::Fft<f64>> {
    let mut planner = FftPlanner::<f64>::new();
    if inverse {
        planner.plan_fft_inverse(n)
    } else {
        planner.plan_fft_forward(n)
    }
}

/// Apply a complex FFT along x and y of every kz plane of the half spectrum.
fn fft_xy(c: &mut [C64], n: usize, inverse: bool) {
    let nhz = nh(n);
    let fft = complex_plan(n, inverse);
    let planes: Vec<Vec<C64>> = (0..nhz)
        .into_par_iter()
        .map_init(Vec::new, |scratch, iz| {
            let mut plane: Vec<C64> = (0..n * n).map(|j| c[j * nhz + iz]).collect();
            plane_xy(&mut plane, n, fft.as_ref(), scratch);
            plane
        })
        .collect();
    for (iz, plane) in planes.into_iter().enumerate() {
        for (j, v) in plane.into_iter().enumerate() {
            c[j * nhz + iz] = v;
        }
    }
}

/// Inverse real transform along z of one line of `nh(n)` coefficients into `n` reals. The
/// imaginary parts of the kz = 0 and Nyquist coefficients are ignored (a Hermitian spectrum
/// implies them zero).
pub fn z_inverse_line(inp: &mut [C64], out: &mut [f64], fft: &dyn realfft::ComplexToReal<f64>, scratch: &mut Vec<C64>) {
    let (n, nhz) = (out.len(), inp.len());
    inp[0].im = 0.0;
    if n.is_multiple_of(2) {
        inp[nhz - 1].im = 0.0;
    }
    scratch.resize(fft.get_scratch_len(), C64::new(0.0, 0.0));
    fft.process_with_scratch(inp, out, scratch).expect("c2r line lengths");
}

/// Forward real-to-complex transform of an n³ grid.
pub fn r2c(r: &[f64], n: usize) -> Vec<C64> {
    assert_eq!(r.len(), n * n * n, "r2c: grid length");
    let nhz = nh(n);
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(n);
    let mut c = vec![C64::new(0.0, 0.0); n * n * nhz];
    c.par_chunks_mut(nhz).zip(r.par_chunks(n)).for_each(|(out, inp)| {
        let mut buf = inp.to_vec();
        let mut scratch = fft.make_scratch_vec();
        fft.process_with_scratch(&mut buf, out, &mut scratch).expect("r2c line lengths");
    });
    fft_xy(&mut c, n, false);
    c
}

/// Unnormalised inverse complex-to-real transform (consumes the spectrum).
///
/// The imaginary parts of the kz = 0 and Nyquist coefficients of each line are ignored, which is
/// what a Hermitian-symmetric spectrum implies.
pub fn c2r(mut c: Vec<C64>, n: usize) -> Vec<f64> {
    let nhz = nh(n);
    assert_eq!(c.len(), n * n * nhz, "c2r: spectrum length");
    fft_xy(&mut c, n, true);
    let fft = RealFftPlanner::<f64>::new().plan_fft_inverse(n);
    let mut r = vec![0.0; n * n * n];
    r.par_chunks_mut(n)
        .zip(c.par_chunks_mut(nhz))
        .for_each_init(Vec::new, |scratch, (out, inp)| z_inverse_line(inp, out, fft.as_ref(), scratch));
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_wave_lands_in_its_mode_and_round_trips() {
        let n = 12;
        let l = 1.0;
        let k = [2i64, -3, 1];
        let mut r = vec![0.0; n * n * n];
        for ix in 0..n {
            for iy in 0..n {
                for iz in 0..n {
                    let ph =
                        2.0 * std::f64::consts::PI * (k[0] * ix as i64 + k[1] * iy as i64 + k[2] * iz as i64) as f64
                            / (n as f64 * l);
                    r[(ix * n + iy) * n + iz] = ph.cos();
                }
            }
        }
        let c = r2c(&r, n);
        let nhz = nh(n);
        let idx = |kx: i64, ky: i64, kz: i64| {
            (((kx + n as i64) as usize % n) * n + (ky + n as i64) as usize % n) * nhz + kz as usize
        };
        let n3 = (n * n * n) as f64;
        // cos = (e^{ik} + e^{-ik})/2: coefficient n³/2 at +k (kz = 1 half), nothing elsewhere.
        assert!((c[idx(k[0], k[1], k[2])].re - n3 / 2.0).abs() < 1e-9);
        let total: f64 = c.iter().map(|v| v.norm_sqr()).sum();
        assert!((total - (n3 / 2.0).powi(2)).abs() < 1e-6 * total);
        let back = c2r(c, n);
        let err = back.iter().zip(&r).map(|(b, a)| (b / n3 - a).abs()).fold(0.0, f64::max);
        assert!(err < 1e-13, "round trip error {err}");
    }

    #[test]
    fn freq_convention() {
        assert_eq!((0..6).map(|i| freq(i, 6)).collect::<Vec<_>>(), vec![0, 1, 2, 3, -2, -1]);
        assert_eq!((0..5).map(|i| freq(i, 5)).collect::<Vec<_>>(), vec![0, 1, 2, -2, -1]);
    }
}
