//! The integrator on domains (MPI stage 2): each rank holds only the particles of its part of
//! space and advances them, and the run gives the one-rank run's particles **bit for bit**.
//!
//! What crosses the ranks, and why the bits do not change:
//! - **SPH (and MHD)**: the density and force loops run over the rank's own gas with ghosts
//!   from the others (`sph::ghosts`), whose sums equal one rank's bit for bit. The particles
//!   are ordered there by their one-rank index, which serves as their ID.
//! - **Gravity**: the distributed tree (`gravity::tree::dist`), kept and refreshed between
//!   rebuilds as the one-rank tree is, with the relative criterion's |a_old| and each
//!   particle's walk cost kept here; TreePM adds its long range from a mesh in slabs
//!   (`gravity::treepm::dist`), solved when the same share of all ranks' particles is active
//!   as on one rank.
//! - **Time bins**: the next tick is the smallest step end of all ranks; the bin limiter's
//!   wakers travel to the ranks whose gas they can reach, and each rank wakes its own particles
//!   within their reach (the force loop's neighbour condition, evaluated with the same
//!   separations as on one rank).
//! - **Migration**: at each rebuild of the gravity tree (at each block start without gravity)
//!   space is cut anew by the measured walk cost (`parallel::domain::redistribute`), and every
//!   per-particle variable of the integrator travels with its particle
//!   ([`Integrator::visit_columns`]); each rank keeps its particles in the one-rank order.
//! - **Diagnostics**: energies and outputs are formed from the gathered particles in the
//!   one-rank order ([`Integrator::whole`]), so their sums are one rank's too.
//!
//! Set up with [`Integrator::on_domains`] before the first step; a checkpoint of each rank's
//! share continues with [`Integrator::restore_on_domains`] on as many ranks. Self-gravity is
//! the tree solver or TreePM (its long range in slabs, `gravity::treepm::dist`); direct
//! summation does not run on domains.

use super::{IntegrateError, Integrator};
use crate::config::Config;
use crate::gravity::samples::evrard_sphere;
use crate::gravity::tree::dist::DistTreeGravity;
use crate::gravity::treepm::dist::CutLongRange;
use crate::gravity::{assign_softening, solver_from_config};
use crate::gravity::{DomainGravity, TreeParams};
use crate::io::checkpoint::Record;
use crate::parallel::domain::{Cube, Domain};
use crate::parallel::{share_of, Comm, Pack, Placement, Reduce};
use crate::particles::{Kind, Particles};
use crate::tree::Boundary;
use std::borrow::Cow;
use std::sync::Arc;

impl Pack for Kind {
    fn pack(&self, out: &mut Vec<f64>) {
        (*self as u8).pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        Kind::ALL[u8::unpack(w) as usize]
    }
}

/// A rank's share of the particles and what the cut needs.
pub(super) struct Domains {
    pub(super) comm: Arc<dyn Comm>,
    /// Particles and gas particles of all ranks.
    n_total: usize,
    ng_total: usize,
    /// Per local particle: its index in the one-rank set (gas first), the ID the SPH loops
    /// order by.
    pub(super) idx: Vec<u64>,
    /// Per local particle: the measured seconds of its last force computation (its share of
    /// the SPH step and of the gravity walk, the waits inside exchanges left out:
    /// [`crate::parallel::WorkClock`]); the cut balances them per tick of its step.
    cost: Vec<f64>,
    gravity: Option<CutGravity>,
    domain: Domain,
}

/// A rank's share of the cut as its checkpoint holds it ([`Integrator::restore_on_domains`]).
struct Share {
    n_total: usize,
    ng_total: usize,
    idx: Vec<u64>,
    cost: Vec<f64>,
    domain: Domain,
    /// The relative criterion's |a_old| (with self-gravity).
    a_old: Option<Vec<f64>>,
    /// TreePM's long range.
    long: Option<CutLongRange>,
}

/// The distributed tree (the walk's parameters `prm`) with the relative criterion's |a_old|
/// of each local particle, and TreePM's long range.
struct CutGravity {
    solver: DistTreeGravity,
    prm: TreeParams,
    a_old: Vec<f64>,
    long: Option<CutLongRange>,
}

/// Visits every per-particle array once, in a fixed order, saying whether it holds the gas
/// only (the first n_gas particles) or every particle.
pub(super) trait Columns {
    fn col<T: Pack + Copy + 'static>(&mut self, v: &mut Vec<T>, gas_only: bool);
}

/// Reads every per-particle array once, in the order of [`Columns`].
trait ReadColumns {
    fn read<T: Pack + Copy + 'static>(&mut self, v: &[T], gas_only: bool);
}

/// Every column of the particle set `$p`, in a fixed order, through `$c.$method(column,
/// gas_only)`: borrowed mutably with `mut` ([`Columns`]), else shared ([`ReadColumns`]). One
/// list for both, so that a gather packs the columns in the order a rebuild unpacks them.
macro_rules! particle_columns {
    ($p:expr, $c:expr, $method:ident $(, $m:ident)?) => {{
        $c.$method(&$($m)? $p.kind, false);
        $c.$method(&$($m)? $p.id, false);
        $c.$method(&$($m)? $p.mass, false);
        $c.$method(&$($m)? $p.pos, false);
        $c.$method(&$($m)? $p.vel, false);
        $c.$method(&$($m)? $p.acc, false);
        $c.$method(&$($m)? $p.pot, false);
        $c.$method(&$($m)? $p.softening, false);
        let g = &$($m)? $p.gas;
        for v in [&$($m)? g.u, &$($m)? g.du_dt, &$($m)? g.rho, &$($m)? g.h, &$($m)? g.div_v, &$($m)? g.curl_v] {
            $c.$method(v, true);
        }
        // the field columns exist on every rank or on none (`GasFields::drop_field`)
        if g.field_stored {
            $c.$method(&$($m)? g.div_b, true);
            $c.$method(&$($m)? g.psi, true);
            $c.$method(&$($m)? g.b, true);
            $c.$method(&$($m)? g.db_dt, true);
        }
    }};
}

/// Every column of the particle set.
fn visit_particles<C: Columns>(p: &mut Particles, c: &mut C) {
    particle_columns!(p, c, col, mut);
}

/// Every column of the particle set, read only.
fn read_particles<C: ReadColumns>(p: &Particles, c: &mut C) {
    particle_columns!(p, c, read);
}

/// Where a particle of a new order comes from: this rank's particle i, or particle j of the
/// block from rank r.
#[derive(Debug, Clone, Copy)]
enum Src {
    Own(usize),
    Got(usize, usize),
}

/// Packs, for each destination, the entries of its selected particles (ascending indices, so
/// that the gas comes first), column after column. A block is `[n, n_gas, the n one-rank
/// indices, then each column's n (gas columns: n_gas) entries]`.
struct Pick<'a> {
    sel: &'a [Vec<usize>],
    n_gas: usize,
    out: Vec<Vec<f64>>,
}

impl<'a> Pick<'a> {
    /// The blocks' headers for `sel`, with the one-rank indices `idx`.
    fn new(sel: &'a [Vec<usize>], n_gas: usize, idx: &[u64]) -> Self {
        let head = |s: &Vec<usize>| {
            let mut w = Vec::new();
            s.len().pack(&mut w);
            s.partition_point(|&i| i < n_gas).pack(&mut w);
            s.iter().for_each(|&i| idx[i].pack(&mut w));
            w
        };
        Pick { sel, n_gas, out: sel.iter().map(head).collect() }
    }
}

impl ReadColumns for Pick<'_> {
    fn read<T: Pack + Copy + 'static>(&mut self, v: &[T], gas_only: bool) {
        for (sel, out) in self.sel.iter().zip(&mut self.out) {
            let n = if gas_only { sel.partition_point(|&i| i < self.n_gas) } else { sel.len() };
            sel[..n].iter().for_each(|&i| v[i].pack(out));
        }
    }
}

impl Columns for Pick<'_> {
    fn col<T: Pack + Copy + 'static>(&mut self, v: &mut Vec<T>, gas_only: bool) {
        self.read(v, gas_only);
    }
}

/// A received block's particle count, gas count, and the rest of its words (the columns).
struct Block<'a> {
    n: usize,
    n_gas: usize,
    words: &'a [f64],
}

/// Split the blocks received from each rank into their one-rank indices and columns.
fn open_blocks<'a>(got: impl Iterator<Item = &'a [f64]>) -> (Vec<Block<'a>>, Vec<Vec<u64>>) {
    got.map(|b| {
        let mut w = b;
        let (n, n_gas) = (usize::unpack(&mut w), usize::unpack(&mut w));
        let idx = (0..n).map(|_| u64::unpack(&mut w)).collect();
        (Block { n, n_gas, words: w }, idx)
    })
    .unzip()
}

/// Rebuilds each visited column in a new order (`src`, the first `n_gas` gas), from this
/// rank's entries and the received blocks.
struct Rebuild<'a> {
    src: Vec<Src>,
    n_gas: usize,
    blocks: Vec<Block<'a>>,
}

impl Rebuild<'_> {
    /// The order of the particles with one-rank indices `own` (this rank's, by index) and of
    /// the blocks' (`got`), kept if `keep` says so, sorted by one-rank index.
    fn order(own: &[u64], keep: impl Fn(usize) -> bool, got: &[Vec<u64>]) -> Vec<(u64, Src)> {
        let mine = own.iter().enumerate().filter(|&(i, _)| keep(i)).map(|(i, &x)| (x, Src::Own(i)));
        let theirs =
            got.iter().enumerate().flat_map(|(r, g)| g.iter().enumerate().map(move |(j, &x)| (x, Src::Got(r, j))));
        let mut all: Vec<(u64, Src)> = mine.chain(theirs).collect();
        all.sort_unstable_by_key(|e| e.0);
        all
    }
}

impl Columns for Rebuild<'_> {
    fn col<T: Pack + Copy + 'static>(&mut self, v: &mut Vec<T>, gas_only: bool) {
        let got: Vec<Vec<T>> = (self.blocks.iter_mut())
            .map(|b| (0..if gas_only { b.n_gas } else { b.n }).map(|_| T::unpack(&mut b.words)).collect())
            .collect();
        let n = if gas_only { self.n_gas } else { self.src.len() };
        let new = self.src[..n].iter().map(|s| match *s {
            Src::Own(i) => v[i],
            Src::Got(r, j) => got[r][j],
        });
        *v = new.collect();
    }
}

/// The particles and gas particles of all ranks, after checking that the shares (this rank's:
/// `n` particles, `ng` of them gas, from one-rank index `first`) follow each other in rank order
/// and that all the gas comes before the rest. Every rank gets the same answer. Collective.
fn shares_in_order(comm: &dyn Comm, first: u64, n: usize, ng: usize) -> Result<(usize, usize), String> {
    let all = comm.all_gather(&[first as f64, n as f64, ng as f64]);
    let (mut next, mut gas, mut past_gas) = (0u64, 0usize, false);
    for (r, s) in all.chunks(3).enumerate() {
        let (first, n, ng) = (s[0] as u64, s[1] as usize, s[2] as usize);
        if first != next {
            return Err(format!(
                "rank {r}'s share starts at particle {first}, not at {next} where rank {r} - 1's ends"
            ));
        }
        if past_gas && ng > 0 {
            return Err(format!("rank {r}'s share holds gas after another rank's dark matter (gas comes first)"));
        }
        past_gas |= n > ng;
        (next, gas) = (next + n as u64, gas + ng);
    }
    Ok((next as usize, gas))
}

/// Gathers each column read from this rank's particles (a collective per column) and, where
/// the gather lands, puts the column of all ranks in the one-rank order `src` ((rank, local
/// index) per particle; the gas first) into `cols`, one boxed `Vec<T>` per column, for [`Fill`].
struct GatherColumns<'a, G: Fn(&[f64]) -> Vec<f64>> {
    gather: &'a G,
    /// Each rank's particles and gas particles (empty where the gather does not land).
    counts: Vec<(usize, usize)>,
    src: Vec<(usize, usize)>,
    n_gas: usize,
    cols: Vec<Box<dyn std::any::Any>>,
}

impl<G: Fn(&[f64]) -> Vec<f64>> ReadColumns for GatherColumns<'_, G> {
    fn read<T: Pack + Copy + 'static>(&mut self, v: &[T], gas_only: bool) {
        let mut words = Vec::new();
        v.iter().for_each(|x| x.pack(&mut words));
        let got = (self.gather)(&words);
        drop(words);
        if self.counts.is_empty() {
            return;
        }
        let mut w = &got[..];
        let per_rank: Vec<Vec<T>> = (self.counts.iter())
            .map(|&(n, n_gas)| (0..if gas_only { n_gas } else { n }).map(|_| T::unpack(&mut w)).collect())
            .collect();
        drop(got);
        let n = if gas_only { self.n_gas } else { self.src.len() };
        let col: Vec<T> = self.src[..n].iter().map(|&(r, j)| per_rank[r][j]).collect();
        self.cols.push(Box::new(col));
    }
}

/// Moves the columns [`GatherColumns`] made into a particle set, in the same order.
struct Fill<I: Iterator<Item = Box<dyn std::any::Any>>>(I);

impl<I: Iterator<Item = Box<dyn std::any::Any>>> Columns for Fill<I> {
    fn col<T: Pack + Copy + 'static>(&mut self, v: &mut Vec<T>, _gas_only: bool) {
        let col = self.0.next().expect("a gathered column for each column");
        *v = *col.downcast::<Vec<T>>().expect("the columns in the order they were gathered");
    }
}

/// Smallest cell the cut may split without gravity (any cut serves the SPH loops).
const HYDRO_MIN_SPLIT: usize = 16;

impl Integrator {
    /// Cut the particles among the ranks of `comm` (a no-op on one rank): from here each rank
    /// holds only its domain's particles, and the run gives the one-rank run's particles bit for
    /// bit (module docs). Self-gravity must be the tree solver or TreePM, with its parameters
    /// `gravity` (TreePM: in the periodic box of [`Integrator::with_comoving`] or of the
    /// boundary). Call it before the first step, after the other set-up calls; every rank passes
    /// the same particles, and keeps its [`share_of`] before the cut
    /// ([`Integrator::on_domains_from_share`] starts from the shares alone). Collective.
    pub fn on_domains(self, comm: &dyn Comm, gravity: Option<DomainGravity>) -> Result<Self, IntegrateError> {
        if comm.size() == 1 {
            return Ok(self);
        }
        let share = share_of(self.p.len(), comm.rank(), comm.size());
        let mut me = self.cut_setup(comm, gravity, None)?;
        let own: Vec<u64> = (0..me.p.len() as u64).collect();
        let src = Rebuild::order(&own, |i| share.contains(&i), &[]);
        me.rebuild(src, Vec::new());
        me.first_cut()
    }

    /// [`Integrator::on_domains`] from this rank's share of the particles alone: rank r holds
    /// the particles of the one-rank order from index `first` on, rank r + 1's follow them,
    /// and the gas of all ranks comes first (each rank's share of a gas-first set cut into
    /// consecutive pieces, as [`share_of`] cuts it; empty shares are allowed). The integrator is
    /// set up from the share with [`Integrator::new_on`]. The particles end as those of
    /// [`Integrator::on_domains`] on the whole set, bit for bit. Collective.
    pub fn on_domains_from_share(
        self,
        comm: &dyn Comm,
        gravity: Option<DomainGravity>,
        first: u64,
    ) -> Result<Self, IntegrateError> {
        if comm.size() == 1 && first == 0 {
            return Ok(self);
        }
        self.cut_setup(comm, gravity, Some(first))?.first_cut()
    }

    /// The cut's state, its costs even and its domain not yet cut: for the whole set on every
    /// rank (`share` None), or for the shares of all ranks, this rank's from one-rank index
    /// `share` (checked to be consecutive and gas-first).
    fn cut_setup(
        mut self,
        comm: &dyn Comm,
        gravity: Option<DomainGravity>,
        share: Option<u64>,
    ) -> Result<Self, IntegrateError> {
        let refuse = |why: &str| Err(IntegrateError::Setup(format!("the particles cannot be cut among ranks: {why}")));
        if self.initialised || self.steps > 0 {
            return refuse("the integrator has already stepped");
        }
        let (n, ng) = (self.p.len(), self.p.n_gas());
        let (first, (n_total, ng_total)) = match share.map(|first| (first, shares_in_order(comm, first, n, ng))) {
            None => (0, (n, ng)),
            Some((first, Ok(totals))) => (first, totals),
            Some((_, Err(why))) => return refuse(&why),
        };
        let gravity = match (self.gravity.is_some(), gravity) {
            (false, _) => None,
            (true, Some(DomainGravity::TreePm(prm))) if self.boundary != Boundary::periodic([prm.box_size; 3]) => {
                return refuse(&format!("TreePM needs the particles in its periodic box of side {}", prm.box_size))
            }
            (true, Some(spec)) => {
                // the one-rank TreePM sums the masses in this order at every call
                let long = match spec {
                    DomainGravity::TreePm(prm) => {
                        let place = if share.is_some() { Placement::Shares(comm) } else { Placement::Whole(comm) };
                        let m_tot = place.sum(&self.p.mass);
                        Some(CutLongRange::new(prm, comm, m_tot))
                    }
                    DomainGravity::Tree(_) => None,
                };
                Some(CutGravity { solver: DistTreeGravity::new(), prm: spec.walk(), a_old: vec![0.0; n], long })
            }
            (true, None) => return refuse(
                "on domains self-gravity must be the tree solver or TreePM (gravity.solver = \"tree\" or \"treepm\")",
            ),
        };
        self.gravity = None;
        let cube = Cube { center: [0.0; 3], half: 0.0 };
        self.domains = Some(Box::new(Domains {
            comm: comm.handle(),
            n_total,
            ng_total,
            idx: (first..first + n as u64).collect(),
            cost: vec![1.0; n],
            gravity,
            domain: Domain { cube, cuts: Vec::new() },
        }));
        self.size_gas_state();
        Ok(self)
    }

    /// The first cut, then the check that no two gas particles share a position (they share
    /// a key, so a rank; one rank's check of all its gas). Collective.
    fn first_cut(mut self) -> Result<Self, IntegrateError> {
        self.recut();
        let d = self.domains.as_ref().expect("cut");
        // the overlap of the smallest one-rank index, so every rank reports the same one
        let mine = match self.first_overlap().map(|(a, b)| (a, self.overlap_error(a, b))) {
            Some((i, IntegrateError::Overlap { a, b, pos })) => {
                vec![d.idx[i] as f64, a as f64, b as f64, pos[0], pos[1], pos[2]]
            }
            _ => vec![f64::INFINITY; 6],
        };
        let all = d.comm.all_gather(&mine);
        let first = all.chunks(6).min_by(|x, y| x[0].total_cmp(&y[0])).expect("one rank at least");
        if first[0].is_finite() {
            let (a, b) = (first[1] as u64, first[2] as u64);
            return Err(IntegrateError::Overlap { a, b, pos: [first[3], first[4], first[5]] });
        }
        Ok(self)
    }

    /// Set the potential of every local particle at the current positions, divided by
    /// `divide_by`, from fresh solvers (collective when cut; a no-op when not cut or without
    /// self-gravity). It is what a one-rank run computes on the whole set for its first energies
    /// row (`gravity::compute_all` of a fresh solver), bit for bit, without the whole set; the
    /// cut gravity's kept tree, |a_old| and measured costs are left as they were, so the first
    /// step is that of a run that did not ask.
    pub fn set_starting_potential(&mut self, divide_by: f64) {
        let Some(d) = self.domains.as_ref() else { return };
        let Some(g) = d.gravity.as_ref() else { return };
        let all: Vec<usize> = (0..self.p.len()).collect();
        let comm = &*d.comm;
        let mut f = DistTreeGravity::new().compute(comm, &d.domain, &self.p, &all, &vec![0.0; all.len()], &g.prm);
        if let Some(long) = &g.long {
            let totals = (d.n_total, d.n_total);
            long.fresh(comm).add(comm, &self.p, &all, &d.idx, totals, &mut f.acc, &mut f.pot);
        }
        for (i, phi) in f.pot.into_iter().enumerate() {
            self.p.pot[i] = phi / divide_by;
        }
    }

    /// The cut's state for this rank's checkpoint (None when not cut): the rank and rank
    /// count, the totals, the one-rank indices, the costs, the domain, the softening floor of
    /// h (set from all the gas) and the gravity's |a_old| and kept tree.
    pub(super) fn save_domains(&self) -> Option<Record<'_>> {
        let d = self.domains.as_ref()?;
        let mut r = Record::new();
        r.put_u64s("rank_of", vec![d.comm.rank() as u64, d.comm.size() as u64]);
        r.put_u64s("totals", vec![d.n_total as u64, d.ng_total as u64]);
        r.put_u64s("idx", &d.idx);
        r.put_f64s("cost", &d.cost);
        r.put_record("domain", d.domain.to_record());
        r.put_f64("h_floor", self.h_floor);
        if let Some(g) = &d.gravity {
            r.put_f64s("a_old", &g.a_old);
            r.put_record("tree", g.solver.export_state());
            if let Some(long) = &g.long {
                r.put_record("long_range", long.export_state());
            }
        }
        Some(r)
    }

    /// Continue a cut run from this rank's checkpoint `r` ([`Integrator::save_state`] of rank
    /// `comm.rank()` of a run cut among `comm.size()` ranks). Call it on an integrator set up as
    /// the saved one was, from this rank's saved particles, with the configuration `cfg` and
    /// the tree parameters of [`Integrator::on_domains`]; the run then continues bit for bit as
    /// if never stopped. A checkpoint of another rank count, or one a rank cannot read, is an
    /// error on every rank. Collective.
    pub fn restore_on_domains(
        mut self,
        comm: &dyn Comm,
        cfg: &Config,
        gravity: Option<DomainGravity>,
        r: &Record,
    ) -> Result<Self, IntegrateError> {
        let mine = self.restore_share(comm, cfg, gravity, r);
        if comm.any(mine.is_err()) {
            let why = mine.err().unwrap_or_else(|| "this rank's share is sound".into());
            return Err(IntegrateError::Setup(format!(
                "restoring rank {} of {}: the ranks' checkpoints cannot be continued together ({why})",
                comm.rank(),
                comm.size()
            )));
        }
        let share = mine.expect("checked");
        let gravity = match (gravity, share.a_old) {
            (Some(spec), Some(a_old)) => {
                let d = r.record("domains").expect("checked");
                let solver = DistTreeGravity::import_state(comm, d.record("tree").expect("checked"), &self.p)
                    .map_err(|e| IntegrateError::Setup(format!("restoring the gravity tree: {e}")))?;
                Some(CutGravity { solver, prm: spec.walk(), a_old, long: share.long })
            }
            _ => None,
        };
        let (n_total, ng_total, idx, cost, domain) =
            (share.n_total, share.ng_total, share.idx, share.cost, share.domain);
        self.domains = Some(Box::new(Domains { comm: comm.handle(), n_total, ng_total, idx, cost, gravity, domain }));
        self.size_gas_state();
        Ok(self)
    }

    /// [`Integrator::restore_on_domains`]'s reading of this rank's own share, checked against
    /// `comm`'s rank and rank count and against the particles (not collective): the integrator's
    /// state restored, the cut's returned.
    fn restore_share(
        &mut self,
        comm: &dyn Comm,
        cfg: &Config,
        gravity: Option<DomainGravity>,
        r: &Record,
    ) -> Result<Share, String> {
        let d = r.record("domains").map_err(|_| {
            "the checkpoint was written by a run on one rank (or not cut): continue it on one rank".to_string()
        })?;
        let (rank, ranks) = match d.u64s("rank_of", Some(2))? {
            &[a, b] => (a as usize, b as usize),
            _ => unreachable!("two values"),
        };
        if (rank, ranks) != (comm.rank(), comm.size()) {
            return Err(format!(
                "the checkpoint was written by rank {rank} of {ranks}: continue it on {ranks} ranks (the cut cannot \
                 change the rank count at a restart)"
            ));
        }
        if d.has("tree") != gravity.is_some() {
            return Err("the checkpoint and the run disagree on whether there is self-gravity".into());
        }
        let long = match gravity {
            Some(DomainGravity::TreePm(prm)) => {
                let saved =
                    d.record("long_range").map_err(|_| "the checkpoint has no TreePM long range".to_string())?;
                Some(CutLongRange::import_state(prm, comm, saved)?)
            }
            _ if d.has("long_range") => return Err("the checkpoint is of a TreePM run and this run is not".into()),
            _ => None,
        };
        // MHD state is restored when the saved run had it (every rank had, from all the gas)
        if r.has("b_kick") && self.mhd.is_none() {
            self.mhd = crate::mhd::MhdParams::from_config(&cfg.mhd)?;
            self.mhd_kick = self.mhd.map(|_| super::MhdKick::default());
        }
        self.gravity = None; // the cut's own tree is restored instead
        self.restore_state(r).map_err(|e| e.to_string())?;
        self.h_floor = d.f64("h_floor")?;
        let n = self.p.len();
        let totals = d.u64s("totals", Some(2))?;
        Ok(Share {
            n_total: totals[0] as usize,
            ng_total: totals[1] as usize,
            idx: d.u64s("idx", Some(n))?.to_vec(),
            cost: d.f64s("cost", Some(n))?.to_vec(),
            domain: Domain::from_record(d.record("domain")?)?,
            a_old: if gravity.is_some() { Some(d.f64s("a_old", Some(n))?.to_vec()) } else { None },
            long,
        })
    }

    /// The gas particles of all ranks (the count is kept: not collective).
    pub fn n_gas_total(&self) -> usize {
        self.domains.as_ref().map_or(self.p.n_gas(), |d| d.ng_total)
    }

    /// Whether the particles are cut among ranks ([`Integrator::on_domains`]).
    pub fn is_cut(&self) -> bool {
        self.domains.is_some()
    }

    /// Every per-particle variable of the integrator, in a fixed order: the particles' fields,
    /// the leapfrog's kicked values, the loops' per-particle results and bins, and (cut) the
    /// gravity's |a_old| and the walk costs. (The one-rank indices are reordered with them by
    /// [`Integrator::rebuild`].)
    pub(super) fn visit_columns<C: Columns>(&mut self, c: &mut C) {
        visit_particles(&mut self.p, c);
        c.col(&mut self.vel_kick, false);
        c.col(&mut self.u_kick, true);
        if let Some(k) = &mut self.mhd_kick {
            c.col(&mut k.b, true);
            c.col(&mut k.psi, true);
            c.col(&mut k.dpsi_dt, true);
        }
        let s = &mut self.state;
        for v in [&mut self.omega, &mut self.vsig, &mut s.p, &mut s.c, &mut s.f_visc] {
            c.col(v, true);
        }
        c.col(&mut self.min_nb_bin, true);
        c.col(&mut self.max_nb_bin, true);
        c.col(&mut self.bin, false);
        c.col(&mut self.ti_begin, false);
        c.col(&mut self.ti_end, false);
        c.col(&mut self.fixed, false);
        if let Some(d) = &mut self.domains {
            c.col(&mut d.cost, false);
            if let Some(g) = &mut d.gravity {
                c.col(&mut g.a_old, false);
            }
        }
    }

    /// The gas state is sized by the first force loop; a cut before it gives it its rows.
    fn size_gas_state(&mut self) {
        let ng = self.p.n_gas();
        for v in [&mut self.state.p, &mut self.state.c, &mut self.state.f_visc] {
            v.resize(ng, 0.0);
        }
    }

    /// Put this rank's particles in the order `src` (sorted by one-rank index), from its own
    /// and the received `blocks` ([`Pick`]).
    fn rebuild(&mut self, src: Vec<(u64, Src)>, blocks: Vec<Block>) {
        let d = self.domains.as_mut().expect("cut");
        let n_gas = src.partition_point(|e| (e.0 as usize) < d.ng_total);
        d.idx = src.iter().map(|e| e.0).collect();
        let mut rebuild = Rebuild { src: src.into_iter().map(|e| e.1).collect(), n_gas, blocks };
        self.visit_columns(&mut rebuild);
        self.sph_tree = None;
    }

    /// Cut space anew by the measured costs and move the particles to their owners, each rank's
    /// kept in the one-rank order; only the particles that change rank travel (collective).
    fn recut(&mut self) {
        let d = self.domains.as_mut().expect("cut");
        let min_split = d.gravity.as_ref().map_or(HYDRO_MIN_SPLIT, |g| g.prm.leaf_size.max(g.prm.group_size));
        let comm = Arc::clone(&d.comm);
        let Some(cube) = Cube::global(&*comm, &self.p.pos) else { return };
        let keys: Vec<u64> = self.p.pos.iter().map(|x| cube.key(x)).collect();
        // a particle's cost per tick: its last force computation's, spread over its step
        let rate = |i: usize| d.cost[i] / (1u64 << self.bin[i]) as f64;
        let mut by_key: Vec<(u64, f64)> = keys.iter().enumerate().map(|(i, &k)| (k, rate(i))).collect();
        by_key.sort_unstable_by_key(|e| e.0);
        let (k, c): (Vec<u64>, Vec<f64>) = by_key.into_iter().unzip();
        d.domain = Domain::balanced(&*comm, cube, &k, &c, min_split);
        let (me, ranks) = (comm.rank(), comm.size());
        let dest: Vec<usize> = keys.iter().map(|&k| d.domain.owner(k)).collect();
        let mut sel = vec![Vec::new(); ranks];
        dest.iter().enumerate().filter(|&(_, &r)| r != me).for_each(|(i, &r)| sel[r].push(i));
        self.size_gas_state();
        let d = self.domains.as_ref().expect("cut");
        let mut pick = Pick::new(&sel, self.p.n_gas(), &d.idx);
        self.visit_columns(&mut pick);
        let got = comm.all_to_all(&pick.out);
        drop(pick);
        let d = self.domains.as_ref().expect("cut");
        let (blocks, got_idx) = open_blocks(got.iter().map(|b| &b[..]));
        let src = Rebuild::order(&d.idx, |i| dest[i] == me, &got_idx);
        self.rebuild(src, blocks);
    }

    /// Cut and migrate when due: before each rebuild of the gravity tree, or at `block_start`
    /// without gravity (collective; every rank decides alike).
    pub(super) fn recut_if_due(&mut self, block_start: bool) {
        let Some(d) = &self.domains else { return };
        let due = match &d.gravity {
            Some(g) => g.solver.rebuild_due(&g.prm, d.n_total),
            None => block_start,
        };
        if due {
            self.recut();
        }
    }

    /// Gravity of this rank's `active` particles on domains (`active_total` of all ranks):
    /// (accelerations, potentials) in the order of `active`, the |a_old| and walk costs kept.
    /// None when not cut or no gravity.
    pub(super) fn cut_gravity(&mut self, active: &[usize], active_total: usize) -> Option<(Vec<[f64; 3]>, Vec<f64>)> {
        let d = self.domains.as_mut()?;
        let g = d.gravity.as_mut()?;
        let clock = crate::parallel::WorkClock::start();
        let mut f = g.solver.compute(&*d.comm, &d.domain, &self.p, active, &g.a_old, &g.prm);
        // the walk's own time (not the waits) shared by its interactions
        let per_interaction = clock.seconds() / f.cost.iter().sum::<u64>().max(1) as f64;
        if let Some(long) = &mut g.long {
            long.add(&*d.comm, &self.p, active, &d.idx, (active_total, d.n_total), &mut f.acc, &mut f.pot);
        }
        for (k, &i) in active.iter().enumerate() {
            g.a_old[i] = super::norm(f.acc[k]);
            d.cost[i] += f.cost[k] as f64 * per_interaction;
        }
        Some((f.acc, f.pot))
    }

    /// Start the measured cost of the `active` particles' force computation (cut): the SPH
    /// step's `seconds` shared equally by the active gas (the gravity walk adds its share).
    pub(super) fn note_sph_cost(&mut self, active: &[usize], gas_active: &[usize], seconds: f64) {
        let Some(d) = &mut self.domains else { return };
        active.iter().for_each(|&i| d.cost[i] = 0.0);
        let each = seconds / gas_active.len().max(1) as f64;
        gas_active.iter().for_each(|&i| d.cost[i] = each);
    }

    /// Every particle of all ranks in the one-rank order (the particles themselves when not
    /// cut). Collective when cut.
    pub fn whole(&self) -> Cow<'_, Particles> {
        self.gathered(false).expect("gathered on every rank")
    }

    /// [`Integrator::whole`] on rank 0 only (None on the other ranks when cut): what an output
    /// written by rank 0 needs, without every particle on every rank. Collective when cut.
    pub fn whole_on_root(&self) -> Option<Cow<'_, Particles>> {
        self.gathered(true)
    }

    /// [`Integrator::whole`], gathered onto rank 0 alone when `root_only`: column by column
    /// ([`GatherColumns`]), so that a rank holds the words of one column besides the particles.
    fn gathered(&self, root_only: bool) -> Option<Cow<'_, Particles>> {
        let Some(d) = &self.domains else { return Some(Cow::Borrowed(&self.p)) };
        let comm = &*d.comm;
        let gather = |w: &[f64]| if root_only { comm.gather_to_root(w) } else { comm.all_gather(w) };
        // each rank's counts and one-rank indices, then the order of all ranks' particles
        let mut head = Vec::with_capacity(self.p.len() + 2);
        self.p.len().pack(&mut head);
        self.p.n_gas().pack(&mut head);
        d.idx.iter().for_each(|x| x.pack(&mut head));
        let got = gather(&head);
        drop(head);
        let keep = !root_only || comm.rank() == 0;
        let (mut counts, mut order) = (Vec::new(), Vec::new());
        let mut w = &got[..];
        for r in 0..if keep { comm.size() } else { 0 } {
            let (n, n_gas) = (usize::unpack(&mut w), usize::unpack(&mut w));
            order.extend((0..n).map(|j| (u64::unpack(&mut w), r, j)));
            counts.push((n, n_gas));
        }
        drop(got);
        order.sort_unstable_by_key(|e| e.0);
        let src: Vec<(usize, usize)> = order.into_iter().map(|e| (e.1, e.2)).collect();
        let mut g = GatherColumns { gather: &gather, counts, src, n_gas: d.ng_total, cols: Vec::new() };
        read_particles(&self.p, &mut g);
        if !keep {
            return None;
        }
        let mut p = Particles::new(self.p.dim);
        p.gas.field_stored = self.p.gas.field_stored; // the same columns as were read
        visit_particles(&mut p, &mut Fill(g.cols.into_iter()));
        Some(Cow::Owned(p))
    }

    /// Σ `term(i)` over the particles, added in the one-rank order: here, or (cut) over all
    /// ranks' particles, their terms gathered onto rank 0, which adds them and sends the sums
    /// to every rank (collective; only rank 0 holds a row per particle). Terms of 0 change no
    /// sum, so a term that only some particles have (the gas's) may be 0 for the others.
    pub(super) fn sum_in_one_rank_order<const K: usize>(&self, term: impl Fn(usize) -> [f64; K]) -> [f64; K] {
        let mut sum = [0.0; K];
        let mut add = |t: &[f64]| sum.iter_mut().zip(t).for_each(|(s, t)| *s += t);
        let Some(d) = &self.domains else {
            (0..self.p.len()).for_each(|i| add(&term(i)));
            return sum;
        };
        let mut w = Vec::with_capacity((K + 1) * self.p.len());
        for (i, x) in d.idx.iter().enumerate() {
            x.pack(&mut w);
            w.extend(term(i));
        }
        let all = d.comm.gather_to_root(&w);
        drop(w);
        let root = d.comm.rank() == 0;
        if root {
            let mut rows: Vec<&[f64]> = all.chunks_exact(K + 1).collect();
            rows.sort_unstable_by_key(|r| r[0].to_bits()); // (the index travels as its bits)
            rows.iter().for_each(|r| add(&r[1..]));
        }
        let got = d.comm.all_gather(if root { &sum[..] } else { &[] });
        std::array::from_fn(|k| got[k])
    }

    /// [`crate::sph::density::initial_h`] over the gas of all ranks when some particle of `set`
    /// on some rank has no h yet, else 0 (collective).
    pub(super) fn cut_default_h(&self, d: &Domains, sph_pos: &[[f64; 3]], set: &[usize]) -> f64 {
        let need = set.iter().any(|&i| self.p.gas.h[i] <= 0.0);
        if !d.comm.any(need) {
            return 0.0;
        }
        let (lo, hi) = Cube::global_bounds(&*d.comm, sph_pos);
        let n = d.ng_total;
        crate::sph::density::initial_h_of_box(lo, hi, n, &self.par)
    }

    /// The smallest of every rank's `x` (x itself when not cut; collective when cut).
    pub(super) fn min_over_ranks(&self, x: u64) -> u64 {
        self.reduce_u64(x, Reduce::Min)
    }

    /// The sum of every rank's `x` (x itself when not cut; collective when cut).
    pub(super) fn sum_over_ranks(&self, x: u64) -> u64 {
        self.reduce_u64(x, Reduce::Sum)
    }

    /// The largest of every rank's `x` (x itself when not cut; collective when cut).
    pub(super) fn max_over_ranks(&self, x: u64) -> u64 {
        self.reduce_u64(x, Reduce::Max)
    }

    fn reduce_u64(&self, x: u64, op: Reduce) -> u64 {
        let Some(d) = &self.domains else { return x };
        assert!(x < 1 << 53, "{x} does not travel exactly as a word");
        let mut w = [x as f64];
        d.comm.all_reduce(&mut w, op);
        w[0] as u64
    }

    /// The bin limiter's wakers of the other ranks that can reach this rank's gas (position, h,
    /// the bin they allow; none when not cut). `wakers` are this rank's, `reach` theirs; the
    /// kept SPH tree must be set. Collective when cut: the wakers travel only to the ranks with
    /// gas within max(2h_a, 2h_b) of them (`sph::ghosts::send_to_reach`).
    pub(super) fn wakers_of_other_ranks(&self, wakers: &[usize], reach: &[super::Reach]) -> Vec<super::Reach> {
        let Some(d) = &self.domains else { return Vec::new() };
        let tree = self.sph_tree.as_ref().expect("the limiter's tree is built before the wakers travel");
        let ng = self.p.n_gas();
        let pos: Vec<[f64; 3]> = (0..ng).map(|i| self.sph_position(i)).collect();
        let support: Vec<f64> = self.p.gas.h.iter().map(|h| 2.0 * h).collect();
        let mut at = vec![usize::MAX; ng];
        wakers.iter().enumerate().for_each(|(k, &a)| at[a] = k);
        let got = crate::sph::ghosts::send_to_reach(
            &*d.comm,
            (tree, &pos, &support),
            wakers,
            |a| 2.0 * reach[at[a]].1,
            |a| (reach[at[a]].1, reach[at[a]].2),
        );
        got.into_iter().map(|(x, _, (h, k))| (x, h, k)).collect()
    }

    /// Whether a rank's check failed: its own error, or (when another rank failed and this
    /// one did not) one saying so (collective when cut).
    pub(super) fn agree(&self, r: Result<(), IntegrateError>) -> Result<(), IntegrateError> {
        let Some(d) = &self.domains else { return r };
        match (d.comm.any(r.is_err()), r) {
            (true, Ok(())) => Err(IntegrateError::Elsewhere { step: self.steps, time: self.t }),
            (_, r) => r,
        }
    }
}

/// The bits of every particle (one-rank order), of the energies, and a count (steps, or the
/// particles the bin limiter woke) at the end of a check run.
type Outcome = (Vec<Vec<u64>>, [u64; 4], u64);

/// Every particle's state as bits, in the one-rank order.
fn bits(p: &Particles) -> Vec<Vec<u64>> {
    (0..p.len())
        .map(|i| {
            let mut w = vec![p.id[i], p.pot[i].to_bits()];
            w.extend(p.pos[i].iter().chain(&p.vel[i]).chain(&p.acc[i]).map(|x| x.to_bits()));
            if i < p.n_gas() {
                let g = &p.gas;
                w.extend([g.u[i], g.rho[i], g.h[i], g.du_dt[i], g.div_v[i]].map(f64::to_bits));
            }
            w
        })
        .collect()
}

/// A small Evrard collapse (gas, tree gravity with the relative criterion, hierarchical
/// bins with the limiter) to `t_end` on `comm`, cut when `comm` has several ranks: the
/// particles' bits and the energies at the end.
fn evrard(comm: &dyn Comm, n: usize, t_end: f64) -> Result<Outcome, String> {
    let mut integ = evrard_setup(comm, n, &[])?.0;
    integ.advance_to(t_end).map_err(|e| e.to_string())?;
    Ok(outcome(&integ, integ.steps()))
}

/// The Evrard collapse of [`evrard`] set up on `comm` (cut when it has several ranks), with
/// its configuration (`sets`: KEY=VALUE overrides) and tree parameters.
fn evrard_setup(comm: &dyn Comm, n: usize, sets: &[String]) -> Result<(Integrator, Config, TreeParams), String> {
    let defaults = "[run]\nunits = \"dimensionless\"\ncosmological = false\n[sph]\nn_neighbours = 50.0\n\
        viscosity = \"signal-velocity\"\nalpha = 0.8\ngrad_h = true\n[gravity]\nsolver = \"tree\"\n\
        softening_kernel = \"spline\"\nsoftening_gas = 0.004\ntree_rebuild_fraction = 0.3\n\
        [timestep]\ncourant = 0.4\neta_acc = 0.05\nmax_dt = 0.05\n";
    let cfg = Config::from_str_with(defaults, "<test>", sets).map_err(|e| e.to_string())?;
    let mut p = evrard_sphere(n, 0.0);
    p.gas.u.iter_mut().for_each(|u| *u = 0.05);
    assign_softening(&mut p, &cfg.gravity);
    let solver = solver_from_config(&cfg.gravity, 1.0).ok_or("no tree solver")?;
    let tree = TreeParams::from_config(&cfg.gravity, 1.0);
    let integ = Integrator::new(p, &cfg, Some(solver), Boundary::open()).map_err(|e| e.to_string())?;
    Ok((integ.on_domains(comm, Some(tree.into())).map_err(|e| e.to_string())?, cfg, tree))
}

/// The outcome of an integrator at its end: the particles' bits, the energies' and the steps.
fn outcome(integ: &Integrator, count: u64) -> Outcome {
    let e = integ.energies();
    (bits(&integ.whole()), [e.kinetic, e.thermal, e.potential, e.magnetic].map(f64::to_bits), count)
}

/// A magnetised blast in a periodic box (no gravity: re-cut at every block start), with
/// cleaning and resistivity: the particles' bits and energies after `t_end`, and how many
/// particles the bin limiter woke.
fn blast(comm: &dyn Comm, k: usize, t_end: f64) -> Result<Outcome, String> {
    let text = "[run]\nunits = \"dimensionless\"\ncosmological = false\n[sph]\nn_neighbours = 40.0\n\
        grad_h = true\n[mhd]\ncleaning = true\nresistivity = true\n[timestep]\ncourant = 0.3\nmax_dt = 0.02\n";
    let cfg = Config::from_str_with(text, "<test>", &[]).map_err(|e| e.to_string())?;
    let mut p = Particles::new(3);
    let dx = 1.0 / k as f64;
    for i in 0..k * k * k {
        let c = [i % k, (i / k) % k, i / (k * k)];
        // a lattice with a deterministic jitter: no two separations tie
        let x = c.map(|c| (c as f64 + 0.5) * dx);
        let j =
            [(i * 7919) % 101, (i * 104_729) % 103, (i * 1_299_709) % 107].map(|r| (r as f64 / 100.0 - 0.5) * 0.2 * dx);
        p.push(Kind::Gas, i as u64 + 1, dx * dx * dx, [x[0] + j[0], x[1] + j[1], x[2] + j[2]], [0.0; 3]);
        let r2: f64 = x.iter().map(|x| (x - 0.5) * (x - 0.5)).sum();
        p.gas.u[i] = if r2 < (1.6 * dx) * (1.6 * dx) { 50.0 } else { 0.01 };
        p.gas.b[i] = [0.3, 0.1, 0.0];
    }
    let integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0; 3])).map_err(|e| e.to_string())?;
    let mut integ = integ.on_domains(comm, None).map_err(|e| e.to_string())?;
    integ.advance_to(t_end).map_err(|e| e.to_string())?;
    Ok(outcome(&integ, integ.sum_over_ranks(integ.woken)))
}

/// Check the integrator on domains on this world against one rank: a small Evrard collapse
/// (`n` particles at most 3,000, tree gravity, re-cuts and migrations) and a magnetised blast
/// (1,331 particles, cleaning, resistivity, the bin limiter waking particles across the cuts),
/// each run cut among the ranks and, on every rank, whole as one rank. Returns a report, or
/// what differed. Collective (`frozenflux selfcheck`).
pub fn selfcheck(comm: &dyn Comm, n: usize) -> Result<String, String> {
    let n = n.clamp(300, 3000);
    let serial = &crate::parallel::Serial;
    let (want_e, got_e) = (evrard(serial, n, 0.3)?, evrard(comm, n, 0.3)?);
    let (want_b, got_b) = (blast(serial, 11, 0.03)?, blast(comm, 11, 0.03)?);
    let differ = |a: &Outcome, b: &Outcome| a.0.iter().zip(&b.0).filter(|(x, y)| x != y).count();
    let (de, db) = (differ(&want_e, &got_e), differ(&want_b, &got_b));
    let what = format!(
        "integrator on domains, Evrard ({} particles, tree gravity) and a magnetised blast ({} particles) on {} ranks",
        want_e.0.len(),
        want_b.0.len(),
        comm.size()
    );
    if de == 0 && db == 0 && want_e.1 == got_e.1 && want_b.1 == got_b.1 && want_e.2 == got_e.2 {
        Ok(format!("{what}: every particle and the energies bit-identical to one rank ({} steps)", want_e.2))
    } else {
        Err(format!(
            "{what}: {de} and {db} particles differ (energies equal: {}, {})",
            want_e.1 == got_e.1,
            want_b.1 == got_b.1
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::local::run_local;

    /// Cut among 2 and 3 ranks, the Evrard sphere goes through hierarchical steps, re-cuts and
    /// migrations (the tree rebuilt every 0.3 N force evaluations) to exactly the one-rank bits.
    #[test]
    fn evrard_on_domains_is_bit_identical_to_one_rank() {
        let (n, t_end) = (600, 0.4);
        let want = evrard(&crate::parallel::Serial, n, t_end).expect("one rank");
        assert!(want.2 > 20, "the test should take hierarchical steps ({} taken)", want.2);
        for ranks in [2, 3] {
            for got in run_local(ranks, |comm| evrard(comm, n, t_end).expect("cut")) {
                assert_eq!(got.2, want.2, "{ranks} ranks: steps");
                let differ = got.0.iter().zip(&want.0).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{ranks} ranks: {differ} of {} particles differ", want.0.len());
                assert_eq!(got.1, want.1, "{ranks} ranks: energies");
            }
        }
    }

    /// The checkpoint tests' Evrard set-up: the tree rebuilt only every 3 N force evaluations,
    /// so that the restarts fall between rebuilds and continue on the kept tree.
    fn kept_tree() -> Vec<String> {
        vec!["gravity.tree_rebuild_fraction=3.0".to_string()]
    }

    /// This rank's checkpoint of the Evrard collapse cut among `comm`'s ranks at `t_stop`, as
    /// the bytes a file would hold.
    fn evrard_checkpoint(comm: &dyn Comm, n: usize, t_stop: f64) -> Vec<u8> {
        let mut integ = evrard_setup(comm, n, &kept_tree()).expect("set up").0;
        integ.advance_to(t_stop).expect("first part");
        integ.save_state().encode()
    }

    /// An Evrard integrator set up on `comm` from a rank's checkpoint bytes `saved`.
    fn evrard_restored(comm: &dyn Comm, n: usize, saved: &[u8]) -> Result<Integrator, IntegrateError> {
        let (_, cfg, tree) = evrard_setup(&crate::parallel::Serial, n, &kept_tree()).expect("set up");
        let r = Record::decode(saved).expect("decodes");
        let p = crate::io::checkpoint::particles_from_record(r.record("particles").expect("particles"))
            .expect("particles decode");
        let solver = solver_from_config(&cfg.gravity, 1.0);
        let integ = Integrator::new(p, &cfg, solver, Boundary::open())?;
        integ.restore_on_domains(comm, &cfg, Some(tree.into()), &r)
    }

    /// Stopped on 2 ranks inside a block and between tree rebuilds, each rank's checkpoint
    /// continues the cut run to the bits of an uninterrupted one-rank run: the kept tree's
    /// structure, |a_old| and the cut come back with the particles (a restart that rebuilds
    /// the tree instead changes every particle).
    #[test]
    fn cut_checkpoints_continue_to_the_one_rank_bits() {
        let (n, t_stop, t_end) = (600, 0.17, 0.4);
        // (advance_to ends its blocks at its target: the reference stops there too)
        let mut one = evrard_setup(&crate::parallel::Serial, n, &kept_tree()).expect("set up").0;
        one.advance_to(t_stop).and_then(|_| one.advance_to(t_end)).expect("one rank");
        let want = outcome(&one, one.steps());
        let saved = run_local(2, |comm| evrard_checkpoint(comm, n, t_stop));
        let got = run_local(2, |comm| {
            let mut integ = evrard_restored(comm, n, &saved[comm.rank()]).expect("restores");
            integ.advance_to(t_end).expect("second part");
            outcome(&integ, integ.steps())
        });
        for g in got {
            let differ = g.0.iter().zip(&want.0).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "{differ} of {} particles differ after the restart", want.0.len());
            assert_eq!((g.1, g.2), (want.1, want.2), "energies and steps");
        }
    }

    /// A cut checkpoint continued on another rank count (or on one rank) is an error on every
    /// rank that says which count wrote it; no rank waits for the others.
    #[test]
    fn cut_checkpoints_refuse_another_rank_count() {
        let n = 600;
        let saved = run_local(2, |comm| evrard_checkpoint(comm, n, 0.05));
        for ranks in [1, 3] {
            for e in run_local(ranks, |comm| evrard_restored(comm, n, &saved[comm.rank() % 2]).err()) {
                let e = e.map(|e| e.to_string()).unwrap_or_default();
                assert!(e.contains("of 2: continue it on 2 ranks"), "{ranks} ranks: {e}");
            }
        }
    }

    /// [`treepm_box_on`] from the whole set on every rank.
    fn treepm_box(comm: &dyn Comm) -> (Integrator, Config, DomainGravity) {
        treepm_box_on(comm, false)
    }

    /// Gas on a jittered lattice and clustered dark matter in a periodic unit box with TreePM
    /// (a 32³ mesh, re-solved when 60% of all particles are active, so that the steps after a
    /// restart inside a block read the restored potential), set up on `comm`: cut when it has
    /// several ranks, from the whole set on every rank or (`from_share`) from each rank's share.
    fn treepm_box_on(comm: &dyn Comm, from_share: bool) -> (Integrator, Config, DomainGravity) {
        let text = "[run]\nunits = \"dimensionless\"\ncosmological = false\n[sph]\nn_neighbours = 40.0\n\
            grad_h = true\n[gravity]\nsolver = \"treepm\"\nbox_size = 1.0\npm_grid = 32\npm_min_active = 0.6\n\
            softening_gas = 0.01\nsoftening_dm = 0.01\ntree_rebuild_fraction = 0.5\n[timestep]\ncourant = 0.3\n\
            eta_acc = 0.02\nmax_dt = 0.02\n";
        let cfg = Config::from_str_with(text, "<test>", &[]).expect("config");
        let k = 8;
        let mut p = Particles::new(3);
        let dx = 1.0 / k as f64;
        for i in 0..k * k * k {
            let c = [i % k, (i / k) % k, i / (k * k)];
            let j =
                [(i * 7919) % 101, (i * 104_729) % 103, (i * 1_299_709) % 107].map(|r| (r as f64 / 100.0 - 0.5) * 0.2);
            let x: [f64; 3] = std::array::from_fn(|a| (c[a] as f64 + 0.5 + j[a]) * dx);
            p.push(Kind::Gas, i as u64, 0.5 * dx * dx * dx, x, [0.0; 3]);
            p.gas.u[i] = 0.01;
        }
        let dm = crate::gravity::samples::clustered_box(1500, 4);
        for (i, &x) in dm.pos.iter().enumerate() {
            p.push(Kind::DarkMatter, (k * k * k + i) as u64, 0.5 / dm.len() as f64, x, [0.0; 3]);
        }
        assign_softening(&mut p, &cfg.gravity);
        let spec = DomainGravity::from_config(&cfg.gravity, 1.0, 1.0).expect("TreePM");
        let solver = solver_from_config(&cfg.gravity, 1.0);
        let integ = if from_share {
            let share = share_of(p.len(), comm.rank(), comm.size());
            p.keep_range(share.clone());
            let integ = Integrator::new_on(p, &cfg, solver, Boundary::periodic([1.0; 3]), comm).expect("set up");
            integ.on_domains_from_share(comm, Some(spec), share.start as u64)
        } else {
            let integ = Integrator::new(p, &cfg, solver, Boundary::periodic([1.0; 3])).expect("set up");
            integ.on_domains(comm, Some(spec))
        };
        (integ.expect("cut"), cfg, spec)
    }

    /// A periodic TreePM box cut among 2 and 3 ranks (the mesh in slabs, solved at block starts
    /// and interpolated between; the tree rebuilt, and the particles re-cut, every N/2 force
    /// evaluations) ends with the one-rank bits; stopped on 2 ranks inside a block,
    /// each rank's checkpoint (with its slab of the mesh potential) continues to them too.
    #[test]
    fn treepm_box_on_domains_is_bit_identical_to_one_rank() {
        let t_end = 0.1;
        let mut one = treepm_box(&crate::parallel::Serial).0;
        one.advance_to(t_end).expect("one rank");
        let want = outcome(&one, one.steps());
        assert!(want.2 > 10, "the test should take hierarchical steps ({} taken)", want.2);
        let check = |got: Vec<Outcome>, what: &str| {
            for g in got {
                let differ = g.0.iter().zip(&want.0).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{what}: {differ} of {} particles differ", want.0.len());
                assert_eq!((g.1, g.2), (want.1, want.2), "{what}: energies and steps");
            }
        };
        for (ranks, from_share) in [(2, false), (3, false), (2, true), (3, true)] {
            let got = run_local(ranks, |comm| {
                let mut integ = treepm_box_on(comm, from_share).0;
                integ.advance_to(t_end).expect("cut");
                outcome(&integ, integ.steps())
            });
            check(got, &format!("{ranks} ranks, from shares: {from_share}"));
        }
        let saved = run_local(2, |comm| {
            let mut integ = treepm_box(comm).0;
            let taken = std::cell::Cell::new(0);
            let stop = || taken.replace(taken.get() + 1) == want.2 / 2 + 1;
            assert!(!integ.advance_to_unless(t_end, &stop).expect("first part"), "stopped part-way");
            assert!(integ.block.is_some(), "the first part stops inside a block");
            integ.save_state().encode()
        });
        let got = run_local(2, |comm| {
            let (_, cfg, spec) = treepm_box(&crate::parallel::Serial);
            let r = Record::decode(&saved[comm.rank()]).expect("decodes");
            let p = crate::io::checkpoint::particles_from_record(r.record("particles").expect("particles"))
                .expect("particles decode");
            let integ = Integrator::new(p, &cfg, solver_from_config(&cfg.gravity, 1.0), Boundary::periodic([1.0; 3]));
            let mut integ = integ.and_then(|i| i.restore_on_domains(comm, &cfg, Some(spec), &r)).expect("restores");
            integ.advance_to(t_end).expect("second part");
            outcome(&integ, integ.steps())
        });
        check(got, "restarted on 2 ranks");
    }

    /// The blast on 2 and 3 ranks ends with the one-rank bits: MHD's B and ψ travel with the
    /// particles and their ghosts, and the bin limiter wakes particles across the cuts.
    #[test]
    fn mhd_blast_on_domains_is_bit_identical_to_one_rank() {
        let (k, t_end) = (11, 0.03);
        let want = blast(&crate::parallel::Serial, k, t_end).expect("one rank");
        assert!(want.2 > 0, "the bin limiter should wake particles");
        for ranks in [2, 3] {
            for got in run_local(ranks, |comm| blast(comm, k, t_end).expect("cut")) {
                let differ = got.0.iter().zip(&want.0).filter(|(a, b)| a != b).count();
                assert_eq!(differ, 0, "{ranks} ranks: {differ} of {} particles differ", want.0.len());
                assert_eq!(got.1, want.1, "{ranks} ranks: energies");
                assert_eq!(got.2, want.2, "{ranks} ranks: woken");
            }
        }
    }

    /// A share of `p` on each rank of `comm` set up by [`Integrator::new_on`] (dimensionless,
    /// no gravity) and cut from the shares, with `first` shifted by `shift` on rank 1.
    fn cut_from_shares(comm: &dyn Comm, mut p: Particles, shift: i64) -> Result<Integrator, IntegrateError> {
        let cfg = Config::from_str_with("[run]\nunits = \"dimensionless\"\ncosmological = false\n", "<t>", &[])
            .expect("config");
        let share = share_of(p.len(), comm.rank(), comm.size());
        p.keep_range(share.clone());
        let first = share.start as i64 + if comm.rank() == 1 { shift } else { 0 };
        let integ = Integrator::new_on(p, &cfg, None, Boundary::periodic([1.0; 3]), comm)?;
        integ.on_domains_from_share(comm, None, first as u64)
    }

    /// Gas on a jittered 6³ lattice in the unit box, with a field on the first particle only.
    fn lattice_one_field() -> Particles {
        let mut p = Particles::new(3);
        for i in 0..216 {
            let c = [i % 6, (i / 6) % 6, i / 36].map(|c| (c as f64 + 0.5) / 6.0 + (i % 7) as f64 * 1e-3);
            p.push(Kind::Gas, i as u64, 1.0 / 216.0, c, [0.0; 3]);
            p.gas.u[i] = 1.0;
        }
        p.gas.b[0] = [1e-3, 0.0, 0.0];
        p
    }

    /// Gas in one corner and dark matter everywhere, cut among 3 ranks: some ranks hold no
    /// gas, take part in the SPH loops' exchanges all the same, and the run ends with the
    /// one-rank bits (a rank without gas that skipped the loops would leave the others waiting).
    #[test]
    fn ranks_without_gas_keep_step_with_the_others() {
        let run = |comm: &dyn Comm| {
            let (mut integ, cfg, tree) = evrard_setup(&crate::parallel::Serial, 300, &[]).expect("set up");
            let mut p = integ.whole().into_owned();
            let ng = p.n_gas();
            for (i, x) in p.pos.iter_mut().enumerate().take(ng) {
                *x = [0.1 * x[0] - 0.9, 0.1 * x[1] - 0.9, 0.1 * x[2] - 0.9 + 1e-9 * i as f64];
            }
            let dm = crate::gravity::samples::clustered_box(900, 3);
            for (i, &x) in dm.pos.iter().enumerate() {
                p.push(
                    Kind::DarkMatter,
                    10_000 + i as u64,
                    1.0 / 900.0,
                    [2.0 * x[0] - 1.0, 2.0 * x[1] - 1.0, 2.0 * x[2] - 1.0],
                    [0.0; 3],
                );
            }
            assign_softening(&mut p, &cfg.gravity);
            let solver = solver_from_config(&cfg.gravity, 1.0);
            integ = Integrator::new(p, &cfg, solver, Boundary::open()).expect("set up");
            let mut integ = integ.on_domains(comm, Some(tree.into())).expect("cut");
            let gasless = integ.sum_over_ranks(u64::from(integ.p.n_gas() == 0));
            integ.advance_to(0.02).expect("steps");
            (outcome(&integ, integ.steps()), gasless)
        };
        let (want, _) = run(&crate::parallel::Serial);
        for (got, gasless) in run_local(3, run) {
            assert!(gasless > 0, "the test needs a rank without gas");
            let differ = got.0.iter().zip(&want.0).filter(|(a, b)| a != b).count();
            assert_eq!(differ, 0, "{differ} of {} particles differ", want.0.len());
            assert_eq!((got.1, got.2), (want.1, want.2), "energies and steps");
        }
    }

    /// Two gas particles at one position stop the integrator before its first step, naming
    /// them (one rank).
    #[test]
    fn gas_particles_at_one_position_are_refused() {
        let cfg = Config::from_str_with("[run]\nunits = \"dimensionless\"\ncosmological = false\n", "<t>", &[])
            .expect("config");
        let mut p = lattice_one_field();
        p.pos[200] = p.pos[3];
        let mut integ = Integrator::new(p, &cfg, None, Boundary::periodic([1.0; 3])).expect("set up");
        match integ.step() {
            Err(IntegrateError::Overlap { a: 3, b: 200, .. }) => {}
            other => panic!("expected the overlap of particles 3 and 200, got {:?}", other.err()),
        }
    }

    /// From shares, every rank decides alike what depends on all particles (MHD runs though
    /// only rank 0's share carries a field); shares out of order, and two gas particles at one
    /// position in different shares, are errors on every rank that say so.
    #[test]
    fn cut_from_shares_decides_over_all_ranks_and_refuses_bad_shares() {
        for got in run_local(3, |comm| cut_from_shares(comm, lattice_one_field(), 0).map(|i| i.mhd.is_some())) {
            assert!(got.expect("cut"), "MHD runs on every rank");
        }
        for e in run_local(3, |comm| cut_from_shares(comm, lattice_one_field(), 1).err().map(|e| e.to_string())) {
            assert!(e.unwrap_or_default().contains("rank 1's share starts at particle 73, not at 72"));
        }
        let mut p = lattice_one_field();
        p.pos[200] = p.pos[3];
        for e in run_local(3, |comm| cut_from_shares(comm, p.clone(), 0).err()) {
            match e {
                Some(IntegrateError::Overlap { a, b, .. }) => assert_eq!((a.min(b), a.max(b)), (3, 200)),
                other => panic!("expected the overlap of particles 3 and 200, got {other:?}"),
            }
        }
    }
}
