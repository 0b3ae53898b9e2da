//! Seed magnetic fields of the cosmological ICs (paper section 3.2, milestone M-9).
//!
//! Both set-ups carry the same mean magnetic energy ⟨B²⟩ over the gas particles:
//! - homogeneous: B = B_rms ê_axis;
//! - chaotic: a Gaussian field whose Fourier modes have ⟨|B_k|²⟩ = A0 k^α (the paper's
//!   "P_B(k) = A0 k^α": |B_k| Gaussian with standard deviation P_B^½, so P_B is the power *per
//!   mode*, not the shell spectrum E(k) = 4πk² P_B), made divergence-free by projecting every mode
//!   onto the plane ⟂ k (k·B_k = 0 exactly), on a periodic grid around the gas, sampled by
//!   trilinear (CIC) interpolation at the gas positions.
//!
//! **Band (zoom ICs).** The modes fill k_min = 2π/λ_max ≤ |k| ≤ k_max = 2π/λ_min with
//! λ_min = `ic.b_lambda_min_spacings` (default 4) mean gas spacings at z_init: with α = +5/3 the
//! energy per octave grows as k^{14/3}, so the shortest wavelength carries most of ⟨B²⟩ and must be
//! one the particles resolve (the SPH kernel spans ~2.5 spacings). An explicit
//! `ic.b_lambda_min_kpc` below that limit, a grid whose cells do not resolve λ_min
//! ([`MIN_CELLS_PER_WAVELENGTH`]) or a band holding no grid mode are refused with the numbers.
//!
//! **Normalisation.** The requested ⟨B²⟩ is that of the *particles* (after interpolation): the
//! particles are what the code evolves and what the homogeneous run's energy is measured on, so
//! the fair comparison of the paper (same mean energy in both set-ups) holds for the evolved gas.
//! The interpolation smooths the grid field; the kept fraction and its expectation from the CIC
//! transfer function are reported, then the particle field is rescaled to the target.
//!
//! Convention: the requested ⟨B²⟩^½ is read as a comoving field B a² by default, so the physical
//! field at z_init is B_rms (1+z)² (see the issue text / docs/validation/ic.md for why).

use super::field::{
    band_modes, divergence_free_field, mean_square, sample_vector, spectral_divergence, spectral_stats, Grid,
};
use crate::config::{IcConfig, SeedField};
use crate::parallel::Placement;
use crate::sph::density::{density_with, initial_h, DensityInput};
use crate::sph::SphParams;
use crate::units::UnitSystem;
use std::f64::consts::PI;

/// Fewest seed-grid cells the shortest wavelength may span: CIC interpolation keeps
/// (2 + cos(2π/6))/3 = 5/6 of the power of a mode along an axis at 6 cells per wavelength
/// ([`super::field::cic_transfer`]); coarser grids lose most of the band's energy.
pub const MIN_CELLS_PER_WAVELENGTH: f64 = 6.0;

/// What was done to seed the field, for `IcInfo`.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SeedInfo {
    /// rms |B| over the gas particles, physical, Gauss.
    pub b_rms_physical_gauss: f64,
    /// rms |B| a² (comoving), Gauss.
    pub b_rms_comoving_gauss: f64,
    /// Realised grid ⟨B²⟩ over the requested value (chaotic only; cosmic-variance scatter about 1).
    pub grid_mean_sq_over_target: Option<f64>,
    /// Particle ⟨B²⟩ right after CIC interpolation over the grid ⟨B²⟩ at the nodes inside the gas
    /// sphere (the same region), before the final rescaling (chaotic only; 1 = nothing lost).
    pub interpolation_kept: Option<f64>,
    /// The same fraction expected from the CIC transfer function and the realised grid spectrum.
    pub interpolation_kept_expected: Option<f64>,
    /// Max |∇·B| of the seed field on the grid (spectral derivative), physical G/cm.
    pub div_b_max_gauss_per_cm: f64,
    /// max |∇·B| / rms |∇B| on the grid (round-off level for a divergence-free field).
    pub div_b_relative: f64,
    /// Correlation length l of the grid field [code length, physical] (chaotic only).
    pub corr_length: Option<f64>,
    /// Seed-grid cells per side and physical side [code length] (chaotic only).
    pub grid: Option<(usize, f64)>,
    /// Band of the chaotic field: shortest and longest wavelength [code length, physical].
    pub band: Option<(f64, f64)>,
    /// Number of grid modes in the band (both members of each ±k pair).
    pub band_modes: Option<usize>,
    /// Spectral exponent α of ⟨|B_k|²⟩ ∝ k^α.
    pub alpha: Option<f64>,
    /// Mean gas spacing the band was resolved against [code length, physical] (zoom only).
    pub gas_spacing: Option<f64>,
    /// SPH ∇·B of the particle field at z_init (the run's density-loop estimator).
    pub sph_div_b: Option<SphDivB>,
}

/// h|∇·B|/|B| of the gas at z_init from the SPH density loop's ∇·B (particles with B ≠ 0).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SphDivB {
    /// Median over all gas.
    pub median: f64,
    /// Mean over all gas.
    pub mean: f64,
    /// 90th percentile over all gas.
    pub p90: f64,
    /// Median over the interior gas (further than 2h from the sphere's surface).
    pub median_interior: f64,
    /// Median of l|∇·B|/|B| with l the grid field's correlation length (chaotic only): the
    /// paper's comparison of |∇·B| with B/l (section 4.2).
    pub median_l: Option<f64>,
}

impl SeedInfo {
    /// Log lines of the chaotic band, the interpolation and the particle-level ∇·B (empty parts
    /// are skipped).
    pub fn lines(&self) -> Vec<String> {
        let mut v = Vec::new();
        if let (Some((lmin, lmax)), Some((n, side)), Some(modes), Some(alpha)) =
            (self.band, self.grid, self.band_modes, self.alpha)
        {
            let spacing =
                self.gas_spacing.map(|d| format!(" = {:.2} gas spacings of {d:.1} kpc", lmin / d)).unwrap_or_default();
            v.push(format!(
                "seed band: lambda {lmin:.1} .. {lmax:.1} kpc physical (lambda_min{spacing}), <|B_k|^2> ~ k^{alpha:.4}, \
                 {modes} modes; seed grid {n}^3 over {side:.1} kpc (lambda_min = {:.1} cells)",
                lmin / (side / n as f64)
            ));
        }
        if let (Some(kept), Some(exp)) = (self.interpolation_kept, self.interpolation_kept_expected) {
            v.push(format!(
                "seed on particles: <B^2>^1/2 = {:.4e} G physical ({:.4e} G comoving); CIC interpolation kept {kept:.4} of \
                 the grid <B^2> (expected {exp:.4} from the CIC transfer), rescaled to the target",
                self.b_rms_physical_gauss, self.b_rms_comoving_gauss
            ));
        }
        if let Some(d) = self.sph_div_b {
            let l = match (self.corr_length, d.median_l) {
                (Some(l), Some(m)) => format!("; correlation length l = {l:.1} kpc, median l|div B|/|B| {m:.4}"),
                _ => String::new(),
            };
            v.push(format!(
                "seed div B at z_init (SPH estimator): h|div B|/|B| median {:.4}, mean {:.4}, 90th percentile {:.4}, \
                 interior median {:.4}{l}",
                d.median, d.mean, d.p90, d.median_interior
            ));
        }
        v
    }
}

/// Physical rms field in Gauss at scale factor `a` for the requested value and convention.
pub fn physical_rms_gauss(ic: &IcConfig, a: f64) -> f64 {
    if ic.b_comoving {
        ic.b_rms_gauss / (a * a)
    } else {
        ic.b_rms_gauss
    }
}

/// Check the seed-field keys that the section's range checks cannot.
pub fn check_keys(ic: &IcConfig) -> anyhow::Result<()> {
    if ic.b_lambda_max_kpc > 0.0 && ic.b_lambda_min_kpc >= ic.b_lambda_max_kpc {
        anyhow::bail!(
            "ic.b_lambda_min_kpc = {}: must be below ic.b_lambda_max_kpc = {}",
            ic.b_lambda_min_kpc,
            ic.b_lambda_max_kpc
        );
    }
    if !(-6.0..=6.0).contains(&ic.b_alpha) {
        anyhow::bail!("ic.b_alpha = {}: must be in [-6, 6]", ic.b_alpha);
    }
    Ok(())
}

/// The k band and grid of a chaotic seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Band {
    /// Periodic seed grid.
    pub grid: Grid,
    /// Smallest |k| generated (0 = from the fundamental mode).
    pub k_min: f64,
    /// Largest |k| generated.
    pub k_max: f64,
}

impl Band {
    /// Shortest wavelength 2π/k_max.
    pub fn lambda_min(&self) -> f64 {
        2.0 * PI / self.k_max
    }
    /// Longest wavelength 2π/k_min (the grid box when k_min = 0).
    pub fn lambda_max(&self) -> f64 {
        if self.k_min > 0.0 {
            2.0 * PI / self.k_min
        } else {
            self.grid.box_size
        }
    }
    /// Number of grid modes in the band.
    pub fn modes(&self) -> usize {
        band_modes(&self.grid, self.k_min, self.k_max)
    }
}

/// Band from the λ keys alone (0 = the grid limits): the toy cluster's rule.
pub fn key_band(ic: &IcConfig, side: f64) -> Band {
    let grid = Grid::new(ic.b_grid, side);
    let two_pi = 2.0 * PI;
    let k_min = if ic.b_lambda_max_kpc > 0.0 { two_pi / ic.b_lambda_max_kpc } else { 0.0 };
    let k_max = if ic.b_lambda_min_kpc > 0.0 { two_pi / ic.b_lambda_min_kpc } else { grid.k_nyquist() };
    Band { grid, k_min, k_max }
}

/// Shortest wavelength of a zoom's chaotic seed and the key that set it:
/// `b_lambda_min_spacings` × `spacing`, or a longer explicit `b_lambda_min_kpc` (a shorter one
/// is refused with the limit).
fn shortest_wavelength(ic: &IcConfig, spacing: f64) -> anyhow::Result<(f64, String)> {
    let limit = ic.b_lambda_min_spacings * spacing;
    if ic.b_lambda_min_kpc <= 0.0 {
        return Ok((limit, format!("ic.b_lambda_min_spacings = {}", ic.b_lambda_min_spacings)));
    }
    if ic.b_lambda_min_kpc < limit * (1.0 - 1e-9) {
        anyhow::bail!(
            "ic.b_lambda_min_kpc = {}: the gas particles cannot carry it; the shortest wavelength must span \
             ic.b_lambda_min_spacings = {} mean gas spacings of {spacing:.2} kpc (physical, z_init), so it must be 0 (= that \
             limit) or >= {limit:.1} kpc (it would span {:.2} spacings; lower ic.b_lambda_min_spacings, >= 2, to allow it)",
            ic.b_lambda_min_kpc,
            ic.b_lambda_min_spacings,
            ic.b_lambda_min_kpc / spacing
        );
    }
    Ok((ic.b_lambda_min_kpc, format!("ic.b_lambda_min_kpc = {}", ic.b_lambda_min_kpc)))
}

/// Band of a zoom's chaotic seed on a grid of side `side`, resolved against the mean gas spacing
/// `spacing` (both physical kpc) by [`shortest_wavelength`]. Refuses (with key, value, limit) a
/// λ_min below the particle limit, a λ_max below λ_min, a grid whose cells do not resolve λ_min
/// ([`MIN_CELLS_PER_WAVELENGTH`]) and a band without grid modes.
pub fn resolved_band(ic: &IcConfig, spacing: f64, side: f64) -> anyhow::Result<Band> {
    let (lambda_min, key) = shortest_wavelength(ic, spacing)?;
    if ic.b_lambda_max_kpc > 0.0 && ic.b_lambda_max_kpc <= lambda_min {
        anyhow::bail!(
            "ic.b_lambda_max_kpc = {}: the band is empty; it must exceed the shortest wavelength {lambda_min:.1} kpc \
             ({key}, gas spacing {spacing:.2} kpc)",
            ic.b_lambda_max_kpc
        );
    }
    let grid = Grid::new(ic.b_grid, side);
    let cells = lambda_min / grid.cell();
    if cells < MIN_CELLS_PER_WAVELENGTH {
        anyhow::bail!(
            "ic.b_grid = {}: too coarse for the chaotic seed; its cell is {:.2} kpc (box {side:.1} kpc) and the shortest \
             wavelength {lambda_min:.1} kpc ({key}) spans {cells:.2} cells; CIC interpolation needs >= \
             {MIN_CELLS_PER_WAVELENGTH}, so ic.b_grid must be >= {}",
            ic.b_grid,
            grid.cell(),
            (MIN_CELLS_PER_WAVELENGTH * side / lambda_min).ceil()
        );
    }
    let k_min = if ic.b_lambda_max_kpc > 0.0 { 2.0 * PI / ic.b_lambda_max_kpc } else { 0.0 };
    let band = Band { grid, k_min, k_max: 2.0 * PI / lambda_min };
    if band.modes() == 0 {
        anyhow::bail!(
            "{key}: the chaotic seed band from {lambda_min:.1} to {:.1} kpc holds no mode of the seed grid (box \
             {side:.1} kpc, ~ the gas sphere's diameter; its wavelengths are box/|m| for integer vectors m); allowed: a \
             shortest wavelength below {side:.1} kpc ({:.2} gas spacings) and a band wide enough to hold a mode \
             (ic.b_lambda_max_kpc = 0 takes the whole box)",
            band.lambda_max(),
            side / spacing
        );
    }
    Ok(band)
}

/// A chaotic field to draw: band, spectral exponent, random seed and target rms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chaotic {
    /// Band and grid.
    pub band: Band,
    /// ⟨|B_k|²⟩ ∝ k^α.
    pub alpha: f64,
    /// Random seed of the modes.
    pub seed: u64,
    /// Target rms |B| (code units).
    pub rms: f64,
}

impl Chaotic {
    /// The field on the seed grid: Gaussian modes with ⟨|B_k|²⟩ ∝ k^α in the band, projected ⟂ k,
    /// expected ⟨|B|²⟩ = rms² (the realisation scatters about it by cosmic variance).
    pub fn grid_field(&self) -> [Vec<f64>; 3] {
        let alpha = self.alpha;
        let b = &self.band;
        divergence_free_field(&b.grid, self.seed, |k| k.powf(alpha), b.k_min, b.k_max, Some(self.rms))
    }

    /// The field sampled by CIC at `pos` (the grid is centred on `centre`), rescaled to particle
    /// ⟨B²⟩ = rms² when `renormalise` (undoing the CIC smoothing), then scaled per particle by
    /// `scale[i]`; with its statistics. `pos` are the particles `place` gives this rank; the
    /// particle statistics are over those of all ranks (collective), the grid is whole on each.
    pub fn on_particles(
        &self,
        pos: &[[f64; 3]],
        centre: [f64; 3],
        scale: Option<&[f64]>,
        renormalise: bool,
        units: &UnitSystem,
        place: Placement,
    ) -> (Vec<[f64; 3]>, SeedInfo) {
        let grid = self.band.grid;
        let field = self.grid_field();
        let side = grid.box_size;
        let origin = centre.map(|c| c - 0.5 * side);
        let rel: Vec<[f64; 3]> = pos.iter().map(|p| [0, 1, 2].map(|c| p[c] - origin[c])).collect();
        let mut b = sample_vector(&field, &grid, &rel);
        let part_ms = mean_sq(&b, place);
        let region_ms = mean_square_in_sphere(&field, &grid, place.max(max_radius(pos, centre)));
        if renormalise && part_ms > 0.0 {
            let f = self.rms / part_ms.sqrt();
            b.iter_mut().for_each(|v| *v = v.map(|c| c * f));
        }
        if let Some(s) = scale {
            b.iter_mut().zip(s).for_each(|(v, f)| *v = v.map(|c| c * f));
        }
        let (max_div, rms_grad) = spectral_divergence(&field, &grid);
        let grid_ms = mean_square(&field);
        let stats = spectral_stats(&field, &grid);
        let rms = self.rms;
        let info = SeedInfo {
            grid_mean_sq_over_target: (rms > 0.0).then(|| grid_ms / (rms * rms)),
            interpolation_kept: (region_ms > 0.0).then(|| part_ms / region_ms),
            interpolation_kept_expected: Some(stats.cic_kept),
            corr_length: Some(stats.corr_length),
            div_b_max_gauss_per_cm: max_div * units.magnetic_gauss() / units.length_cm,
            div_b_relative: if rms_grad > 0.0 { max_div / rms_grad } else { 0.0 },
            grid: Some((grid.n, side)),
            band: Some((self.band.lambda_min(), self.band.lambda_max())),
            band_modes: Some(self.band.modes()),
            alpha: Some(self.alpha),
            ..SeedInfo::default()
        };
        (b, info)
    }
}

/// ⟨|v|²⟩ over the vectors of all ranks, of which `b` are those `place` gives this one (0 for
/// none). Collective.
fn mean_sq(b: &[[f64; 3]], place: Placement) -> f64 {
    let sq: Vec<f64> = b.iter().map(|v| v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).collect();
    place.sum(&sq) / place.count(b.len()).max(1) as f64
}

/// Largest distance of `pos` from `centre`.
fn max_radius(pos: &[[f64; 3]], centre: [f64; 3]) -> f64 {
    pos.iter().map(|p| (0..3).map(|c| (p[c] - centre[c]).powi(2)).sum::<f64>().sqrt()).fold(0.0, f64::max)
}

/// ⟨|B|²⟩ over the grid nodes within `r` of the grid's centre (the whole grid when none is).
fn mean_square_in_sphere(field: &[Vec<f64>; 3], grid: &Grid, r: f64) -> f64 {
    let n = grid.n;
    let half = 0.5 * grid.box_size;
    let (mut s, mut count) = (0.0, 0usize);
    for i in 0..grid.len() {
        let x = [i / (n * n), (i / n) % n, i % n].map(|j| j as f64 * grid.cell() - half);
        if x[0] * x[0] + x[1] * x[1] + x[2] * x[2] <= r * r {
            s += (0..3).map(|c| field[c][i] * field[c][i]).sum::<f64>();
            count += 1;
        }
    }
    if count == 0 {
        mean_square(field)
    } else {
        s / count as f64
    }
}

/// A chaotic field with ⟨B²⟩ = `rms`² expected, on a grid of side `side` centred on `centre`,
/// band from the λ keys alone ([`key_band`]; the toy cluster's path), sampled at `pos` (all code
/// lengths = physical kpc), rescaled to particle ⟨B²⟩ = rms² when `renormalise`, then scaled per
/// particle by `scale[i]`.
#[allow(clippy::too_many_arguments)]
pub fn chaotic_on_particles(
    ic: &IcConfig,
    seed: u64,
    pos: &[[f64; 3]],
    centre: [f64; 3],
    side: f64,
    rms: f64,
    scale: Option<&[f64]>,
    renormalise: bool,
    units: &UnitSystem,
) -> (Vec<[f64; 3]>, SeedInfo) {
    let c = Chaotic { band: key_band(ic, side), alpha: ic.b_alpha, seed, rms };
    c.on_particles(pos, centre, scale, renormalise, units, Placement::Whole(&crate::parallel::Serial))
}

/// The gas of a cosmological IC to seed: positions (physical, code units) about `centre`, masses,
/// mean interparticle spacing (physical, code length) and scale factor.
#[derive(Debug, Clone, Copy)]
pub struct GasSample<'a> {
    /// Gas positions.
    pub pos: &'a [[f64; 3]],
    /// Gas masses.
    pub mass: &'a [f64],
    /// Centre of the gas sphere.
    pub centre: [f64; 3],
    /// Mean gas interparticle spacing.
    pub spacing: f64,
    /// Scale factor at z_init.
    pub a: f64,
}

/// Seed field for the gas of a cosmological IC; returns B in code units and the statistics,
/// with the SPH ∇·B of the particle field (estimator of `sph`) when the field is non-zero.
/// `gas` is what `place` gives this rank of the one-rank order; the statistics are over all
/// ranks' gas, bit-identical to one rank's (collective).
pub fn seed_gas(
    ic: &IcConfig,
    sph: &SphParams,
    seed: u64,
    gas: &GasSample,
    units: &UnitSystem,
    place: Placement,
) -> anyhow::Result<(Vec<[f64; 3]>, SeedInfo)> {
    check_keys(ic)?;
    let pos = gas.pos;
    let rms = physical_rms_gauss(ic, gas.a) / units.magnetic_gauss();
    let (b, mut info) = match ic.b_kind {
        SeedField::None => (vec![[0.0; 3]; pos.len()], SeedInfo::default()),
        SeedField::Homogeneous => {
            let mut v = [0.0; 3];
            v[ic.b_axis.index()] = rms;
            (vec![v; pos.len()], SeedInfo::default())
        }
        SeedField::Chaotic => {
            let side = 2.0 * place.max(max_radius(pos, gas.centre)) * 1.05 + 1e-9;
            let band = resolved_band(ic, gas.spacing, side)?;
            let chaotic = Chaotic { band, alpha: ic.b_alpha, seed, rms };
            let (b, mut info) = chaotic.on_particles(pos, gas.centre, None, true, units, place);
            info.gas_spacing = Some(gas.spacing);
            (b, info)
        }
    };
    info.b_rms_physical_gauss = mean_sq(&b, place).sqrt() * units.magnetic_gauss();
    info.b_rms_comoving_gauss = info.b_rms_physical_gauss * gas.a * gas.a;
    if place.any(b.iter().any(|v| *v != [0.0; 3])) {
        info.sph_div_b = Some(sph_div_b_of_all(gas, &b, sph, info.corr_length, place));
    }
    Ok((b, info))
}

/// [`sph_div_b`] of the gas of all ranks (`gas` and `b`: this rank's, as `place` gives them).
/// With shares the gas is gathered onto rank 0, which measures it and sends the numbers: the
/// diagnostic's memory is rank 0's alone, and its result one rank's bits. Collective.
fn sph_div_b_of_all(gas: &GasSample, b: &[[f64; 3]], sph: &SphParams, l: Option<f64>, place: Placement) -> SphDivB {
    if !place.is_shares() {
        return sph_div_b(gas, b, sph, l);
    }
    let words: Vec<f64> =
        gas.pos.iter().zip(gas.mass).zip(b).flat_map(|((p, m), b)| [p[0], p[1], p[2], *m, b[0], b[1], b[2]]).collect();
    let result = place.on_root(words).map(|all| {
        let (mut pos, mut mass, mut b) = (Vec::new(), Vec::new(), Vec::new());
        for w in all.chunks_exact(7) {
            pos.push([w[0], w[1], w[2]]);
            mass.push(w[3]);
            b.push([w[4], w[5], w[6]]);
        }
        // (rank 0's loops alone: the others are not in them)
        let d = crate::parallel::on_own_domain(|| sph_div_b(&GasSample { pos: &pos, mass: &mass, ..*gas }, &b, sph, l));
        vec![d.median, d.mean, d.p90, d.median_interior, d.median_l.unwrap_or(f64::NAN)]
    });
    let w = place.from_root(result.unwrap_or_default());
    SphDivB { median: w[0], mean: w[1], p90: w[2], median_interior: w[3], median_l: l.map(|_| w[4]) }
}

/// h|∇·B|/|B| of the gas field `b` from the SPH density loop (its h solve and its ∇·B,
/// (1/ρ_a) Σ_b m_b (B_b − B_a)·∇_aW(h_a)), the estimator the run uses; gas only, open boundary.
/// With the field's correlation length `l`, also the median of l|∇·B|/|B|.
pub fn sph_div_b(gas: &GasSample, b: &[[f64; 3]], sph: &SphParams, l: Option<f64>) -> SphDivB {
    let n = gas.pos.len();
    let tree = crate::tree::Tree::build(gas.pos, &vec![0.0; n], None, crate::tree::Boundary::open());
    let zeros = vec![[0.0; 3]; n];
    let h_in = vec![0.0; n];
    let inp = DensityInput { pos: gas.pos, vel: &zeros, mass: gas.mass, h: &h_in };
    let all: Vec<usize> = (0..n).collect();
    let res = density_with(sph, &tree, &inp, &crate::mhd::hooks::DivB { b }, &all, initial_h(gas.pos, sph));
    let r_surface = max_radius(gas.pos, gas.centre);
    let (mut rel, mut interior, mut rel_l) = (Vec::with_capacity(n), Vec::new(), Vec::with_capacity(n));
    for (i, r) in res.iter().enumerate() {
        let bb = (b[i][0] * b[i][0] + b[i][1] * b[i][1] + b[i][2] * b[i][2]).sqrt();
        if bb > 0.0 {
            let x = r.h * r.extra.abs() / bb;
            rel.push(x);
            rel_l.extend(l.map(|l| l * r.extra.abs() / bb));
            let d = (0..3).map(|c| (gas.pos[i][c] - gas.centre[c]).powi(2)).sum::<f64>().sqrt();
            if d < r_surface - 2.0 * r.h {
                interior.push(x);
            }
        }
    }
    let q = crate::mhd::divb::percentiles(&rel, &[50.0, 90.0]);
    SphDivB {
        median: q[0],
        mean: rel.iter().sum::<f64>() / rel.len().max(1) as f64,
        p90: q[1],
        median_interior: crate::mhd::divb::percentiles(&interior, &[50.0])[0],
        median_l: l.map(|_| crate::mhd::divb::percentiles(&rel_l, &[50.0])[0]),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comoving_convention_scales_by_one_plus_z_squared() {
        let mut ic = IcConfig { b_rms_gauss: 1e-9, ..IcConfig::default() };
        assert!((physical_rms_gauss(&ic, 1.0 / 16.0) - 256e-9).abs() < 1e-20);
        ic.b_comoving = false;
        assert_eq!(physical_rms_gauss(&ic, 1.0 / 16.0), 1e-9);
    }

    #[test]
    fn homogeneous_and_chaotic_have_the_same_mean_energy() {
        let u = UnitSystem::cluster();
        let pos: Vec<[f64; 3]> =
            (0..2197).map(|i| [(i % 13) as f64 * 7.0, ((i / 13) % 13) as f64 * 7.0, (i / 169) as f64 * 7.0]).collect();
        let mass = vec![1.0; pos.len()];
        let gas = GasSample { pos: &pos, mass: &mass, centre: [42.0; 3], spacing: 7.0, a: 0.0625 };
        let sph = SphParams::from_config(&crate::config::SphConfig::default(), 3);
        let mut ic = IcConfig { b_grid: 64, b_lambda_min_spacings: 3.0, ..IcConfig::default() };
        ic.b_kind = SeedField::Homogeneous;
        let whole = Placement::Whole(&crate::parallel::Serial);
        let (bh, ih) = seed_gas(&ic, &sph, 3, &gas, &u, whole).unwrap();
        ic.b_kind = SeedField::Chaotic;
        let (bc, ic_info) = seed_gas(&ic, &sph, 3, &gas, &u, whole).unwrap();
        assert!((mean_sq(&bh, whole) / mean_sq(&bc, whole) - 1.0).abs() < 1e-12);
        assert!((ih.b_rms_physical_gauss / 256e-9 - 1.0).abs() < 1e-12);
        assert!((ic_info.b_rms_comoving_gauss / 1e-9 - 1.0).abs() < 1e-12);
        assert!(ic_info.div_b_relative < 1e-12, "{}", ic_info.div_b_relative);
        // A uniform field has no SPH divergence: the (B_b − B_a) form is exactly zero.
        assert_eq!(ih.sph_div_b.map(|d| d.mean), Some(0.0));
        // bad key pair
        ic.b_lambda_min_kpc = 30.0;
        ic.b_lambda_max_kpc = 25.0;
        let msg = seed_gas(&ic, &sph, 3, &gas, &u, whole).unwrap_err().to_string();
        assert!(msg.contains("ic.b_lambda_min_kpc = 30"), "{msg}");
    }
}
