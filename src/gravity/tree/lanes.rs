//! TreePM's short-range interaction lists in structure-of-arrays form, evaluated in lanes of
//! [`W`] entries so that the compiler turns the loops into SIMD instructions.
//!
//! In the periodic cosmological boxes most of the time went to evaluating the lists: per entry
//! square roots, divisions, the erfc table and the multipole algebra, all independent from one
//! entry to the next. Here each lane computes one entry with the scalar formulas of
//! [`crate::gravity::kernel`] (branches replaced by selects, the table read in a phase of its
//! own), and the sums are kept per lane and added in a fixed order at the end. With AVX2
//! (detected at run time) a lane group is one 256-bit instruction; without it the same code runs
//! in SSE2 pairs. Both do the same IEEE operations in the same order (no fused multiply-add, which
//! Rust never forms by itself), so the results do not depend on the machine.
//!
//! The rare nodes the branch-free formulas do not serve (beyond the end of the erfc table) are
//! flagged and summed with the scalar code. Isolated (non-periodic) lists are evaluated entry by
//! entry in `walk.rs`: there the copy into lanes cost more than the lanes saved
//! (docs/performance/gravity.md).

use super::walk::{Sum, Target};
use super::{Node, Octree, ShortRange};
use crate::gravity::kernel::{
    erfc_gauss_lanes, in_erfc_table, multipole_accel_pot, short_range_factors_with,
    short_range_radial_derivatives_with, spline_force_inner, spline_force_outer, spline_potential_inner,
    spline_potential_outer, SPLINE_H_OVER_EPS,
};

/// Entries per lane group.
pub(super) const W: usize = 4;

/// Offset of the padding entries (finite, far from any particle; zero mass).
const FAR: f64 = 1e30;

/// A group's lists in lanes, padded to a multiple of [`W`].
#[derive(Debug, Default)]
pub(super) struct Lanes {
    nodes: NodeLanes,
    parts: PartLanes,
}

impl Lanes {
    /// Copy the accepted nodes `nodes` and the particles of tree-rank ranges `ranges`.
    pub fn fill(&mut self, tree: &Octree, nodes: &[u32], ranges: &[(u32, u32)], sr: ShortRange) {
        self.nodes.clear();
        self.parts.clear();
        for &n in nodes {
            self.nodes.push(&tree.nodes[n as usize], sr);
        }
        for &(first, end) in ranges {
            self.parts.push_range(tree, first, end);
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

/// Accepted nodes of a list: centre of mass, mass, second moment, mean softenings and the
/// squared reach of the TreePM cut-off (−1 for padding).
#[derive(Debug, Default)]
pub(super) struct NodeLanes {
    x: [Vec<f64>; 3],
    m: Vec<f64>,
    q: [Vec<f64>; 6],
    eps_mean: Vec<f64>,
    eps2_mean: Vec<f64>,
    reach2: Vec<f64>,
}

/// Particles of a list's opened leaves: position, mass, softening and tree rank (`u32::MAX` for
/// padding).
#[derive(Debug, Default)]
pub(super) struct PartLanes {
    x: [Vec<f64>; 3],
    m: Vec<f64>,
    eps: Vec<f64>,
    rank: Vec<u32>,
}

impl NodeLanes {
    fn clear(&mut self) {
        self.x.iter_mut().chain(self.q.iter_mut()).for_each(Vec::clear);
        for v in [&mut self.m, &mut self.eps_mean, &mut self.eps2_mean, &mut self.reach2] {
            v.clear();
        }
    }

    fn push(&mut self, nd: &Node, sr: ShortRange) {
        let reach = sr.r_cut + nd.rmax;
        self.push_raw(nd.com, nd.mass, &nd.iq, nd.eps_mean, nd.eps2_mean, reach * reach);
    }

    fn push_raw(&mut self, x: [f64; 3], m: f64, q: &[f64; 6], em: f64, e2m: f64, reach2: f64) {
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

    /// Pad to a multiple of [`W`] with massless entries that never count.
    fn pad(&mut self) {
        while !self.m.len().is_multiple_of(W) {
            self.push_raw([FAR; 3], 0.0, &[0.0; 6], 0.0, 0.0, -1.0);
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

    /// Append the particles of tree ranks `first..end`.
    fn push_range(&mut self, tree: &Octree, first: u32, end: u32) {
        let r = first as usize..end as usize;
        for p in &tree.pos[r.clone()] {
            for c in 0..3 {
                self.x[c].push(p[c]);
            }
        }
        self.m.extend_from_slice(&tree.mass[r.clone()]);
        self.eps.extend_from_slice(&tree.eps[r]);
        self.rank.extend(first..end);
    }

    /// Pad to a multiple of [`W`] with entries that never count.
    fn pad(&mut self) {
        while !self.m.len().is_multiple_of(W) {
            for c in 0..3 {
                self.x[c].push(FAR);
            }
            self.m.push(0.0);
            self.eps.push(0.0);
            self.rank.push(u32::MAX);
        }
    }
}

/// Per-lane running sums: acceleration, potential, interactions.
#[derive(Clone, Copy, Default)]
struct LaneSum {
    a: [[f64; W]; 3],
    pot: [f64; W],
    inter: [u64; W],
}

impl LaneSum {
    /// The lanes added in a fixed order.
    fn total(&self) -> Sum {
        let mut s = Sum::default();
        for l in 0..W {
            for c in 0..3 {
                s.a[c] += self.a[c][l];
            }
            s.pot += self.pot[l];
            s.inter += self.inter[l];
        }
        s
    }
}

/// The [`W`] entries of lane group `j0` (the lists are padded).
#[inline(always)]
fn chunk(v: &[f64], j0: usize) -> &[f64; W] {
    v[j0..j0 + W].try_into().expect("padded lanes")
}

#[inline(always)]
fn sel(c: bool, a: f64, b: f64) -> f64 {
    if c {
        a
    } else {
        b
    }
}

/// Minimum image of one separation component, as `wrap_sep` of the tree without branches.
#[inline(always)]
fn wrap1(d: f64, l: f64) -> f64 {
    sel(d > 0.5 * l, d - l, sel(d < -0.5 * l, d + l, d))
}

/// GADGET-2's spline force factor and potential for pair softening `eps` without branches:
/// [`crate::gravity::kernel::spline_force_factor`] and
/// [`crate::gravity::kernel::spline_potential`] with every piece computed and one selected.
#[inline(always)]
fn spline_pair(r2: f64, eps: f64) -> (f64, f64) {
    let h = SPLINE_H_OVER_EPS * eps;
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
fn plummer_pair(r2: f64, eps: f64) -> (f64, f64) {
    let u = r2 + eps * eps;
    let inv = 1.0 / u.sqrt();
    (sel(u > 0.0, inv * inv * inv, 0.0), sel(u > 0.0, -inv, 0.0))
}

/// Separations `t − x` of one lane group (minimum images) and their squares.
#[inline(always)]
fn separations(t: &Target, x: [&[f64; W]; 3], l: f64) -> ([[f64; W]; 3], [f64; W]) {
    // plain loops over arrays: `array::from_fn` is not always inlined
    let (mut d, mut r2) = ([[0.0; W]; 3], [0.0; W]);
    for c in 0..3 {
        for k in 0..W {
            d[c][k] = wrap1(t.x[c] - x[c][k], l);
        }
    }
    for k in 0..W {
        r2[k] = d[0][k] * d[0][k] + d[1][k] * d[1][k] + d[2][k] * d[2][k];
    }
    (d, r2)
}

/// Sum of the node lanes for target `t` (per unit G); flagged entries via the scalar code.
#[inline(always)]
fn node_lanes<const SPLINE: bool>(t: Target, nl: &NodeLanes, sr: ShortRange, tree: &Octree, nodes: &[u32]) -> Sum {
    let (l, rs) = (sr.box_size, sr.rs);
    let mut acc = LaneSum::default();
    let mut late = Sum::default();
    for j0 in (0..nl.m.len()).step_by(W) {
        let x = [chunk(&nl.x[0], j0), chunk(&nl.x[1], j0), chunk(&nl.x[2], j0)];
        let (m, reach2, em, e2m) =
            (chunk(&nl.m, j0), chunk(&nl.reach2, j0), chunk(&nl.eps_mean, j0), chunk(&nl.eps2_mean, j0));
        let qs = [
            chunk(&nl.q[0], j0),
            chunk(&nl.q[1], j0),
            chunk(&nl.q[2], j0),
            chunk(&nl.q[3], j0),
            chunk(&nl.q[4], j0),
            chunk(&nl.q[5], j0),
        ];
        let (d, r2) = separations(&t, x, l);
        let (mut u, mut on, mut odd) = ([0.0; W], [false; W], [false; W]);
        for k in 0..W {
            u[k] = r2[k].sqrt() / (2.0 * rs);
            on[k] = r2[k] <= reach2[k];
            odd[k] = on[k] && !in_erfc_table(u[k]);
        }
        let (erfc, gauss) = erfc_gauss_lanes(u);
        for k in 0..W {
            // Plummer nodes: ε² = ¼(ε_a² + 2 ε_a⟨ε⟩ + ⟨ε²⟩) as in `node_term`; spline nodes are Newtonian
            let e2 = if SPLINE { 0.0 } else { (0.25 * (t.eps * t.eps + 2.0 * t.eps * em[k] + e2m[k])).max(0.0) };
            let g = short_range_radial_derivatives_with(r2[k], e2, rs, (erfc[k], gauss[k]));
            let q = [qs[0][k], qs[1][k], qs[2][k], qs[3][k], qs[4][k], qs[5][k]];
            let (da, dp) = multipole_accel_pot([d[0][k], d[1][k], d[2][k]], m[k], &q, g);
            let use_it = on[k] && !odd[k];
            for c in 0..3 {
                acc.a[c][k] += sel(use_it, da[c], 0.0);
            }
            acc.pot[k] += sel(use_it, dp, 0.0);
            acc.inter[k] += use_it as u64;
        }
        if odd.iter().any(|&o| o) {
            // padding is never flagged (its reach is −1), so j0 + k is a node of the list
            for k in (0..W).filter(|&k| odd[k]) {
                tree.add_node::<SPLINE, true>(&mut late, t, nodes[j0 + k], Some(sr));
            }
        }
    }
    add(acc.total(), late)
}

/// Sum of the particle lanes for target `t` (per unit G), itself skipped.
#[inline(always)]
fn part_lanes<const SPLINE: bool>(t: Target, pl: &PartLanes, sr: ShortRange) -> Sum {
    let (l, rs, rc2) = (sr.box_size, sr.rs, sr.r_cut * sr.r_cut);
    let mut acc = LaneSum::default();
    for j0 in (0..pl.m.len()).step_by(W) {
        let x = [chunk(&pl.x[0], j0), chunk(&pl.x[1], j0), chunk(&pl.x[2], j0)];
        let (m, eps_b) = (chunk(&pl.m, j0), chunk(&pl.eps, j0));
        let rank: &[u32; W] = pl.rank[j0..j0 + W].try_into().expect("padded lanes");
        let (d, rr) = separations(&t, x, l);
        // within the cut-off u = r/2rs ≤ r_cut/2rs, far inside the erfc table
        let mut u = [0.0; W];
        for k in 0..W {
            u[k] = rr[k].sqrt() / (2.0 * rs);
        }
        let (erfc, gauss) = erfc_gauss_lanes(u);
        for k in 0..W {
            let eps = 0.5 * (t.eps + eps_b[k]);
            let (ff, pp) = if SPLINE { spline_pair(rr[k], eps) } else { plummer_pair(rr[k], eps) };
            let (sf, sp) = short_range_factors_with(u[k], (erfc[k], gauss[k]));
            let use_it = rank[k] != t.rank && rank[k] != u32::MAX && rr[k] <= rc2;
            let mf = m[k] * (ff * sf);
            for c in 0..3 {
                acc.a[c][k] -= sel(use_it, mf * d[c][k], 0.0);
            }
            acc.pot[k] += sel(use_it, m[k] * (pp * sp), 0.0);
            acc.inter[k] += use_it as u64;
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
    add(node_lanes::<SPLINE>(t, &lanes.nodes, sr, tree, nodes), part_lanes::<SPLINE>(t, &lanes.parts, sr))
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

    /// The lane sums equal the scalar per-entry sums of `walk.rs` to round-off, and the AVX2
    /// variant equals the plain one bit for bit, for both kernels: padding, the target itself, a
    /// particle at its position, entries beyond the cut-off and a node past the end of the erfc
    /// table (summed by the scalar code) included.
    #[test]
    fn lanes_equal_the_scalar_sums_and_avx2_equals_plain() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let sr = ShortRange { box_size: 1.0, rs: 0.01, r_cut: 0.045 };
        for spread in [0.1, 0.06] {
            let (nn, np) = (37, 29);
            let mut tree = random_tree(&mut rng, nn, np, spread);
            tree.pos[11] = tree.pos[4]; // a particle at the target's position
                                        // a node at u = r/2rs = 10, past the table's end, within its reach
            tree.nodes[3].com = [(tree.pos[4][0] + 0.2).rem_euclid(1.0), tree.pos[4][1], tree.pos[4][2]];
            tree.nodes[3].rmax = 0.4;
            let t = Target { x: tree.pos[4], eps: 0.015, rank: 7 };
            let nodes: Vec<u32> = (0..nn as u32).collect();
            let mut lanes = Lanes::default();
            lanes.fill(&tree, &nodes, &[(0, 20), (20, np as u32)], sr);
            assert_eq!(lanes.nodes.m.len() % W, 0);
            for spline in [false, true] {
                let (plain, reference) = if spline {
                    (evaluate_body::<true>(t, &lanes, sr, &tree, &nodes), reference::<true>(&tree, t, sr))
                } else {
                    (evaluate_body::<false>(t, &lanes, sr, &tree, &nodes), reference::<false>(&tree, t, sr))
                };
                assert_eq!(plain.inter, reference.inter, "spline {spline} spread {spread}");
                assert!(reference.inter > 5, "the case must exercise the sums: {}", reference.inter);
                let scale = reference.a.iter().map(|v| v.abs()).fold(reference.pot.abs(), f64::max);
                for c in 0..3 {
                    assert!((plain.a[c] - reference.a[c]).abs() <= 1e-12 * scale, "{c}: {plain:?} vs {reference:?}");
                }
                assert!((plain.pot - reference.pot).abs() <= 1e-12 * scale);
                let dispatched = if spline {
                    lanes.evaluate::<true>(&tree, &nodes, t, sr)
                } else {
                    lanes.evaluate::<false>(&tree, &nodes, t, sr)
                };
                let bits = |s: &Sum| (s.a.map(f64::to_bits), s.pot.to_bits(), s.inter);
                assert_eq!(bits(&dispatched), bits(&plain), "the AVX2 variant does the same operations");
            }
        }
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
