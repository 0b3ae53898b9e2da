//! SPH smoothing kernels with compact support 2h (Monaghan's convention, as in the paper).
//!
//! * B2 spline = cubic M4 (Monaghan & Lattanzio 1985), the paper's kernel (section 2.2);
//! * Wendland C2 and C4 (Wendland 1995; Dehnen & Aly 2012), options beyond the paper.
//!
//! `W(r, h) = σ_d / h^d · f(q)` with `q = r/h ∈ [0, 2)`, normalised so that ∫ W dV = 1 in
//! `d = 1, 2, 3` dimensions. The gradient is `∇_a W(r_a − r_b, h) = dW/dr · (r_a − r_b)/r`.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use crate::config::KernelKind;

/// A kernel shape in a given number of dimensions: value, radial derivative and ∂W/∂h.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kernel {
    /// Shape.
    pub kind: KernelKind,
    /// Number of dimensions (1, 2 or 3).
    pub dim: usize,
    /// Normalisation σ_d (in the variable q = r/h).
    sigma: f64,
}

impl Kernel {
    /// The kernel `kind` in `dim` dimensions (1, 2 or 3; anything else is treated as 3).
    pub fn new(kind: KernelKind, dim: usize) -> Self {
        let dim = dim.clamp(1, 3);
        let pi = std::f64::consts::PI;
        // Wendland normalisations are for the support radius H = 2h; in q = r/h they pick up 2^-d.
        let sigma = match (kind, dim) {
            (KernelKind::CubicSpline, 1) => 2.0 / 3.0,
            (KernelKind::CubicSpline, 2) => 10.0 / (7.0 * pi),
            (KernelKind::CubicSpline, _) => 1.0 / pi,
            (KernelKind::WendlandC2, 1) => 5.0 / 4.0 / 2.0,
            (KernelKind::WendlandC2, 2) => 7.0 / pi / 4.0,
            (KernelKind::WendlandC2, _) => 21.0 / (2.0 * pi) / 8.0,
            (KernelKind::WendlandC4, 1) => 3.0 / 2.0 / 2.0,
            (KernelKind::WendlandC4, 2) => 9.0 / pi / 4.0,
            (KernelKind::WendlandC4, _) => 495.0 / (32.0 * pi) / 8.0,
        };
        Self { kind, dim, sigma }
    }

    /// Dimensionless shape f(q) and its derivative f'(q), zero for q ≥ 2.
    #[inline]
    pub fn shape(&self, q: f64) -> (f64, f64) {
        match self.kind {
            KernelKind::CubicSpline => cubic_spline(q),
            KernelKind::WendlandC2 => wendland_c2(q, self.dim),
            KernelKind::WendlandC4 => wendland_c4(q, self.dim),
        }
    }

    /// `1/h^d`.
    #[inline]
    fn inv_hd(&self, h: f64) -> f64 {
        let hi = 1.0 / h;
        match self.dim {
            1 => hi,
            2 => hi * hi,
            _ => hi * hi * hi,
        }
    }

    /// Kernel value W(r, h).
    #[inline]
    pub fn w(&self, r: f64, h: f64) -> f64 {
        self.sigma * self.inv_hd(h) * self.shape(r / h).0
    }

    /// dW/dr at (r, h) (≤ 0).
    #[inline]
    pub fn dw_dr(&self, r: f64, h: f64) -> f64 {
        self.sigma * self.inv_hd(h) / h * self.shape(r / h).1
    }

    /// Value, dW/dr and ∂W/∂h at fixed r, in one evaluation.
    /// ∂W/∂h = −(σ/h^{d+1}) [d f(q) + q f'(q)].
    #[inline]
    pub fn eval(&self, r: f64, h: f64) -> KernelValue {
        let q = r / h;
        let (f, df) = self.shape(q);
        let n = self.sigma * self.inv_hd(h);
        KernelValue { w: n * f, dw_dr: n / h * df, dw_dh: -n / h * (self.dim as f64 * f + q * df) }
    }

    /// Gradient ∇_a W(r_a − r_b, h) for separation `dx = r_a − r_b` with |dx| = r.
    #[inline]
    pub fn grad(&self, dx: [f64; 3], r: f64, h: f64) -> [f64; 3] {
        if r <= 0.0 {
            return [0.0; 3];
        }
        let s = self.dw_dr(r, h) / r;
        [s * dx[0], s * dx[1], s * dx[2]]
    }

    /// Volume of the d-ball of radius 1 (2, π, 4π/3): neighbour number N = V_d (2h)^d n.
    pub fn unit_ball(&self) -> f64 {
        unit_ball(self.dim)
    }
}

/// Volume of the unit ball in `dim` dimensions.
pub fn unit_ball(dim: usize) -> f64 {
    match dim {
        1 => 2.0,
        2 => std::f64::consts::PI,
        _ => 4.0 / 3.0 * std::f64::consts::PI,
    }
}

/// B2 (cubic) spline shape f(q), f'(q); zero for q ≥ 2.
#[inline(always)]
pub fn cubic_spline(q: f64) -> (f64, f64) {
    if q >= 2.0 {
        (0.0, 0.0)
    } else if q < 1.0 {
        (1.0 - 1.5 * q * q + 0.75 * q * q * q, -3.0 * q + 2.25 * q * q)
    } else {
        let t = 2.0 - q;
        (0.25 * t * t * t, -0.75 * t * t)
    }
}

/// Wendland C2 shape in `dim` dimensions (the 1D form differs), in q = r/h with support 2h.
#[inline(always)]
pub fn wendland_c2(q: f64, dim: usize) -> (f64, f64) {
    if q >= 2.0 {
        return (0.0, 0.0);
    }
    let s = 0.5 * q; // r / H
    let t = 1.0 - s;
    if dim == 1 {
        // (1-s)^3 (1+3s); d/ds = -12 s (1-s)^2
        (t * t * t * (1.0 + 3.0 * s), -12.0 * s * t * t * 0.5)
    } else {
        // (1-s)^4 (1+4s); d/ds = -20 s (1-s)^3
        (t * t * t * t * (1.0 + 4.0 * s), -20.0 * s * t * t * t * 0.5)
    }
}

/// Wendland C4 shape in `dim` dimensions (the 1D form differs), in q = r/h with support 2h.
#[inline(always)]
pub fn wendland_c4(q: f64, dim: usize) -> (f64, f64) {
    if q >= 2.0 {
        return (0.0, 0.0);
    }
    let s = 0.5 * q;
    let t = 1.0 - s;
    if dim == 1 {
        // (1-s)^5 (1+5s+8s^2); d/ds = -14 s (1+4s) (1-s)^4
        let t4 = t * t * t * t;
        (t4 * t * (1.0 + 5.0 * s + 8.0 * s * s), -14.0 * s * (1.0 + 4.0 * s) * t4 * 0.5)
    } else {
        // (1-s)^6 (1+6s+35/3 s^2); d/ds = -56/3 s (1+5s) (1-s)^5
        let t5 = t * t * t * t * t;
        (t5 * t * (1.0 + 6.0 * s + 35.0 / 3.0 * s * s), -56.0 / 3.0 * s * (1.0 + 5.0 * s) * t5 * 0.5)
    }
}

/// Kernel evaluation as the SPH loops use it: either [`Kernel`] (shape and dimension chosen at
/// run time, matched per call) or a [`Static3`] (a 3D shape fixed at compile time, so that a
/// loop generic over it matches nothing per pair). Both give the same bits.
pub trait KernelEval: Copy + Send + Sync {
    /// Number of dimensions.
    fn dim(&self) -> usize;
    /// Shape f(q), f'(q).
    fn shape(&self, q: f64) -> (f64, f64);
    /// Normalisation σ_d / h^d.
    fn norm(&self, h: f64) -> f64;

    /// Kernel value W(r, h).
    #[inline(always)]
    fn w(&self, r: f64, h: f64) -> f64 {
        self.norm(h) * self.shape(r / h).0
    }

    /// Value, dW/dr and ∂W/∂h at fixed r (see [`Kernel::eval`]).
    #[inline(always)]
    fn eval(&self, r: f64, h: f64) -> KernelValue {
        let q = r / h;
        let (f, df) = self.shape(q);
        let n = self.norm(h);
        KernelValue { w: n * f, dw_dr: n / h * df, dw_dh: -n / h * (self.dim() as f64 * f + q * df) }
    }

    /// Gradient ∇_a W(r_a − r_b, h) for `dx = r_a − r_b`, |dx| = r.
    #[inline(always)]
    fn grad(&self, dx: [f64; 3], r: f64, h: f64) -> [f64; 3] {
        if r <= 0.0 {
            return [0.0; 3];
        }
        let s = self.norm(h) / h * self.shape(r / h).1 / r;
        [s * dx[0], s * dx[1], s * dx[2]]
    }
}

impl KernelEval for Kernel {
    #[inline(always)]
    fn dim(&self) -> usize {
        self.dim
    }
    #[inline(always)]
    fn shape(&self, q: f64) -> (f64, f64) {
        Kernel::shape(self, q)
    }
    #[inline(always)]
    fn norm(&self, h: f64) -> f64 {
        self.sigma * self.inv_hd(h)
    }
}

/// A kernel shape known at compile time (for [`Static3`]).
pub trait Shape: Copy + Send + Sync + Default + std::fmt::Debug + 'static {
    /// The configuration's name for it.
    const KIND: KernelKind;
    /// f(q), f'(q) in 3D.
    fn shape3(q: f64) -> (f64, f64);
}

/// The B2 spline (the paper's kernel) as a compile-time shape.
#[derive(Debug, Clone, Copy, Default)]
pub struct CubicSplineShape;
/// Wendland C2 as a compile-time shape.
#[derive(Debug, Clone, Copy, Default)]
pub struct WendlandC2Shape;
/// Wendland C4 as a compile-time shape.
#[derive(Debug, Clone, Copy, Default)]
pub struct WendlandC4Shape;

impl Shape for CubicSplineShape {
    const KIND: KernelKind = KernelKind::CubicSpline;
    #[inline(always)]
    fn shape3(q: f64) -> (f64, f64) {
        cubic_spline(q)
    }
}
impl Shape for WendlandC2Shape {
    const KIND: KernelKind = KernelKind::WendlandC2;
    #[inline(always)]
    fn shape3(q: f64) -> (f64, f64) {
        wendland_c2(q, 3)
    }
}
impl Shape for WendlandC4Shape {
    const KIND: KernelKind = KernelKind::WendlandC4;
    #[inline(always)]
    fn shape3(q: f64) -> (f64, f64) {
        wendland_c4(q, 3)
    }
}

/// A 3D kernel of shape `S` fixed at compile time (same values as `Kernel::new(S::KIND, 3)`).
#[derive(Debug, Clone, Copy)]
pub struct Static3<S: Shape> {
    sigma: f64,
    _shape: std::marker::PhantomData<S>,
}

impl<S: Shape> Default for Static3<S> {
    fn default() -> Self {
        Self { sigma: Kernel::new(S::KIND, 3).sigma, _shape: std::marker::PhantomData }
    }
}

impl<S: Shape> KernelEval for Static3<S> {
    #[inline(always)]
    fn dim(&self) -> usize {
        3
    }
    #[inline(always)]
    fn shape(&self, q: f64) -> (f64, f64) {
        S::shape3(q)
    }
    #[inline(always)]
    fn norm(&self, h: f64) -> f64 {
        let hi = 1.0 / h;
        self.sigma * (hi * hi * hi)
    }
}

/// The `dim`-dimensional neighbour number with the same support-to-spacing ratio 2h/Δx as
/// `n3` neighbours in 3D (64 in 3D ↔ 4.96 in 1D ↔ 19.3 in 2D).
pub fn equivalent_neighbours(n3: f64, dim: usize) -> f64 {
    let ratio = (n3 / unit_ball(3)).cbrt(); // 2h / Δx
    unit_ball(dim) * ratio.powi(dim as i32)
}

/// Kernel value with its radial and h derivatives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KernelValue {
    /// W(r, h).
    pub w: f64,
    /// dW/dr.
    pub dw_dr: f64,
    /// ∂W/∂h at fixed r.
    pub dw_dh: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    const KINDS: [KernelKind; 3] = [KernelKind::CubicSpline, KernelKind::WendlandC2, KernelKind::WendlandC4];

    /// ∫ W dV over the support with the d-dimensional shell measure, by Simpson's rule.
    fn integral(k: &Kernel, h: f64) -> f64 {
        let n = 20000;
        let rmax = 2.0 * h;
        let dr = rmax / n as f64;
        let shell = |r: f64| match k.dim {
            1 => 2.0,
            2 => 2.0 * std::f64::consts::PI * r,
            _ => 4.0 * std::f64::consts::PI * r * r,
        };
        let mut s = 0.0;
        for i in 0..=n {
            let r = i as f64 * dr;
            let wgt = if i == 0 || i == n {
                1.0
            } else if i % 2 == 1 {
                4.0
            } else {
                2.0
            };
            s += wgt * k.w(r, h) * shell(r);
        }
        s * dr / 3.0
    }

    #[test]
    fn kernels_are_normalised_in_1_2_3_dimensions() {
        for kind in KINDS {
            for dim in 1..=3 {
                let k = Kernel::new(kind, dim);
                let i = integral(&k, 0.37);
                assert!((i - 1.0).abs() < 1e-8, "{kind:?} {dim}D: ∫W = {i}");
            }
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        for kind in KINDS {
            for dim in 1..=3 {
                let k = Kernel::new(kind, dim);
                let h = 0.8;
                for i in 1..40 {
                    let r = i as f64 * 0.0413;
                    let e = 1e-6;
                    let fd_r = (k.w(r + e, h) - k.w(r - e, h)) / (2.0 * e);
                    let fd_h = (k.w(r, h + e) - k.w(r, h - e)) / (2.0 * e);
                    let v = k.eval(r, h);
                    assert!((v.dw_dr - fd_r).abs() < 1e-6, "{kind:?} {dim}D r={r}: {} vs {fd_r}", v.dw_dr);
                    assert!((v.dw_dh - fd_h).abs() < 1e-6, "{kind:?} {dim}D r={r}: {} vs {fd_h}", v.dw_dh);
                    assert!((v.w - k.w(r, h)).abs() < 1e-15);
                }
                // gradient vector is the radial derivative along dx/r
                let dx = [0.3, -0.2, 0.1];
                let r = (0.14f64).sqrt();
                let g = k.grad(dx, r, h);
                let e = 1e-6;
                let w_at = |x: [f64; 3]| k.w((x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt(), h);
                for c in 0..3 {
                    let mut p = dx;
                    let mut m = dx;
                    p[c] += e;
                    m[c] -= e;
                    let fd = (w_at(p) - w_at(m)) / (2.0 * e);
                    assert!((g[c] - fd).abs() < 1e-6, "{kind:?} grad[{c}]");
                }
            }
        }
    }

    #[test]
    fn compact_support_and_continuity() {
        for kind in KINDS {
            let k = Kernel::new(kind, 3);
            assert_eq!(k.w(2.0, 1.0), 0.0);
            assert!(k.w(1.999_999, 1.0) < 1e-12);
            assert!(k.w(0.0, 1.0) > 0.0);
            assert!(k.dw_dr(0.5, 1.0) < 0.0);
        }
        let k = Kernel::new(KernelKind::CubicSpline, 1);
        assert!((k.w(1.0 - 1e-12, 1.0) - k.w(1.0 + 1e-12, 1.0)).abs() < 1e-10);
    }

    #[test]
    fn neighbour_number_equivalents() {
        assert!((equivalent_neighbours(64.0, 3) - 64.0).abs() < 1e-12);
        let n1 = equivalent_neighbours(64.0, 1);
        assert!((n1 - 4.963).abs() < 1e-3, "{n1}");
    }
}
