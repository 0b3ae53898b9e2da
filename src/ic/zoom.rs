//! The paper's zoom set-up (milestone M-8): a high-resolution sphere of gas + dark matter inside
//! boundary shells whose particle mass grows outward, displaced by Zel'dovich (or 2LPT) from one
//! Gaussian realisation of the linear density field in a periodic parent box.
//!
//! Sizes follow from masses: the high-resolution lattice spacing d (comoving) holds one DM + one
//! gas particle per cell at the mean matter density, d³ ρ̄_m = m_dm (1 + 1/ratio); the sphere of
//! n_high_res cells has R = (3N/4π)^{1/3} d. For the paper's 50 000 × 3.2×10¹¹ M☉ in EdS with
//! H0 = 50 that is a comoving diameter of ~77 Mpc, i.e. ~4.8 Mpc *physical* at z = 15 — the
//! paper's "~4.5 Mpc" is a physical size. The boundary region extends to
//! `boundary_radius_ratio` × R in `n_shells` geometric shells; shell j has a cubic lattice of
//! spacing d g^{(j+1)/3} (particle mass m_pair g^{j+1}), with g solved so that the shells hold
//! `n_boundary` particles. Boundary particles get the displacement *averaged over their lattice
//! cell* (coarse-grained), so the large-scale tidal field of the surroundings is kept.
//!
//! Output: physical coordinates (kpc) about the sphere centre placed at the middle of a box so
//! all coordinates are positive, velocities = Hubble flow H(z)(r − c) + peculiar velocity (the
//! paper's way). [`super::peculiar_velocities`] takes the Hubble flow back off.

use super::field::{self, Grid};
use super::{seed, site, slab, IcInfo};
use crate::config::{Config, IcKind, ResimSelect};
use crate::cosmology::power::PowerSpectrum;
use crate::cosmology::Cosmology;
use crate::parallel::placement::share_owner;
use crate::parallel::{Comm, Placement, Reduce};
use crate::particles::{Kind, Particles};
use crate::units::{cgs, UnitSystem};
use rayon::prelude::*;
use std::f64::consts::PI;

/// Mass fraction of hydrogen assumed for the primordial gas.
pub const HYDROGEN_FRACTION: f64 = 0.76;

/// Derived geometry of a zoom set-up (lengths comoving Mpc, masses M☉).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ZoomLayout {
    /// Mean matter density ρ̄_m [M☉ / comoving Mpc³].
    pub rho_mean: f64,
    /// DM particle mass.
    pub m_dm: f64,
    /// Gas particle mass.
    pub m_gas: f64,
    /// High-resolution lattice spacing d.
    pub spacing: f64,
    /// Radius of the high-resolution sphere.
    pub r_high: f64,
    /// Outer radius of the boundary region.
    pub r_outer: f64,
    /// Shell radii r_0 = r_high < r_1 < … < r_S = r_outer.
    pub shell_radii: Vec<f64>,
    /// Mass growth factor g per shell (shell j: m_pair g^{j+1}); 1 when there is no boundary.
    pub growth: f64,
    /// Lattice spacing of each shell.
    pub shell_spacing: Vec<f64>,
    /// Periodic parent box side.
    pub box_mpc: f64,
    /// FFT cells per side.
    pub grid: usize,
    /// Halo mass range [M☉] the resimulation site must form (`resim_select = "mass"`), after
    /// the automatic defaults; its upper end fits inside `lagrangian_margin` × r_high.
    pub target_mass: Option<(f64, f64)>,
}

/// Smallest even number ≥ `x` whose prime factors are 2, 3, 5 (fast FFT sizes).
pub fn fft_size(x: usize) -> usize {
    let mut n = x.max(8);
    loop {
        let mut m = n;
        for p in [2, 3, 5] {
            while m.is_multiple_of(p) {
                m /= p;
            }
        }
        if m == 1 && n.is_multiple_of(2) {
            return n;
        }
        n += 1;
    }
}

/// Boundary particle count of shells with radii `r` for growth `g` (d = high-res spacing).
fn shell_count(r: &[f64], d: f64, g: f64) -> f64 {
    (0..r.len() - 1)
        .map(|j| 4.0 / 3.0 * PI * (r[j + 1].powi(3) - r[j].powi(3)) / d.powi(3) / g.powi(j as i32 + 1))
        .sum()
}

/// Work out the zoom geometry from the configuration; errors name key, value and the allowed range.
pub fn plan(cfg: &Config, cosmo: &Cosmology, warnings: &mut Vec<String>) -> anyhow::Result<ZoomLayout> {
    let ic = &cfg.ic;
    let units = UnitSystem::cluster();
    // code mass per kpc³ → M☉ per Mpc³
    let rho_mean = cosmo.rho_mean_matter0(&units) * 1e10 * 1e9;
    let m_dm = ic.dm_mass_msun;
    let m_gas = m_dm / ic.dm_gas_mass_ratio;
    let m_pair = m_dm + m_gas;
    let spacing = (m_pair / rho_mean).cbrt();
    let r_high = (3.0 * ic.n_high_res as f64 / (4.0 * PI)).cbrt() * spacing;
    let has_boundary = ic.n_boundary > 0;
    let r_outer = if has_boundary { ic.boundary_radius_ratio * r_high } else { r_high };
    let gas_frac = m_gas / m_pair;
    let fb = cfg.cosmology.omega_b / cfg.cosmology.omega_m;
    if (gas_frac / fb - 1.0).abs() > 0.25 {
        warnings.push(format!(
            "gas mass fraction 1/(1+ic.dm_gas_mass_ratio) = {gas_frac:.4} differs from omega_b/omega_m = {fb:.4} by more than 25 %"
        ));
    }
    if ic.n_high_res < 1000 {
        warnings.push(format!(
            "ic.n_high_res = {}: a zoom sphere of fewer than ~1000 cells is barely resolved",
            ic.n_high_res
        ));
    }
    let box_mpc = if ic.box_mpc > 0.0 { ic.box_mpc } else { 2.0 * r_outer };
    if 2.0 * r_outer > box_mpc * (1.0 + 1e-12) {
        anyhow::bail!(
            "ic.box_mpc = {}: the zoom region (outer diameter {:.2} comoving Mpc from ic.n_high_res, ic.dm_mass_msun and \
             ic.boundary_radius_ratio) is larger than the parent box; must be >= {:.2} (or 0 = auto)",
            ic.box_mpc,
            2.0 * r_outer,
            2.0 * r_outer
        );
    }
    let grid = if ic.grid > 0 { ic.grid } else { fft_size((box_mpc / spacing).ceil() as usize) };
    if box_mpc / grid as f64 > 1.5 * spacing {
        warnings.push(format!(
            "ic.grid = {grid}: FFT cell {:.3} Mpc is coarser than the high-resolution lattice spacing {spacing:.3} Mpc; \
             small-scale power is missing",
            box_mpc / grid as f64
        ));
    }
    let n_shells = ic.n_shells;
    let shell_radii: Vec<f64> = if has_boundary {
        (0..=n_shells).map(|j| r_high * (r_outer / r_high).powf(j as f64 / n_shells as f64)).collect()
    } else {
        vec![r_high]
    };
    let mut growth = 1.0;
    let mut shell_spacing = Vec::new();
    if has_boundary {
        let target = ic.n_boundary as f64;
        let max_count = shell_count(&shell_radii, spacing, 1.0);
        if target > max_count {
            anyhow::bail!(
                "ic.n_boundary = {}: more boundary particles than the shells hold at the high-resolution mass; the boundary \
                 mass must grow outward, so n_boundary must be <= {:.0} (or raise ic.boundary_radius_ratio)",
                ic.n_boundary,
                max_count
            );
        }
        // Largest growth allowed: every shell at least one lattice spacing thick.
        let g_max = (0..n_shells)
            .map(|j| ((shell_radii[j + 1] - shell_radii[j]) / spacing).powf(3.0 / (j as f64 + 1.0)))
            .fold(f64::INFINITY, f64::min);
        let min_count = shell_count(&shell_radii, spacing, g_max);
        if target < min_count {
            anyhow::bail!(
                "ic.n_boundary = {}: too few particles for ic.n_shells = {n_shells} shells (a shell would be thinner than \
                 its lattice spacing); need n_boundary >= {:.0}, or fewer shells",
                ic.n_boundary,
                min_count.ceil()
            );
        }
        // Bisection in ln g: the count decreases monotonically with g.
        let (mut lo, mut hi) = (0.0f64, g_max.ln());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if shell_count(&shell_radii, spacing, mid.exp()) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        growth = (0.5 * (lo + hi)).exp();
        shell_spacing = (0..n_shells).map(|j| spacing * growth.powf((j as f64 + 1.0) / 3.0)).collect();
    }
    let target_mass = target_mass_range(ic, rho_mean, r_high)?;
    Ok(ZoomLayout {
        target_mass,
        rho_mean,
        m_dm,
        m_gas,
        spacing,
        r_high,
        r_outer,
        shell_radii,
        growth,
        shell_spacing,
        box_mpc,
        grid,
    })
}

/// The target mass range of a `resim_select = "mass"` zoom (auto values filled in), refused
/// when the high-resolution sphere of radius `r_high` cannot hold its upper end with margin.
fn target_mass_range(ic: &crate::config::IcConfig, rho_mean: f64, r_high: f64) -> anyhow::Result<Option<(f64, f64)>> {
    if !ic.resim || ic.resim_select != ResimSelect::Mass {
        return Ok(None);
    }
    let m_fit = site::lagrangian_mass(ic.lagrangian_margin * r_high, rho_mean);
    let m_max = if ic.target_mass_max_msun > 0.0 { ic.target_mass_max_msun } else { m_fit };
    let m_min = if ic.target_mass_min_msun > 0.0 { ic.target_mass_min_msun } else { 0.25 * m_max };
    site::check_target(m_min, m_max, rho_mean, r_high, ic.lagrangian_margin, ic.n_high_res)?;
    Ok(Some((m_min, m_max)))
}

/// Cubic lattice points of spacing `s` (offset `off`·s from the origin) with r_in ≤ |q| < r_out.
pub fn lattice_shell(s: f64, off: f64, r_in: f64, r_out: f64) -> Vec<[f64; 3]> {
    let m = (r_out / s).ceil() as i64 + 1;
    let mut out = Vec::new();
    for i in -m..=m {
        for j in -m..=m {
            for k in -m..=m {
                let q = [(i as f64 + off) * s, (j as f64 + off) * s, (k as f64 + off) * s];
                let r = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2]).sqrt();
                if r >= r_in && r < r_out {
                    out.push(q);
                }
            }
        }
    }
    out
}

/// Gas temperature at redshift z: CMB-coupled T = T_cmb(1+z) above thermal decoupling, adiabatic
/// T ∝ (1+z)² below, with 1 + z_dec = 137 (Ω_b hubble²/0.022)^{2/5} (Barkana & Loeb 2001, eq. 14).
pub fn gas_temperature(z: f64, omega_b: f64, hubble: f64) -> f64 {
    let zdec = 137.0 * (omega_b * hubble * hubble / 0.022).max(1e-10).powf(0.4) - 1.0;
    if z >= zdec {
        cgs::T_CMB * (1.0 + z)
    } else {
        cgs::T_CMB * (1.0 + z).powi(2) / (1.0 + zdec)
    }
}

/// Specific internal energy [code units] of neutral primordial gas (μ = 4/(1+3X)) at T.
pub fn u_neutral(t_k: f64, gamma: f64, units: &UnitSystem) -> f64 {
    let mu = 4.0 / (1.0 + 3.0 * HYDROGEN_FRACTION);
    cgs::K_B * t_k / ((gamma - 1.0) * mu * cgs::M_P) / units.specific_energy_cgs()
}

/// The resimulation site on the low-resolution parent grid (same seed and box, so the same
/// large-scale modes as the zoom's grid): (centre in comoving Mpc, peak height ν, the chosen
/// [`site::Site`] for `resim_select = "mass"`). Without `ic.resim`: the box centre.
fn resim_site(
    cfg: &Config,
    lay: &ZoomLayout,
    cosmo: &Cosmology,
    power: &PowerSpectrum,
) -> anyhow::Result<([f64; 3], Option<f64>, Option<site::Site>)> {
    let ic = &cfg.ic;
    if !ic.resim {
        return Ok(([0.5 * lay.box_mpc; 3], None, None));
    }
    let np = ic.resim_parent_grid.min(lay.grid).max(8);
    let pg = Grid::new(np, lay.box_mpc);
    let mut spec = field::gaussian_scalar_spectrum(&pg, cfg.run.seed, |k| power.p(k), 0.0, f64::INFINITY);
    if let Some((m_min, m_max)) = lay.target_mass {
        let a_final = 1.0 / (1.0 + cfg.cosmology.z_final);
        let req = site::SiteRequest {
            m_min,
            m_max,
            rho_mean: lay.rho_mean,
            delta_c: site::DELTA_COLLAPSE / cosmo.growth(a_final),
            r_search_max: lay.r_outer.min(0.3 * lay.box_mpc),
            r_high: lay.r_high,
        };
        let s = site::select_site(&spec, &pg, &req)?;
        return Ok((s.centre, Some(s.nu), Some(s)));
    }
    let rs = if ic.resim_smoothing_mpc > 0.0 { ic.resim_smoothing_mpc } else { 0.5 * lay.r_high };
    field::smooth_gaussian(&mut spec, &pg, rs);
    let delta = field::to_real(spec, &pg);
    let (imax, vmax) = delta.iter().enumerate().fold((0, f64::MIN), |b, (i, &v)| if v > b.1 { (i, v) } else { b });
    let sig = (delta.iter().map(|v| v * v).sum::<f64>() / delta.len() as f64).sqrt();
    let (ix, iy, iz) = (imax / (np * np), (imax / np) % np, imax % np);
    Ok(([ix as f64 * pg.cell(), iy as f64 * pg.cell(), iz as f64 * pg.cell()], Some(vmax / sig), None))
}

/// Generate the zoom (or demo) initial conditions, the displacement grids shared over the ranks
/// of `place` (collective). Each rank gets the particles `place` gives it of the one-rank order
/// (gas, dark matter, boundary shells; ids from 1): every particle, or its share. Either way
/// they, and the summary, are bit-identical to one rank's.
pub fn generate(cfg: &Config, place: Placement) -> anyhow::Result<(Particles, IcInfo)> {
    let comm = place.comm();
    let ic = &cfg.ic;
    let units = UnitSystem::cluster();
    if cfg.run.units != crate::config::Units::KpcMsunKms {
        anyhow::bail!("run.units = {:?}: cosmological ICs need \"kpc-msun-kms\"", cfg.run.units);
    }
    let cosmo = Cosmology::from_config(&cfg.cosmology)?;
    let power = PowerSpectrum::from_config(&cfg.cosmology)?;
    let mut warnings = Vec::new();
    let lay = plan(cfg, &cosmo, &mut warnings)?;
    let a = 1.0 / (1.0 + cfg.cosmology.z_init);
    let grid = Grid::new(lay.grid, lay.box_mpc);
    let (field_centre, peak_nu, site) = resim_site(cfg, &lay, &cosmo, &power)?;
    let field = LinearField::new(cfg, &grid, &power, &cosmo, a, comm);
    let lag = Lagrangian::new(&lay, ic.n_boundary)?;
    let mover = Mover { field: &field, grid: &grid, centre: field_centre, a, h_rate: cosmo.hubble_rate(a, &units) };
    let (moved, psi_rms) = mover.move_all(&lay, &lag, place);
    let delta_rms = density_check(&field, &grid, &power, cfg.cosmology.z_init, &mut warnings);
    let (mut parts, box_size, centre) = assemble(&lay, &lag, &moved, place);
    let (counts, m_bnd) = (lag.counts(), lag.boundary_masses());
    drop((lag, moved));
    let mut minima = crate::gravity::mass_minima(&parts);
    comm.all_reduce(&mut minima, Reduce::Min);
    crate::gravity::assign_softening_for_run_with(&mut parts, cfg, minima);
    let (t_gas, d_phys) = set_gas_state(&mut parts, cfg, &lay, a, &units);
    let seed = seed_field(&mut parts, cfg, centre, d_phys, a, &units, place)?;
    parts.validate().map_err(|e| anyhow::anyhow!("generated ICs are invalid: {e}"))?;
    for w in &warnings {
        log::warn!("ic: {w}");
    }
    let notes = Notes {
        field: &field,
        h_rate: mover.h_rate,
        psi_rms,
        delta_rms,
        peak_nu,
        site,
        counts,
        m_bnd,
        d_phys,
        box_size,
        centre,
        t_gas,
        seed,
        warnings,
    };
    let info = ic_info(cfg, &lay, &cosmo, &units, notes);
    Ok((parts, info))
}

/// The high-resolution linear field (z = 0 normalisation), the growth factors that scale its
/// displacements to z_init and the measured and expected σ8 of the realisation. The density
/// spectrum is held in kz-slabs over the ranks ([`slab`]); the displacement components are made
/// one at a time from it ([`LinearField::psi1`]).
struct LinearField<'a> {
    slabs: slab::Slabs,
    /// The grid, spectrum and random seed that δ_k is drawn from ([`LinearField::delta`]).
    grid: &'a Grid,
    power: &'a PowerSpectrum,
    seed: u64,
    /// Second-order displacement field (`ic.lpt_order = 2`), whole on every rank.
    psi2: Option<[slab::Window; 3]>,
    /// Growth factor D and rate f at z_init.
    d1: f64,
    f1: f64,
    /// Second-order growth D2 ≈ −3/7 D² Ω_m^(−1/143) and its rate f2 ≈ 2 Ω_m^(6/11).
    d2: f64,
    f2: f64,
    /// σ8 of the realisation and its expectation on this grid.
    sigma8_measured: f64,
    sigma8_grid: f64,
}

impl<'a> LinearField<'a> {
    /// The realisation of `run.seed` on `grid` at scale factor `a`, shared over `comm`
    /// (collective).
    fn new(cfg: &Config, grid: &'a Grid, power: &'a PowerSpectrum, cosmo: &Cosmology, a: f64, comm: &dyn Comm) -> Self {
        let slabs = slab::Slabs::new(grid.n, comm);
        let d1 = cosmo.growth(a);
        let om_a = cosmo.omega_m_at(a);
        let mut me = LinearField {
            slabs,
            grid,
            power,
            seed: cfg.run.seed,
            psi2: None,
            d1,
            f1: cosmo.growth_rate(a),
            d2: -3.0 / 7.0 * d1 * d1 * om_a.powf(-1.0 / 143.0),
            f2: 2.0 * om_a.powf(6.0 / 11.0),
            sigma8_measured: 0.0,
            sigma8_grid: 0.0,
        };
        let r8 = 8.0 / cfg.cosmology.hubble;
        let delta = me.slabs.spectrum(grid, |m| me.delta(m));
        me.sigma8_measured =
            me.slabs.sum_modes(comm, grid, &delta, |m, wt, c| field::tophat_term(grid, m, wt, c, r8)).sqrt();
        drop(delta);
        me.sigma8_grid = field::expected_mean_square(
            grid,
            |k| {
                let w = crate::cosmology::power::top_hat_window(k * r8);
                power.p(k) * w * w
            },
            0.0,
            f64::INFINITY,
        )
        .sqrt();
        me.psi2 = (cfg.ic.lpt_order == 2).then(|| {
            let spec = field::gaussian_scalar_spectrum(grid, me.seed, |k| power.p(k), 0.0, f64::INFINITY);
            field::second_order_gradient(&spec, grid).map(|f| slab::Window::whole(f, grid.n))
        });
        me
    }

    /// δ_k of mode m: a pure function of the mode, so each displacement component draws its own
    /// copy of the spectrum rather than keeping one.
    fn delta(&self, m: [i64; 3]) -> super::fft::C64 {
        field::scalar_mode(self.grid, self.seed, &|k: f64| self.power.p(k), 0.0, f64::INFINITY, m)
    }

    /// Component `c` of the Zel'dovich displacement at unit growth on this rank's x-planes with
    /// `ghost` planes each side (collective): what [`field::zeldovich_displacement`] gives.
    fn psi1(&self, c: usize, ghost: usize, comm: &dyn Comm) -> slab::Window {
        let (s, grid) = (&self.slabs, self.grid);
        let spec = s.spectrum(grid, |m| {
            if m == [0, 0, 0] {
                return super::fft::C64::new(0.0, 0.0);
            }
            field::zeldovich_factor(grid.k_vec(m), c) * self.delta(m)
        });
        s.window(comm, s.to_real(comm, spec), ghost)
    }
}

/// Lagrangian positions relative to the sphere centre (comoving Mpc): the high-resolution DM
/// and gas lattices (offset by ±¼ spacing) and the boundary shells.
struct Lagrangian {
    dm: Vec<[f64; 3]>,
    gas: Vec<[f64; 3]>,
    /// Per shell: (points, lattice spacing, particle mass M☉).
    shells: Vec<(Vec<[f64; 3]>, f64, f64)>,
}

impl Lagrangian {
    /// The lattices of `lay`; a shell without lattice points is an error naming `ic.n_boundary`.
    fn new(lay: &ZoomLayout, n_boundary: usize) -> anyhow::Result<Self> {
        let quarter = 0.25 * lay.spacing;
        let dm: Vec<[f64; 3]> = lattice_shell(lay.spacing, 0.0, 0.0, lay.r_high)
            .into_iter()
            .map(|q| [q[0] - quarter, q[1] - quarter, q[2] - quarter])
            .collect();
        let gas = dm.iter().map(|q| [q[0] + 2.0 * quarter, q[1] + 2.0 * quarter, q[2] + 2.0 * quarter]).collect();
        let mut shells = Vec::new();
        for (j, &s) in lay.shell_spacing.iter().enumerate() {
            let pts = lattice_shell(s, 0.5, lay.shell_radii[j], lay.shell_radii[j + 1]);
            if pts.is_empty() {
                anyhow::bail!(
                    "ic.n_boundary = {n_boundary}: shell {j} received no lattice points; use fewer ic.n_shells"
                );
            }
            shells.push((pts, s, lay.rho_mean * s * s * s));
        }
        Ok(Lagrangian { dm, gas, shells })
    }

    /// Gas, dark-matter and boundary particles.
    fn counts(&self) -> [usize; 3] {
        [self.gas.len(), self.dm.len(), self.shells.iter().map(|s| s.0.len()).sum()]
    }

    /// (min, max) boundary particle mass [M☉] ((∞, 0) without boundary).
    fn boundary_masses(&self) -> (f64, f64) {
        self.shells.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), s| (lo.min(s.2), hi.max(s.2)))
    }

    /// Kind and mass [M☉] of particle `i` of the one-rank order (gas, DM, then shell by shell).
    fn particle(&self, i: usize, lay: &ZoomLayout) -> (Kind, f64) {
        let (ng, nd) = (self.gas.len(), self.dm.len());
        if i < ng {
            return (Kind::Gas, lay.m_gas);
        }
        if i < ng + nd {
            return (Kind::DarkMatter, lay.m_dm);
        }
        let mut j = i - ng - nd;
        for (pts, _, m) in &self.shells {
            if j < pts.len() {
                return (Kind::Boundary, *m);
            }
            j -= pts.len();
        }
        panic!("particle {i} is past the zoom's {} particles", ng + nd + self.counts()[2])
    }
}

/// Moves Lagrangian points to their physical positions and velocities at z_init.
struct Mover<'a> {
    field: &'a LinearField<'a>,
    grid: &'a Grid,
    /// Sphere centre in the parent box (comoving Mpc).
    centre: [f64; 3],
    /// Scale factor and Hubble rate (code units) at z_init.
    a: f64,
    h_rate: f64,
}

/// Comoving Mpc → kpc.
const MPC_KPC: f64 = 1000.0;

/// Physical position and velocity of one particle.
type PosVel = ([f64; 3], [f64; 3]);

/// (physical position, velocity) of the particles a rank keeps: the one-rank indices `range`
/// of the order gas, DM, boundary shells.
struct Moved {
    range: std::ops::Range<usize>,
    rv: Vec<PosVel>,
}

/// A Lagrangian point to move: position about the sphere centre, the side of the cube its
/// displacement is averaged over and the samples per side of that cube.
type Point = ([f64; 3], f64, usize);

impl Mover<'_> {
    /// Component `c` of the displacement ψ_tot = D ψ1 + D2 ψ2 and of the velocity factor
    /// D f ψ1 + D2 f2 ψ2 at Lagrangian q, averaged over `sub`³ points of a cube of side `s`
    /// (sub = 1: plain CIC), from that component's fields.
    fn disp(&self, (q, s, sub): Point, c: usize, psi1: &slab::Window) -> (f64, f64) {
        let (lf, grid) = (self.field, self.grid);
        let (mut x, mut v) = (0.0, 0.0);
        for i in 0..sub {
            for j in 0..sub {
                for k in 0..sub {
                    let o = [i, j, k].map(|t| ((t as f64 + 0.5) / sub as f64 - 0.5) * s);
                    let at = [0, 1, 2].map(|d| self.centre[d] + q[d] + o[d]);
                    let p1 = psi1.sample(grid, at);
                    let p2 = lf.psi2.as_ref().map_or(0.0, |f| f[c].sample(grid, at));
                    x += lf.d1 * p1 + lf.d2 * p2;
                    v += lf.d1 * lf.f1 * p1 + lf.d2 * lf.f2 * p2;
                }
            }
        }
        let w = 1.0 / (sub * sub * sub) as f64;
        (x * w, v * w)
    }

    /// Component `c` of the physical position (kpc about the sphere centre) and velocity
    /// (Hubble flow + peculiar), and of the displacement.
    fn phys(&self, pt: Point, c: usize, psi1: &slab::Window) -> [f64; 3] {
        let (a, h_rate) = (self.a, self.h_rate);
        let (dx, dv) = self.disp(pt, c, psi1);
        let r = a * (pt.0[c] + dx) * MPC_KPC;
        [r, h_rate * r + a * h_rate * dv * MPC_KPC, dx]
    }

    /// The x-plane of the grid node below point `q`'s centre: its owner moves it.
    fn plane_of(&self, q: [f64; 3]) -> usize {
        field::cic_cell(self.grid, [self.centre[0] + q[0], 0.0, 0.0]).0[0]
    }

    /// The points `place` gives this rank moved (collective): per component, each rank moves
    /// the points whose centre lies in its x-planes from its window of the field, and sends each
    /// to the ranks that keep it. Returns the range kept, (position, velocity) and the
    /// displacement of each point kept.
    fn move_points(&self, pts: &[Point], ghost: usize, place: Placement) -> (Moved, Vec<[f64; 3]>) {
        let (comm, slabs, n) = (place.comm(), &self.field.slabs, pts.len());
        let mine: Vec<usize> =
            (0..n).filter(|&i| slabs.owner_of_plane(self.plane_of(pts[i].0)) == comm.rank()).collect();
        let range = place.range(n);
        let mut rv = vec![([0.0; 3], [0.0; 3]); range.len()];
        let mut dx = vec![[0.0; 3]; range.len()];
        for c in 0..3 {
            let psi1 = self.field.psi1(c, ghost, comm);
            let words: Vec<[f64; 4]> = mine
                .par_iter()
                .map(|&i| {
                    let [r, v, d] = self.phys(pts[i], c, &psi1);
                    [i as f64, r, v, d]
                })
                .collect();
            drop(psi1);
            let got = match place {
                Placement::Whole(_) => comm.all_gather(words.as_flattened()),
                Placement::Shares(_) => {
                    let mut send = vec![Vec::new(); comm.size()];
                    words.iter().for_each(|w| send[share_owner(n, w[0] as usize, comm.size())].extend(w));
                    drop(words);
                    comm.all_to_all_owned(send).concat()
                }
            };
            for w in got.chunks_exact(4) {
                let i = w[0] as usize - range.start;
                (rv[i].0[c], rv[i].1[c], dx[i][c]) = (w[1], w[2], w[3]);
            }
        }
        (Moved { range, rv }, dx)
    }

    /// The particles `place` gives this rank moved (collective); boundary particles get the
    /// displacement averaged over their lattice cell (up to 6³ samples), so the large-scale
    /// tidal field is kept. Also the rms displacement of the DM lattice (of all ranks).
    fn move_all(&self, lay: &ZoomLayout, lag: &Lagrangian, place: Placement) -> (Moved, f64) {
        let cell = self.grid.cell();
        let mut pts: Vec<Point> = lag.gas.iter().chain(&lag.dm).map(|q| (*q, lay.spacing, 1)).collect();
        let mut reach = lay.spacing;
        for (shell, s, _) in &lag.shells {
            let sub = ((s / cell).ceil() as usize).clamp(1, 6);
            pts.extend(shell.iter().map(|q| (*q, *s, sub)));
            reach = reach.max(*s);
        }
        // a point's samples lie within s/2 of it; its CIC nodes one plane further up
        let ghost = (0.5 * reach / cell).ceil() as usize + 2;
        let (moved, dx) = self.move_points(&pts, ghost, place);
        drop(pts);
        let (ng, nd) = (lag.gas.len(), lag.dm.len());
        let dm: Vec<f64> = (moved.range.start.max(ng)..moved.range.end.min(ng + nd))
            .map(|i| dx[i - moved.range.start].iter().map(|c| c * c).sum::<f64>())
            .collect();
        let psi_rms = (place.sum(&dm) / nd as f64).sqrt();
        (moved, psi_rms)
    }
}

/// rms linear density contrast on the grid scale at z_init, with a shell-crossing warning
/// above 0.5.
fn density_check(field: &LinearField, grid: &Grid, power: &PowerSpectrum, z: f64, warnings: &mut Vec<String>) -> f64 {
    let delta_rms = field.d1 * field::expected_mean_square(grid, |k: f64| power.p(k), 0.0, f64::INFINITY).sqrt();
    if delta_rms > 0.5 {
        warnings.push(format!(
            "rms linear density contrast {delta_rms:.3} on the grid scale ({:.3} comoving Mpc) at z_init = {z}: \
             second-order terms are not small; consider ic.lpt_order = 2 or an earlier z_init",
            grid.cell()
        ));
    }
    delta_rms
}

/// The particles a rank keeps (gas, DM, boundary; ids from 1 in the one-rank order, masses in
/// code units) with the sphere centre placed at the middle of a box holding every particle of
/// all ranks. Returns them, the box side and the centre. Collective.
fn assemble(lay: &ZoomLayout, lag: &Lagrangian, moved: &Moved, place: Placement) -> (Particles, f64, [f64; 3]) {
    let extent = moved.rv.iter().map(|(r, _)| r.iter().fold(0.0f64, |m, c| m.max(c.abs()))).fold(0.0, f64::max);
    let box_size = (2.0 * place.max(extent) * 1.02).ceil();
    let c = [0.5 * box_size; 3];
    let mut parts = Particles::new(3);
    for (i, (r, v)) in moved.range.clone().zip(&moved.rv) {
        let (kind, m_msun) = lag.particle(i, lay);
        parts.push(kind, i as u64 + 1, m_code(m_msun), [r[0] + c[0], r[1] + c[1], r[2] + c[2]], *v);
    }
    (parts, box_size, c)
}

/// M☉ → code mass (10¹⁰ M☉).
fn m_code(m_msun: f64) -> f64 {
    m_msun / 1e10
}

/// Gas thermal state (`ic.t_init_k`, else the adiabatic temperature at z_init, neutral) and
/// first guesses of ρ and h from the lattice spacing. Returns the temperature [K] and the
/// physical spacing [kpc].
fn set_gas_state(parts: &mut Particles, cfg: &Config, lay: &ZoomLayout, a: f64, units: &UnitSystem) -> (f64, f64) {
    let ic = &cfg.ic;
    let z = cfg.cosmology.z_init;
    let t_gas =
        if ic.t_init_k > 0.0 { ic.t_init_k } else { gas_temperature(z, cfg.cosmology.omega_b, cfg.cosmology.hubble) };
    let u = u_neutral(t_gas, cfg.sph.gamma, units);
    let d_phys = a * lay.spacing * MPC_KPC;
    let rho_gas = m_code(lay.m_gas) / d_phys.powi(3);
    let h_guess = 0.5 * (3.0 * cfg.sph.n_neighbours / (4.0 * PI)).cbrt() * d_phys;
    parts.gas.u.iter_mut().for_each(|x| *x = u);
    parts.gas.rho.iter_mut().for_each(|x| *x = rho_gas);
    parts.gas.h.iter_mut().for_each(|x| *x = h_guess);
    (t_gas, d_phys)
}

/// The seed magnetic field of the gas (`ic.b_kind`), from its own seed stream (collective:
/// its statistics are over the gas of all ranks).
#[allow(clippy::too_many_arguments)]
fn seed_field(
    parts: &mut Particles,
    cfg: &Config,
    centre: [f64; 3],
    spacing: f64,
    a: f64,
    units: &UnitSystem,
    place: Placement,
) -> anyhow::Result<seed::SeedInfo> {
    let ng = parts.n_gas();
    let gas = seed::GasSample { pos: &parts.pos[..ng], mass: &parts.mass[..ng], centre, spacing, a };
    let sph = crate::sph::SphParams::from_config(&cfg.sph, 3);
    let (b, seed_info) = seed::seed_gas(&cfg.ic, &sph, cfg.run.seed ^ 0xB0B0_B0B0, &gas, units, place)?;
    parts.gas.b = b;
    Ok(seed_info)
}

/// What the IC summary reports beyond the layout and the particles.
struct Notes<'a> {
    field: &'a LinearField<'a>,
    h_rate: f64,
    psi_rms: f64,
    delta_rms: f64,
    peak_nu: Option<f64>,
    site: Option<site::Site>,
    /// Gas, dark-matter and boundary particles of all ranks.
    counts: [usize; 3],
    m_bnd: (f64, f64),
    d_phys: f64,
    box_size: f64,
    centre: [f64; 3],
    t_gas: f64,
    seed: seed::SeedInfo,
    warnings: Vec<String>,
}

/// The IC summary (`frozenflux info`, the run log) of generated zoom ICs.
fn ic_info(cfg: &Config, lay: &ZoomLayout, cosmo: &Cosmology, units: &UnitSystem, n: Notes) -> IcInfo {
    let ic = &cfg.ic;
    let z = cfg.cosmology.z_init;
    let a = 1.0 / (1.0 + z);
    IcInfo {
        kind: if ic.kind == IcKind::Demo { "demo".into() } else { "zoom".into() },
        n_gas: n.counts[0],
        n_dm: n.counts[1],
        n_boundary: n.counts[2],
        mass_gas: m_code(lay.m_gas),
        mass_dm: m_code(lay.m_dm),
        mass_boundary: if n.m_bnd.1 > 0.0 { Some((m_code(n.m_bnd.0), m_code(n.m_bnd.1))) } else { None },
        mean_spacing: n.d_phys,
        mean_spacing_comoving: Some(lay.spacing * MPC_KPC),
        box_size: n.box_size,
        centre: n.centre,
        redshift: Some(z),
        scale_factor: Some(a),
        time: Some(cosmo.time(a, units)),
        hubble_rate: Some(n.h_rate),
        hubble: Some(cfg.cosmology.hubble),
        sigma8_input: Some(cfg.cosmology.sigma8),
        sigma8_measured: Some(n.field.sigma8_measured),
        sigma8_grid_expected: Some(n.field.sigma8_grid),
        growth_factor: Some(n.field.d1),
        displacement_rms_over_spacing: Some(n.psi_rms / lay.spacing),
        delta_rms_grid: Some(n.delta_rms),
        r_high_comoving_mpc: Some(lay.r_high),
        r_outer_comoving_mpc: Some(lay.r_outer),
        boundary_growth: Some(lay.growth),
        grid: Some(lay.grid),
        box_mpc: Some(lay.box_mpc),
        peak_height_sigma: n.peak_nu,
        site_mass_msun: n.site.as_ref().map(|s| s.mass),
        site_lagrangian_radius_mpc: n.site.as_ref().map(|s| s.r_lagrangian),
        target_mass_msun: lay.target_mass,
        gas_temperature_k: n.t_gas,
        b_kind: format!("{:?}", ic.b_kind).to_lowercase(),
        b_convention: if ic.b_comoving {
            "b_rms_gauss read as comoving B a^2; gas B is physical (x (1+z)^2)".into()
        } else {
            "b_rms_gauss read as physical".into()
        },
        seed: n.seed,
        warnings: n.warnings,
    }
}
