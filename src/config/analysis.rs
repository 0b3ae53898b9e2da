//! `[analysis]`: synthetic observations made from snapshots.
use super::{above, range};

crate::section! {
    /// Analysis and synthetic observations.
    pub struct AnalysisConfig("analysis") {
        /// Run the analysis on every snapshot during `run`.
        on_the_fly: bool = false;
        /// Hydrogen mass fraction X of the fully ionised gas.
        hydrogen_fraction: f64 = 0.76, range(0.0, 1.0);
        /// Pixels per side of RM and X-ray maps.
        pixels: usize = 256, range(8, 16384);
        /// Number of random beams for RM statistics (paper: 10⁴).
        n_beams: usize = 10000, range(1, 10_000_000);
        /// Friends-of-friends linking length in units of the mean interparticle spacing.
        fof_linking_length: f64 = 0.2, above(0.0);
        /// Gaussian beam FWHM for synthetic RM measurements [physical kpc].
        beam_fwhm_kpc: f64 = 10.0, above(0.0);
        /// Relativistic-electron fraction n_rel/n_e for the synchrotron / inverse-Compton check.
        relativistic_fraction: f64 = 1e-4, above(0.0);
        /// Measurements per radial bin of |RM| profiles (paper: 15).
        profile_bin_size: usize = 15, range(1, 100_000);
        /// Largest fraction of the main halo's M200 in boundary particles before `run`/`analyse` warn (zoom cleanliness).
        max_boundary_frac: f64 = 0.01, range(0.0, 1.0);
    }
}
