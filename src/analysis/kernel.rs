//! The cubic B2 spline (Monaghan & Lattanzio 1985, support 2h) and its line-of-sight integral.
//!
//! `W(r, h) = w(q) / h³` with `q = r/h` and
//! `w(q) = (1/π) [1 − 3/2 q² + 3/4 q³]` for `q < 1`, `(1/4π)(2 − q)³` for `1 ≤ q < 2`.
//! The column-integrated kernel `F(R, h) = ∫ W(√(R²+z²), h) dz = f(R/h) / h²` is tabulated once
//! (Gauss–Legendre quadrature on each smooth piece), normalised so that `∫ f 2πq dq = 1`.

use std::sync::OnceLock;

/// Dimensionless 3D cubic spline `w(q)` (so that `W = w(r/h)/h³` integrates to 1): the SPH
/// loops' own kernel ([`crate::kernel::Kernel`]), at h = 1.
pub fn w3(q: f64) -> f64 {
    crate::kernel::Kernel::new(crate::config::KernelKind::CubicSpline, 3).w(q, 1.0)
}

/// Number of table intervals in q² ∈ [0, 4].
const N_TABLE: usize = 4096;

/// 16-point Gauss–Legendre nodes and weights on [−1, 1] (positive half; symmetric).
const GL_X: [f64; 8] = [
    0.095_012_509_837_637_44,
    0.281_603_550_779_258_9,
    0.458_016_777_657_227_4,
    0.617_876_244_402_643_7,
    0.755_404_408_355_003,
    0.865_631_202_387_831_8,
    0.944_575_023_073_232_6,
    0.989_400_934_991_649_9,
];
const GL_W: [f64; 8] = [
    0.189_450_610_455_068_5,
    0.182_603_415_044_923_6,
    0.169_156_519_395_002_5,
    0.149_595_988_816_576_7,
    0.124_628_971_255_533_9,
    0.095_158_511_682_492_78,
    0.062_253_523_938_647_89,
    0.027_152_459_411_754_09,
];

/// ∫_a^b g(z) dz with 16-point Gauss–Legendre on `n` equal sub-intervals.
fn gauss<G: Fn(f64) -> f64>(g: &G, a: f64, b: f64, n: usize) -> f64 {
    let mut s = 0.0;
    let dz = (b - a) / n as f64;
    for k in 0..n {
        let mid = a + (k as f64 + 0.5) * dz;
        let half = 0.5 * dz;
        for (x, w) in GL_X.iter().zip(GL_W.iter()) {
            s += w * half * (g(mid - half * x) + g(mid + half * x));
        }
    }
    s
}

/// Exact (quadrature) line-of-sight integral `f(q) = 2 ∫_0^{√(4−q²)} w(√(q²+z²)) dz`.
pub fn column_exact(q: f64) -> f64 {
    if q >= 2.0 {
        return 0.0;
    }
    let g = |z: f64| w3((q * q + z * z).sqrt());
    let zmax = (4.0 - q * q).sqrt();
    // split at the kink r = 1 so each piece is a polynomial in r (smooth in z)
    if q < 1.0 {
        let z1 = (1.0 - q * q).sqrt();
        2.0 * (gauss(&g, 0.0, z1, 4) + gauss(&g, z1, zmax, 4))
    } else {
        2.0 * gauss(&g, 0.0, zmax, 4)
    }
}

fn table() -> &'static [f64] {
    static T: OnceLock<Vec<f64>> = OnceLock::new();
    T.get_or_init(|| (0..=N_TABLE).map(|i| column_exact((4.0 * i as f64 / N_TABLE as f64).sqrt())).collect())
}

/// Tabulated column kernel `f(q)` looked up by `q²` (linear interpolation; 0 for q ≥ 2).
pub fn column(q2: f64) -> f64 {
    if q2 >= 4.0 {
        return 0.0;
    }
    let t = table();
    let x = q2 * (N_TABLE as f64 / 4.0);
    let i = (x as usize).min(N_TABLE - 1);
    let f = x - i as f64;
    t[i] * (1.0 - f) + t[i + 1] * f
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn three_d_kernel_is_normalised() {
        let g = |q: f64| 4.0 * std::f64::consts::PI * q * q * w3(q);
        let s = gauss(&g, 0.0, 1.0, 8) + gauss(&g, 1.0, 2.0, 8);
        assert!((s - 1.0).abs() < 1e-12, "∫W dV = {s}");
    }

    #[test]
    fn column_kernel_is_normalised_in_2d() {
        // ∫ f(q) 2π q dq = 1; integrate the table on a fine grid.
        let n = 20000;
        let dq = 2.0 / n as f64;
        let s: f64 = (0..n)
            .map(|i| {
                let q = (i as f64 + 0.5) * dq;
                column(q * q) * 2.0 * std::f64::consts::PI * q * dq
            })
            .sum();
        assert!((s - 1.0).abs() < 2e-6, "∫f dA = {s}");
        // centre value: f(0) = 2 ∫_0^2 w(z) dz = 3/(2π)·... known closed form 3/(2π)
        assert!((column_exact(0.0) - 3.0 / (2.0 * std::f64::consts::PI)).abs() < 1e-12);
    }
}
