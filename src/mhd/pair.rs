//! Pair physics of ideal SPMHD: one pure function per term, for one neighbour pair (a, b).
//!
//! Conventions (all functions):
//! - `grad_a` is the kernel gradient ∇_a W used in particle a's own sums (the symmetrised
//!   ∇_a W̄_ab of the paper, or ∇_a W(r_ab, h_a)/Ω_a in a grad-h scheme); `grad_b` is the one
//!   belonging to particle b's term (∇_a W(r_ab, h_b)/Ω_b; equal to `grad_a` for a symmetrised
//!   kernel). Both are the gradient with respect to r_a, so ∇_b W_ba = −∇_a W_ab.
//! - v_ab = v_a − v_b, B_ab = B_a − B_b.
//! - Gaussian units: magnetic pressure B²/8π, Maxwell stress M_ij = (B_iB_j − ½B²δ_ij)/4π (eq. 11).
//! - Each function returns the contribution *including* m_b, so the neighbour loop only sums.
//!
//! References: paper eqs. (8)–(13); Price & Monaghan (2004, 2005) and Price (2012, J. Comput. Phys.
//! 231, 759) for the conservative SPMHD equations and the Børve et al. (2001) tensile correction;
//! Tricco & Price (2012, JCP 231, 7214) and Tricco, Price & Bate (2016, JCP 322, 326) for the
//! constrained hyperbolic/parabolic cleaning; Price et al. (2018, PASA 35, e031, Phantom) for the
//! artificial resistivity.

use std::f64::consts::PI;

/// A 3-vector.
pub type Vec3 = [f64; 3];

#[inline]
pub(crate) fn dot(a: Vec3, b: Vec3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
pub(crate) fn sub(a: Vec3, b: Vec3) -> Vec3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn axpy(s: f64, x: Vec3, y: Vec3) -> Vec3 {
    [s * x[0] + y[0], s * x[1] + y[1], s * x[2] + y[2]]
}

#[inline]
fn scale(s: f64, x: Vec3) -> Vec3 {
    [s * x[0], s * x[1], s * x[2]]
}

/// Magnetic pressure B²/8π.
#[inline]
pub fn magnetic_pressure(b: Vec3) -> f64 {
    dot(b, b) / (8.0 * PI)
}

/// Maxwell stress tensor M_ij = (B_iB_j − ½B²δ_ij)/4π, eq. (11).
pub fn maxwell_stress(b: Vec3) -> [[f64; 3]; 3] {
    let b2 = dot(b, b);
    let mut m = [[0.0; 3]; 3];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, mij) in row.iter_mut().enumerate() {
            *mij = (b[i] * b[j] - if i == j { 0.5 * b2 } else { 0.0 }) / (4.0 * PI);
        }
    }
    m
}

/// (M/ρ²)·g, the matrix product of eq. (13): component j is Σ_i M_ij g_i / ρ².
#[inline]
fn stress_dot(b: Vec3, rho: f64, g: Vec3) -> Vec3 {
    // M·g = (B (B·g) − ½B² g)/4π, without forming the matrix.
    let c = 1.0 / (4.0 * PI * rho * rho);
    let bg = dot(b, g);
    let hb2 = 0.5 * dot(b, b);
    [c * (b[0] * bg - hb2 * g[0]), c * (b[1] * bg - hb2 * g[1]), c * (b[2] * bg - hb2 * g[2])]
}

/// Induction equation, SPH form eq. (12): contribution of b to dB_a/dt,
/// (m_b/ρ_a) [B_a (v_ab·∇_aW) − v_ab (B_a·∇_aW)].
#[inline]
pub fn induction(m_b: f64, rho_a: f64, b_a: Vec3, v_ab: Vec3, grad_a: Vec3) -> Vec3 {
    let c = m_b / rho_a;
    let vg = dot(v_ab, grad_a);
    let bg = dot(b_a, grad_a);
    [c * (b_a[0] * vg - v_ab[0] * bg), c * (b_a[1] * vg - v_ab[1] * bg), c * (b_a[2] * vg - v_ab[2] * bg)]
}

/// The optional v(∇·B) term of eq. (8) (dropped by the paper): contribution of b to
/// v_a (∇·B)_a with the difference estimate of [`div_b`], i.e. (m_b/ρ_a) v_a (B_b − B_a)·∇_aW.
#[inline]
pub fn induction_div_b_term(m_b: f64, rho_a: f64, v_a: Vec3, b_a: Vec3, b_b: Vec3, grad_a: Vec3) -> Vec3 {
    scale(m_b / rho_a * dot(sub(b_b, b_a), grad_a), v_a)
}

/// SPH estimate of ∇·B (difference form, Price 2012): contribution of b to (∇·B)_a,
/// (m_b/ρ_a)(B_b − B_a)·∇_aW. Exact for linear fields on a regular lattice.
#[inline]
pub fn div_b(m_b: f64, rho_a: f64, b_a: Vec3, b_b: Vec3, grad_a: Vec3) -> f64 {
    m_b / rho_a * dot(sub(b_b, b_a), grad_a)
}

/// Conservative tensor force, eq. (13): contribution of b to (dv_a/dt)_mag,
/// m_b [(M/ρ²)_a·∇W_a + (M/ρ²)_b·∇W_b]. Exactly antisymmetric: m_a f_ab = −m_b f_ba.
#[inline]
pub fn tensor_force(m_b: f64, b_a: Vec3, rho_a: f64, b_b: Vec3, rho_b: f64, grad_a: Vec3, grad_b: Vec3) -> Vec3 {
    let fa = stress_dot(b_a, rho_a, grad_a);
    let fb = stress_dot(b_b, rho_b, grad_b);
    [m_b * (fa[0] + fb[0]), m_b * (fa[1] + fb[1]), m_b * (fa[2] + fb[2])]
}

/// Direct Lorentz force, eq. (9), (1/ρ)[−∇(B²/8π) + (B·∇)B/4π]: contribution of b to dv_a/dt.
///
/// Discretisation (documented choice; the paper does not print its SPH form): the magnetic
/// pressure gradient in the symmetric form of the hydro pressure, −m_b [P_B,a/ρ_a² ∇W_a +
/// P_B,b/ρ_b² ∇W_b], and the tension in the difference form (m_b/(4πρ_a²)) (B_b − B_a)(B_a·∇_aW),
/// which is exact for linear fields on a lattice and carries no B(∇·B) monopole force
/// (the source of the tensile instability). Momentum is conserved only approximately.
#[inline]
pub fn lorentz_force(m_b: f64, b_a: Vec3, rho_a: f64, b_b: Vec3, rho_b: f64, grad_a: Vec3, grad_b: Vec3) -> Vec3 {
    let pa = magnetic_pressure(b_a) / (rho_a * rho_a);
    let pb = magnetic_pressure(b_b) / (rho_b * rho_b);
    let t = m_b / (4.0 * PI * rho_a * rho_a) * dot(b_a, grad_a);
    let db = sub(b_b, b_a);
    [
        -m_b * (pa * grad_a[0] + pb * grad_b[0]) + t * db[0],
        -m_b * (pa * grad_a[1] + pb * grad_b[1]) + t * db[1],
        -m_b * (pa * grad_a[2] + pb * grad_b[2]) + t * db[2],
    ]
}

/// Børve et al. (2001) / Price (2012) tensile-instability correction: contribution of b to
/// dv_a/dt that removes the B(∇·B)/4πρ part of the tensor force,
/// −(m_b/4π) B_a [(B_a/ρ_a²)·∇W_a + (B_b/ρ_b²)·∇W_b].
#[inline]
pub fn tensile_correction(m_b: f64, b_a: Vec3, rho_a: f64, b_b: Vec3, rho_b: f64, grad_a: Vec3, grad_b: Vec3) -> Vec3 {
    let s = dot(b_a, grad_a) / (rho_a * rho_a) + dot(b_b, grad_b) / (rho_b * rho_b);
    scale(-m_b * s / (4.0 * PI), b_a)
}

/// Alfvén speed squared, v_A² = B²/(4πρ).
#[inline]
pub fn alfven_speed2(b: Vec3, rho: f64) -> f64 {
    dot(b, b) / (4.0 * PI * rho)
}

/// Fast magnetosonic speed for sound speed `cs`, field `b` and density `rho`, along the unit
/// vector `dir` (`None`: perpendicular to B, the largest value, for the Courant condition):
/// c_f² = ½[c² + v_A² + √((c² + v_A²)² − 4c²v_A² cos²θ)].
pub fn fast_speed(cs: f64, b: Vec3, rho: f64, dir: Option<Vec3>) -> f64 {
    let va2 = alfven_speed2(b, rho);
    let s = cs * cs + va2;
    let cos2 = match dir {
        None => 0.0,
        Some(n) => {
            let b2 = dot(b, b);
            if b2 > 0.0 {
                dot(b, n).powi(2) / (b2 * dot(n, n))
            } else {
                0.0
            }
        }
    };
    let disc = (s * s - 4.0 * cs * cs * va2 * cos2).max(0.0);
    (0.5 * (s + disc.sqrt())).sqrt()
}

/// Cleaning: contribution of b to the −∇ψ term of dB_a/dt (Tricco & Price 2012), in the
/// symmetric form conjugate to [`div_b`] so the hyperbolic part conserves energy:
/// −ρ_a m_b [ψ_a/ρ_a² ∇W_a + ψ_b/ρ_b² ∇W_b].
#[inline]
pub fn cleaning_induction(
    m_b: f64,
    psi_a: f64,
    rho_a: f64,
    psi_b: f64,
    rho_b: f64,
    grad_a: Vec3,
    grad_b: Vec3,
) -> Vec3 {
    let ca = -rho_a * m_b * psi_a / (rho_a * rho_a);
    let cb = -rho_a * m_b * psi_b / (rho_b * rho_b);
    axpy(ca, grad_a, scale(cb, grad_b))
}

/// Cleaning: time derivative of ψ̃ = ψ/c_h (Tricco, Price & Bate 2016, eq. 26), per particle:
/// dψ̃/dt = −c_h ∇·B − ψ̃ σ c_h / h − ½ ψ̃ ∇·v. `psi_over_ch` is the stored ψ/c_h.
#[inline]
pub fn cleaning_psi_rate(psi_over_ch: f64, c_h: f64, div_b: f64, div_v: f64, h: f64, sigma: f64) -> f64 {
    -c_h * div_b - psi_over_ch * sigma * c_h / h - 0.5 * psi_over_ch * div_v
}

/// Resistivity signal speed v_sig,B = |v_ab × r̂_ab| (Price et al. 2018).
#[inline]
pub fn resistivity_signal_speed(v_ab: Vec3, r_ab: Vec3) -> f64 {
    let r = dot(r_ab, r_ab).sqrt();
    if r == 0.0 {
        return 0.0;
    }
    let c = [
        v_ab[1] * r_ab[2] - v_ab[2] * r_ab[1],
        v_ab[2] * r_ab[0] - v_ab[0] * r_ab[2],
        v_ab[0] * r_ab[1] - v_ab[1] * r_ab[0],
    ];
    dot(c, c).sqrt() / r
}

/// Artificial resistivity (Price & Monaghan 2005; Dolag & Stasyszyn 2009, the GADGET form):
/// contribution of b to dB_a/dt and to du_a/dt.
///
/// dB_a/dt = ρ_a m_b α_B v_sig F_ab (B_a − B_b)/ρ̄_ab², du_a/dt = −m_b α_B v_sig F_ab |B_ab|²/(8π ρ̄_ab²),
/// with F_ab = r̂_ab·∇_aW̄ ≤ 0 and ρ̄_ab = ½(ρ_a + ρ_b). The magnetic energy it removes is
/// exactly the heat it adds (pairwise symmetric).
///
/// Why the mean density and not ½(1/ρ_a² + 1/ρ_b²): with the latter a dense particle a with a
/// sparse neighbour b inside its kernel diffuses at a rate ~ (ρ_a/ρ_b)² times its own, which no
/// Courant step holds; in the cluster runs a clump of core particles next to hot, 10⁴ times
/// sparser gas multiplied its field ×3–5 per step until it overflowed. With ρ̄ the rate is at
/// most 4 m_b |F_ab|/ρ_a whatever ρ_b is. Returns (dB_a/dt, du_a/dt).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn resistivity(
    m_b: f64,
    alpha_b: f64,
    v_sig: f64,
    b_a: Vec3,
    rho_a: f64,
    b_b: Vec3,
    rho_b: f64,
    f_ab: f64,
) -> (Vec3, f64) {
    let rho_mean = 0.5 * (rho_a + rho_b);
    let c = m_b * alpha_b * v_sig * f_ab / (rho_mean * rho_mean);
    let bab = sub(b_a, b_b);
    (scale(rho_a * c, bab), -c * dot(bab, bab) / (8.0 * PI))
}

/// Transverse artificial viscosity (beyond the paper; after Price & Monaghan 2004, who apply the
/// dissipation to all velocity components in SPMHD): the Monaghan viscosity acts along r̂_ab only,
/// so in a 1D tube nothing damps jumps in v_y, v_z. For approaching pairs (v_ab·r_ab < 0):
/// dv_a/dt = m_b α (v_sig/2) v_⊥ F_ab / ρ̄, du_a/dt = −½ m_b α (v_sig/2) |v_⊥|² F_ab / ρ̄, with
/// v_⊥ = v_ab − (v_ab·r̂)r̂, F_ab = r̂·∇_aW̄ ≤ 0, ρ̄ = ½(ρ_a + ρ_b). Antisymmetric and energy
/// conserving pairwise. Returns (dv_a/dt, du_a/dt).
#[inline]
#[allow(clippy::too_many_arguments)]
pub fn transverse_viscosity(
    m_b: f64,
    alpha: f64,
    v_sig: f64,
    v_ab: Vec3,
    dx: Vec3,
    r: f64,
    f_ab: f64,
    rho_a: f64,
    rho_b: f64,
) -> (Vec3, f64) {
    let vr = dot(v_ab, dx);
    if vr >= 0.0 || r <= 0.0 {
        return ([0.0; 3], 0.0);
    }
    let s = vr / (r * r);
    let vp = [v_ab[0] - s * dx[0], v_ab[1] - s * dx[1], v_ab[2] - s * dx[2]];
    let c = m_b * alpha * 0.5 * v_sig * f_ab / (0.5 * (rho_a + rho_b));
    (scale(c, vp), -0.5 * c * dot(vp, vp))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::KernelKind;
    use crate::kernel::Kernel;

    /// The paper's B2 spline in 3D (the SPH loops' own kernel).
    fn w(r: f64, h: f64, _dim: usize) -> f64 {
        Kernel::new(KernelKind::CubicSpline, 3).w(r, h)
    }

    /// ∇_a W(r_a − r_b, h) of the B2 spline in 3D.
    fn grad_w(r_vec: Vec3, h: f64, _dim: usize) -> Vec3 {
        let r = dot(r_vec, r_vec).sqrt();
        Kernel::new(KernelKind::CubicSpline, 3).grad(r_vec, r, h)
    }
    use approx::assert_relative_eq;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A cubic lattice of spacing 1 with the test particle at the centre (index 0).
    fn lattice(n: i32) -> Vec<Vec3> {
        let mut p = vec![[0.0; 3]];
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    if (i, j, k) != (0, 0, 0) {
                        p.push([i as f64, j as f64, k as f64]);
                    }
                }
            }
        }
        p
    }

    const H: f64 = 1.2;

    fn density_at(pos: &[Vec3], a: usize) -> f64 {
        pos.iter().map(|x| w(dot(sub(pos[a], *x), sub(pos[a], *x)).sqrt(), H, 3)).sum()
    }

    /// Lattice normalisation n of the SPH gradient: Σ_b (m_b/ρ_a) (x_b − x_a)_x ∂_xW = n
    /// (isotropic by cubic symmetry). For linear fields every SPH gradient is exactly n × exact.
    fn lattice_norm(pos: &[Vec3], rho: f64) -> f64 {
        let n: f64 = pos[1..].iter().map(|x| (x[0] - pos[0][0]) * grad_w(sub(pos[0], *x), H, 3)[0] / rho).sum();
        assert!((n - 1.0).abs() < 0.03, "lattice normalisation {n}");
        n
    }

    fn lin(g: &[[f64; 3]; 3], b0: Vec3, x: Vec3) -> Vec3 {
        let mut b = b0;
        for i in 0..3 {
            for j in 0..3 {
                b[i] += g[i][j] * x[j];
            }
        }
        b
    }

    #[test]
    fn induction_matches_exact_for_linear_fields() {
        // v = A x, B = B0 + G x (∇·B = 0): exact dB/dt = (B·∇)v − B(∇·v) = A B − B tr A at x=0.
        let pos = lattice(3);
        let a = [[0.3, -0.2, 0.1], [0.5, 0.1, -0.4], [0.0, 0.7, -0.2]];
        let g = [[0.2, 0.3, 0.0], [-0.1, 0.1, 0.4], [0.5, 0.0, -0.3]];
        let b0 = [1.0, -0.5, 0.25];
        let rho = density_at(&pos, 0);
        let mut rate = [0.0; 3];
        for x in &pos[1..] {
            let gw = grad_w(sub(pos[0], *x), H, 3);
            let v_ab = sub(lin(&a, [0.0; 3], pos[0]), lin(&a, [0.0; 3], *x));
            let d = induction(1.0, rho, b0, v_ab, gw);
            for c in 0..3 {
                rate[c] += d[c];
            }
        }
        let tr = a[0][0] + a[1][1] + a[2][2];
        let ab = lin(&a, [0.0; 3], b0);
        let n = lattice_norm(&pos, rho);
        for c in 0..3 {
            let exact = n * (ab[c] - b0[c] * tr);
            assert!((rate[c] - exact).abs() < 1e-12, "component {c}: {} vs {exact}", rate[c]);
        }
        // and ∇·B of the divergence-free linear field vanishes to rounding on the lattice
        let mut divb = 0.0;
        let mut divb_trace = 0.0;
        let eye = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
        for x in &pos[1..] {
            let gw = grad_w(sub(pos[0], *x), H, 3);
            divb += div_b(1.0, rho, lin(&g, b0, pos[0]), lin(&g, b0, *x), gw);
            divb_trace += div_b(1.0, rho, lin(&eye, b0, pos[0]), lin(&eye, b0, *x), gw);
        }
        assert!(divb.abs() < 1e-12, "div B = {divb}");
        assert!((divb_trace - 3.0 * n).abs() < 1e-12, "div of B = x: {divb_trace}");
        // the optional ∇·B term is v_a times the same estimate
        let va = [0.3, 0.0, -1.0];
        let mut t = [0.0; 3];
        for x in &pos[1..] {
            let gw = grad_w(sub(pos[0], *x), H, 3);
            let d = induction_div_b_term(1.0, rho, va, lin(&eye, b0, pos[0]), lin(&eye, b0, *x), gw);
            t = axpy(1.0, d, t);
        }
        for c in 0..3 {
            assert_relative_eq!(t[c], va[c] * divb_trace, max_relative = 1e-12, epsilon = 1e-14);
        }
    }

    #[test]
    fn forces_match_exact_for_linear_field() {
        // B = B0 + G x with tr G = 0, uniform ρ: F/ρ = [(B·∇)B − ∇B²/2]/(4πρ) at x = 0.
        let pos = lattice(3);
        let g = [[0.2, 0.3, 0.0], [-0.1, 0.1, 0.4], [0.5, 0.0, -0.3]];
        let b0 = [1.0, -0.5, 0.25];
        let rho = density_at(&pos, 0);
        let n = lattice_norm(&pos, rho);
        let mut ft = [0.0; 3];
        let mut fl = [0.0; 3];
        for x in &pos[1..] {
            let gw = grad_w(sub(pos[0], *x), H, 3);
            let bb = lin(&g, b0, *x);
            // neighbours' densities: same lattice density (uniform)
            ft = axpy(1.0, tensor_force(1.0, b0, rho, bb, rho, gw, gw), ft);
            fl = axpy(1.0, lorentz_force(1.0, b0, rho, bb, rho, gw, gw), fl);
        }
        for j in 0..3 {
            // (B·∇)B_j = Σ_i B_i G_ji; ∂_j B²/2 = Σ_i B_i G_ij
            let tension: f64 = (0..3).map(|i| b0[i] * g[j][i]).sum();
            let gradp: f64 = (0..3).map(|i| b0[i] * g[i][j]).sum();
            let exact = n * (tension - gradp) / (4.0 * PI * rho);
            assert!((ft[j] - exact).abs() < 1e-14, "tensor {j}: {} vs {exact}", ft[j]);
            assert!((fl[j] - exact).abs() < 1e-14, "lorentz {j}: {} vs {exact}", fl[j]);
        }
    }

    /// Random particles with a symmetrised kernel: positions, velocities, fields, masses.
    struct Cloud {
        x: Vec<Vec3>,
        v: Vec<Vec3>,
        b: Vec<Vec3>,
        m: Vec<f64>,
        h: Vec<f64>,
    }

    fn cloud(n: usize, seed: u64) -> Cloud {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        let mut u = |lo: f64, hi: f64| r.random_range(lo..hi);
        let mut c = Cloud { x: vec![], v: vec![], b: vec![], m: vec![], h: vec![] };
        for _ in 0..n {
            c.x.push([u(0.0, 2.0), u(0.0, 2.0), u(0.0, 2.0)]);
            c.v.push([u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)]);
            c.b.push([u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)]);
            c.m.push(u(0.5, 1.5));
            c.h.push(u(0.5, 0.9));
        }
        c
    }

    /// ∇_a W̄_ab with the paper's symmetrised kernel.
    fn gsym(c: &Cloud, a: usize, b: usize) -> Vec3 {
        let r = sub(c.x[a], c.x[b]);
        scale(0.5, axpy(1.0, grad_w(r, c.h[a], 3), grad_w(r, c.h[b], 3)))
    }

    fn rho_sym(c: &Cloud) -> Vec<f64> {
        (0..c.x.len())
            .map(|a| {
                (0..c.x.len())
                    .map(|b| {
                        let r = dot(sub(c.x[a], c.x[b]), sub(c.x[a], c.x[b])).sqrt();
                        c.m[b] * 0.5 * (w(r, c.h[a], 3) + w(r, c.h[b], 3))
                    })
                    .sum()
            })
            .collect()
    }

    #[test]
    fn tensor_force_conserves_momentum_and_energy_exactly() {
        let c = cloud(40, 7);
        let n = c.x.len();
        let rho = rho_sym(&c);
        let mut p_dot = [0.0; 3];
        let mut ek_dot = 0.0;
        let mut em_dot = 0.0;
        let mut scale_sum = 0.0;
        for a in 0..n {
            let mut acc = [0.0; 3];
            let mut bdot = [0.0; 3];
            let mut rho_dot = 0.0;
            for b in 0..n {
                if a == b {
                    continue;
                }
                let gw = gsym(&c, a, b);
                let f = tensor_force(c.m[b], c.b[a], rho[a], c.b[b], rho[b], gw, gw);
                acc = axpy(1.0, f, acc);
                let v_ab = sub(c.v[a], c.v[b]);
                bdot = axpy(1.0, induction(c.m[b], rho[a], c.b[a], v_ab, gw), bdot);
                rho_dot += c.m[b] * dot(v_ab, gw);
                scale_sum += c.m[a] * dot(f, f).sqrt();
            }
            p_dot = axpy(c.m[a], acc, p_dot);
            ek_dot += c.m[a] * dot(c.v[a], acc);
            em_dot += c.m[a]
                * (dot(c.b[a], bdot) / (4.0 * PI * rho[a])
                    - dot(c.b[a], c.b[a]) / (8.0 * PI * rho[a] * rho[a]) * rho_dot);
        }
        assert!(scale_sum > 0.0);
        for p in p_dot {
            assert!(p.abs() < 1e-13 * scale_sum, "momentum rate {p} vs scale {scale_sum}");
        }
        assert!((ek_dot + em_dot).abs() < 1e-12 * (ek_dot.abs() + em_dot.abs()), "{ek_dot} + {em_dot}");
        assert!(ek_dot.abs() > 1e-3 * scale_sum, "the test must exchange energy");
    }

    #[test]
    fn tensile_correction_removes_monopole_force() {
        // Tensor force minus the correction equals the tensor force of a field without the
        // B(∇·B) part; check on B = x x̂ (∇·B = 1): correction = −B(∇·B)/(4πρ) at x0.
        let pos = lattice(3);
        let rho = density_at(&pos, 0);
        let b_of = |x: Vec3| [1.0 + 0.2 * x[0], 0.5, 0.0];
        let mut corr = [0.0; 3];
        for x in &pos[1..] {
            let gw = grad_w(sub(pos[0], *x), H, 3);
            corr = axpy(1.0, tensile_correction(1.0, b_of(pos[0]), rho, b_of(*x), rho, gw, gw), corr);
        }
        // The symmetric operator Σ m (B_a/ρ² + B_b/ρ²)·∇W ≈ ∇·B/ρ on a uniform lattice.
        let n = lattice_norm(&pos, rho);
        let exact = scale(-0.2 * n / (4.0 * PI * rho), b_of(pos[0]));
        for j in 0..3 {
            assert!((corr[j] - exact[j]).abs() < 1e-14, "{j}: {} vs {}", corr[j], exact[j]);
        }
    }

    #[test]
    fn fast_speed_limits() {
        let rho = 2.0;
        let b = [0.0, 3.0, 0.0];
        let va = (9.0 / (4.0 * PI * rho)).sqrt();
        assert_relative_eq!(fast_speed(1.0, [0.0; 3], rho, None), 1.0);
        assert_relative_eq!(fast_speed(1.0, b, rho, None), (1.0 + va * va).sqrt(), max_relative = 1e-14);
        assert_relative_eq!(
            fast_speed(1.0, b, rho, Some([1.0, 0.0, 0.0])),
            (1.0 + va * va).sqrt(),
            max_relative = 1e-14
        );
        // along B: max(c, v_A)
        assert_relative_eq!(fast_speed(0.1, b, rho, Some([0.0, 2.0, 0.0])), va, max_relative = 1e-12);
        assert_relative_eq!(fast_speed(5.0, b, rho, Some([0.0, 1.0, 0.0])), 5.0, max_relative = 1e-12);
    }

    #[test]
    fn cleaning_operators_are_conjugate() {
        // Σ (m/ρ) B·∇ψ = −Σ (m/ρ) ψ ∇·B exactly, so the hyperbolic cleaning conserves
        // B²/8π + ψ²/(8π c_h²).
        let c = cloud(30, 11);
        let n = c.x.len();
        let rho = rho_sym(&c);
        let mut r = ChaCha8Rng::seed_from_u64(3);
        let psi: Vec<f64> = (0..n).map(|_| r.random_range(-1.0..1.0)).collect();
        let (mut lhs, mut rhs, mut mag) = (0.0, 0.0, 0.0);
        for a in 0..n {
            let mut minus_grad_psi = [0.0; 3];
            let mut divb = 0.0;
            for b in 0..n {
                if a != b {
                    let gw = gsym(&c, a, b);
                    minus_grad_psi =
                        axpy(1.0, cleaning_induction(c.m[b], psi[a], rho[a], psi[b], rho[b], gw, gw), minus_grad_psi);
                    divb += div_b(c.m[b], rho[a], c.b[a], c.b[b], gw);
                }
            }
            lhs += c.m[a] / rho[a] * dot(c.b[a], minus_grad_psi);
            rhs += c.m[a] / rho[a] * psi[a] * divb;
            mag += (c.m[a] / rho[a] * psi[a] * divb).abs();
        }
        assert!((lhs - rhs).abs() < 1e-12 * mag, "{lhs} vs {rhs}");
        assert!(mag > 0.0);
        // ψ̃ damping: with ∇·B = ∇·v = 0 it decays at rate σ c_h / h.
        assert_relative_eq!(cleaning_psi_rate(2.0, 3.0, 0.0, 0.0, 0.5, 1.0), -12.0);
        assert_relative_eq!(cleaning_psi_rate(0.0, 3.0, 0.5, 0.0, 0.5, 1.0), -1.5);
    }

    #[test]
    fn resistivity_diffuses_and_conserves_energy() {
        let c = cloud(30, 5);
        let n = c.x.len();
        let rho = rho_sym(&c);
        let (mut em_dot, mut heat) = (0.0, 0.0);
        for a in 0..n {
            for b in 0..n {
                if a == b {
                    continue;
                }
                let gw = gsym(&c, a, b);
                let r_ab = sub(c.x[a], c.x[b]);
                let f_ab = dot(r_ab, gw) / dot(r_ab, r_ab).sqrt();
                let vs = resistivity_signal_speed(sub(c.v[a], c.v[b]), r_ab);
                let (db, du) = resistivity(c.m[b], 1.0, vs, c.b[a], rho[a], c.b[b], rho[b], f_ab);
                em_dot += c.m[a] * dot(c.b[a], db) / (4.0 * PI * rho[a]);
                heat += c.m[a] * du;
                assert!(du >= 0.0);
            }
        }
        assert!(em_dot < 0.0, "resistivity must remove magnetic energy");
        assert!((em_dot + heat).abs() < 1e-12 * heat, "{em_dot} + {heat}");
        assert_relative_eq!(resistivity_signal_speed([1.0, 2.0, 0.0], [3.0, 0.0, 0.0]), 2.0, max_relative = 1e-15);
    }

    /// No neighbour makes a particle diffuse faster than a neighbour of its own density would,
    /// by more than the factor 4 of ρ̄ = ½(ρ_a + ρ_b): the coefficient of B_a in dB_a/dt from a
    /// neighbour 10⁴ times sparser (the hot gas next to a cluster core, where the
    /// ½(1/ρ_a² + 1/ρ_b²) form ran away) against one of equal density at the same place.
    #[test]
    fn resistivity_rate_is_bounded_by_the_particles_own_density() {
        let (rho_a, f_ab, unit) = (2.0e-5, -3.0, [1.0, 0.0, 0.0]);
        let rate = |rho_b: f64| -resistivity(1.0, 1.0, 1.0, unit, rho_a, [0.0; 3], rho_b, f_ab).0[0];
        let (same, sparse, dense) = (rate(rho_a), rate(1e-4 * rho_a), rate(1e4 * rho_a));
        assert!(same > 0.0);
        assert!(sparse <= 4.0 * same * (1.0 + 1e-12), "sparse neighbour: {sparse} vs {same}");
        assert!(dense <= same, "dense neighbour: {dense} vs {same}");
    }

    #[test]
    fn transverse_viscosity_damps_and_conserves() {
        let (m_a, m_b) = (1.0, 2.0);
        let (va, vb) = ([0.5, 1.0, -0.2], [-0.5, -1.0, 0.3]);
        // a left of b (dx = r_a − r_b < 0) moving towards it: v_ab·dx < 0, approaching
        let dx = [-0.1, 0.0, 0.0];
        let f = -3.0;
        let (dva, dua) = transverse_viscosity(m_b, 1.0, 2.0, sub(va, vb), dx, 0.1, f, 1.0, 0.5);
        let (dvb, dub) = transverse_viscosity(m_a, 1.0, 2.0, sub(vb, va), scale(-1.0, dx), 0.1, f, 0.5, 1.0);
        for c in 0..3 {
            assert!((m_a * dva[c] + m_b * dvb[c]).abs() < 1e-14);
        }
        assert!(dva[0].abs() < 1e-14, "no force along r̂");
        assert!(dva[1] < 0.0 && dua > 0.0, "damps v_y,ab = 2 and heats");
        let de = m_a * (dot(va, dva) + dua) + m_b * (dot(vb, dvb) + dub);
        assert!(de.abs() < 1e-13, "{de}");
        // receding pairs: nothing
        assert_eq!(transverse_viscosity(m_b, 1.0, 2.0, sub(va, vb), scale(-1.0, dx), 0.1, f, 1.0, 0.5).1, 0.0);
    }

    #[test]
    fn stress_tensor_matches_dot_form() {
        let b = [0.3, -1.2, 0.7];
        let m = maxwell_stress(b);
        let g = [0.1, 0.4, -0.9];
        let f = stress_dot(b, 1.0, g);
        for j in 0..3 {
            let mg: f64 = (0..3).map(|i| m[i][j] * g[i]).sum();
            assert_relative_eq!(f[j], mg, max_relative = 1e-14);
        }
        // trace: −B²/8π·(3−2)… Σ M_ii = (B² − 1.5 B²)/4π = −B²/8π
        assert_relative_eq!(m[0][0] + m[1][1] + m[2][2], -magnetic_pressure(b), max_relative = 1e-14);
    }

    #[test]
    fn gauss_units_give_the_alfven_speed_of_a_cluster() {
        // 1 µG in gas of n = 1e-3 cm⁻³ (ρ = n m_p): v_A = B/√(4πρ) ≈ 69.0 km/s (CGS by hand).
        use crate::units::{cgs, UnitSystem};
        let u = UnitSystem::cluster();
        let b_code = 1e-6 / u.magnetic_gauss();
        let rho_code = 1e-3 * cgs::M_P / u.density_cgs();
        let va_kms = alfven_speed2([b_code, 0.0, 0.0], rho_code).sqrt() * u.velocity_cm_s / 1e5;
        assert_relative_eq!(va_kms, 68.98, max_relative = 1e-3);
        // and the magnetic pressure in erg cm⁻³ is B²/8π in Gauss
        assert_relative_eq!(
            magnetic_pressure([b_code, 0.0, 0.0]) * u.pressure_cgs(),
            1e-12 / (8.0 * PI),
            max_relative = 1e-12
        );
    }
}
