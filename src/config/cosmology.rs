//! `[cosmology]`: the background universe.
use super::{above, at_least, range};
use serde::{Deserialize, Serialize};

/// Transfer function of the linear CDM power spectrum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TransferKind {
    /// Bardeen, Bond, Kaiser & Szalay (1986), shape Γ = Ω_m·hubble (the paper's spectrum).
    Bbks,
    /// Eisenstein & Hu (1998) no-wiggle fit.
    EisensteinHu,
}

crate::section! {
    /// The Friedmann background (paper: Einstein–de Sitter, H0 = 50 km/s/Mpc).
    pub struct CosmologyConfig("cosmology") {
        /// Matter density parameter Ω_m today.
        omega_m: f64 = 1.0, range(1e-4, 10.0);
        /// Cosmological-constant density parameter Ω_Λ today.
        omega_lambda: f64 = 0.0, range(-10.0, 10.0);
        /// Baryon density parameter Ω_b today (Sugiyama / Eisenstein-Hu transfer; gas temperature at z_init).
        omega_b: f64 = 0.05, range(0.0, 10.0);
        /// Dimensionless Hubble constant H0/(100 km/s/Mpc) (the paper's "H0", not the smoothing length).
        hubble: f64 = 0.5, range(0.01, 10.0);
        /// Starting redshift of cosmological runs.
        z_init: f64 = 15.0, range(0.0, 1e4);
        /// Final redshift of cosmological runs.
        z_final: f64 = 0.0, at_least(0.0);
        /// Power-spectrum normalisation sigma8 (COBE-normalised EdS CDM with H0 = 50: ~1.2, Bunn & White 1997).
        sigma8: f64 = 1.2, above(0.0);
        /// Primordial spectral index n.
        spectral_index: f64 = 1.0, range(0.0, 3.0);
        /// Transfer function: "bbks" (Bardeen et al. 1986, the paper's) or "eisenstein-hu" (1998, no-wiggle).
        transfer: TransferKind = TransferKind::Bbks;
        /// Apply the Sugiyama (1995) baryon correction to the BBKS shape parameter Gamma.
        sugiyama: bool = false;
        /// Isolated (physical-frame) runs: take the Hubble flow H(r − c) out of the SPH sums and add its share exactly (false: the sums see the full velocity, which breaks flux freezing where particles are disordered or near the sphere's surface).
        exact_hubble_flow: bool = true;
    }
}
