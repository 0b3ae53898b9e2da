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

#[derive(Debug, Clone)]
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
        let mut nodes = Vec::with_capacity(2 * order.len() / LEAF + 2);
        if !order.is_empty() {
            build_node(pos, radius, &mut order, 0, &mut nodes);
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

fn build_node(pos: &[[f64; 3]], radius: &[f64], order: &mut [usize], offset: usize, nodes: &mut Vec<Node>) -> usize {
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
    let id = nodes.len();
    nodes.push(Node { lo, hi, start: offset, end: offset + order.len(), left: 0, right: 0, rmax });
    if order.len() <= LEAF {
        return id;
    }
    let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
    if hi[axis] - lo[axis] <= 0.0 {
        return id; // all points coincide: keep as one (large) leaf
    }
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| pos[a][axis].total_cmp(&pos[b][axis]).then(a.cmp(&b)));
    let (l, r) = order.split_at_mut(mid);
    let left = build_node(pos, radius, l, offset, nodes);
    let right = build_node(pos, radius, r, offset + mid, nodes);
    nodes[id].left = left;
    nodes[id].right = right;
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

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
