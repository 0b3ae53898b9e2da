//! Pair physics of gravity: the softened force and potential of one source on one target.
//!
//! Everything here is per unit G and per unit source mass: the acceleration of target `a` due to
//! a source `i` of mass `m_i` is `−G m_i · force_factor(r², ε_ai) · (r_a − r_i)`, its potential
//! contribution `G m_i · potential(r², ε_ai)`.
//!
//! * **Plummer** (paper eq. 2): `force_factor = (r² + ε²)^(−3/2)`, `potential = −(r² + ε²)^(−1/2)`
//!   with the pair softening `ε_ai = ½(ε_a + ε_i)` (eq. 2 writes `0.25(ε_a + ε_i)²` for ε²).
//! * **Spline** (GADGET-2, Springel 2005 eq. 4): the potential of a cubic-spline mass
//!   distribution of support `h = 2.8 ε_ai`; exactly Newtonian for r ≥ h, and with the same
//!   central potential depth −G m/ε as the Plummer law of the same ε.
//!
//! A pair at zero separation with zero softening (coincident point masses) has no defined force;
//! both functions return 0 for it, which is the symmetric limit and keeps momentum conserved.

pub use super::real::Real;
use serde::{Deserialize, Serialize};

/// Shape of the softened pair force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SofteningKernel {
    /// Plummer softening of the paper's eq. (2).
    Plummer,
    /// GADGET-2 cubic-spline softening, h = 2.8 ε, Newtonian beyond h.
    Spline,
}

/// Ratio of the spline kernel's support to the Plummer-equivalent softening (GADGET-2's 2.8).
pub const SPLINE_H_OVER_EPS: f64 = 2.8;

/// Pair softening of eq. (2): the mean of the two particles' softenings.
#[inline]
pub fn pair_softening(eps_a: f64, eps_i: f64) -> f64 {
    0.5 * (eps_a + eps_i)
}

/// Plummer force factor `(r² + ε²)^(−3/2)`; 0 when `r² + ε² = 0`.
#[inline]
pub fn plummer_force_factor(r2: f64, eps: f64) -> f64 {
    let u = r2 + eps * eps;
    if u > 0.0 {
        let inv = 1.0 / u.sqrt();
        inv * inv * inv
    } else {
        0.0
    }
}

/// Plummer potential `−(r² + ε²)^(−1/2)`; 0 when `r² + ε² = 0`.
#[inline]
pub fn plummer_potential(r2: f64, eps: f64) -> f64 {
    let u = r2 + eps * eps;
    if u > 0.0 {
        -1.0 / u.sqrt()
    } else {
        0.0
    }
}

/// GADGET-2 spline force factor for softening ε (support h = 2.8 ε): `1/r³` for r ≥ h.
#[inline]
pub fn spline_force_factor(r2: f64, eps: f64) -> f64 {
    let h = SPLINE_H_OVER_EPS * eps;
    if r2 >= h * h {
        return if r2 > 0.0 { 1.0 / (r2 * r2.sqrt()) } else { 0.0 };
    }
    let r = r2.sqrt();
    let hinv = 1.0 / h;
    let h3inv = hinv * hinv * hinv;
    let u = r * hinv;
    if u < 0.5 {
        spline_force_inner(u, h3inv)
    } else {
        spline_force_outer(u, h3inv)
    }
}

/// The spline force factor for u = r/h < ½, given 1/h³.
#[inline(always)]
pub fn spline_force_inner<T: Real>(u: T, h3inv: T) -> T {
    h3inv * (T::c(10.666666666667) + u * u * (T::c(32.0) * u - T::c(38.4)))
}

/// The spline force factor for ½ ≤ u = r/h < 1, given 1/h³.
#[inline(always)]
pub fn spline_force_outer<T: Real>(u: T, h3inv: T) -> T {
    h3inv
        * (T::c(21.333333333333) - T::c(48.0) * u + T::c(38.4) * u * u
            - T::c(10.666666666667) * u * u * u
            - T::c(0.066666666667) / (u * u * u))
}

/// GADGET-2 spline potential for softening ε (support h = 2.8 ε): `−1/r` for r ≥ h.
#[inline]
pub fn spline_potential(r2: f64, eps: f64) -> f64 {
    let h = SPLINE_H_OVER_EPS * eps;
    if r2 >= h * h {
        return if r2 > 0.0 { -1.0 / r2.sqrt() } else { 0.0 };
    }
    let r = r2.sqrt();
    let hinv = 1.0 / h;
    let u = r * hinv;
    if u < 0.5 {
        spline_potential_inner(u, hinv)
    } else {
        spline_potential_outer(u, hinv)
    }
}

/// The spline potential for u = r/h < ½, given 1/h.
#[inline(always)]
pub fn spline_potential_inner<T: Real>(u: T, hinv: T) -> T {
    hinv * (T::c(-2.8) + u * u * (T::c(5.333333333333) + u * u * (T::c(6.4) * u - T::c(9.6))))
}

/// The spline potential for ½ ≤ u = r/h < 1, given 1/h.
#[inline(always)]
pub fn spline_potential_outer<T: Real>(u: T, hinv: T) -> T {
    hinv * (T::c(-3.2)
        + T::c(0.066666666667) / u
        + u * u * (T::c(10.666666666667) + u * (T::c(-16.0) + u * (T::c(9.6) - T::c(2.133333333333) * u))))
}

impl SofteningKernel {
    /// Force factor of this kernel (see module docs).
    #[inline]
    pub fn force_factor(self, r2: f64, eps: f64) -> f64 {
        match self {
            SofteningKernel::Plummer => plummer_force_factor(r2, eps),
            SofteningKernel::Spline => spline_force_factor(r2, eps),
        }
    }

    /// Potential of this kernel (see module docs).
    #[inline]
    pub fn potential(self, r2: f64, eps: f64) -> f64 {
        match self {
            SofteningKernel::Plummer => plummer_potential(r2, eps),
            SofteningKernel::Spline => spline_potential(r2, eps),
        }
    }

    /// Force factor and potential together.
    #[inline]
    pub fn force_and_potential(self, r2: f64, eps: f64) -> (f64, f64) {
        match self {
            SofteningKernel::Plummer => {
                let u = r2 + eps * eps;
                if u > 0.0 {
                    let inv = 1.0 / u.sqrt();
                    (inv * inv * inv, -inv)
                } else {
                    (0.0, 0.0)
                }
            }
            SofteningKernel::Spline => (spline_force_factor(r2, eps), spline_potential(r2, eps)),
        }
    }

    /// Radius beyond which the kernel is treated as unsoftened by the tree (node-opening region).
    ///
    /// Spline: exactly h = 2.8 ε. Plummer never becomes exactly Newtonian; the tree instead uses
    /// the *softened* multipole expansion of [`softened_radial_derivatives`] outside this radius,
    /// so the radius only bounds where particles are summed one by one.
    #[inline]
    pub fn softening_radius(self, eps: f64) -> f64 {
        SPLINE_H_OVER_EPS * eps
    }
}

/// Radial derivative functions of the softened potential kernel ψ(r) = −potential(r²,ε) used by
/// the multipole expansion: returns `(g0, g1, g2, g3)` with `g0 = ψ`, `g1 = ψ'/r`,
/// `g2 = (g1)'/r`, `g3 = (g2)'/r`.
///
/// For the Plummer law ψ = (r²+ε²)^(−½): g1 = −u^(−3/2), g2 = 3u^(−5/2), g3 = −15u^(−7/2),
/// u = r²+ε². For ε = 0 these are the Newtonian 1/r, −1/r³, 3/r⁵, −15/r⁷.
#[inline]
pub fn softened_radial_derivatives(r2: f64, eps: f64) -> (f64, f64, f64, f64) {
    softened_radial_derivatives_sq(r2, eps * eps)
}

/// [`softened_radial_derivatives`] for a given ε² (the tree forms ε² of a node directly, which
/// saves a square root per node interaction).
#[inline]
pub fn softened_radial_derivatives_sq<T: Real>(r2: T, eps2: T) -> (T, T, T, T) {
    let u = r2 + eps2;
    let inv = T::c(1.0) / u.sqrt();
    let inv2 = inv * inv;
    let g0 = inv;
    let g1 = -g0 * inv2;
    let g2 = T::c(-3.0) * g1 * inv2;
    let g3 = T::c(-5.0) * g2 * inv2;
    (g0, g1, g2, g3)
}

/// Acceleration (per unit G) and potential (per unit G) at separation `d = x − com` from a mass
/// distribution of total mass `m` and second moment `iq = Σ m s s` about its centre of mass,
/// (components xx, yy, zz, xy, xz, yz), for a kernel with radial derivatives `g`.
///
/// Φ = −[m g0 + ½(g2 d·I·d + g1 tr I)],  a = (m g1 + ½ g3 d·I·d + ½ g2 tr I) d + g2 I·d.
#[inline]
pub fn multipole_accel_pot<T: Real>(d: [T; 3], m: T, iq: &[T; 6], g: (T, T, T, T)) -> ([T; 3], T) {
    let (g0, g1, g2, g3) = g;
    let id = [
        iq[0] * d[0] + iq[3] * d[1] + iq[4] * d[2],
        iq[3] * d[0] + iq[1] * d[1] + iq[5] * d[2],
        iq[4] * d[0] + iq[5] * d[1] + iq[2] * d[2],
    ];
    let did = d[0] * id[0] + d[1] * id[1] + d[2] * id[2];
    let tr = iq[0] + iq[1] + iq[2];
    let half = T::c(0.5);
    let s = m * g1 + half * g3 * did + half * g2 * tr;
    let a = [s * d[0] + g2 * id[0], s * d[1] + g2 * id[1], s * d[2] + g2 * id[2]];
    let pot = -(m * g0 + half * (g2 * did + g1 * tr));
    (a, pot)
}

/// Short-range (TreePM) split of the Newtonian pair law at split scale `rs`: the long-range part
/// is the potential of a Gaussian of width `rs` (Fourier factor exp(−k² rs²)), the rest is
/// short-range. For a pair at distance `r` the short-range force is the Newtonian (or softened)
/// force times `erfc(r/2rs) + r/(rs√π) exp(−r²/4rs²)` (GADGET-2, Springel 2005 eq. 21).
#[inline]
pub fn short_range_force_factor(r: f64, rs: f64) -> f64 {
    short_range_factors(r, rs).0
}

/// Short-range potential factor `erfc(r/2rs)` (see [`short_range_force_factor`]).
#[inline]
pub fn short_range_potential_factor(r: f64, rs: f64) -> f64 {
    erfc_gauss(r / (2.0 * rs)).0
}

/// Force and potential factors of the short-range split together (one table look-up per pair,
/// as the tree's particle loop needs both).
#[inline]
pub fn short_range_factors(r: f64, rs: f64) -> (f64, f64) {
    let x = r / (2.0 * rs);
    short_range_factors_with(x, erfc_gauss(x))
}

/// [`short_range_factors`] at x = r/2rs given `(erfc x, exp(−x²))`.
#[inline(always)]
pub fn short_range_factors_with<T: Real>(x: T, eg: (T, T)) -> (T, T) {
    let (e, g) = eg;
    (e + x * T::c(std::f64::consts::FRAC_2_SQRT_PI) * g, e)
}

/// Spacing of the [`erfc_gauss`] table in u.
const ERFC_DU: f64 = 1.0 / 256.0;
/// End of the table: beyond it erfc(u) < 2.2e-17 and the functions are evaluated directly.
const ERFC_UMAX: f64 = 6.0;

/// Nodes of the [`erfc_gauss`] table: u_i = i Δu for i ≤ 6/Δu, and one more for the last interval.
const ERFC_NODES: usize = (ERFC_UMAX / ERFC_DU) as usize + 2;

/// `(erfc u, exp(−u²))` at the nodes u_i = i Δu of [`erfc_gauss`], computed once (a fixed-size
/// array, so that the clamped look-ups need no bounds check and vectorise).
static ERFC_TABLE: std::sync::LazyLock<Box<[[f64; 2]; ERFC_NODES]>> = std::sync::LazyLock::new(|| {
    Box::new(std::array::from_fn(|i| {
        let u = i as f64 * ERFC_DU;
        [statrs::function::erf::erfc(u), (-u * u).exp()]
    }))
});

/// [`ERFC_TABLE`] rounded to single precision, for the `f32` lanes.
static ERFC_TABLE_F32: std::sync::LazyLock<Box<[[f32; 2]; ERFC_NODES]>> =
    std::sync::LazyLock::new(|| Box::new(ERFC_TABLE.map(|[e, g]| [e as f32, g as f32])));

/// A [`Real`] with its own copy of the erfc table (one per precision, so that a look-up needs no
/// conversion).
pub trait ErfcTable: Real {
    /// `(erfc u_i, exp(−u_i²))` at the table's nodes.
    fn erfc_table() -> &'static [[Self; 2]; ERFC_NODES];
}

impl ErfcTable for f64 {
    #[inline(always)]
    fn erfc_table() -> &'static [[f64; 2]; ERFC_NODES] {
        &ERFC_TABLE
    }
}

impl ErfcTable for f32 {
    #[inline(always)]
    fn erfc_table() -> &'static [[f32; 2]; ERFC_NODES] {
        &ERFC_TABLE_F32
    }
}

/// `(erfc u, exp(−u²))` for u ≥ 0, the two functions of the TreePM short-range split, from a
/// table: cubic Hermite interpolation between nodes Δu = 1/256 apart, with the exact
/// derivatives erfc′ = −(2/√π) e^{−u²} and (e^{−u²})′ = −2u e^{−u²}, so the error is
/// ≲ Δu⁴ max|f⁗|/384 ≈ 3×10⁻¹² absolute (at the level of statrs' own erfc), far below the tree's
/// force errors (~10⁻³). GADGET-2 tabulates the same factors (nearest node, 1,000 nodes to u = 3);
/// here one look-up replaces statrs' `erfc` and libm's `exp`, about a third of a TreePM
/// short-range walk's instructions. Beyond u = 6 (and for a NaN) the functions are evaluated
/// directly.
#[inline]
pub fn erfc_gauss(u: f64) -> (f64, f64) {
    if !in_erfc_table(u) {
        return (statrs::function::erf::erfc(u), (-u * u).exp());
    }
    erfc_gauss_table(u)
}

/// Whether [`erfc_gauss_table`] serves `u` (0 ≤ u < 6 after clamping negatives; false for NaN).
#[inline(always)]
pub fn in_erfc_table<T: Real>(u: T) -> bool {
    u / T::c(ERFC_DU) < T::c(ERFC_UMAX / ERFC_DU)
}

/// The table part of [`erfc_gauss`], without branches or calls: exact for the u it serves
/// ([`in_erfc_table`]), a finite value at the clamped end of the table otherwise (the caller must
/// then take [`erfc_gauss`]).
#[inline(always)]
pub fn erfc_gauss_table<T: ErfcTable>(u: T) -> (T, T) {
    let (s, i) = erfc_node(u);
    let tab = T::erfc_table();
    erfc_hermite(s, i, tab[i], tab[i + 1])
}

/// [`erfc_gauss_table`] for `N` arguments at once, in phases (positions in the table, the
/// look-ups, the interpolation) so that the tree's lane loops vectorise all but the look-ups.
#[inline(always)]
pub fn erfc_gauss_lanes<T: ErfcTable, const N: usize>(u: [T; N]) -> ([T; N], [T; N]) {
    // plain loops over arrays: `array::from_fn` is not always inlined
    let tab = T::erfc_table();
    let (mut s, mut i) = ([T::default(); N], [0usize; N]);
    for k in 0..N {
        (s[k], i[k]) = erfc_node(u[k]);
    }
    let (mut lo, mut hi) = ([[T::default(); 2]; N], [[T::default(); 2]; N]);
    for k in 0..N {
        (lo[k], hi[k]) = (tab[i[k]], tab[i[k] + 1]);
    }
    let (mut e, mut g) = ([T::default(); N], [T::default(); N]);
    for k in 0..N {
        (e[k], g[k]) = erfc_hermite(s[k], i[k], lo[k], hi[k]);
    }
    (e, g)
}

/// Position s = u/Δu in the table, clamped to it, and the node i ≤ s of its interval.
#[inline(always)]
fn erfc_node<T: Real>(u: T) -> (T, usize) {
    let s = (u / T::c(ERFC_DU)).clamp(T::c(0.0), T::c(ERFC_UMAX / ERFC_DU));
    (s, s.to_index().min(ERFC_NODES - 2))
}

/// Cubic Hermite interpolation at s between the table entries `lo` (node i) and `hi` (node i+1).
#[inline(always)]
fn erfc_hermite<T: Real>(s: T, i: usize, lo: [T; 2], hi: [T; 2]) -> (T, T) {
    let t = s - T::from_index(i);
    let ([e0, g0], [e1, g1]) = (lo, hi);
    let du = T::c(ERFC_DU);
    let u0 = T::from_index(i) * du;
    let c = T::c(std::f64::consts::FRAC_2_SQRT_PI * ERFC_DU);
    // derivatives times Δu at both nodes
    let (de0, de1) = (-c * g0, -c * g1);
    let (dg0, dg1) = (T::c(-2.0) * u0 * du * g0, T::c(-2.0) * (u0 + du) * du * g1);
    let (one, t2) = (T::c(1.0), t * t);
    let h01 = t2 * (T::c(3.0) - T::c(2.0) * t);
    let h00 = one - h01;
    let h10 = t * (one - t) * (one - t);
    let h11 = t2 * (t - one);
    (h00 * e0 + h01 * e1 + h10 * de0 + h11 * de1, h00 * g0 + h01 * g1 + h10 * dg0 + h11 * dg1)
}

/// Radial derivative functions `(g0, g1, g2, g3)` (as [`softened_radial_derivatives`]) of the
/// short-range kernel ψ(r) = erfc(r/2rs) (r² + ε²)^(−½), for multipole expansions of tree nodes
/// in TreePM. With D = (1/r) d/dr, the Leibniz rule on E = erfc(r/2rs) and P = (r²+ε²)^(−½):
/// Dψ = DE·P + E·DP, D²ψ = D²E·P + 2DE·DP + E·D²P, D³ψ = D³E·P + 3D²E·DP + 3DE·D²P + E·D³P,
/// with DE = −cG/r, D²E = cG (1/(2rs² r) + 1/r³), D³E = −cG (1/(4rs⁴ r) + 1/(rs² r³) + 3/r⁵),
/// c = 1/(rs√π), G = exp(−r²/4rs²). Requires r > 0.
#[inline]
pub fn short_range_radial_derivatives(r2: f64, eps: f64, rs: f64) -> (f64, f64, f64, f64) {
    short_range_radial_derivatives_sq(r2, eps * eps, rs)
}

/// [`short_range_radial_derivatives`] for a given ε².
#[inline]
pub fn short_range_radial_derivatives_sq(r2: f64, eps2: f64, rs: f64) -> (f64, f64, f64, f64) {
    let r = r2.sqrt();
    short_range_radial_derivatives_with(r2, eps2, rs, erfc_gauss(r / (2.0 * rs)))
}

/// [`short_range_radial_derivatives_sq`] given `(erfc, exp(−u²))` at u = r/2rs (from
/// [`erfc_gauss`], or from [`erfc_gauss_table`] in the tree's lane loops).
#[inline(always)]
pub fn short_range_radial_derivatives_with<T: Real>(r2: T, eps2: T, rs: T, eg: (T, T)) -> (T, T, T, T) {
    let (p0, p1, p2, p3) = softened_radial_derivatives_sq(r2, eps2);
    let r = r2.sqrt();
    let (e0, g) = eg;
    let cg = g / (rs * T::c(std::f64::consts::PI.sqrt()));
    let (one, two, three) = (T::c(1.0), T::c(2.0), T::c(3.0));
    let (ir, irs2) = (one / r, one / (rs * rs));
    let ir3 = ir * ir * ir;
    let e1 = -cg * ir;
    let e2 = cg * (T::c(0.5) * irs2 * ir + ir3);
    let e3 = -cg * (T::c(0.25) * irs2 * irs2 * ir + irs2 * ir3 + three * ir3 * ir * ir);
    (
        e0 * p0,
        e1 * p0 + e0 * p1,
        e2 * p0 + two * e1 * p1 + e0 * p2,
        e3 * p0 + three * e2 * p1 + three * e1 * p2 + e0 * p3,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(1e-300)
    }

    #[test]
    fn plummer_matches_eq2_and_is_gradient_of_potential() {
        // eq. (2): (r² + 0.25(ε_a+ε_i)²)^1.5 in the denominator.
        let (ea, ei) = (0.1, 0.3);
        let eps = pair_softening(ea, ei);
        for &r in &[0.0, 0.05, 0.2, 1.0, 7.0] {
            let r2: f64 = r * r;
            let want = 1.0 / (r2 + 0.25 * (ea + ei) * (ea + ei)).powf(1.5);
            assert!(rel(plummer_force_factor(r2, eps), want) < 1e-14);
            // a = −dΦ/dr r̂  ⇒  force_factor · r = dpot/dr.
            let h = 1e-6;
            let dpot =
                (plummer_potential((r + h) * (r + h), eps) - plummer_potential((r - h) * (r - h), eps)) / (2.0 * h);
            if r > 0.0 {
                assert!(rel(plummer_force_factor(r2, eps) * r, dpot) < 1e-7, "r={r}");
            }
        }
        assert_eq!(plummer_force_factor(0.0, 0.0), 0.0);
        assert_eq!(plummer_potential(0.0, 0.0), 0.0);
        // Central depth −1/ε.
        assert!(rel(plummer_potential(0.0, 0.25), -4.0) < 1e-15);
    }

    #[test]
    fn spline_is_continuous_newtonian_outside_h_and_consistent() {
        let eps = 0.1;
        let h = SPLINE_H_OVER_EPS * eps;
        // Newtonian beyond h.
        for &r in &[h, 1.01 * h, 3.0 * h] {
            let r2 = r * r;
            assert!(rel(spline_force_factor(r2, eps), 1.0 / (r * r * r)) < 1e-12);
            assert!(rel(spline_potential(r2, eps), -1.0 / r) < 1e-12);
        }
        // Continuity at u = 0.5 and just below h (coefficients are GADGET's 12-digit ones).
        for &r in &[0.5 * h, h] {
            let (lo, hi) = ((r * (1.0 - 1e-9)).powi(2), (r * (1.0 + 1e-9)).powi(2));
            assert!(rel(spline_force_factor(lo, eps), spline_force_factor(hi, eps)) < 1e-8, "force at {r}");
            assert!(rel(spline_potential(lo, eps), spline_potential(hi, eps)) < 1e-8, "pot at {r}");
        }
        // Central potential −1/ε like Plummer (GADGET's −2.8/h).
        assert!(rel(spline_potential(0.0, eps), -1.0 / eps) < 1e-12);
        // Force is the gradient of the potential inside the kernel.
        for &r in &[0.03, 0.1, 0.14, 0.2, 0.27] {
            let d = 1e-6;
            let dpot =
                (spline_potential((r + d) * (r + d), eps) - spline_potential((r - d) * (r - d), eps)) / (2.0 * d);
            assert!(rel(spline_force_factor(r * r, eps) * r, dpot) < 1e-6, "r={r}");
        }
        // Zero softening: pure Newton, and 0 at r = 0.
        assert!(rel(spline_force_factor(4.0, 0.0), 0.125) < 1e-15);
        assert_eq!(spline_force_factor(0.0, 0.0), 0.0);
    }

    #[test]
    fn softened_derivatives_are_consistent() {
        let eps = 0.3;
        for &r in &[0.1, 0.5, 2.0] {
            let (g0, g1, g2, g3) = softened_radial_derivatives(r * r, eps);
            assert!(rel(g0, -plummer_potential(r * r, eps)) < 1e-15);
            let d = 1e-5;
            let f = |x: f64| softened_radial_derivatives(x * x, eps);
            assert!(rel((f(r + d).0 - f(r - d).0) / (2.0 * d) / r, g1) < 1e-8);
            assert!(rel((f(r + d).1 - f(r - d).1) / (2.0 * d) / r, g2) < 1e-8);
            assert!(rel((f(r + d).2 - f(r - d).2) / (2.0 * d) / r, g3) < 1e-8);
        }
    }

    #[test]
    fn multipole_reproduces_a_far_cluster_of_points() {
        // Four points about their centre of mass, softened; compare with the exact sum.
        let pts =
            [([0.1, 0.0, 0.05], 1.0), ([-0.1, 0.02, -0.05], 1.0), ([0.0, 0.12, 0.0], 0.5), ([0.0, -0.24, 0.0], 0.25)];
        let m: f64 = pts.iter().map(|p| p.1).sum();
        let mut com = [0.0; 3];
        for (x, w) in &pts {
            for c in 0..3 {
                com[c] += w * x[c] / m;
            }
        }
        let mut iq = [0.0; 6];
        for (x, w) in &pts {
            let s = [x[0] - com[0], x[1] - com[1], x[2] - com[2]];
            iq[0] += w * s[0] * s[0];
            iq[1] += w * s[1] * s[1];
            iq[2] += w * s[2] * s[2];
            iq[3] += w * s[0] * s[1];
            iq[4] += w * s[0] * s[2];
            iq[5] += w * s[1] * s[2];
        }
        let eps = 0.2;
        let target = [2.0, 1.0, -0.5];
        let mut a_ex = [0.0; 3];
        let mut p_ex = 0.0;
        for (x, w) in &pts {
            let d = [target[0] - x[0], target[1] - x[1], target[2] - x[2]];
            let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            for c in 0..3 {
                a_ex[c] -= w * plummer_force_factor(r2, eps) * d[c];
            }
            p_ex += w * plummer_potential(r2, eps);
        }
        let d = [target[0] - com[0], target[1] - com[1], target[2] - com[2]];
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let (a, p) = multipole_accel_pot(d, m, &iq, softened_radial_derivatives(r2, eps));
        let (a0, p0) = multipole_accel_pot(d, m, &[0.0; 6], softened_radial_derivatives(r2, eps));
        let err = |a: [f64; 3]| ((a[0] - a_ex[0]).powi(2) + (a[1] - a_ex[1]).powi(2) + (a[2] - a_ex[2]).powi(2)).sqrt();
        let amag = (a_ex[0].powi(2) + a_ex[1].powi(2) + a_ex[2].powi(2)).sqrt();
        // Quadrupole error is O((s/r)³) ~ 1e-4 here; monopole alone is O((s/r)²) ~ 1e-3.
        assert!(err(a) / amag < 2e-4, "quadrupole error {}", err(a) / amag);
        assert!(err(a) < 0.2 * err(a0), "quadrupole should beat monopole");
        assert!(rel(p, p_ex) < 1e-4 && rel(p, p_ex) < rel(p0, p_ex), "pot {p} {p0} {p_ex}");
        // The expansion's acceleration is minus the gradient of its potential.
        let h = 1e-5;
        for c in 0..3 {
            let (mut dp, mut dm) = (d, d);
            dp[c] += h;
            dm[c] -= h;
            let f = |x: [f64; 3]| {
                multipole_accel_pot(
                    x,
                    m,
                    &iq,
                    softened_radial_derivatives(x[0] * x[0] + x[1] * x[1] + x[2] * x[2], eps),
                )
                .1
            };
            let grad = (f(dp) - f(dm)) / (2.0 * h);
            assert!((a[c] + grad).abs() < 1e-8 * amag, "component {c}: a {} vs −∇Φ {}", a[c], -grad);
        }
    }

    #[test]
    fn erfc_table_matches_the_functions_everywhere() {
        // Dense, off-node sampling over the table and past its end, against statrs (the table's
        // source). The interpolation itself is good to ~3e-12; the bound is 1e-10 because statrs'
        // erfc is only good to ~5e-11 on [0.5, 2] (e.g. 4.795001222363e-1 at u = 0.5 against libm's
        // 4.795001221870e-1), and the table, being smooth, does not follow its wiggles. A
        // nearest-node table, or a linear one at this spacing (error ~Δu²/8 ≈ 2e-6), fails.
        let mut worst = (0.0f64, 0.0f64);
        for k in 0..=70_000 {
            let u = k as f64 * 1e-4 + 3.3e-7;
            let (e, g) = erfc_gauss(u);
            let (ee, ge) = (statrs::function::erf::erfc(u), (-u * u).exp());
            worst = (worst.0.max((e - ee).abs()), worst.1.max((g - ge).abs()));
            // relative accuracy where the force factor still matters (inside GADGET-2's cut-off)
            if u < 2.25 {
                assert!((e - ee).abs() < 1e-8 * ee, "u = {u}: erfc {e} vs {ee}");
            }
        }
        assert!(worst.0 < 1e-10 && worst.1 < 1e-11, "max abs errors {worst:?}");
        assert_eq!(erfc_gauss(0.0), (1.0, 1.0));
        assert_eq!(erfc_gauss(7.5), (statrs::function::erf::erfc(7.5), (-56.25f64).exp()));
    }

    #[test]
    fn short_range_split_is_consistent() {
        let rs = 0.7;
        // Force factor is minus the derivative of the potential factor times r, plus the potential
        // factor: −d/dr [erfc(r/2rs)/r] · r² = erfc + r/(rs√π) e^{−r²/4rs²}.
        for &r in &[0.05, 0.5, 1.4, 3.0] {
            let d = 1e-6;
            let psi = |x: f64| short_range_potential_factor(x, rs) / x;
            let want = -(psi(r + d) - psi(r - d)) / (2.0 * d) * r * r;
            assert!(rel(short_range_force_factor(r, rs), want) < 1e-7, "r={r}");
        }
        // Limits: 1 at r → 0; at GADGET-2's cut-off 4.5 rs the factor is erfc(2.25) + 2.25·2/√π
        // e^{−2.25²} = 0.017533 (the truncated share of a pair force there).
        assert!(rel(short_range_force_factor(1e-9, rs), 1.0) < 1e-8);
        assert!(
            rel(short_range_force_factor(4.5 * rs, rs), 0.017533) < 1e-4,
            "{}",
            short_range_force_factor(4.5 * rs, rs)
        );
        // The derivative functions are D-derivatives of ψ = erfc(r/2rs)(r²+ε²)^(−½).
        for &eps in &[0.0, 0.3] {
            for &r in &[0.2, 0.9, 2.5] {
                let f = |x: f64| short_range_radial_derivatives(x * x, eps, rs);
                let (g0, g1, g2, g3) = f(r);
                assert!(rel(g0, short_range_potential_factor(r, rs) / (r * r + eps * eps).sqrt()) < 1e-14);
                let d = 1e-5;
                assert!(rel((f(r + d).0 - f(r - d).0) / (2.0 * d) / r, g1) < 1e-7, "g1 eps={eps} r={r}");
                assert!(rel((f(r + d).1 - f(r - d).1) / (2.0 * d) / r, g2) < 1e-7, "g2 eps={eps} r={r}");
                assert!(rel((f(r + d).2 - f(r - d).2) / (2.0 * d) / r, g3) < 1e-6, "g3 eps={eps} r={r}");
            }
        }
        // Unsoftened monopole: g1 = −(short-range force factor)/r³.
        let r: f64 = 1.1;
        assert!(
            rel(short_range_radial_derivatives(r * r, 0.0, rs).1, -short_range_force_factor(r, rs) / r.powi(3)) < 1e-13
        );
    }
}
