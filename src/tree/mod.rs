//! Neighbour search: a binary tree over particle positions sorted along the Morton (Z-order)
//! curve, each node a halving of an octree cell with its points' tight bounding box, with open
//! or periodic boundaries in any subset of the axes, in 1, 2 or 3 dimensions (unused axes simply
//! have zero extent).
//!
//! Each node also stores the largest search radius (kernel support 2h) of its particles, so the
//! symmetric force loop can ask for every b with |r_ab| < max(2h_a, 2h_b) in one walk
//! ([`Tree::for_each_symmetric`]).
//!
//! **Visiting order.** A walk visits its hits in the points' Morton order (ties by index, or by
//! an ID given with [`Ordering`]), whatever the tree's shape: the nodes are contiguous ranges of
//! the sorted points, visited left first. So sums over neighbours are deterministic whatever the
//! number of threads, and a tree over a *subset* that holds all of a particle's neighbours (a
//! rank's own gas and its ghosts) gives that particle the very sums it has on one rank.
//!
//! Why our own tree rather than `kiddo`: we need the per-node maximum support for the
//! max(2h_a, 2h_b) query, partial periodicity (a shock tube periodic in y, z only), and exact
//! control over the visiting order for bit-identical sums; all three are a few lines here.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

pub use crate::parallel::domain::Cube;
use rayon::prelude::*;

/// Boundary conditions of the domain: each axis is open (`None`) or periodic with the given
/// period; periodic boxes span `[0, L)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Boundary {
    /// Period per axis, `None` = open.
    pub period: [Option<f64>; 3],
}

impl Boundary {
    /// Open in every direction.
    pub fn open() -> Self {
        Self { period: [None; 3] }
    }

    /// Periodic in every direction with box lengths `l`.
    pub fn periodic(l: [f64; 3]) -> Self {
        Self { period: [Some(l[0]), Some(l[1]), Some(l[2])] }
    }

    /// True when no axis is periodic.
    pub fn is_open(&self) -> bool {
        self.period.iter().all(|p| p.is_none())
    }

    /// Minimum-image separation vector.
    #[inline]
    pub fn min_image(&self, mut dx: [f64; 3]) -> [f64; 3] {
        for (c, d) in dx.iter_mut().enumerate() {
            if let Some(l) = self.period[c] {
                if *d > 0.5 * l {
                    *d -= l;
                } else if *d < -0.5 * l {
                    *d += l;
                }
            }
        }
        dx
    }

    /// Map a position back into the periodic box `[0, L)` on periodic axes.
    #[inline]
    pub fn wrap(&self, mut x: [f64; 3]) -> [f64; 3] {
        for (c, v) in x.iter_mut().enumerate() {
            if let Some(l) = self.period[c] {
                if *v < 0.0 || *v >= l {
                    *v = v.rem_euclid(l);
                    if *v >= l {
                        *v = 0.0;
                    }
                }
            }
        }
        x
    }

    /// Separation `a − b` (minimum image) and its length.
    #[inline]
    pub fn separation(&self, a: [f64; 3], b: [f64; 3]) -> ([f64; 3], f64) {
        let dx = self.min_image([a[0] - b[0], a[1] - b[1], a[2] - b[2]]);
        (dx, (dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]).sqrt())
    }

    /// Lower bound of the distance between the boxes `[lo, hi]` and `[lo2, hi2]` (minimum image
    /// on periodic axes), squared.
    #[inline]
    pub fn box_gap2(&self, lo: &[f64; 3], hi: &[f64; 3], lo2: &[f64; 3], hi2: &[f64; 3]) -> f64 {
        let mut d2 = 0.0;
        for c in 0..3 {
            let d = match self.period[c] {
                Some(l) => {
                    let mut dx = (0.5 * (lo[c] + hi[c]) - 0.5 * (lo2[c] + hi2[c])).abs();
                    if dx > 0.5 * l {
                        dx = (l - dx).abs();
                    }
                    (dx - 0.5 * (hi[c] - lo[c]) - 0.5 * (hi2[c] - lo2[c])).max(0.0)
                }
                None => (lo[c] - hi2[c]).max(lo2[c] - hi[c]).max(0.0),
            };
            d2 += d * d;
        }
        d2
    }
}

const LEAF: usize = 8;

#[derive(Debug, Clone, Default, PartialEq)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    start: usize,
    end: usize,
    /// Children (0 for a leaf; the root is never a child).
    left: usize,
    right: usize,
    /// Largest search radius of the particles in the node.
    rmax: f64,
}

/// A neighbour hit: particle index, separation `x − x_b` (minimum image) and distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hit {
    /// Index of the neighbour in the arrays the tree was built from.
    pub j: usize,
    /// Separation vector x − x_j.
    pub dx: [f64; 3],
    /// |dx|.
    pub r: f64,
}

/// The order a tree puts its points in, fixed from outside so that trees over different sets
/// agree (see the module's "Visiting order").
#[derive(Debug, Clone, Copy)]
pub struct Ordering<'a> {
    /// The cube the Morton keys are taken in.
    pub cube: Cube,
    /// Tie-break between equal keys, indexed like the positions (global IDs); None = index.
    pub id: Option<&'a [u64]>,
}

/// A neighbour-search tree over a set of points.
#[derive(Debug, Clone)]
pub struct Tree {
    nodes: Vec<Node>,
    /// Point indices in tree order.
    order: Vec<usize>,
    /// Points in tree order.
    pts: Vec<[f64; 3]>,
    /// Search radius per point in tree order.
    radius: Vec<f64>,
    boundary: Boundary,
    /// Points of the whole set this tree holds part of ([`Tree::with_total`]).
    total: usize,
}

impl Tree {
    /// Build over `pos` (a subset `indices` of it, or all points when `indices` is `None`) with a
    /// search radius per point (`radius[i]`, indexed like `pos`; pass zeros if unused). The
    /// points are ordered along the Morton curve of their own bounding cube, ties by index.
    pub fn build(pos: &[[f64; 3]], radius: &[f64], indices: Option<&[usize]>, boundary: Boundary) -> Self {
        Self::build_ordered(pos, radius, indices, boundary, None)
    }

    /// [`Tree::build`] with the order fixed from outside: Morton keys in `order.cube`, ties
    /// broken by `order.id` (indexed like `pos`). Two trees built with the same `order` over
    /// different sets visit their common points in the same order, so a rank that holds a
    /// particle's neighbours (its own and ghosts) sums over them in the one-rank order.
    pub fn build_ordered(
        pos: &[[f64; 3]],
        radius: &[f64],
        indices: Option<&[usize]>,
        boundary: Boundary,
        order: Option<Ordering<'_>>,
    ) -> Self {
        let idx: Vec<usize> = match indices {
            Some(ix) => ix.to_vec(),
            None => (0..pos.len()).collect(),
        };
        let cube = order.map(|o| o.cube).unwrap_or_else(|| {
            let (lo, hi) = idx.iter().fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(mut lo, mut hi), &i| {
                for c in 0..3 {
                    lo[c] = lo[c].min(pos[i][c]);
                    hi[c] = hi[c].max(pos[i][c]);
                }
                (lo, hi)
            });
            Cube::of_bounds(&lo, &hi)
        });
        let id = |i: usize| order.and_then(|o| o.id).map_or(i as u64, |d| d[i]);
        let mut keyed: Vec<(u64, u64, usize)> = idx.par_iter().map(|&i| (cube.key(&pos[i]), id(i), i)).collect();
        drop(idx);
        keyed.par_sort_unstable();
        let keys: Vec<u64> = keyed.iter().map(|k| k.0).collect();
        let order: Vec<usize> = keyed.iter().map(|k| k.2).collect();
        drop(keyed);
        let pts: Vec<[f64; 3]> = order.iter().map(|&i| pos[i]).collect();
        let radius: Vec<f64> = order.iter().map(|&i| radius[i]).collect();
        let nodes = if order.is_empty() {
            Vec::new()
        } else {
            build_range(&Sorted { keys: &keys, pts: &pts, radius: &radius }, 0, order.len())
        };
        let total = order.len();
        Self { nodes, order, pts, radius, boundary, total }
    }

    /// Declare that this tree holds part of a set of `total` points (a rank's gas and its
    /// ghosts, out of all gas): the density loop's test "the kernel covers every particle"
    /// compares with it.
    pub fn with_total(mut self, total: usize) -> Self {
        self.total = total;
        self
    }

    /// Points of the whole set (the tree's own count unless [`Tree::with_total`] said more).
    pub fn total(&self) -> usize {
        self.total
    }

    /// The point ranges (in tree order, see [`Tree::order`]) of the largest nodes holding at
    /// most `max` points (or leaves): compact cells that together hold every point once.
    pub fn cells(&self, max: usize) -> Vec<std::ops::Range<usize>> {
        let mut out = Vec::new();
        let mut stack = if self.nodes.is_empty() { vec![] } else { vec![0] };
        while let Some(id) = stack.pop() {
            let n = &self.nodes[id];
            if n.left == 0 || n.end - n.start <= max {
                out.push(n.start..n.end);
            } else {
                stack.extend([n.right, n.left]);
            }
        }
        out
    }

    /// Indices of the points in the tree's (Morton) order.
    pub fn order(&self) -> &[usize] {
        &self.order
    }

    /// Replace the search radii (indexed like the positions the tree was built from) without
    /// rebuilding: node maxima are recomputed bottom-up.
    pub fn set_radius(&mut self, radius: &[f64]) {
        for (k, &i) in self.order.iter().enumerate() {
            self.radius[k] = radius[i];
        }
        // nodes are stored in pre-order: children after their parent
        for id in (0..self.nodes.len()).rev() {
            let n = &self.nodes[id];
            let r = if n.left == 0 {
                self.radius[n.start..n.end].iter().fold(0.0f64, |m, &v| m.max(v))
            } else {
                self.nodes[n.left].rmax.max(self.nodes[n.right].rmax)
            };
            self.nodes[id].rmax = r;
        }
    }

    /// Number of points in the tree.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    /// True when the tree holds no points.
    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }

    /// Boundary conditions the tree was built with.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Lower bound of the distance from x to a node's box.
    #[inline(always)]
    fn box_dist2(&self, n: &Node, x: &[f64; 3]) -> f64 {
        let mut d2 = 0.0;
        for c in 0..3 {
            let d = match self.boundary.period[c] {
                Some(l) => {
                    let mid = 0.5 * (n.lo[c] + n.hi[c]);
                    let half = 0.5 * (n.hi[c] - n.lo[c]);
                    let mut dx = (x[c] - mid).abs();
                    if dx > 0.5 * l {
                        dx = (l - dx).abs();
                    }
                    (dx - half).max(0.0)
                }
                None => (n.lo[c] - x[c]).max(x[c] - n.hi[c]).max(0.0),
            };
            d2 += d * d;
        }
        d2
    }

    /// Depth-first over the nodes that `enter` accepts, left child first (the fixed order),
    /// calling `point(k)` for every point k (tree order) of the accepted leaves.
    #[inline(always)]
    fn traverse(&self, enter: impl Fn(&Node) -> bool, mut point: impl FnMut(usize)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0usize; 128];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp]];
            if !enter(n) {
                continue;
            }
            if n.left == 0 {
                for k in n.start..n.end {
                    point(k);
                }
            } else {
                // push right first so the left child is visited first
                stack[sp] = n.right;
                stack[sp + 1] = n.left;
                sp += 2;
            }
        }
    }

    /// The neighbour walk. It keeps its own copy of [`Tree::traverse`]'s loop: written through
    /// it, gassphere's symmetric searches took 7% more instructions (callgrind).
    fn walk(&self, x: [f64; 3], r_own: f64, symmetric: bool, f: &mut impl FnMut(Hit)) {
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = [0usize; 128];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let n = &self.nodes[stack[sp]];
            let reach = if symmetric { r_own.max(n.rmax) } else { r_own };
            if self.box_dist2(n, &x) >= reach * reach {
                continue;
            }
            if n.left == 0 {
                for k in n.start..n.end {
                    let p = self.pts[k];
                    let (dx, r) = self.boundary.separation(x, p);
                    let lim = if symmetric { r_own.max(self.radius[k]) } else { r_own };
                    if r < lim {
                        f(Hit { j: self.order[k], dx, r });
                    }
                }
            } else {
                // push right first so the left child is visited first (fixed order)
                stack[sp] = n.right;
                stack[sp + 1] = n.left;
                sp += 2;
            }
        }
    }

    /// Every point b whose distance from the box `[lo, hi]` is below `r` — or, when
    /// `symmetric`, below max(r, radius_b) — in tree order (the points another rank's targets
    /// in that box may need as neighbours). The distances are lower bounds, so a point at
    /// exactly the limit may be included: callers must tolerate extra points.
    pub fn for_each_near_box(&self, lo: [f64; 3], hi: [f64; 3], r: f64, symmetric: bool, mut f: impl FnMut(usize)) {
        let enter = |n: &Node| {
            let reach = if symmetric { r.max(n.rmax) } else { r };
            self.boundary.box_gap2(&n.lo, &n.hi, &lo, &hi) < reach * reach
        };
        self.traverse(enter, |k| {
            let lim = if symmetric { r.max(self.radius[k]) } else { r };
            if self.boundary.box_gap2(&self.pts[k], &self.pts[k], &lo, &hi) < lim * lim {
                f(self.order[k]);
            }
        });
    }

    /// Every point within distance `< r` of `x` (gather), in tree order.
    pub fn for_each_within(&self, x: [f64; 3], r: f64, mut f: impl FnMut(Hit)) {
        self.walk(x, r, false, &mut f)
    }

    /// Every point b with |x − x_b| < max(r, radius_b) (gather–scatter), in tree order.
    pub fn for_each_symmetric(&self, x: [f64; 3], r: f64, mut f: impl FnMut(Hit)) {
        self.walk(x, r, true, &mut f)
    }

    /// Collect [`Tree::for_each_within`] into `out` (cleared first).
    pub fn within(&self, x: [f64; 3], r: f64, out: &mut Vec<Hit>) {
        out.clear();
        self.for_each_within(x, r, |h| out.push(h));
    }

    /// Collect [`Tree::for_each_symmetric`] into `out` (cleared first).
    pub fn symmetric(&self, x: [f64; 3], r: f64, out: &mut Vec<Hit>) {
        out.clear();
        self.for_each_symmetric(x, r, |h| out.push(h));
    }
}

/// Subtrees at least this large are built in parallel (rayon), below it serially.
const PAR_BUILD: usize = 1 << 14;

/// The points of a tree in its order, with their Morton keys (sorted).
struct Sorted<'a> {
    keys: &'a [u64],
    pts: &'a [[f64; 3]],
    radius: &'a [f64],
}

/// Where the node over `start..end` splits: at the highest key bit in which its first and last
/// points differ (a halving of an octree cell along one axis), so every node is a cell of the
/// Morton curve with a compact box; points that share a key are halved by count. Any split
/// keeps the points' order, which is what the visiting order depends on.
fn split_point(s: &Sorted, start: usize, end: usize) -> usize {
    let (k0, k1) = (s.keys[start], s.keys[end - 1]);
    if k0 == k1 {
        return start + (end - start) / 2;
    }
    let bit = 63 - (k0 ^ k1).leading_zeros();
    start + s.keys[start..end].partition_point(|&k| k >> bit & 1 == 0)
}

/// A leaf over `start..end`: the points' tight box and largest radius.
fn leaf(s: &Sorted, start: usize, end: usize) -> Node {
    let mut n = Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], start, end, ..Node::default() };
    for k in start..end {
        for c in 0..3 {
            n.lo[c] = n.lo[c].min(s.pts[k][c]);
            n.hi[c] = n.hi[c].max(s.pts[k][c]);
        }
        n.rmax = n.rmax.max(s.radius[k]);
    }
    n
}

/// The parent of children `l` and `r` (stored at `left`, `right`).
fn parent(l: &Node, r: &Node, left: usize, right: usize) -> Node {
    Node {
        lo: std::array::from_fn(|c| l.lo[c].min(r.lo[c])),
        hi: std::array::from_fn(|c| l.hi[c].max(r.hi[c])),
        start: l.start,
        end: r.end,
        left,
        right,
        rmax: l.rmax.max(r.rmax),
    }
}

/// The subtree over `start..end` pushed onto `nodes` in pre-order; returns its root's index.
fn build_serial(s: &Sorted, start: usize, end: usize, nodes: &mut Vec<Node>) -> usize {
    let id = nodes.len();
    if end - start <= LEAF {
        nodes.push(leaf(s, start, end));
        return id;
    }
    nodes.push(Node::default());
    let mid = split_point(s, start, end);
    let left = build_serial(s, start, mid, nodes);
    let right = build_serial(s, mid, end, nodes);
    nodes[id] = parent(&nodes[left], &nodes[right], left, right);
    id
}

/// Nodes of the subtree over `start..end`: the splits of the build, without building.
fn count(s: &Sorted, start: usize, end: usize) -> usize {
    if end - start <= LEAF {
        return 1;
    }
    let mid = split_point(s, start, end);
    if end - start < PAR_BUILD {
        1 + count(s, start, mid) + count(s, mid, end)
    } else {
        let (l, r) = rayon::join(|| count(s, start, mid), || count(s, mid, end));
        1 + l + r
    }
}

/// The subtree over `start..end` written in pre-order into `out` (exactly its nodes, the first
/// at index `base` of the whole array). The halves of large nodes are filled in parallel into
/// their own parts of `out`, which gives the serial build's tree node for node with one node
/// array alive (joining the halves' own vectors held twice the array at the root).
fn fill(s: &Sorted, start: usize, end: usize, out: &mut [Node], base: usize) {
    if end - start < PAR_BUILD {
        let mut sub = Vec::with_capacity(out.len());
        build_serial(s, start, end, &mut sub);
        for (o, mut n) in out.iter_mut().zip(sub) {
            if n.left != 0 {
                n.left += base;
                n.right += base;
            }
            *o = n;
        }
        return;
    }
    let mid = split_point(s, start, end);
    let (head, rest) = out.split_at_mut(1);
    let (l, r) = rest.split_at_mut(count(s, start, mid));
    let (left, right) = (base + 1, base + 1 + l.len());
    rayon::join(|| fill(s, start, mid, l, left), || fill(s, mid, end, r, right));
    head[0] = parent(&l[0], &r[0], left, right);
}

/// The tree over `start..end` in pre-order, its root first: small trees serially, large ones
/// counted first and then filled in parallel.
fn build_range(s: &Sorted, start: usize, end: usize) -> Vec<Node> {
    let mut nodes = Vec::new();
    if end - start < PAR_BUILD {
        nodes.reserve(2 * (end - start) / LEAF + 1);
        build_serial(s, start, end, &mut nodes);
    } else {
        nodes.resize(count(s, start, end), Node::default());
        fill(s, start, end, &mut nodes, 0);
    }
    nodes
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Above [`PAR_BUILD`] points the halves are built in parallel: the tree must be the one a
    /// single thread builds, node for node.
    #[test]
    fn parallel_build_is_the_serial_tree() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let n = 3 * PAR_BUILD + 5;
        let mut pos: Vec<[f64; 3]> = (0..n).map(|_| [rng.random(), rng.random(), rng.random()]).collect();
        pos[7] = pos[3]; // a coincident pair
        let rad: Vec<f64> = (0..n).map(|_| 0.01 * rng.random::<f64>()).collect();
        let build = |threads| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| Tree::build(&pos, &rad, None, Boundary::open()))
        };
        let (one, two) = (build(1), build(2));
        assert!(one.nodes == two.nodes && one.order == two.order);
        let (lo, hi) = Cube::bounds(&pos);
        let cube = Cube::of_bounds(&lo, &hi);
        let keys: Vec<u64> = one.order.iter().map(|&i| cube.key(&pos[i])).collect();
        let mut serial = Vec::new();
        let sorted = Sorted { keys: &keys, pts: &one.pts, radius: &one.radius };
        build_serial(&sorted, 0, n, &mut serial);
        assert!(serial == one.nodes, "the parallel fill is the serial build");
        // every node is the range of its children, the leaves hold at most LEAF points
        for nd in &one.nodes {
            if nd.left == 0 {
                assert!(nd.end - nd.start <= LEAF && nd.end > nd.start);
            } else {
                let (l, r) = (&one.nodes[nd.left], &one.nodes[nd.right]);
                assert!(l.start == nd.start && l.end == r.start && r.end == nd.end);
            }
        }
        check(&pos, &rad, Boundary::open());
    }

    /// A tree over a subset holding all of a point's neighbours visits them in the order the
    /// tree over every point does, with the same separations (what a rank with ghosts needs).
    #[test]
    fn a_subset_tree_visits_common_points_in_the_full_trees_order() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let n = 20_000;
        let mut pos: Vec<[f64; 3]> =
            (0..n).map(|_| [rng.random(), rng.random::<f64>(), rng.random::<f64>().powi(3)]).collect();
        pos[11] = pos[12]; // coincident points: their order comes from the IDs
        let ids: Vec<u64> = (0..n as u64).map(|i| 1_000_003 * i % 7919 + 17 * i).collect();
        let rad: Vec<f64> = (0..n).map(|_| 0.02 + 0.06 * rng.random::<f64>()).collect();
        for b in [Boundary::open(), Boundary::periodic([1.0; 3])] {
            let (lo, hi) = Cube::bounds(&pos);
            let order = Ordering { cube: Cube::of_bounds(&lo, &hi), id: Some(&ids) };
            let full = Tree::build_ordered(&pos, &rad, None, b, Some(order));
            // the subset: everything within 0.25 of x = (0.3, 0.5, ·) on a periodic x–y slab
            let near = |p: &[f64; 3]| b.separation(*p, [0.3, 0.5, p[2]]).1 < 0.25;
            let sub: Vec<usize> = (0..n).filter(|&i| near(&pos[i])).collect();
            let part = Tree::build_ordered(&pos, &rad, Some(&sub), b, Some(order));
            let (mut x, mut y, mut total) = (Vec::new(), Vec::new(), 0);
            for &a in sub.iter().filter(|&&a| b.separation(pos[a], [0.3, 0.5, pos[a][2]]).1 < 0.1) {
                for sym in [false, true] {
                    let r = if sym { rad[a] } else { 0.06 };
                    let hits = |t: &Tree, out: &mut Vec<Hit>| {
                        if sym {
                            t.symmetric(pos[a], r, out)
                        } else {
                            t.within(pos[a], r, out)
                        }
                    };
                    hits(&full, &mut x);
                    hits(&part, &mut y);
                    assert!(x == y, "point {a} sym {sym}: {} vs {} hits", x.len(), y.len());
                    total += x.len();
                }
            }
            assert!(total > 5_000, "{total} hits compared");
        }
    }

    fn brute(pos: &[[f64; 3]], rad: &[f64], x: [f64; 3], r: f64, sym: bool, b: Boundary) -> Vec<usize> {
        let mut v: Vec<usize> = (0..pos.len())
            .filter(|&j| {
                let (_, d) = b.separation(x, pos[j]);
                d < if sym { r.max(rad[j]) } else { r }
            })
            .collect();
        v.sort();
        v
    }

    fn check(pos: &[[f64; 3]], rad: &[f64], b: Boundary) {
        let mut tree = Tree::build(pos, &vec![0.0; rad.len()], None, b);
        tree.set_radius(rad);
        let mut out = Vec::new();
        for i in (0..pos.len()).step_by(7) {
            for sym in [false, true] {
                if sym {
                    tree.symmetric(pos[i], rad[i], &mut out);
                } else {
                    tree.within(pos[i], rad[i], &mut out);
                }
                let mut got: Vec<usize> = out.iter().map(|h| h.j).collect();
                got.sort();
                assert_eq!(got, brute(pos, rad, pos[i], rad[i], sym, b), "point {i} sym {sym}");
                for h in &out {
                    let (dx, r) = b.separation(pos[i], pos[h.j]);
                    assert_eq!((dx, r), (h.dx, h.r));
                }
            }
        }
    }

    #[test]
    fn matches_brute_force_random_and_clustered_open_and_periodic() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for dim in 1..=3 {
            // uniform
            let n = 1500;
            let mut pos = vec![[0.0; 3]; n];
            for p in pos.iter_mut() {
                for c in 0..dim {
                    p[c] = rng.random::<f64>();
                }
            }
            let rad: Vec<f64> = (0..n).map(|_| 0.02 + 0.15 * rng.random::<f64>()).collect();
            check(&pos, &rad, Boundary::open());
            let mut l = [1.0; 3];
            for v in l.iter_mut().skip(dim) {
                *v = 10.0;
            }
            check(&pos, &rad, Boundary::periodic(l));
            // periodic only along x
            check(&pos, &rad, Boundary { period: [Some(1.0), None, None] });
            // clustered: a few tight Gaussian clumps
            let mut pos = vec![[0.0; 3]; n];
            for (k, p) in pos.iter_mut().enumerate() {
                let centre = (k % 3) as f64 * 0.3 + 0.2;
                for c in 0..dim {
                    let g: f64 = (0..6).map(|_| rng.random::<f64>() - 0.5).sum::<f64>();
                    p[c] = (centre + 0.02 * g).rem_euclid(1.0);
                }
            }
            let rad: Vec<f64> = (0..n).map(|_| 0.001 + 0.05 * rng.random::<f64>()).collect();
            check(&pos, &rad, Boundary::open());
            check(&pos, &rad, Boundary::periodic(l));
        }
    }

    #[test]
    fn boundary_wrap_and_min_image() {
        let b = Boundary::periodic([1.0, 2.0, 3.0]);
        assert_eq!(b.wrap([-0.25, 2.5, 3.0]), [0.75, 0.5, 0.0]);
        assert_eq!(b.min_image([0.9, -1.5, 0.1]), [0.9 - 1.0, 0.5, 0.1]);
        assert!(Boundary::open().is_open());
    }
}
