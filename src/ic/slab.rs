//! The IC generator's FFT grids shared out over the ranks (issue 13), so that a rank's share of
//! the zoom's displacement grids falls with the number of ranks.
//!
//! An n³ grid is held in two ways:
//! - **spectrum**: rank r holds the kz-planes `zs[r]..zs[r + 1]` of the half spectrum, each plane
//!   `plane[ix·n + iy]` (layout `[(iz − zs[r])·n + ix]·n + iy`). Every coefficient is a pure
//!   function of its mode (the counter-based random numbers of [`super::field`]), so a rank fills
//!   its planes without the others.
//! - **real field**: rank r holds the x-planes `xs[r]..xs[r + 1]` (layout `[(ix − xs[r])·n + iy]·n
//!   + iz`), and a [`Window`] adds ghost planes on both sides for interpolation.
//!
//! The inverse transform runs [`fft::plane_xy`] on every owned kz-plane, a transpose
//! (`all_to_all`) to x-planes, and [`fft::z_inverse_line`] on every (ix, iy) line: the line
//! transforms of [`fft::c2r`] on the same input, so the real field is **bit-identical** to the
//! one-rank grid for any number of ranks (tested on thread ranks). Complex values travel as two
//! f64 words.
//!
//! Memory per rank: during the transpose the owned planes and the words sent, then the words
//! received and the lines; about 2/ranks of a complex grid, then 1/ranks of a real one.

use super::fft::{self, nh, C64};
use super::field::Grid;
use crate::parallel::{equal_shares, Comm};
use rayon::prelude::*;
use realfft::RealFftPlanner;
use std::ops::Range;

/// How an n³ grid is shared among the ranks of a communicator.
#[derive(Debug, Clone, PartialEq)]
pub struct Slabs {
    n: usize,
    /// First kz-plane of the half spectrum of every rank, then nh(n).
    zs: Vec<usize>,
    /// First x-plane of the real field of every rank, then n.
    xs: Vec<usize>,
    rank: usize,
}

impl Slabs {
    /// Equal shares of the planes of an `n`³ grid over the ranks of `comm`.
    pub fn new(n: usize, comm: &dyn Comm) -> Self {
        let ranks = comm.size();
        Slabs { n, zs: equal_shares(nh(n), ranks), xs: equal_shares(n, ranks), rank: comm.rank() }
    }

    /// This rank's kz-planes of the half spectrum.
    pub fn z_range(&self) -> Range<usize> {
        self.zs[self.rank]..self.zs[self.rank + 1]
    }

    /// This rank's x-planes of the real field.
    pub fn x_range(&self) -> Range<usize> {
        self.xs[self.rank]..self.xs[self.rank + 1]
    }

    /// The rank holding real x-plane `ix`.
    pub fn owner_of_plane(&self, ix: usize) -> usize {
        self.xs.partition_point(|&b| b <= ix) - 1
    }

    /// This rank's kz-planes of the half spectrum whose coefficient of mode m is `f(m)`.
    pub fn spectrum(&self, grid: &Grid, f: impl Fn([i64; 3]) -> C64 + Sync) -> Vec<C64> {
        let n = self.n;
        let z0 = self.zs[self.rank];
        let mut out = vec![C64::new(0.0, 0.0); self.z_range().len() * n * n];
        out.par_chunks_mut(n * n).enumerate().for_each(|(l, plane)| {
            for ix in 0..n {
                for iy in 0..n {
                    plane[ix * n + iy] = f(grid.mode(ix, iy, z0 + l));
                }
            }
        });
        out
    }

    /// Σ over every half-spectrum mode of `f(mode, weight in the full k sum, coefficient)`
    /// (collective): each kz-plane summed in (ix, iy) order, the plane sums added in kz order,
    /// so the result does not depend on the number of ranks.
    pub fn sum_modes(
        &self,
        comm: &dyn Comm,
        grid: &Grid,
        spec: &[C64],
        f: impl Fn([i64; 3], f64, C64) -> f64 + Sync,
    ) -> f64 {
        let (n, z0) = (self.n, self.zs[self.rank]);
        let mine: Vec<f64> = spec
            .par_chunks(n * n)
            .enumerate()
            .map(|(l, plane)| {
                let iz = z0 + l;
                let mut s = 0.0;
                for ix in 0..n {
                    for iy in 0..n {
                        s += f(grid.mode(ix, iy, iz), grid.weight(iz), plane[ix * n + iy]);
                    }
                }
                s
            })
            .collect();
        comm.all_gather(&mine).iter().sum()
    }

    /// The real field f(x) = Σ_k f_k e^{ik·x} of a half spectrum (this rank's planes, consumed):
    /// this rank's x-planes (collective).
    pub fn to_real(&self, comm: &dyn Comm, mut spec: Vec<C64>) -> Vec<f64> {
        let (n, nhz) = (self.n, nh(self.n));
        let fft = fft::complex_plan(n, true);
        spec.par_chunks_mut(n * n)
            .for_each_init(Vec::new, |scratch, plane| fft::plane_xy(plane, n, fft.as_ref(), scratch));
        // to rank q: (ix in its x-planes, iy, my kz-planes) as (re, im) words
        let zr = self.z_range();
        let send: Vec<Vec<f64>> = (0..self.xs.len() - 1)
            .map(|q| {
                let mut w = Vec::with_capacity((self.xs[q + 1] - self.xs[q]) * n * zr.len() * 2);
                for ix in self.xs[q]..self.xs[q + 1] {
                    for iy in 0..n {
                        for l in 0..zr.len() {
                            let c = spec[(l * n + ix) * n + iy];
                            w.extend([c.re, c.im]);
                        }
                    }
                }
                w
            })
            .collect();
        drop(spec);
        let planes = self.x_range().len();
        let got = comm.all_to_all_owned(send);
        // per owned x-plane, its n lines of nh coefficients (freed plane by plane below)
        let mut lines = vec![vec![C64::new(0.0, 0.0); n * nhz]; planes];
        for (p, words) in got.into_iter().enumerate() {
            let (z0, nz) = (self.zs[p], self.zs[p + 1] - self.zs[p]);
            for (j, line) in lines.iter_mut().flat_map(|pl| pl.chunks_mut(nhz)).enumerate() {
                for l in 0..nz {
                    let k = 2 * (j * nz + l);
                    line[z0 + l] = C64::new(words[k], words[k + 1]);
                }
            }
        }
        let zfft = RealFftPlanner::<f64>::new().plan_fft_inverse(n);
        let mut real = Vec::with_capacity(planes * n * n);
        for mut pl in lines {
            let start = real.len();
            real.resize(start + n * n, 0.0);
            real[start..]
                .par_chunks_mut(n)
                .zip(pl.par_chunks_mut(nhz))
                .for_each_init(Vec::new, |scratch, (o, inp)| fft::z_inverse_line(inp, o, zfft.as_ref(), scratch));
        }
        real
    }

    /// The x-planes a window of `ghost` planes each side around rank q's slab covers, in
    /// window order (all n from plane 0 when that reaches round the box).
    fn window_planes(&self, q: usize, ghost: usize) -> (usize, usize) {
        let n = self.n;
        let own = self.xs[q + 1] - self.xs[q];
        if own + 2 * ghost >= n {
            (0, n)
        } else {
            ((self.xs[q] + n - ghost) % n, own + 2 * ghost)
        }
    }

    /// This rank's x-planes `own` (from [`Slabs::to_real`]) with `ghost` planes each side
    /// fetched from their owners (collective; only the ghost planes travel). The window is made
    /// in `own`'s buffer (grown, its planes moved up past the lower ghosts), so the slab is not
    /// held twice.
    pub fn window(&self, comm: &dyn Comm, mut own: Vec<f64>, ghost: usize) -> Window {
        let (n, plane) = (self.n, self.n * self.n);
        let mine = self.x_range();
        let (first, count) = self.window_planes(self.rank, ghost);
        if count == mine.len() && first == mine.start {
            return Window { n, first, planes: count, data: own };
        }
        let send: Vec<Vec<f64>> = (0..self.xs.len() - 1)
            .map(|q| {
                let (f, c) = self.window_planes(q, ghost);
                let mut w = Vec::new();
                if q != self.rank {
                    for g in (0..c).map(|l| (f + l) % n).filter(|g| mine.contains(g)) {
                        let l = g - mine.start;
                        w.extend_from_slice(&own[l * plane..(l + 1) * plane]);
                    }
                }
                w
            })
            .collect();
        let got = comm.all_to_all_owned(send);
        // the own planes are consecutive in the window (window_planes), from plane `below`
        let below = (mine.start + n - first) % n;
        let own_len = own.len();
        own.reserve_exact(count * plane - own_len);
        own.resize(count * plane, 0.0);
        own.copy_within(0..own_len, below * plane);
        let mut cursor = vec![0usize; got.len()];
        for l in (0..count).filter(|l| !mine.contains(&((first + l) % n))) {
            let p = self.owner_of_plane((first + l) % n);
            own[l * plane..(l + 1) * plane].copy_from_slice(&got[p][cursor[p]..cursor[p] + plane]);
            cursor[p] += plane;
        }
        Window { n, first, planes: count, data: own }
    }
}

/// Consecutive x-planes (mod n) of a real n³ field: a rank's slab with its ghost planes.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    n: usize,
    first: usize,
    planes: usize,
    data: Vec<f64>,
}

impl Window {
    /// A whole grid (layout `[(ix·n + iy)·n + iz]`) as a window of all its planes.
    pub fn whole(data: Vec<f64>, n: usize) -> Self {
        assert_eq!(data.len(), n * n * n, "a whole grid has n³ values");
        Window { n, first: 0, planes: n, data }
    }

    /// The value at node (ix, iy, iz); panics when plane ix is outside the window (a sample
    /// this rank should not have taken).
    pub fn value(&self, ix: usize, iy: usize, iz: usize) -> f64 {
        let n = self.n;
        let l = (ix + n - self.first) % n;
        assert!(l < self.planes, "x-plane {ix} is outside this rank's window of the grid");
        self.data[(l * n + iy) * n + iz]
    }

    /// Periodic CIC interpolation at `x` (as [`super::field::sample_cic`]).
    pub fn sample(&self, grid: &Grid, x: [f64; 3]) -> f64 {
        super::field::cic(grid, x, |ix, iy, iz| self.value(ix, iy, iz))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ic::field;
    use crate::parallel::local::run_local;

    /// A Gaussian spectrum's real field on 1–4 ranks (n = 12 and the odd 10 planes of nh for
    /// n = 18): every window node bit-identical to the one-rank grid of `field::to_real`.
    #[test]
    fn slab_fields_are_the_one_rank_grid_bit_for_bit() {
        for n in [12usize, 18] {
            let grid = Grid::new(n, 7.0);
            let p = |k: f64| k.powf(-1.5);
            let whole = field::to_real(field::gaussian_scalar_spectrum(&grid, 5, p, 0.0, f64::INFINITY), &grid);
            for ranks in 1..=4 {
                let diffs = run_local(ranks, |comm| {
                    let s = Slabs::new(n, comm);
                    let spec = s.spectrum(&grid, |m| field::scalar_mode(&grid, 5, &p, 0.0, f64::INFINITY, m));
                    let w = s.window(comm, s.to_real(comm, spec), 2);
                    let (first, count) = s.window_planes(comm.rank(), 2);
                    let mut bad = 0;
                    for ix in (0..count).map(|l| (first + l) % n) {
                        for iy in 0..n {
                            for iz in 0..n {
                                bad += usize::from(
                                    w.value(ix, iy, iz).to_bits() != whole[(ix * n + iy) * n + iz].to_bits(),
                                );
                            }
                        }
                    }
                    bad
                });
                assert_eq!(diffs, vec![0; ranks], "n = {n}, {ranks} ranks");
            }
        }
    }

    #[test]
    fn mode_sums_do_not_depend_on_the_rank_count() {
        let grid = Grid::new(12, 3.0);
        let p = |k: f64| k.powf(-2.0);
        let sums: Vec<u64> = (1..=3)
            .map(|ranks| {
                run_local(ranks, |comm| {
                    let s = Slabs::new(12, comm);
                    let spec = s.spectrum(&grid, |m| field::scalar_mode(&grid, 9, &p, 0.0, f64::INFINITY, m));
                    s.sum_modes(comm, &grid, &spec, |_, w, c| w * c.norm_sqr()).to_bits()
                })[0]
            })
            .collect();
        assert!(sums.iter().all(|&s| s == sums[0]), "{sums:?}");
        // and it is Σ|f_k|² over the full k sum = the mean square of the real field
        let whole = field::to_real(field::gaussian_scalar_spectrum(&grid, 9, p, 0.0, f64::INFINITY), &grid);
        let ms = whole.iter().map(|v| v * v).sum::<f64>() / whole.len() as f64;
        assert!((f64::from_bits(sums[0]) - ms).abs() < 1e-12 * ms, "{} vs {ms}", f64::from_bits(sums[0]));
    }

    #[test]
    #[should_panic(expected = "outside this rank's window")]
    fn a_sample_outside_the_window_is_refused() {
        // planes 15, 0, 1, …, 8 of a 16³ grid (rank 0 of 2 with one ghost plane)
        let w = Window { n: 16, first: 15, planes: 10, data: vec![0.0; 10 * 256] };
        assert_eq!(w.value(15, 3, 4), 0.0);
        assert_eq!(w.value(8, 3, 4), 0.0);
        w.value(12, 0, 0);
    }
}
