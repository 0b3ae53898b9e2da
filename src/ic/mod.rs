//! Initial conditions: Gaussian random fields, Zel'dovich/2LPT displacements, the zoom sphere
//! with boundary shells (M-8), seed magnetic fields (M-9) and the observers' toy cluster.
//!
//! Entry point: [`generate`] for `ic.kind` = "demo", "zoom" or "toy-cluster". Reusable pieces:
//! [`field::divergence_free_field`] (Gaussian solenoidal vector field with a user spectrum and
//! k band) + [`field::sample_vector`] (CIC sampling), [`field::gaussian_scalar_spectrum`],
//! [`field::zeldovich_displacement`], [`field::measure_power`].
//!
//! Coordinates of cosmological ICs are **physical** kpc about a centre in the middle of the box
//! `IcInfo::box_size` (all positive), velocities include the Hubble flow about that centre
//! (the paper's way); [`peculiar_velocities`] and [`gadget_comoving`] convert.

pub mod fft;
pub mod field;
pub mod seed;
pub mod site;
pub mod slab;
pub mod toy;
pub mod zoom;

use crate::config::{Config, IcKind};
use crate::parallel::{Comm, Placement};
use crate::particles::Particles;

/// What `frozenflux info` / the log should say about generated ICs (code units unless named).
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct IcInfo {
    /// "demo", "zoom" or "toy-cluster".
    pub kind: String,
    /// Gas particles.
    pub n_gas: usize,
    /// High-resolution dark-matter particles.
    pub n_dm: usize,
    /// Boundary particles.
    pub n_boundary: usize,
    /// Gas particle mass.
    pub mass_gas: f64,
    /// Dark-matter particle mass.
    pub mass_dm: f64,
    /// Lightest and heaviest boundary particle mass.
    pub mass_boundary: Option<(f64, f64)>,
    /// Mean interparticle spacing of the high-resolution (or toy) gas, physical.
    pub mean_spacing: f64,
    /// Same, comoving (cosmological ICs).
    pub mean_spacing_comoving: Option<f64>,
    /// Side of the box holding every particle (physical, positions in [0, box_size)).
    pub box_size: f64,
    /// Centre of the sphere.
    pub centre: [f64; 3],
    /// Starting redshift.
    pub redshift: Option<f64>,
    /// Starting scale factor.
    pub scale_factor: Option<f64>,
    /// Cosmic time t(z_init) in code units.
    pub time: Option<f64>,
    /// Hubble rate H(z_init) used for the Hubble flow, code units.
    pub hubble_rate: Option<f64>,
    /// Dimensionless Hubble constant.
    pub hubble: Option<f64>,
    /// Requested σ8.
    pub sigma8_input: Option<f64>,
    /// σ8 of the realised grid field (z = 0 linear).
    pub sigma8_measured: Option<f64>,
    /// σ8 the grid modes should give on average (input spectrum restricted to the grid).
    pub sigma8_grid_expected: Option<f64>,
    /// Linear growth factor D(z_init), D(1) = 1.
    pub growth_factor: Option<f64>,
    /// rms displacement of the high-resolution DM over the lattice spacing.
    pub displacement_rms_over_spacing: Option<f64>,
    /// rms linear density contrast of the grid field at z_init.
    pub delta_rms_grid: Option<f64>,
    /// High-resolution radius, comoving Mpc.
    pub r_high_comoving_mpc: Option<f64>,
    /// Outer boundary radius, comoving Mpc.
    pub r_outer_comoving_mpc: Option<f64>,
    /// Boundary mass growth factor per shell.
    pub boundary_growth: Option<f64>,
    /// Density FFT grid cells per side.
    pub grid: Option<usize>,
    /// Parent box side, comoving Mpc.
    pub box_mpc: Option<f64>,
    /// Height ν = δ/σ of the smoothed peak the sphere is centred on (resimulation).
    pub peak_height_sigma: Option<f64>,
    /// Halo mass [M☉] the resimulation site is predicted to form by z_final (`resim_select = "mass"`).
    pub site_mass_msun: Option<f64>,
    /// Lagrangian radius of that mass, comoving Mpc.
    pub site_lagrangian_radius_mpc: Option<f64>,
    /// Requested halo mass range [M☉].
    pub target_mass_msun: Option<(f64, f64)>,
    /// Initial gas temperature [K].
    pub gas_temperature_k: f64,
    /// Seed-field kind.
    pub b_kind: String,
    /// Seed-field convention (comoving / physical).
    pub b_convention: String,
    /// Seed-field statistics.
    pub seed: seed::SeedInfo,
    /// Warnings about the set-up (also logged).
    pub warnings: Vec<String>,
}

impl IcInfo {
    /// Human-readable summary lines (what `frozenflux info` prints for an IC).
    pub fn lines(&self) -> Vec<String> {
        let mut v = vec![
            format!("kind: {}", self.kind),
            format!("particles: gas {}, dark matter {}, boundary {}", self.n_gas, self.n_dm, self.n_boundary),
            format!("masses [1e10 Msun]: gas {:.6e}, dm {:.6e}", self.mass_gas, self.mass_dm),
        ];
        if let Some((a, b)) = self.mass_boundary {
            v.push(format!("boundary masses [1e10 Msun]: {a:.4e} .. {b:.4e}"));
        }
        v.push(format!("mean interparticle spacing: {:.3} kpc physical", self.mean_spacing));
        if let Some(s) = self.mean_spacing_comoving {
            v.push(format!("mean interparticle spacing: {s:.3} kpc comoving"));
        }
        v.push(format!("box: {:.3} kpc (centre {:?})", self.box_size, self.centre));
        if let (Some(z), Some(t), Some(h)) = (self.redshift, self.time, self.hubble_rate) {
            v.push(format!("redshift {z}, time t(z) = {t:.6e} code units, H(z) = {h:.6e} code units"));
        }
        if let (Some(r1), Some(r2)) = (self.r_high_comoving_mpc, self.r_outer_comoving_mpc) {
            v.push(format!("high-res radius {r1:.3} Mpc comoving, outer radius {r2:.3} Mpc comoving"));
        }
        if let (Some(a), Some(b), Some(c)) = (self.sigma8_input, self.sigma8_measured, self.sigma8_grid_expected) {
            v.push(format!("sigma8: input {a}, measured on grid {b:.4} (expected from grid modes {c:.4})"));
        }
        if let (Some(d), Some(s)) = (self.delta_rms_grid, self.displacement_rms_over_spacing) {
            v.push(format!("rms linear delta on the grid {d:.3}, rms displacement {s:.3} x lattice spacing"));
        }
        if let Some(nu) = self.peak_height_sigma {
            v.push(format!("centred on a {nu:.2} sigma peak of the smoothed parent field"));
        }
        if let (Some(m), Some(r), Some((lo, hi))) =
            (self.site_mass_msun, self.site_lagrangian_radius_mpc, self.target_mass_msun)
        {
            let frac = self.r_high_comoving_mpc.map_or(String::new(), |rh| format!(" = {:.3} r_high", r / rh));
            v.push(format!(
                "zoom site: predicted halo {m:.3e} Msun (target {lo:.3e}..{hi:.3e}), Lagrangian radius {r:.2} Mpc comoving{frac}"
            ));
        }
        v.push(format!("gas temperature {:.4} K", self.gas_temperature_k));
        v.push(format!(
            "seed field: {} ({}), rms B = {:.4e} G physical, {:.4e} G comoving, max |div B| = {:.3e} G/cm (relative {:.2e})",
            self.b_kind,
            self.b_convention,
            self.seed.b_rms_physical_gauss,
            self.seed.b_rms_comoving_gauss,
            self.seed.div_b_max_gauss_per_cm,
            self.seed.div_b_relative
        ));
        v.extend(self.seed.lines());
        for w in &self.warnings {
            v.push(format!("warning: {w}"));
        }
        v
    }
}

/// Generate initial conditions for `ic.kind` = "demo", "zoom" or "toy-cluster" on this process
/// alone.
pub fn generate(cfg: &Config) -> anyhow::Result<(Particles, IcInfo)> {
    generate_whole(cfg)
}

/// [`generate`] with the zoom's displacement grids shared over the ranks of `comm` (collective:
/// every rank calls it and gets every particle, bit-identical to [`generate`]). Memory per rank
/// of the grids falls with the rank count; the particles, the parent grid of the site search
/// and a chaotic seed's grid are whole on every rank.
pub fn generate_on(cfg: &Config, comm: &dyn Comm) -> anyhow::Result<(Particles, IcInfo)> {
    match cfg.ic.kind {
        IcKind::Demo | IcKind::Zoom => zoom::generate(cfg, Placement::Whole(comm)),
        _ => generate_whole(cfg),
    }
}

/// [`generate_on`] where each rank keeps only its [`crate::parallel::share_of`] the one-rank
/// order (collective): the particles, and the one-rank index of its first. The zoom moves each
/// particle where its grid slab is and sends it to its share's rank, so no rank holds every
/// particle (the Lagrangian lattices, the site search's parent grid, a 2LPT field and a chaotic
/// seed's grid are still whole on each; the toy cluster is made whole, then cut). The summary
/// is that of all ranks' particles, and every particle one rank's bits.
pub fn generate_share(cfg: &Config, comm: &dyn Comm) -> anyhow::Result<(Particles, IcInfo, usize)> {
    let place = Placement::Shares(comm);
    match cfg.ic.kind {
        IcKind::Demo | IcKind::Zoom => {
            let (p, info) = zoom::generate(cfg, place)?;
            let n = place.count(p.len());
            Ok((p, info, place.range(n).start))
        }
        _ => {
            let (mut p, info) = generate_whole(cfg)?;
            let range = place.range(p.len());
            p.keep_range(range.clone());
            Ok((p, info, range.start))
        }
    }
}

/// The generators that make every particle on each rank alone.
fn generate_whole(cfg: &Config) -> anyhow::Result<(Particles, IcInfo)> {
    match cfg.ic.kind {
        IcKind::Demo | IcKind::Zoom => zoom::generate(cfg, Placement::Whole(&crate::parallel::Serial)),
        IcKind::ToyCluster => toy::generate(cfg),
        IcKind::File => anyhow::bail!("ic.kind = \"file\": read ic.file with the io module, not ic::generate"),
    }
}

/// Peculiar velocities v − H (r − centre) of a particle set with the Hubble flow included.
pub fn peculiar_velocities(p: &Particles, centre: [f64; 3], hubble_rate: f64) -> Vec<[f64; 3]> {
    p.pos.iter().zip(&p.vel).map(|(r, v)| [0, 1, 2].map(|c| v[c] - hubble_rate * (r[c] - centre[c]))).collect()
}

/// Per-particle 3-vectors (positions or velocities).
pub type Vectors = Vec<[f64; 3]>;

/// GADGET-style comoving coordinates and velocities of physical ICs: positions r/a in kpc/h
/// (so the comoving box is `box_size`·hubble/a) and velocities v_pec/√a in km/s.
pub fn gadget_comoving(p: &Particles, info: &IcInfo) -> anyhow::Result<(Vectors, Vectors)> {
    let (Some(a), Some(h), Some(hr)) = (info.scale_factor, info.hubble, info.hubble_rate) else {
        anyhow::bail!("gadget_comoving needs cosmological ICs (scale factor, hubble and H(z) in IcInfo)");
    };
    let pos = p.pos.iter().map(|r| r.map(|x| x / a * h)).collect();
    let vel = peculiar_velocities(p, info.centre, hr).into_iter().map(|v| v.map(|x| x / a.sqrt())).collect();
    Ok((pos, vel))
}
