//! The octree across ranks (MPI stage 2): each rank holds only its own particles, yet every
//! force is **bit-identical to the one-rank tree's**.
//!
//! The one-rank tree T is reproduced piece by piece:
//! - The particles are cut along T's Morton order by a [`Domain`] whose cuts never split a node of
//!   at most `max(leaf_size, group_size)` particles. Every leaf and every walk group of T then
//!   lies on one rank, and the nodes that span several ranks (*top nodes*) are internal in T.
//! - Each rank builds its particles' part of T in T's root cube ([`Octree::build_in`]), splitting
//!   every top node. The largest nodes wholly its own (*top leaves*) have T's particles, order and
//!   moments, provided the rank's particles are stored in the one-rank order (the global index).
//! - The top leaves of all ranks travel to all (the *skeleton*). Every rank derives the top nodes
//!   from them and computes their moments from their children, exactly as T's build does.
//! - For the walk, every rank sends every other one its **locally essential tree**: the nodes of
//!   its own subtrees that a walk from the other rank's targets could reach. It finds them by
//!   walking its tree with the other rank's request boxes (the bounding box of its active targets
//!   in each node of at most `REQUEST_SIZE` particles below its top leaves, slightly enlarged;
//!   every walk group lies inside one such node). The group walk's tests are monotone in the
//!   box: a node a box accepts is accepted by every group and lone target inside it, and a node
//!   beyond the TreePM cut-off for a box is beyond it for all of them. So the pruned tree holds
//!   every node T's walks would visit for those targets, with T's data, in T's order.
//! - Accepted nodes travel closed (moments only); opened leaves travel with their particles. A
//!   closed node that a walk would open is a broken guarantee, not a silent error: its first
//!   particle is [`CLOSED`], and a walk that opens it panics on the index.
//! - Relative criterion: targets without |a_old| (the first call) need a geometric pass first,
//!   whose result sets the |a_old| the relative pass then uses, so their essential trees are
//!   exchanged twice (geometric, then relative).
//!
//! [`DistTreeGravity`] keeps the tree between rebuilds and refreshes it exactly as `TreeGravity`
//! does; `problems::nbody` drives it for the collisionless problems (`problem plummer` on several
//! ranks), and the integrator on domains (`integrate::domains`) for gas runs, where it is also
//! TreePM's short range (`gravity::treepm::dist` adds the long range).

use super::walk::{GroupBox, Sink};
use super::{group_pass, Crit, Node, Octree, Slot, TreeParams};
use crate::config::Opening;
use crate::io::checkpoint::Record;
use crate::parallel::domain::{cell_of, child_centre, redistribute, Cube, Domain, KEY_LEVELS};
use crate::parallel::{gather_all, Comm, Pack};
use crate::particles::Particles;
use rayon::prelude::*;

/// First-particle index of a node that travelled closed: opening it is a bug (module docs).
pub const CLOSED: u32 = u32::MAX;

/// Relative margin by which request boxes are enlarged and |a_old| lowered against rounding.
const MARGIN: f64 = 1e-9;

/// Targets per request box at most (more where a walk group or a leaf is larger): each box is
/// a node of the tree holding whole walk groups, so that the box's tests bound the groups'
/// (module docs). Smaller boxes import less and cost more request walks.
const REQUEST_SIZE: usize = 256;

/// Forces of one distributed call: per active particle (in the order of `active`) the
/// acceleration and potential, and the interactions summed.
#[derive(Debug, Clone, Default)]
pub struct Forces {
    /// Accelerations.
    pub acc: Vec<[f64; 3]>,
    /// Potentials.
    pub pot: Vec<f64>,
    /// Interactions of all active particles.
    pub interactions: u64,
    /// Particles this rank imported from others (its largest essential tree of the call).
    pub imported: usize,
    /// Interactions of each active particle's walk (in the order of `active`): the cost that
    /// balances the next domain cut.
    pub cost: Vec<u64>,
}

/// Depth of every node of `t` (root 0), from the pre-order `next` links.
fn depths(t: &Octree) -> Vec<u32> {
    let mut d = vec![0u32; t.nodes.len()];
    let mut stack: Vec<u32> = Vec::new();
    for (n, nd) in t.nodes.iter().enumerate() {
        while stack.last().is_some_and(|&e| n as u32 >= e) {
            stack.pop();
        }
        d[n] = stack.len() as u32;
        if !nd.leaf {
            stack.push(nd.next);
        }
    }
    d
}

/// A node as it travels: cell key and depth, the node's data, and for an opened leaf its
/// particles (position, mass, softening).
#[derive(Debug, Clone, Default)]
struct Rec {
    key: u64,
    depth: u32,
    /// First record of an own top leaf's run.
    head: bool,
    open: bool,
    node: Node,
    parts: Vec<([f64; 3], f64, f64)>,
}

fn pack_key(k: u64, out: &mut Vec<f64>) {
    ((k >> 32) as u32).pack(out);
    (k as u32).pack(out);
}

fn unpack_key(w: &mut &[f64]) -> u64 {
    (u32::unpack(w) as u64) << 32 | u32::unpack(w) as u64
}

impl Pack for Node {
    fn pack(&self, out: &mut Vec<f64>) {
        self.center.pack(out);
        out.extend([self.half, self.len]);
        self.com.pack(out);
        out.push(self.mass);
        out.extend_from_slice(&self.iq);
        out.extend([self.rmax, self.eps_max, self.eps_mean, self.eps2_mean]);
        self.lo.pack(out);
        self.hi.pack(out);
        self.count.pack(out);
        self.leaf.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let mut nd =
            Node { center: <[f64; 3]>::unpack(w), half: f64::unpack(w), len: f64::unpack(w), ..Node::default() };
        nd.com = <[f64; 3]>::unpack(w);
        nd.mass = f64::unpack(w);
        nd.iq = std::array::from_fn(|_| f64::unpack(w));
        (nd.rmax, nd.eps_max, nd.eps_mean, nd.eps2_mean) =
            (f64::unpack(w), f64::unpack(w), f64::unpack(w), f64::unpack(w));
        (nd.lo, nd.hi) = (<[f64; 3]>::unpack(w), <[f64; 3]>::unpack(w));
        (nd.count, nd.leaf) = (u32::unpack(w), bool::unpack(w));
        nd
    }
}

impl Pack for Rec {
    fn pack(&self, out: &mut Vec<f64>) {
        pack_key(self.key, out);
        self.depth.pack(out);
        self.head.pack(out);
        self.open.pack(out);
        self.node.pack(out);
        self.parts.len().pack(out);
        for (x, m, e) in &self.parts {
            x.pack(out);
            out.extend([*m, *e]);
        }
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let (key, depth, head, open) = (unpack_key(w), u32::unpack(w), bool::unpack(w), bool::unpack(w));
        let node = Node::unpack(w);
        let n = usize::unpack(w);
        let parts = (0..n).map(|_| (<[f64; 3]>::unpack(w), f64::unpack(w), f64::unpack(w))).collect();
        Rec { key, depth, head, open, node, parts }
    }
}

/// What one rank asks of the others: per top leaf with active targets, the box of those targets,
/// whether some lack |a_old| and the smallest known |a_old|.
#[derive(Debug, Clone, Copy)]
struct Request {
    b: GroupBox,
    missing: bool,
    a_min: f64,
}

impl Pack for Request {
    fn pack(&self, out: &mut Vec<f64>) {
        let (c, h, rsoft) = self.b.parts();
        c.pack(out);
        h.pack(out);
        out.extend([rsoft, self.a_min]);
        self.missing.pack(out);
    }
    fn unpack(w: &mut &[f64]) -> Self {
        let (c, h, rsoft, a_min) = (<[f64; 3]>::unpack(w), <[f64; 3]>::unpack(w), f64::unpack(w), f64::unpack(w));
        Request { b: GroupBox::from_parts(c, h, rsoft), missing: bool::unpack(w), a_min }
    }
}

/// Marks of a locally-essential-tree walk: 1 = the node is used whole, 2 = it is opened.
struct Marks(Vec<u8>);

impl Sink for Marks {
    fn node(&mut self, _: &Octree, n: u32) {
        self.0[n as usize] = self.0[n as usize].max(1);
    }
    fn range(&mut self, _: &Octree, _: u32, _: u32) {}
    fn leaf(&mut self, _: &Octree, n: u32) {
        self.0[n as usize] = 2;
    }
    fn open(&mut self, _: &Octree, n: u32) {
        self.0[n as usize] = 2;
    }
}

/// One rank's view of the distributed tree: its own part of T, the skeleton of all top leaves,
/// and the hybrid tree assembled from them (and from the others' essential trees).
struct View {
    rank: usize,
    domain: Domain,
    /// Whether the moments bound radii by the cells (right after a build) or not (refresh).
    in_cubes: bool,
    /// This rank's part of T (top nodes split, partial).
    local: Octree,
    local_depth: Vec<u32>,
    /// Local node index of each own top leaf (in the order of `skeleton[rank]`).
    local_leaves: Vec<usize>,
    /// Per rank, its top leaves.
    skeleton: Vec<Vec<Rec>>,
    /// The hybrid tree: T's pre-order restricted to what this rank has.
    tree: Octree,
    /// Depth of each hybrid node, and per own top leaf its hybrid node index.
    depth: Vec<u32>,
    own_leaves: Vec<usize>,
}

impl View {
    /// Build this rank's part of T and exchange the top leaves (collective).
    fn new(comm: &dyn Comm, domain: &Domain, p: &Particles, leaf_size: usize) -> Self {
        let (me, cube) = (comm.rank(), domain.cube);
        let shared = |depth: usize, c: &[f64; 3]| depth < KEY_LEVELS && !domain.holds_cell(me, cube.key(c), depth);
        Self::with_local(comm, domain, Octree::build_in(p, cube, leaf_size, &shared))
    }

    /// The view around this rank's part of T, `local` (built, or imported for a restart):
    /// the top leaves are exchanged and the hybrid tree assembled (collective).
    fn with_local(comm: &dyn Comm, domain: &Domain, local: Octree) -> Self {
        let (me, cube) = (comm.rank(), domain.cube);
        let shared = |depth: usize, c: &[f64; 3]| depth < KEY_LEVELS && !domain.holds_cell(me, cube.key(c), depth);
        let local_depth = depths(&local);
        let (mut leaves, mut local_leaves) = (Vec::new(), Vec::new());
        let mut n = 0;
        while n < local.nodes.len() {
            let (nd, d) = (&local.nodes[n], local_depth[n] as usize);
            if shared(d, &nd.center) {
                n += 1;
                continue;
            }
            let key = cell_of(cube.key(&nd.center), d.min(KEY_LEVELS)).0;
            leaves.push(Rec { key, depth: d as u32, head: true, open: false, node: nd.clone(), parts: Vec::new() });
            local_leaves.push(n);
            n = nd.next as usize;
        }
        let skeleton = gather_all(comm, &leaves);
        let mut v = View {
            rank: me,
            domain: domain.clone(),
            in_cubes: true,
            local,
            local_depth,
            local_leaves,
            skeleton,
            tree: Octree::default(),
            depth: Vec::new(),
            own_leaves: Vec::new(),
        };
        v.assemble(&[], false);
        v
    }

    /// Keep the structure, take the drifted positions of the same particles `p` and recompute
    /// the moments as T's refresh does (radii no longer bounded by the cells); the top leaves
    /// travel again (collective).
    fn refresh(&mut self, comm: &dyn Comm, p: &Particles) {
        self.local.refresh(p);
        let mine: Vec<Rec> = self.skeleton[self.rank]
            .iter()
            .zip(&self.local_leaves)
            .map(|(r, &n)| Rec { node: self.local.nodes[n].clone(), ..r.clone() })
            .collect();
        self.skeleton = gather_all(comm, &mine);
        self.in_cubes = false;
        self.assemble(&[], false);
    }

    /// Centre and half side of the depth-`depth` cell of key `k` (the build's arithmetic).
    fn cell(&self, k: u64, depth: usize) -> ([f64; 3], f64) {
        let (mut c, mut half) = (self.domain.cube.center, self.domain.cube.half);
        for l in 0..depth {
            let o = (k >> (3 * (KEY_LEVELS - 1 - l))) & 7;
            let q = 0.5 * half;
            c = child_centre(&c, o as usize, q);
            half = q;
        }
        (c, half)
    }

    /// Assemble the hybrid tree from the top nodes, the own subtrees and, for remote top
    /// leaves, the essential trees `lets` (per sender, runs of records each starting with a top
    /// leaf). Remote top leaves without one are closed (`sealed`) or, for the essential-tree
    /// walks, childless internal nodes that a walk may open harmlessly.
    fn assemble(&mut self, lets: &[Vec<Rec>], sealed: bool) {
        let me = self.rank;
        // (key, depth, what): 0 = top node, 1 + r = top leaf of rank r at index i.
        let mut items: Vec<(u64, u32, usize, usize)> = Vec::new();
        for (r, leaves) in self.skeleton.iter().enumerate() {
            for (i, l) in leaves.iter().enumerate() {
                items.push((l.key, l.depth, 1 + r, i));
                for d in 0..l.depth.min(KEY_LEVELS as u32) {
                    items.push((cell_of(l.key, d as usize).0, d, 0, 0));
                }
            }
        }
        items.sort_unstable();
        items.dedup_by(|a, b| a.2 == 0 && b.2 == 0 && a.0 == b.0 && a.1 == b.1);
        let mut imported: std::collections::HashMap<(u64, u32), &[Rec]> = std::collections::HashMap::new();
        for recs in lets {
            let mut s = 0;
            while s < recs.len() {
                assert!(recs[s].head, "an essential tree's run starts with its top leaf");
                let e = s + 1 + recs[s + 1..].iter().position(|r| r.head).unwrap_or(recs.len() - s - 1);
                imported.insert((recs[s].key, recs[s].depth), &recs[s..e]);
                s = e;
            }
        }
        // reserve what the hybrid tree can hold at most: pushing into growing vectors would
        // double their capacity, and the hybrid tree is the largest allocation of a call
        let recs = lets.iter().map(Vec::len).sum::<usize>();
        let parts = lets.iter().flatten().map(|r| r.parts.len()).sum::<usize>();
        let mut h = Hybrid::with_capacity(items.len() + self.local.nodes.len() + recs, self.local.pos.len() + parts);
        for &(key, depth, what, i) in &items {
            if what == 0 {
                let (center, half) = self.cell(key, depth as usize);
                h.push(Node { center, half, ..Node::default() }, depth, Part::Top, None);
            } else if what - 1 == me {
                h.own_leaves.push(h.nodes.len());
                h.splice_local(&self.local, &self.local_depth, self.local_leaves[i]);
            } else if let Some(recs) = imported.get(&(key, depth)) {
                for r in recs.iter() {
                    h.push_rec(r, sealed);
                }
            } else {
                let mut nd = self.skeleton[what - 1][i].node.clone();
                if sealed {
                    (nd.leaf, nd.first) = (true, CLOSED);
                } else {
                    nd.leaf = false;
                }
                h.push(nd, depth, Part::Remote, None);
            }
        }
        (self.tree, self.depth, self.own_leaves) = h.finish(&self.local, self.in_cubes);
    }

    /// The request boxes for the targets `slots` (sorted by hybrid rank): one per node of the
    /// own top leaves' subtrees that holds at most [`REQUEST_SIZE`] particles (or is a leaf, or
    /// a walk group), the largest such. Each walk group lies inside one of them.
    fn requests(&self, slots: &[Slot], prm: &TreeParams) -> Vec<Request> {
        let relative = prm.opening == Opening::Relative;
        let size = REQUEST_SIZE.max(prm.group_size);
        let mut out = Vec::new();
        let mut ends = Vec::new();
        for &l in &self.own_leaves {
            ends.clear();
            self.tree.group_ends_in(l, self.tree.nodes[l].next as usize, size, &mut ends);
            let mut from = slots.partition_point(|s| s.rank < self.tree.nodes[l].first);
            for &end in &ends {
                let to = from + slots[from..].partition_point(|s| s.rank < end);
                let s = &slots[from..to];
                from = to;
                let Some(b) = GroupBox::of(s.iter().map(Slot::target), prm.short_range) else { continue };
                let missing = relative && s.iter().any(|s| s.a_old <= 0.0);
                let a_min = s.iter().map(|s| s.a_old).filter(|&a| a > 0.0).fold(f64::INFINITY, f64::min);
                out.push(Request { b: b.enlarged(MARGIN), missing, a_min });
            }
        }
        out
    }

    /// The essential tree of this rank's subtrees for `reqs` of another rank under the
    /// geometric (`geometric`) or the relative criterion: the opened own top leaves' runs.
    fn essential(&self, reqs: &[Request], geometric: bool, prm: &TreeParams) -> Vec<Rec> {
        let mut marks = Marks(vec![0; self.tree.nodes.len()]);
        for q in reqs {
            let crit = if geometric {
                if prm.opening == Opening::Relative && !q.missing {
                    continue;
                }
                Crit::Geometric { theta2: prm.theta * prm.theta }
            } else if q.a_min.is_finite() {
                Crit::Relative { k: prm.err_tol_force_acc * q.a_min * (1.0 - MARGIN) / prm.g }
            } else {
                continue;
            };
            self.tree.walk(&q.b, crit, prm.short_range, &mut marks);
        }
        let mut out = Vec::new();
        for (j, &l) in self.own_leaves.iter().enumerate() {
            if marks.0[l] < 2 {
                continue;
            }
            let keys = |k: usize| if k == 0 { self.skeleton[self.rank][j].key } else { 0 };
            let mut n = l;
            while n < self.tree.nodes[l].next as usize {
                let nd = &self.tree.nodes[n];
                if marks.0[n] == 0 {
                    n = nd.next as usize;
                    continue;
                }
                let open = marks.0[n] == 2;
                let parts = if open && nd.leaf {
                    let r = nd.first as usize..(nd.first + nd.count) as usize;
                    r.map(|j| (self.tree.pos[j], self.tree.mass[j], self.tree.eps[j])).collect()
                } else {
                    Vec::new()
                };
                out.push(Rec { key: keys(n - l), depth: self.depth[n], head: n == l, open, node: nd.clone(), parts });
                n = if open { n + 1 } else { nd.next as usize };
            }
        }
        out
    }

    /// Trade essential trees for everyone's `reqs` and re-assemble the sealed hybrid tree.
    fn import(&mut self, comm: &dyn Comm, reqs: &[Vec<Request>], geometric: bool, prm: &TreeParams) -> usize {
        let me = self.rank;
        let send: Vec<Vec<f64>> = (0..comm.size())
            .into_par_iter()
            .map(|r| {
                let mut w = Vec::new();
                if r != me {
                    self.essential(&reqs[r], geometric, prm).iter().for_each(|x| x.pack(&mut w));
                }
                w
            })
            .collect();
        // (the buffers are freed as they are sent, and each rank's words once unpacked)
        let got = comm.all_to_all_owned(send);
        let lets: Vec<Vec<Rec>> = got
            .into_iter()
            .map(|words| {
                let mut w = &words[..];
                let mut v = Vec::new();
                while !w.is_empty() {
                    v.push(Rec::unpack(&mut w));
                }
                v
            })
            .collect();
        let imported = lets.iter().flatten().map(|r| r.parts.len()).sum();
        self.assemble(&lets, true);
        imported
    }

    /// Walk groups of the own subtrees (end hybrid ranks, ascending).
    fn group_ends(&self, group_size: usize) -> Vec<u32> {
        let mut ends = Vec::new();
        for &l in &self.own_leaves {
            self.tree.group_ends_in(l, self.tree.nodes[l].next as usize, group_size, &mut ends);
        }
        ends
    }
}

/// Where a hybrid node comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Part {
    /// A top node: moments from its children, computed here.
    Top,
    /// An own subtree's node, from the local tree.
    Own,
    /// Another rank's node (skeleton or essential tree).
    Remote,
}

/// The hybrid tree under construction.
#[derive(Default)]
struct Hybrid {
    nodes: Vec<Node>,
    depth: Vec<u32>,
    part: Vec<Part>,
    own_leaves: Vec<usize>,
    pos: Vec<[f64; 3]>,
    mass: Vec<f64>,
    eps: Vec<f64>,
    /// Hybrid rank of each own particle's local tree rank (`local_first`, `hybrid_first`, count).
    own_ranges: Vec<(u32, u32, u32)>,
}

impl Hybrid {
    /// An empty tree with room for `nodes` nodes and `parts` particles.
    fn with_capacity(nodes: usize, parts: usize) -> Self {
        Hybrid {
            nodes: Vec::with_capacity(nodes),
            depth: Vec::with_capacity(nodes),
            part: Vec::with_capacity(nodes),
            pos: Vec::with_capacity(parts),
            mass: Vec::with_capacity(parts),
            eps: Vec::with_capacity(parts),
            ..Hybrid::default()
        }
    }

    fn push(&mut self, nd: Node, depth: u32, part: Part, parts: Option<&[([f64; 3], f64, f64)]>) {
        let mut nd = nd;
        if let Some(parts) = parts {
            nd.first = self.pos.len() as u32;
            for (x, m, e) in parts {
                self.pos.push(*x);
                self.mass.push(*m);
                self.eps.push(*e);
            }
        }
        self.nodes.push(nd);
        self.depth.push(depth);
        self.part.push(part);
    }

    /// An imported record: opened leaves with their particles, closed nodes sealed (or as
    /// childless internal nodes while unsealed).
    fn push_rec(&mut self, r: &Rec, sealed: bool) {
        let mut nd = r.node.clone();
        if r.open && nd.leaf {
            self.push(nd, r.depth, Part::Remote, Some(&r.parts));
        } else {
            if !r.open {
                (nd.leaf, nd.first) = if sealed { (true, CLOSED) } else { (false, 0) };
            }
            self.push(nd, r.depth, Part::Remote, None);
        }
    }

    /// Copy the own subtree of the local tree's node `start` (a top leaf), with its particles.
    fn splice_local(&mut self, local: &Octree, local_depth: &[u32], start: usize) {
        let (f, c) = (local.nodes[start].first, local.nodes[start].count);
        let base = self.pos.len() as u32;
        self.own_ranges.push((f, base, c));
        let r = f as usize..(f + c) as usize;
        self.pos.extend_from_slice(&local.pos[r.clone()]);
        self.mass.extend_from_slice(&local.mass[r.clone()]);
        self.eps.extend_from_slice(&local.eps[r]);
        for n in start..local.nodes[start].next as usize {
            let mut nd = local.nodes[n].clone();
            nd.first = nd.first - f + base;
            self.push(nd, local_depth[n], Part::Own, None);
        }
    }

    /// Links (`next`), top-node moments and particle ranks of the finished node list.
    fn finish(mut self, local: &Octree, in_cubes: bool) -> (Octree, Vec<u32>, Vec<usize>) {
        let len = self.nodes.len();
        let mut stack: Vec<usize> = Vec::new();
        for n in 0..len {
            while stack.last().is_some_and(|&s| self.depth[s] >= self.depth[n]) {
                self.nodes[stack.pop().unwrap_or(0)].next = n as u32;
            }
            stack.push(n);
        }
        for s in stack {
            self.nodes[s].next = len as u32;
        }
        let mut t = Octree { nodes: self.nodes, pos: self.pos, mass: self.mass, eps: self.eps, ..Octree::default() };
        // Top nodes: moments from their children, as T's build computes them.
        for n in (0..len).rev().filter(|&n| self.part[n] == Part::Top) {
            let (children, nc) = t.children(n);
            t.nodes[n].count = children[..nc].iter().map(|&c| t.nodes[c as usize].count).sum();
            t.internal_moments(n, in_cubes);
            t.nodes[n].set_len();
        }
        t.rank = vec![0; local.len()];
        t.order = vec![u32::MAX; t.pos.len()];
        for &(f, base, c) in &self.own_ranges {
            for k in 0..c {
                let i = local.order[(f + k) as usize];
                t.rank[i as usize] = base + k;
                t.order[(base + k) as usize] = i;
            }
        }
        t.depth = self.depth.iter().copied().max().unwrap_or(0) as usize;
        (t, self.depth, self.own_leaves)
    }
}

/// Forces on this rank's `active` particles of `p` (its own particles, stored in the one-rank
/// order) from every rank's particles, by the distributed tree (module docs): bit-identical to
/// one [`TreeGravity`](super::TreeGravity) call with a fresh build on all particles. `a_old[i]`
/// is particle i's |a| of the previous call (0: unknown) for the relative criterion. Collective.
pub fn forces(
    comm: &dyn Comm,
    domain: &Domain,
    p: &Particles,
    active: &[usize],
    a_old: &[f64],
    prm: &TreeParams,
) -> Forces {
    View::new(comm, domain, p, prm.leaf_size).forces(comm, p, active, a_old, prm)
}

impl View {
    /// The walks of one call on the built or refreshed view (module docs).
    fn forces(&mut self, comm: &dyn Comm, p: &Particles, active: &[usize], a_old: &[f64], prm: &TreeParams) -> Forces {
        let v = self;
        let relative = prm.opening == Opening::Relative;
        let mut slots: Vec<Slot> = active
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                let a_old = if relative { a_old[i] } else { 0.0 };
                Slot { k, target_eps: p.softening[i], x: p.pos[i], a_old, ..Slot::default() }
            })
            .collect();
        place(v, &mut slots, active, prm.group_size);
        slots.sort_unstable_by_key(|s| s.rank);
        let geo = Crit::Geometric { theta2: prm.theta * prm.theta };
        let mut imported = 0;
        if !relative || comm.any(slots.iter().any(|s| s.a_old <= 0.0)) {
            let reqs = gather_all(comm, &v.requests(&slots, prm));
            imported = imported.max(v.import(comm, &reqs, true, prm));
            place(v, &mut slots, active, prm.group_size);
            let tree = &v.tree;
            slots.par_chunk_by_mut(|a, b| a.group == b.group).for_each(|g| {
                group_pass(tree, g, |s| !relative || s.a_old <= 0.0, geo, prm);
                for s in g.iter_mut().filter(|s| relative && s.a_old <= 0.0) {
                    s.a_old = prm.g * (s.a[0] * s.a[0] + s.a[1] * s.a[1] + s.a[2] * s.a[2]).sqrt();
                }
            });
        }
        if relative {
            let reqs = gather_all(comm, &v.requests(&slots, prm));
            imported = imported.max(v.import(comm, &reqs, false, prm));
            place(v, &mut slots, active, prm.group_size);
            let tree = &v.tree;
            slots.par_chunk_by_mut(|a, b| a.group == b.group).for_each(|g| {
                let a_min = g.iter().map(|s| s.a_old).filter(|&a| a > 0.0).fold(f64::INFINITY, f64::min);
                let crit = Crit::Relative { k: prm.err_tol_force_acc * a_min / prm.g };
                group_pass(tree, g, |s| s.a_old > 0.0, crit, prm);
            });
        }
        let m = active.len();
        let mut out = Forces { acc: vec![[0.0; 3]; m], pot: vec![0.0; m], interactions: 0, imported, cost: vec![0; m] };
        for s in &slots {
            out.acc[s.k] = [prm.g * s.a[0], prm.g * s.a[1], prm.g * s.a[2]];
            out.pot[s.k] = prm.g * s.f;
            out.cost[s.k] = s.n;
            out.interactions += s.n;
        }
        out
    }
}

/// The distributed tree as a solver kept between calls: it rebuilds when T would (the force
/// evaluations of all ranks since the last build reach `rebuild_fraction` of all particles) and
/// otherwise refreshes, as [`TreeGravity`](super::TreeGravity) does, so a run gives the one-rank
/// run's forces. Before a rebuild the caller may re-cut the domain and move the particles
/// ([`DistTreeGravity::rebuild_due`]); between rebuilds each rank keeps the same particles.
#[derive(Default)]
pub struct DistTreeGravity {
    view: Option<View>,
    evals_since_build: f64,
}

impl DistTreeGravity {
    /// A solver that has not built yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Whether the next call rebuilds (`n_total`: all ranks' particles). Every rank gets the same
    /// answer.
    pub fn rebuild_due(&self, prm: &TreeParams, n_total: usize) -> bool {
        self.view.is_none() || self.evals_since_build >= prm.rebuild_fraction * n_total as f64
    }

    /// What a checkpoint keeps (for an exact restart): the evaluations since the last build
    /// and, once built, the view's domain and the structure of this rank's part of T. The rest
    /// of the view is derived from them, and the moments are recomputed by the next call's
    /// refresh, as on one rank.
    pub fn export_state(&self) -> Record<'_> {
        let mut r = Record::new();
        r.put_f64("evals_since_build", self.evals_since_build);
        if let Some(v) = &self.view {
            r.put_record("domain", v.domain.to_record());
            r.put_record("local", v.local.export_structure());
        }
        r
    }

    /// The solver of [`DistTreeGravity::export_state`], for this rank's particles `p` as they
    /// were saved with it. Collective (the top leaves travel again).
    pub fn import_state(comm: &dyn Comm, r: &Record, p: &Particles) -> Result<Self, String> {
        let evals_since_build = r.f64("evals_since_build");
        let parsed = r.has("local").then(|| {
            let domain = Domain::from_record(r.record("domain")?)?;
            Ok::<_, String>((domain, Octree::import_structure(r.record("local")?, p)?))
        });
        // what the ranks read must agree before they exchange: every rank has a view, or none
        // (all build at the first call)
        let failed = evals_since_build.is_err() || matches!(parsed, Some(Err(_)));
        let (some, none) = (comm.any(parsed.is_some()), comm.any(parsed.is_none()));
        if comm.any(failed) || (some && none) {
            let mine = match (evals_since_build, parsed) {
                (Err(e), _) | (_, Some(Err(e))) => e,
                _ => "this rank's part is sound".into(),
            };
            return Err(format!("the ranks' saved gravity trees do not fit together ({mine})"));
        }
        let view = parsed.map(|d| {
            let (domain, local) = d.expect("checked");
            View::with_local(comm, &domain, local)
        });
        Ok(Self { view, evals_since_build: evals_since_build.expect("checked") })
    }

    /// Forces on the `active` particles of this rank's `p` (cut by `domain`, in the one-rank
    /// order). Collective.
    pub fn compute(
        &mut self,
        comm: &dyn Comm,
        domain: &Domain,
        p: &Particles,
        active: &[usize],
        a_old: &[f64],
        prm: &TreeParams,
    ) -> Forces {
        let mut n = [p.len() as f64, active.len() as f64];
        comm.all_reduce(&mut n, crate::parallel::Reduce::Sum);
        let due = self.rebuild_due(prm, n[0] as usize);
        let view = match self.view.take() {
            Some(mut v) if !due && v.domain == *domain => {
                v.refresh(comm, p);
                v
            }
            _ => {
                self.evals_since_build = 0.0;
                View::new(comm, domain, p, prm.leaf_size)
            }
        };
        self.evals_since_build += n[1];
        let view = self.view.insert(view);
        view.forces(comm, p, active, a_old, prm)
    }
}

/// This rank's share of the replicated set `all` (the same on every rank) under a domain
/// balanced by particle count, cut at nodes of more than `min_split` particles: the particles
/// dealt round-robin first, then migrated to their owners as a run would, and stored in the
/// one-rank order. Returns the domain, the share (collisionless: kind, id, mass, position,
/// velocity, softening) and each particle's index in `all`. Collective.
pub fn scatter(comm: &dyn Comm, all: &Particles, min_split: usize) -> (Domain, Particles, Vec<usize>) {
    let mine: Vec<usize> = (comm.rank()..all.len()).step_by(comm.size()).collect();
    let (domain, idx) = match redistribute(comm, mine, |&i| all.pos[i], |_| 1.0, |&i| i as u64, min_split) {
        Ok(d) => d,
        Err(_) => (Domain { cube: Cube { center: [0.0; 3], half: 0.0 }, cuts: vec![0; comm.size() + 1] }, Vec::new()),
    };
    let mut p = Particles::new(3);
    for &i in &idx {
        p.push(all.kind[i], all.id[i], all.mass[i], all.pos[i], all.vel[i]);
        *p.softening.last_mut().expect("pushed") = all.softening[i];
    }
    (domain, p, idx)
}

/// Check the distributed tree on this world against the one-rank tree: a Plummer sphere of `n`
/// particles (seed `seed`), two calls of the relative criterion, every rank holding only its
/// share. Every rank also computes the one-rank forces on the whole set for the comparison.
/// Returns a report, or which forces differed. Collective (`frozenflux selfcheck`).
pub fn selfcheck(comm: &dyn Comm, n: usize, seed: u64) -> Result<String, String> {
    use super::super::GravitySolver;
    let all = crate::gravity::samples::plummer_sphere(n, 1.0, 0.01, seed);
    let prm = TreeParams::new(1.0);
    let mut one = super::TreeGravity::new(TreeParams { rebuild_fraction: 0.0, ..prm });
    let (domain, p, idx) = scatter(comm, &all, prm.leaf_size.max(prm.group_size));
    let (every, active): (Vec<usize>, Vec<usize>) = ((0..all.len()).collect(), (0..p.len()).collect());
    let (mut acc, mut pot) = (vec![[0.0; 3]; n], vec![0.0; n]);
    let (mut a_old, mut bad, mut imported) = (vec![0.0; p.len()], [0.0; 2], [0.0]);
    for call in 0..2 {
        one.compute(&all, &every, &mut acc, &mut pot);
        let f = forces(comm, &domain, &p, &active, &a_old, &prm);
        for (k, &i) in idx.iter().enumerate() {
            let same = f.acc[k].map(f64::to_bits) == acc[i].map(f64::to_bits) && f.pot[k].to_bits() == pot[i].to_bits();
            bad[call] += (!same) as u8 as f64;
            a_old[k] = (f.acc[k][0] * f.acc[k][0] + f.acc[k][1] * f.acc[k][1] + f.acc[k][2] * f.acc[k][2]).sqrt();
        }
        imported[0] = f64::max(imported[0], f.imported as f64);
    }
    comm.all_reduce(&mut bad, crate::parallel::Reduce::Sum);
    comm.all_reduce(&mut imported, crate::parallel::Reduce::Max);
    let what = format!("distributed gravity tree, Plummer sphere of {n} particles on {} ranks", comm.size());
    if bad == [0.0; 2] {
        Ok(format!(
            "{what}: forces and potentials bit-identical to the one-rank tree in both calls \
             (first without |a_old|, then the relative criterion); largest essential tree {} particles",
            imported[0]
        ))
    } else {
        Err(format!("{what}: {} and {} particles differ from the one-rank tree in calls 1 and 2", bad[0], bad[1]))
    }
}

/// Set each slot's hybrid rank and walk group in the current hybrid tree of `v` (an assembly
/// moves the own particles' ranks, never their order).
fn place(v: &View, slots: &mut [Slot], active: &[usize], group_size: usize) {
    let ends = v.group_ends(group_size);
    for s in slots.iter_mut() {
        s.rank = v.tree.rank[active[s.k]];
        s.group = if group_size <= 1 { s.rank } else { ends.partition_point(|&e| e <= s.rank) as u32 };
    }
}

#[cfg(test)]
mod tests {
    use super::super::{ShortRange, TreeGravity};
    use super::*;
    use crate::gravity::kernel::SofteningKernel;
    use crate::gravity::samples::{clustered_box, plummer_sphere};
    use crate::gravity::GravitySolver;
    use crate::parallel::local::run_local;

    /// Two calls (first without |a_old|, then with the first's) on 1–4 ranks, against the
    /// one-rank solver rebuilding at each call: every force, potential and interaction count
    /// bit-identical, every particle on one rank.
    fn check(all: &Particles, prm: TreeParams) {
        let mut one = TreeGravity::new(TreeParams { rebuild_fraction: 0.0, ..prm });
        let every: Vec<usize> = (0..all.len()).collect();
        let mut want = Vec::new();
        for _ in 0..2 {
            let (mut acc, mut pot) = (vec![[0.0; 3]; all.len()], vec![0.0; all.len()]);
            one.compute(all, &every, &mut acc, &mut pot);
            want.push((acc, pot, one.interactions()));
        }
        for ranks in 1..=4 {
            let out = run_local(ranks, |comm| {
                let (domain, p, idx) = scatter(comm, all, prm.leaf_size.max(prm.group_size));
                let active: Vec<usize> = (0..p.len()).collect();
                let first = forces(comm, &domain, &p, &active, &vec![0.0; p.len()], &prm);
                let a_old: Vec<f64> =
                    first.acc.iter().map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()).collect();
                let second = forces(comm, &domain, &p, &active, &a_old, &prm);
                (idx, [first, second])
            });
            let mut seen = vec![0; all.len()];
            for (call, (acc, pot, inter)) in want.iter().enumerate() {
                let mut n = 0;
                let mut imported = 0;
                for (idx, f) in &out {
                    let f = &f[call];
                    for (k, &i) in idx.iter().enumerate() {
                        assert_eq!(
                            f.acc[k].map(f64::to_bits),
                            acc[i].map(f64::to_bits),
                            "{ranks} ranks, call {call}, particle {i}"
                        );
                        assert_eq!(f.pot[k].to_bits(), pot[i].to_bits(), "{ranks} ranks, call {call}, particle {i}");
                        seen[i] += 1;
                    }
                    n += f.interactions;
                    imported += f.imported;
                }
                assert_eq!(n, *inter, "{ranks} ranks, call {call}: interactions");
                // The essential trees are pruned: each rank imports fewer than all remote particles.
                if ranks > 1 {
                    assert!(imported < (ranks - 1) * all.len(), "{ranks} ranks: {imported} imported");
                }
            }
            assert!(seen.iter().all(|&s| s == 2), "{ranks} ranks: every particle on exactly one rank");
        }
    }

    /// A sequence of calls with drifts between them and changing active sets (so that the
    /// solver refreshes between rebuilds), re-cut and re-dealt at each rebuild, on 1–3 thread
    /// ranks: bit-identical to [`TreeGravity`] on all particles.
    #[test]
    fn the_kept_distributed_tree_refreshes_and_rebuilds_as_the_one_rank_tree() {
        let mut all = plummer_sphere(3000, 1.0, 0.02, 4);
        let prm = TreeParams::new(1.0);
        let actives: Vec<Vec<usize>> = (0..7)
            .map(|c| if c % 3 == 0 { (0..all.len()).collect() } else { (c..all.len()).step_by(40).collect() })
            .collect();
        let drift = |p: &mut [[f64; 3]], ids: &[u64], c: usize| {
            for (x, &id) in p.iter_mut().zip(ids) {
                x[0] += 1e-3 * ((id as f64) * 0.37 + c as f64).sin();
                x[1] += 1e-3 * ((id as f64) * 0.11 - c as f64).cos();
            }
        };
        let mut one = TreeGravity::new(prm);
        let mut want = Vec::new();
        for (c, act) in actives.iter().enumerate() {
            let (mut acc, mut pot) = (vec![[0.0; 3]; act.len()], vec![0.0; act.len()]);
            one.compute(&all, act, &mut acc, &mut pot);
            want.push((acc, pot));
            let ids = all.id.clone();
            drift(&mut all.pos, &ids, c);
        }
        let start = plummer_sphere(3000, 1.0, 0.02, 4);
        for ranks in 1..=3 {
            let out = run_local(ranks, |comm| {
                let mut solver = DistTreeGravity::new();
                let (mut domain, mut p, mut idx) = scatter(comm, &start, 16);
                let mut a_old = vec![0.0; start.len()];
                let mut got = Vec::new();
                for (c, act) in actives.iter().enumerate() {
                    if c > 0 && solver.rebuild_due(&prm, start.len()) {
                        // re-deal from the drifted global state (a run moves its own particles)
                        let mut now = start.clone();
                        for cc in 0..c {
                            let ids = now.id.clone();
                            drift(&mut now.pos, &ids, cc);
                        }
                        (domain, p, idx) = scatter(comm, &now, 16);
                    }
                    let local: Vec<usize> = (0..p.len()).filter(|&k| act.binary_search(&idx[k]).is_ok()).collect();
                    let olds: Vec<f64> = idx.iter().map(|&i| a_old[i]).collect();
                    let f = solver.compute(comm, &domain, &p, &local, &olds, &prm);
                    for (j, &k) in local.iter().enumerate() {
                        a_old[idx[k]] = (f.acc[j][0].powi(2) + f.acc[j][1].powi(2) + f.acc[j][2].powi(2)).sqrt();
                        got.push((c, idx[k], f.acc[j], f.pot[j]));
                    }
                    let ids = p.id.clone();
                    drift(&mut p.pos, &ids, c);
                }
                got
            });
            let mut n = 0;
            for (c, i, a, f) in out.into_iter().flatten() {
                let j = actives[c].binary_search(&i).expect("an active particle");
                assert_eq!(
                    a.map(f64::to_bits),
                    want[c].0[j].map(f64::to_bits),
                    "{ranks} ranks, call {c}, particle {i}"
                );
                assert_eq!(f.to_bits(), want[c].1[j].to_bits(), "{ranks} ranks, call {c}, particle {i}");
                n += 1;
            }
            assert_eq!(n, actives.iter().map(Vec::len).sum::<usize>());
        }
    }

    #[test]
    fn distributed_tree_forces_are_bit_identical_to_one_rank_isolated() {
        let p = plummer_sphere(3000, 1.0, 0.02, 11);
        for (kernel, group_size) in [(SofteningKernel::Plummer, 8), (SofteningKernel::Spline, 1)] {
            check(&p, TreeParams { kernel, group_size, ..TreeParams::new(1.0) });
        }
        check(&p, TreeParams { opening: Opening::Geometric, ..TreeParams::new(1.0) });
    }

    #[test]
    fn distributed_tree_forces_are_bit_identical_to_one_rank_periodic() {
        let p = clustered_box(4000, 5);
        let sr = ShortRange { box_size: 1.0, rs: 0.02, r_cut: 0.09 };
        let prm = TreeParams {
            kernel: SofteningKernel::Spline,
            group_size: 16,
            short_range: Some(sr),
            ..TreeParams::new(1.0)
        };
        let mut p = p;
        p.softening.iter_mut().for_each(|e| *e = 0.002);
        check(&p, prm);
    }

    /// The size of the essential trees (`cargo test --release --lib essential_tree_sizes --
    /// --ignored --nocapture`): particles each rank imports, as a fraction of all, for 10⁵
    /// particles on 2, 4 and 8 thread ranks (docs/performance/mpi.md, stage 2).
    #[test]
    #[ignore]
    fn essential_tree_sizes() {
        let n = 100_000;
        let plummer = plummer_sphere(n, 1.0, 0.01, 1);
        let mut boxed = clustered_box(n, 2);
        boxed.softening.iter_mut().for_each(|e| *e = 0.2 / 64.0);
        let rs = 1.25 / 64.0;
        let treepm = TreeParams {
            kernel: SofteningKernel::Spline,
            group_size: 16,
            short_range: Some(ShortRange { box_size: 1.0, rs, r_cut: 4.5 * rs }),
            ..TreeParams::new(1.0)
        };
        for (name, p, prm) in
            [("plummer 1e5, isolated", &plummer, TreeParams::new(1.0)), ("clustered box 1e5, TreePM", &boxed, treepm)]
        {
            for ranks in [2, 4, 8] {
                let out = run_local(ranks, |comm| {
                    let (domain, local, _) = scatter(comm, p, prm.leaf_size.max(prm.group_size));
                    let active: Vec<usize> = (0..local.len()).collect();
                    let first = forces(comm, &domain, &local, &active, &vec![0.0; local.len()], &prm);
                    let a_old: Vec<f64> =
                        first.acc.iter().map(|a| (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()).collect();
                    (local.len(), forces(comm, &domain, &local, &active, &a_old, &prm).imported)
                });
                let own: Vec<String> = out.iter().map(|o| format!("{:.3}", o.0 as f64 / p.len() as f64)).collect();
                let imp: Vec<String> = out.iter().map(|o| format!("{:.3}", o.1 as f64 / p.len() as f64)).collect();
                println!(
                    "{name}, {ranks} ranks: own share {} | imported (second call) {}",
                    own.join(" "),
                    imp.join(" ")
                );
            }
        }
    }
}
