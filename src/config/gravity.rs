//! `[gravity]`: self-gravity (paper section 2.1, eq. 2).
use super::{at_least, range};
pub use crate::gravity::kernel::SofteningKernel;
use serde::{Deserialize, Serialize};

/// Gravity solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Solver {
    /// No self-gravity.
    None,
    /// Direct summation of eq. (2) (the paper's GRAPE), O(N²).
    Direct,
    /// Octree with multipoles, error-controlled.
    Tree,
    /// Periodic TreePM (GADGET-2): FFT mesh for the long range, tree for the short range.
    Treepm,
}

/// Tree node-opening criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Opening {
    /// GADGET-2 relative criterion G M/r² (l/r)² ≤ α |a_old| (first force: Barnes–Hut θ).
    Relative,
    /// Geometric Barnes–Hut criterion l/r ≤ θ.
    Geometric,
}

/// Softening of the boundary particles (type 2) of a zoom.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoundarySoftening {
    /// "mass-scaled" for generated zoom / demo ICs, "fixed" for everything else (e.g. GADGET disks).
    Auto,
    /// `softening_boundary` for every boundary particle.
    Fixed,
    /// ε = softening_dm × (m / m_dm)^(1/3), m_dm the lightest dark-matter mass (GADGET-4's
    /// INDIVIDUAL_GRAVITY_SOFTENING): each shell at the high-resolution "density" m/ε³.
    MassScaled,
}

crate::section! {
    /// Self-gravity.
    pub struct GravityConfig("gravity") {
        /// Solver: "tree", "direct", "treepm" (periodic box) or "none".
        solver: Solver = Solver::Tree;
        /// Tree opening criterion: "relative" (GADGET-2) or "geometric" (Barnes–Hut θ).
        opening: Opening = Opening::Relative;
        /// Tree opening: relative force-error tolerance α (GADGET-2's ErrTolForceAcc).
        err_tol_force_acc: f64 = 0.005, range(1e-6, 1.0);
        /// Barnes–Hut opening angle θ (geometric criterion, and the first force of the relative one).
        theta: f64 = 0.5, range(0.01, 1.5);
        /// Softened pair force: "plummer" (paper eq. 2) or "spline" (GADGET-2, h = 2.8 ε).
        softening_kernel: SofteningKernel = SofteningKernel::Plummer;
        /// Plummer softening ε of gas particles (code length units).
        softening_gas: f64 = 10.0, at_least(0.0);
        /// Plummer softening ε of dark-matter particles (code length units).
        softening_dm: f64 = 10.0, at_least(0.0);
        /// Plummer softening ε of boundary particles (code length units).
        softening_boundary: f64 = 30.0, at_least(0.0);
        /// Scale ε ∝ m^(1/3): each particle gets its type's ε × (m / lightest mass of that type)^(1/3).
        softening_mass_scaling: bool = false;
        /// Boundary softening: "auto" (mass-scaled for zoom/demo ICs), "mass-scaled" (softening_dm × (m/m_dm)^(1/3)) or "fixed".
        boundary_softening: BoundarySoftening = BoundarySoftening::Auto;
        /// Tree: most particles in a leaf node.
        leaf_size: usize = 8, range(1, 256);
        /// TreePM: side of the periodic box, comoving, code length units (kpc, not kpc/h); 0 = from the IC file.
        box_size: f64 = 0.0, at_least(0.0);
        /// TreePM: mesh points per side of the FFT mesh (even; GADGET-2's PMGRID).
        pm_grid: usize = 128, range(8, 2048);
        /// TreePM: split scale r_s in mesh cells (GADGET-2's ASMTH).
        asmth: f64 = 1.25, range(0.5, 8.0);
        /// TreePM: short-range cut-off in units of r_s (GADGET-2's RCUT).
        rcut: f64 = 4.5, range(2.0, 10.0);
        /// Treat the gas particles of the initial conditions as collisionless (a pure N-body run of a hydro IC).
        collisionless_gas: bool = false;
        /// TreePM: re-solve the mesh when at least this fraction of the particles is active (0 = every force call).
        pm_min_active: f64 = 0.1, range(0.0, 1.0);
        /// Tree: rebuild after this fraction of N force evaluations, else refresh moments only (0 = always rebuild).
        tree_rebuild_fraction: f64 = 0.1, range(0.0, 10.0);
    }
}
