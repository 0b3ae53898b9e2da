//! Neighbour search: a kd-tree (binary space partition, median split along the longest side of
//! each node's tight bounding box) over particle positions, with open or periodic boundaries in
//! any subset of the axes, in 1, 2 or 3 dimensions (unused axes simply have zero extent).
//!
//! Each node also stores the largest search radius (kernel support 2h) of its particles, so the
//! symmetric force loop can ask for every b with |r_ab| < max(2h_a, 2h_b) in one walk
//! ([`Tree::for_each_symmetric`]). Results come in tree order, which depends only on the
//! positions, so sums over neighbours are deterministic whatever the number of threads.
//!
//! Why our own tree rather than `kiddo`: we need the per-node maximum support for the
//! max(2h_a, 2h_b) query, partial periodicity (a shock tube periodic in y, z only), and exact
//! control over the visiting order for bit-identical sums; all three are a few lines here.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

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

/// A kd-tree over a set of points.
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
}

impl Tree {
    /// Build over `pos` (a subset `indices` of it, or all points when `indices` is `None`) with a
    /// search radius per point (`radius[i]`, indexed like `pos`; pass zeros if unused).
    pub fn build(pos: &[[f64; 3]], radius: &[f64], indices: Option<&[usize]>, boundary: Boundary) -> Self {
        let mut order: Vec<usize> = match indices {
            Some(ix) => ix.to_vec(),
            None => (0..pos.len()).collect(),
        };
        let mut nodes = vec![Node::default(); if order.is_empty() { 0 } else { node_count(order.len()) }];
        if !order.is_empty() {
            build_into(pos, radius, &mut order, 0, &mut nodes, 0);
        }
        let pts = order.iter().map(|&i| pos[i]).collect();
        let radius = order.iter().map(|&i| radius[i]).collect();
        Self { nodes, order, pts, radius, boundary }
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

/// Nodes of the tree over `n` points: a node splits at the median until at most [`LEAF`] remain
/// (fewer are used only where all of a node's points coincide, which leaves unused slots).
fn node_count(n: usize) -> usize {
    if n <= LEAF {
        1
    } else {
        1 + node_count(n / 2) + node_count(n - n / 2)
    }
}

/// Subtrees at least this large are built in parallel (rayon), below it serially.
const PAR_BUILD: usize = 1 << 14;

/// Build the subtree over `order` (the points `offset..` in tree order) into `slots`, its nodes
/// in pre-order with the root at `slots[0]`, whose global index is `id`. Each subtree's slots
/// are known in advance ([`node_count`]), so the two halves of a large node are built in
/// parallel into their own parts of the array: the tree is the same for any thread count.
fn build_into(pos: &[[f64; 3]], radius: &[f64], order: &mut [usize], offset: usize, slots: &mut [Node], id: usize) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut rmax: f64 = 0.0;
    for &i in order.iter() {
        for c in 0..3 {
            lo[c] = lo[c].min(pos[i][c]);
            hi[c] = hi[c].max(pos[i][c]);
        }
        rmax = rmax.max(radius[i]);
    }
    let (root, rest) = slots.split_first_mut().expect("a slot for every node");
    *root = Node { lo, hi, start: offset, end: offset + order.len(), left: 0, right: 0, rmax };
    if order.len() <= LEAF {
        return;
    }
    let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    if hi[axis] - lo[axis] <= 0.0 {
        return; // all points coincide: keep as one (large) leaf
    }
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| pos[a][axis].total_cmp(&pos[b][axis]).then(a.cmp(&b)));
    let (l, r) = order.split_at_mut(mid);
    let (ls, rs) = rest.split_at_mut(node_count(mid));
    let (left, right) = (id + 1, id + 1 + ls.len());
    root.left = left;
    root.right = right;
    if l.len() + r.len() >= PAR_BUILD {
        rayon::join(
            || build_into(pos, radius, l, offset, ls, left),
            || build_into(pos, radius, r, offset + mid, rs, right),
        );
    } else {
        build_into(pos, radius, l, offset, ls, left);
        build_into(pos, radius, r, offset + mid, rs, right);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The serial pre-order build without precomputed slots (the reference for the slotted one).
    fn pushed_build(
        pos: &[[f64; 3]],
        radius: &[f64],
        order: &mut [usize],
        offset: usize,
        nodes: &mut Vec<Node>,
    ) -> usize {
        let mut nd = Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], start: offset, ..Node::default() };
        nd.end = offset + order.len();
        for &i in order.iter() {
            for c in 0..3 {
                nd.lo[c] = nd.lo[c].min(pos[i][c]);
                nd.hi[c] = nd.hi[c].max(pos[i][c]);
            }
            nd.rmax = nd.rmax.max(radius[i]);
        }
        let id = nodes.len();
        let (lo, hi) = (nd.lo, nd.hi);
        nodes.push(nd);
        let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap();
        if order.len() <= LEAF || hi[axis] - lo[axis] <= 0.0 {
            return id;
        }
        let mid = order.len() / 2;
        order.select_nth_unstable_by(mid, |&a, &b| pos[a][axis].total_cmp(&pos[b][axis]).then(a.cmp(&b)));
        let (l, r) = order.split_at_mut(mid);
        nodes[id].left = pushed_build(pos, radius, l, offset, nodes);
        nodes[id].right = pushed_build(pos, radius, r, offset + mid, nodes);
        id
    }

    /// Above [`PAR_BUILD`] points the halves are built in parallel: the tree must be the one a
    /// single thread builds, node for node (and its slot count the one [`node_count`] says).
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
        assert_eq!(one.nodes.len(), node_count(n));
        assert!(one.nodes == two.nodes && one.order == two.order);
        // and the tree the plain recursive, push-as-you-go build gives
        let mut order: Vec<usize> = (0..n).collect();
        let mut nodes = Vec::new();
        pushed_build(&pos, &rad, &mut order, 0, &mut nodes);
        assert!(nodes == two.nodes && order == two.order);
        assert!(one.nodes.iter().skip(1).all(|nd| nd.end > nd.start), "no unused slots here");
        check(&pos, &rad, Boundary::open());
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
