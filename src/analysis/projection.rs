//! SPH line-of-sight projection and slices onto square pixel grids.
//!
//! **Projection.** A line-of-sight integral `∫ A dl` of an SPH field `A(r) = Σ_j (m_j/ρ_j) A_j W(r−r_j, h_j)`
//! is `Σ_j q_j F(R_j, h_j)` with `q_j = m_j A_j / ρ_j` and `F` the column-integrated kernel
//! ([`super::kernel::column`]). Each particle's `F` is integrated over every pixel it touches by
//! sampling it on a sub-pixel grid of spacing `≤ h/4` (so pixels much larger than `h` receive the
//! right fraction and none is skipped), and the weights are normalised by their sum over the
//! particle's whole footprint (including the part outside the map). Hence every particle whose
//! footprint lies inside the map deposits exactly `q_j`: `Σ_pixels map·A_pix = Σ_j q_j` to
//! round-off, independently of the pixel size. A particle too small to hit any sub-pixel centre
//! (only possible when pixel/h exceeds 4·`MAX_SUB`) is put whole into its pixel.
//!
//! **Slices** evaluate eq. (4) at the pixel centres of a plane through the map centre.
//!
//! The projection is parallel over a fixed number of particle chunks (each into its own map, the
//! maps summed in order); slices are parallel over pixel rows, each pixel summing its particles in
//! index order. Both are bit-identical for any thread count.

use super::kernel;
use rayon::prelude::*;

/// Largest number of sub-samples per pixel side.
const MAX_SUB: usize = 128;

/// A square map: line-of-sight axis, centre, width and pixel count (lengths in the particles' units).
///
/// The map axes `(u, v)` are the two other coordinates in cyclic order — for `axis = 2` (z):
/// `u = x`, `v = y`; for x: `u = y`, `v = z`; for y: `u = z`, `v = x` — so `u × v` points along
/// the line of sight, towards the observer (who sits at +∞ on that axis).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MapGeometry {
    /// Line-of-sight axis 0, 1, 2 (x, y, z).
    pub axis: usize,
    /// Map centre (3D; the line-of-sight coordinate is the slice plane / depth centre).
    pub center: [f64; 3],
    /// Side length of the map.
    pub width: f64,
    /// Pixels per side.
    pub pixels: usize,
    /// Only particles with |x_axis − centre_axis| ≤ depth/2 are projected (`None`: all).
    pub depth: Option<f64>,
}

impl MapGeometry {
    /// Map along `axis` centred on `center`, `width` wide, `pixels` per side, full depth.
    pub fn new(axis: usize, center: [f64; 3], width: f64, pixels: usize) -> Self {
        Self { axis, center, width, pixels, depth: None }
    }
    /// In-map axes (u, v).
    pub fn uv(&self) -> (usize, usize) {
        ((self.axis + 1) % 3, (self.axis + 2) % 3)
    }
    /// Pixel side length.
    pub fn pixel_size(&self) -> f64 {
        self.width / self.pixels as f64
    }
    /// Lower-left corner (u0, v0) of the map.
    pub fn origin(&self) -> (f64, f64) {
        let (u, v) = self.uv();
        (self.center[u] - 0.5 * self.width, self.center[v] - 0.5 * self.width)
    }
    /// Centre (u, v) of pixel (i, j).
    pub fn pixel_center(&self, i: usize, j: usize) -> (f64, f64) {
        let (u0, v0) = self.origin();
        let d = self.pixel_size();
        (u0 + (i as f64 + 0.5) * d, v0 + (j as f64 + 0.5) * d)
    }
    /// Distance of pixel (i, j)'s centre from the map centre.
    pub fn pixel_radius(&self, i: usize, j: usize) -> f64 {
        let (u, v) = self.uv();
        let (pu, pv) = self.pixel_center(i, j);
        ((pu - self.center[u]).powi(2) + (pv - self.center[v]).powi(2)).sqrt()
    }
    /// Check the geometry is usable.
    pub fn validate(&self) -> Result<(), String> {
        if self.axis > 2 {
            return Err(format!("axis {} is not 0, 1 or 2", self.axis));
        }
        if !(self.width > 0.0 && self.width.is_finite()) {
            return Err(format!("map width {} must be finite and > 0", self.width));
        }
        if self.pixels == 0 {
            return Err("a map needs at least one pixel".into());
        }
        if self.center.iter().any(|c| !c.is_finite()) {
            return Err(format!("map centre {:?} is not finite", self.center));
        }
        Ok(())
    }
}

/// A map: geometry plus `pixels²` values, row-major with `v` (row `j`) slow and `u` (column `i`) fast.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// Geometry.
    pub geom: MapGeometry,
    /// Pixel values, index `j * pixels + i`.
    pub data: Vec<f64>,
}

impl Map {
    /// Value at pixel (i, j).
    pub fn at(&self, i: usize, j: usize) -> f64 {
        self.data[j * self.geom.pixels + i]
    }
    /// Sum of all pixel values times the pixel area.
    pub fn integral(&self) -> f64 {
        let d = self.geom.pixel_size();
        self.data.iter().sum::<f64>() * d * d
    }
    /// Largest value.
    pub fn max(&self) -> f64 {
        self.data.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
    }
}

/// For each pixel row, the indices (ascending) of the items whose v-extent `[v−r, v+r]` touches it.
fn rows_touched(geom: &MapGeometry, items: &[(usize, f64, f64, f64)]) -> Vec<Vec<u32>> {
    let n = geom.pixels;
    let (_, v0) = geom.origin();
    let d = geom.pixel_size();
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, &(_, _, v, r)) in items.iter().enumerate() {
        let lo = ((v - r - v0) / d).floor();
        let hi = ((v + r - v0) / d).floor();
        if hi < 0.0 || lo >= n as f64 {
            continue;
        }
        let lo = lo.max(0.0) as usize;
        let hi = (hi as usize).min(n - 1);
        for row in rows.iter_mut().take(hi + 1).skip(lo) {
            row.push(k as u32);
        }
    }
    rows
}

/// Sub-sampling of one particle: sub-cell size and sub-cells per pixel.
fn subgrid(d: f64, h: f64) -> (f64, usize) {
    let nsub = ((d / (0.25 * h)).ceil() as usize).clamp(1, MAX_SUB);
    (d / nsub as f64, nsub)
}

/// Footprint weights of one particle on an `n`×`n` map: column-kernel samples summed per pixel of
/// its bounding box (`scratch`, row-major, width returned) and their total. Returns (first pixel
/// i, first pixel j, box width, total weight).
///
/// A footprint that reaches beyond the map is sampled only where it overlaps the map (a void
/// particle's 2h can span hundreds of map widths: sampling all of it cost O((h/d)²) per
/// particle), and its total is then the analytic one, Σ f ≈ h²/s² (the column kernel integrates
/// to 1 over the plane; s ≤ h/4 by [`subgrid`], where the midpoint sum agrees to well below 1%).
/// A footprint inside the map keeps the exact discrete total, so the projected mass is conserved.
#[allow(clippy::too_many_arguments)]
fn footprint(
    u: f64,
    v: f64,
    h: f64,
    u0: f64,
    v0: f64,
    d: f64,
    n: usize,
    scratch: &mut Vec<f64>,
) -> (i64, i64, usize, f64) {
    let (s, nsub) = subgrid(d, h);
    let ns = nsub as i64;
    let inv_h2 = 1.0 / (h * h);
    let r2max = 4.0 * h * h;
    let (klo, khi) = (((u - 2.0 * h - u0) / s).floor() as i64, ((u + 2.0 * h - u0) / s).floor() as i64);
    let (llo, lhi) = (((v - 2.0 * h - v0) / s).floor() as i64, ((v + 2.0 * h - v0) / s).floor() as i64);
    let last = (n as i64) * ns - 1;
    let clipped = klo < 0 || llo < 0 || khi > last || lhi > last;
    let (klo, khi, llo, lhi) = if clipped {
        if khi < 0 || lhi < 0 || klo > last || llo > last {
            return (0, 0, 0, 0.0);
        }
        (klo.max(0), khi.min(last), llo.max(0), lhi.min(last))
    } else {
        (klo, khi, llo, lhi)
    };
    let (pi0, pj0) = (klo.div_euclid(ns), llo.div_euclid(ns));
    let w = (khi.div_euclid(ns) - pi0 + 1) as usize;
    let hgt = (lhi.div_euclid(ns) - pj0 + 1) as usize;
    scratch.clear();
    scratch.resize(w * hgt, 0.0);
    let mut norm = 0.0;
    for l in llo..=lhi {
        let dv = v0 + (l as f64 + 0.5) * s - v;
        let dv2 = dv * dv;
        if dv2 >= r2max {
            continue;
        }
        // only the chord |du| < √(4h² − dv²) can be non-zero
        let half = (r2max - dv2).sqrt();
        let ka = (((u - half - u0) / s).floor() as i64).max(klo);
        let kb = (((u + half - u0) / s).floor() as i64).min(khi);
        if kb < ka {
            continue;
        }
        let row = (l.div_euclid(ns) - pj0) as usize * w;
        let mut pi = (ka.div_euclid(ns) - pi0) as usize;
        let mut sub = ka.rem_euclid(ns);
        let mut du = u0 + (ka as f64 + 0.5) * s - u;
        for _ in ka..=kb {
            let f = kernel::column((du * du + dv2) * inv_h2);
            norm += f;
            scratch[row + pi] += f;
            du += s;
            sub += 1;
            if sub == ns {
                sub = 0;
                pi += 1;
            }
        }
    }
    if clipped && norm > 0.0 {
        norm = h * h / (s * s);
    }
    (pi0, pj0, w, norm)
}

/// Project `q_j` (the particle's share `m_j A_j/ρ_j` of `∫A dl`) onto the map: pixel value
/// `Σ_j q_j w_ij / A_pix`, i.e. the line-of-sight integral of A. Particles with `h ≤ 0` are skipped.
///
/// Particles are split into a fixed number of chunks (set by the map size only), each deposited
/// into its own map, and the chunk maps are summed in order: deterministic for any thread count.
pub fn project(geom: &MapGeometry, pos: &[[f64; 3]], h: &[f64], q: &[f64]) -> Map {
    let n = geom.pixels;
    let (ua, va) = geom.uv();
    let (u0, v0) = geom.origin();
    let d = geom.pixel_size();
    let area = d * d;
    let items: Vec<usize> = (0..pos.len())
        .filter(|&j| h[j] > 0.0 && q[j] != 0.0)
        .filter(|&j| geom.depth.is_none_or(|dz| (pos[j][geom.axis] - geom.center[geom.axis]).abs() <= 0.5 * dz))
        .collect();
    let map_bytes = (n * n * 8).max(1);
    let chunks = (512 * 1024 * 1024 / map_bytes).clamp(1, 8);
    let chunk_len = items.len().div_ceil(chunks).max(1);
    let partial: Vec<Vec<f64>> = items
        .par_chunks(chunk_len)
        .map(|chunk| {
            let mut out = vec![0.0; n * n];
            let mut scratch = Vec::new();
            for &j in chunk {
                let (u, v) = (pos[j][ua], pos[j][va]);
                let (pi0, pj0, w, norm) = footprint(u, v, h[j], u0, v0, d, n, &mut scratch);
                if norm <= 0.0 {
                    // too small to hit a sample: all of it into its pixel
                    let (pi, pj) = (((u - u0) / d).floor(), ((v - v0) / d).floor());
                    if pi >= 0.0 && pj >= 0.0 && (pi as usize) < n && (pj as usize) < n {
                        out[pj as usize * n + pi as usize] += q[j] / area;
                    }
                    continue;
                }
                let c = q[j] / (norm * area);
                for (r, row) in scratch.chunks(w).enumerate() {
                    let pj = pj0 + r as i64;
                    if pj < 0 || pj >= n as i64 {
                        continue;
                    }
                    let base = pj as usize * n;
                    for (k, &f) in row.iter().enumerate() {
                        let pi = pi0 + k as i64;
                        if f != 0.0 && pi >= 0 && pi < n as i64 {
                            out[base + pi as usize] += c * f;
                        }
                    }
                }
            }
            out
        })
        .collect();
    let mut data = vec![0.0; n * n];
    data.par_chunks_mut(n.max(1)).enumerate().for_each(|(row, out)| {
        for part in &partial {
            for (o, p) in out.iter_mut().zip(&part[row * n..(row + 1) * n]) {
                *o += p;
            }
        }
    });
    Map { geom: *geom, data }
}

/// Slice through the plane `x_axis = center_axis`: the SPH interpolant eq. (4),
/// `A(r) = Σ_j (m_j/ρ_j) A_j W(|r − r_j|, h_j)`, at every pixel centre. `vol[j] = m_j/ρ_j`.
pub fn slice(geom: &MapGeometry, pos: &[[f64; 3]], h: &[f64], vol: &[f64], a: &[f64]) -> Map {
    let n = geom.pixels;
    let (ua, va) = geom.uv();
    let z0 = geom.center[geom.axis];
    let items: Vec<(usize, f64, f64, f64)> = (0..pos.len())
        .filter(|&j| h[j] > 0.0 && (pos[j][geom.axis] - z0).abs() < 2.0 * h[j])
        .map(|j| {
            let dz = pos[j][geom.axis] - z0;
            let r = (4.0 * h[j] * h[j] - dz * dz).max(0.0).sqrt();
            (j, pos[j][ua], pos[j][va], r)
        })
        .collect();
    let rows = rows_touched(geom, &items);
    let (u0, _) = geom.origin();
    let d = geom.pixel_size();
    let mut data = vec![0.0; n * n];
    data.par_chunks_mut(n).zip(rows.par_iter()).enumerate().for_each(|(row, (out, list))| {
        let (_, pv) = geom.pixel_center(0, row);
        for &k in list {
            let (j, u, v, r) = items[k as usize];
            let dz = pos[j][geom.axis] - z0;
            let hj = h[j];
            let ilo = ((u - r - u0) / d - 0.5).ceil().max(0.0) as usize;
            let ihi = ((u + r - u0) / d - 0.5).floor();
            if ihi < 0.0 {
                continue;
            }
            let ihi = (ihi as usize).min(n - 1);
            let c = vol[j] * a[j] / (hj * hj * hj);
            for (i, o) in out.iter_mut().enumerate().take(ihi + 1).skip(ilo) {
                let pu = u0 + (i as f64 + 0.5) * d;
                let rr = ((pu - u).powi(2) + (pv - v).powi(2) + dz * dz).sqrt();
                *o += c * kernel::w3(rr / hj);
            }
        }
    });
    Map { geom: *geom, data }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_particle_conserves_its_charge_at_any_pixel_size() {
        let pos = [[0.1234, -0.0567, 0.3]];
        for (h, npix) in [(0.05, 512), (0.05, 64), (0.05, 8), (0.05, 2), (1e-4, 16), (1e-9, 16)] {
            let g = MapGeometry::new(2, [0.0; 3], 2.0, npix);
            let m = project(&g, &pos, &[h], &[3.0]);
            let tot = m.integral();
            assert!((tot - 3.0).abs() < 1e-12, "h={h} npix={npix}: {tot}");
        }
    }

    /// A particle far bigger than the map (or straddling its edge) is sampled only on the map,
    /// with the analytic total: its pixels must match those of a map wide enough to hold its
    /// whole footprint (where the exact discrete total is used), pixel for pixel.
    #[test]
    fn clipped_footprint_matches_the_unclipped_one() {
        let pos = [[0.37, -0.21, 0.0]];
        for h in [0.3_f64, 2.0, 10.0] {
            let small = MapGeometry::new(2, [0.0; 3], 1.0, 32);
            // 2·2h + 1 rounded up to an odd multiple of the small map: pixel grids coincide
            let k = ((4.0 * h + 1.0).ceil() as usize) | 1;
            let big = MapGeometry::new(2, [0.0; 3], k as f64, 32 * k);
            let ms = project(&small, &pos, &[h], &[1.0]);
            let mb = project(&big, &pos, &[h], &[1.0]);
            let off = 32 * (k - 1) / 2;
            let mut worst: f64 = 0.0;
            for j in 0..32 {
                for i in 0..32 {
                    let (a, b) = (ms.at(i, j), mb.at(i + off, j + off));
                    worst = worst.max((a - b).abs() / b.abs().max(1e-300));
                }
            }
            assert!(worst < 2e-3, "h = {h}: worst relative pixel difference {worst:e}");
        }
    }

    #[test]
    fn slice_of_single_particle_is_the_kernel() {
        let pos = [[0.0, 0.0, 0.1]];
        let g = MapGeometry::new(2, [0.0; 3], 1.0, 5);
        let m = slice(&g, &pos, &[0.2], &[2.0], &[1.5]);
        let (pu, pv) = g.pixel_center(2, 2);
        let r = (pu * pu + pv * pv + 0.01).sqrt();
        let expect = 2.0 * 1.5 * kernel::w3(r / 0.2) / 0.008;
        assert!((m.at(2, 2) - expect).abs() < 1e-12 * expect);
    }
}
