//! The collisionless particles of a problem and their gravity, on one rank or cut among ranks.
//!
//! With the tree solver on several MPI ranks ([`Bodies::new`]) each rank holds only its domain's
//! particles and the forces come from the distributed tree (`gravity::tree::dist`), which gives
//! the one-rank forces bit for bit. Each rebuild of the tree re-cuts the domain by the measured
//! walk cost and moves the particles to their new owners; the particles of a rank are kept in the
//! one-rank order. Diagnostics and outputs see every particle in the one-rank order
//! ([`Bodies::gathered`]), so the files are those of one rank. Otherwise (one rank, or another
//! solver) the particles are all here and the solver is the configured one (stage 1 shares its
//! loops among the ranks).

use crate::gravity::tree::dist::DistTreeGravity;
use crate::gravity::{GravitySolver, TreeParams};
use crate::parallel::domain::{redistribute, Domain};
use crate::parallel::{Comm, Pack};
use crate::particles::{Kind, Particles};
use std::borrow::Cow;

/// How the forces are found.
enum Gravity {
    /// All particles here, the configured solver.
    Whole(Box<dyn GravitySolver>),
    /// This rank's share, the distributed tree.
    Cut(Box<Cut>),
}

/// The state of a rank's share of cut bodies.
struct Cut {
    solver: DistTreeGravity,
    prm: TreeParams,
    domain: Domain,
    /// Per local particle: its index in the one-rank set, |a| of the last call, and the
    /// interactions of its last walk (the cost that balances the domains).
    idx: Vec<usize>,
    a_old: Vec<f64>,
    cost: Vec<f64>,
}

/// The particles of a collisionless problem with their gravity.
pub struct Bodies {
    /// This rank's particles (all of them unless cut).
    pub p: Particles,
    gravity: Gravity,
    n_total: usize,
    /// Every index of `p`: the targets of each force computation.
    every: Vec<usize>,
}

/// A particle as it moves between ranks.
struct Body {
    idx: usize,
    id: u64,
    mass: f64,
    pos: [f64; 3],
    vel: [f64; 3],
    eps: f64,
    a_old: f64,
    cost: f64,
}

impl Pack for Body {
    fn pack(&self, out: &mut Vec<f64>) {
        self.idx.pack(out);
        self.id.pack(out);
        out.push(self.mass);
        self.pos.pack(out);
        self.vel.pack(out);
        out.extend([self.eps, self.a_old, self.cost]);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let (idx, id, mass) = (usize::unpack(w), u64::unpack(w), f64::unpack(w));
        let (pos, vel) = (<[f64; 3]>::unpack(w), <[f64; 3]>::unpack(w));
        Body { idx, id, mass, pos, vel, eps: f64::unpack(w), a_old: f64::unpack(w), cost: f64::unpack(w) }
    }
}

impl Bodies {
    /// The collisionless set `all` (the same on every rank) with the configured `solver` and
    /// its tree parameters `tree` (when the solver is the tree): cut among the ranks when there
    /// are several and the solver is the tree, whole otherwise.
    pub fn new(comm: &dyn Comm, all: Particles, solver: Box<dyn GravitySolver>, tree: Option<TreeParams>) -> Self {
        let n_total = all.len();
        let (Some(prm), true) = (tree, comm.size() > 1) else {
            let every = (0..n_total).collect();
            return Bodies { p: all, gravity: Gravity::Whole(solver), n_total, every };
        };
        assert!(all.kind.iter().all(|&k| k != Kind::Gas), "cut bodies are collisionless");
        let mine: Vec<usize> = (comm.rank()..n_total).step_by(comm.size()).collect();
        let bodies = mine
            .iter()
            .map(|&i| Body {
                idx: i,
                id: all.id[i],
                mass: all.mass[i],
                pos: all.pos[i],
                vel: all.vel[i],
                eps: all.softening[i],
                a_old: 0.0,
                cost: 1.0,
            })
            .collect();
        let empty = Domain { cube: crate::parallel::domain::Cube { center: [0.0; 3], half: 0.0 }, cuts: Vec::new() };
        let gravity = Gravity::Cut(Box::new(Cut {
            solver: DistTreeGravity::new(),
            prm,
            domain: empty,
            idx: Vec::new(),
            a_old: Vec::new(),
            cost: Vec::new(),
        }));
        let mut b = Bodies { p: Particles::new(all.dim), gravity, n_total, every: Vec::new() };
        b.install(comm, bodies);
        b
    }

    /// Whether the particles are cut among the ranks (else all are here).
    pub fn is_cut(&self) -> bool {
        matches!(self.gravity, Gravity::Cut(_))
    }

    /// Re-cut the domain by cost and take this rank's bodies from `bodies` (collective).
    fn install(&mut self, comm: &dyn Comm, bodies: Vec<Body>) {
        let Gravity::Cut(c) = &mut self.gravity else { return };
        let Cut { prm, domain, idx, a_old, cost, .. } = &mut **c;
        let min_split = prm.leaf_size.max(prm.group_size);
        let mine = match redistribute(comm, bodies, |b| b.pos, |b| b.cost, |b| b.idx as u64, min_split) {
            Ok((d, mine)) => {
                *domain = d;
                mine
            }
            Err(none) => none,
        };
        let mut p = Particles::new(self.p.dim);
        p.reserve(mine.len());
        for b in &mine {
            p.push(Kind::DarkMatter, b.id, b.mass, b.pos, b.vel);
            *p.softening.last_mut().expect("pushed") = b.eps;
        }
        *idx = mine.iter().map(|b| b.idx).collect();
        *a_old = mine.iter().map(|b| b.a_old).collect();
        *cost = mine.iter().map(|b| b.cost).collect();
        self.every = (0..p.len()).collect();
        self.p = p;
    }

    /// This rank's bodies as they travel.
    fn take_bodies(&mut self) -> Vec<Body> {
        let Gravity::Cut(c) = &self.gravity else { return Vec::new() };
        let Cut { idx, a_old, cost, .. } = &**c;
        let p = &self.p;
        (0..p.len())
            .map(|k| Body {
                idx: idx[k],
                id: p.id[k],
                mass: p.mass[k],
                pos: p.pos[k],
                vel: p.vel[k],
                eps: p.softening[k],
                a_old: a_old[k],
                cost: cost[k],
            })
            .collect()
    }

    /// Accelerations and potentials of every particle of this rank into `acc` and `pot` (in the
    /// order of `p`, which a re-cut before the walk may change); returns the interactions of all
    /// ranks. Collective.
    pub fn forces(&mut self, comm: &dyn Comm, acc: &mut Vec<[f64; 3]>, pot: &mut Vec<f64>) -> u64 {
        if let Gravity::Cut(c) = &self.gravity {
            if c.solver.rebuild_due(&c.prm, self.n_total) {
                let bodies = self.take_bodies();
                self.install(comm, bodies);
            }
        }
        match &mut self.gravity {
            Gravity::Whole(s) => {
                acc.resize(self.p.len(), [0.0; 3]);
                pot.resize(self.p.len(), 0.0);
                s.compute(&self.p, &self.every, acc, pot);
                s.interactions()
            }
            Gravity::Cut(c) => {
                let Cut { solver, prm, domain, a_old, cost, .. } = &mut **c;
                let f = solver.compute(comm, domain, &self.p, &self.every, a_old, prm);
                for (k, a) in f.acc.iter().enumerate() {
                    a_old[k] = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
                }
                cost.iter_mut().zip(&f.cost).for_each(|(c, &n)| *c = n as f64);
                let mut inter = [f.interactions as f64];
                comm.all_reduce(&mut inter, crate::parallel::Reduce::Sum);
                (*acc, *pot) = (f.acc, f.pot);
                inter[0] as u64
            }
        }
    }

    /// Every particle of all ranks in the one-rank order, with `acc` and `pot` (this rank's, in
    /// the order of `p`) set, on every rank: `p` itself when whole, a gathered copy when cut.
    /// Collective.
    pub fn gathered(&mut self, comm: &dyn Comm, acc: &[[f64; 3]], pot: &[f64]) -> Cow<'_, Particles> {
        let Gravity::Cut(c) = &self.gravity else {
            self.p.acc.copy_from_slice(acc);
            self.p.pot.copy_from_slice(pot);
            return Cow::Borrowed(&self.p);
        };
        let mut w = Vec::with_capacity(14 * self.p.len());
        for k in 0..self.p.len() {
            c.idx[k].pack(&mut w);
            self.p.id[k].pack(&mut w);
            w.extend([self.p.mass[k], self.p.softening[k], pot[k]]);
            self.p.pos[k].pack(&mut w);
            self.p.vel[k].pack(&mut w);
            acc[k].pack(&mut w);
        }
        let words = comm.all_gather(&w);
        let mut rows: Vec<&[f64]> = words.chunks_exact(14).collect();
        // the index and the ID travel as bit patterns (`Pack` for 64-bit integers)
        let int = |x: f64| x.to_bits();
        rows.sort_by_key(|r| int(r[0]));
        let mut p = Particles::new(self.p.dim);
        p.reserve(rows.len());
        for r in rows {
            p.push(Kind::DarkMatter, int(r[1]), r[2], [r[5], r[6], r[7]], [r[8], r[9], r[10]]);
            *p.softening.last_mut().expect("pushed") = r[3];
            *p.pot.last_mut().expect("pushed") = r[4];
            *p.acc.last_mut().expect("pushed") = [r[11], r[12], r[13]];
        }
        Cow::Owned(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::samples::plummer_sphere;
    use crate::gravity::tree::TreeGravity;
    use crate::parallel::local::run_local;

    /// Leapfrog `steps` steps of `dt` and return every particle's position, velocity and
    /// potential in the one-rank order.
    fn leapfrog(comm: &dyn Comm, b: &mut Bodies, steps: usize, dt: f64) -> Vec<[u64; 7]> {
        let (mut acc, mut pot) = (Vec::new(), Vec::new());
        b.forces(comm, &mut acc, &mut pot);
        for _ in 0..steps {
            for (k, a) in acc.iter().enumerate() {
                for c in 0..3 {
                    b.p.vel[k][c] += 0.5 * dt * a[c];
                    b.p.pos[k][c] += dt * b.p.vel[k][c];
                }
            }
            b.forces(comm, &mut acc, &mut pot);
            for (k, a) in acc.iter().enumerate() {
                for c in 0..3 {
                    b.p.vel[k][c] += 0.5 * dt * a[c];
                }
            }
        }
        let p = b.gathered(comm, &acc, &pot);
        (0..p.len())
            .map(|i| {
                let (x, v) = (p.pos[i], p.vel[i]);
                [x[0], x[1], x[2], v[0], v[1], v[2], p.pot[i]].map(f64::to_bits)
            })
            .collect()
    }

    /// A Plummer sphere integrated for 40 steps (several re-cuts and migrations, the tree kept
    /// and refreshed between rebuilds) on 2 and 3 thread ranks ends bit for bit where the
    /// one-rank tree takes it.
    #[test]
    fn cut_bodies_move_as_the_whole_set() {
        let all = plummer_sphere(2000, 1.0, 0.02, 9);
        let mut prm = TreeParams::new(1.0);
        prm.rebuild_fraction = 2.5; // rebuild every third call, refresh between
        let mut whole = Bodies::new(&crate::parallel::Serial, all.clone(), Box::new(TreeGravity::new(prm)), None);
        assert!(!whole.is_cut());
        let want = leapfrog(&crate::parallel::Serial, &mut whole, 40, 0.02);
        for ranks in 2..=3 {
            let got = run_local(ranks, |comm| {
                let mut b = Bodies::new(comm, all.clone(), Box::new(TreeGravity::new(prm)), Some(prm));
                assert!(b.is_cut() && b.p.len() < all.len());
                leapfrog(comm, &mut b, 40, 0.02)
            });
            for g in got {
                assert!(g == want, "{ranks} ranks: the cut run left the one-rank trajectory");
            }
        }
    }
}
