//! Where a step's SPH loops find their neighbours: a tree over all the gas, which is here, or
//! (the particles cut among ranks) this rank's gas with ghosts from the others. The integrator
//! writes its step once for both ([`Loops::density`], [`Loops::force`] take the same hooks).

use super::domains::Domains;
use crate::sph::density::{density_with, DensityInput, DensityResult};
use crate::sph::force::{force_with, ForceInput, ForceSum};
use crate::sph::ghosts::{density_across_with, force_across_with, OwnGas};
use crate::sph::hooks::{DensityHook, ForceHook, Travels};
use crate::sph::SphParams;
use crate::tree::{Boundary, Tree};

/// The neighbour search of one step's SPH loops.
pub(super) enum Loops {
    /// All gas here: the tree over it (kept after the step for the bin limiter).
    Here(Tree),
    /// This rank's share of a cut set: the loops fetch ghosts (each call is collective).
    Across(Box<Domains>, Boundary),
}

impl Loops {
    /// `set` in the pieces the loops run over, each stored before the next: chunks of at most
    /// `chunk` here; across ranks one piece, so that every rank makes the same calls.
    pub fn chunks<'s>(&self, set: &'s [usize], chunk: usize) -> Vec<&'s [usize]> {
        match self {
            Loops::Here(_) => set.chunks(chunk).collect(),
            Loops::Across(..) => vec![set],
        }
    }

    /// The density loop for `set` with `hook`'s sums, as [`density_with`] gives them on one rank.
    pub fn density<H>(
        &self,
        par: &SphParams,
        inp: &DensityInput,
        hook: &H,
        set: &[usize],
        h_guess_default: f64,
    ) -> Vec<DensityResult<H::Sum>>
    where
        H: DensityHook + Travels,
        H::Extended: DensityHook<Sum = H::Sum>,
    {
        match self {
            Loops::Here(tree) => density_with(par, tree, inp, hook, set, h_guess_default),
            Loops::Across(d, boundary) => {
                let id = &d.idx[..inp.pos.len()];
                let gas = OwnGas { id, pos: inp.pos, vel: inp.vel, mass: inp.mass, h: inp.h };
                density_across_with(&*d.comm, par, &gas, hook, *boundary, set, h_guess_default).results
            }
        }
    }

    /// The force loop's search radii, the supports 2h (after the density loop set h).
    pub fn set_support(&mut self, support: &[f64]) {
        if let Loops::Here(tree) = self {
            tree.set_radius(support);
        }
    }

    /// The force loop for `set` with `hook`'s terms, as [`force_with`] gives them on one rank.
    pub fn force<H>(&self, par: &SphParams, inp: &ForceInput, hook: &H, set: &[usize]) -> Vec<ForceSum<H::Sum>>
    where
        H: ForceHook + Travels,
        H::Extended: ForceHook<Sum = H::Sum>,
    {
        match self {
            Loops::Here(tree) => force_with(par, tree, inp, hook, set),
            Loops::Across(d, boundary) => {
                let ids = &d.idx[..inp.pos.len()];
                force_across_with(&*d.comm, par, ids, inp, hook, *boundary, set).results
            }
        }
    }
}
