//! TreePM's short-range interaction lists in structure-of-arrays form, evaluated in lanes of
//! [`W`] single-precision entries so that the compiler turns the loops into SIMD instructions.
//!
//! In the periodic cosmological boxes most of the time went to evaluating the lists: per entry
//! square roots, divisions, the erfc table and the multipole algebra, all independent from one
//! entry to the next. Here each lane computes one entry with the scalar formulas of
//! [`crate::gravity::kernel`] (branches replaced by selects, the table read in a phase of its
//! own), and the sums are kept per lane and added in a fixed order at the end. With AVX2
//! (detected at run time) a lane group is one 256-bit instruction; without it the same code runs
//! in SSE2 quadruples. Both do the same IEEE operations in the same order (no fused
//! multiply-add, which Rust never forms by itself), so the results do not depend on the machine.
//!
//! **Precision.** The entries are stored in `f32`, eight to an AVX2 register instead of four
//! `f64`, in a [`Frame`] of the group: positions relative to the group's centre (minimum images,
//! formed in `f64`) and every length in units of the split scale r_s. So the numbers the lanes
//! see are of order one whatever the units of the run (no underflow of r⁻⁷ in kpc), and a
//! position's rounding error is ~6·10⁻⁸ of its distance from the group, not of the box size
//! (GADGET-2 stores absolute positions in single precision). The per-lane sums are `f32` over a
//! few dozen entries each and are widened to `f64` before they are added. The relative error of
//! one pair term is ~10⁻⁶, four hundred times below the tree's force error at ErrTolForceAcc =
//! 0.005 (the unit test below bounds the lane sums against the `f64` scalar code).
//!
//! The rare nodes the branch-free formulas do not serve (beyond the end of the erfc table) are
//! flagged and summed with the scalar `f64` code. Isolated (non-periodic) lists are evaluated
//! entry by entry in `walk.rs`: there the copy into lanes cost more than the lanes saved
//! (docs/performance/gravity.md).

use super::walk::{box_dist2, GroupBox, Sum, Target};
use super::{wrap_sep, Node, Octree, ShortRange};
use crate::gravity::kernel::{
    erfc_gauss_lanes, in_erfc_table, multipole_accel_pot, short_range_factors_with,
    short_range_radial_derivatives_with, spline_force_inner, spline_force_outer, spline_potential_inner,
    spline_potential_outer, SPLINE_H_OVER_EPS,
};

/// Entries per lane group (one AVX2 register of `f32`).
pub(super) const W: usize = 8;

/// A group's lists in lanes, padded to a multiple of [`W`].
#[derive(Debug, Default)]
pub(super) struct Lanes {
    frame: Frame,
    nodes: NodeLanes,
    parts: PartLanes,
}

impl Lanes {
    /// Copy the accepted nodes `nodes` and the particles of tree-rank ranges `ranges` that lie
    /// within the cut-off of group box `b`, in the frame centred on the box.
    ///
    /// The walk opens whole leaves, and most of an opened leaf's particles lie beyond the cut-off
    /// of every member (lcdm_gas: 384 particles per list, 116 interactions per member); a particle
    /// farther than r_cut from the box is farther from every member, so it is left out here
    /// rather than evaluated and discarded by each member.
    pub fn fill(&mut self, tree: &Octree, nodes: &[u32], ranges: &[(u32, u32)], sr: ShortRange, b: &GroupBox) {
        let (origin, half, _) = b.parts();
        self.frame = Frame::new(origin, sr);
        self.nodes.clear();
        self.parts.clear();
        for &n in nodes {
            self.nodes.push(&tree.nodes[n as usize], sr, &self.frame);
        }
        let rc2 = sr.r_cut * sr.r_cut;
        for &(first, end) in ranges {
            self.parts.push_range(tree, first, end, &self.frame, |d| box_dist2(d, &half) <= rc2);
        }
        self.nodes.pad();
        self.parts.pad();
    }

    /// Acceleration and potential (per unit G) of target `t`, itself skipped: nodes, then
    /// particles, in AVX2 where the processor has it. `tree` and `nodes` are those of
    /// [`Lanes::fill`], for the flagged nodes.
    pub fn evaluate<const SPLINE: bool>(&self, tree: &Octree, nodes: &[u32], t: Target, sr: ShortRange) -> Sum {
        #[cfg(target_arch = "x86_64")]
        if has_avx2() {
            // SAFETY: the processor supports AVX2 (checked at run time just above).
            return unsafe { evaluate_avx2::<SPLINE>(t, self, sr, tree, nodes) };
        }
        evaluate_body::<SPLINE>(t, self, sr, tree, nodes)
    }
}

/// The lanes' coordinates: minimum-image offsets from `origin`, lengths in units of r_s.
#[derive(Debug, Default, Clone, Copy)]
struct Frame {
    origin: [f64; 3],
    box_size: f64,
    /// 1 / r_s.
    scale: f64,
}

impl Frame {
    fn new(origin: [f64; 3], sr: ShortRange) -> Frame {
        Frame { origin, box_size: sr.box_size, scale: 1.0 / sr.rs }
    }

    /// Minimum-image offset of `x` from the origin, in the run's units.
    #[inline]
    fn offset(&self, x: &[f64; 3]) -> [f64; 3] {
        std::array::from_fn(|c| wrap_sep(x[c] - self.origin[c], self.box_size))
    }

    /// Position `x` in the frame.
    #[inline]
    fn pos(&self, x: &[f64; 3]) -> [f32; 3] {
        self.offset(x).map(|d| (d * self.scale) as f32)
    }

    /// A length in the frame.
    #[inline]
    fn len(&self, l: f64) -> f32 {
        (l * self.scale) as f32
    }

    /// An area (a squared length) in the frame.
    #[inline]
    fn area(&self, a: f64) -> f32 {
        (a * self.scale * self.scale) as f32
    }

    /// A lane sum back in the run's units: accelerations scale as r_s⁻², potentials as r_s⁻¹.
    fn unscale(&self, mut s: Sum) -> Sum {
        let s2 = self.scale * self.scale;
        s.a = s.a.map(|a| a * s2);
        s.pot *= self.scale;
        s
    }
}

/// Accepted nodes of a list: centre of mass, mass, second moment, mean softenings and the
/// squared reach of the TreePM cut-off (−1 for padding), in the [`Frame`].
#[derive(Debug, Default)]
pub(super) struct NodeLanes {
    x: [Vec<f32>; 3],
    m: Vec<f32>,
    q: [Vec<f32>; 6],
    eps_mean: Vec<f32>,
    eps2_mean: Vec<f32>,
    reach2: Vec<f32>,
}

/// Particles of a list's opened leaves: position, mass, softening (in the [`Frame`]) and tree
/// rank (`u32::MAX` for padding).
#[derive(Debug, Default)]
pub(super) struct PartLanes {
    x: [Vec<f32>; 3],
    m: Vec<f32>,
    eps: Vec<f32>,
    rank: Vec<u32>,
}

impl NodeLanes {
    fn clear(&mut self) {
        self.x.iter_mut().chain(self.q.iter_mut()).for_each(Vec::clear);
        for v in [&mut self.m, &mut self.eps_mean, &mut self.eps2_mean, &mut self.reach2] {
            v.clear();
        }
    }

    fn push(&mut self, nd: &Node, sr: ShortRange, f: &Frame) {
        let reach = f.len(sr.r_cut + nd.rmax);
        let q = nd.iq.map(|q| f.area(q));
        self.push_raw(f.pos(&nd.com), nd.mass as f32, &q, f.len(nd.eps_mean), f.area(nd.eps2_mean), reach * reach);
    }

    fn push_raw(&mut self, x: [f32; 3], m: f32, q: &[f32; 6], em: f32, e2m: f32, reach2: f32) {
        for c in 0..3 {
            self.x[c].push(x[c]);
        }
        for c in 0..6 {
            self.q[c].push(q[c]);
        }
        self.m.push(m);
        self.eps_mean.push(em);
        self.eps2_mean.push(e2m);
        self.reach2.push(reach2);
    }

    /// Pad to a multiple of [`W`] with massless copies of the last entry that never count (a
    /// copy keeps every intermediate value finite and of normal size).
    fn pad(&mut self) {
        let Some(last) = self.m.len().checked_sub(1) else { return };
        let x = self.x.each_ref().map(|v| v[last]);
        let (em, e2m) = (self.eps_mean[last], self.eps2_mean[last]);
        while !self.m.len().is_multiple_of(W) {
            self.push_raw(x, 0.0, &[0.0; 6], em, e2m, -1.0);
        }
    }
}

impl PartLanes {
    fn clear(&mut self) {
        self.x.iter_mut().for_each(Vec::clear);
        self.m.clear();
        self.eps.clear();
        self.rank.clear();
    }

    /// Append the particles of tree ranks `first..end` whose offset from the frame's origin
    /// passes `keep`.
    fn push_range(&mut self, tree: &Octree, first: u32, end: u32, f: &Frame, keep: impl Fn(&[f64; 3]) -> bool) {
        for k in first as usize..end as usize {
            let d = f.offset(&tree.pos[k]);
            if !keep(&d) {
                continue;
            }
            for c in 0..3 {
                self.x[c].push((d[c] * f.scale) as f32);
            }
            self.m.push(tree.mass[k] as f32);
            self.eps.push(f.len(tree.eps[k]));
            self.rank.push(k as u32);
        }
    }

    /// Pad to a multiple of [`W`] with massless copies of the last entry that never count.
    fn pad(&mut self) {
        let Some(last) = self.m.len().checked_sub(1) else { return };
        while !self.m.len().is_multiple_of(W) {
            for c in 0..3 {
                let x = self.x[c][last];
                self.x[c].push(x);
            }
            self.m.push(0.0);
            self.eps.push(self.eps[last]);
            self.rank.push(u32::MAX);
        }
    }
}

/// A target in the lanes' [`Frame`].
#[derive(Clone, Copy)]
struct LaneTarget {
    x: [f32; 3],
    eps: f32,
    rank: u32,
}

/// Per-lane running sums: acceleration, potential, interactions.
#[derive(Clone, Copy, Default)]
struct LaneSum {
    a: [[f32; W]; 3],
    pot: [f32; W],
    inter: [u32; W],
}

impl LaneSum {
    /// The lanes widened to `f64` and added in a fixed order (still in the frame's units).
    fn total(&self) -> Sum {
        let mut s = Sum::default();
        for l in 0..W {
            for c in 0..3 {
                s.a[c] += f64::from(self.a[c][l]);
            }
            s.pot += f64::from(self.pot[l]);
            s.inter += u64::from(self.inter[l]);
        }
        s
    }
}

/// The [`W`] entries of lane group `j0` (the lists are padded).
#[inline(always)]
fn chunk<T>(v: &[T], j0: usize) -> &[T; W] {
    v[j0..j0 + W].try_into().expect("padded lanes")
}

#[inline(always)]
fn sel(c: bool, a: f32, b: f32) -> f32 {
    if c {
        a
    } else {
        b
    }
}

/// GADGET-2's spline force factor and potential for pair softening `eps` without branches:
/// [`crate::gravity::kernel::spline_force_factor`] and
/// [`crate::gravity::kernel::spline_potential`] with every piece computed and one selected.
#[inline(always)]
fn spline_pair(r2: f32, eps: f32) -> (f32, f32) {
    let h = SPLINE_H_OVER_EPS as f32 * eps;
    let r = r2.sqrt();
    let (f_out, p_out) = (1.0 / (r2 * r), -1.0 / r);
    let hinv = 1.0 / h;
    let h3inv = hinv * hinv * hinv;
    let u = r * hinv;
    let f_in = sel(u < 0.5, spline_force_inner(u, h3inv), spline_force_outer(u, h3inv));
    let p_in = sel(u < 0.5, spline_potential_inner(u, hinv), spline_potential_outer(u, hinv));
    let outside = r2 >= h * h;
    let zero = outside && r2 <= 0.0;
    (sel(zero, 0.0, sel(outside, f_out, f_in)), sel(zero, 0.0, sel(outside, p_out, p_in)))
}

/// Plummer force factor and potential without branches (as
/// [`crate::gravity::kernel::SofteningKernel::force_and_potential`]).
#[inline(always)]
fn plummer_pair(r2: f32, eps: f32) -> (f32, f32) {
    let u = r2 + eps * eps;
    let inv = 1.0 / u.sqrt();
    (sel(u > 0.0, inv * inv * inv, 0.0), sel(u > 0.0, -inv, 0.0))
}

/// Separations `t − x` of one lane group (both in the frame, so no periodic wrap is left to do;
/// see [`Frame`]) and their squares.
#[inline(always)]
fn separations(t: &LaneTarget, x: [&[f32; W]; 3]) -> ([[f32; W]; 3], [f32; W]) {
    // plain loops over arrays: `array::from_fn` is not always inlined
    let (mut d, mut r2) = ([[0.0; W]; 3], [0.0; W]);
    for c in 0..3 {
        for k in 0..W {
            d[c][k] = t.x[c] - x[c][k];
        }
    }
    for k in 0..W {
        r2[k] = d[0][k] * d[0][k] + d[1][k] * d[1][k] + d[2][k] * d[2][k];
    }
    (d, r2)
}

/// Sum of the node lanes for target `lt` (per unit G, frame units); flagged entries via the
/// scalar code for the same target `t` in the run's units (returned apart).
#[inline(always)]
fn node_lanes<const SPLINE: bool>(
    lt: LaneTarget,
    nl: &NodeLanes,
    t: Target,
    sr: ShortRange,
    tree: &Octree,
    nodes: &[u32],
) -> (Sum, Sum) {
    let mut acc = LaneSum::default();
    let mut late = Sum::default();
    for j0 in (0..nl.m.len()).step_by(W) {
        let x = [chunk(&nl.x[0], j0), chunk(&nl.x[1], j0), chunk(&nl.x[2], j0)];
        let (m, reach2, em, e2m) =
            (chunk(&nl.m, j0), chunk(&nl.reach2, j0), chunk(&nl.eps_mean, j0), chunk(&nl.eps2_mean, j0));
        let qs = nl.q.each_ref().map(|q| chunk(q, j0));
        let (d, r2) = separations(&lt, x);
        let (mut u, mut on, mut odd) = ([0.0f32; W], [false; W], [false; W]);
        for k in 0..W {
            // u = r/2r_s with r_s = 1 in the frame
            u[k] = r2[k].sqrt() * 0.5;
            on[k] = r2[k] <= reach2[k];
            odd[k] = on[k] && !in_erfc_table(u[k]);
        }
        let (erfc, gauss) = erfc_gauss_lanes(u);
        for k in 0..W {
            // Plummer nodes: ε² = ¼(ε_a² + 2 ε_a⟨ε⟩ + ⟨ε²⟩) as in `node_term`; spline nodes are Newtonian
            let e2 = if SPLINE { 0.0 } else { (0.25 * (lt.eps * lt.eps + 2.0 * lt.eps * em[k] + e2m[k])).max(0.0) };
            let g = short_range_radial_derivatives_with(r2[k], e2, 1.0, (erfc[k], gauss[k]));
            let q = [qs[0][k], qs[1][k], qs[2][k], qs[3][k], qs[4][k], qs[5][k]];
            let (da, dp) = multipole_accel_pot([d[0][k], d[1][k], d[2][k]], m[k], &q, g);
            let use_it = on[k] && !odd[k];
            for c in 0..3 {
                acc.a[c][k] += sel(use_it, da[c], 0.0);
            }
            acc.pot[k] += sel(use_it, dp, 0.0);
            acc.inter[k] += use_it as u32;
        }
        if odd.iter().any(|&o| o) {
            // padding is never flagged (its reach is −1), so j0 + k is a node of the list
            for k in (0..W).filter(|&k| odd[k]) {
                tree.add_node::<SPLINE, true>(&mut late, t, nodes[j0 + k], Some(sr));
            }
        }
    }
    (acc.total(), late)
}

/// Sum of the particle lanes for target `lt` (per unit G, frame units), itself skipped.
#[inline(always)]
fn part_lanes<const SPLINE: bool>(lt: LaneTarget, pl: &PartLanes, rc2: f32) -> Sum {
    let mut acc = LaneSum::default();
    for j0 in (0..pl.m.len()).step_by(W) {
        let x = [chunk(&pl.x[0], j0), chunk(&pl.x[1], j0), chunk(&pl.x[2], j0)];
        let (m, eps_b, rank) = (chunk(&pl.m, j0), chunk(&pl.eps, j0), chunk(&pl.rank, j0));
        let (d, rr) = separations(&lt, x);
        // within the cut-off u = r/2rs ≤ r_cut/2rs, far inside the erfc table
        let mut u = [0.0f32; W];
        for k in 0..W {
            u[k] = rr[k].sqrt() * 0.5;
        }
        let (erfc, gauss) = erfc_gauss_lanes(u);
        for k in 0..W {
            let eps = 0.5 * (lt.eps + eps_b[k]);
            let (ff, pp) = if SPLINE { spline_pair(rr[k], eps) } else { plummer_pair(rr[k], eps) };
            let (sf, sp) = short_range_factors_with(u[k], (erfc[k], gauss[k]));
            let use_it = rank[k] != lt.rank && rank[k] != u32::MAX && rr[k] <= rc2;
            let mf = m[k] * (ff * sf);
            for c in 0..3 {
                acc.a[c][k] -= sel(use_it, mf * d[c][k], 0.0);
            }
            acc.pot[k] += sel(use_it, m[k] * (pp * sp), 0.0);
            acc.inter[k] += use_it as u32;
        }
    }
    acc.total()
}

fn add(a: Sum, b: Sum) -> Sum {
    Sum { a: std::array::from_fn(|c| a.a[c] + b.a[c]), pot: a.pot + b.pot, inter: a.inter + b.inter }
}

/// The lane loops of one target, inlined into each instruction-set variant.
#[inline(always)]
fn evaluate_body<const SPLINE: bool>(t: Target, lanes: &Lanes, sr: ShortRange, tree: &Octree, nodes: &[u32]) -> Sum {
    let f = &lanes.frame;
    let lt = LaneTarget { x: f.pos(&t.x), eps: f.len(t.eps), rank: t.rank };
    let (from_nodes, late) = node_lanes::<SPLINE>(lt, &lanes.nodes, t, sr, tree, nodes);
    let from_parts = part_lanes::<SPLINE>(lt, &lanes.parts, f.area(sr.r_cut * sr.r_cut));
    add(f.unscale(add(from_nodes, from_parts)), late)
}

/// [`evaluate_body`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn evaluate_avx2<const SPLINE: bool>(t: Target, lanes: &Lanes, sr: ShortRange, tree: &Octree, nodes: &[u32]) -> Sum {
    evaluate_body::<SPLINE>(t, lanes, sr, tree, nodes)
}

/// Whether this processor has AVX2 (detected once).
#[cfg(target_arch = "x86_64")]
fn has_avx2() -> bool {
    static AVX2: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *AVX2.get_or_init(|| std::arch::is_x86_feature_detected!("avx2"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A point within `spread` of the periodic unit box's corner (across its faces).
    fn near_corner(rng: &mut ChaCha8Rng, spread: f64) -> [f64; 3] {
        std::array::from_fn(|_| (spread * (rng.random::<f64>() - 0.5)).rem_euclid(1.0))
    }

    /// A tree holding `nn` random nodes and `np` random particles (only what the lists read).
    fn random_tree(rng: &mut ChaCha8Rng, nn: usize, np: usize, spread: f64) -> Octree {
        let mut t = Octree::default();
        for _ in 0..nn {
            let mut nd = Node {
                com: near_corner(rng, spread),
                mass: rng.random::<f64>(),
                eps_mean: 0.01 * rng.random::<f64>(),
                rmax: 0.1 * spread * rng.random::<f64>(),
                ..Node::default()
            };
            nd.eps2_mean = nd.eps_mean * nd.eps_mean * (1.0 + rng.random::<f64>());
            nd.iq = std::array::from_fn(|c| {
                if c < 3 {
                    0.01 * rng.random::<f64>()
                } else {
                    0.002 * (rng.random::<f64>() - 0.5)
                }
            });
            t.nodes.push(nd);
        }
        t.pos = (0..np).map(|_| near_corner(rng, spread)).collect();
        t.mass = (0..np).map(|_| rng.random::<f64>()).collect();
        t.eps = (0..np).map(|_| 0.02 * rng.random::<f64>()).collect();
        t
    }

    /// Lengths of a test case multiplied by `f` (positions, softenings, node sizes, second
    /// moments, the box and the split), to check that the lanes' frame makes results independent
    /// of the units.
    fn scaled(tree: &Octree, sr: ShortRange, f: f64) -> (Octree, ShortRange) {
        let nodes = tree
            .nodes
            .iter()
            .map(|nd| Node {
                com: nd.com.map(|x| x * f),
                rmax: nd.rmax * f,
                eps_mean: nd.eps_mean * f,
                eps2_mean: nd.eps2_mean * f * f,
                iq: nd.iq.map(|q| q * f * f),
                ..nd.clone()
            })
            .collect();
        let t = Octree {
            nodes,
            pos: tree.pos.iter().map(|p| p.map(|x| x * f)).collect(),
            mass: tree.mass.clone(),
            eps: tree.eps.iter().map(|e| e * f).collect(),
            ..Octree::default()
        };
        (t, ShortRange { box_size: sr.box_size * f, rs: sr.rs * f, r_cut: sr.r_cut * f })
    }

    /// Largest error of `got` against `want` relative to the largest component of `want`.
    fn rel_err(got: &Sum, want: &Sum) -> f64 {
        let scale = want.a.iter().map(|v| v.abs()).fold(want.pot.abs(), f64::max);
        (0..3).map(|c| (got.a[c] - want.a[c]).abs()).fold((got.pot - want.pot).abs(), f64::max) / scale
    }

    /// The single-precision lane sums equal the scalar `f64` per-entry sums of `walk.rs` over
    /// the whole lists to ~10⁻⁶ (same interactions counted), in any units, and the AVX2 variant
    /// equals the plain one bit for bit, for both kernels: padding, the target itself, a particle
    /// at its position, particles beyond the cut-off of the group box (left out of the lanes) and
    /// of the target (evaluated and discarded) and a node past the end of the erfc table (summed
    /// by the scalar code) included. A wrong term or scale is off by far more than the tolerance (one node's
    /// quadrupole alone is ~10⁻³ of the sum here).
    #[test]
    fn lanes_equal_the_scalar_sums_and_avx2_equals_plain() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let sr1 = ShortRange { box_size: 1.0, rs: 0.01, r_cut: 0.045 };
        let mut worst: f64 = 0.0;
        for spread in [0.1, 0.06] {
            let (nn, np) = (37, 29);
            let mut tree1 = random_tree(&mut rng, nn, np, spread);
            tree1.pos[11] = tree1.pos[4]; // a particle at the target's position
                                          // a node at u = r/2rs = 10, past the table's end, within its reach
            tree1.nodes[3].com = [(tree1.pos[4][0] + 0.2).rem_euclid(1.0), tree1.pos[4][1], tree1.pos[4][2]];
            tree1.nodes[3].rmax = 0.4;
            // units of a box in kpc and in Mpc: r⁻⁷ of the quadrupole terms would leave f32's range
            for f in [1.0, 5e4, 1e-3] {
                let (tree, sr) = scaled(&tree1, sr1, f);
                let t = Target { x: tree.pos[4], eps: 0.015 * f, rank: 7 };
                let nodes: Vec<u32> = (0..nn as u32).collect();
                // the frame's origin: a group centre near the target, across the box's faces
                let origin = [(tree.pos[4][0] + 0.003 * f).rem_euclid(sr.box_size), tree.pos[4][1], tree.pos[4][2]];
                let mut lanes = Lanes::default();
                // a group box holding the target (its members' particles beyond r_cut are left out)
                let b = GroupBox::from_parts(origin, [0.004 * f, 0.001 * f, 0.001 * f], 0.0);
                lanes.fill(&tree, &nodes, &[(0, 20), (20, np as u32)], sr, &b);
                let kept = lanes.parts.rank.iter().filter(|&&r| r != u32::MAX).count();
                assert!(kept < np, "the case must leave out particles beyond the cut-off: {kept} of {np}");
                assert_eq!(lanes.nodes.m.len() % W, 0);
                assert_eq!(lanes.parts.m.len() % W, 0);
                for spline in [false, true] {
                    let (plain, reference, dispatched) = if spline {
                        (
                            evaluate_body::<true>(t, &lanes, sr, &tree, &nodes),
                            reference::<true>(&tree, t, sr),
                            lanes.evaluate::<true>(&tree, &nodes, t, sr),
                        )
                    } else {
                        (
                            evaluate_body::<false>(t, &lanes, sr, &tree, &nodes),
                            reference::<false>(&tree, t, sr),
                            lanes.evaluate::<false>(&tree, &nodes, t, sr),
                        )
                    };
                    assert_eq!(plain.inter, reference.inter, "spline {spline} spread {spread} units {f}");
                    assert!(reference.inter > 5, "the case must exercise the sums: {}", reference.inter);
                    let e = rel_err(&plain, &reference);
                    assert!(e <= 2e-6, "spline {spline} spread {spread} units {f}: {e:e}: {plain:?} vs {reference:?}");
                    worst = worst.max(e);
                    let bits = |s: &Sum| (s.a.map(f64::to_bits), s.pot.to_bits(), s.inter);
                    assert_eq!(bits(&dispatched), bits(&plain), "the AVX2 variant does the same operations");
                }
            }
        }
        eprintln!("largest relative error of the f32 lanes: {worst:e}");
    }

    /// The scalar sums of the walk's per-entry functions over every node and particle.
    fn reference<const S: bool>(tree: &Octree, t: Target, sr: ShortRange) -> Sum {
        let mut sum = Sum::default();
        for n in 0..tree.nodes.len() as u32 {
            tree.add_node::<S, true>(&mut sum, t, n, Some(sr));
        }
        tree.add_range::<S, true>(&mut sum, t, 0, tree.pos.len() as u32, Some(sr));
        sum
    }
}
