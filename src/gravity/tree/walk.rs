//! Grouped tree walks (GADGET-4 / SWIFT style): one interaction list per group of active
//! particles, evaluated for each member.
//!
//! A group is a set of active particles of one tree node (the largest nodes holding at most
//! `group_size` particles). The walk tests every node against the group's bounding box instead of
//! a single point: the distance from the node's centre of mass to the box is a lower bound of every
//! member's distance, so the opening tests of the per-particle walk (softening region, GADGET-2's
//! enlarged-cube safeguard, the geometric or relative criterion with the smallest |a_old| of the
//! group, the TreePM cut-off) hold for every member whenever they hold for the box. Accepted nodes
//! go to the node list, opened leaves to the particle list (ranges of the Morton-ordered particle
//! arrays); then each member sums the lists in their fixed order. A group of one particle walks
//! exactly the per-particle criterion. Lists live in a per-thread buffer reused across calls.

use super::lanes::Lanes;
use super::{wrap_sep, Crit, Node, Octree, ShortRange};
use crate::gravity::kernel::{
    multipole_accel_pot, short_range_factors, short_range_radial_derivatives_sq, softened_radial_derivatives_sq,
    SofteningKernel, SPLINE_H_OVER_EPS,
};
use std::cell::RefCell;

/// Interaction lists of one group: accepted node indices and particle index ranges, and for
/// TreePM their copy in SIMD lanes ([`Lanes`]).
#[derive(Debug, Default)]
pub(super) struct Lists {
    nodes: Vec<u32>,
    ranges: Vec<(u32, u32)>,
    lanes: Lanes,
}

thread_local! {
    /// Each thread's interaction lists, kept between groups and calls (no allocation in a walk
    /// once they have grown).
    static LISTS: RefCell<Lists> = RefCell::new(Lists::default());
}

/// Run `f` with this thread's interaction-list buffer.
pub(super) fn with_lists<R>(f: impl FnOnce(&mut Lists) -> R) -> R {
    LISTS.with_borrow_mut(f)
}

/// A target of a walk: position, softening and tree rank (to exclude itself).
#[derive(Debug, Clone, Copy)]
pub(super) struct Target {
    pub x: [f64; 3],
    pub eps: f64,
    pub rank: u32,
}

/// Axis-aligned box around a group's targets (centre `c`, half sides `h`; periodic: around
/// minimum images of the first target) and the group's share 2.8 · ½ ε_max of the softening radius.
#[derive(Debug, Clone, Copy)]
pub(super) struct GroupBox {
    c: [f64; 3],
    h: [f64; 3],
    rsoft: f64,
}

impl GroupBox {
    /// Centre, half sides and softening share, e.g. to send the box to another rank.
    pub fn parts(&self) -> ([f64; 3], [f64; 3], f64) {
        (self.c, self.h, self.rsoft)
    }

    /// The box from [`GroupBox::parts`].
    pub fn from_parts(c: [f64; 3], h: [f64; 3], rsoft: f64) -> GroupBox {
        GroupBox { c, h, rsoft }
    }

    /// This box enlarged by the relative margin `m` of its size and softening (a box that
    /// holds every box its members could form, against rounding in the bounds).
    pub fn enlarged(&self, m: f64) -> GroupBox {
        let s = self.h.iter().fold(self.rsoft, |a, &b| a.max(b)).max(f64::MIN_POSITIVE);
        GroupBox { c: self.c, h: self.h.map(|h| h + m * s), rsoft: self.rsoft * (1.0 + m) + m * s }
    }

    /// The box of `targets` (`None` if empty).
    pub fn of(targets: impl Iterator<Item = Target>, sr: Option<ShortRange>) -> Option<GroupBox> {
        let (mut lo, mut hi, mut emax) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3], 0.0f64);
        let mut origin = None;
        for t in targets {
            let x0 = *origin.get_or_insert(t.x);
            let o = wrap(sr, [t.x[0] - x0[0], t.x[1] - x0[1], t.x[2] - x0[2]]);
            for c in 0..3 {
                lo[c] = lo[c].min(o[c]);
                hi[c] = hi[c].max(o[c]);
            }
            emax = emax.max(t.eps);
        }
        let x0 = origin?;
        Some(GroupBox {
            c: std::array::from_fn(|k| x0[k] + 0.5 * (lo[k] + hi[k])),
            h: std::array::from_fn(|k| 0.5 * (hi[k] - lo[k])),
            rsoft: SPLINE_H_OVER_EPS * 0.5 * emax,
        })
    }

    /// Lower bound of |x − y|² over the box's points x (minimum images when periodic).
    #[inline]
    fn dist2(&self, y: &[f64; 3], sr: Option<ShortRange>) -> f64 {
        box_dist2(&wrap(sr, [y[0] - self.c[0], y[1] - self.c[1], y[2] - self.c[2]]), &self.h)
    }

    /// Whether the box may reach into the cube of half side `half` about `centre`.
    #[inline]
    fn touches_cube(&self, centre: &[f64; 3], half: f64, sr: Option<ShortRange>) -> bool {
        let d = wrap(sr, [centre[0] - self.c[0], centre[1] - self.c[1], centre[2] - self.c[2]]);
        (0..3).all(|k| d[k].abs() < half + self.h[k])
    }
}

/// Squared distance from offset `d` (from a box's centre) to the box of half sides `half`.
#[inline]
pub(super) fn box_dist2(d: &[f64; 3], half: &[f64; 3]) -> f64 {
    let t = |k: usize| (d[k].abs() - half[k]).max(0.0);
    let (a, b, c) = (t(0), t(1), t(2));
    a * a + b * b + c * c
}

/// Minimum image of a separation in the periodic mode, the separation itself otherwise.
#[inline]
fn wrap(sr: Option<ShortRange>, v: [f64; 3]) -> [f64; 3] {
    match sr {
        Some(s) => [wrap_sep(v[0], s.box_size), wrap_sep(v[1], s.box_size), wrap_sep(v[2], s.box_size)],
        None => v,
    }
}

/// May node `nd` be used as a whole for every target in box `b` (r² ≥ `r2`, the box's
/// lower bound)? Products of precomputed node constants only: no square root or division.
#[inline]
fn accept(nd: &Node, b: &GroupBox, r2: f64, crit: Crit, sr: Option<ShortRange>) -> bool {
    if nd.count <= 1 {
        return false;
    }
    let o = nd.accept_consts();
    let rlim = o.rlim + b.rsoft;
    if r2 <= rlim * rlim || b.touches_cube(&nd.center, o.half_box, sr) {
        return false;
    }
    match crit {
        Crit::Geometric { theta2 } => o.l2 < theta2 * r2,
        Crit::Relative { k } => o.ml2 <= k * r2 * r2,
    }
}

/// What a walk does with the nodes it accepts and the leaves it opens: store them
/// ([`Lists`], for a group) or sum them at once for a lone target ([`Direct`]).
pub(super) trait Sink {
    /// Node `n` is used as a whole.
    fn node(&mut self, tree: &Octree, n: u32);
    /// The particles of tree ranks `first..end` are summed one by one.
    fn range(&mut self, tree: &Octree, first: u32, end: u32);
    /// Leaf `n` is opened: its particles are summed one by one.
    #[inline(always)]
    fn leaf(&mut self, tree: &Octree, n: u32) {
        let nd = &tree.nodes[n as usize];
        self.range(tree, nd.first, nd.first + nd.count);
    }
    /// Internal node `n` is opened: the walk goes on to its children.
    #[inline(always)]
    fn open(&mut self, _tree: &Octree, _n: u32) {}
}

impl Sink for Lists {
    fn node(&mut self, _: &Octree, n: u32) {
        self.nodes.push(n);
    }
    fn range(&mut self, _: &Octree, first: u32, end: u32) {
        match self.ranges.last_mut() {
            Some(last) if last.1 == first => last.1 = end,
            _ => self.ranges.push((first, end)),
        }
    }
}

/// A running sum (per unit G) for one target: acceleration, potential, interactions.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Sum {
    pub a: [f64; 3],
    pub pot: f64,
    pub inter: u64,
}

/// Sink summing every accepted node and opened leaf for target `t` at once (the isolated tree's
/// per-particle walk: no list is stored), monomorphised over the kernel like
/// [`Octree::evaluate`].
struct Direct<const SPLINE: bool> {
    t: Target,
    sum: Sum,
}

impl<const SPLINE: bool> Sink for Direct<SPLINE> {
    fn node(&mut self, tree: &Octree, n: u32) {
        tree.add_node::<SPLINE, false>(&mut self.sum, self.t, n, None);
    }
    fn range(&mut self, tree: &Octree, first: u32, end: u32) {
        tree.add_range::<SPLINE, false>(&mut self.sum, self.t, first, end, None);
    }
}

impl Octree {
    /// Fill `lists` with the interaction lists of group box `b` under criterion `crit`.
    pub(super) fn interaction_lists(&self, b: &GroupBox, crit: Crit, sr: Option<ShortRange>, lists: &mut Lists) {
        lists.nodes.clear();
        lists.ranges.clear();
        self.walk(b, crit, sr, lists);
        if let Some(s) = sr {
            lists.lanes.fill(self, &lists.nodes, &lists.ranges, s, b);
        }
    }

    /// Force on a lone target `t` (a group of one) of the isolated tree: the walk sums as it
    /// goes. (TreePM lists even a lone target, for its lanes: see `group_pass`.)
    pub(super) fn walk_one(&self, t: Target, crit: Crit, kernel: SofteningKernel) -> Sum {
        let b = GroupBox::of(std::iter::once(t), None).expect("one target");
        fn run<const S: bool>(tree: &Octree, b: &GroupBox, t: Target, crit: Crit) -> Sum {
            let mut d = Direct::<S> { t, sum: Sum::default() };
            tree.walk(b, crit, None, &mut d);
            d.sum
        }
        match kernel {
            SofteningKernel::Plummer => run::<false>(self, &b, t, crit),
            SofteningKernel::Spline => run::<true>(self, &b, t, crit),
        }
    }

    /// The tree walk for group box `b`: accepted nodes and opened leaves go to `sink`.
    pub(super) fn walk(&self, b: &GroupBox, crit: Crit, sr: Option<ShortRange>, sink: &mut impl Sink) {
        let nn = self.nodes.len();
        let mut n = 0;
        while n < nn {
            let nd = &self.nodes[n];
            let r2 = b.dist2(&nd.com, sr);
            if let Some(s) = sr {
                // The whole node lies beyond the cut-off for every target.
                let reach = s.r_cut + nd.rmax;
                if r2 > reach * reach {
                    n = nd.next as usize;
                    continue;
                }
            }
            // Periodic: a node refreshed after particles wrapped across the box may span it; its
            // expansion about the com is only valid while every member's image is the minimum one.
            let expandable = sr.is_none_or(|s| 2.0 * nd.rmax + s.r_cut < 0.5 * s.box_size);
            if expandable && accept(nd, b, r2, crit, sr) {
                sink.node(self, n as u32);
                n = nd.next as usize;
            } else if nd.leaf {
                sink.leaf(self, n as u32);
                n = nd.next as usize;
            } else {
                sink.open(self, n as u32);
                n += 1;
            }
        }
    }

    /// Acceleration and potential (per unit G) of target `t` from `lists`; the target itself is
    /// skipped. Dispatches once per target to loops monomorphised over the kernel, so that no
    /// option is matched per interaction: TreePM's short-range lists in SIMD lanes, isolated
    /// ones entry by entry (measured faster there: docs/performance/gravity.md).
    pub(super) fn evaluate(&self, t: Target, lists: &Lists, kernel: SofteningKernel, sr: Option<ShortRange>) -> Sum {
        match (kernel, sr) {
            (SofteningKernel::Plummer, None) => self.evaluate_in::<false, false>(t, lists, None),
            (SofteningKernel::Spline, None) => self.evaluate_in::<true, false>(t, lists, None),
            (SofteningKernel::Plummer, Some(s)) => lists.lanes.evaluate::<false>(self, &lists.nodes, t, s),
            (SofteningKernel::Spline, Some(s)) => lists.lanes.evaluate::<true>(self, &lists.nodes, t, s),
        }
    }

    /// [`Octree::evaluate`] for the spline (`SPLINE`) or Plummer kernel, periodic short-range
    /// (`PERIODIC`, `sr` set) or isolated.
    fn evaluate_in<const SPLINE: bool, const PERIODIC: bool>(
        &self,
        t: Target,
        lists: &Lists,
        sr: Option<ShortRange>,
    ) -> Sum {
        let mut sum = Sum::default();
        for &n in &lists.nodes {
            self.add_node::<SPLINE, PERIODIC>(&mut sum, t, n, sr);
        }
        for &(first, end) in &lists.ranges {
            self.add_range::<SPLINE, PERIODIC>(&mut sum, t, first, end, sr);
        }
        sum
    }

    /// Add node `n`'s multipole term for target `t` to `sum` (nothing beyond the cut-off).
    #[inline(always)]
    pub(super) fn add_node<const SPLINE: bool, const PERIODIC: bool>(
        &self,
        sum: &mut Sum,
        t: Target,
        n: u32,
        sr: Option<ShortRange>,
    ) {
        let kernel = if SPLINE { SofteningKernel::Spline } else { SofteningKernel::Plummer };
        let sr = if PERIODIC { sr } else { None };
        let (x, nd) = (t.x, &self.nodes[n as usize]);
        let d = wrap(sr, [x[0] - nd.com[0], x[1] - nd.com[1], x[2] - nd.com[2]]);
        let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        if let Some(s) = sr {
            let reach = s.r_cut + nd.rmax;
            if r2 > reach * reach {
                return;
            }
        }
        let (da, dp) = node_term(nd, d, r2, t.eps, kernel, sr);
        for c in 0..3 {
            sum.a[c] += da[c];
        }
        sum.pot += dp;
        sum.inter += 1;
    }

    /// Add the pair terms of the particles of ranks `first..end` (except `t` itself) to `sum`.
    #[inline(always)]
    pub(super) fn add_range<const SPLINE: bool, const PERIODIC: bool>(
        &self,
        sum: &mut Sum,
        t: Target,
        first: u32,
        end: u32,
        sr: Option<ShortRange>,
    ) {
        let kernel = if SPLINE { SofteningKernel::Spline } else { SofteningKernel::Plummer };
        let sr = if PERIODIC { sr } else { None };
        let x = t.x;
        let r = first as usize..end as usize;
        let (pos, mass, eps) = (&self.pos[r.clone()], &self.mass[r.clone()], &self.eps[r]);
        for (j, ((s, &m), &e)) in pos.iter().zip(mass).zip(eps).enumerate() {
            if first as usize + j == t.rank as usize {
                continue;
            }
            let dd = wrap(sr, [x[0] - s[0], x[1] - s[1], x[2] - s[2]]);
            let rr = dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2];
            let Some((ff, pp)) = pair_term(rr, 0.5 * (t.eps + e), kernel, sr) else { continue };
            let mf = m * ff;
            for c in 0..3 {
                sum.a[c] -= mf * dd[c];
            }
            sum.pot += m * pp;
            sum.inter += 1;
        }
    }
}

/// Multipole term (per unit G) of node `nd` at separation `d` (r² = `r2`) for a target of
/// softening `eps_a`: Plummer nodes use ε² = ¼(ε_a² + 2 ε_a⟨ε⟩ + ⟨ε²⟩) (module docs of the tree),
/// spline nodes are Newtonian (they lie outside the support).
// always: as a plain hint the compiler stopped inlining it into the isolated walk's loops after
// 35e8325, +13.6% instructions on the tree profiles (docs/performance/gravity.md)
#[inline(always)]
fn node_term(
    nd: &Node,
    d: [f64; 3],
    r2: f64,
    eps_a: f64,
    kernel: SofteningKernel,
    sr: Option<ShortRange>,
) -> ([f64; 3], f64) {
    let e2 = match kernel {
        SofteningKernel::Plummer => (0.25 * (eps_a * eps_a + 2.0 * eps_a * nd.eps_mean + nd.eps2_mean)).max(0.0),
        SofteningKernel::Spline => 0.0,
    };
    let g = match sr {
        None => softened_radial_derivatives_sq(r2, e2),
        Some(s) => short_range_radial_derivatives_sq(r2, e2, s.rs),
    };
    multipole_accel_pot(d, nd.mass, &nd.iq, g)
}

/// Force factor and potential (per unit G and source mass) of one particle pair at r² = `rr` with
/// pair softening `eps`; `None` beyond the TreePM cut-off, which is tested before anything is
/// evaluated.
#[inline(always)]
fn pair_term(rr: f64, eps: f64, kernel: SofteningKernel, sr: Option<ShortRange>) -> Option<(f64, f64)> {
    match sr {
        None => Some(kernel.force_and_potential(rr, eps)),
        Some(b) => {
            if rr > b.r_cut * b.r_cut {
                return None;
            }
            let (ff, pp) = kernel.force_and_potential(rr, eps);
            let (sf, sp) = short_range_factors(rr.sqrt(), b.rs);
            Some((ff * sf, pp * sp))
        }
    }
}
