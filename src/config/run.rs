//! `[run]`: what is simulated and for how long.
use super::{above, at_least, range};
use serde::{Deserialize, Serialize};

/// Internal unit system of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Units {
    /// Physical kpc, 10¹⁰ M☉, km/s (G ≈ 43009); the cosmological runs.
    KpcMsunKms,
    /// G = 1, all units 1: the standard test problems.
    Dimensionless,
}

crate::section! {
    /// What is simulated and for how long.
    pub struct RunConfig("run") {
        /// Name of the run, written into snapshots and logs.
        name: String = "demo-cluster".to_string();
        /// Internal units: "kpc-msun-kms" (physical kpc, 1e10 Msun, km/s) or "dimensionless" (G = 1).
        units: Units = Units::KpcMsunKms;
        /// Number of spatial dimensions (1, 2 or 3); 1D/2D are for test problems.
        dim: usize = 3, range(1, 3);
        /// Start time in code units (non-cosmological runs; cosmological runs start at cosmology.z_init).
        t_begin: f64 = 0.0, at_least(0.0);
        /// End time in code units (non-cosmological runs; cosmological runs end at cosmology.z_final).
        t_end: f64 = 1.0, above(0.0);
        /// Integrate in an expanding background (true) or in plain Newtonian time (false).
        cosmological: bool = true;
        /// Random seed for everything stochastic (ICs, beams); same seed, same result.
        seed: u64 = 1999;
        /// Worker threads; 0 uses every core.
        threads: usize = 0, range(0, 4096);
        /// Stop after this many steps of the whole run, restarts included, with a checkpoint (0 = no limit).
        max_steps: u64 = 0;
        /// With several MPI ranks, cut the particles among them (each rank holds and advances its domain's; with the tree solver, TreePM or no gravity) rather than replicate them on every rank (stage 1). Both give the one-rank bits.
        domains: bool = true;
    }
}
