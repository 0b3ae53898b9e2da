//! How a list of items in one-rank order lies over the ranks: whole on every rank, or cut into
//! consecutive shares ([`share_of`]), and the reductions over it that give one rank's bits
//! either way (sums in one-rank order, maxima, counts, a gather onto rank 0).
//!
//! A set-up stage that makes its items in one-rank order (the zoom generator, a file read by
//! ranges) can then hold only its share and still report what one rank would.

use super::{Comm, Reduce};
use std::ops::Range;

/// The one-rank indices of rank `rank`'s share of `n` items among `ranks`: consecutive pieces
/// in rank order, their sizes differing by one at most (the first `n % ranks` one larger).
pub fn share_of(n: usize, rank: usize, ranks: usize) -> Range<usize> {
    let (each, extra) = (n / ranks, n % ranks);
    let start = rank * each + rank.min(extra);
    start..start + each + usize::from(rank < extra)
}

/// The rank whose [`share_of`] `n` items holds item `i` (`i < n`).
pub fn share_owner(n: usize, i: usize, ranks: usize) -> usize {
    let (each, extra) = (n / ranks, n % ranks);
    let big = extra * (each + 1);
    if i < big {
        i / (each + 1)
    } else {
        extra + (i - big) / each
    }
}

/// The sum of every rank's `values` in one-rank order (rank 0's first, each added in turn as
/// one rank's `iter().sum()` adds them), so it is one rank's sum bit for bit. Collective: one
/// all-gather of a word per rank.
pub fn chained_sum(comm: &dyn Comm, values: &[f64]) -> f64 {
    let mut carry = 0.0;
    for r in 0..comm.size() {
        let mine = if r == comm.rank() { values.iter().fold(carry, |s, &m| s + m) } else { 0.0 };
        carry = comm.all_gather(&[mine])[r];
    }
    carry
}

/// Where the items of a list in one-rank order are held.
#[derive(Clone, Copy)]
pub enum Placement<'a> {
    /// Every rank holds every item (one rank, or replicated ranks).
    Whole(&'a dyn Comm),
    /// Each rank holds its [`share_of`] the items.
    Shares(&'a dyn Comm),
}

impl<'a> Placement<'a> {
    /// The ranks.
    pub fn comm(&self) -> &'a dyn Comm {
        match *self {
            Placement::Whole(c) | Placement::Shares(c) => c,
        }
    }

    /// Whether each rank holds only its share.
    pub fn is_shares(&self) -> bool {
        matches!(self, Placement::Shares(_))
    }

    /// The one-rank indices this rank holds of `n` items.
    pub fn range(&self, n: usize) -> Range<usize> {
        match *self {
            Placement::Whole(_) => 0..n,
            Placement::Shares(c) => share_of(n, c.rank(), c.size()),
        }
    }

    /// Sum of all items' `values` (this rank's, in its order) in one-rank order: one rank's
    /// `iter().sum()` bit for bit. Collective.
    pub fn sum(&self, values: &[f64]) -> f64 {
        match *self {
            Placement::Whole(_) => values.iter().sum(),
            Placement::Shares(c) => chained_sum(c, values),
        }
    }

    /// The number of items of all ranks when this rank holds `n`. Collective.
    pub fn count(&self, n: usize) -> usize {
        match *self {
            Placement::Whole(_) => n,
            Placement::Shares(c) => {
                let mut x = [n as f64];
                c.all_reduce(&mut x, Reduce::Sum);
                x[0] as usize
            }
        }
    }

    /// The largest of every rank's `x` (each rank's own with whole lists). Collective.
    pub fn max(&self, x: f64) -> f64 {
        match *self {
            Placement::Whole(_) => x,
            Placement::Shares(c) => {
                let mut v = [x];
                c.all_reduce(&mut v, Reduce::Max);
                v[0]
            }
        }
    }

    /// Whether `flag` holds on any rank. Collective.
    pub fn any(&self, flag: bool) -> bool {
        match *self {
            Placement::Whole(_) => flag,
            Placement::Shares(c) => c.any(flag),
        }
    }

    /// Every item's `words` in one-rank order on rank 0 (`None` elsewhere; with whole lists
    /// every rank has them already and keeps its own). Collective.
    pub fn on_root(&self, words: Vec<f64>) -> Option<Vec<f64>> {
        match *self {
            Placement::Whole(_) => Some(words),
            Placement::Shares(c) => {
                let all = c.gather_to_root(&words);
                (c.rank() == 0).then_some(all)
            }
        }
    }

    /// Rank 0's `words` on every rank (with whole lists each rank's own). Collective.
    pub fn from_root(&self, words: Vec<f64>) -> Vec<f64> {
        match *self {
            Placement::Whole(_) => words,
            Placement::Shares(c) => {
                let n = c.size();
                let mut send = vec![Vec::new(); n];
                if c.rank() == 0 {
                    send.fill(words);
                }
                c.all_to_all_owned(send).swap_remove(0)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::local::run_local;

    #[test]
    fn shares_are_consecutive_and_their_owners_found() {
        for ranks in 1..6 {
            for n in 0..40 {
                let shares: Vec<_> = (0..ranks).map(|r| share_of(n, r, ranks)).collect();
                assert_eq!(shares[0].start, 0);
                assert_eq!(shares[ranks - 1].end, n);
                for (r, s) in shares.iter().enumerate() {
                    assert!(s.len() <= n / ranks + 1 && s.len() >= n / ranks, "n {n} ranks {ranks}");
                    if r > 0 {
                        assert_eq!(shares[r - 1].end, s.start);
                    }
                    s.clone().for_each(|i| assert_eq!(share_owner(n, i, ranks), r, "n {n}, ranks {ranks}, i {i}"));
                }
            }
        }
    }

    /// Sums, counts, maxima and the root gather over shares are what one rank finds over the
    /// whole list, bit for bit.
    #[test]
    fn reductions_over_shares_are_the_one_rank_ones() {
        let v: Vec<f64> = (0..37).map(|i| 1.0 / (i as f64 + 0.3) + 1e-9 * i as f64).collect();
        let one = v.iter().sum::<f64>().to_bits();
        let top = v.iter().cloned().fold(f64::MIN, f64::max);
        for ranks in 1..5 {
            let got = run_local(ranks, |c| {
                let p = Placement::Shares(c);
                let mine = &v[p.range(v.len())];
                let root = p.on_root(mine.to_vec());
                let back = p.from_root(root.clone().unwrap_or_default());
                let m = mine.iter().cloned().fold(f64::MIN, f64::max);
                (p.sum(mine).to_bits(), p.count(mine.len()), p.max(m), root, back)
            });
            for (r, (sum, n, max, root, back)) in got.into_iter().enumerate() {
                assert_eq!((sum, n, max), (one, v.len(), top), "{ranks} ranks, rank {r}");
                assert_eq!(root.is_some(), r == 0);
                assert!(root.is_none_or(|w| w == v));
                assert_eq!(back, v, "{ranks} ranks, rank {r}: rank 0's words");
            }
        }
    }
}
