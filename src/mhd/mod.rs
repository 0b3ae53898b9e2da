//! Ideal SPMHD (paper section 2.3): induction eq. (12), magnetic force eqs. (9)/(13), ∇·B
//! estimates and diagnostics (M-12), tensile correction and artificial resistivity (options).
//!
//! - [`pair`]: the physics of one neighbour pair as pure functions.
//! - [`MhdParams`]: `[mhd]` resolved once; [`MhdParams::pair`] is what the SPH force loop
//!   calls per pair (dB/dt, magnetic acceleration, resistive heating) through the
//!   [`hooks::MhdForce`] hook, [`MhdParams::wave_speed`] the fast magnetosonic speed that
//!   replaces the sound speed in the Courant condition and in the viscosity signal velocity.
//!   The density loop adds the SPH ∇·B ([`pair::div_b`]) through [`hooks::DivB`].
//! - Divergence cleaning (option `mhd.cleaning`, Tricco & Price 2012; Tricco, Price & Bate 2016):
//!   `gas.psi` holds ψ̃ = ψ/c_h with c_h the particle's fast magnetosonic speed ([`Side::c`]).
//!   The force loop adds −∇ψ to dB/dt in the symmetric form [`pair::cleaning_induction`] and
//!   sums the conjugate difference ∇·B ([`MhdPair::div_b`]) with the same kernel gradients; the
//!   integrator then evolves ψ̃ by [`pair::cleaning_psi_rate`] in the same KDK leapfrog as B. The
//!   hyperbolic part exchanges energy exactly between E_B = Σ m B²/8πρ and
//!   E_ψ = Σ m ψ̃²/8πρ ([`cleaning_energy`]); the parabolic part (τ = h/σc_h) only removes it.
//! - [`divb`]: ∇·B diagnostics of a particle set — field extrapolated to a grid by eq. (4),
//!   percentiles of |∇·B|, h|∇·B|/|B|, correlation length, volume fraction of the largest 10%.
//!
//! **The paper's configuration** (default `[mhd]`): tensor force eq. (13), the ∇·B term of eq.
//! (8) dropped, no tensile correction, no cleaning, no artificial resistivity. Gradients: the
//! symmetrised kernel ∇_a W̄_ab of the paper, or with `sph.grad_h` ∇_a W(h_a)/Ω_a for a's terms
//! and ∇_a W(h_b)/Ω_b for b's (Price 2012).
//!
//! Runtime parameters: `[mhd]` ([`crate::config::MhdConfig`]).

pub mod divb;
pub mod hooks;
pub mod pair;

use crate::config::{ForceForm, MhdConfig, ResistivitySignal, TensileCorrection};
use crate::sph::pair::{PairGeometry, Side};
use pair::Vec3;

/// `[mhd]` resolved for the loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MhdParams {
    /// Magnetic force form.
    pub force: ForceForm,
    /// Keep the v(∇·B) term of eq. (8).
    pub div_b_term: bool,
    /// Tensile-instability correction.
    pub tensile: TensileCorrection,
    /// Artificial-resistivity α_B (0 = off).
    pub alpha_b: f64,
    /// Signal speed of the resistivity.
    pub resistivity_signal: ResistivitySignal,
    /// Transverse-viscosity coefficient (0 = off).
    pub alpha_perp: f64,
    /// Divergence cleaning: the damping σ of τ = h/(σ c_h) (`None` = no cleaning).
    pub cleaning_sigma: Option<f64>,
}

/// What one pair contributes to particle a.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MhdPair {
    /// Magnetic acceleration.
    pub dv: Vec3,
    /// dB/dt.
    pub db: Vec3,
    /// du/dt (resistive heating).
    pub du: f64,
    /// Contribution to the difference ∇·B conjugate to the cleaning's ∇ψ (0 without cleaning).
    pub div_b: f64,
}

impl MhdParams {
    /// Resolve `[mhd]`; `None` when MHD is switched off.
    pub fn from_config(c: &MhdConfig) -> Result<Option<Self>, String> {
        if !c.enabled {
            return Ok(None);
        }
        Ok(Some(Self {
            force: c.force,
            div_b_term: c.div_b_term,
            tensile: c.tensile_correction,
            alpha_b: if c.resistivity { c.alpha_b } else { 0.0 },
            resistivity_signal: c.resistivity_signal,
            alpha_perp: c.transverse_viscosity,
            cleaning_sigma: c.cleaning.then_some(c.cleaning_sigma),
        }))
    }

    /// Name of the scheme, printed at start-up.
    pub fn describe(&self) -> String {
        format!(
            "MHD: {} force{}{}{}",
            match self.force {
                ForceForm::Tensor => "tensor (eq. 13)",
                ForceForm::Lorentz => "Lorentz (eq. 9)",
            },
            if self.div_b_term { ", v(∇·B) term kept" } else { ", ∇·B term dropped (paper)" },
            if self.tensile == TensileCorrection::Borve { ", Børve tensile correction" } else { "" },
            if self.alpha_b > 0.0 {
                format!(", resistivity α_B = {} ({:?} signal)", self.alpha_b, self.resistivity_signal).to_lowercase()
            } else {
                String::new()
            },
        ) + &match self.cleaning_sigma {
            Some(s) => format!(", ψ cleaning σ = {s}"),
            None => String::new(),
        } + &if self.alpha_perp > 0.0 {
            format!(", transverse viscosity α_⊥ = {}", self.alpha_perp)
        } else {
            String::new()
        }
    }

    /// Fast magnetosonic speed perpendicular to B (the largest), from the sound speed `cs`.
    #[inline]
    pub fn wave_speed(&self, cs: f64, b: Vec3, rho: f64) -> f64 {
        pair::fast_speed(cs, b, rho, None)
    }

    /// The MHD terms of pair (a, b) in the force loop, with the hydro loop's geometry and the
    /// pair's signal velocity `vsig` (c_f,a + c_f,b − 3w_ab; the resistivity uses ½ v_sig, as
    /// Price & Monaghan 2005, or with `mhd.resistivity_signal = "shear"` Phantom's |v_ab × r̂|,
    /// which vanishes in 1D). `psi_a`, `psi_b` are the
    /// stored ψ̃ = ψ/c_h (read only with cleaning; ψ = ψ̃ × [`Side::c`]).
    #[inline(always)] // (into the generic MhdForce hook: a call per pair cost 2% of a field-loop run)
    #[allow(clippy::too_many_arguments)]
    pub fn pair(
        &self,
        a: &Side,
        b: &Side,
        b_a: Vec3,
        b_b: Vec3,
        psi: (f64, f64),
        g: &PairGeometry,
        grad_h: bool,
        vsig: f64,
    ) -> MhdPair {
        let (ga, gb) = if grad_h {
            let (oa, ob) = (1.0 / a.omega, 1.0 / b.omega);
            (
                [g.grad_a[0] * oa, g.grad_a[1] * oa, g.grad_a[2] * oa],
                [g.grad_b[0] * ob, g.grad_b[1] * ob, g.grad_b[2] * ob],
            )
        } else {
            (g.grad_mean, g.grad_mean)
        };
        let v_ab = pair::sub(a.v, b.v);
        let mut db = pair::induction(b.m, a.rho, b_a, v_ab, ga);
        if self.div_b_term {
            let t = pair::induction_div_b_term(b.m, a.rho, a.v, b_a, b_b, ga);
            db = [db[0] + t[0], db[1] + t[1], db[2] + t[2]];
        }
        let mut dv = match self.force {
            ForceForm::Tensor => pair::tensor_force(b.m, b_a, a.rho, b_b, b.rho, ga, gb),
            ForceForm::Lorentz => pair::lorentz_force(b.m, b_a, a.rho, b_b, b.rho, ga, gb),
        };
        if self.tensile == TensileCorrection::Borve {
            let t = pair::tensile_correction(b.m, b_a, a.rho, b_b, b.rho, ga, gb);
            dv = [dv[0] + t[0], dv[1] + t[1], dv[2] + t[2]];
        }
        let mut div_b = 0.0;
        if self.cleaning_sigma.is_some() {
            let t = pair::cleaning_induction(b.m, psi.0 * a.c, a.rho, psi.1 * b.c, b.rho, ga, gb);
            db = [db[0] + t[0], db[1] + t[1], db[2] + t[2]];
            div_b = pair::div_b(b.m, a.rho, b_a, b_b, ga);
        }
        let mut du = 0.0;
        if self.alpha_b > 0.0 && g.r > 0.0 {
            let f_ab = pair::dot(g.dx, g.grad_mean) / g.r;
            let vs = match self.resistivity_signal {
                ResistivitySignal::Fast => 0.5 * vsig,
                ResistivitySignal::Shear => pair::resistivity_signal_speed(v_ab, g.dx),
            };
            let (dbr, dur) = pair::resistivity(b.m, self.alpha_b, vs, b_a, a.rho, b_b, b.rho, f_ab);
            db = [db[0] + dbr[0], db[1] + dbr[1], db[2] + dbr[2]];
            du = dur;
        }
        if self.alpha_perp > 0.0 && g.r > 0.0 {
            let f_ab = pair::dot(g.dx, g.grad_mean) / g.r;
            let (dvt, dut) =
                pair::transverse_viscosity(b.m, self.alpha_perp, vsig, v_ab, g.dx, g.r, f_ab, a.rho, b.rho);
            dv = [dv[0] + dvt[0], dv[1] + dvt[1], dv[2] + dvt[2]];
            du += dut;
        }
        MhdPair { dv, db, du, div_b }
    }

    /// dψ̃/dt of one particle from the force loop's conjugate ∇·B (`div_b`, the sum of
    /// [`MhdPair::div_b`]), the density loop's ∇·v, its fast speed `c_h` and h; 0 without cleaning.
    #[inline]
    pub fn psi_rate(&self, psi_over_ch: f64, c_h: f64, div_b: f64, div_v: f64, h: f64) -> f64 {
        match self.cleaning_sigma {
            Some(sigma) => pair::cleaning_psi_rate(psi_over_ch, c_h, div_b, div_v, h, sigma),
            None => 0.0,
        }
    }
}

/// Cleaning energy E_ψ = Σ m ψ̃²/(8πρ) of the gas (ψ̃ = `gas.psi` = ψ/c_h; Tricco, Price & Bate
/// 2016): with σ = 0 the hyperbolic cleaning conserves E_B + E_ψ (+ kinetic, thermal) exactly
/// in the pair sums.
pub fn cleaning_energy(p: &crate::particles::Particles) -> f64 {
    let g = &p.gas;
    (0..g.len())
        .filter(|&i| g.rho[i] > 0.0)
        .map(|i| p.mass[i] * g.psi[i] * g.psi[i] / (8.0 * std::f64::consts::PI * g.rho[i]))
        .sum()
}

/// A magnetic field that cannot be used.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum FieldError {
    /// A magnetic field was given but there are no gas particles to carry it.
    #[error("a magnetic field was given but the particle set has no gas (the field lives on gas particles)")]
    NoGas,
    /// A field component is NaN or infinite.
    #[error("gas particle id {id}: magnetic field component {component} = {value} is not finite")]
    NonFinite {
        /// Particle id.
        id: u64,
        /// Component (x, y or z).
        component: char,
        /// The value.
        value: f64,
    },
}

/// Check an initial field before a run: finite components and gas to carry it (errors), and a
/// warning for each kind of value that is absurd in the declared units — |B| above 10⁻³ G is
/// far beyond any cluster field (µG given as G? Gauss given as code units?). `gauss_per_unit` is
/// [`crate::units::UnitSystem::magnetic_gauss`] of the run's units.
pub fn check_field(p: &crate::particles::Particles, gauss_per_unit: f64) -> Result<Vec<String>, FieldError> {
    if p.n_gas() == 0 {
        return Err(FieldError::NoGas);
    }
    let (bmax, id) = field_peak(p)?;
    Ok(field_warnings(bmax, id, gauss_per_unit))
}

/// The largest |B| of the gas of `p` (code units) and its particle's id ((0, 0) without gas),
/// after checking that every component is finite: [`check_field`]'s reading of one rank's share.
pub fn field_peak(p: &crate::particles::Particles) -> Result<(f64, u64), FieldError> {
    let mut bmax: f64 = 0.0;
    let mut at = None;
    for (i, b) in p.gas.b.iter().enumerate() {
        for (c, v) in b.iter().enumerate() {
            if !v.is_finite() {
                return Err(FieldError::NonFinite { id: p.id[i], component: ['x', 'y', 'z'][c], value: *v });
            }
        }
        let m = pair::dot(*b, *b).sqrt();
        if m > bmax || at.is_none() {
            bmax = m;
            at = Some(i);
        }
    }
    Ok((bmax, at.map_or(0, |i| p.id[i])))
}

/// [`check_field`]'s warnings for a field whose largest |B| is `bmax` (code units), on the
/// particle with id `id`.
pub fn field_warnings(bmax: f64, id: u64, gauss_per_unit: f64) -> Vec<String> {
    let g = bmax * gauss_per_unit;
    if g > 1e-3 {
        vec![format!(
            "magnetic field up to {g:.3e} G (particle id {id}) is absurd for a cluster (≲ 1e-5 G): \
             is the field in the code's unit ({gauss_per_unit:.4e} G) rather than in Gauss, or µG given as G?"
        )]
    } else {
        Vec::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::particles::{Kind, Particles};
    use crate::units::UnitSystem;

    #[test]
    fn cleaning_pair_terms_conserve_energy_through_the_loop_interface() {
        // Through MhdParams::pair (ψ = ψ̃ c, symmetrised or grad-h gradients): with v = 0 the
        // field changes by −∇ψ only, and Σ (m/ρ) B·dB/dt = Σ (m/ρ) ψ ∇·B with the summed
        // MhdPair::div_b, so dE_B/dt + dE_ψ/dt = 0; the rate of ψ̃ is the pair function's.
        use crate::config::SphConfig;
        use crate::sph::pair::PairGeometry;
        use crate::sph::SphParams;
        use rand::{Rng, SeedableRng};
        let mut r = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let n = 30;
        let mut u = |lo: f64, hi: f64| r.random_range(lo..hi);
        let x: Vec<Vec3> = (0..n).map(|_| [u(0.0, 1.5), u(0.0, 1.5), u(0.0, 1.5)]).collect();
        let b: Vec<Vec3> = (0..n).map(|_| [u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)]).collect();
        let sides: Vec<Side> = (0..n)
            .map(|_| Side {
                m: u(0.5, 1.5),
                v: [0.0; 3],
                rho: u(0.8, 1.2),
                p: 1.0,
                u: 1.0,
                c: u(0.5, 2.0),
                h: u(0.4, 0.7),
                omega: u(0.9, 1.1),
                f_visc: 1.0,
            })
            .collect();
        let psi: Vec<f64> = (0..n).map(|_| u(-1.0, 1.0)).collect();
        let cfg = MhdConfig { cleaning: true, cleaning_sigma: 0.7, ..Default::default() };
        let m = MhdParams::from_config(&cfg).unwrap().unwrap();
        for grad_h in [false, true] {
            let par = SphParams::from_config(&SphConfig { grad_h, ..Default::default() }, 3);
            let (mut lhs, mut rhs, mut scale) = (0.0, 0.0, 0.0);
            for a in 0..n {
                let (mut db, mut div) = ([0.0; 3], 0.0);
                for j in 0..n {
                    let dx = pair::sub(x[a], x[j]);
                    let rr = pair::dot(dx, dx).sqrt();
                    if j == a || rr >= 2.0 * sides[a].h.max(sides[j].h) {
                        continue;
                    }
                    let g = PairGeometry::new(&par, dx, rr, sides[a].h, sides[j].h);
                    let t = m.pair(&sides[a], &sides[j], b[a], b[j], (psi[a], psi[j]), &g, grad_h, 1.0);
                    for c in 0..3 {
                        db[c] += t.db[c];
                    }
                    div += t.div_b;
                }
                let w = sides[a].m / sides[a].rho;
                lhs += w * pair::dot(b[a], db);
                rhs += w * psi[a] * sides[a].c * div;
                scale += (w * psi[a] * sides[a].c * div).abs();
                let want = pair::cleaning_psi_rate(psi[a], sides[a].c, div, 0.3, sides[a].h, 0.7);
                assert_eq!(m.psi_rate(psi[a], sides[a].c, div, 0.3, sides[a].h), want);
            }
            assert!(scale > 1.0, "the test must exercise the terms ({scale})");
            assert!((lhs - rhs).abs() < 1e-12 * scale, "grad_h = {grad_h}: {lhs} vs {rhs}");
        }
        // cleaning off: no ψ terms at all
        let off = MhdParams::from_config(&MhdConfig::default()).unwrap().unwrap();
        assert_eq!(off.psi_rate(1.0, 1.0, 1.0, 1.0, 1.0), 0.0);
    }

    #[test]
    fn field_checks_name_the_problem() {
        let u = UnitSystem::cluster();
        let mut p = Particles::new(3);
        p.push(Kind::Gas, 7, 1.0, [0.0; 3], [0.0; 3]);
        p.gas.b[0] = [1e-6 / u.magnetic_gauss(), 0.0, 0.0];
        assert_eq!(check_field(&p, u.magnetic_gauss()), Ok(vec![]));
        p.gas.b[0] = [0.0, 1.0 / u.magnetic_gauss(), 0.0]; // 1 G
        let w = check_field(&p, u.magnetic_gauss()).unwrap();
        assert!(w.len() == 1 && w[0].contains("id 7"), "{w:?}");
        p.gas.b[0][2] = f64::NAN;
        assert!(matches!(
            check_field(&p, u.magnetic_gauss()),
            Err(FieldError::NonFinite { id: 7, component: 'z', .. })
        ));
        assert_eq!(check_field(&Particles::new(3), 1.0), Err(FieldError::NoGas));
    }
}
