//! How other physics adds its own pair terms to the SPH loops without the SPH code naming it
//! (SWIFT-style hooks): the density loop and the force loop are generic over a hook, chosen once
//! by the caller, so that pure hydro pays nothing for MHD and no option is matched per pair.
//!
//! A hook owns whatever per-particle arrays it reads (the MHD field, ψ) and accumulates its own
//! per-particle sum next to the hydro sums. [`NoHook`] is pure hydrodynamics; `crate::mhd`
//! implements both traits for SPMHD (`mhd::hooks`). Across MPI domains ([`super::ghosts`]) a
//! hook's per-particle inputs travel with the ghosts through [`Travels`].

use super::pair::{PairGeometry, Side};

/// Extra per-pair sums of the density loop (gather over 2h_a with the kernel of h_a).
pub trait DensityHook: Sync {
    /// What is accumulated per particle (e.g. the SPH ∇·B).
    type Sum: Copy + Default + Send + Sync + std::fmt::Debug + PartialEq + crate::parallel::Pack;

    /// Whether the hook does anything (lets the loop skip the kernel gradient when it does not).
    const ACTIVE: bool;

    /// Add neighbour `b` of particle `a` (gas indices) to `sum`, given m_b and ∇_aW(r_ab, h_a).
    fn pair(&self, sum: &mut Self::Sum, a: usize, b: usize, m_b: f64, grad_a: [f64; 3]);

    /// The finished sum once ρ_a is known.
    fn finish(&self, sum: Self::Sum, rho: f64) -> Self::Sum;
}

/// Extra per-pair terms of the force loop (gather–scatter over max(2h_a, 2h_b)).
pub trait ForceHook: Sync {
    /// What is accumulated per particle besides dv/dt and du/dt (e.g. dB/dt).
    type Sum: Clone + Default + Send + std::fmt::Debug + PartialEq + crate::parallel::Pack;

    /// Whether the hook does anything (pure hydro adds no zeros per pair).
    const ACTIVE: bool;

    /// The pair (a, b) with the hydro loop's sides, geometry and pair signal velocity `vsig`:
    /// adds the hook's own rates to `sum` and returns its contribution to (dv_a/dt, du_a/dt).
    #[allow(clippy::too_many_arguments)]
    fn pair(
        &self,
        sum: &mut Self::Sum,
        a: usize,
        b: usize,
        sa: &Side,
        sb: &Side,
        g: &PairGeometry,
        grad_h: bool,
        vsig: f64,
    ) -> ([f64; 3], f64);
}

/// A hook whose per-particle inputs can travel with ghost particles (`sph::ghosts`): a rank sends
/// [`Travels::row`] of each particle another rank needs, and runs the loop with
/// [`Travels::extended`], the same hook over its own particles followed by the ghosts received.
pub trait Travels {
    /// One particle's inputs (e.g. B, or B and ψ̃).
    type Row: crate::parallel::Pack + Clone;
    /// The hook over own particles then ghosts (the same scheme on arrays it owns).
    type Extended;
    /// The inputs of particle `i`.
    fn row(&self, i: usize) -> Self::Row;
    /// This hook's arrays followed by `ghosts`, in the order the ghosts are indexed after the
    /// rank's own particles.
    fn extended(&self, ghosts: Vec<Self::Row>) -> Self::Extended;
}

/// Pure hydrodynamics: no extra terms.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoHook;

impl DensityHook for NoHook {
    type Sum = ();
    const ACTIVE: bool = false;
    #[inline(always)]
    fn pair(&self, _: &mut (), _: usize, _: usize, _: f64, _: [f64; 3]) {}
    #[inline(always)]
    fn finish(&self, _: (), _: f64) {}
}

impl ForceHook for NoHook {
    type Sum = ();
    const ACTIVE: bool = false;
    #[inline(always)]
    fn pair(
        &self,
        _: &mut (),
        _: usize,
        _: usize,
        _: &Side,
        _: &Side,
        _: &PairGeometry,
        _: bool,
        _: f64,
    ) -> ([f64; 3], f64) {
        ([0.0; 3], 0.0)
    }
}

impl Travels for NoHook {
    type Row = ();
    type Extended = NoHook;
    #[inline(always)]
    fn row(&self, _: usize) {}
    fn extended(&self, _: Vec<()>) -> NoHook {
        NoHook
    }
}
