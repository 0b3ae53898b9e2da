//! SPMHD plugged into the SPH loops through [`crate::sph::hooks`]: the SPH ∇·B in the density
//! loop ([`DivB`]) and the induction equation, magnetic force, cleaning and resistivity in the
//! force loop ([`MhdForce`]). The SPH code never names MHD; the caller picks these hooks once.

use super::pair::{self, Vec3};
use super::MhdParams;
use crate::sph::hooks::{DensityHook, ForceHook};
use crate::sph::pair::{PairGeometry, Side};

/// SPH ∇·B of every particle, (1/ρ_a) Σ_b m_b (B_b − B_a)·∇_aW(h_a), in the density loop.
#[derive(Debug, Clone, Copy)]
pub struct DivB<'a> {
    /// Magnetic field per gas particle.
    pub b: &'a [Vec3],
}

impl DensityHook for DivB<'_> {
    type Sum = f64;
    const ACTIVE: bool = true;

    #[inline]
    fn pair(&self, sum: &mut f64, a: usize, b: usize, m_b: f64, grad_a: [f64; 3]) {
        *sum += pair::div_b(m_b, 1.0, self.b[a], self.b[b], grad_a);
    }

    #[inline]
    fn finish(&self, sum: f64, rho: f64) -> f64 {
        if rho > 0.0 {
            sum / rho
        } else {
            0.0
        }
    }
}

/// Per-particle MHD sums of the force loop.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct MhdSum {
    /// dB/dt (induction, cleaning, resistivity).
    pub db_dt: Vec3,
    /// ∇·B conjugate to the cleaning's ∇ψ (0 without cleaning).
    pub div_b: f64,
}

impl crate::parallel::Pack for MhdSum {
    fn pack(&self, out: &mut Vec<f64>) {
        self.db_dt.pack(out);
        self.div_b.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        MhdSum { db_dt: Vec3::unpack(w), div_b: f64::unpack(w) }
    }
}

/// The MHD pair terms of the force loop ([`MhdParams::pair`]) with the field and ψ̃ they read.
#[derive(Debug, Clone, Copy)]
pub struct MhdForce<'a> {
    /// The scheme.
    pub par: &'a MhdParams,
    /// Magnetic field per gas particle.
    pub b: &'a [Vec3],
    /// Stored ψ̃ = ψ/c_h per gas particle (read only with cleaning).
    pub psi: &'a [f64],
}

impl ForceHook for MhdForce<'_> {
    type Sum = MhdSum;
    const ACTIVE: bool = true;

    #[inline]
    fn pair(
        &self,
        sum: &mut MhdSum,
        a: usize,
        b: usize,
        sa: &Side,
        sb: &Side,
        g: &PairGeometry,
        grad_h: bool,
        vsig: f64,
    ) -> ([f64; 3], f64) {
        let psi = if self.par.cleaning_sigma.is_some() { (self.psi[a], self.psi[b]) } else { (0.0, 0.0) };
        let t = self.par.pair(sa, sb, self.b[a], self.b[b], psi, g, grad_h, vsig);
        for c in 0..3 {
            sum.db_dt[c] += t.db[c];
        }
        sum.div_b += t.div_b;
        (t.dv, t.du)
    }
}
