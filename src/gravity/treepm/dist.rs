//! TreePM's long range for particles cut among ranks (MPI stage 2): the mesh of [`super::TreePm`]
//! solved in x-slabs ([`SlabPm`]), so that each rank holds only its share of the mesh and of the
//! particles, with the forces **bit-identical to the one-rank TreePM's**.
//!
//! The short range is the distributed tree ([`crate::gravity::tree::dist`]) walked with
//! [`TreePmParams::short_range_tree`]; this module adds what [`super::TreePm`] adds to its tree:
//! - the mesh is solved again when `pm_min_active` of **all ranks'** particles are active (the
//!   one-rank rule with the totals), and its potential is interpolated otherwise;
//! - the potential's constant terms use the total mass, summed once in the one-rank order by
//!   the caller (the one-rank solver sums the same masses in the same order at every call);
//! - the long range is added to the short range as [`super::TreePm`] adds it (one pure
//!   function for both).
//!
//! The caller keeps the relative criterion's |a_old| from the sum, as the one-rank solver does.

use super::{add_long_range, TreePmParams};
use crate::gravity::pm::SlabPm;
use crate::io::checkpoint::Record;
use crate::parallel::Comm;
use crate::particles::Particles;

/// The long range of a TreePM run cut among ranks (module docs).
#[derive(Debug)]
pub struct CutLongRange {
    params: TreePmParams,
    slab: SlabPm,
    /// Whether the mesh has been solved.
    solved: bool,
    /// The background and self terms of the potential ([`TreePmParams::constants`]).
    constants: (f64, f64),
    /// All ranks' mass, summed in the one-rank order (kept for checkpoints).
    m_tot: f64,
}

impl CutLongRange {
    /// The long range of a solver with `params` among the ranks of `comm`, for particles of
    /// total mass `m_tot` (summed in the one-rank order: it sets the potential's bits).
    pub fn new(params: TreePmParams, comm: &dyn Comm, m_tot: f64) -> Self {
        let slab = SlabPm::new(params.mesh(), comm);
        CutLongRange { params, slab, solved: false, constants: params.constants(m_tot), m_tot }
    }

    /// A long range with the same parameters and total mass, not yet solved.
    pub fn fresh(&self, comm: &dyn Comm) -> Self {
        Self::new(self.params, comm, self.m_tot)
    }

    /// Add the long range to the short-range accelerations `acc` and potentials `pot` of this
    /// rank's `active` particles of `p` (in the order of `active`). `order` holds each local
    /// particle's one-rank index; `active_total` and `n_total` count the active and all
    /// particles of all ranks. Collective; returns whether the mesh was solved.
    #[allow(clippy::too_many_arguments)]
    pub fn add(
        &mut self,
        comm: &dyn Comm,
        p: &Particles,
        active: &[usize],
        order: &[u64],
        (active_total, n_total): (usize, usize),
        acc: &mut [[f64; 3]],
        pot: &mut [f64],
    ) -> bool {
        let solve = self.params.mesh_due(self.solved, active_total, n_total);
        if solve {
            self.slab.solve(comm, &p.pos, &p.mass, order);
            self.solved = true;
        }
        let at: Vec<[f64; 3]> = active.iter().map(|&i| p.pos[i]).collect();
        let long: Vec<[f64; 4]> =
            self.slab.interpolate(comm, &at).into_iter().map(|(a, f)| [a[0], a[1], a[2], f]).collect();
        add_long_range(acc, pot, &long, |k| p.mass[active[k]], self.constants);
        solve
    }

    /// What a checkpoint of this rank keeps: whether solved, the total mass and this rank's
    /// slab of the potential with its ghost planes.
    pub fn export_state(&self) -> Record<'_> {
        let mut r = Record::new();
        r.put_u64("solved", self.solved as u64);
        r.put_f64("m_tot", self.m_tot);
        r.put_u8s("phi_f32", self.slab.potential_bytes());
        r
    }

    /// The long range of [`CutLongRange::export_state`] of this rank of as many ranks.
    pub fn import_state(params: TreePmParams, comm: &dyn Comm, r: &Record) -> Result<Self, String> {
        let mut me = Self::new(params, comm, r.f64("m_tot")?);
        me.solved = r.u64("solved")? != 0;
        me.slab.set_potential_bytes(r.u8s("phi_f32", None)?)?;
        Ok(me)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Opening;
    use crate::gravity::samples::clustered_box;
    use crate::gravity::tree::dist::{scatter, DistTreeGravity};
    use crate::gravity::{GravitySolver, SofteningKernel, TreeParams, TreePm};
    use crate::parallel::local::run_local;

    fn params() -> TreePmParams {
        let tree = TreeParams { kernel: SofteningKernel::Spline, opening: Opening::Relative, ..TreeParams::new(1.0) };
        TreePmParams { tree, box_size: 1.0, pm_grid: 32, asmth: 1.25, rcut: 4.5, pm_min_active: 0.1 }
    }

    /// Three calls (all active, then few: the mesh is interpolated, not solved; then all again)
    /// of the cut short range plus long range on 1–3 thread ranks give the one-rank TreePM's
    /// accelerations and potentials bit for bit, with |a_old| kept from the sums as the one-rank
    /// solver keeps it.
    #[test]
    fn cut_treepm_is_bit_identical_to_one_rank() {
        let mut all = clustered_box(3000, 7);
        all.softening.iter_mut().for_each(|e| *e = 0.003);
        let prm = params();
        let m_tot: f64 = all.mass.iter().sum();
        let few = |i: usize| i % 37 == 3;
        let calls: [&(dyn Fn(usize) -> bool + Sync); 3] = [&|_| true, &few, &|_| true];
        let mut one = TreePm::new(prm);
        let want: Vec<Vec<_>> = calls
            .iter()
            .map(|sel| {
                let active: Vec<usize> = (0..all.len()).filter(|&i| sel(i)).collect();
                let (mut acc, mut pot) = (vec![[0.0; 3]; active.len()], vec![0.0; active.len()]);
                one.compute(&all, &active, &mut acc, &mut pot);
                active.into_iter().zip(acc.into_iter().zip(pot)).collect()
            })
            .collect();
        for ranks in [1, 2, 3] {
            let got = run_local(ranks, |comm| {
                let walk = prm.short_range_tree();
                let (domain, p, idx) = scatter(comm, &all, walk.leaf_size.max(walk.group_size));
                let order: Vec<u64> = idx.iter().map(|&i| i as u64).collect();
                let (mut tree, mut long) = (DistTreeGravity::new(), CutLongRange::new(prm, comm, m_tot));
                let mut a_old = vec![0.0; p.len()];
                let mut solves = Vec::new();
                let out: Vec<Vec<_>> = calls
                    .iter()
                    .map(|sel| {
                        let active: Vec<usize> = (0..p.len()).filter(|&i| sel(idx[i])).collect();
                        let n_active = (0..all.len()).filter(|&i| sel(i)).count();
                        let mut f = tree.compute(comm, &domain, &p, &active, &a_old, &walk);
                        let totals = (n_active, all.len());
                        solves.push(long.add(comm, &p, &active, &order, totals, &mut f.acc, &mut f.pot));
                        for (k, &i) in active.iter().enumerate() {
                            let a = f.acc[k];
                            a_old[i] = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                        }
                        active.iter().map(|&i| idx[i]).zip(f.acc.into_iter().zip(f.pot)).collect()
                    })
                    .collect();
                (out, solves)
            });
            let seen: Vec<usize> = (0..calls.len()).map(|c| got.iter().map(|g| g.0[c].len()).sum()).collect();
            assert_eq!(seen, want.iter().map(Vec::len).collect::<Vec<_>>(), "{ranks} ranks: every active particle");
            for (out, solves) in got {
                assert_eq!(solves, [true, false, true], "{ranks} ranks: the mesh is solved when enough are active");
                for (c, (got, want)) in out.iter().zip(&want).enumerate() {
                    for (i, f) in got {
                        let w = want.iter().find(|w| w.0 == *i).expect("active on one rank too");
                        assert!(*f == w.1, "{ranks} ranks, call {c}, particle {i}: {f:?} vs {:?}", w.1);
                    }
                }
            }
        }
    }
}
