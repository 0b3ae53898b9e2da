//! The SPH loops across domains (MPI stage 2): each rank holds only its own gas, receives the
//! **ghosts** its targets need from the others, and gets **bit-identical** results to one rank.
//!
//! Why the results do not depend on where the domains are cut:
//! - Every neighbour walk visits its hits in the points' Morton order in one cube, ties by the
//!   global ID (`tree::Ordering`). A rank's tree over its own gas and its ghosts, built in the
//!   cube of all gas, therefore visits a target's neighbours in the one-rank tree's order, with
//!   the same separations, so every sum is formed in the same order from the same numbers.
//! - Ghosts are chosen by **requests**: a rank groups its targets by the largest cells of its
//!   own tree with at most [`REQUEST_SIZE`] particles, and sends every other rank each group's
//!   targets (position, search radius) with their tight box. The other rank walks its tree with
//!   the box and tests each particle it finds against the targets themselves, with the walks'
//!   own separations: it returns exactly the particles within a target's radius — for the force
//!   loop within max(radius, its own 2h), the gather–scatter condition |r_ab| < max(2h_a, 2h_b).
//!   The limits are enlarged by 10⁻⁹, so rounding can only add a ghost, never lose one.
//!   (Boxes alone, tested against the box's largest radius, imported up to 4× the needed set
//!   next to a dense clump.) A request travels only to the ranks it can reach: every rank
//!   publishes its gas as about [`PATCHES`] boxes with their largest 2h (all-gathered), and
//!   requests go all-to-all to the ranks with a patch they reach.
//! - **Density:** h is not known before the iteration. The first request uses 1.2 × 2h of the
//!   guess, enlarged by [`FIRST_MARGIN`]; every result reports the largest radius it searched
//!   (`DensityResult::searched`). A target that searched beyond what its box covered is solved
//!   again after a second request with the larger radius, until every target is covered. Its
//!   result then depends on nothing it lacked.
//! - **Force:** one request with the final 2h; the ghosts bring their h, ρ, u, Ω, pressure,
//!   wave speed, viscosity switch and time bin.
//! - **Hooks:** a hook's per-particle inputs (MHD's B, and ψ̃ in the force loop) travel with the
//!   ghosts as its [`Travels::row`], and the loops run with [`Travels::extended`], the hook over
//!   own particles then ghosts (`density_across_with`, `force_across_with`).
//!
//! The loops inside run on the rank's own targets (`parallel::on_own_domain`), so this works on
//! real MPI ranks too (`frozenflux selfcheck`). Not yet (docs/PERFORMANCE.md, MPI): the run's
//! integrator does not hold domains.

#[cfg(test)]
use super::density::density;
use super::density::{density_with, DensityInput, DensityResult};
use super::force::{force_with, ForceInput, ForceSum};
use super::hooks::{DensityHook, ForceHook, NoHook, Travels};
use super::{GasState, SphParams};
use crate::parallel::{gather_all, on_own_domain, unpack_all, unpack_each, Comm, Pack, Reduce};
use crate::tree::{Boundary, Cube, Ordering, Tree};

/// Particles per request cell at most: the box prunes the other rank's tree before each
/// candidate is tested against the cell's targets, so smaller cells mean fewer candidates and
/// more boxes.
pub const REQUEST_SIZE: usize = 16;

/// Relative enlargement of the request radii against rounding in the box distances.
const MARGIN: f64 = 1e-9;

/// The first density request covers this many times 1.2 × 2h of the guess (the iteration's
/// first search, which suffices unless h grows by more than 20%): a target whose search goes
/// further is asked again, which happens mostly when h is not known yet (the first step).
pub const FIRST_MARGIN: f64 = 1.05;

/// A target asked again is covered to this many times the radius it searched.
const RETRY_MARGIN: f64 = 1.25;

/// A rank's own gas: global IDs (the one-rank order's tie-break, and the one-rank indices when
/// the particles are numbered so) and the fields every loop reads.
#[derive(Debug, Clone, Copy)]
pub struct OwnGas<'a> {
    /// Global IDs, unique over all ranks.
    pub id: &'a [u64],
    /// Positions.
    pub pos: &'a [[f64; 3]],
    /// Velocities.
    pub vel: &'a [[f64; 3]],
    /// Masses.
    pub mass: &'a [f64],
    /// Smoothing lengths (≤ 0 = unknown).
    pub h: &'a [f64],
}

/// A request: a group of targets (position, search radius), the tight box of their positions
/// and their largest radius. The box prunes the other rank's tree; each candidate it finds is
/// then tested against the targets themselves.
#[derive(Debug, Clone)]
struct Request {
    lo: [f64; 3],
    hi: [f64; 3],
    radius: f64,
    targets: Vec<([f64; 3], f64)>,
}

impl Pack for Request {
    fn pack(&self, out: &mut Vec<f64>) {
        self.lo.pack(out);
        self.hi.pack(out);
        self.radius.pack(out);
        self.targets.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let (lo, hi, radius) = (<[f64; 3]>::unpack(w), <[f64; 3]>::unpack(w), f64::unpack(w));
        Request { lo, hi, radius, targets: Vec::unpack(w) }
    }
}

/// The shared cube and ordering of all ranks' gas, and the gas count (collective).
fn ordering<'a>(comm: &dyn Comm, pos: &[[f64; 3]], id: &'a [u64]) -> (Option<Ordering<'a>>, usize) {
    let mut n = [pos.len() as f64];
    comm.all_reduce(&mut n, Reduce::Sum);
    let cube = Cube::global(comm, pos);
    (cube.map(|cube| Ordering { cube, id: Some(id) }), n[0] as usize)
}

/// Requests for `targets` (indices into `pos`): one per cell of `tree` (built over `pos`)
/// that holds targets, with their positions and `radius(target)`. A cell is the largest node
/// with at most [`REQUEST_SIZE`] particles: nodes are compact, where consecutive targets in
/// Morton order would not be (a group across one of the curve's jumps spans the domain).
fn requests(tree: &Tree, pos: &[[f64; 3]], targets: &[usize], radius: impl Fn(usize) -> f64) -> Vec<Request> {
    request_groups(tree, pos.len(), targets).iter().map(|g| request(pos, g, &radius)).collect()
}

/// The targets of each request of [`requests`], in the order of its targets.
fn request_groups(tree: &Tree, n: usize, targets: &[usize]) -> Vec<Vec<usize>> {
    let mut wanted = vec![false; n];
    targets.iter().for_each(|&i| wanted[i] = true);
    let cells = tree.cells(REQUEST_SIZE).into_iter();
    let groups = cells.map(|cell| tree.order()[cell].iter().copied().filter(|&i| wanted[i]).collect::<Vec<usize>>());
    groups.filter(|g| !g.is_empty()).collect()
}

/// The request of the targets `g` (indices into `pos`).
fn request(pos: &[[f64; 3]], g: &[usize], radius: impl Fn(usize) -> f64) -> Request {
    let (lo, hi) = Cube::bounds(&g.iter().map(|&i| pos[i]).collect::<Vec<_>>());
    let targets: Vec<([f64; 3], f64)> = g.iter().map(|&i| (pos[i], radius(i))).collect();
    Request { lo, hi, radius: targets.iter().map(|t| t.1).fold(0.0, f64::max), targets }
}

/// A rank's gas in a few compact pieces, which tell the other ranks where to send requests:
/// the tight box of a cell of its tree and the largest support (2h) in it.
#[derive(Debug, Clone, Copy)]
struct Patch {
    lo: [f64; 3],
    hi: [f64; 3],
    rmax: f64,
}

impl Pack for Patch {
    fn pack(&self, out: &mut Vec<f64>) {
        (self.lo, self.hi, self.rmax).pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let (lo, hi, rmax) = Pack::unpack(w);
        Patch { lo, hi, rmax }
    }
}

/// A rank's gas is summarised in this many patches or somewhat more: cells of at most
/// max(n / `PATCHES`, [`REQUEST_SIZE`]) particles.
pub const PATCHES: usize = 128;

/// The patches of this rank's gas: the largest cells of `tree` (over `pos`) with at most
/// max(n / [`PATCHES`], [`REQUEST_SIZE`]) particles, with their largest `support` (0 when
/// `support` is empty).
fn patches(tree: &Tree, pos: &[[f64; 3]], support: &[f64]) -> Vec<Patch> {
    tree.cells((pos.len() / PATCHES).max(REQUEST_SIZE))
        .into_iter()
        .map(|cell| {
            let idx = &tree.order()[cell];
            let (lo, hi) = Cube::bounds(&idx.iter().map(|&i| pos[i]).collect::<Vec<_>>());
            let rmax = idx.iter().map(|&i| support.get(i).copied().unwrap_or(0.0)).fold(0.0, f64::max);
            Patch { lo, hi, rmax }
        })
        .collect()
}

/// Whether request `q` can need a particle of patch `p`: the boxes' gap is below q's radius,
/// or with `symmetric` below max(radius, the patch's largest support). The limit is enlarged
/// by twice the selection's margin, so routing never drops a request the selection would use.
fn reaches(bound: &Boundary, q: &Request, p: &Patch, symmetric: bool) -> bool {
    let lim = if symmetric { q.radius.max(p.rmax) } else { q.radius } * (1.0 + 2.0 * MARGIN);
    bound.box_gap2(&q.lo, &q.hi, &p.lo, &p.hi) < lim * lim
}

/// A rank's own gas as the ghost exchange reads it: its tree, the positions the tree was built
/// over, and (force loop) the supports 2h, empty for the density loop.
#[derive(Debug, Clone, Copy)]
struct Home<'a> {
    tree: &'a Tree,
    pos: &'a [[f64; 3]],
    support: &'a [f64],
}

/// Send each of this rank's requests `mine` only to the ranks with a patch it reaches; returns
/// the requests every rank sent here, indexed by sender. Collective: the patches are
/// all-gathered (7 words each), the requests exchanged all-to-all.
fn route(comm: &dyn Comm, home: Home, mine: &[Request], symmetric: bool) -> Vec<Vec<Request>> {
    route_with(comm, home, mine, |q| q, symmetric)
}

/// [`route`] for items that carry a request (`req`) and travel whole.
fn route_with<R: Pack>(
    comm: &dyn Comm,
    home: Home,
    mine: &[R],
    req: impl Fn(&R) -> &Request,
    symmetric: bool,
) -> Vec<Vec<R>> {
    let bound = home.tree.boundary();
    let all_patches = gather_all(comm, &patches(home.tree, home.pos, home.support));
    let send: Vec<Vec<f64>> = all_patches
        .iter()
        .enumerate()
        .map(|(r, theirs)| {
            let mut w = Vec::new();
            if r != comm.rank() {
                mine.iter()
                    .filter(|q| theirs.iter().any(|p| reaches(&bound, req(q), p, symmetric)))
                    .for_each(|q| q.pack(&mut w));
            }
            w
        })
        .collect();
    unpack_each(comm.all_to_all(&send))
}

/// Search points of this rank — the gas particles `points` of `pos`, each with its search
/// `radius` and a `tag` — sent only to the ranks holding gas that a point can reach under the
/// force loop's symmetric condition, |r| < max(radius, 2h of that gas); returns the points
/// (position, radius, tag) that the other ranks sent here. `tree` is this rank's gas over `pos`,
/// `support` its 2h. Collective (the bin limiter's wakers travel so).
pub fn send_to_reach<T: Pack>(
    comm: &dyn Comm,
    (tree, pos, support): (&Tree, &[[f64; 3]], &[f64]),
    points: &[usize],
    radius: impl Fn(usize) -> f64,
    tag: impl Fn(usize) -> T,
) -> Vec<([f64; 3], f64, T)> {
    let groups = request_groups(tree, pos.len(), points);
    let mine: Vec<(Request, Vec<T>)> =
        groups.iter().map(|g| (request(pos, g, &radius), g.iter().map(|&i| tag(i)).collect())).collect();
    let got = route_with(comm, Home { tree, pos, support }, &mine, |m| &m.0, true);
    let each = got.into_iter().flatten().flat_map(|(q, tags)| q.targets.into_iter().zip(tags));
    each.map(|((x, r), t)| (x, r, t)).collect()
}

/// For every other rank, the indices of this rank's gas (ascending) that its requests need,
/// and how many requests came in:
/// every own particle b with |x_a − x_b| < r_a of a target a — or, when `symmetric`, below
/// max(r_a, support_b), the force loop's condition. `home.tree` is this rank's own gas with
/// `home.support` (2h) as radii when `symmetric`; separations are the walks' own (minimum image),
/// and the limits are enlarged by 10⁻⁹, so rounding can only add a ghost. Requests travel only
/// to the ranks they can reach ([`route`]).
fn selection(comm: &dyn Comm, home: Home, mine: &[Request], symmetric: bool) -> (Vec<Vec<usize>>, usize) {
    let Home { tree, pos, support } = home;
    let got = route(comm, home, mine, symmetric);
    let received = got.iter().map(Vec::len).sum();
    let bound = tree.boundary();
    let mut marks = vec![false; pos.len()];
    let needed = |j: usize, q: &Request| {
        q.targets.iter().any(|&(x, r)| {
            let lim = if symmetric { r.max(support[j]) } else { r };
            bound.separation(x, pos[j]).1 < lim * (1.0 + MARGIN)
        })
    };
    let sel = got
        .iter()
        .map(|reqs| {
            marks.iter_mut().for_each(|m| *m = false);
            for q in reqs {
                tree.for_each_near_box(q.lo, q.hi, q.radius * (1.0 + MARGIN), symmetric, |j| {
                    marks[j] = marks[j] || needed(j, q);
                });
            }
            (0..pos.len()).filter(|&j| marks[j]).collect()
        })
        .collect();
    (sel, received)
}

/// Send `row(j)` for the selected `j` of every rank; returns the rows received, in rank order.
fn trade<T: Pack>(comm: &dyn Comm, send: &[Vec<usize>], row: impl Fn(usize) -> T) -> Vec<T> {
    let words: Vec<Vec<f64>> = send
        .iter()
        .map(|sel| {
            let mut w = Vec::new();
            sel.iter().for_each(|&j| row(j).pack(&mut w));
            w
        })
        .collect();
    unpack_all(comm.all_to_all(&words))
}

/// Results of a loop across ranks for this rank's targets, with what it cost in ghosts.
#[derive(Debug, Clone, Default)]
pub struct Across<T> {
    /// One result per target, in the order of the targets.
    pub results: Vec<T>,
    /// Ghost particles this rank received (distinct).
    pub ghosts: usize,
    /// Request rounds (the density loop asks again for targets whose search outgrew the first).
    pub rounds: usize,
    /// Requests this rank made (over the rounds): an all-gather would send each to every rank.
    pub requests_out: usize,
    /// Requests this rank received from the others (over the rounds).
    pub requests_in: usize,
}

/// A rank's gas followed by its ghosts: the arrays the loops index (the force loop's fields
/// are filled only for it).
#[derive(Debug, Default)]
struct Cloud {
    id: Vec<u64>,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    mass: Vec<f64>,
    h: Vec<f64>,
    rho: Vec<f64>,
    u: Vec<f64>,
    omega: Vec<f64>,
    bin: Vec<u8>,
    state: GasState,
}

/// One ghost's density inputs: ID, position, velocity, mass.
type DensityRow = (u64, [f64; 3], [f64; 3], f64);

/// One ghost's force inputs: ID, position, velocity, (m, h, ρ, u, Ω), (P, c, f_visc), time bin.
type ForceRow = (u64, [f64; 3], [f64; 3], ([f64; 4], f64), ([f64; 3], u8));

impl Cloud {
    fn push_density(&mut self, (id, x, v, m): DensityRow) {
        self.id.push(id);
        self.pos.push(x);
        self.vel.push(v);
        self.mass.push(m);
        self.h.push(0.0);
    }

    fn push_force(&mut self, (id, x, v, ([m, h, rho, u], omega), ([p, c, f_visc], bin)): ForceRow) {
        self.push_density((id, x, v, m));
        *self.h.last_mut().expect("just pushed") = h;
        self.rho.push(rho);
        self.u.push(u);
        self.omega.push(omega);
        self.bin.push(bin);
        self.state.p.push(p);
        self.state.c.push(c);
        self.state.f_visc.push(f_visc);
    }

    /// The tree over every point, in the shared order, with `radius` per point.
    fn tree(&self, radius: &[f64], boundary: Boundary, cube: Cube) -> Tree {
        Tree::build_ordered(&self.pos, radius, None, boundary, Some(Ordering { cube, id: Some(&self.id) }))
    }
}

/// The density loop for this rank's `active` gas (indices into `gas`), bit-identical to one
/// rank's [`density`](super::density::density) over all ranks' gas with the same `h_guess_default`. Collective: every
/// rank calls it, with or without targets. Pure hydro: [`density_across_with`] and [`NoHook`].
pub fn density_across(
    comm: &dyn Comm,
    par: &SphParams,
    gas: &OwnGas,
    boundary: Boundary,
    active: &[usize],
    h_guess_default: f64,
) -> Across<DensityResult> {
    density_across_with(comm, par, gas, &NoHook, boundary, active, h_guess_default)
}

/// [`density_across`] with the sums of `hook` (over this rank's gas): the hook's rows travel
/// with the density ghosts, and the result equals one rank's [`density_with`] bit for bit.
pub fn density_across_with<H>(
    comm: &dyn Comm,
    par: &SphParams,
    gas: &OwnGas,
    hook: &H,
    boundary: Boundary,
    active: &[usize],
    h_guess_default: f64,
) -> Across<DensityResult<H::Sum>>
where
    H: DensityHook + Travels,
    H::Extended: DensityHook<Sum = H::Sum>,
{
    let n_own = gas.pos.len();
    let (order, total) = ordering(comm, gas.pos, gas.id);
    let Some(order) = order else { return Across::default() };
    let own_tree = Tree::build_ordered(gas.pos, &vec![0.0; n_own], None, boundary, Some(order));
    let guess = |i: usize| if gas.h[i] > 0.0 { gas.h[i] } else { h_guess_default };
    // the radius each own particle's request covers, and the targets still to solve
    let mut covered = vec![0.0; n_own];
    for &i in active {
        covered[i] = FIRST_MARGIN * 1.2 * 2.0 * guess(i).max(par.h_min);
    }
    let mut todo: Vec<usize> = (0..active.len()).collect();
    let mut out = vec![DensityResult::default(); active.len()];
    let mut cloud = Cloud {
        id: gas.id.to_vec(),
        pos: gas.pos.to_vec(),
        vel: gas.vel.to_vec(),
        mass: gas.mass.to_vec(),
        h: gas.h.to_vec(),
        ..Cloud::default()
    };
    let mut hook_rows = Vec::new();
    let mut known: std::collections::HashSet<u64> = gas.id.iter().copied().collect();
    let (mut requests_out, mut requests_in) = (0, 0);
    for rounds in 1.. {
        let targets: Vec<usize> = todo.iter().map(|&t| active[t]).collect();
        let reqs = requests(&own_tree, gas.pos, &targets, |i| covered[i]);
        let home = Home { tree: &own_tree, pos: gas.pos, support: &[] };
        let (send, received) = selection(comm, home, &reqs, false);
        (requests_out, requests_in) = (requests_out + reqs.len(), requests_in + received);
        let rows: Vec<(DensityRow, H::Row)> =
            trade(comm, &send, |j| ((gas.id[j], gas.pos[j], gas.vel[j], gas.mass[j]), hook.row(j)));
        for (r, extra) in rows.into_iter().filter(|r| known.insert(r.0 .0)) {
            cloud.push_density(r);
            hook_rows.push(extra);
        }
        let tree = cloud.tree(&vec![0.0; cloud.pos.len()], boundary, order.cube).with_total(total);
        let inp = DensityInput { pos: &cloud.pos, vel: &cloud.vel, mass: &cloud.mass, h: &cloud.h };
        let over = hook.extended(hook_rows.clone());
        let res = on_own_domain(|| density_with(par, &tree, &inp, &over, &targets, h_guess_default));
        let mut again = Vec::new();
        for ((&t, &i), r) in todo.iter().zip(&targets).zip(res) {
            // (the request radius is enlarged by MARGIN, which covers this slack)
            if r.searched > covered[i] * (1.0 + 1e-12) {
                covered[i] = RETRY_MARGIN * r.searched;
                again.push(t);
            } else {
                out[t] = r;
            }
        }
        todo = again;
        if !comm.any(!todo.is_empty()) {
            return Across { results: out, ghosts: cloud.pos.len() - n_own, rounds, requests_out, requests_in };
        }
    }
    unreachable!("the rounds never end")
}

/// The force loop for this rank's `active` gas (`f` holds this rank's gas, `ids` their global
/// IDs), bit-identical to one rank's [`force`](super::force::force) over all ranks' gas. Collective. Pure hydro:
/// [`force_across_with`] and [`NoHook`].
pub fn force_across(
    comm: &dyn Comm,
    par: &SphParams,
    ids: &[u64],
    f: &ForceInput,
    boundary: Boundary,
    active: &[usize],
) -> Across<ForceSum> {
    force_across_with(comm, par, ids, f, &NoHook, boundary, active)
}

/// [`force_across`] with the terms of `hook` (over this rank's gas): the hook's rows travel with
/// the force ghosts, and the sums equal one rank's [`force_with`] bit for bit.
pub fn force_across_with<H>(
    comm: &dyn Comm,
    par: &SphParams,
    ids: &[u64],
    f: &ForceInput,
    hook: &H,
    boundary: Boundary,
    active: &[usize],
) -> Across<ForceSum<H::Sum>>
where
    H: ForceHook + Travels,
    H::Extended: ForceHook<Sum = H::Sum>,
{
    let n_own = f.pos.len();
    let (order, _) = ordering(comm, f.pos, ids);
    let Some(order) = order else { return Across::default() };
    let support: Vec<f64> = f.h.iter().map(|h| 2.0 * h).collect();
    let own_tree = Tree::build_ordered(f.pos, &support, None, boundary, Some(order));
    let reqs = requests(&own_tree, f.pos, active, |i| support[i]);
    let home = Home { tree: &own_tree, pos: f.pos, support: &support };
    let (send, requests_in) = selection(comm, home, &reqs, true);
    let rows: Vec<(ForceRow, H::Row)> = trade(comm, &send, |j| {
        let st = &f.state;
        let fields = ([f.mass[j], f.h[j], f.rho[j], f.u[j]], f.omega[j]);
        ((ids[j], f.pos[j], f.vel[j], fields, ([st.p[j], st.c[j], st.f_visc[j]], f.bin[j])), hook.row(j))
    });
    let mut cloud = Cloud {
        id: ids.to_vec(),
        pos: f.pos.to_vec(),
        vel: f.vel.to_vec(),
        mass: f.mass.to_vec(),
        h: f.h.to_vec(),
        rho: f.rho.to_vec(),
        u: f.u.to_vec(),
        omega: f.omega.to_vec(),
        bin: f.bin.to_vec(),
        state: f.state.clone(),
    };
    let mut hook_rows = Vec::with_capacity(rows.len());
    for (r, extra) in rows {
        cloud.push_force(r);
        hook_rows.push(extra);
    }
    let over = hook.extended(hook_rows);
    let support: Vec<f64> = cloud.h.iter().map(|h| 2.0 * h).collect();
    let tree = cloud.tree(&support, boundary, order.cube);
    let c = &cloud;
    let inp = ForceInput {
        pos: &c.pos,
        vel: &c.vel,
        mass: &c.mass,
        h: &c.h,
        rho: &c.rho,
        u: &c.u,
        omega: &c.omega,
        state: &c.state,
        bin: &c.bin,
        hubble: f.hubble,
    };
    let results = on_own_domain(|| force_with(par, &tree, &inp, &over, active));
    Across { results, ghosts: c.pos.len() - n_own, rounds: 1, requests_out: reqs.len(), requests_in }
}

/// Gas for checking the loops across ranks: a uniform background with a dense clump across the
/// box's corner (so h varies tenfold), random velocities, energies and time bins.
#[derive(Debug, Clone)]
pub struct Sample {
    /// Positions in the unit cube.
    pub pos: Vec<[f64; 3]>,
    /// Velocities.
    pub vel: Vec<[f64; 3]>,
    /// Masses.
    pub mass: Vec<f64>,
    /// Internal energies.
    pub u: Vec<f64>,
    /// Time bins.
    pub bin: Vec<u8>,
}

impl Sample {
    /// `n` particles from `seed`, wrapped into the box on `boundary`'s periodic axes.
    pub fn clumpy(n: usize, boundary: Boundary, seed: u64) -> Self {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let clump =
            |rng: &mut rand_chacha::ChaCha8Rng| 0.97 + 0.04 * (0..4).map(|_| rng.random::<f64>() - 0.5).sum::<f64>();
        let pos = (0..n)
            .map(|i| {
                let x = if i % 5 < 3 { rng.random() } else { std::array::from_fn(|_| clump(&mut rng)) };
                boundary.wrap(x)
            })
            .collect();
        Sample {
            pos,
            vel: (0..n).map(|_| std::array::from_fn(|_| rng.random::<f64>() - 0.5)).collect(),
            mass: (0..n).map(|_| 1.0 + 0.1 * rng.random::<f64>()).collect(),
            u: (0..n).map(|_| 1.0 + rng.random::<f64>()).collect(),
            bin: (0..n).map(|_| rng.random_range(0..6)).collect(),
        }
    }
}

impl Sample {
    /// Indices of the particles in the Morton order of their bounding cube (what a cut into
    /// domains follows).
    pub fn morton_order(&self) -> Vec<usize> {
        let (lo, hi) = Cube::bounds(&self.pos);
        let cube = Cube::of_bounds(&lo, &hi);
        let mut by_key: Vec<usize> = (0..self.pos.len()).collect();
        by_key.sort_by_key(|&i| cube.key(&self.pos[i]));
        by_key
    }

    /// The particles `mine` (ascending) as a rank's own gas, with their global IDs (indices).
    pub fn share(&self, mine: &[usize]) -> (Sample, Vec<u64>) {
        let pick = |v: &[f64]| mine.iter().map(|&i| v[i]).collect::<Vec<f64>>();
        let pick3 = |v: &[[f64; 3]]| mine.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let own = Sample {
            pos: pick3(&self.pos),
            vel: pick3(&self.vel),
            mass: pick(&self.mass),
            u: pick(&self.u),
            bin: mine.iter().map(|&i| self.bin[i]).collect(),
        };
        (own, mine.iter().map(|&i| i as u64).collect())
    }
}

/// h and ρ after a density pass over `set` (results `d`) from `h_in`; ρ = 1 elsewhere.
fn updated<E>(h_in: &[f64], set: &[usize], d: &[DensityResult<E>]) -> (Vec<f64>, Vec<f64>) {
    let (mut h, mut rho) = (h_in.to_vec(), vec![1.0; h_in.len()]);
    for (&i, r) in set.iter().zip(d) {
        (h[i], rho[i]) = (r.h, r.rho);
    }
    (h, rho)
}

/// The hooks of a check over the particles `idx` (indices into the whole sample, in the order
/// the loops index them): what [`compare_with_one_rank_with`] builds for one rank (all of the
/// sample) and for each rank's share.
pub trait CheckHooks: Sync {
    /// The density loop's hook.
    type Density: DensityHook<Sum = <Self::DensityGhosted as DensityHook>::Sum>
        + Travels<Extended = Self::DensityGhosted>;
    /// [`Self::Density`] over own particles then ghosts.
    type DensityGhosted: DensityHook;
    /// The force loop's hook.
    type Force: ForceHook<Sum = <Self::ForceGhosted as ForceHook>::Sum> + Travels<Extended = Self::ForceGhosted>;
    /// [`Self::Force`] over own particles then ghosts.
    type ForceGhosted: ForceHook;
    /// The hooks over the sample's particles `idx`.
    fn over(&self, idx: &[usize]) -> (Self::Density, Self::Force);
}

/// Pure hydrodynamics in a check.
impl CheckHooks for NoHook {
    type Density = NoHook;
    type DensityGhosted = NoHook;
    type Force = NoHook;
    type ForceGhosted = NoHook;
    fn over(&self, _: &[usize]) -> (NoHook, NoHook) {
        (NoHook, NoHook)
    }
}

/// One check's results: density and force loops for the targets.
type Checked<C> = (
    Vec<DensityResult<<<C as CheckHooks>::Density as DensityHook>::Sum>>,
    Vec<ForceSum<<<C as CheckHooks>::Force as ForceHook>::Sum>>,
);

/// A density pass over `set` of `g` from `h_in`, then the force loop for `set` (with Ω = 1 and
/// no ∇·v, ∇×v in the state), with the hooks `hooks` over `idx` (the sample's indices of `g`):
/// on one rank with `ids` None and all of `g`, or across ranks with `g` this rank's gas and
/// `ids` their global IDs.
#[allow(clippy::too_many_arguments)]
fn density_then_force<C: CheckHooks>(
    comm: &dyn Comm,
    par: &SphParams,
    (g, idx, hooks): (&Sample, &[usize], &C),
    ids: Option<&[u64]>,
    h_in: &[f64],
    set: &[usize],
    b: Boundary,
    h0: f64,
) -> Checked<C> {
    let n = g.pos.len();
    let (dh, fh) = hooks.over(idx);
    let d = match ids {
        None => {
            let tree = Tree::build(&g.pos, &vec![0.0; n], None, b);
            let inp = DensityInput { pos: &g.pos, vel: &g.vel, mass: &g.mass, h: h_in };
            on_own_domain(|| density_with(par, &tree, &inp, &dh, set, h0))
        }
        Some(id) => {
            let own = OwnGas { id, pos: &g.pos, vel: &g.vel, mass: &g.mass, h: h_in };
            density_across_with(comm, par, &own, &dh, b, set, h0).results
        }
    };
    let (h, rho) = updated(h_in, set, &d);
    let (zeros, omega) = (vec![0.0; n], vec![1.0; n]);
    let state = GasState::compute(par, &g.u, &rho, &h, &zeros, &zeros);
    let (pos, vel, mass, u, bin) = (&g.pos, &g.vel, &g.mass, &g.u, &g.bin);
    let f = ForceInput { pos, vel, mass, h: &h, rho: &rho, u, omega: &omega, state: &state, bin, hubble: 0.0 };
    let fs = match ids {
        None => {
            let tree = Tree::build(&g.pos, &h.iter().map(|h| 2.0 * h).collect::<Vec<_>>(), None, b);
            on_own_domain(|| force_with(par, &tree, &f, &fh, set))
        }
        Some(id) => force_across_with(comm, par, id, &f, &fh, b, set).results,
    };
    (d, fs)
}

/// This rank's part of a check: every rank holds all of `g`, takes its share of the Morton
/// order (ranks cut at the fractions `cuts`, one fewer than the ranks), runs the loops across
/// ranks for its targets in `set` and compares them with one rank's loops over all of `g`.
/// Returns (targets compared, density results differing, force sums differing), summed over
/// the ranks. Pure hydro: [`compare_with_one_rank_with`] with [`NoHook`]. Collective.
pub fn compare_with_one_rank(
    comm: &dyn Comm,
    par: &SphParams,
    g: &Sample,
    h_in: &[f64],
    set: &[usize],
    b: Boundary,
    cuts: &[f64],
) -> [usize; 3] {
    compare_with_one_rank_with(comm, par, g, &NoHook, h_in, set, b, cuts)
}

/// [`compare_with_one_rank`] with the hooks of `hooks` (their sums are compared too).
#[allow(clippy::too_many_arguments)]
pub fn compare_with_one_rank_with<C: CheckHooks>(
    comm: &dyn Comm,
    par: &SphParams,
    g: &Sample,
    hooks: &C,
    h_in: &[f64],
    set: &[usize],
    b: Boundary,
    cuts: &[f64],
) -> [usize; 3] {
    let n = g.pos.len();
    let by_key = g.morton_order();
    let bounds: Vec<usize> =
        std::iter::once(0).chain(cuts.iter().map(|c| (c * n as f64) as usize)).chain([n]).collect();
    assert_eq!(bounds.len(), comm.size() + 1, "one cut fewer than ranks");
    let h0 = super::density::initial_h(&g.pos, par);
    let all: Vec<usize> = (0..n).collect();
    let (d_one, f_one) = density_then_force(comm, par, (g, &all, hooks), None, h_in, set, b, h0);
    let mut mine = by_key[bounds[comm.rank()]..bounds[comm.rank() + 1]].to_vec();
    mine.sort_unstable();
    let (own, id) = g.share(&mine);
    let local_set: Vec<usize> = (0..mine.len()).filter(|&k| set.binary_search(&mine[k]).is_ok()).collect();
    let h_own: Vec<f64> = mine.iter().map(|&i| h_in[i]).collect();
    let (d, f) = density_then_force(comm, par, (&own, &mine, hooks), Some(&id), &h_own, &local_set, b, h0);
    let mut count = [local_set.len() as f64, 0.0, 0.0];
    for (k, &l) in local_set.iter().enumerate() {
        let t = set.binary_search(&mine[l]).expect("a target");
        count[1] += (d[k] != d_one[t]) as u8 as f64;
        count[2] += (f[k] != f_one[t]) as u8 as f64;
    }
    comm.all_reduce(&mut count, Reduce::Sum);
    count.map(|c| c as usize)
}

/// `frozenflux selfcheck`: the SPH loops across the world's ranks against one rank, on a clumpy
/// periodic sample of `n` gas particles (all active from unknown h, then two thirds active from
/// known h). Collective.
pub fn selfcheck(comm: &dyn Comm, n: usize, seed: u64) -> Result<String, String> {
    let par = SphParams::from_config(&crate::config::SphConfig::default(), 3);
    let b = Boundary::periodic([1.0; 3]);
    let g = Sample::clumpy(n, b, seed);
    let cuts: Vec<f64> = (1..comm.size()).map(|r| r as f64 / comm.size() as f64).collect();
    let all: Vec<usize> = (0..n).collect();
    let first = compare_with_one_rank(comm, &par, &g, &vec![0.0; n], &all, b, &cuts);
    let h0 = super::density::initial_h(&g.pos, &par);
    let h_prev: Vec<f64> = (0..n).map(|i| h0 * (0.8 + 0.4 * (i % 7) as f64 / 6.0)).collect();
    let part: Vec<usize> = (0..n).filter(|i| i % 3 != 0).collect();
    let second = compare_with_one_rank(comm, &par, &g, &h_prev, &part, b, &cuts);
    let what = format!("SPH across domains, {n} gas particles on {} ranks", comm.size());
    if first == [n, 0, 0] && second == [part.len(), 0, 0] {
        Ok(format!("{what}: densities and hydro forces bit-identical to one rank (all active, then two thirds)"))
    } else {
        Err(format!("{what}: (targets, density differing, force differing) = {first:?} and {second:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::SphConfig;
    use crate::parallel::local::run_local;

    /// Density and forces on 1–4 thread ranks equal one rank's bit for bit: open and periodic,
    /// every particle active (from unknown h), a partial active set (from known h) and guesses
    /// far too small (targets asked again), with a rank that holds no gas.
    #[test]
    fn sph_across_ranks_is_bit_identical_to_one_rank() {
        let par = SphParams::from_config(&SphConfig::default(), 3);
        let n = 3000;
        for b in [Boundary::open(), Boundary::periodic([1.0; 3])] {
            let g = Sample::clumpy(n, b, 3);
            let all: Vec<usize> = (0..n).collect();
            let h0 = super::super::density::initial_h(&g.pos, &par);
            let tree = Tree::build(&g.pos, &vec![0.0; n], None, b);
            let inp = DensityInput { pos: &g.pos, vel: &g.vel, mass: &g.mass, h: &vec![0.0; n] };
            let d_all = density(&par, &tree, &inp, &all, h0);
            assert!(d_all.iter().all(|r| r.converged));
            let h: Vec<f64> = d_all.iter().map(|r| r.h).collect();
            let spread = h.iter().fold(0.0, |m: f64, &x| m.max(x)) / h.iter().fold(f64::MAX, |m, &x| m.min(x));
            assert!(spread > 5.0, "h varies {spread}-fold");
            let part: Vec<usize> = (0..n).filter(|i| i % 3 != 0).collect();
            let cases = [
                (vec![0.0; n], all.clone()),
                (h.iter().map(|h| 0.9 * h).collect::<Vec<_>>(), part.clone()),
                (h.iter().map(|h| 0.3 * h).collect(), part.clone()),
            ];
            for cuts in [vec![], vec![0.5], vec![0.2, 0.7], vec![0.3, 0.3, 0.8]] {
                for (h_in, set) in &cases {
                    let got = run_local(cuts.len() + 1, |c| compare_with_one_rank(c, &par, &g, h_in, set, b, &cuts));
                    assert!(got.iter().all(|&r| r == [set.len(), 0, 0]), "cuts {cuts:?}, {b:?}: {got:?}");
                }
            }
        }
    }
}

#[cfg(test)]
mod routing {
    use super::*;
    use crate::config::SphConfig;
    use crate::parallel::local::run_local;

    /// A dense clump on one rank and a few sparse particles, whose 2h covers the clump, on the
    /// other: the clump's force loop needs the sparse particles through their own 2h (the
    /// gather–scatter condition), although its requests' radii are tiny. Routing must send
    /// those requests by the patches' largest 2h; routing by the requests' radii alone makes
    /// the clump's forces differ from one rank's.
    #[test]
    fn requests_reach_the_ranks_whose_particles_reach_back() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (clump, sparse) = (1000, 20);
        let n = clump + sparse;
        // the clump fills [0, 0.04]³, the first octant of the cube of all points; the sparse
        // particles fill x in [0.55, 1] (later octants), so few that 2h reaches the clump
        let pos: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let x: [f64; 3] = std::array::from_fn(|_| rng.random::<f64>());
                if i < clump {
                    x.map(|c| 0.04 * c)
                } else {
                    [0.55 + 0.45 * x[0], x[1], x[2]]
                }
            })
            .collect();
        let g = Sample {
            pos,
            vel: (0..n).map(|_| std::array::from_fn(|_| rng.random::<f64>() - 0.5)).collect(),
            mass: vec![1.0; n],
            u: vec![1.0; n],
            bin: vec![0; n],
        };
        let par = SphParams::from_config(&SphConfig::default(), 3);
        let all: Vec<usize> = (0..n).collect();
        let cut = (clump as f64 + 0.5) / n as f64;
        assert!(g.morton_order()[..clump].iter().all(|&i| i < clump), "the cut puts the clump on rank 0 alone");
        let got = run_local(2, |c| compare_with_one_rank(c, &par, &g, &vec![0.0; n], &all, Boundary::open(), &[cut]));
        assert!(got.iter().all(|&r| r == [n, 0, 0]), "{got:?}");
    }

    /// Search points travel to the ranks whose gas reaches them by its own 2h (the symmetric
    /// condition), not only by the points' radii: a clump of points with tiny radii on rank 0,
    /// and on rank 1 sparse gas whose 2h reaches the clump. Routing by the radii alone would
    /// send rank 1 nothing.
    #[test]
    fn search_points_reach_the_gas_that_reaches_them() {
        use rand::{Rng, SeedableRng};
        let got = run_local(2, |c| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3 + c.rank() as u64);
            let (n, scale, shift, support) =
                if c.rank() == 0 { (1000, 0.04, 0.0, 0.001) } else { (20, 0.45, 0.55, 2.0) };
            let pos: Vec<[f64; 3]> = (0..n)
                .map(|_| std::array::from_fn(|k| if k == 0 { shift } else { 0.0 } + scale * rng.random::<f64>()))
                .collect();
            let sup = vec![support; n];
            let tree = Tree::build(&pos, &sup, None, Boundary::open());
            let points: Vec<usize> = if c.rank() == 0 { (0..n).collect() } else { Vec::new() };
            send_to_reach(c, (&tree, &pos, &sup), &points, |_| 0.002, |i| i as u64)
        });
        assert!(got[0].is_empty(), "rank 1 sent no points");
        let mut tags: Vec<u64> = got[1].iter().map(|p| p.2).collect();
        tags.sort_unstable();
        assert_eq!(tags, (0..1000).collect::<Vec<u64>>(), "rank 1 gets every point of the clump, with its tag");
        assert!(got[1].iter().all(|p| p.1 == 0.002), "with its radius");
    }
}

/// Ghost counts for docs/PERFORMANCE.md (MPI, stage 2 part 3): `cargo test --release --lib
/// ghost_sizes -- --ignored --nocapture`.
#[cfg(test)]
mod sizes {
    use super::*;
    use crate::config::SphConfig;
    use crate::parallel::local::run_local;

    #[test]
    #[ignore = "a measurement, not a check"]
    fn ghost_sizes() {
        let par = SphParams::from_config(&SphConfig::default(), 3);
        let n = 100_000;
        println!("| gas | boundary | ranks | own per rank | density ghosts / own, h unknown | rounds | density ghosts / own, h known | rounds | force ghosts / own | force neighbours on other ranks / own | density requests received / all-gathered, h known | force requests received / all-gathered |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
        for (name, b) in [("open", Boundary::open()), ("periodic", Boundary::periodic([1.0; 3]))] {
            let g = Sample::clumpy(n, b, 3);
            let h0 = super::super::density::initial_h(&g.pos, &par);
            let by_key = g.morton_order();
            // the neighbours a rank's targets truly have on other ranks, from the one-rank tree
            let all: Vec<usize> = (0..n).collect();
            let tree = Tree::build(&g.pos, &vec![0.0; n], None, b);
            let inp = DensityInput { pos: &g.pos, vel: &g.vel, mass: &g.mass, h: &vec![0.0; n] };
            let h_all: Vec<f64> = density(&par, &tree, &inp, &all, h0).iter().map(|r| r.h).collect();
            let tree = Tree::build(&g.pos, &h_all.iter().map(|h| 2.0 * h).collect::<Vec<_>>(), None, b);
            for ranks in [2, 4, 8] {
                let rows = run_local(ranks, |c| {
                    let mut mine = by_key[c.rank() * n / ranks..(c.rank() + 1) * n / ranks].to_vec();
                    mine.sort_unstable();
                    let (own, id) = g.share(&mine);
                    let Sample { pos, vel, mass, u, bin } = own;
                    let all: Vec<usize> = (0..mine.len()).collect();
                    let zeros = vec![0.0; mine.len()];
                    let own = OwnGas { id: &id, pos: &pos, vel: &vel, mass: &mass, h: &zeros };
                    let first = density_across(c, &par, &own, b, &all, h0);
                    let (h, _) = updated(&zeros, &all, &first.results);
                    let own = OwnGas { h: &h, ..own };
                    let d = density_across(c, &par, &own, b, &all, h0);
                    let (h, rho) = updated(&h, &all, &d.results);
                    let state = GasState::compute(&par, &u, &rho, &h, &zeros, &zeros);
                    let omega = vec![1.0; mine.len()];
                    let f = ForceInput {
                        pos: &pos,
                        vel: &vel,
                        mass: &mass,
                        h: &h,
                        rho: &rho,
                        u: &u,
                        omega: &omega,
                        state: &state,
                        bin: &bin,
                        hubble: 0.0,
                    };
                    let fs = force_across(c, &par, &id, &f, b, &all);
                    let mut own_or_needed = vec![0u8; n];
                    mine.iter().for_each(|&i| own_or_needed[i] = 1);
                    for &a in &mine {
                        tree.for_each_symmetric(g.pos[a], 2.0 * h_all[a], |hit| {
                            if own_or_needed[hit.j] == 0 {
                                own_or_needed[hit.j] = 2;
                            }
                        });
                    }
                    let needed = own_or_needed.iter().filter(|&&m| m == 2).count();
                    // what an all-gather of the requests would have brought: every other rank's
                    let mut made = [d.requests_out as f64, fs.requests_out as f64];
                    c.all_reduce(&mut made, crate::parallel::Reduce::Sum);
                    let share = |got: usize, made: f64, own: usize| got as f64 / (made - own as f64).max(1.0);
                    let traffic = [
                        share(d.requests_in, made[0], d.requests_out),
                        share(fs.requests_in, made[1], fs.requests_out),
                    ];
                    ((mine.len(), first.ghosts, first.rounds, d.ghosts, d.rounds, fs.ghosts, needed), traffic)
                });
                let traffic: Vec<[f64; 2]> = rows.iter().map(|r| r.1).collect();
                let rows: Vec<_> = rows.into_iter().map(|r| r.0).collect();
                let span = |k: usize| {
                    let v = traffic.iter().map(|t| t[k]);
                    format!("{:.3}–{:.3}", v.clone().fold(f64::MAX, f64::min), v.fold(0.0, f64::max))
                };
                type Row = (usize, usize, usize, usize, usize, usize, usize);
                let frac = |k: fn(&Row) -> usize| {
                    let v: Vec<f64> = rows.iter().map(|r| k(r) as f64 / r.0 as f64).collect();
                    format!(
                        "{:.3}–{:.3}",
                        v.iter().fold(f64::MAX, |a, &b| a.min(b)),
                        v.iter().fold(0.0, |a: f64, &b| a.max(b))
                    )
                };
                println!(
                    "| {n} clumpy | {name} | {ranks} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    n / ranks,
                    frac(|r| r.1),
                    rows.iter().map(|r| r.2).max().unwrap_or(0),
                    frac(|r| r.3),
                    rows.iter().map(|r| r.4).max().unwrap_or(0),
                    frac(|r| r.5),
                    frac(|r| r.6),
                    span(0),
                    span(1)
                );
            }
        }
    }
}
