//! Per-particle physical gas quantities (CGS / µG) from a `Particles` store in code units.

use crate::particles::Particles;
use crate::units::{self, cgs, UnitSystem};

/// Physical gas properties of every gas particle, in the units observers use.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GasPhysics {
    /// Positions (code length, physical kpc in cluster units).
    pub pos: Vec<[f64; 3]>,
    /// Smoothing lengths (code length; support 2h).
    pub h: Vec<f64>,
    /// Particle volumes m/ρ (code length³).
    pub vol: Vec<f64>,
    /// Mass (code mass).
    pub mass: Vec<f64>,
    /// Electron density [cm⁻³].
    pub n_e: Vec<f64>,
    /// Temperature [K].
    pub temp: Vec<f64>,
    /// Magnetic field [µG].
    pub b_ug: Vec<[f64; 3]>,
    /// Density [g cm⁻³].
    pub rho_cgs: Vec<f64>,
    /// One code length in kpc.
    pub length_kpc: f64,
}

/// Gas quantities for hydrogen mass fraction `x` and adiabatic index `gamma`.
/// Particles with ρ ≤ 0 get zero volume (they carry nothing into maps).
pub fn gas_physics(p: &Particles, units: &UnitSystem, x: f64, gamma: f64) -> GasPhysics {
    let n = p.n_gas();
    let mu = units::mu_ionised(x);
    let bg = units.magnetic_gauss() * 1e6;
    let mut g = GasPhysics { length_kpc: units.length_cm / cgs::KPC, ..Default::default() };
    for i in 0..n {
        let rho = p.gas.rho[i];
        let rho_cgs = rho * units.density_cgs();
        g.pos.push(p.pos[i]);
        g.h.push(p.gas.h[i]);
        g.mass.push(p.mass[i]);
        g.vol.push(if rho > 0.0 { p.mass[i] / rho } else { 0.0 });
        g.rho_cgs.push(rho_cgs);
        g.n_e.push(units::electron_density_cgs(rho_cgs, x));
        g.temp.push(units::temperature_k(p.gas.u[i] * units.specific_energy_cgs(), gamma, mu));
        let b = p.gas.b_at(i);
        g.b_ug.push([b[0] * bg, b[1] * bg, b[2] * bg]);
    }
    g
}

/// Bolometric thermal bremsstrahlung emissivity [erg s⁻¹ cm⁻³] of fully ionised H/He gas:
/// ε = 1.42×10⁻²⁷ ḡ T^½ n_e Σ_i Z_i² n_i (Rybicki & Lightman eq. 5.15b, ḡ = 1.2), with
/// Σ Z² n_i = ρ/m_p for any hydrogen fraction (H: X ρ/m_p, He: 4 (1−X) ρ/(4 m_p)).
pub fn bremsstrahlung_emissivity(n_e: f64, rho_cgs: f64, temp: f64) -> f64 {
    1.42e-27 * 1.2 * temp.max(0.0).sqrt() * n_e * rho_cgs / cgs::M_P
}

/// Sound speed √(γ k T/(μ m_p)) [cm/s] and Alfvén speed B/√(4πρ) [cm/s] of one particle.
pub fn sound_and_alfven(temp: f64, rho_cgs: f64, b_ug: [f64; 3], gamma: f64, mu: f64) -> (f64, f64) {
    let cs = (gamma * cgs::K_B * temp / (mu * cgs::M_P)).sqrt();
    let b = 1e-6 * (b_ug[0] * b_ug[0] + b_ug[1] * b_ug[1] + b_ug[2] * b_ug[2]).sqrt();
    let va = if rho_cgs > 0.0 { b / (4.0 * std::f64::consts::PI * rho_cgs).sqrt() } else { 0.0 };
    (cs, va)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::Kind;

    #[test]
    fn microgauss_and_electron_density_round_trip() {
        let u = UnitSystem::cluster();
        let mut p = Particles::new(3);
        p.push(Kind::Gas, 1, 1e-3, [0.0; 3], [0.0; 3]);
        let rho_cgs = 1e-26;
        p.gas.rho[0] = rho_cgs / u.density_cgs();
        p.gas.b[0] = [0.0, 0.0, 2e-6 / u.magnetic_gauss()];
        p.gas.h[0] = 1.0;
        let g = gas_physics(&p, &u, 0.76, 5.0 / 3.0);
        assert!((g.b_ug[0][2] - 2.0).abs() < 1e-12);
        assert!((g.n_e[0] - 1e-26 * 1.76 / (2.0 * cgs::M_P)).abs() < 1e-12 * g.n_e[0]);
        assert!((g.length_kpc - 1.0).abs() < 1e-14);
        assert!((g.vol[0] - 1e-3 / p.gas.rho[0]).abs() < 1e-12 * g.vol[0]);
    }

    #[test]
    fn alfven_speed_of_one_microgauss() {
        // B = 1 µG, ρ = 1e-27 g/cm³ → v_A = 1e-6/sqrt(4π·1e-27) = 8.92e6 cm/s.
        let (_, va) = sound_and_alfven(1e7, 1e-27, [1.0, 0.0, 0.0], 5.0 / 3.0, 0.59);
        assert!((va - 8.920_620_580_763_856e6).abs() < 1e-6 * va);
    }
}
