//! Friedmann background, linear growth factor and the linear power spectrum ([`power`]).
//!
//! The background holds pressureless matter, a cosmological constant and curvature
//! (Ω_k = 1 − Ω_m − Ω_Λ); radiation is neglected (it matters at the 10⁻³ level only above
//! z ≈ 100). Everything is computed in units of the Hubble time 1/H0 and converted to code units
//! through [`UnitSystem::hubble_code`], so the dimensionless Hubble constant (`hubble`, the
//! paper's "H0 in units of 100 km/s/Mpc") appears in exactly one place.
//!
//! - expansion rate E(a) = H(a)/H0 = sqrt(Ω_m a⁻³ + Ω_k a⁻² + Ω_Λ)
//! - age H0 t(a) = ∫₀ᵃ da'/(a' E(a')), inverted by Newton iteration for a(t)
//! - linear growth (Heath 1977) D(a) ∝ E(a) ∫₀ᵃ da'/(a'E(a'))³, exact for matter + Λ + curvature;
//!   [`Cosmology::growth_eds_norm`] is normalised to D → a at early times (D = a in EdS),
//!   [`Cosmology::growth`] to D(1) = 1
//! - growth rate f = dln D/dln a = dln E/dln a + 5Ω_m/(2 a² E² D_a) with D_a the early-time
//!   normalised growth factor.

pub mod power;

use crate::config::CosmologyConfig;
use crate::units::UnitSystem;

/// A Friedmann–Lemaître background of matter, Λ and curvature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cosmology {
    /// Matter density parameter today.
    pub omega_m: f64,
    /// Cosmological-constant density parameter today.
    pub omega_lambda: f64,
    /// Dimensionless Hubble constant H0/(100 km/s/Mpc).
    pub hubble: f64,
}

/// Number of Simpson intervals of the background integrals (integrands are smooth after the
/// substitution a = s², so this is accurate to ~1e-13).
const N_SIMPSON: usize = 2048;

/// Composite Simpson rule of `f` over [lo, hi] with `n` (even) intervals.
pub fn simpson(f: impl Fn(f64) -> f64, lo: f64, hi: f64, n: usize) -> f64 {
    let n = n + n % 2;
    let dx = (hi - lo) / n as f64;
    let mut s = f(lo) + f(hi);
    for i in 1..n {
        let w = if i % 2 == 1 { 4.0 } else { 2.0 };
        s += w * f(lo + i as f64 * dx);
    }
    s * dx / 3.0
}

impl Cosmology {
    /// A background; errors name the offending parameter. The universe must be expanding at every
    /// a ≤ 1 (E² > 0), which rules out bouncing models.
    pub fn new(omega_m: f64, omega_lambda: f64, hubble: f64) -> anyhow::Result<Self> {
        if !(omega_m > 0.0 && omega_m.is_finite()) {
            anyhow::bail!("cosmology.omega_m = {omega_m}: must be finite and > 0");
        }
        if !omega_lambda.is_finite() {
            anyhow::bail!("cosmology.omega_lambda = {omega_lambda}: must be finite");
        }
        if !(hubble > 0.0 && hubble.is_finite()) {
            anyhow::bail!("cosmology.hubble = {hubble}: must be finite and > 0");
        }
        let c = Self { omega_m, omega_lambda, hubble };
        // E²(a) a³ = Ω_m + Ω_k a + Ω_Λ a³ must stay positive on (0, 1].
        let min = (1..=1000).map(|i| c.e2_a3(i as f64 / 1000.0)).fold(f64::INFINITY, f64::min);
        if min <= 0.0 {
            anyhow::bail!(
                "cosmology.omega_lambda = {omega_lambda} with cosmology.omega_m = {omega_m}: the universe is not \
                 expanding at all a <= 1 (bounce); choose omega_lambda below the bounce limit"
            );
        }
        Ok(c)
    }

    /// The background of a `[cosmology]` section.
    pub fn from_config(cfg: &CosmologyConfig) -> anyhow::Result<Self> {
        Self::new(cfg.omega_m, cfg.omega_lambda, cfg.hubble)
    }

    /// Einstein–de Sitter with the given dimensionless Hubble constant (the paper: 0.5).
    pub fn eds(hubble: f64) -> Self {
        Self { omega_m: 1.0, omega_lambda: 0.0, hubble }
    }

    /// Curvature density parameter Ω_k = 1 − Ω_m − Ω_Λ.
    pub fn omega_k(&self) -> f64 {
        1.0 - self.omega_m - self.omega_lambda
    }

    fn e2_a3(&self, a: f64) -> f64 {
        self.omega_m + self.omega_k() * a + self.omega_lambda * a * a * a
    }

    /// E(a) = H(a)/H0.
    pub fn e(&self, a: f64) -> f64 {
        (self.e2_a3(a) / (a * a * a)).sqrt()
    }

    /// dln E / dln a.
    pub fn dlne_dlna(&self, a: f64) -> f64 {
        let e2 = self.e2_a3(a) / (a * a * a);
        (-3.0 * self.omega_m / (a * a * a) - 2.0 * self.omega_k() / (a * a)) / (2.0 * e2)
    }

    /// Ω_m(a) = Ω_m a⁻³ / E².
    pub fn omega_m_at(&self, a: f64) -> f64 {
        self.omega_m / self.e2_a3(a)
    }

    /// H0 in inverse code time units.
    pub fn h0_code(&self, units: &UnitSystem) -> f64 {
        units.hubble_code(self.hubble)
    }

    /// Hubble rate H(a) in inverse code time units.
    pub fn hubble_rate(&self, a: f64, units: &UnitSystem) -> f64 {
        self.h0_code(units) * self.e(a)
    }

    /// Critical density 3H(z)²/(8πG) at redshift z in code units (physical).
    pub fn rho_crit(&self, z: f64, units: &UnitSystem) -> f64 {
        units.critical_density(self.hubble_rate(1.0 / (1.0 + z), units))
    }

    /// Mean matter density today, Ω_m ρ_crit,0, in code units; it is also the mean *comoving*
    /// matter density at any epoch (physical: this × (1+z)³).
    pub fn rho_mean_matter0(&self, units: &UnitSystem) -> f64 {
        self.omega_m * self.rho_crit(0.0, units)
    }

    /// Age H0·t(a) in units of the Hubble time.
    pub fn age_h0(&self, a: f64) -> f64 {
        // a = s²: da/(aE) = 2 s² ds / sqrt(Ω_m + Ω_k s² + Ω_Λ s⁶).
        simpson(|s| 2.0 * s * s / self.e2_a3(s * s).sqrt(), 0.0, a.sqrt(), N_SIMPSON)
    }

    /// Cosmic time t(a) in code units.
    pub fn time(&self, a: f64, units: &UnitSystem) -> f64 {
        self.age_h0(a) / self.h0_code(units)
    }

    /// Expansion factor at H0·t = `tau` (inverse of [`Self::age_h0`] on the expanding branch).
    pub fn a_of_age_h0(&self, tau: f64) -> f64 {
        // Newton on t(a) − τ with dt/da = 1/(aE), bracketed by bisection.
        let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
        while self.age_h0(hi) < tau && hi < 1e6 {
            lo = hi;
            hi *= 2.0;
        }
        let mut a = 0.5 * (lo + hi);
        for _ in 0..200 {
            let g = self.age_h0(a) - tau;
            if g > 0.0 {
                hi = a;
            } else {
                lo = a;
            }
            let mut next = a - g * a * self.e(a);
            if !(next > lo && next < hi) {
                next = 0.5 * (lo + hi);
            }
            if (next - a).abs() <= 1e-15 * a {
                return next;
            }
            a = next;
        }
        a
    }

    /// Expansion factor at cosmic time `t` in code units.
    pub fn a_of_time(&self, t: f64, units: &UnitSystem) -> f64 {
        self.a_of_age_h0(t * self.h0_code(units))
    }

    /// Linear growth factor normalised to D → a as a → 0 (so D = a exactly in EdS).
    pub fn growth_eds_norm(&self, a: f64) -> f64 {
        // ∫₀ᵃ da'/(a'E)³ with a' = s²: 2 s⁴ / (Ω_m + Ω_k s² + Ω_Λ s⁶)^{3/2} ds.
        let i = simpson(|s| 2.0 * s.powi(4) / self.e2_a3(s * s).powf(1.5), 0.0, a.sqrt(), N_SIMPSON);
        2.5 * self.omega_m * self.e(a) * i
    }

    /// Linear growth factor normalised to D(1) = 1.
    pub fn growth(&self, a: f64) -> f64 {
        self.growth_eds_norm(a) / self.growth_eds_norm(1.0)
    }

    /// Linear growth rate f = dln D / dln a.
    pub fn growth_rate(&self, a: f64) -> f64 {
        let e2 = self.e2_a3(a) / (a * a * a);
        self.dlne_dlna(a) + 2.5 * self.omega_m / (a * a * e2 * self.growth_eds_norm(a))
    }
}

#[cfg(test)]
mod tests {
    // The closed forms, the inverse age, the growth against an ODE and the EdS units checks are
    // in tests/cosmology.rs (whose rows make the background-cosmology table of docs/validation/ic.md).
    use super::*;

    #[test]
    fn bad_parameters_are_rejected_by_name() {
        let msg = Cosmology::new(0.0, 0.0, 0.5).unwrap_err().to_string();
        assert!(msg.contains("cosmology.omega_m = 0"), "{msg}");
        let msg = Cosmology::new(0.1, 3.0, 0.5).unwrap_err().to_string();
        assert!(msg.contains("cosmology.omega_lambda"), "{msg}");
        assert!(Cosmology::new(1.0, 0.0, -1.0).is_err());
    }
}
