//! Pair physics: pure functions of two particles' states and their separation.
//!
//! Conventions: `dx = r_a − r_b` (minimum image), `r = |dx|`, `v_ab = v_a − v_b`;
//! `∇_a W(r_ab, h) = dW/dr · dx / r` points from b to a times a negative number.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::SphParams;
use crate::config::ViscosityForm;
use crate::kernel::KernelEval;

/// Geometry of a pair with the kernel gradients at both smoothing lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairGeometry {
    /// r_a − r_b.
    pub dx: [f64; 3],
    /// |r_a − r_b|.
    pub r: f64,
    /// ∇_a W(r_ab, h_a).
    pub grad_a: [f64; 3],
    /// ∇_a W(r_ab, h_b).
    pub grad_b: [f64; 3],
    /// Symmetrised gradient ½[∇_a W(h_a) + ∇_a W(h_b)] (the paper's kernel).
    pub grad_mean: [f64; 3],
}

impl PairGeometry {
    /// Gradients of the kernel at h_a and h_b for separation `dx` (length `r`).
    #[inline]
    pub fn new(par: &SphParams, dx: [f64; 3], r: f64, h_a: f64, h_b: f64) -> Self {
        Self::with(&par.kernel, dx, r, h_a, h_b)
    }

    /// [`PairGeometry::new`] with a kernel chosen at compile time (the loops' form).
    #[inline(always)]
    pub fn with<K: KernelEval>(k: &K, dx: [f64; 3], r: f64, h_a: f64, h_b: f64) -> Self {
        let grad_a = k.grad(dx, r, h_a);
        let grad_b = k.grad(dx, r, h_b);
        let grad_mean = [0.5 * (grad_a[0] + grad_b[0]), 0.5 * (grad_a[1] + grad_b[1]), 0.5 * (grad_a[2] + grad_b[2])];
        Self { dx, r, grad_a, grad_b, grad_mean }
    }
}

/// One side of a pair in the force loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Side {
    /// Mass.
    pub m: f64,
    /// Velocity (predicted to the current time).
    pub v: [f64; 3],
    /// Density.
    pub rho: f64,
    /// Pressure.
    pub p: f64,
    /// Internal energy.
    pub u: f64,
    /// Signal/wave speed (sound speed, or fast magnetosonic speed with MHD).
    pub c: f64,
    /// Smoothing length.
    pub h: f64,
    /// Grad-h correction Ω (1 with the symmetrised kernel).
    pub omega: f64,
    /// Viscosity switch factor.
    pub f_visc: f64,
}

/// What a pair contributes to particle a.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PairForce {
    /// Contribution to dv_a/dt.
    pub dv: [f64; 3],
    /// Contribution to du_a/dt.
    pub du: f64,
    /// Pair signal velocity.
    pub vsig: f64,
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Pair signal velocity v_sig = c_a + c_b − 3 w_ab, w_ab = min(0, v_ab·r̂_ab) (Monaghan 1997).
/// `c_a`, `c_b` may be fast magnetosonic speeds.
#[inline]
pub fn signal_velocity(c_a: f64, c_b: f64, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64 {
    let w = if r > 0.0 { (dot(v_ab, dx) / r).min(0.0) } else { 0.0 };
    c_a + c_b - 3.0 * w
}

/// Monaghan (1989) artificial viscosity Π_ab = (−α c̄ μ + β μ²)/ρ̄ · f̄ for approaching pairs,
/// μ = h̄ v_ab·r_ab / (r² + 0.01 h̄²); 0 for receding pairs. f̄ = ½(f_a + f_b) (Balsara).
#[inline]
pub fn viscosity(alpha: f64, beta: f64, a: &Side, b: &Side, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64 {
    let vr = dot(v_ab, dx);
    if vr >= 0.0 {
        return 0.0;
    }
    let h = 0.5 * (a.h + b.h);
    let mu = h * vr / (r * r + 0.01 * h * h);
    let c = 0.5 * (a.c + b.c);
    let rho = 0.5 * (a.rho + b.rho);
    (-alpha * c * mu + beta * mu * mu) / rho * 0.5 * (a.f_visc + b.f_visc)
}

/// Signal-velocity viscosity Π_ab = −(α/2) v_sig w_ab / ρ̄ · f̄ for approaching pairs,
/// w_ab = v_ab·r̂_ab, v_sig = c_a + c_b − 3 w_ab (Monaghan 1997; GADGET-2); 0 for receding pairs.
#[inline]
pub fn viscosity_signal(alpha: f64, a: &Side, b: &Side, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64 {
    let vr = dot(v_ab, dx);
    if vr >= 0.0 || r <= 0.0 {
        return 0.0;
    }
    let w = vr / r;
    let rho = 0.5 * (a.rho + b.rho);
    -0.5 * alpha * (a.c + b.c - 3.0 * w) * w / rho * 0.5 * (a.f_visc + b.f_visc)
}

/// An artificial-viscosity law Π_ab, fixed at compile time in the force loop.
pub trait ViscosityLaw: Copy + Send + Sync + Default {
    /// Π_ab for the pair with full relative velocity `v_ab` and separation `dx` (|dx| = r).
    fn pi(par: &SphParams, a: &Side, b: &Side, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64;
}

/// Monaghan (1989), [`viscosity`] (the paper's).
#[derive(Debug, Clone, Copy, Default)]
pub struct Monaghan;
/// Signal-velocity form, [`viscosity_signal`] (GADGET-2's).
#[derive(Debug, Clone, Copy, Default)]
pub struct SignalVelocity;

impl ViscosityLaw for Monaghan {
    #[inline(always)]
    fn pi(par: &SphParams, a: &Side, b: &Side, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64 {
        viscosity(par.alpha, par.beta, a, b, v_ab, dx, r)
    }
}

impl ViscosityLaw for SignalVelocity {
    #[inline(always)]
    fn pi(par: &SphParams, a: &Side, b: &Side, v_ab: [f64; 3], dx: [f64; 3], r: f64) -> f64 {
        viscosity_signal(par.alpha, a, b, v_ab, dx, r)
    }
}

/// Hydrodynamic pair force on a from b: eq. (6) momentum, eq. (7) energy (with P_a/ρ_a²),
/// viscosity, optional artificial conductivity (Price 2008, v_sig^u = sqrt(|P_a−P_b|/ρ̄)).
///
/// `hubble` is the Hubble rate H whose flow H r was taken out of the velocities (`a.v`, `b.v`
/// peculiar; 0 when the velocities are the full ones). The pressure work uses the peculiar
/// v_ab only (the integrator adds the Hubble part −3(γ−1)H u exactly); viscosity, its heating and
/// the signal velocity see the full relative velocity v_ab + H r_ab, as GADGET-2 does, so a
/// receding pair stays inviscid whatever the frame. The options are matched here per call; the
/// force loop uses [`hydro_with`] with them fixed at compile time.
#[inline]
pub fn hydro(par: &SphParams, a: &Side, b: &Side, g: &PairGeometry, hubble: f64) -> PairForce {
    match (par.viscosity, par.grad_h) {
        (ViscosityForm::Monaghan, false) => hydro_with::<Monaghan, false>(par, a, b, g, hubble),
        (ViscosityForm::Monaghan, true) => hydro_with::<Monaghan, true>(par, a, b, g, hubble),
        (ViscosityForm::SignalVelocity, false) => hydro_with::<SignalVelocity, false>(par, a, b, g, hubble),
        (ViscosityForm::SignalVelocity, true) => hydro_with::<SignalVelocity, true>(par, a, b, g, hubble),
    }
}

/// [`hydro`] with the viscosity law `V` and the grad-h choice `GRAD_H` fixed at compile time
/// (`par.viscosity` and `par.grad_h` are not read).
#[inline(always)]
pub fn hydro_with<V: ViscosityLaw, const GRAD_H: bool>(
    par: &SphParams,
    a: &Side,
    b: &Side,
    g: &PairGeometry,
    hubble: f64,
) -> PairForce {
    let v_ab = [a.v[0] - b.v[0], a.v[1] - b.v[1], a.v[2] - b.v[2]];
    let v_full = [v_ab[0] + hubble * g.dx[0], v_ab[1] + hubble * g.dx[1], v_ab[2] + hubble * g.dx[2]];
    let pi_ab = V::pi(par, a, b, v_full, g.dx, g.r);
    // viscous heating of the Hubble part of the pair velocity (exactly 0 when hubble = 0)
    let heat_hubble = 0.5 * pi_ab * hubble * dot(g.dx, g.grad_mean);
    let mut dv = [0.0; 3];
    let du;
    if GRAD_H {
        let fa = a.p / (a.omega * a.rho * a.rho);
        let fb = b.p / (b.omega * b.rho * b.rho);
        for c in 0..3 {
            dv[c] = -b.m * (fa * g.grad_a[c] + fb * g.grad_b[c] + pi_ab * g.grad_mean[c]);
        }
        du = b.m * (fa * dot(v_ab, g.grad_a) + 0.5 * pi_ab * dot(v_ab, g.grad_mean) + heat_hubble);
    } else {
        let fa = a.p / (a.rho * a.rho);
        let fb = b.p / (b.rho * b.rho);
        let s = fa + fb + pi_ab;
        for c in 0..3 {
            dv[c] = -b.m * s * g.grad_mean[c];
        }
        du = b.m * ((fa + 0.5 * pi_ab) * dot(v_ab, g.grad_mean) + heat_hubble);
    }
    let mut du = du;
    if par.conductivity > 0.0 && g.r > 0.0 {
        let rho = 0.5 * (a.rho + b.rho);
        let vsig_u = ((a.p - b.p).abs() / rho).sqrt();
        let f = dot(g.dx, g.grad_mean) / g.r; // r̂·∇W ≤ 0
        du += b.m * par.conductivity * vsig_u * (a.u - b.u) / rho * f;
    }
    PairForce { dv, du, vsig: signal_velocity(a.c, b.c, v_full, g.dx, g.r) }
}

/// Contributions of b to the density-loop sums of a at h_a: (m_b W, m_b ∂W/∂h, −m_b v_ab·∇W,
/// −m_b v_ab × ∇W); divide the last two by ρ_a to get ∇·v and ∇×v.
#[inline]
pub fn density_terms(
    par: &SphParams,
    m_b: f64,
    v_ab: [f64; 3],
    dx: [f64; 3],
    r: f64,
    h_a: f64,
) -> (f64, f64, f64, [f64; 3]) {
    density_terms_with(&par.kernel, m_b, v_ab, dx, r, h_a)
}

/// [`density_terms`] with a kernel chosen at compile time (the density loop's form).
#[inline(always)]
pub fn density_terms_with<K: KernelEval>(
    kern: &K,
    m_b: f64,
    v_ab: [f64; 3],
    dx: [f64; 3],
    r: f64,
    h_a: f64,
) -> (f64, f64, f64, [f64; 3]) {
    let k = kern.eval(r, h_a);
    let s = if r > 0.0 { k.dw_dr / r } else { 0.0 };
    let g = [s * dx[0], s * dx[1], s * dx[2]];
    let div = -m_b * dot(v_ab, g);
    let curl = [
        -m_b * (v_ab[1] * g[2] - v_ab[2] * g[1]),
        -m_b * (v_ab[2] * g[0] - v_ab[0] * g[2]),
        -m_b * (v_ab[0] * g[1] - v_ab[1] * g[0]),
    ];
    (m_b * k.w, m_b * k.dw_dh, div, curl)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SphConfig;

    fn side(v: [f64; 3], rho: f64, p: f64, h: f64) -> Side {
        Side { m: 1.0, v, rho, p, u: p / (0.4 * rho), c: (1.4 * p / rho).sqrt(), h, omega: 1.0, f_visc: 1.0 }
    }

    #[test]
    fn pair_forces_are_antisymmetric_and_conserve_energy() {
        for (grad_h, viscosity) in [
            (false, ViscosityForm::Monaghan),
            (true, ViscosityForm::Monaghan),
            (false, ViscosityForm::SignalVelocity),
            (true, ViscosityForm::SignalVelocity),
        ] {
            let mut c = SphConfig { grad_h, viscosity, conductivity: 1.0, ..Default::default() };
            c.gamma = 1.4;
            let par = SphParams::from_config(&c, 3);
            let a = side([-0.3, -0.1, 0.2], 1.2, 0.9, 0.5);
            let mut b = side([0.4, 0.2, 0.0], 0.7, 0.3, 0.6);
            b.m = 1.7;
            b.omega = if grad_h { 0.93 } else { 1.0 };
            let dx = [0.21, 0.3, -0.1];
            let r = dot(dx, dx).sqrt();
            let gab = PairGeometry::new(&par, dx, r, a.h, b.h);
            let gba = PairGeometry::new(&par, [-dx[0], -dx[1], -dx[2]], r, b.h, a.h);
            let fab = hydro(&par, &a, &b, &gab, 0.0);
            let fba = hydro(&par, &b, &a, &gba, 0.0);
            for k in 0..3 {
                // m_a a_ab = −m_b a_ba (Newton's third law, bitwise up to one rounding)
                let s = a.m * fab.dv[k] + b.m * fba.dv[k];
                assert!(s.abs() < 1e-14, "momentum {k}: {s}");
            }
            // total energy: Σ m (v·dv + du) = 0
            let de = a.m * (dot(a.v, fab.dv) + fab.du) + b.m * (dot(b.v, fba.dv) + fba.du);
            assert!(de.abs() < 1e-14, "energy: {de}");
            assert_eq!(fab.vsig, fba.vsig);
            assert!(fab.vsig > a.c + b.c, "approaching pair");
        }
    }

    #[test]
    fn pressure_pushes_apart_and_viscosity_only_for_approach() {
        let par = SphParams::from_config(&SphConfig::default(), 1);
        let a = side([0.0; 3], 1.0, 1.0, 0.5);
        let b = side([0.0; 3], 1.0, 1.0, 0.5);
        let g = PairGeometry::new(&par, [0.3, 0.0, 0.0], 0.3, 0.5, 0.5);
        let f = hydro(&par, &a, &b, &g, 0.0);
        assert!(f.dv[0] > 0.0, "a (at larger x) is pushed to +x");
        let approach = viscosity(1.0, 2.0, &a, &b, [-1.0, 0.0, 0.0], [0.3, 0.0, 0.0], 0.3);
        let recede = viscosity(1.0, 2.0, &a, &b, [1.0, 0.0, 0.0], [0.3, 0.0, 0.0], 0.3);
        assert!(approach > 0.0);
        assert_eq!(recede, 0.0);
        // value check: h=0.5, vr=-0.3, mu = 0.5*-0.3/(0.09+0.0025)
        let mu: f64 = 0.5 * -0.3 / (0.09 + 0.0025);
        let c = 1.4f64.sqrt();
        assert!((approach - (-c * mu + 2.0 * mu * mu)).abs() < 1e-12);
        // signal-velocity form: w = −1, v_sig = 2c + 3, Π = −½ α v_sig w / ρ̄
        let sig = viscosity_signal(0.8, &a, &b, [-1.0, 0.0, 0.0], [0.3, 0.0, 0.0], 0.3);
        assert!((sig - 0.5 * 0.8 * (2.0 * c + 3.0)).abs() < 1e-12);
        assert_eq!(viscosity_signal(0.8, &a, &b, [1.0, 0.0, 0.0], [0.3, 0.0, 0.0], 0.3), 0.0);
    }

    #[test]
    fn density_terms_give_exact_divergence_of_linear_field_on_lattice() {
        // v = (2x, 0, 0) on a 1D lattice with h = Δx (the default 1D neighbour number): the
        // cubic B-spline sums reproduce ρ and ∇·v = 2 exactly there.
        let par = SphParams::from_config(&SphConfig::default(), 1);
        let dxl = 0.01;
        let h = dxl;
        let (mut rho, mut div) = (0.0, 0.0);
        for k in -5i32..=5 {
            let x = k as f64 * dxl;
            let dx = [-x, 0.0, 0.0];
            let v_ab = [-2.0 * x, 0.0, 0.0];
            let (w, _, d, _) = density_terms(&par, dxl, v_ab, dx, x.abs(), h);
            rho += w;
            div += d;
        }
        assert!((rho - 1.0).abs() < 1e-12, "{rho}");
        assert!((div / rho - 2.0).abs() < 1e-12, "{}", div / rho);
    }
}
