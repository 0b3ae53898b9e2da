//! SPH hydrodynamics (paper section 2.2): density and smoothing lengths (eq. 3), momentum (eq. 6)
//! and internal energy (eq. 7) with the Monaghan–Gingold (1983) / Monaghan (1989) artificial
//! viscosity and the Balsara (1995) switch.
//!
//! Structure (SWIFT-like hooks): the physics of one pair lives in [`pair`] as small pure
//! functions; the two loops over neighbours live in [`density`] (the gather loop: h, ρ, Ω, ∇·v,
//! ∇×v) and [`force`] (the gather–scatter loop: dv/dt, du/dt, signal velocity); other physics
//! (MHD) adds its pair terms through the traits of [`hooks`], without this module naming it.
//!
//! **The paper's configuration** (the default, `[sph]` with default keys): B2 (cubic) spline,
//! symmetrised kernel W_ab = ½[W(r_ab, h_a) + W(r_ab, h_b)], α = 1, β = 2, Balsara switch on,
//! no artificial conductivity, neighbour number 64 (50–80) in 3D.
//!
//! Energy equation: the paper prints `P_b/ρ_b²` in eq. (7); we use the thermodynamically
//! consistent `P_a/ρ_a²` (du = P/ρ² dρ, Hernquist & Katz 1989), which — like the printed form —
//! conserves total energy exactly with eq. (6). Eq. (6) is used with its minus sign
//! (dv_a/dt = −Σ_b …), which the printed equation omits.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

pub mod density;
pub mod force;
pub mod ghosts;
pub mod hooks;
pub mod pair;

use crate::config::SphConfig;
use crate::kernel::{equivalent_neighbours, Kernel};

/// The SPH scheme's parameters, resolved once from the configuration for a given dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphParams {
    /// Kernel (shape + dimension).
    pub kernel: Kernel,
    /// Adiabatic index γ.
    pub gamma: f64,
    /// Form of the artificial viscosity.
    pub viscosity: crate::config::ViscosityForm,
    /// Viscosity α.
    pub alpha: f64,
    /// Viscosity β.
    pub beta: f64,
    /// Balsara switch on.
    pub balsara: bool,
    /// Grad-h formulation instead of the symmetrised kernel.
    pub grad_h: bool,
    /// Artificial conductivity α_u (0 = off).
    pub conductivity: f64,
    /// Target kernel-weighted neighbour number in this dimension.
    pub n_target: f64,
    /// Tolerance on the neighbour number.
    pub n_tolerance: f64,
    /// Minimum h.
    pub h_min: f64,
    /// Minimum u.
    pub u_min: f64,
}

impl SphParams {
    /// Resolve `[sph]` for a `dim`-dimensional problem: `n_neighbours` in 3D, `n_neighbours_1d`
    /// in 1D, `n_neighbours_2d` in 2D (or, when that is 0, the 3D number mapped to the same
    /// 2h/Δx, see [`equivalent_neighbours`]).
    pub fn from_config(c: &SphConfig, dim: usize) -> Self {
        Self {
            kernel: Kernel::new(c.kernel, dim),
            gamma: c.gamma,
            viscosity: c.viscosity,
            alpha: c.alpha,
            beta: c.beta,
            balsara: c.balsara,
            grad_h: c.grad_h,
            conductivity: c.conductivity,
            n_target: match dim {
                1 => c.n_neighbours_1d,
                2 if c.n_neighbours_2d > 0.0 => c.n_neighbours_2d,
                _ => equivalent_neighbours(c.n_neighbours, dim),
            },
            n_tolerance: c.n_neighbours_tolerance,
            h_min: c.h_min,
            u_min: c.u_min,
        }
    }

    /// Human-readable name of the scheme, printed at start-up.
    pub fn describe(&self) -> String {
        format!(
            "SPH: {:?} kernel {}D, {}, Monaghan viscosity α={} β={}{}{}, N_ngb={:.2}",
            self.kernel.kind,
            self.kernel.dim,
            if self.grad_h { "grad-h" } else { "symmetrised kernel (paper)" },
            self.alpha,
            self.beta,
            if self.balsara { " + Balsara" } else { "" },
            if self.conductivity > 0.0 { format!(", conductivity α_u={}", self.conductivity) } else { String::new() },
            self.n_target
        )
    }
}

/// Ideal-gas pressure P = (γ−1) u ρ.
#[inline]
pub fn pressure(gamma: f64, u: f64, rho: f64) -> f64 {
    (gamma - 1.0) * u * rho
}

/// Adiabatic sound speed c = sqrt(γ P/ρ) = sqrt(γ(γ−1)u).
#[inline]
pub fn sound_speed(gamma: f64, u: f64) -> f64 {
    (gamma * (gamma - 1.0) * u.max(0.0)).sqrt()
}

/// Balsara (1995) factor f = |∇·v| / (|∇·v| + |∇×v| + 10⁻⁴ c/h).
#[inline]
pub fn balsara_factor(div_v: f64, curl_v: f64, c: f64, h: f64) -> f64 {
    let d = div_v.abs();
    let den = d + curl_v.abs() + 1e-4 * c / h;
    if den > 0.0 {
        d / den
    } else {
        1.0
    }
}

/// Per-particle state the force loop needs, for every gas particle (neighbours included).
#[derive(Debug, Clone, Default)]
pub struct GasState {
    /// Pressure.
    pub p: Vec<f64>,
    /// Signal (wave) speed: the sound speed for hydro; MHD puts the fast magnetosonic speed here.
    pub c: Vec<f64>,
    /// Viscosity-switch factor (Balsara, or 1).
    pub f_visc: Vec<f64>,
}

impl GasState {
    /// Equation of state and switch for every gas particle from u, ρ, h, ∇·v, ∇×v.
    pub fn compute(par: &SphParams, u: &[f64], rho: &[f64], h: &[f64], div_v: &[f64], curl_v: &[f64]) -> Self {
        let mut s = Self::default();
        s.update(par, u, rho, h, div_v, curl_v);
        s
    }

    /// [`GasState::compute`] into the existing arrays (no second copy alive during a step).
    pub fn update(&mut self, par: &SphParams, u: &[f64], rho: &[f64], h: &[f64], div_v: &[f64], curl_v: &[f64]) {
        let n = u.len();
        self.p.resize(n, 0.0);
        self.c.resize(n, 0.0);
        self.f_visc.resize(n, 1.0);
        for i in 0..n {
            self.p[i] = pressure(par.gamma, u[i], rho[i]);
            self.c[i] = sound_speed(par.gamma, u[i]);
            self.f_visc[i] = if par.balsara { balsara_factor(div_v[i], curl_v[i], self.c[i], h[i]) } else { 1.0 };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eos_and_balsara() {
        assert!((pressure(1.4, 2.5, 1.0) - 1.0).abs() < 1e-15);
        assert!((sound_speed(1.4, 2.5) - 1.4f64.sqrt()).abs() < 1e-15);
        // pure compression: f → 1; pure shear: f → 0
        assert!(balsara_factor(-10.0, 0.0, 1.0, 1.0) > 0.9999);
        assert!(balsara_factor(0.0, 10.0, 1.0, 1.0) < 1e-12);
        assert!((balsara_factor(-1.0, 1.0, 0.0, 1.0) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn params_from_default_config_are_the_papers() {
        let p = SphParams::from_config(&SphConfig::default(), 3);
        assert_eq!((p.alpha, p.beta, p.balsara, p.grad_h, p.conductivity), (1.0, 2.0, true, false, 0.0));
        assert!(p.n_target >= 50.0 && p.n_target <= 80.0);
    }
}
