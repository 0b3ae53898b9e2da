//! `[sph]`: the SPH scheme (paper section 2.2). Defaults are the paper's configuration.
use super::{above, at_least, range};
use serde::{Deserialize, Serialize};

/// SPH kernel shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// B2 spline (cubic M4, Monaghan 1985), support 2h: the paper's kernel.
    CubicSpline,
    /// Wendland C2, support 2h.
    WendlandC2,
    /// Wendland C4, support 2h.
    WendlandC4,
}

/// Form of the artificial viscosity.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ViscosityForm {
    /// Π = (−α c̄ μ + β μ²)/ρ̄ with μ = h̄ v·r/(r² + 0.01h̄²) (Monaghan 1989): the paper's form.
    Monaghan,
    /// Π = −(α/2) v_sig w/ρ̄, w = v·r̂, v_sig = c_a + c_b − 3w (Monaghan 1997): GADGET-2's form; β unused.
    SignalVelocity,
}

crate::section! {
    /// SPH hydrodynamics.
    pub struct SphConfig("sph") {
        /// Kernel: "cubic-spline" (paper), "wendland-c2" or "wendland-c4".
        kernel: KernelKind = KernelKind::CubicSpline;
        /// Adiabatic index γ of the ideal gas P = (γ−1)uρ.
        gamma: f64 = 5.0 / 3.0, range(1.0001, 10.0);
        /// Target neighbour number in 3D (paper: 50–80).
        n_neighbours: f64 = 64.0, range(8.0, 1000.0);
        /// Target neighbour number in 1D, 2·2h/Δx (4 = h is the particle spacing: the cubic spline's lattice sum is exact).
        n_neighbours_1d: f64 = 4.0, range(2.0, 100.0);
        /// Target neighbour number in 2D, π(2h/Δx)² (0 = the 2h/Δx of n_neighbours in 3D, i.e. 19.3; that suppresses Kelvin–Helmholtz growth).
        n_neighbours_2d: f64 = 32.0, range(0.0, 1000.0);
        /// Allowed deviation of the kernel-weighted neighbour number V_d (2h)^d ρ/m from its target.
        n_neighbours_tolerance: f64 = 0.01, above(0.0);
        /// Artificial viscosity: "monaghan" (paper) or "signal-velocity" (GADGET-2's ArtBulkViscConst form).
        viscosity: ViscosityForm = ViscosityForm::Monaghan;
        /// Artificial-viscosity bulk coefficient α (Monaghan & Gingold 1983).
        alpha: f64 = 1.0, range(0.0, 10.0);
        /// Artificial-viscosity von Neumann–Richtmyer coefficient β (Monaghan 1989).
        beta: f64 = 2.0, range(0.0, 20.0);
        /// Balsara (1995) shear switch on the viscosity.
        balsara: bool = true;
        /// Grad-h formulation (Springel & Hernquist 2002) instead of the paper's symmetrised kernel.
        grad_h: bool = false;
        /// Artificial-conductivity coefficient α_u (Price 2008); 0 = off (paper).
        conductivity: f64 = 0.0, range(0.0, 10.0);
        /// Minimum smoothing length in code units (0 = none).
        h_min: f64 = 0.0, at_least(0.0);
        /// Minimum kernel support 2h as a fraction of the gas softening's spline support 2.8 ε (GADGET-2's MinGasHsmlFractional; 0 = none); comoving like ε in comoving runs.
        h_min_softening: f64 = 0.0, range(0.0, 10.0);
        /// Minimum internal energy in code units (floor, 0 = none).
        u_min: f64 = 0.0, at_least(0.0);
    }
}
