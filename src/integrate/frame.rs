//! The frames of cosmological runs, in one place: how the SPH loops see the particles and which
//! share of the expansion is added analytically rather than estimated by SPH sums.
//!
//! Two expanding frames exist, and both hand the SPH loops *peculiar* velocities, with the
//! Hubble flow's share of every pair term added exactly:
//! - [`Comoving`] (periodic boxes, GADGET's way): the state is comoving positions x and momenta
//!   w = a v; the loops see physical positions a·x and peculiar velocities w/a.
//! - [`HubbleFlow`] (the paper's isolated sphere in physical coordinates): the state is physical
//!   positions r and full velocities v = H(t)(r − c) + v_pec; the loops see r and v − H(t)(r − c).
//!
//! Why: for v = H r the SPH estimate of ∇v is H·(Nᵀ) with N the kernel normalisation matrix
//! Σ_b (m_b/ρ_b) r_ab ⊗ ∇W, which is the identity only on a regular, fully sampled lattice. The
//! induction equation then gives dB/dt = H (Nᵀ − tr N)·B instead of −2HB: near the vacuum
//! surface of the gas sphere and wherever particles are disordered, a homologous expansion
//! created or destroyed field. Taken out of the sums, the Hubble flow contributes exactly
//! ∇·v = 3H (density and h prediction, ψ dilution), du/dt = −3(γ−1)H u (adiabatic cooling) and
//! dB/dt = −2HB (flux-frozen dilution: B a² constant); viscosity and the signal velocity see the
//! full pair velocity v_ab + H r_ab (see [`crate::sph::pair::hydro`]).

use crate::cosmology::Cosmology;
use crate::tree::Boundary;

/// Background of a comoving run (see the module docs of [`crate::integrate`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comoving {
    /// The Friedmann background.
    pub cosmo: Cosmology,
    /// H0 in inverse code time units.
    pub h0: f64,
    /// Comoving side of the periodic box (code length units).
    pub box_size: f64,
}

impl Comoving {
    /// Scale factor at cosmic time `t`.
    pub fn a(&self, t: f64) -> f64 {
        self.cosmo.a_of_age_h0(t * self.h0)
    }

    /// Hubble rate at scale factor `a` (inverse code time).
    pub fn hubble(&self, a: f64) -> f64 {
        self.h0 * self.cosmo.e(a)
    }

    /// Drift factor ∫ dt/a² between scale factors `a0` and `a1` (= ∫ da / (a³ H)).
    pub fn drift_factor(&self, a0: f64, a1: f64) -> f64 {
        crate::cosmology::simpson(|a| 1.0 / (a * a * a * self.hubble(a)), a0, a1, 16)
    }
}

/// Physical-frame expansion about a fixed centre (the paper's zoom sphere): the Hubble flow
/// H(t)(r − c) of the background is taken out of the SPH sums and added exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HubbleFlow {
    /// The Friedmann background.
    pub cosmo: Cosmology,
    /// H0 in inverse code time units.
    pub h0: f64,
    /// Expansion centre (physical, fixed).
    pub centre: [f64; 3],
}

impl HubbleFlow {
    /// Hubble rate H(t) at cosmic time `t` (inverse code time).
    pub fn hubble_at(&self, t: f64) -> f64 {
        self.h0 * self.cosmo.e(self.cosmo.a_of_age_h0(t * self.h0))
    }

    /// Peculiar velocities v − H (r − c) of `pos`, `vel` at Hubble rate `hubble`.
    pub fn peculiar(&self, pos: &[[f64; 3]], vel: &[[f64; 3]], hubble: f64) -> Vec<[f64; 3]> {
        let c = self.centre;
        pos.iter()
            .zip(vel)
            .map(|(r, v)| [v[0] - hubble * (r[0] - c[0]), v[1] - hubble * (r[1] - c[1]), v[2] - hubble * (r[2] - c[2])])
            .collect()
    }
}

/// What the SPH loops see: positions and velocities (None = the particles' own arrays), the
/// boundary, and the Hubble rate whose flow was taken out of the velocities (0 = none).
#[derive(Debug, Clone, Default)]
pub struct SphView {
    /// Physical gas positions, if they differ from the stored ones.
    pub pos: Option<Vec<[f64; 3]>>,
    /// Peculiar gas velocities, if they differ from the stored ones.
    pub vel: Option<Vec<[f64; 3]>>,
    /// Boundary of the physical positions (None = the integrator's own).
    pub boundary: Option<Boundary>,
    /// Hubble rate H of the flow taken out of `vel`.
    pub hubble: f64,
}
