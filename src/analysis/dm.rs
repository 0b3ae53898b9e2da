//! Dark-matter surface density maps: the product an N-body snapshot deserves besides its halo
//! catalogue, and the collisionless view of every cosmological snapshot.
//!
//! Each dark-matter particle is smoothed with the B2 spline over the distance to its
//! `n_ngb`-th nearest dark-matter neighbour (support 2h, as GADGET and yt/pynbody do for DM
//! density), and projected with the same column kernel as the gas maps.

use crate::tree::{Boundary, Tree};
use rayon::prelude::*;

/// Neighbours within the kernel support of a dark-matter particle (GADGET-2's DesNumNgb scale).
pub const N_NGB: usize = 32;

/// Smoothing length of each point `pos[i]`: half the distance to its `n_ngb`-th nearest other
/// point (the support 2h then holds `n_ngb` neighbours). Points beyond the first `n_ngb + 1`
/// get the distance to the farthest one when the set is smaller than that.
pub fn smoothing_lengths(pos: &[[f64; 3]], n_ngb: usize) -> Vec<f64> {
    let n = pos.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let k = n_ngb.min(n - 1);
    let tree = Tree::build(pos, &vec![0.0; n], None, Boundary::open());
    let (lo, hi) = bounds(pos);
    let extent = (0..3).map(|c| hi[c] - lo[c]).fold(0.0, f64::max).max(f64::MIN_POSITIVE);
    // a start well below the mean spacing at the mean density, doubled until k neighbours are in:
    // at most ~8k hits in the last pass, however clustered the points are
    let start = 0.125 * extent * (k as f64 / n as f64).cbrt();
    pos.par_iter()
        .enumerate()
        .map_init(Vec::new, |d: &mut Vec<f64>, (i, &x)| {
            let mut r = start;
            loop {
                d.clear();
                tree.for_each_within(x, r, |h| {
                    if h.j != i {
                        d.push(h.r)
                    }
                });
                if d.len() >= k || r > 4.0 * extent {
                    break;
                }
                r *= 2.0;
            }
            if d.is_empty() {
                return 0.0;
            }
            let m = (k - 1).min(d.len() - 1);
            let (_, kth, _) = d.select_nth_unstable_by(m, f64::total_cmp);
            0.5 * *kth
        })
        .collect()
}

fn bounds(pos: &[[f64; 3]]) -> ([f64; 3], [f64; 3]) {
    pos.iter().fold(([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]), |(mut lo, mut hi), x| {
        for c in 0..3 {
            lo[c] = lo[c].min(x[c]);
            hi[c] = hi[c].max(x[c]);
        }
        (lo, hi)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Brute force: half the distance to the k-th nearest other point.
    fn brute(pos: &[[f64; 3]], i: usize, k: usize) -> f64 {
        let mut d: Vec<f64> = (0..pos.len())
            .filter(|&j| j != i)
            .map(|j| (0..3).map(|c| (pos[i][c] - pos[j][c]).powi(2)).sum::<f64>().sqrt())
            .collect();
        d.sort_by(f64::total_cmp);
        0.5 * d[k - 1]
    }

    #[test]
    fn matches_brute_force_in_a_clustered_set() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        // a dense clump inside a sparse cloud: densities differing by ~10⁵
        let mut pos: Vec<[f64; 3]> = (0..600)
            .map(|_| [rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0, rng.random::<f64>() * 10.0])
            .collect();
        pos.extend((0..400).map(|_| {
            [5.0 + 0.01 * rng.random::<f64>(), 5.0 + 0.01 * rng.random::<f64>(), 5.0 + 0.01 * rng.random::<f64>()]
        }));
        let h = smoothing_lengths(&pos, N_NGB);
        for i in (0..pos.len()).step_by(37) {
            assert_eq!(h[i], brute(&pos, i, N_NGB), "particle {i}");
        }
    }
}
