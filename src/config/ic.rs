//! `[ic]`: where the initial conditions come from.
use super::{above, at_least, range};
use serde::{Deserialize, Serialize};

/// Source of the initial conditions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum IcKind {
    /// The built-in demo cluster: the zoom generator with the small default counts (seconds to generate).
    Demo,
    /// Read `ic.file` (GADGET format 1 or GADGET-style HDF5).
    File,
    /// The paper's zoom sphere: high-resolution gas + DM inside boundary shells.
    Zoom,
    /// The observers' toy cluster: a β-model gas sphere with a scaled Gaussian random field.
    ToyCluster,
}

/// Seed magnetic field of the cosmological ICs (paper section 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SeedField {
    /// No magnetic field.
    None,
    /// Homogeneous field along `ic.b_axis`.
    Homogeneous,
    /// Chaotic Gaussian field with P_B(k) = A0 k^α, k·B_k = 0.
    Chaotic,
}

/// How the resimulation chooses the zoom site in the parent box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ResimSelect {
    /// A peak predicted (spherical collapse, excursion set) to form a halo in the target mass
    /// range by z_final, with its Lagrangian sphere inside the high-resolution region.
    Mass,
    /// The highest peak of the field smoothed with a Gaussian of `resim_smoothing_mpc`.
    HighestPeak,
}

/// A coordinate axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

impl Axis {
    /// Component index 0, 1, 2.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

crate::section! {
    /// Initial conditions.
    pub struct IcConfig("ic") {
        /// Source: "demo" (small zoom cluster), "file" (read ic.file), "zoom" (the paper's zoom sphere) or "toy-cluster".
        kind: IcKind = IcKind::Demo;
        /// IC file to read when kind = "file" (GADGET format-1 binary or HDF5), relative to the parameter file.
        file: String = String::new();
        /// Number of high-resolution dark-matter particles (gas: the same number); toy-cluster: number of gas particles.
        n_high_res: usize = 4096, range(1, 1 << 34);
        /// Number of boundary particles in the outer shells (paper: ~20000).
        n_boundary: usize = 2048, range(0, 1 << 34);
        /// Dark-matter to gas particle-mass ratio in the high-resolution region (paper: 20).
        dm_gas_mass_ratio: f64 = 20.0, above(0.0);
        /// High-resolution dark-matter particle mass in Msun (paper: 3.2e11; default 8x that, so the demo's 4096 cells hold a clean ~1e15 Msun cluster).
        dm_mass_msun: f64 = 2.56e12, above(0.0);
        /// Outer radius of the boundary region over the high-resolution radius (paper: ~20 Mpc / ~4.8 Mpc).
        boundary_radius_ratio: f64 = 3.0, range(1.01, 100.0);
        /// Number of boundary shells; particle mass grows geometrically from shell to shell.
        n_shells: usize = 3, range(1, 64);
        /// FFT cells per side of the density grid (0 = auto: cell = high-res lattice spacing).
        grid: usize = 0, range(0, 2048);
        /// Comoving side of the periodic parent box in Mpc (0 = auto: the outer boundary diameter).
        box_mpc: f64 = 0.0, at_least(0.0);
        /// Lagrangian perturbation order: 1 (Zel'dovich) or 2 (2LPT).
        lpt_order: usize = 1, range(1, 2);
        /// Resimulation: centre the zoom sphere on a site of the parent box chosen by ic.resim_select (false: the box centre).
        resim: bool = true;
        /// Site: "mass" (a peak predicted to collapse into a halo of target_mass_min..max_msun by z_final) or "highest-peak".
        resim_select: ResimSelect = ResimSelect::Mass;
        /// FFT cells per side of the low-resolution parent grid searched for the site (same large-scale modes).
        resim_parent_grid: usize = 64, range(8, 1024);
        /// resim_select = "highest-peak": Gaussian smoothing radius, comoving Mpc (0 = half the high-resolution radius).
        resim_smoothing_mpc: f64 = 0.0, at_least(0.0);
        /// resim_select = "mass": smallest predicted halo mass in Msun (0 = auto: target_mass_max_msun / 4).
        target_mass_min_msun: f64 = 0.0, at_least(0.0);
        /// resim_select = "mass": largest predicted halo mass in Msun (0 = auto: the most the high-resolution region holds).
        target_mass_max_msun: f64 = 0.0, at_least(0.0);
        /// Lagrangian radius (3M/4πρ̄)^(1/3) of target_mass_max_msun over the high-resolution radius: at most this (margin).
        lagrangian_margin: f64 = 0.55, range(0.05, 1.0);
        /// Initial gas temperature in K (0 = CMB-coupled until thermal decoupling, adiabatic after).
        t_init_k: f64 = 0.0, at_least(0.0);
        /// Seed magnetic field: "none", "homogeneous" or "chaotic" (the demo's; the paper ran both).
        b_kind: SeedField = SeedField::Chaotic;
        /// Seed magnetic-field rms strength <B²>^½ in Gauss at z_init (comoving B a² unless b_comoving = false; paper: 1e-9).
        b_rms_gauss: f64 = 1e-9, range(0.0, 1.0);
        /// Read b_rms_gauss as a comoving field B a² (true, B_phys = B (1+z)²) or as physical (false).
        b_comoving: bool = true;
        /// Direction of the homogeneous seed field: "x", "y" or "z".
        b_axis: Axis = Axis::X;
        /// Exponent α of the chaotic field's spectrum per Fourier mode, <|B_k|²> = A0 k^α (paper: 5/3; Kolmogorov E(k) ∝ k^-5/3 is -11/3).
        b_alpha: f64 = 5.0 / 3.0, range(-6.0, 6.0);
        /// FFT cells per side of the seed-field grid (zoom: the shortest wavelength must span >= 6 cells).
        b_grid: usize = 64, range(8, 1024);
        /// Zoom: shortest wavelength of the chaotic seed in mean gas-particle spacings at z_init (the band's short end).
        b_lambda_min_spacings: f64 = 4.0, range(2.0, 1000.0);
        /// Shortest wavelength in physical kpc at z_init (0 = zoom: b_lambda_min_spacings spacings, toy: 2 grid cells); zoom: refused below that.
        b_lambda_min_kpc: f64 = 0.0, at_least(0.0);
        /// Longest wavelength of the chaotic field in physical kpc at z_init (0 = the seed grid's box).
        b_lambda_max_kpc: f64 = 0.0, at_least(0.0);
        /// Toy cluster: β-model core radius r_c in kpc.
        toy_r_core_kpc: f64 = 150.0, above(0.0);
        /// Toy cluster: β-model slope β of n_e = n_e0 (1 + r²/r_c²)^(-3β/2).
        toy_beta: f64 = 2.0 / 3.0, range(0.1, 3.0);
        /// Toy cluster: central electron density n_e0 in cm^-3.
        toy_n_e0: f64 = 3e-3, above(0.0);
        /// Toy cluster: outer radius of the gas sphere in kpc.
        toy_r_max_kpc: f64 = 1500.0, above(0.0);
        /// Toy cluster: isothermal gas temperature in K.
        toy_t_kelvin: f64 = 5e7, above(0.0);
        /// Toy cluster: central field strength <B²>^½ in Gauss.
        toy_b0_gauss: f64 = 3e-6, at_least(0.0);
        /// Toy cluster: field scaling B ∝ n_e^η.
        toy_eta: f64 = 0.5, range(0.0, 3.0);
    }
}
