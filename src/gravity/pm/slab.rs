//! The PM mesh of [`PmMesh`] shared out over the ranks in slabs of x-planes (issue 13, stage 2),
//! so that a rank's mesh memory falls with the number of ranks.
//!
//! Rank r holds the x-planes `xs[r]..xs[r + 1]` of the density and the potential (equal shares;
//! a rank may hold none when there are more ranks than planes). A solve:
//! 1. **Assignment.** Each rank sends every particle, with its one-rank index, to the owners of
//!    the one or two x-planes of its CIC stencil. An owner assigns what it received in index
//!    order, so every cell adds its contributions in the order one rank would.
//! 2. **z and y.** The r2c along z and the complex FFT along y run on the owned planes, line by
//!    line as on one rank.
//! 3. **x.** A transpose (`all_to_all`) gives each rank whole x-columns for its share of y-rows
//!    (`ys`): there come the FFT along x, the Green's function, the inverse along x, and the
//!    transpose back; then the inverse along y and z.
//! 4. **Ghosts.** Interpolating at a point of plane i reads planes i − 2 … i + 3 (the CIC stencil
//!    and the four-point differences), so each rank fetches the 2 planes below and the 3 above its
//!    slab from their owners.
//!
//! Interpolation sends each target to the owner of its lower CIC plane, which returns its
//! acceleration and potential. Every FFT line sees the input it would see on one rank and every
//! cell the same sums, so the potential and the interpolated forces are **bit-identical** to
//! [`PmMesh`]'s for any number of ranks (tested on thread ranks). Complex values travel as one
//! word holding their two f32 bit patterns; positions and masses as f64 words.
//!
//! Memory: at most two slab-sized buffers are alive at once during a transpose (the words sent
//! and those received, or those received and the columns), ~2/ranks of one mesh per rank, plus
//! the potential with its 5 ghost planes.
//!
//! A run cut among ranks solves its TreePM long range here (`gravity::treepm::dist`).

use super::{cell, PmMesh};
use crate::parallel::{equal_shares, Comm, Pack};
use rayon::prelude::*;
use realfft::num_complex::Complex;

/// Planes below and above a slab that its interpolation reads.
const BELOW: usize = 2;
const ABOVE: usize = 3;

/// A [`PmMesh`] distributed in x-slabs over the ranks of a communicator.
#[derive(Debug)]
pub struct SlabPm {
    mesh: PmMesh,
    /// First x-plane of every rank's slab, then n.
    xs: Vec<usize>,
    /// First y-row of every rank's share of the x-columns, then n.
    ys: Vec<usize>,
    /// This rank's potential on the planes `xs[me] − 2 … xs[me + 1] + 2` (mod n), padded lines
    /// of n + 2 reals as in [`PmMesh`]; empty before a solve or when the slab is empty.
    phi: Vec<f32>,
    rank: usize,
}

/// The rank whose share `bounds[r]..bounds[r + 1]` holds index `i`.
fn owner(bounds: &[usize], i: usize) -> usize {
    bounds.partition_point(|&b| b <= i) - 1
}

/// One complex number as one word (re, im bit patterns).
fn c2w(c: Complex<f32>) -> f64 {
    f64::from_bits((u64::from(c.re.to_bits()) << 32) | u64::from(c.im.to_bits()))
}

fn w2c(w: f64) -> Complex<f32> {
    let b = w.to_bits();
    Complex::new(f32::from_bits((b >> 32) as u32), f32::from_bits(b as u32))
}

impl SlabPm {
    /// `mesh` (its size, box, split and Green's function) shared out over the ranks of `comm`.
    pub fn new(mesh: PmMesh, comm: &dyn Comm) -> Self {
        let (n, ranks) = (mesh.n, comm.size());
        SlabPm { xs: equal_shares(n, ranks), ys: equal_shares(n, ranks), mesh, phi: Vec::new(), rank: comm.rank() }
    }

    /// The mesh's size, box and constants.
    pub fn mesh(&self) -> &PmMesh {
        &self.mesh
    }

    /// Number of x-planes this rank holds.
    pub fn planes(&self) -> usize {
        self.xs[self.rank + 1] - self.xs[self.rank]
    }

    /// This rank's potential of the last solve with its ghost planes, as little-endian f32
    /// bytes (empty before a solve): what a checkpoint keeps for an exact restart on as many
    /// ranks.
    pub fn potential_bytes(&self) -> std::borrow::Cow<'_, [u8]> {
        super::le_bytes(&self.phi)
    }

    /// Replace this rank's potential by one saved with [`SlabPm::potential_bytes`] by the same
    /// rank of as many ranks (bit-exact).
    pub fn set_potential_bytes(&mut self, bytes: &[u8]) -> Result<(), String> {
        let len = self.window(self.rank).count() * self.mesh.n * (self.mesh.n + 2) * 4;
        if !bytes.is_empty() && bytes.len() != len {
            return Err(format!(
                "this rank's slab of the PM potential has {} bytes, its {} planes of the {}³ mesh with their \
                 ghosts need {len}",
                bytes.len(),
                self.planes(),
                self.mesh.n
            ));
        }
        self.phi = super::from_le_bytes(bytes);
        Ok(())
    }

    /// Solve for the long-range potential from every rank's particles (collective). `order`
    /// holds each particle's index in the one-rank set (unique over all ranks): it fixes the
    /// order of the CIC sums.
    pub fn solve(&mut self, comm: &dyn Comm, pos: &[[f64; 3]], mass: &[f64], order: &[u64]) {
        let (n, nz) = (self.mesh.n, self.mesh.n / 2 + 1);
        let mut buf = self.assign(comm, pos, mass, order);
        self.mesh.forward_z(&mut buf);
        self.mesh.y_pass(bytemuck::cast_slice_mut(&mut buf), false);
        let mut cols = self.to_columns(comm, buf);
        let y0 = self.ys[self.rank];
        cols.par_chunks_mut(n).enumerate().for_each_init(Vec::new, |scr, (c, col)| {
            let (iy, iz) = (y0 + c / nz, c % nz);
            self.mesh.x_line(col, scr, false);
            for (ix, v) in col.iter_mut().enumerate() {
                *v *= self.mesh.green_row(ix, iy)[iz];
            }
            self.mesh.x_line(col, scr, true);
        });
        let mut buf = self.to_planes(comm, cols);
        self.mesh.y_pass(bytemuck::cast_slice_mut(&mut buf), true);
        self.mesh.inverse_z(&mut buf);
        self.phi = self.with_ghosts(comm, buf);
    }

    /// Step 1: the owned planes' density, from the particles every rank sent here.
    fn assign(&self, comm: &dyn Comm, pos: &[[f64; 3]], mass: &[f64], order: &[u64]) -> Vec<f32> {
        let n = self.mesh.n;
        let inv_dx = n as f64 / self.mesh.box_size; // as PmMesh::assign_planes
        let mut send = vec![Vec::new(); comm.size()];
        for ((x, &m), &key) in pos.iter().zip(mass).zip(order) {
            let (i, _) = cell(x[0], inv_dx, n);
            let (o1, o2) = (owner(&self.xs, i), owner(&self.xs, (i + 1) % n));
            for o in [Some(o1), (o2 != o1).then_some(o2)].into_iter().flatten() {
                key.pack(&mut send[o]);
                x.pack(&mut send[o]);
                m.pack(&mut send[o]);
            }
        }
        let got = comm.all_to_all(&send);
        drop(send);
        let mut recv: Vec<(u64, [f64; 3], f64)> = Vec::new();
        for words in &got {
            let mut w = &words[..];
            while !w.is_empty() {
                recv.push((u64::unpack(&mut w), <[f64; 3]>::unpack(&mut w), f64::unpack(&mut w)));
            }
        }
        drop(got);
        recv.sort_unstable_by_key(|r| r.0);
        let planes = self.xs[self.rank]..self.xs[self.rank + 1];
        let mut buf = vec![0.0; planes.len() * n * (n + 2)];
        self.mesh.assign_planes(recv.into_iter().map(|r| (r.1, r.2)), planes, &mut buf);
        buf
    }

    /// Step 3's transpose: this rank's x-slab (complex, plane-major) to its share of y-rows as
    /// x-columns, laid out `[(iy − y0) · nz + iz] · n + ix`.
    fn to_columns(&self, comm: &dyn Comm, buf: Vec<f32>) -> Vec<Complex<f32>> {
        let (n, nz, me) = (self.mesh.n, self.mesh.n / 2 + 1, self.rank);
        let spec: &[Complex<f32>] = bytemuck::cast_slice(&buf);
        let send: Vec<Vec<f64>> = (0..comm.size())
            .map(|r| {
                let rows = self.ys[r]..self.ys[r + 1];
                let plane_rows = spec.chunks_exact(n * nz).flat_map(|plane| &plane[rows.start * nz..rows.end * nz]);
                plane_rows.map(|&c| c2w(c)).collect()
            })
            .collect();
        drop(buf);
        let got = comm.all_to_all(&send);
        drop(send);
        let ny = self.ys[me + 1] - self.ys[me];
        let mut cols = vec![Complex::new(0.0, 0.0); ny * nz * n];
        for (r, words) in got.iter().enumerate() {
            // from rank r: its planes xs[r].., each with our rows y0.., each with nz modes
            for (k, &w) in words.iter().enumerate() {
                let (ix, rest) = (self.xs[r] + k / (ny * nz), k % (ny * nz));
                cols[rest * n + ix] = w2c(w);
            }
        }
        cols
    }

    /// The inverse of [`SlabPm::to_columns`]: back to this rank's x-slab of padded real lines.
    fn to_planes(&self, comm: &dyn Comm, cols: Vec<Complex<f32>>) -> Vec<f32> {
        let (n, nz, me) = (self.mesh.n, self.mesh.n / 2 + 1, self.rank);
        let ny = self.ys[me + 1] - self.ys[me];
        let send: Vec<Vec<f64>> = (0..comm.size())
            .map(|r| {
                let (x0, x1) = (self.xs[r], self.xs[r + 1]);
                (x0..x1)
                    .flat_map(|ix| (0..ny * nz).map(move |rest| (ix, rest)))
                    .map(|(ix, rest)| c2w(cols[rest * n + ix]))
                    .collect()
            })
            .collect();
        drop(cols);
        let got = comm.all_to_all(&send);
        drop(send);
        let nx = self.xs[me + 1] - self.xs[me];
        let mut buf = vec![0.0f32; nx * n * (n + 2)];
        let spec: &mut [Complex<f32>] = bytemuck::cast_slice_mut(&mut buf);
        for (r, words) in got.iter().enumerate() {
            // from rank r: our planes, each with its rows ys[r].., each with nz modes
            let (y0, nyr) = (self.ys[r], self.ys[r + 1] - self.ys[r]);
            for (k, &w) in words.iter().enumerate() {
                let (ixl, rest) = (k / (nyr * nz), k % (nyr * nz));
                spec[(ixl * n + y0) * nz + rest] = w2c(w);
            }
        }
        buf
    }

    /// Planes `xs[r] − 2 … xs[r + 1] + 2` (mod n) of rank r's interpolation window, in order.
    fn window(&self, r: usize) -> impl Iterator<Item = usize> + '_ {
        let (n, x0, len) = (self.mesh.n, self.xs[r], self.xs[r + 1] - self.xs[r]);
        let span = if len == 0 { 0 } else { len + BELOW + ABOVE };
        (0..span).map(move |t| (x0 + 2 * n + t - BELOW) % n)
    }

    /// Step 4: this rank's potential with its ghost planes, fetched from their owners.
    fn with_ghosts(&self, comm: &dyn Comm, own: Vec<f32>) -> Vec<f32> {
        let (me, x0, line) = (self.rank, self.xs[self.rank], self.mesh.n * (self.mesh.n + 2));
        let plane_words = |q: usize| own[(q - x0) * line..][..line].chunks_exact(2).map(|p| pair_word(p[0], p[1]));
        let send: Vec<Vec<f64>> = (0..comm.size())
            .map(|r| {
                let mine = |q: &usize| r != me && owner(&self.xs, *q) == me;
                self.window(r).filter(mine).flat_map(plane_words).collect()
            })
            .collect();
        let got = comm.all_to_all(&send);
        drop(send);
        let mut next = vec![0usize; comm.size()];
        let mut phi = Vec::with_capacity(self.window(me).count() * line);
        for q in self.window(me) {
            let o = owner(&self.xs, q);
            if o == me {
                phi.extend_from_slice(&own[(q - x0) * line..][..line]);
            } else {
                let words = &got[o][next[o]..next[o] + line / 2];
                next[o] += line / 2;
                phi.extend(words.iter().flat_map(|&w| word_pair(w)));
            }
        }
        phi
    }

    /// Long-range acceleration and potential at each of this rank's points `x` from the last
    /// [`SlabPm::solve`] (collective): each point is evaluated by the owner of its plane.
    pub fn interpolate(&self, comm: &dyn Comm, x: &[[f64; 3]]) -> Vec<([f64; 3], f64)> {
        let n = self.mesh.n;
        let inv_dx = 1.0 / (self.mesh.box_size / n as f64); // as PmMesh::interpolate_with
        let dest: Vec<usize> = x.iter().map(|p| owner(&self.xs, cell(p[0], inv_dx, n).0)).collect();
        let mut send = vec![Vec::new(); comm.size()];
        for (p, &d) in x.iter().zip(&dest) {
            p.pack(&mut send[d]);
        }
        let got = comm.all_to_all(&send);
        let x0 = self.xs[self.rank];
        let (phi, line) = (&self.phi, n * (n + 2));
        let at = |a: usize, b: usize, c: usize| f64::from(phi[((a + 2 * n + BELOW - x0) % n) * line + b * (n + 2) + c]);
        let back: Vec<Vec<f64>> = got
            .par_iter()
            .map(|words| {
                let mut out = Vec::with_capacity(4 * words.len() / 3);
                for p in words.chunks_exact(3) {
                    let (a, f) = self.mesh.interpolate_with([p[0], p[1], p[2]], at);
                    out.extend([a[0], a[1], a[2], f]);
                }
                out
            })
            .collect();
        let got = comm.all_to_all(&back);
        let mut next = vec![0usize; comm.size()];
        dest.iter()
            .map(|&d| {
                let r = &got[d][next[d]..next[d] + 4];
                next[d] += 4;
                ([r[0], r[1], r[2]], r[3])
            })
            .collect()
    }
}

/// Check the slab mesh on this world against the one-rank mesh (`frozenflux selfcheck`): the
/// clustered periodic sample of `n` particles (seed `seed`) on a `mesh`³ mesh, every rank holding
/// a scattered share; every rank also solves the whole mesh for the comparison. Returns a report,
/// or how many forces differed. Collective.
pub fn selfcheck(comm: &dyn Comm, n: usize, mesh: usize, seed: u64) -> Result<String, String> {
    let all = crate::gravity::samples::clustered_box(n, seed);
    let rs = 1.25 / mesh as f64;
    let mut one = PmMesh::new(mesh, 1.0, rs, 1.0);
    one.solve(&all.pos, &all.mass);
    let mine: Vec<usize> = (0..all.len()).filter(|k| (k * 7 + k / 5) % comm.size() == comm.rank()).collect();
    let mut slab = SlabPm::new(PmMesh::new(mesh, 1.0, rs, 1.0), comm);
    let pos: Vec<[f64; 3]> = mine.iter().map(|&k| all.pos[k]).collect();
    let mass: Vec<f64> = mine.iter().map(|&k| all.mass[k]).collect();
    slab.solve(comm, &pos, &mass, &mine.iter().map(|&k| k as u64).collect::<Vec<_>>());
    let got = slab.interpolate(comm, &pos);
    let mut bad = [mine.iter().zip(&got).filter(|(&k, r)| **r != one.interpolate(all.pos[k])).count() as f64];
    comm.all_reduce(&mut bad, crate::parallel::Reduce::Sum);
    let mut planes = [slab.planes() as f64];
    comm.all_reduce(&mut planes, crate::parallel::Reduce::Max);
    let what = format!("PM mesh {mesh}³ in slabs, clustered box of {n} particles on {} ranks", comm.size());
    if bad[0] == 0.0 {
        Ok(format!(
            "{what}: long-range forces and potentials bit-identical to the one-rank mesh; largest slab {} planes",
            planes[0]
        ))
    } else {
        Err(format!("{what}: {} particles differ from the one-rank mesh", bad[0]))
    }
}

/// Two f32 values as one word.
fn pair_word(a: f32, b: f32) -> f64 {
    c2w(Complex::new(a, b))
}

fn word_pair(w: f64) -> [f32; 2] {
    let c = w2c(w);
    [c.re, c.im]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::parallel::local::run_local;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Half uniform, half in two tight clumps (one across the box's corner), plus points on the
    /// box's faces; unequal masses.
    fn sample(count: usize) -> (Vec<[f64; 3]>, Vec<f64>) {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut pos: Vec<[f64; 3]> = (0..count)
            .map(|k| match k % 4 {
                0 | 1 => std::array::from_fn(|_| rng.random::<f64>()),
                2 => std::array::from_fn(|_| 0.3 + 0.02 * rng.random::<f64>()),
                _ => std::array::from_fn(|_| (0.03 * (rng.random::<f64>() - 0.5)).rem_euclid(1.0)),
            })
            .collect();
        pos.extend([[0.0, 0.0, 0.0], [0.5, 0.0, 0.999_999], [0.999_999_9, 0.25, 0.5]]);
        let mass = (0..pos.len()).map(|_| 0.5 + rng.random::<f64>()).collect();
        (pos, mass)
    }

    #[test]
    fn slabs_give_the_one_rank_mesh_bit_for_bit() {
        let (pos, mass) = sample(1200);
        let queries: Vec<[f64; 3]> = (0..300)
            .map(|q| {
                let f = |a: f64| (q as f64 * a).fract();
                [f(0.618_033_988_7), f(0.414_213_56), f(0.732_050_8)]
            })
            .collect();
        // (mesh, ranks): slabs of several planes; slabs thinner than the ghost window, so ghosts
        // come from several ranks and windows wrap around the box; more ranks than planes
        for (n, ranks) in [(16, 1), (16, 2), (16, 3), (8, 4), (8, 5), (8, 10)] {
            let (rs, g) = (1.25 / n as f64, 1.0);
            let mut one = PmMesh::new(n, 1.0, rs, g);
            one.solve(&pos, &mass);
            let want: Vec<_> = pos.iter().chain(&queries).map(|&x| one.interpolate(x)).collect();
            let got = run_local(ranks, |comm| {
                // a scattered share of particles and queries per rank
                let mine = |k: &usize| (k * 7 + k / 5) % comm.size() == comm.rank();
                let ks: Vec<usize> = (0..pos.len()).filter(mine).collect();
                let qs: Vec<usize> = (0..queries.len()).filter(mine).collect();
                let mut slab = SlabPm::new(PmMesh::new(n, 1.0, rs, g), comm);
                let p: Vec<[f64; 3]> = ks.iter().map(|&k| pos[k]).collect();
                let m: Vec<f64> = ks.iter().map(|&k| mass[k]).collect();
                let order: Vec<u64> = ks.iter().map(|&k| k as u64).collect();
                slab.solve(comm, &p, &m, &order);
                let at: Vec<[f64; 3]> = p.iter().copied().chain(qs.iter().map(|&q| queries[q])).collect();
                let res = slab.interpolate(comm, &at);
                let idx: Vec<usize> = ks.iter().copied().chain(qs.iter().map(|&q| pos.len() + q)).collect();
                idx.into_iter().zip(res).collect::<Vec<_>>()
            });
            let mut seen = 0;
            for (k, r) in got.into_iter().flatten() {
                assert!(r == want[k], "n {n}, {ranks} ranks, point {k}: {r:?} vs {:?}", want[k]);
                seen += 1;
            }
            assert_eq!(seen, want.len());
        }
    }
}
