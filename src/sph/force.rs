//! The force loop (gather–scatter over max(2h_a, 2h_b)): dv/dt eq. (6), du/dt eq. (7), the
//! maximum signal velocity for the Courant condition, and the smallest and largest time bins
//! among the neighbours (for the Saitoh & Makino limiter).
//!
//! Each active particle's sums are formed by one thread in the tree's fixed neighbour order, so
//! the result does not depend on the number of threads. Other physics adds its pair terms
//! through a [`ForceHook`] (MHD: eq. 12 dB/dt, eq. 13 magnetic force), monomorphised into the
//! loop; its per-particle sums come back in [`ForceSum::extra`].
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::hooks::{ForceHook, NoHook};
use super::pair::{hydro_with, Monaghan, PairGeometry, Side, SignalVelocity, ViscosityLaw};
use super::{GasState, SphParams};
use crate::config::{KernelKind, ViscosityForm};
use crate::kernel::{CubicSplineShape, KernelEval, Static3, WendlandC2Shape, WendlandC4Shape};
use crate::parallel::Pack;
use crate::tree::{Hit, Tree};

/// Inputs of the force loop (arrays indexed by gas index).
#[derive(Debug, Clone, Copy)]
pub struct ForceInput<'a> {
    /// Positions.
    pub pos: &'a [[f64; 3]],
    /// Velocities predicted to the current time.
    pub vel: &'a [[f64; 3]],
    /// Masses.
    pub mass: &'a [f64],
    /// Smoothing lengths.
    pub h: &'a [f64],
    /// Densities.
    pub rho: &'a [f64],
    /// Internal energies predicted to the current time.
    pub u: &'a [f64],
    /// Grad-h Ω (ones with the symmetrised kernel).
    pub omega: &'a [f64],
    /// Pressure, wave speed and viscosity switch.
    pub state: &'a GasState,
    /// Time bin of every gas particle (for the bin limiter).
    pub bin: &'a [u8],
    /// Hubble rate H of the flow H r taken out of `vel` (0 = `vel` holds the full velocities);
    /// see [`hydro`].
    pub hubble: f64,
}

/// Accumulated right-hand sides of one particle, with the hook's sums `E` (`()` for hydro).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceSum<E = ()> {
    /// Acceleration dv/dt (hydro plus the hook's).
    pub acc: [f64; 3],
    /// du/dt (hydro plus the hook's).
    pub du_dt: f64,
    /// The hook's own sums (e.g. dB/dt).
    pub extra: E,
    /// Largest pair signal velocity.
    pub vsig: f64,
    /// Smallest time bin among the neighbours.
    pub min_bin: u8,
    /// Largest time bin among the neighbours: the integrator's time-bin limiter searches the
    /// tree again only for particles whose neighbours may need waking (no lists are kept).
    pub max_bin: u8,
}

impl<E: Pack> Pack for ForceSum<E> {
    fn pack(&self, out: &mut Vec<f64>) {
        self.acc.pack(out);
        self.du_dt.pack(out);
        self.extra.pack(out);
        self.vsig.pack(out);
        self.min_bin.pack(out);
        self.max_bin.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        ForceSum {
            acc: <[f64; 3]>::unpack(w),
            du_dt: f64::unpack(w),
            extra: E::unpack(w),
            vsig: f64::unpack(w),
            min_bin: u8::unpack(w),
            max_bin: u8::unpack(w),
        }
    }
}

impl<E> ForceSum<E> {
    #[inline]
    fn add_hydro(&mut self, dv: [f64; 3], du: f64, vsig: f64) {
        for c in 0..3 {
            self.acc[c] += dv[c];
        }
        self.du_dt += du;
        self.vsig = self.vsig.max(vsig);
    }
}

/// Side of a pair for gas index i.
#[inline]
pub fn side(inp: &ForceInput, i: usize) -> Side {
    Side {
        m: inp.mass[i],
        v: inp.vel[i],
        rho: inp.rho[i],
        p: inp.state.p[i],
        u: inp.u[i],
        c: inp.state.c[i],
        h: inp.h[i],
        omega: inp.omega[i],
        f_visc: inp.state.f_visc[i],
    }
}

/// The neighbours b of gas particle `a` (at `x`, smoothing length `h`) that the force loop
/// sums over, in tree order: |x − x_b| < max(2h_a, 2h_b) (the tree's radii), b ≠ a, at a
/// nonzero distance. The integrator's time-bin limiter searches the same set.
#[inline]
pub fn for_each_neighbour(tree: &Tree, a: usize, x: [f64; 3], h: f64, mut f: impl FnMut(Hit)) {
    tree.for_each_symmetric(x, 2.0 * h, |hit| {
        if hit.j != a && hit.r > 0.0 {
            f(hit)
        }
    });
}

/// Run the force loop for the gas particles `active`. The tree must hold the gas particles with
/// search radius 2h. Results come in the order of `active`. Pure hydro: [`force_with`] and
/// [`NoHook`].
pub fn force(par: &SphParams, tree: &Tree, inp: &ForceInput, active: &[usize]) -> Vec<ForceSum> {
    force_with(par, tree, inp, &NoHook, active)
}

/// [`force`] with the pair terms of `hook` added to every pair after the hydro terms. The
/// kernel (3D shapes), viscosity law and grad-h choice are matched here once and the loop is
/// monomorphised over them; 1D and 2D problems use the run-time kernel.
pub fn force_with<H: ForceHook>(
    par: &SphParams,
    tree: &Tree,
    inp: &ForceInput,
    hook: &H,
    active: &[usize],
) -> Vec<ForceSum<H::Sum>> {
    let k = par.kernel;
    match (k.dim, k.kind) {
        (3, KernelKind::CubicSpline) => by_scheme(par, Static3::<CubicSplineShape>::default(), tree, inp, hook, active),
        (3, KernelKind::WendlandC2) => by_scheme(par, Static3::<WendlandC2Shape>::default(), tree, inp, hook, active),
        (3, KernelKind::WendlandC4) => by_scheme(par, Static3::<WendlandC4Shape>::default(), tree, inp, hook, active),
        _ => by_scheme(par, k, tree, inp, hook, active),
    }
}

/// Second stage of the dispatch: viscosity law and grad-h.
fn by_scheme<K: KernelEval, H: ForceHook>(
    par: &SphParams,
    k: K,
    tree: &Tree,
    inp: &ForceInput,
    hook: &H,
    active: &[usize],
) -> Vec<ForceSum<H::Sum>> {
    match (par.viscosity, par.grad_h) {
        (ViscosityForm::Monaghan, false) => force_in::<K, Monaghan, false, H>(par, k, tree, inp, hook, active),
        (ViscosityForm::Monaghan, true) => force_in::<K, Monaghan, true, H>(par, k, tree, inp, hook, active),
        (ViscosityForm::SignalVelocity, false) => {
            force_in::<K, SignalVelocity, false, H>(par, k, tree, inp, hook, active)
        }
        (ViscosityForm::SignalVelocity, true) => {
            force_in::<K, SignalVelocity, true, H>(par, k, tree, inp, hook, active)
        }
    }
}

/// The force loop with every scheme choice fixed at compile time.
fn force_in<K: KernelEval, V: ViscosityLaw, const GRAD_H: bool, H: ForceHook>(
    par: &SphParams,
    k: K,
    tree: &Tree,
    inp: &ForceInput,
    hook: &H,
    active: &[usize],
) -> Vec<ForceSum<H::Sum>> {
    // a rayon map, its targets shared among MPI ranks when there are several
    crate::parallel::map_shared(active, |&a| {
        let sa = side(inp, a);
        let mut sum = ForceSum { vsig: 2.0 * sa.c, min_bin: u8::MAX, ..Default::default() };
        for_each_neighbour(tree, a, inp.pos[a], sa.h, |hit| {
            let b = hit.j;
            let sb = side(inp, b);
            let g = PairGeometry::with(&k, hit.dx, hit.r, sa.h, sb.h);
            let f = hydro_with::<V, GRAD_H>(par, &sa, &sb, &g, inp.hubble);
            sum.add_hydro(f.dv, f.du, f.vsig);
            if H::ACTIVE {
                let (dv, du) = hook.pair(&mut sum.extra, a, b, &sa, &sb, &g, GRAD_H, f.vsig);
                for c in 0..3 {
                    sum.acc[c] += dv[c];
                }
                sum.du_dt += du;
            }
            sum.min_bin = sum.min_bin.min(inp.bin[b]);
            sum.max_bin = sum.max_bin.max(inp.bin[b]);
        });
        sum
    })
}
