//! Where a zoom goes (M-8: "regions chosen where clusters form"): a site of the parent box whose
//! linear density field forms, by the spherical-collapse criterion, a halo of the requested mass
//! by z_final, and whose Lagrangian sphere fits inside the high-resolution region with margin —
//! so that the final object is made of high-resolution particles only (clean by construction).
//!
//! **Calibration** (excursion set at a fixed position, Bond et al. 1991, with top-hat spherical
//! collapse). At a site x, δ_L(R; x) is the z = 0-normalised linear field averaged over a
//! top-hat sphere of comoving radius R, for radii R_1 < … < R_n. The halo that forms there by
//! z_f holds the mass inside the *largest* R with δ_L(R) ≥ δ_c / D(z_f), δ_c = 1.686: scanning
//! from large R down is the first up-crossing, so a site inside a bigger collapsing region gets
//! that region's mass (cloud-in-cloud). The collapsed sphere virialises at 18π² ≈ 178 times the
//! mean density; in Einstein–de Sitter that is 178 ρ_crit, close to M200's 200 ρ_crit, so the
//! predicted mass estimates M200 (for Ω_m < 1 it estimates the virial mass, somewhat above M200).
//!
//! **Selection.** Sites are the local maxima of δ_L at the Lagrangian radius R_t of the target
//! mass (the geometric mean of the requested range), refined to sub-cell positions by a
//! parabola through each axis. A site predicted in the range is kept only when it stays the
//! dominant object of its high-resolution sphere: no peak predicted at least as massive has a
//! Lagrangian sphere overlapping the site's (it would be swallowed), or holding more than half
//! the site's mass of the high-resolution sphere (a bigger neighbour, mostly of heavy boundary
//! particles, would then hold more high-resolution matter than the target). Of the rest the
//! one closest in ln M to R_t's mass is taken. With the range's upper end limited to a Lagrangian radius of
//! `lagrangian_margin` × r_high ([`check_target`]), the chosen object fits by construction; the
//! margin absorbs the non-sphericity of real Lagrangian regions (measured: docs/validation/ic.md).

use super::fft::C64;
use super::field::{self, Grid};
use std::f64::consts::PI;

/// Linear overdensity of top-hat spherical collapse at the collapse time (EdS value; within
/// 1 % for ΛCDM).
pub const DELTA_COLLAPSE: f64 = 1.686;

/// Comoving radius of the sphere holding mass `m` at mean density `rho_mean` (consistent units).
pub fn lagrangian_radius(m: f64, rho_mean: f64) -> f64 {
    (3.0 * m / (4.0 * PI * rho_mean)).cbrt()
}

/// Mass of a sphere of comoving radius `r` at mean density `rho_mean`.
pub fn lagrangian_mass(r: f64, rho_mean: f64) -> f64 {
    4.0 / 3.0 * PI * rho_mean * r * r * r
}

/// What the site must satisfy (masses M☉, lengths comoving Mpc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SiteRequest {
    /// Smallest predicted halo mass.
    pub m_min: f64,
    /// Largest predicted halo mass.
    pub m_max: f64,
    /// Mean matter density [M☉ / Mpc³].
    pub rho_mean: f64,
    /// Collapse threshold of the z = 0-normalised field: δ_c / D(z_final).
    pub delta_c: f64,
    /// Largest smoothing radius searched (a bigger collapse is reported as at least this big).
    pub r_search_max: f64,
    /// Radius of the high-resolution sphere: no other object at least as massive as the site's
    /// may have its Lagrangian sphere reach into it.
    pub r_high: f64,
}

/// The chosen site.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Site {
    /// Centre in the parent box, comoving Mpc.
    pub centre: [f64; 3],
    /// Predicted halo mass [M☉].
    pub mass: f64,
    /// Its Lagrangian radius, comoving Mpc.
    pub r_lagrangian: f64,
    /// δ_L(R_t)/σ(R_t) at the site (top-hat peak height).
    pub nu: f64,
    /// Local maxima examined.
    pub peaks: usize,
    /// Of them, predicted inside the mass range and not overlapping a bigger collapse.
    pub admissible: usize,
}

/// Refuse a target range the high-resolution sphere of radius `r_high` cannot hold: the
/// Lagrangian radius of `m_max` must be at most `margin` × r_high. The error names the keys,
/// the numbers, and the smallest `ic.n_high_res` (for `n_high_res` cells now) that would do.
pub fn check_target(
    m_min: f64,
    m_max: f64,
    rho_mean: f64,
    r_high: f64,
    margin: f64,
    n_high_res: usize,
) -> anyhow::Result<()> {
    if m_min > m_max {
        anyhow::bail!(
            "ic.target_mass_min_msun = {m_min:.4e} is above ic.target_mass_max_msun = {m_max:.4e}: the mass range is empty"
        );
    }
    let r_l = lagrangian_radius(m_max, rho_mean);
    if r_l > margin * r_high * (1.0 + 1e-9) {
        let n_need = (n_high_res as f64 * (r_l / (margin * r_high)).powi(3)).ceil();
        anyhow::bail!(
            "ic.target_mass_max_msun = {m_max:.4e}: its Lagrangian radius (3M/4πρ̄)^(1/3) = {r_l:.2} comoving Mpc exceeds \
             ic.lagrangian_margin × r_high = {margin} × {r_high:.2} = {:.2} Mpc, so the high-resolution region (ic.n_high_res \
             = {n_high_res} cells of ic.dm_mass_msun) cannot hold the object with margin; allowed: target_mass_max_msun <= \
             {:.4e}, or ic.n_high_res >= {n_need:.0}",
            margin * r_high,
            lagrangian_mass(margin * r_high, rho_mean)
        );
    }
    Ok(())
}

/// The largest radius at which the profile `delta[i]` (at `radii[i]`, ascending) reaches
/// `delta_c`, interpolated linearly in ln R between the bracketing radii; `None` when it never does.
pub fn collapse_radius(radii: &[f64], delta: &[f64], delta_c: f64) -> Option<f64> {
    let i = (0..radii.len()).rev().find(|&i| delta[i] >= delta_c)?;
    if i + 1 == radii.len() || delta[i] == delta[i + 1] {
        return Some(radii[i]);
    }
    let t = ((delta[i] - delta_c) / (delta[i] - delta[i + 1])).clamp(0.0, 1.0);
    Some((radii[i].ln() + t * (radii[i + 1].ln() - radii[i].ln())).exp())
}

/// Local maxima of a periodic grid field (value ≥ all 26 neighbours, ties to the lowest index),
/// above `floor`, as sub-cell positions (grid length units) refined by a parabola per axis.
pub fn local_maxima(f: &[f64], grid: &Grid, floor: f64) -> Vec<[f64; 3]> {
    let n = grid.n as i64;
    let at = |i: i64, j: i64, k: i64| (i.rem_euclid(n) * n + j.rem_euclid(n)) * n + k.rem_euclid(n);
    let mut out = Vec::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let c = at(i, j, k);
                let v = f[c as usize];
                if v <= floor {
                    continue;
                }
                let is_max = (-1..=1i64).all(|a| {
                    (-1..=1i64).all(|b| {
                        (-1..=1i64).all(|d| {
                            let o = at(i + a, j + b, k + d);
                            o == c || v > f[o as usize] || (v == f[o as usize] && c < o)
                        })
                    })
                });
                if !is_max {
                    continue;
                }
                let offset = |m: usize| {
                    let mut e = [i, j, k];
                    e[m] -= 1;
                    let lo = f[at(e[0], e[1], e[2]) as usize];
                    e[m] += 2;
                    let hi = f[at(e[0], e[1], e[2]) as usize];
                    let curv = lo - 2.0 * v + hi;
                    if curv < 0.0 {
                        (0.5 * (lo - hi) / curv).clamp(-0.5, 0.5)
                    } else {
                        0.0
                    }
                };
                let idx = [i, j, k];
                out.push([0, 1, 2].map(|m| (idx[m] as f64 + offset(m)) * grid.cell()));
            }
        }
    }
    out
}

/// Volume common to two spheres of radii `a`, `b` whose centres are `d` apart.
pub fn lens_volume(a: f64, b: f64, d: f64) -> f64 {
    if d >= a + b {
        0.0
    } else if d <= (a - b).abs() {
        4.0 / 3.0 * PI * a.min(b).powi(3)
    } else {
        PI * (a + b - d).powi(2) * (d * d + 2.0 * d * (a + b) - 3.0 * (a - b).powi(2)) / (12.0 * d)
    }
}

/// Smallest periodic distance between two points of a box of side `l`.
fn periodic_distance(a: &[f64; 3], b: &[f64; 3], l: f64) -> f64 {
    (0..3).map(|c| (a[c] - b[c] - l * ((a[c] - b[c]) / l).round()).powi(2)).sum::<f64>().sqrt()
}

/// Radii searched: geometric from half the Lagrangian radius of `m_min` to `r_search_max`.
fn search_radii(req: &SiteRequest) -> Vec<f64> {
    let r0 = 0.5 * lagrangian_radius(req.m_min, req.rho_mean);
    let r1 = req.r_search_max.max(2.0 * r0);
    let n = 40;
    (0..n).map(|i| r0 * (r1 / r0).powf(i as f64 / (n - 1) as f64)).collect()
}

/// The field of `spec` averaged over top-hat spheres of radius `r`, in real space.
fn smoothed(spec: &[C64], grid: &Grid, r: f64) -> Vec<f64> {
    let mut s = spec.to_vec();
    field::smooth_top_hat(&mut s, grid, r);
    field::to_real(s, grid)
}

/// The predicted collapse radius ([`collapse_radius`] of the top-hat profile over the radii of
/// `req`) at each of `points` (grid length units) of the field `spec`.
pub fn collapse_radii(spec: &[C64], grid: &Grid, req: &SiteRequest, points: &[[f64; 3]]) -> Vec<Option<f64>> {
    let radii = search_radii(req);
    let mut profiles = vec![Vec::with_capacity(radii.len()); points.len()];
    for &r in &radii {
        let f = smoothed(spec, grid, r);
        for (prof, x) in profiles.iter_mut().zip(points) {
            prof.push(field::sample_cic(&f, grid, *x));
        }
    }
    profiles.iter().map(|d| collapse_radius(&radii, d, req.delta_c)).collect()
}

/// Choose the zoom site in the parent field `spec` (half spectrum at z = 0 normalisation, on
/// `grid`) for `req`; the error says what the box offers when no site qualifies.
pub fn select_site(spec: &[C64], grid: &Grid, req: &SiteRequest) -> anyhow::Result<Site> {
    let m_t = (req.m_min * req.m_max).sqrt();
    let r_t = lagrangian_radius(m_t, req.rho_mean);
    let at_t = smoothed(spec, grid, r_t);
    let sigma_t = (at_t.iter().map(|v| v * v).sum::<f64>() / at_t.len() as f64).sqrt();
    let peaks = local_maxima(&at_t, grid, 0.0);
    let r_c = collapse_radii(spec, grid, req, &peaks);
    let mass = |r: Option<f64>| r.map_or(0.0, |r| lagrangian_mass(r, req.rho_mean));
    let in_range = |i: &usize| (req.m_min..=req.m_max).contains(&mass(r_c[*i]));
    // The site must stay the dominant object of its high-resolution sphere. Against every peak
    // predicted at least as massive (ties by index): their Lagrangian spheres do not overlap (no
    // merger with, or swallowing by, the bigger object; a sub-peak of a bigger object's patch
    // fails this and the patch's main peak is judged instead), and the high-resolution mass the
    // bigger object can take — its Lagrangian sphere's overlap with the high-resolution sphere —
    // is at most half the site's, so the site keeps the most high-resolution mass.
    let ranks_above = |j: usize, i: usize| (mass(r_c[j]), j) > (mass(r_c[i]), i);
    let dominant = |i: &usize| {
        let ri = r_c[*i].unwrap_or(0.0);
        (0..peaks.len()).filter(|&j| ranks_above(j, *i)).all(|j| {
            let (d, rj) = (periodic_distance(&peaks[*i], &peaks[j], grid.box_size), r_c[j].unwrap_or(0.0));
            d >= ri + rj && req.rho_mean * lens_volume(rj, req.r_high, d) <= 0.5 * mass(r_c[*i])
        })
    };
    let admissible: Vec<usize> = (0..peaks.len()).filter(in_range).filter(dominant).collect();
    let best = admissible.iter().copied().min_by(|&a, &b| {
        let d = |i: usize| (mass(r_c[i]) / m_t).ln().abs();
        d(a).total_cmp(&d(b))
    });
    let Some(i) = best else {
        let n_range = (0..peaks.len()).filter(in_range).count();
        let n_big = (0..peaks.len()).filter(|&i| mass(r_c[i]) > req.m_max).count();
        anyhow::bail!(
            "no zoom site: of {} peaks of the parent field (box {:.1} comoving Mpc, run.seed) {} are predicted to collapse into \
             {:.3e}..{:.3e} Msun by cosmology.z_final and each has an object at least as massive whose Lagrangian sphere \
             overlaps its own or takes more than half its mass from its high-resolution sphere of {:.2} Mpc ({} peaks \
             above the range); allowed: a wider \
             ic.target_mass_min_msun..ic.target_mass_max_msun, another run.seed, or a larger ic.box_mpc",
            peaks.len(),
            grid.box_size,
            n_range,
            req.m_min,
            req.m_max,
            req.r_high,
            n_big
        );
    };
    let m = mass(r_c[i]);
    Ok(Site {
        centre: peaks[i],
        mass: m,
        r_lagrangian: lagrangian_radius(m, req.rho_mean),
        nu: field::sample_cic(&at_t, grid, peaks[i]) / sigma_t,
        peaks: peaks.len(),
        admissible: admissible.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn collapse_radius_takes_the_largest_crossing() {
        let r = [1.0, 2.0, 4.0, 8.0];
        // crosses 1.686 twice: between 1 and 2 downward, between 4 and 8 downward; the largest wins
        let d = [3.0, 1.0, 2.0, 1.0];
        let rc = collapse_radius(&r, &d, 1.686).unwrap();
        let t = (2.0 - 1.686) / (2.0 - 1.0);
        assert!((rc - (4f64.ln() + t * 2f64.ln()).exp()).abs() < 1e-12, "{rc}");
        assert_eq!(collapse_radius(&r, &[1.0, 1.0, 1.0, 1.0], 1.686), None);
        assert_eq!(collapse_radius(&r, &[5.0, 5.0, 5.0, 5.0], 1.686), Some(8.0));
    }

    #[test]
    fn lens_volume_limits() {
        let v = |r: f64| 4.0 / 3.0 * PI * r * r * r;
        assert_eq!(lens_volume(1.0, 2.0, 3.0), 0.0);
        assert!((lens_volume(1.0, 3.0, 1.5) - v(1.0)).abs() < 1e-12);
        // two unit spheres one radius apart: 5π/12
        assert!((lens_volume(1.0, 1.0, 1.0) - 5.0 * PI / 12.0).abs() < 1e-12);
        // continuous at internal tangency d = b − a
        assert!((lens_volume(1.0, 3.0, 2.0 - 1e-9) - v(1.0)).abs() < 1e-6);
    }

    #[test]
    fn lagrangian_radius_and_mass_invert() {
        let rho = 6.94e10;
        let r = lagrangian_radius(1e15, rho);
        assert!((lagrangian_mass(r, rho) / 1e15 - 1.0).abs() < 1e-12);
        assert!((r - 15.09).abs() < 0.01, "{r}");
    }

    #[test]
    fn a_peak_off_the_grid_nodes_is_found_at_its_position() {
        let g = Grid::new(16, 16.0);
        let c = [5.3, 9.8, 2.4];
        let f: Vec<f64> = (0..g.len())
            .map(|i| {
                let x = [(i / 256) as f64, ((i / 16) % 16) as f64, (i % 16) as f64];
                (-(0..3).map(|m| (x[m] - c[m]).powi(2)).sum::<f64>() / 8.0).exp()
            })
            .collect();
        let p = local_maxima(&f, &g, 0.1);
        assert_eq!(p.len(), 1);
        // a parabola through a Gaussian of width 2 cells finds the centre to a small fraction of a cell
        assert!((0..3).all(|m| (p[0][m] - c[m]).abs() < 0.1), "{:?}", p[0]);
    }
}
