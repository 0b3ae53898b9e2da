//! Octree gravity: monopole + quadrupole moments, GADGET-2 relative or Barnes–Hut opening.
//!
//! **Build.** The root is the bounding cube of all particles. A node is split into octants by
//! comparing each coordinate with the node centre; the octant number is `x | y<<1 | z<<2` and
//! children are stored in that order, so the particle order of the finished tree *is* the Morton
//! (Z-order) sort of the particles, and every node owns one contiguous range of it. Nodes are
//! stored depth-first (pre-order) with a `next` index that skips the subtree, so walks need no
//! stack and no recursion; the build recursion is bounded by [`MAX_DEPTH`].
//!
//! **Bad input (documented fallback).** A node becomes a leaf when it holds at most `leaf_size`
//! particles, when it reaches [`MAX_DEPTH`], or when its children could no longer be told apart in
//! f64 (coincident particles). A leaf is always summed particle by particle with the exact pair
//! law, so coincident particles and extreme outliers (which only make the tree deep, never
//! infinite) give the correct forces; the only cost is a slower walk through such a leaf.
//! Coincident particles with zero softening exert no force on each other (see [`super::kernel`]).
//!
//! **Moments.** Mass, centre of mass, second moment I = Σ m s s (s = x − com), the radius `rmax`
//! of the sphere about the com enclosing the node's particles, and the node's softening:
//! the largest ε (for opening) and the mass-weighted ⟨ε⟩, ⟨ε²⟩ (for the Plummer expansion).
//!
//! **Opening.** A node is used as a whole only if (1) the target lies outside the sphere
//! `rmax + 2.8 ε_pair,max` about its com — the expansion converges and no softening region
//! (spline support, or where Plummer departs strongly from Newton) overlaps the node's extent;
//! (2) the target is not inside the node's cube enlarged by 20% (GADGET-2's safeguard); and (3)
//! the criterion: geometric `l/r ≤ θ` or GADGET-2's relative `G M/r² (l/r)² ≤ α |a_old|`, where
//! `a_old` is the particle's acceleration from the previous call; particles without one (first
//! call, new particles) get a Barnes–Hut pass with θ first, whose result serves as `a_old` for the
//! relative pass, as GADGET-2 does at its first step.
//!
//! **Grouped walks.** Active particles of one small node (at most `group_size`, default one leaf)
//! share one walk whose tests hold for the group's bounding box, and one interaction list that
//! each of them sums (`tree/walk.rs`); a lone active particle walks the criterion above exactly.
//!
//! **Softening in nodes.** Spline kernel: accepted nodes lie entirely outside the support, so the
//! Newtonian expansion is exact to quadrupole order. Plummer: the expansion of the *softened*
//! potential is used with ε² = ¼(ε_a² + 2 ε_a⟨ε⟩ + ⟨ε²⟩), which is the pair softening of eq. (2)
//! for a node of one softening and correct to first order in ε²/r² for mixed nodes.

use super::kernel::{SofteningKernel, SPLINE_H_OVER_EPS};
use super::GravitySolver;
use crate::config::Opening;
use crate::parallel::domain::{child_centre, octant, Cube};
use crate::particles::Particles;
use rayon::prelude::*;
use std::collections::HashMap;
use walk::{with_lists, GroupBox, Sum, Target};

mod walk;

mod lanes;

mod state;

pub mod dist;

/// Hard limit of the tree depth (the root has depth 0).
pub const MAX_DEPTH: usize = 128;

/// Parameters of the tree solver (see [`TreeParams::from_config`](super::TreeParams::from_config)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeParams {
    /// Gravitational constant in code units.
    pub g: f64,
    /// Pair-force shape.
    pub kernel: SofteningKernel,
    /// Opening criterion.
    pub opening: Opening,
    /// Relative criterion tolerance α.
    pub err_tol_force_acc: f64,
    /// Barnes–Hut θ (geometric criterion and first pass of the relative one).
    pub theta: f64,
    /// Most particles in a leaf.
    pub leaf_size: usize,
    /// Periodic short-range mode (TreePM): None = isolated Newtonian tree.
    pub short_range: Option<ShortRange>,
    /// Rebuild the tree once the force evaluations since the last build exceed this fraction of
    /// N; in between only the moments are refreshed from the drifted positions (GADGET-2's
    /// TreeDomainUpdateFrequency). 0 = rebuild at every call.
    pub rebuild_fraction: f64,
    /// Most particles in a walk group: active particles in one tree node of at most this many
    /// particles share one interaction list (`tree/walk.rs`); 1 = one walk per particle.
    pub group_size: usize,
}

/// Default [`TreeParams::group_size`] (see docs/performance/gravity.md for the measurement).
pub const DEFAULT_GROUP_SIZE: usize = 8;

/// The tree's periodic short-range mode of TreePM: separations are minimum images in a cube of
/// side `box_size` (particles in `[0, box_size)`), every pair and node term is multiplied by the
/// short-range factor of split scale `rs` (see [`short_range_force_factor`]), and nodes or
/// particles farther than `r_cut` are skipped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShortRange {
    /// Period of the cube.
    pub box_size: f64,
    /// Split scale r_s.
    pub rs: f64,
    /// Cut-off radius (absolute, typically 4.5 r_s); must be well below box_size / 2.
    pub r_cut: f64,
}

#[inline]
fn wrap_sep(d: f64, l: f64) -> f64 {
    if d > 0.5 * l {
        d - l
    } else if d < -0.5 * l {
        d + l
    } else {
        d
    }
}

impl TreeParams {
    /// GADGET-2-like defaults: Plummer softening, relative criterion α = 0.005, θ = 0.5, 8 per leaf.
    pub fn new(g: f64) -> Self {
        TreeParams {
            g,
            kernel: SofteningKernel::Plummer,
            opening: Opening::Relative,
            err_tol_force_acc: 0.005,
            theta: 0.5,
            leaf_size: 8,
            short_range: None,
            rebuild_fraction: 0.1,
            group_size: DEFAULT_GROUP_SIZE,
        }
    }
}

/// One tree node (see module docs for the meaning of the moments). The fields that the opening
/// test of a walk reads ([`Node::accept_consts`]) come first, in one 64-byte cache line
/// (`repr(C)` keeps the order); the moments used once a node is accepted follow.
#[derive(Debug, Clone, Default)]
#[repr(C)]
struct Node {
    center: [f64; 3],
    /// Side used by the opening criteria: the cube's, or the particles' bounding box once they
    /// have drifted out of it (refresh).
    len: f64,
    rmax: f64,
    eps_max: f64,
    mass: f64,
    count: u32,
    next: u32,
    com: [f64; 3],
    iq: [f64; 6],
    eps_mean: f64,
    eps2_mean: f64,
    half: f64,
    /// Bounding box of the node's particles (low, high corner).
    lo: [f64; 3],
    hi: [f64; 3],
    first: u32,
    leaf: bool,
}

// The opening test's fields fill the first cache line exactly.
const _: () = assert!(std::mem::offset_of!(Node, com) == 64);

/// Per-node constants of the opening tests: the target-independent part of the softening
/// radius, the 20%-enlarged half side of GADGET-2's safeguard, l² (geometric) and M l²
/// (relative criterion). Computed from the node at each test, a few products per tested node
/// (storing them cost 32 bytes per node, 1 MB of `lcdm_gas`'s peak; not timed on its own).
#[derive(Debug, Clone, Copy)]
struct NodeOpening {
    /// rmax + 2.8 · ½ ε_max (the node's share of `rmax + 2.8 ε_pair,max`).
    rlim: f64,
    /// 0.6 l.
    half_box: f64,
    /// l².
    l2: f64,
    /// M l².
    ml2: f64,
}

impl Node {
    /// The opening side `len` from the particles' bounding box, at least the node's cube.
    fn set_len(&mut self) {
        self.len = box_side(&(self.lo, self.hi)).max(2.0 * self.half);
    }

    /// The opening constants from the moments and the side `len`.
    #[inline(always)]
    fn accept_consts(&self) -> NodeOpening {
        let l = self.len;
        NodeOpening {
            rlim: self.rmax + SPLINE_H_OVER_EPS * 0.5 * self.eps_max,
            half_box: 0.6 * l,
            l2: l * l,
            ml2: self.mass * l * l,
        }
    }
}

/// Centre, half side and depth of a node's cube.
#[derive(Debug, Clone, Copy)]
struct Geometry {
    center: [f64; 3],
    half: f64,
    depth: usize,
}

/// An octree over a particle set, particles stored in Morton order.
#[derive(Debug, Clone, Default)]
pub struct Octree {
    nodes: Vec<Node>,
    /// Particle index of each tree rank (u32: the ranks are u32 too).
    order: Vec<u32>,
    rank: Vec<u32>,
    pos: Vec<[f64; 3]>,
    mass: Vec<f64>,
    eps: Vec<f64>,
    depth: usize,
}

impl Octree {
    /// Build the tree of all particles of `p` with at most `leaf_size` particles per leaf.
    pub fn build(p: &Particles, leaf_size: usize) -> Octree {
        let (lo, hi) = Cube::bounds(&p.pos);
        Self::build_in(p, Cube::of_bounds(&lo, &hi), leaf_size, &|_, _| false)
    }

    /// [`Octree::build`] in the root cube `cube`, with every node for which `split(depth,
    /// centre)` holds split even when it holds few particles (the distributed tree's nodes that
    /// other ranks share, see `dist.rs`).
    fn build_in(p: &Particles, cube: Cube, leaf_size: usize, split: &impl Fn(usize, &[f64; 3]) -> bool) -> Octree {
        let n = p.len();
        // ~n / 2 nodes for 8 particles per leaf (4n / leaf size, measured on lcdm_gas and
        // gassphere), so a quarter more is reserved and the excess returned after the build:
        // the node array is never copied while growing.
        let mut t = Octree { nodes: Vec::with_capacity(5 * n / leaf_size.max(1) + 64), ..Default::default() };
        if n == 0 {
            return t;
        }
        let Cube { center, half } = cube;
        let mut order: Vec<usize> = (0..n).collect();
        let mut scratch = vec![0usize; n];
        let geo = Geometry { center, half, depth: 0 };
        t.build_node(p, &mut order, &mut scratch, 0, geo, leaf_size.max(1), split);
        t.nodes.shrink_to_fit();
        t.pos = order.iter().map(|&i| p.pos[i]).collect();
        t.mass = order.iter().map(|&i| p.mass[i]).collect();
        t.eps = order.iter().map(|&i| p.softening[i]).collect();
        t.rank = vec![0; n];
        for (r, &i) in order.iter().enumerate() {
            t.rank[i] = r as u32;
        }
        t.order = order.iter().map(|&i| i as u32).collect();
        t.compute_moments(true);
        t
    }

    /// Keep the tree's structure but take the particles' current positions and recompute every
    /// node's moments. Particles may have left their node's cube, so node radii are then bounded
    /// by the particles themselves, not by the cube. `p` must hold the particles it was built on.
    pub fn refresh(&mut self, p: &Particles) {
        for (k, &i) in self.order.iter().enumerate() {
            self.pos[k] = p.pos[i as usize];
        }
        self.compute_moments(false);
    }

    /// Number of particles in the tree.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// Whether the tree holds no particles.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    #[allow(clippy::too_many_arguments)]
    fn build_node(
        &mut self,
        p: &Particles,
        idx: &mut [usize],
        scratch: &mut [usize],
        first: usize,
        geo: Geometry,
        leaf_size: usize,
        split: &impl Fn(usize, &[f64; 3]) -> bool,
    ) {
        let Geometry { center, half, depth } = geo;
        self.depth = self.depth.max(depth);
        let me = self.nodes.len();
        self.nodes.push(Node { center, half, first: first as u32, count: idx.len() as u32, ..Default::default() });
        let q = 0.5 * half;
        // Children indistinguishable from the parent in f64: coincident particles.
        let unresolvable = (0..3).any(|c| center[c] + q == center[c] || center[c] - q == center[c]) || q == 0.0;
        let few = idx.len() <= leaf_size && !split(depth, &center);
        if few || depth >= MAX_DEPTH || unresolvable {
            self.nodes[me].leaf = true;
            self.nodes[me].next = self.nodes.len() as u32;
            return;
        }
        // Stable counting sort of this range into octants.
        let mut counts = [0usize; 8];
        for &i in idx.iter() {
            counts[octant(&p.pos[i], &center)] += 1;
        }
        let mut start = [0usize; 8];
        for o in 1..8 {
            start[o] = start[o - 1] + counts[o - 1];
        }
        let mut fill = start;
        for &i in idx.iter() {
            let o = octant(&p.pos[i], &center);
            scratch[fill[o]] = i;
            fill[o] += 1;
        }
        idx.copy_from_slice(&scratch[..idx.len()]);
        for o in 0..8 {
            if counts[o] == 0 {
                continue;
            }
            let child = Geometry { center: child_centre(&center, o, q), half: q, depth: depth + 1 };
            let (a, b) = (start[o], start[o] + counts[o]);
            self.build_node(p, &mut idx[a..b], &mut scratch[a..b], first + a, child, leaf_size, split);
        }
        self.nodes[me].next = self.nodes.len() as u32;
    }

    /// Moments bottom-up: in pre-order every child comes after its parent. Allocation-free (a
    /// refresh runs between rebuilds, possibly for a handful of active particles).
    fn compute_moments(&mut self, in_cubes: bool) {
        for n in (0..self.nodes.len()).rev() {
            if self.nodes[n].leaf {
                self.leaf_moments(n);
            } else {
                self.internal_moments(n, in_cubes);
            }
            self.nodes[n].set_len();
        }
    }

    /// Moments and bounding box of leaf `n` from its particles.
    fn leaf_moments(&mut self, n: usize) {
        let nd = &self.nodes[n];
        let r = nd.first as usize..(nd.first + nd.count) as usize;
        let (mut m, mut mx, mut me, mut me2, mut emax) = (0.0, [0.0; 3], 0.0, 0.0, 0.0f64);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for j in r.clone() {
            let (w, x, e) = (self.mass[j], self.pos[j], self.eps[j]);
            m += w;
            for c in 0..3 {
                mx[c] += w * x[c];
                lo[c] = lo[c].min(x[c]);
                hi[c] = hi[c].max(x[c]);
            }
            me += w * e;
            me2 += w * e * e;
            emax = emax.max(e);
        }
        let com = [mx[0] / m, mx[1] / m, mx[2] / m];
        let (mut iq, mut rmax) = ([0.0; 6], 0.0f64);
        for j in r {
            let s = [self.pos[j][0] - com[0], self.pos[j][1] - com[1], self.pos[j][2] - com[2]];
            add_outer(&mut iq, self.mass[j], &s);
            rmax = rmax.max((s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt());
        }
        let nd = &mut self.nodes[n];
        (nd.mass, nd.com, nd.iq, nd.rmax, nd.lo, nd.hi) = (m, com, iq, rmax, lo, hi);
        (nd.eps_max, nd.eps_mean, nd.eps2_mean) = (emax, me / m, me2 / m);
    }

    /// Moments and bounding box of internal node `n` from its children's (parallel-axis
    /// theorem for the second moment; radius bounded by the children's spheres and, right after
    /// a build, by the node's cube).
    fn internal_moments(&mut self, n: usize, in_cubes: bool) {
        let (children, nc) = self.children(n);
        let children = &children[..nc];
        let (mut m, mut mx, mut me, mut me2, mut emax) = (0.0, [0.0; 3], 0.0, 0.0, 0.0f64);
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for &c in children {
            let ch = &self.nodes[c as usize];
            m += ch.mass;
            for k in 0..3 {
                mx[k] += ch.mass * ch.com[k];
                lo[k] = lo[k].min(ch.lo[k]);
                hi[k] = hi[k].max(ch.hi[k]);
            }
            me += ch.mass * ch.eps_mean;
            me2 += ch.mass * ch.eps2_mean;
            emax = emax.max(ch.eps_max);
        }
        let com = [mx[0] / m, mx[1] / m, mx[2] / m];
        let (mut iq, mut rmax) = ([0.0; 6], 0.0f64);
        for &c in children {
            let ch = &self.nodes[c as usize];
            let d = [ch.com[0] - com[0], ch.com[1] - com[1], ch.com[2] - com[2]];
            for k in 0..6 {
                iq[k] += ch.iq[k];
            }
            add_outer(&mut iq, ch.mass, &d);
            rmax = rmax.max((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() + ch.rmax);
        }
        let nd = &mut self.nodes[n];
        if in_cubes {
            // The node's cube also bounds it: distance from com to the farthest corner.
            let corner: f64 = (0..3).map(|k| ((com[k] - nd.center[k]).abs() + nd.half).powi(2)).sum::<f64>().sqrt();
            rmax = rmax.min(corner);
        }
        (nd.mass, nd.com, nd.iq, nd.rmax, nd.lo, nd.hi) = (m, com, iq, rmax, lo, hi);
        (nd.eps_max, nd.eps_mean, nd.eps2_mean) = (emax, me / m, me2 / m);
    }

    /// Child node indices of internal node `n` (at most 8) and their number.
    fn children(&self, n: usize) -> ([u32; 8], usize) {
        let (mut out, mut k) = ([0u32; 8], 0);
        let mut c = n + 1;
        while c < self.nodes[n].next as usize {
            out[k] = c as u32;
            k += 1;
            c = self.nodes[c].next as usize;
        }
        (out, k)
    }

    /// End ranks (exclusive, ascending) of the walk groups: the largest nodes holding at most
    /// `group_size` particles (a leaf if it holds more), which partition the particle order.
    fn group_ends(&self, group_size: usize) -> Vec<u32> {
        let mut ends = Vec::new();
        self.group_ends_in(0, self.nodes.len(), group_size, &mut ends);
        ends
    }

    /// [`Octree::group_ends`] of the nodes `start..end` (whole subtrees), appended to `ends`.
    fn group_ends_in(&self, start: usize, end: usize, group_size: usize, ends: &mut Vec<u32>) {
        let mut n = start;
        while n < end {
            let nd = &self.nodes[n];
            if nd.leaf || nd.count as usize <= group_size {
                ends.push(nd.first + nd.count);
                n = nd.next as usize;
            } else {
                n += 1;
            }
        }
    }

    /// Number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.nodes.len()
    }

    /// Deepest level reached (root = 0).
    pub fn depth(&self) -> usize {
        self.depth
    }

    /// Particle indices in tree (Morton) order.
    pub fn order(&self) -> &[u32] {
        &self.order
    }

    /// Largest number of particles in one leaf.
    pub fn max_leaf_count(&self) -> usize {
        self.nodes.iter().filter(|n| n.leaf).map(|n| n.count as usize).max().unwrap_or(0)
    }

    /// Total mass, centre of mass and second moment Σ m s s (xx, yy, zz, xy, xz, yz) of the root.
    pub fn root_moments(&self) -> Option<(f64, [f64; 3], [f64; 6])> {
        self.nodes.first().map(|r| (r.mass, r.com, r.iq))
    }
}

/// Largest side of a bounding box.
fn box_side(b: &([f64; 3], [f64; 3])) -> f64 {
    (0..3).map(|c| b.1[c] - b.0[c]).fold(0.0, f64::max)
}

fn add_outer(iq: &mut [f64; 6], w: f64, s: &[f64; 3]) {
    iq[0] += w * s[0] * s[0];
    iq[1] += w * s[1] * s[1];
    iq[2] += w * s[2] * s[2];
    iq[3] += w * s[0] * s[1];
    iq[4] += w * s[0] * s[2];
    iq[5] += w * s[1] * s[2];
}

/// Opening criterion of one walk.
#[derive(Debug, Clone, Copy)]
enum Crit {
    /// Accept if l² < θ² r².
    Geometric { theta2: f64 },
    /// Accept if M l² ≤ k r⁴ with k = α |a_old| / G.
    Relative { k: f64 },
}

/// Forces on the targets of one walk group (slots with `a_old` set for the relative criterion):
/// targets without |a_old| first get a geometric pass, whose result then serves as |a_old|
/// (and stays their force if it is zero); the relative pass uses the group's smallest |a_old|.
fn group_forces(tree: &Octree, g: &mut [Slot], prm: &TreeParams) {
    let relative = prm.opening == Opening::Relative;
    let geo = Crit::Geometric { theta2: prm.theta * prm.theta };
    if !relative || g.iter().any(|s| s.a_old <= 0.0) {
        group_pass(tree, g, |s| !relative || s.a_old <= 0.0, geo, prm);
        for s in g.iter_mut().filter(|s| s.a_old <= 0.0) {
            s.a_old = prm.g * (s.a[0] * s.a[0] + s.a[1] * s.a[1] + s.a[2] * s.a[2]).sqrt();
        }
    }
    if relative {
        let a_min = g.iter().map(|s| s.a_old).filter(|&a| a > 0.0).fold(f64::INFINITY, f64::min);
        let crit = Crit::Relative { k: prm.err_tol_force_acc * a_min / prm.g };
        group_pass(tree, g, |s| s.a_old > 0.0, crit, prm);
    }
}

/// One walk for the selected targets of a group under `crit`: their forces are replaced, the
/// interactions added.
///
/// A lone target of the isolated tree sums as it walks (no list). TreePM lists even a lone
/// target: its lanes then hold only the particles within its cut-off, and their single-precision
/// evaluation costs less than the walk's scalar pair terms.
fn group_pass(tree: &Octree, g: &mut [Slot], select: impl Fn(&Slot) -> bool, crit: Crit, prm: &TreeParams) {
    let sr = prm.short_range;
    let mut chosen = g.iter_mut().filter(|s| select(s));
    if let (Some(first), None, None) = (chosen.next(), chosen.next(), sr) {
        first.add(tree.walk_one(first.target(), crit, prm.kernel));
        return;
    }
    let Some(b) = GroupBox::of(g.iter().filter(|s| select(s)).map(Slot::target), sr) else { return };
    with_lists(|lists| {
        tree.interaction_lists(&b, crit, sr, lists);
        for s in g.iter_mut().filter(|s| select(s)) {
            s.add(tree.evaluate(s.target(), lists, prm.kernel, sr));
        }
    });
}

/// The tree solver: builds an [`Octree`] at each call and walks it for the active particles.
#[derive(Debug, Clone)]
pub struct TreeGravity {
    /// Parameters.
    pub params: TreeParams,
    old_ids: Vec<u64>,
    old_acc: Vec<f64>,
    interactions: u64,
    tree: Octree,
    built_ids: Vec<u64>,
    evals_since_build: usize,
    /// The active particles of a call in tree order (kept between calls, as are `slots`).
    targets: Vec<WalkTarget>,
    /// The targets of one batch of walk groups.
    slots: Vec<Slot>,
    /// End ranks (exclusive, ascending) of the walk groups' tree nodes.
    group_ends: Vec<u32>,
    /// Interactions of each particle's last walk: how the walk is shared among MPI ranks (by
    /// work). It decides only who computes what, never a result, so it is not checkpointed.
    walk_cost: Vec<u32>,
}

/// One active particle of a call: its index in the call's arrays (`k`), its tree rank, group,
/// position, softening and |a_old|, and its result (per unit G) with the interactions used.
#[derive(Debug, Clone, Copy, Default)]
struct Slot {
    k: usize,
    rank: u32,
    /// Walk group (targets of one group are adjacent after the sort by rank).
    group: u32,
    target_eps: f64,
    x: [f64; 3],
    /// |a_old| used by the relative criterion (0: unknown, a geometric pass comes first).
    a_old: f64,
    a: [f64; 3],
    f: f64,
    n: u64,
}

impl Slot {
    fn target(&self) -> Target {
        Target { x: self.x, eps: self.target_eps, rank: self.rank }
    }

    /// Take the result of a pass (replacing an earlier one) and add its interactions.
    fn add(&mut self, sum: Sum) {
        (self.a, self.f) = (sum.a, sum.pot);
        self.n += sum.inter;
    }
}

/// An active particle of a call: its tree rank, walk group and index in the call's arrays.
#[derive(Debug, Clone, Copy)]
struct WalkTarget {
    rank: u32,
    group: u32,
    k: u32,
}

/// Targets walked per batch (whole walk groups; a larger group is a batch of its own). Only one
/// batch's [`Slot`]s (96 B each) exist at a time, so that the walk holds ~12 B per active
/// particle between calls instead of a slot each (6 MB for `lcdm_gas`'s 65,536 particles),
/// and 256 groups of 32 per batch keep the threads' tails short.
const WALK_BATCH: usize = 8192;

impl TreeGravity {
    /// A tree solver with parameters `params`.
    pub fn new(params: TreeParams) -> Self {
        Self {
            params,
            old_ids: Vec::new(),
            old_acc: Vec::new(),
            interactions: 0,
            tree: Octree::default(),
            built_ids: Vec::new(),
            evals_since_build: 0,
            targets: Vec::new(),
            slots: Vec::new(),
            group_ends: Vec::new(),
            walk_cost: Vec::new(),
        }
    }

    /// The tree of the last call (empty once given back: after a call that makes the next one
    /// rebuild it).
    pub fn tree(&self) -> &Octree {
        &self.tree
    }

    /// Take `tree` as the solver's tree together with what is derived from its structure (the
    /// walk groups). Every tree the solver walks comes through here — a build, or an import
    /// for a restart — so the groups can never be those of another structure; the walk's
    /// result depends on them (one interaction list per group).
    fn set_tree(&mut self, tree: Octree) {
        self.tree = tree;
        self.group_ends = self.tree.group_ends(self.params.group_size);
    }

    /// Forget the old accelerations (the next relative-criterion call starts with a θ pass).
    pub fn reset(&mut self) {
        self.old_ids.clear();
        self.old_acc.clear();
    }

    /// Replace the stored |a_old| of `active` particles by the magnitudes of `acc` (e.g. the total
    /// TreePM force, which GADGET-2's relative criterion uses), when the relative criterion is on.
    pub fn set_old_acc(&mut self, active: &[usize], acc: &[[f64; 3]]) {
        if self.params.opening != Opening::Relative || self.old_acc.len() < active.iter().max().map_or(0, |m| m + 1) {
            return;
        }
        for (k, &i) in active.iter().enumerate() {
            self.old_acc[i] = (acc[k][0] * acc[k][0] + acc[k][1] * acc[k][1] + acc[k][2] * acc[k][2]).sqrt();
        }
    }

    /// Bring the stored |a_old| into the current particle order (matched by id).
    fn align_old(&mut self, p: &Particles) {
        if self.old_ids == p.id {
            return;
        }
        let map: HashMap<u64, f64> = self.old_ids.iter().cloned().zip(self.old_acc.iter().cloned()).collect();
        self.old_acc = p.id.iter().map(|id| map.get(id).cloned().unwrap_or(0.0)).collect();
        self.old_ids = p.id.clone();
    }

    /// The forces on `active` (times G into `acc` and `pot`) from the current tree, and the
    /// number of interactions. Targets are walked in tree (Morton) order, so that each walk group
    /// is a run of adjacent targets, in batches of whole groups. Each group is one task with a
    /// fixed list order: results do not depend on the threads or the batches. With several MPI
    /// ranks each walks a contiguous run of whole groups, then all trade.
    fn walk_targets(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) -> u64 {
        let prm = self.params;
        let relative = prm.opening == Opening::Relative;
        let (tree, ends) = (&self.tree, &self.group_ends);
        self.targets.clear();
        // exact: Vec's doubling would keep up to twice the largest active set
        self.targets.reserve_exact(active.len());
        self.targets.extend(active.iter().enumerate().map(|(k, &i)| {
            let rank = tree.rank[i];
            let group = if prm.group_size <= 1 { rank } else { ends.partition_point(|&e| e <= rank) as u32 };
            WalkTarget { rank, group, k: k as u32 }
        }));
        self.targets.sort_unstable_by_key(|t| t.rank);
        let targets = &self.targets;
        self.walk_cost.resize(p.len(), 0);
        let cost = &mut self.walk_cost;
        let world = crate::parallel::world();
        let bounds = crate::parallel::shares_by_cost(
            targets.len(),
            world.size(),
            |j| cost[active[targets[j].k as usize]] as f64,
            |j| targets[j].group != targets[j - 1].group,
        );
        let (mine, mut inter) = (bounds[world.rank()]..bounds[world.rank() + 1], 0);
        let mut from = mine.start;
        while from < mine.end {
            let to = batch_end(targets, from, mine.end);
            self.slots.clear();
            self.slots.reserve_exact(WALK_BATCH.max(to - from));
            self.slots.extend(targets[from..to].iter().map(|t| {
                let i = active[t.k as usize];
                let a_old = if relative { self.old_acc[i] } else { 0.0 };
                let (k, rank, group) = (t.k as usize, t.rank, t.group);
                Slot { k, rank, group, target_eps: p.softening[i], x: p.pos[i], a_old, ..Slot::default() }
            }));
            self.slots.par_chunk_by_mut(|a, b| a.group == b.group).for_each(|g| group_forces(tree, g, &prm));
            for s in &self.slots {
                acc[s.k] = [prm.g * s.a[0], prm.g * s.a[1], prm.g * s.a[2]];
                pot[s.k] = prm.g * s.f;
                cost[active[s.k]] = s.n.min(u32::MAX as u64) as u32;
                inter += s.n;
            }
            from = to;
        }
        if world.size() > 1 {
            inter = trade_results(targets, &bounds, active, acc, pot, cost);
        }
        inter
    }
}

/// The end of the batch of walk groups that starts at target `from` (at most `end`): whole
/// groups up to [`WALK_BATCH`] targets, at least one group.
fn batch_end(targets: &[WalkTarget], from: usize, end: usize) -> usize {
    let mut to = (from + WALK_BATCH).min(end);
    if to < end {
        let g = targets[to].group;
        // back to the start of the group cut at `to`, unless that group began the batch
        let start = from + targets[from..to].partition_point(|t| t.group != g);
        to = if start > from { start } else { to + targets[to..end].partition_point(|t| t.group == g) };
    }
    to
}

/// Every rank's share of the walk's results (`acc`, `pot`, interactions in `cost`) on every
/// rank, in the targets' tree order; returns the interactions of all targets.
fn trade_results(
    targets: &[WalkTarget],
    bounds: &[usize],
    active: &[usize],
    acc: &mut [[f64; 3]],
    pot: &mut [f64],
    cost: &mut [u32],
) -> u64 {
    use crate::parallel::Pack;
    let mut res: Vec<([f64; 3], f64, u64)> =
        targets.iter().map(|t| (acc[t.k as usize], pot[t.k as usize], cost[active[t.k as usize]] as u64)).collect();
    crate::parallel::exchange(
        &mut res,
        bounds,
        |(a, f, n), w| {
            a.pack(w);
            f.pack(w);
            n.pack(w);
        },
        |r, w| *r = (<[f64; 3]>::unpack(w), f64::unpack(w), u64::unpack(w)),
    );
    let mut inter = 0;
    for (t, &(a, f, n)) in targets.iter().zip(&res) {
        (acc[t.k as usize], pot[t.k as usize], cost[active[t.k as usize]]) = (a, f, n as u32);
        inter += n;
    }
    inter
}

impl GravitySolver for TreeGravity {
    fn name(&self) -> String {
        format!(
            "tree ({}, {:?} softening, leaf size {})",
            super::opening_name(self.params.opening, self.params.err_tol_force_acc, self.params.theta),
            self.params.kernel,
            self.params.leaf_size
        )
        .replace("Plummer", "plummer")
        .replace("Spline", "spline")
    }

    fn compute(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) {
        assert_eq!(acc.len(), active.len(), "acc must have one entry per active particle");
        assert_eq!(pot.len(), active.len(), "pot must have one entry per active particle");
        let n = p.len();
        let due = self.evals_since_build as f64 >= self.params.rebuild_fraction * n as f64;
        if due || self.built_ids != p.id {
            // the old tree is dropped first, so that two trees never coexist
            self.tree = Octree::default();
            self.set_tree(Octree::build(p, self.params.leaf_size));
            self.built_ids.clone_from(&p.id);
            self.evals_since_build = 0;
        } else {
            self.tree.refresh(p);
        }
        self.evals_since_build += active.len();
        let prm = self.params;
        let relative = prm.opening == Opening::Relative;
        if relative {
            self.align_old(p);
        }
        self.interactions = self.walk_targets(p, active, acc, pot);
        if relative {
            for (k, &i) in active.iter().enumerate() {
                self.old_acc[i] = (acc[k][0] * acc[k][0] + acc[k][1] * acc[k][1] + acc[k][2] * acc[k][2]).sqrt();
            }
        }
        if self.evals_since_build as f64 >= self.params.rebuild_fraction * n as f64 {
            // The next call rebuilds the tree anyway (e.g. after every step at which all particles
            // were active, where snapshots are written), so it is given back now rather than held
            // through the outputs: ~170 B per particle, the largest array between steps.
            self.set_tree(Octree::default());
            self.built_ids = Vec::new();
        }
    }

    fn interactions(&self) -> u64 {
        self.interactions
    }

    fn save_state(&self) -> crate::io::checkpoint::Record<'_> {
        self.export_state()
    }

    fn restore_state(&mut self, state: &crate::io::checkpoint::Record, p: &Particles) -> Result<(), String> {
        self.import_state(state, p)
    }
}

#[cfg(test)]
mod tests {
    use super::super::{compute_all, DirectSum};
    use super::*;
    use crate::gravity::samples::{plummer_sphere, uniform_sphere};
    use crate::particles::Kind;

    fn rel_errors(a: &[[f64; 3]], b: &[[f64; 3]]) -> Vec<f64> {
        let mut e: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(x, y)| {
                let d = ((x[0] - y[0]).powi(2) + (x[1] - y[1]).powi(2) + (x[2] - y[2]).powi(2)).sqrt();
                d / (y[0] * y[0] + y[1] * y[1] + y[2] * y[2]).sqrt()
            })
            .collect();
        e.sort_by(f64::total_cmp);
        e
    }

    fn geometric(theta: f64) -> TreeParams {
        TreeParams { opening: Opening::Geometric, theta, ..TreeParams::new(1.0) }
    }

    #[test]
    fn fully_opened_tree_equals_direct_sum() {
        // θ → 0 (1e-6): every node is opened and every leaf summed exactly.
        let p = plummer_sphere(2000, 1.0, 0.01, 3);
        let (ad, pd) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let (at, pt) = compute_all(&mut TreeGravity::new(geometric(1e-6)), &p);
        let e = rel_errors(&at, &ad);
        assert!(e[e.len() - 1] < 1e-12, "max rel error {}", e[e.len() - 1]);
        for (x, y) in pt.iter().zip(&pd) {
            assert!((x - y).abs() < 1e-12 * y.abs());
        }
    }

    #[test]
    fn refreshed_tree_follows_scrambled_particles() {
        // Build on one Plummer sphere, move every particle to another sphere's positions (all
        // leave their cubes) and only refresh: node radii and sizes must follow the particles,
        // so a geometric walk stays accurate (a refresh that kept the cubes' sizes gives a
        // maximum error of 0.39 here).
        let mut p = plummer_sphere(3000, 1.0, 0.01, 5);
        let moved = plummer_sphere(3000, 1.0, 0.01, 6);
        let all: Vec<usize> = (0..p.len()).collect();
        let prm = TreeParams { rebuild_fraction: 10.0, ..geometric(0.5) };
        let mut solver = TreeGravity::new(prm);
        let (mut acc, mut pot) = (vec![[0.0; 3]; p.len()], vec![0.0; p.len()]);
        solver.compute(&p, &all, &mut acc, &mut pot);
        p.pos.clone_from(&moved.pos);
        solver.compute(&p, &all, &mut acc, &mut pot); // refresh, not rebuild
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let e = rel_errors(&acc, &ad);
        assert!(e[e.len() - 1] < 3e-3, "max {}", e[e.len() - 1]);
    }

    #[test]
    fn refreshed_tree_after_a_drift_is_as_accurate_as_a_fresh_one() {
        // Relative criterion, particles drifted by ~0.3 of the mean spacing between builds.
        let mut p = plummer_sphere(3000, 1.0, 0.01, 5);
        let all: Vec<usize> = (0..p.len()).collect();
        let mut solver = TreeGravity::new(TreeParams { rebuild_fraction: 10.0, ..TreeParams::new(1.0) });
        let (mut acc, mut pot) = (vec![[0.0; 3]; p.len()], vec![0.0; p.len()]);
        solver.compute(&p, &all, &mut acc, &mut pot);
        for (i, x) in p.pos.iter_mut().enumerate() {
            let r = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
            let s = 0.3 * r * (3000f64).powf(-1.0 / 3.0); // ~0.3 of the local spacing
            for c in 0..3 {
                x[c] += s * ((i * 7 + c * 13) % 11) as f64 / 11.0 * if (i + c) % 2 == 0 { 1.0 } else { -1.0 };
            }
        }
        solver.compute(&p, &all, &mut acc, &mut pot); // refresh, |a_old| from the build
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let e = rel_errors(&acc, &ad);
        let (af, _) = compute_all(&mut TreeGravity::new(TreeParams::new(1.0)), &p);
        let f = rel_errors(&af, &ad);
        let q = |v: &[f64], x: f64| v[(x * (v.len() - 1) as f64) as usize];
        assert!(q(&e, 0.5) < 1e-3 && q(&e, 0.99) < 1e-2, "median {}, 99th {}", q(&e, 0.5), q(&e, 0.99));
        assert!(q(&e, 0.99) < 1.5 * q(&f, 0.99), "refreshed 99th {} vs fresh {}", q(&e, 0.99), q(&f, 0.99));
    }

    #[test]
    fn grouped_walks_meet_the_error_targets_for_every_group_size() {
        // One list per group must be conservative for every member: errors against direct
        // summation stay at the per-particle walk's level (group size 1) for both criteria, for
        // all particles active and for a dense active subset (the innermost 5%).
        let p = plummer_sphere(6000, 1.0, 0.005, 21);
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let r2 = |i: usize| p.pos[i].iter().map(|c| c * c).sum::<f64>();
        let mut inner: Vec<usize> = (0..p.len()).collect();
        inner.sort_by(|&a, &b| r2(a).total_cmp(&r2(b)));
        inner.truncate(300);
        let q = |v: &[f64], x: f64| v[(x * (v.len() - 1) as f64) as usize];
        for opening in [Opening::Relative, Opening::Geometric] {
            // (median, p99) of all particles and of the inner subset, per-particle walks.
            let mut single = [(0.0, 0.0); 2];
            for group_size in [1, 8, 32, 128] {
                let mut t = TreeGravity::new(TreeParams { opening, group_size, ..TreeParams::new(1.0) });
                compute_all(&mut t, &p);
                let (at, _) = compute_all(&mut t, &p);
                let (mut a, mut f) = (vec![[0.0; 3]; inner.len()], vec![0.0; inner.len()]);
                t.compute(&p, &inner, &mut a, &mut f);
                let want: Vec<[f64; 3]> = inner.iter().map(|&i| ad[i]).collect();
                for (set, e) in [rel_errors(&at, &ad), rel_errors(&a, &want)].iter().enumerate() {
                    let (med, p99) = (q(e, 0.5), q(e, 0.99));
                    let what =
                        format!("{opening:?}, group size {group_size}, set {set}: median {med:.2e}, p99 {p99:.2e}");
                    println!("{what}");
                    // Absolute targets (the inner particles' small |a| makes their relative
                    // errors larger: only the tail is bounded there).
                    assert!(p99 < 1e-2 && (set == 1 || med < 1e-3), "{what}");
                    if group_size == 1 {
                        single[set] = (med, p99);
                    }
                    assert!(med <= 1.05 * single[set].0 && p99 <= 1.05 * single[set].1, "{what}: vs {:?}", single[set]);
                }
            }
        }
    }

    #[test]
    fn imported_state_walks_the_groups_of_its_structure() {
        // The walk groups are derived from the tree structure, not saved: an imported solver
        // must form the same groups (an empty group table would put every active particle in
        // one group and give other bits) and continue bit for bit with the refreshed tree.
        let mut p = plummer_sphere(2000, 1.0, 0.01, 8);
        let few: Vec<usize> = (0..p.len()).step_by(7).collect();
        let prm = TreeParams { rebuild_fraction: 10.0, ..TreeParams::new(1.0) };
        let mut a = TreeGravity::new(prm);
        compute_all(&mut a, &p);
        let mut b = TreeGravity::new(prm);
        b.import_state(&a.export_state(), &p).unwrap();
        assert!(a.group_ends.len() > 1 && b.group_ends == a.group_ends);
        for x in p.pos.iter_mut() {
            x[0] += 1e-3 * x[1];
        }
        let run = |t: &mut TreeGravity| {
            let (mut acc, mut pot) = (vec![[0.0; 3]; few.len()], vec![0.0; few.len()]);
            t.compute(&p, &few, &mut acc, &mut pot);
            (acc, pot)
        };
        let want = run(&mut a);
        assert!(run(&mut b) == want, "restored solver, same bits");
    }

    #[test]
    fn root_moments_are_exact() {
        let p = uniform_sphere(500, 2.0, 3.0, 0.0, Kind::DarkMatter, 1);
        let t = Octree::build(&p, 4);
        let (m, com, iq) = t.root_moments().unwrap();
        let mt: f64 = p.mass.iter().sum();
        let mut c = [0.0; 3];
        for i in 0..p.len() {
            for k in 0..3 {
                c[k] += p.mass[i] * p.pos[i][k] / mt;
            }
        }
        let mut q = [0.0; 6];
        for i in 0..p.len() {
            let s = [p.pos[i][0] - c[0], p.pos[i][1] - c[1], p.pos[i][2] - c[2]];
            add_outer(&mut q, p.mass[i], &s);
        }
        assert!((m - mt).abs() < 1e-12);
        for k in 0..3 {
            assert!((com[k] - c[k]).abs() < 1e-12);
        }
        for k in 0..6 {
            assert!((iq[k] - q[k]).abs() < 1e-10 * q[0], "component {k}");
        }
    }

    #[test]
    fn particle_order_is_morton() {
        let p = uniform_sphere(4000, 1.0, 1.0, 0.0, Kind::DarkMatter, 5);
        let t = Octree::build(&p, 8);
        // Independent Morton key of the top two levels relative to the root cube: per level the
        // bits (z, y, x) with x least significant, coarser levels more significant.
        let r = &t.nodes[0];
        let morton = |x: &[f64; 3]| -> u64 {
            let q: Vec<u64> =
                (0..3).map(|c| (((x[c] - (r.center[c] - r.half)) / (2.0 * r.half) * 4.0) as u64).min(3)).collect();
            let digit = |level: u64| ((q[0] >> level) & 1) | ((q[1] >> level) & 1) << 1 | ((q[2] >> level) & 1) << 2;
            digit(1) << 3 | digit(0)
        };
        let keys: Vec<u64> = t.order().iter().map(|&i| morton(&p.pos[i as usize])).collect();
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "tree order is not Z-order");
        assert!(keys[0] < keys[keys.len() - 1]);
    }

    #[test]
    fn coincident_particles_without_softening_do_not_hang() {
        // 200 particles on one point with ε = 0, plus a uniform background.
        let mut p = uniform_sphere(300, 1.0, 1.0, 0.0, Kind::DarkMatter, 2);
        for k in 0..200 {
            p.push(Kind::DarkMatter, 1000 + k, 0.01, [0.25, 0.25, 0.25], [0.0; 3]);
        }
        let prm = TreeParams::new(1.0);
        let (at, pt) = compute_all(&mut TreeGravity::new(prm), &p);
        // the solver gives its tree back after a call for all particles: the same build, looked at
        let t = Octree::build(&p, prm.leaf_size);
        assert!(t.depth() <= MAX_DEPTH);
        assert!(t.max_leaf_count() >= 200, "the coincident group ends in one leaf");
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        assert!(at.iter().chain(&ad).all(|a| a.iter().all(|c| c.is_finite())) && pt.iter().all(|f| f.is_finite()));
        let e = rel_errors(&at, &ad);
        assert!(e[e.len() / 2] < 1e-3, "median {}", e[e.len() / 2]);
        // All coincident particles get the same force: the pull of the background only.
        assert_eq!(at[300], at[499]);
    }

    #[test]
    fn all_particles_coincident_is_one_leaf() {
        let mut p = Particles::new(3);
        for k in 0..50 {
            p.push(Kind::DarkMatter, k, 1.0, [1.0, 2.0, 3.0], [0.0; 3]);
        }
        let (a, f) = compute_all(&mut TreeGravity::new(TreeParams::new(1.0)), &p);
        assert!(a.iter().all(|a| *a == [0.0; 3]) && f.iter().all(|f| *f == 0.0));
        p.softening.iter_mut().for_each(|e| *e = 0.5);
        let (_, f) = compute_all(&mut TreeGravity::new(TreeParams::new(1.0)), &p);
        assert!((f[0] + 49.0 / 0.5).abs() < 1e-12, "Φ = −49 m/ε, got {}", f[0]);
    }

    #[test]
    fn far_outliers_give_a_deep_but_bounded_tree() {
        let mut p = plummer_sphere(1000, 1.0, 0.01, 4);
        p.push(Kind::DarkMatter, 5000, 0.001, [1e12, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::DarkMatter, 5001, 0.001, [-3e15, 2e15, 1e14], [0.0; 3]);
        p.softening.iter_mut().for_each(|e| *e = 0.01);
        let prm = TreeParams::new(1.0);
        let (at, _) = compute_all(&mut TreeGravity::new(prm), &p);
        let t = Octree::build(&p, prm.leaf_size);
        assert!(t.depth() > 40 && t.depth() <= MAX_DEPTH, "depth {}", t.depth());
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let e = rel_errors(&at, &ad);
        assert!(
            e[e.len() * 99 / 100] < 0.01 && e[e.len() / 2] < 1e-3,
            "p99 {} median {}",
            e[e.len() * 99 / 100],
            e[e.len() / 2]
        );
    }

    #[test]
    fn bit_identical_for_one_and_two_threads() {
        let p = plummer_sphere(3000, 1.0, 0.02, 9);
        let run = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let mut t = TreeGravity::new(TreeParams::new(1.0));
                compute_all(&mut t, &p);
                let tree = compute_all(&mut t, &p);
                (tree, compute_all(&mut DirectSum::new(1.0, SofteningKernel::Spline), &p))
            })
        };
        assert!(run(1) == run(2));
    }

    #[test]
    fn mixed_softening_and_spline_kernel_match_direct() {
        // Two species, ε differing by 10×, in one sphere; both kernels.
        let mut p = uniform_sphere(3000, 1.0, 1.0, 0.0, Kind::DarkMatter, 11);
        for i in 0..p.len() {
            p.softening[i] = if i % 2 == 0 { 0.005 } else { 0.05 };
        }
        for kernel in [SofteningKernel::Plummer, SofteningKernel::Spline] {
            let (ad, _) = compute_all(&mut DirectSum::new(1.0, kernel), &p);
            let (at, _) = compute_all(&mut TreeGravity::new(TreeParams { kernel, ..TreeParams::new(1.0) }), &p);
            let e = rel_errors(&at, &ad);
            let (med, p99) = (e[e.len() / 2], e[e.len() * 99 / 100]);
            assert!(med < 1e-3 && p99 < 1e-2, "{kernel:?}: median {med}, p99 {p99}");
        }
    }

    #[test]
    fn only_active_particles_are_computed_and_old_accelerations_follow_ids() {
        let mut p = plummer_sphere(1500, 1.0, 0.02, 12);
        let (ad, _) = compute_all(&mut DirectSum::new(1.0, SofteningKernel::Plummer), &p);
        let mut t = TreeGravity::new(TreeParams::new(1.0));
        compute_all(&mut t, &p);
        // Reverse the storage order: stored |a_old| must be found by id.
        p.pos.reverse();
        p.id.reverse();
        let active = [0usize, 7, 1499];
        let mut a = [[0.0; 3]; 3];
        let mut f = [0.0; 3];
        t.compute(&p, &active, &mut a, &mut f);
        for (k, &i) in active.iter().enumerate() {
            let want = ad[1499 - i];
            let err = ((a[k][0] - want[0]).powi(2) + (a[k][1] - want[1]).powi(2) + (a[k][2] - want[2]).powi(2)).sqrt();
            assert!(err < 0.01 * (want[0] * want[0] + want[1] * want[1] + want[2] * want[2]).sqrt());
        }
        assert!(t.interactions() < 3 * 1500, "walks only for 3 active particles");
    }
}
