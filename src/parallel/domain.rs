//! Domain decomposition (MPI stage 2): which rank owns which particles.
//!
//! Particles are ordered along the Morton (Z-order) curve of the gravity octree's root cube:
//! [`Cube::key`] descends [`KEY_LEVELS`] levels with exactly the octree's arithmetic (the same
//! octant test `x > centre`, the same child centres `centre ± ½ half`), so sorting by key *is* the
//! octree's particle order down to cells of side 2⁻²¹ of the root. A [`Domain`] cuts the key range
//! into one contiguous piece per rank, balanced by measured cost, and only at keys where no
//! octree node of at most `min_split` particles (a leaf, or a walk group) is cut in two: every
//! such node then lies on one rank, with the particles and the order it has on one rank. This is
//! what lets the distributed tree (`gravity::tree::dist`) reproduce the one-rank tree exactly.

use super::{Comm, Pack, Reduce};
use crate::io::checkpoint::Record;

/// Levels of the Morton key (3 bits each: 63 bits).
pub const KEY_LEVELS: usize = 21;

/// One past the largest key.
pub const KEY_END: u64 = 1 << (3 * KEY_LEVELS);

/// The octant of `x` in a cell centred on `c`: bit k set when `x[k] > c[k]` (x | y<<1 | z<<2).
#[inline]
pub fn octant(x: &[f64; 3], c: &[f64; 3]) -> usize {
    (x[0] > c[0]) as usize | ((x[1] > c[1]) as usize) << 1 | ((x[2] > c[2]) as usize) << 2
}

/// Centre of child `o` of a cell centred on `c` whose children have half side `q`.
#[inline]
pub fn child_centre(c: &[f64; 3], o: usize, q: f64) -> [f64; 3] {
    std::array::from_fn(|k| c[k] + if o >> k & 1 != 0 { q } else { -q })
}

/// The octree's root cube: centre and half side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cube {
    /// Centre.
    pub center: [f64; 3],
    /// Half the side.
    pub half: f64,
}

impl Cube {
    /// The cube the octree puts around a bounding box: centred on it, its largest side enlarged
    /// by 10⁻¹² so that no particle lies on the boundary.
    pub fn of_bounds(lo: &[f64; 3], hi: &[f64; 3]) -> Cube {
        let center = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1]), 0.5 * (lo[2] + hi[2])];
        let half = 0.5 * (0..3).map(|c| hi[c] - lo[c]).fold(0.0, f64::max) * (1.0 + 1e-12);
        Cube { center, half }
    }

    /// Bounding box (low, high corner) of `pos`; infinite and inverted when empty.
    pub fn bounds(pos: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for x in pos {
            for c in 0..3 {
                lo[c] = lo[c].min(x[c]);
                hi[c] = hi[c].max(x[c]);
            }
        }
        (lo, hi)
    }

    /// The root cube of every rank's positions together (the one rank would build), or None
    /// when no rank has a particle. Collective.
    pub fn global(comm: &dyn Comm, pos: &[[f64; 3]]) -> Option<Cube> {
        let (lo, hi) = Self::global_bounds(comm, pos);
        (lo[0] <= hi[0]).then(|| Self::of_bounds(&lo, &hi))
    }

    /// [`Cube::bounds`] of every rank's positions together (exact: a minimum does not depend
    /// on the order it is taken in). Collective.
    pub fn global_bounds(comm: &dyn Comm, pos: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
        let (lo, hi) = Self::bounds(pos);
        let mut w = [lo[0], lo[1], lo[2], -hi[0], -hi[1], -hi[2]];
        comm.all_reduce(&mut w, Reduce::Min);
        ([w[0], w[1], w[2]], [-w[3], -w[4], -w[5]])
    }

    /// Morton key of `x`: the octants of the [`KEY_LEVELS`] cells containing it, root first.
    pub fn key(&self, x: &[f64; 3]) -> u64 {
        let (mut c, mut half, mut k) = (self.center, self.half, 0u64);
        for _ in 0..KEY_LEVELS {
            let o = octant(x, &c);
            k = k << 3 | o as u64;
            let q = 0.5 * half;
            c = child_centre(&c, o, q);
            half = q;
        }
        k
    }
}

/// First key and key count of the depth-`depth` cell holding key `k`.
#[inline]
pub fn cell_of(k: u64, depth: usize) -> (u64, u64) {
    let span = 1u64 << (3 * (KEY_LEVELS - depth));
    (k & !(span - 1), span)
}

/// A cut of the Morton curve into one key range per rank: rank r owns keys
/// `cuts[r]..cuts[r + 1]` (`cuts[0] = 0`, last `KEY_END`).
#[derive(Debug, Clone, PartialEq)]
pub struct Domain {
    /// The root cube the keys are taken in.
    pub cube: Cube,
    /// Range starts, one per rank, then [`KEY_END`].
    pub cuts: Vec<u64>,
}

/// Sum of `cost` over the entries of sorted `keys` below `k`, with `prefix[i]` = cost of the
/// first i entries.
fn cost_below(keys: &[u64], prefix: &[f64], k: u64) -> f64 {
    prefix[keys.partition_point(|&x| x < k)]
}

impl Domain {
    /// The cut as a checkpoint record (the cube's centre and half side, the cuts).
    pub fn to_record(&self) -> Record<'static> {
        let mut r = Record::new();
        let c = self.cube.center;
        r.put_f64s("cube", vec![c[0], c[1], c[2], self.cube.half]);
        r.put_u64s("cuts", self.cuts.clone());
        r
    }

    /// The cut of [`Domain::to_record`] (its cuts checked: ascending from 0 to [`KEY_END`]).
    pub fn from_record(r: &Record) -> Result<Domain, String> {
        let c = r.f64s("cube", Some(4))?;
        let cuts = r.u64s("cuts", None)?.to_vec();
        if cuts.len() < 2 || cuts[0] != 0 || cuts[cuts.len() - 1] != KEY_END || cuts.windows(2).any(|w| w[0] > w[1]) {
            return Err(format!("the saved domain's {} cuts do not run from 0 to the curve's end", cuts.len()));
        }
        Ok(Domain { cube: Cube { center: [c[0], c[1], c[2]], half: c[3] }, cuts })
    }

    /// The rank owning key `k`.
    pub fn owner(&self, k: u64) -> usize {
        self.cuts.partition_point(|&c| c <= k) - 1
    }

    /// Whether this rank's range holds the whole depth-`depth` cell of key `k`.
    pub fn holds_cell(&self, rank: usize, k: u64, depth: usize) -> bool {
        let (start, span) = cell_of(k, depth);
        self.cuts[rank] <= start && start + span <= self.cuts[rank + 1]
    }

    /// Cut the curve into `comm.size()` ranges of about equal total `cost`, given every rank's
    /// own particles' sorted `keys` and their costs. Each cut is the first key where the cost
    /// below reaches its rank's share (found by bisection on the key, all cuts at once), then
    /// moved to the nearer end of the largest octree cell of at most `min_split` particles that
    /// it would cut in two, so that no leaf or walk group is shared. Collective.
    pub fn balanced(comm: &dyn Comm, cube: Cube, keys: &[u64], cost: &[f64], min_split: usize) -> Domain {
        assert!(keys.windows(2).all(|w| w[0] <= w[1]), "keys must be sorted");
        let ranks = comm.size();
        let mut prefix = Vec::with_capacity(keys.len() + 1);
        prefix.push(0.0);
        for &c in cost {
            prefix.push(prefix.last().copied().unwrap_or(0.0) + c);
        }
        let mut total = [prefix[keys.len()]];
        comm.all_reduce(&mut total, Reduce::Sum);
        let goal: Vec<f64> = (1..ranks).map(|r| total[0] * r as f64 / ranks as f64).collect();
        let (mut lo, mut hi) = (vec![0u64; ranks - 1], vec![KEY_END; ranks - 1]);
        while lo.iter().zip(&hi).any(|(a, b)| a < b) {
            let mid: Vec<u64> = lo.iter().zip(&hi).map(|(&a, &b)| a + (b - a) / 2).collect();
            let mut below: Vec<f64> = mid.iter().map(|&m| cost_below(keys, &prefix, m)).collect();
            comm.all_reduce(&mut below, Reduce::Sum);
            for i in 0..ranks - 1 {
                if lo[i] < hi[i] {
                    if below[i] >= goal[i] {
                        hi[i] = mid[i];
                    } else {
                        lo[i] = mid[i] + 1;
                    }
                }
            }
        }
        let cuts = Self::whole_cells(comm, keys, &prefix, lo, min_split);
        let mut all = Vec::with_capacity(ranks + 1);
        all.push(0);
        all.extend(cuts);
        all.push(KEY_END);
        Domain { cube, cuts: all }
    }

    /// Move each cut out of the largest cell of at most `min_split` particles it lies strictly
    /// inside (to the end nearer in cost), and keep the cuts ascending.
    fn whole_cells(comm: &dyn Comm, keys: &[u64], prefix: &[f64], cuts: Vec<u64>, min_split: usize) -> Vec<u64> {
        let count_in = |start: u64, span: u64| {
            (keys.partition_point(|&x| x < start + span) - keys.partition_point(|&x| x < start)) as f64
        };
        let mut counts: Vec<f64> = cuts
            .iter()
            .flat_map(|&k| (0..KEY_LEVELS).map(move |d| cell_of(k, d)))
            .map(|(s, span)| count_in(s, span))
            .collect();
        comm.all_reduce(&mut counts, Reduce::Sum);
        let mut costs: Vec<f64> = cuts
            .iter()
            .flat_map(|&k| (0..KEY_LEVELS).map(move |d| cell_of(k, d)))
            .flat_map(|(s, span)| [cost_below(keys, prefix, s), cost_below(keys, prefix, s + span)])
            .chain(cuts.iter().map(|&k| cost_below(keys, prefix, k)))
            .collect();
        comm.all_reduce(&mut costs, Reduce::Sum);
        let here = &costs[2 * cuts.len() * KEY_LEVELS..];
        let mut out = Vec::with_capacity(cuts.len());
        for (i, &k) in cuts.iter().enumerate() {
            let row = i * KEY_LEVELS;
            let inside = (0..KEY_LEVELS).find(|&d| {
                let (s, _) = cell_of(k, d);
                s != k && counts[row + d] <= min_split as f64
            });
            let moved = match inside {
                None => k,
                Some(d) => {
                    let (s, span) = cell_of(k, d);
                    let (c_lo, c_hi) = (costs[2 * (row + d)], costs[2 * (row + d) + 1]);
                    if here[i] - c_lo <= c_hi - here[i] {
                        s
                    } else {
                        s + span
                    }
                }
            };
            out.push(moved.max(out.last().copied().unwrap_or(0)));
        }
        out
    }
}

/// Cut the particles of every rank anew and move them to their owners (collective): the root
/// cube of all positions, a [`Domain`] balanced by `cost` and cut only at cells of more than
/// `min_split` particles, then each item sent to the rank owning its key and the received items
/// sorted by `order` (the one-rank index, so that each rank stores its particles in the one-rank
/// order). Returns None (items unchanged) when no rank holds a particle.
pub fn redistribute<T: Pack>(
    comm: &dyn Comm,
    items: Vec<T>,
    pos: impl Fn(&T) -> [f64; 3],
    cost: impl Fn(&T) -> f64,
    order: impl Fn(&T) -> u64,
    min_split: usize,
) -> Result<(Domain, Vec<T>), Vec<T>> {
    let x: Vec<[f64; 3]> = items.iter().map(&pos).collect();
    let Some(cube) = Cube::global(comm, &x) else { return Err(items) };
    let mut keyed: Vec<(u64, f64)> = x.iter().zip(&items).map(|(x, it)| (cube.key(x), cost(it))).collect();
    keyed.sort_by_key(|a| a.0);
    let keys: Vec<u64> = keyed.iter().map(|k| k.0).collect();
    let costs: Vec<f64> = keyed.iter().map(|k| k.1).collect();
    let domain = Domain::balanced(comm, cube, &keys, &costs, min_split);
    let mut got = migrate(comm, items, |it| domain.owner(cube.key(&pos(it))));
    got.sort_by_key(&order);
    Ok((domain, got))
}

/// Send each item to rank `dest(item)` (collective): returns the items this rank received,
/// ordered by sender rank, then in the sender's order.
pub fn migrate<T: Pack>(comm: &dyn Comm, items: Vec<T>, dest: impl Fn(&T) -> usize) -> Vec<T> {
    let mut send = vec![Vec::new(); comm.size()];
    for it in &items {
        it.pack(&mut send[dest(it)]);
    }
    drop(items);
    let got = comm.all_to_all(&send);
    drop(send);
    super::unpack_all(got)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gravity::samples::plummer_sphere;
    use crate::parallel::local::run_local;

    /// Cuts balance the cost to within the cells they were moved out of (≤ `min_split`
    /// particles each side), on 1–4 ranks, with the particles scattered over the ranks.
    #[test]
    fn cuts_balance_the_cost_and_move_out_of_small_cells() {
        let p = plummer_sphere(5000, 1.0, 0.01, 3);
        let min_split = 16;
        for ranks in 1..=4 {
            for weighted in [false, true] {
                let cost = |i: usize| if weighted && i.is_multiple_of(2) { 10.0 } else { 1.0 };
                let out = run_local(ranks, |c| {
                    let mine: Vec<usize> = (c.rank()..p.len()).step_by(ranks).collect();
                    let pos: Vec<[f64; 3]> = mine.iter().map(|&i| p.pos[i]).collect();
                    let cube = Cube::global(c, &pos).expect("particles");
                    let mut kc: Vec<(u64, f64)> = mine.iter().map(|&i| (cube.key(&p.pos[i]), cost(i))).collect();
                    kc.sort_by_key(|a| a.0);
                    let keys: Vec<u64> = kc.iter().map(|x| x.0).collect();
                    let costs: Vec<f64> = kc.iter().map(|x| x.1).collect();
                    Domain::balanced(c, cube, &keys, &costs, min_split)
                });
                let d = &out[0];
                assert!(out.iter().all(|o| o == d), "every rank has the same domain");
                assert_eq!(d.cube, {
                    let (lo, hi) = Cube::bounds(&p.pos);
                    Cube::of_bounds(&lo, &hi)
                });
                assert!(d.cuts.windows(2).all(|w| w[0] <= w[1]) && d.cuts[0] == 0 && d.cuts[ranks] == KEY_END);
                let mut per_rank = vec![0.0; ranks];
                let keys: Vec<u64> = p.pos.iter().map(|x| d.cube.key(x)).collect();
                for (i, &k) in keys.iter().enumerate() {
                    per_rank[d.owner(k)] += cost(i);
                }
                let total: f64 = per_rank.iter().sum();
                let slack = if weighted { 10.0 } else { 1.0 } * (2 * min_split + 2) as f64;
                for (r, c) in per_rank.iter().enumerate() {
                    assert!((c - total / ranks as f64).abs() <= slack, "{ranks} ranks, rank {r}: cost {c} of {total}");
                }
                // No cut lies strictly inside a cell of at most min_split particles.
                for &k in &d.cuts[1..ranks] {
                    for depth in 0..KEY_LEVELS {
                        let (s, span) = cell_of(k, depth);
                        let n = keys.iter().filter(|&&x| x >= s && x < s + span).count();
                        assert!(s == k || n > min_split, "cut {k:#x} inside a cell of {n} at depth {depth}");
                    }
                }
            }
        }
    }

    #[test]
    fn migrated_items_arrive_once_at_their_owner() {
        let out = run_local(3, |c| {
            let items: Vec<usize> = (0..30).filter(|i| i % 3 == c.rank()).collect();
            migrate(c, items, |&i| i % 2 + 1)
        });
        assert!(out[0].is_empty());
        for (r, got) in out.iter().enumerate().skip(1) {
            // by sender rank, then in the sender's order
            let want: Vec<usize> =
                (0..3).flat_map(|from| (0..30).filter(move |i| i % 3 == from && i % 2 + 1 == r)).collect();
            assert_eq!(got, &want);
        }
    }
}
