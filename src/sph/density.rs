//! The density loop (gather over 2h_a): smoothing length, density eq. (3), grad-h Ω, ∇·v, |∇×v|,
//! and the sums of a [`DensityHook`] (MHD adds its ∇·B there).
//!
//! h_a is solved so that the kernel-weighted neighbour number `V_d (2h_a)^d ρ_a(h_a) / m_a` equals
//! the target (50–80 in 3D): Newton steps safeguarded by bisection, the candidate list re-queried
//! from the tree whenever 2h leaves it. This is the same as h = η (m/ρ)^{1/d}, so the grad-h
//! option is consistent with it.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::hooks::{DensityHook, NoHook};
use super::pair::density_terms_with;
use super::SphParams;
use crate::config::KernelKind;
use crate::kernel::{CubicSplineShape, KernelEval, Static3, WendlandC2Shape, WendlandC4Shape};
use crate::parallel::Pack;
use crate::tree::{Hit, Tree};

/// Inputs of the density loop (all arrays indexed by gas index).
#[derive(Debug, Clone, Copy)]
pub struct DensityInput<'a> {
    /// Positions.
    pub pos: &'a [[f64; 3]],
    /// Velocities (predicted to the current time).
    pub vel: &'a [[f64; 3]],
    /// Masses.
    pub mass: &'a [f64],
    /// Current smoothing lengths (first guesses; ≤ 0 = unknown).
    pub h: &'a [f64],
}

/// Result of the density loop for one particle, with the hook's sum `E` (`()` for pure hydro).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DensityResult<E = ()> {
    /// Smoothing length.
    pub h: f64,
    /// Density eq. (3).
    pub rho: f64,
    /// Grad-h factor Ω = 1 + (h/(d ρ)) Σ m_b ∂W/∂h.
    pub omega: f64,
    /// ∇·v.
    pub div_v: f64,
    /// |∇×v|.
    pub curl_v: f64,
    /// The hook's finished sum (e.g. the SPH ∇·B).
    pub extra: E,
    /// Kernel-weighted neighbour number reached.
    pub n_ngb: f64,
    /// Number of particles inside 2h (integer count, including itself).
    pub n_inside: usize,
    /// Whether the h iteration converged to the tolerance.
    pub converged: bool,
    /// Largest radius the iteration searched: the result depends on the particles within it
    /// only, so a rank that holds all of them (its own and ghosts) gets the one-rank result.
    pub searched: f64,
}

impl<E: Pack> Pack for DensityResult<E> {
    fn pack(&self, out: &mut Vec<f64>) {
        out.extend_from_slice(&[self.h, self.rho, self.omega, self.div_v, self.curl_v]);
        self.extra.pack(out);
        self.n_ngb.pack(out);
        self.n_inside.pack(out);
        self.converged.pack(out);
        self.searched.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let [h, rho, omega, div_v, curl_v] = [(); 5].map(|_| f64::unpack(w));
        let extra = E::unpack(w);
        DensityResult {
            h,
            rho,
            omega,
            div_v,
            curl_v,
            extra,
            n_ngb: f64::unpack(w),
            n_inside: usize::unpack(w),
            converged: bool::unpack(w),
            searched: f64::unpack(w),
        }
    }
}

/// Run the density loop for the gas particles `active` (indices into the input arrays). The tree
/// must contain the gas particles with the same indices. Results come in the order of `active`.
/// `h_guess_default` is used where the input h is ≤ 0. Pure hydro: [`density_with`] and
/// [`NoHook`].
pub fn density(
    par: &SphParams,
    tree: &Tree,
    inp: &DensityInput,
    active: &[usize],
    h_guess_default: f64,
) -> Vec<DensityResult> {
    density_with(par, tree, inp, &NoHook, active, h_guess_default)
}

/// [`density`] with the extra sums of `hook` (evaluated once h has converged, at the final h).
/// The kernel is matched once (3D shapes at compile time, 1D/2D at run time).
pub fn density_with<H: DensityHook>(
    par: &SphParams,
    tree: &Tree,
    inp: &DensityInput,
    hook: &H,
    active: &[usize],
    h_guess_default: f64,
) -> Vec<DensityResult<H::Sum>> {
    let k = par.kernel;
    match (k.dim, k.kind) {
        (3, KernelKind::CubicSpline) => {
            density_in(par, Static3::<CubicSplineShape>::default(), tree, inp, hook, active, h_guess_default)
        }
        (3, KernelKind::WendlandC2) => {
            density_in(par, Static3::<WendlandC2Shape>::default(), tree, inp, hook, active, h_guess_default)
        }
        (3, KernelKind::WendlandC4) => {
            density_in(par, Static3::<WendlandC4Shape>::default(), tree, inp, hook, active, h_guess_default)
        }
        _ => density_in(par, k, tree, inp, hook, active, h_guess_default),
    }
}

/// The density loop with the kernel fixed at compile time.
fn density_in<K: KernelEval, H: DensityHook>(
    par: &SphParams,
    k: K,
    tree: &Tree,
    inp: &DensityInput,
    hook: &H,
    active: &[usize],
    h_guess_default: f64,
) -> Vec<DensityResult<H::Sum>> {
    // rayon's map_init, its targets shared among MPI ranks when there are several
    crate::parallel::map_shared_init(active, Vec::new, |buf, &a| {
        let h0 = if inp.h[a] > 0.0 { inp.h[a] } else { h_guess_default };
        solve_one(par, &k, tree, inp, hook, a, h0, buf)
    })
}

/// First guess of h for particles spread evenly over the bounding box of `pos` at the target
/// neighbour number.
pub fn initial_h(pos: &[[f64; 3]], par: &SphParams) -> f64 {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for c in 0..3 {
        (lo[c], hi[c]) = pos.iter().fold((lo[c], hi[c]), |(l, h), x| (l.min(x[c]), h.max(x[c])));
    }
    initial_h_of_box(lo, hi, pos.len(), par)
}

/// [`initial_h`] of `n` particles whose positions span the box `lo`–`hi` (the box of several
/// ranks' particles, gathered).
pub fn initial_h_of_box(lo: [f64; 3], hi: [f64; 3], n: usize, par: &SphParams) -> f64 {
    let d = par.kernel.dim;
    let mut vol = 1.0;
    for c in 0..d {
        vol *= (hi[c] - lo[c]).max(1e-30);
    }
    let dx = (vol / n.max(1) as f64).powf(1.0 / d as f64);
    0.5 * (par.n_target / par.kernel.unit_ball()).powf(1.0 / d as f64) * dx
}

/// Give every gas particle of `p` without a positive density or smoothing length the SPH
/// values, solved with `par` (for snapshots written by other codes, e.g. without `Density`).
/// Returns how many particles were filled. Open boundaries: a periodic box is treated as open,
/// which only changes particles within 2h of its faces.
pub fn fill_missing(p: &mut crate::particles::Particles, par: &SphParams) -> usize {
    let ng = p.n_gas();
    let missing: Vec<usize> = (0..ng).filter(|&i| !(p.gas.rho[i] > 0.0 && p.gas.h[i] > 0.0)).collect();
    if missing.is_empty() {
        return 0;
    }
    let tree = Tree::build(&p.pos[..ng], &vec![0.0; ng], None, crate::tree::Boundary::open());
    let h0 = initial_h(&p.pos[..ng], par);
    let h_in: Vec<f64> = missing.iter().map(|&i| p.gas.h[i]).collect();
    let res = {
        let inp = DensityInput { pos: &p.pos[..ng], vel: &p.vel[..ng], mass: &p.mass[..ng], h: &p.gas.h };
        density(par, &tree, &inp, &missing, h0)
    };
    for ((&i, r), h) in missing.iter().zip(res).zip(h_in) {
        p.gas.rho[i] = r.rho;
        p.gas.h[i] = if h > 0.0 { h } else { r.h };
    }
    missing.len()
}

/// Kernel sums of particle a at smoothing length h over the candidate list; `full` adds ∇·v,
/// ∇×v and the hook's sums (the last pass, at the converged h).
#[allow(clippy::too_many_arguments)]
fn sums<K: KernelEval, H: DensityHook>(
    par: &SphParams,
    kern: &K,
    inp: &DensityInput,
    hook: &H,
    a: usize,
    h: f64,
    cand: &[Hit],
    full: bool,
) -> (DensityResult<H::Sum>, f64) {
    let mut rho = 0.0;
    let mut drho_dh = 0.0;
    let mut div = 0.0;
    let mut curl = [0.0; 3];
    let mut extra = H::Sum::default();
    let with_hook = full && H::ACTIVE;
    let mut inside = 0;
    let va = inp.vel[a];
    for hit in cand {
        if hit.r >= 2.0 * h {
            continue;
        }
        inside += 1;
        let b = hit.j;
        let v_ab = [va[0] - inp.vel[b][0], va[1] - inp.vel[b][1], va[2] - inp.vel[b][2]];
        let (w, dwh, d, c) = if full {
            density_terms_with(kern, inp.mass[b], v_ab, hit.dx, hit.r, h)
        } else {
            let k = kern.eval(hit.r, h);
            (inp.mass[b] * k.w, inp.mass[b] * k.dw_dh, 0.0, [0.0; 3])
        };
        if with_hook {
            hook.pair(&mut extra, a, b, inp.mass[b], kern.grad(hit.dx, hit.r, h));
        }
        rho += w;
        drho_dh += dwh;
        div += d;
        for k in 0..3 {
            curl[k] += c[k];
        }
    }
    let d = par.kernel.dim as f64;
    let omega = if rho > 0.0 { 1.0 + h / (d * rho) * drho_dh } else { 1.0 };
    let res = DensityResult {
        h,
        rho,
        omega,
        div_v: if rho > 0.0 { div / rho } else { 0.0 },
        curl_v: if rho > 0.0 { (curl[0] * curl[0] + curl[1] * curl[1] + curl[2] * curl[2]).sqrt() / rho } else { 0.0 },
        extra: if with_hook { hook.finish(extra, rho) } else { extra },
        n_ngb: 0.0,
        n_inside: inside,
        converged: false,
        searched: 0.0,
    };
    (res, drho_dh)
}

#[allow(clippy::too_many_arguments)]
fn solve_one<K: KernelEval, H: DensityHook>(
    par: &SphParams,
    kern: &K,
    tree: &Tree,
    inp: &DensityInput,
    hook: &H,
    a: usize,
    h0: f64,
    cand: &mut Vec<Hit>,
) -> DensityResult<H::Sum> {
    let d = par.kernel.dim as i32;
    let vd = par.kernel.unit_ball();
    let ma = inp.mass[a];
    let target = par.n_target;
    let mut h = h0.max(par.h_min).max(1e-300);
    let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
    let mut reach = 0.0;
    let mut searched: f64 = 0.0;
    let mut converged = false;
    for _ in 0..200 {
        if 2.0 * h > reach || 2.0 * h < 0.4 * reach {
            reach = 2.0 * h * 1.2;
            searched = searched.max(reach);
            tree.within(inp.pos[a], reach, cand);
        }
        let (s, drho_dh) = sums(par, kern, inp, hook, a, h, cand, false);
        let n = vd * (2.0 * h).powi(d) * s.rho / ma;
        let dn = vd * 2f64.powi(d) * (d as f64 * h.powi(d - 1) * s.rho + h.powi(d) * drho_dh) / ma;
        let err = n - target;
        if err.abs() <= par.n_tolerance {
            converged = true;
            break;
        }
        if h <= par.h_min && err > 0.0 {
            h = par.h_min;
            converged = true;
            break;
        }
        if err < 0.0 && s.n_inside == tree.total() {
            break; // the kernel already covers every particle: the target cannot be reached
        }
        if err < 0.0 {
            lo = lo.max(h);
        } else {
            hi = hi.min(h);
        }
        let newton = if dn > 0.0 { h - err / dn } else { f64::NAN };
        h = if newton > lo && newton < hi && newton.is_finite() {
            newton
        } else if hi.is_finite() && lo > 0.0 {
            0.5 * (lo + hi)
        } else if err < 0.0 {
            h * 1.26
        } else {
            h * 0.79
        };
        h = h.max(par.h_min);
        if hi.is_finite() && (hi - lo) <= 1e-14 * hi {
            break;
        }
    }
    if 2.0 * h > reach {
        tree.within(inp.pos[a], 2.0 * h, cand);
        searched = searched.max(2.0 * h);
    }
    let (mut res, _) = sums(par, kern, inp, hook, a, h, cand, true);
    res.n_ngb = vd * (2.0 * h).powi(d) * res.rho / ma;
    res.converged = converged;
    res.searched = searched;
    res
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SphConfig;
    use crate::tree::Boundary;

    #[test]
    fn uniform_periodic_lattice_has_exact_density_and_target_neighbours() {
        for dim in 1..=3usize {
            let n1 = match dim {
                1 => 64,
                2 => 24,
                _ => 12,
            };
            let dxl = 1.0 / n1 as f64;
            let mut pos = Vec::new();
            let nz = if dim == 3 { n1 } else { 1 };
            let ny = if dim >= 2 { n1 } else { 1 };
            for k in 0..nz {
                for j in 0..ny {
                    for i in 0..n1 {
                        let p = [(i as f64 + 0.5) * dxl, (j as f64 + 0.5) * dxl, (k as f64 + 0.5) * dxl];
                        let mut q = [0.0; 3];
                        q[..dim].copy_from_slice(&p[..dim]);
                        pos.push(q);
                    }
                }
            }
            let n = pos.len();
            let m = 2.0 / n as f64; // ρ = 2
            let mass = vec![m; n];
            let vel: Vec<[f64; 3]> = pos.iter().map(|p| [3.0 * p[0], -p[1], 0.5 * p[2]]).collect();
            let h = vec![0.0; n];
            let mut l = [1.0; 3];
            for v in l.iter_mut().skip(dim) {
                *v = 100.0;
            }
            let b = Boundary::periodic(l);
            let tree = Tree::build(&pos, &vec![0.0; n], None, b);
            let par = SphParams::from_config(&SphConfig::default(), dim);
            let inp = DensityInput { pos: &pos, vel: &vel, mass: &mass, h: &h };
            let active: Vec<usize> = (0..n).collect();
            let res = density(&par, &tree, &inp, &active, 0.05);
            for r in &res {
                assert!(r.converged);
                assert!((r.n_ngb - par.n_target).abs() <= par.n_tolerance * 1.0001);
                assert!((r.rho - 2.0).abs() < 0.02 * 2.0, "{dim}D rho {}", r.rho);
                // interior (non-wrapping) particles see a linear velocity field: ∇·v exact-ish
            }
            let mid = (0..n)
                .min_by(|&i, &j| {
                    let d = |k: usize| (0..dim).map(|c| (pos[k][c] - 0.5).powi(2)).sum::<f64>();
                    d(i).total_cmp(&d(j))
                })
                .unwrap();
            let expect_div = [3.0, 2.0, 2.5][dim - 1];
            // periodic wrap breaks the linear field only near the faces; test a central particle
            let c = res[mid];
            if pos[mid].iter().take(dim).all(|x| (x - 0.5).abs() < 0.3) {
                // the SPH gradient of a linear field on a lattice is exact only for h = Δx (1D)
                assert!((c.div_v - expect_div).abs() < 0.03 * expect_div, "{dim}D div {}", c.div_v);
            }
        }
    }
}
