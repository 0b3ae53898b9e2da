//! Self-gravity: Plummer-softened pair force of eq. (2), direct summation and tree.
//!
//! * [`kernel`] — the pair force and potential (Plummer of eq. 2, GADGET-2 spline option) and the
//!   softened multipole expansion, as small pure functions.
//! * [`direct`] — [`DirectSum`], the O(N²) sum of eq. (2) (the paper's GRAPE), rayon-parallel and
//!   cache-blocked; the reference of every tree test.
//! * [`tree`] — [`TreeGravity`], an octree (particles in Morton order) with monopole + quadrupole
//!   moments and the GADGET-2 relative or Barnes–Hut geometric opening criterion.
//! * [`treepm`] — [`TreePm`], periodic TreePM: long range on an FFT mesh ([`pm`]), short range
//!   from the tree walk with erfc factors; validated against the Ewald sum of [`ewald`].
//!
//! Build a solver from the configuration with [`solver_from_config`] and give every particle its
//! softening with [`assign_softening`]. Both solvers are deterministic: each target's sum is
//! formed by one thread in a fixed source order, so results are bit-identical for any number of
//! threads.

pub mod direct;
pub mod ewald;
pub mod kernel;
pub mod plot;
pub mod pm;
pub mod real;
pub mod samples;
pub mod tree;
pub mod treepm;

pub use direct::DirectSum;
pub use kernel::SofteningKernel;
pub use tree::{ShortRange, TreeGravity, TreeParams};
pub use treepm::{TreePm, TreePmParams, TREEPM_GROUP_SIZE};

use crate::config::{BoundarySoftening, Config, GravityConfig, IcKind, Opening, Solver};
use crate::particles::{Kind, Particles};

/// A gravity solver: the integrator calls it once per (sub)step for the active particles.
///
/// For each `k`, `acc[k]` and `pot[k]` receive the acceleration and potential (per unit mass,
/// including G) of particle `active[k]` due to *all* particles (source = every particle in `p`).
/// A particle does not act on itself; softenings are taken from `p.softening`.
pub trait GravitySolver: Send + Sync {
    /// Name printed at start-up (e.g. "tree (relative opening, tol 0.005)").
    fn name(&self) -> String;
    /// Compute accelerations and potentials of `active` particles.
    fn compute(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]);
    /// Particle–particle plus particle–node interactions of the last [`compute`](Self::compute)
    /// call (direct summation: (N−1) per active particle). Cost diagnostics; 0 if not counted.
    fn interactions(&self) -> u64 {
        0
    }
    /// State carried from one call to the next that changes later results (a tree kept between
    /// rebuilds, the relative criterion's old accelerations, a PM mesh), for exact restarts.
    /// Stateless solvers keep the default (an empty record).
    fn save_state(&self) -> crate::io::checkpoint::Record<'_> {
        crate::io::checkpoint::Record::new()
    }
    /// Restore what [`save_state`](Self::save_state) returned, for the particles `p` it was
    /// saved with (a solver of the same configuration).
    fn restore_state(&mut self, _state: &crate::io::checkpoint::Record, _p: &Particles) -> Result<(), String> {
        Ok(())
    }
}

/// The solver selected by `[gravity]`, with gravitational constant `g` (from the unit system);
/// `None` when `solver = "none"`, and for TreePM without `gravity.box_size` or with a bad mesh
/// (use [`solver_for_box`] to get the reason).
pub fn solver_from_config(cfg: &GravityConfig, g: f64) -> Option<Box<dyn GravitySolver>> {
    solver_for_box(cfg, g, cfg.box_size).ok().flatten()
}

/// [`solver_from_config`] for a periodic box of side `box_size` (comoving, code length units;
/// used by TreePM only), with the reason when TreePM cannot be set up.
pub fn solver_for_box(cfg: &GravityConfig, g: f64, box_size: f64) -> Result<Option<Box<dyn GravitySolver>>, String> {
    Ok(match cfg.solver {
        Solver::None => None,
        Solver::Direct => Some(Box::new(DirectSum::new(g, cfg.softening_kernel))),
        Solver::Tree => Some(Box::new(TreeGravity::new(TreeParams::from_config(cfg, g)))),
        Solver::Treepm => {
            check_treepm_box(cfg, box_size)?;
            Some(Box::new(TreePm::new(treepm_params(cfg, g, box_size))))
        }
    })
}

/// Why TreePM of `[gravity]` cannot run in a periodic box of side `box_size`, if it cannot.
fn check_treepm_box(cfg: &GravityConfig, box_size: f64) -> Result<(), String> {
    if box_size <= 0.0 {
        return Err("gravity.solver = \"treepm\" needs a periodic box: set gravity.box_size".into());
    }
    if !cfg.pm_grid.is_multiple_of(2) {
        return Err(format!("gravity.pm_grid = {} must be even", cfg.pm_grid));
    }
    let rcut = cfg.rcut * cfg.asmth * box_size / cfg.pm_grid as f64;
    if rcut >= 0.25 * box_size {
        return Err(format!(
            "TreePM cut-off rcut·asmth·L/pm_grid = {rcut} must be below a quarter of the box {box_size}: use a \
             finer pm_grid"
        ));
    }
    Ok(())
}

/// The self-gravity of particles cut among ranks (the integrator on domains): the tree
/// solver's, or TreePM's (its short range on the distributed tree, its long range in slabs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DomainGravity {
    /// [`TreeGravity`] with these parameters.
    Tree(TreeParams),
    /// [`TreePm`] with these parameters.
    TreePm(TreePmParams),
}

impl DomainGravity {
    /// The solver of `[gravity]` (gravitational constant `g`, periodic box of side `box_size` for
    /// TreePM) if it can run on domains: the tree solver and TreePM. None for the others (and
    /// when TreePM cannot be set up: [`solver_for_box`] says why).
    pub fn from_config(cfg: &GravityConfig, g: f64, box_size: f64) -> Option<Self> {
        match cfg.solver {
            Solver::Tree => Some(Self::Tree(TreeParams::from_config(cfg, g))),
            Solver::Treepm if check_treepm_box(cfg, box_size).is_ok() => {
                Some(Self::TreePm(treepm_params(cfg, g, box_size)))
            }
            _ => None,
        }
    }

    /// The parameters of the tree walk (TreePM: its short range).
    pub fn walk(&self) -> TreeParams {
        match self {
            Self::Tree(prm) => *prm,
            Self::TreePm(prm) => prm.short_range_tree(),
        }
    }
}

impl From<TreeParams> for DomainGravity {
    fn from(prm: TreeParams) -> Self {
        Self::Tree(prm)
    }
}

/// TreePM's parameters from `[gravity]`, `g` and the box side (checked by [`solver_for_box`]).
fn treepm_params(cfg: &GravityConfig, g: f64, box_size: f64) -> TreePmParams {
    TreePmParams {
        tree: TreeParams::from_config(cfg, g),
        box_size,
        pm_grid: cfg.pm_grid,
        asmth: cfg.asmth,
        rcut: cfg.rcut,
        pm_min_active: cfg.pm_min_active,
    }
}

impl TreeParams {
    /// Tree parameters from `[gravity]` and the gravitational constant `g`.
    pub fn from_config(cfg: &GravityConfig, g: f64) -> Self {
        TreeParams {
            g,
            kernel: cfg.softening_kernel,
            opening: cfg.opening,
            err_tol_force_acc: cfg.err_tol_force_acc,
            theta: cfg.theta,
            leaf_size: cfg.leaf_size,
            short_range: None,
            rebuild_fraction: cfg.tree_rebuild_fraction,
            group_size: tree::DEFAULT_GROUP_SIZE,
        }
    }
}

/// Softening of a particle of `kind` from the per-type keys of `[gravity]`.
pub fn type_softening(cfg: &GravityConfig, kind: Kind) -> f64 {
    match kind {
        Kind::Gas => cfg.softening_gas,
        Kind::DarkMatter => cfg.softening_dm,
        Kind::Boundary => cfg.softening_boundary,
    }
}

/// Set `p.softening` from `[gravity]`: the per-type ε, times (m / m_min,type)^(1/3) when
/// `softening_mass_scaling` is on (so heavier particles of a type get proportionally larger ε at
/// fixed "density" m/ε³). With `boundary_softening = "mass-scaled"` the boundary particles get
/// ε = ε_dm (m / m_dm)^(1/3) relative to the lightest dark-matter particle, as GADGET-4 and MUSIC
/// zooms do: a heavy boundary particle then scatters high-resolution matter no more than the
/// dark matter does. "auto" is "fixed" here; [`assign_softening_for_run`] resolves it.
pub fn assign_softening(p: &mut Particles, cfg: &GravityConfig) {
    let minima = mass_minima(p);
    assign_softening_with(p, cfg, minima);
}

/// The smallest mass of each kind of [`Kind::ALL`] (infinite for a kind `p` lacks): what
/// [`assign_softening`] scales by, to be reduced over the ranks when each holds a share.
pub fn mass_minima(p: &Particles) -> [f64; 3] {
    Kind::ALL.map(|kind| p.mass[p.range(kind)].iter().cloned().fold(f64::INFINITY, f64::min))
}

/// [`assign_softening`] scaled by the smallest masses `minima` of each kind of all the
/// particles ([`mass_minima`]), of which `p` may be a share.
pub fn assign_softening_with(p: &mut Particles, cfg: &GravityConfig, minima: [f64; 3]) {
    let m_dm = minima[1];
    let scaled_boundary = cfg.boundary_softening == BoundarySoftening::MassScaled && m_dm.is_finite();
    for (kind, m_min) in Kind::ALL.into_iter().zip(minima) {
        let r = p.range(kind);
        let eps = type_softening(cfg, kind);
        for i in r {
            p.softening[i] = if kind == Kind::Boundary && scaled_boundary {
                cfg.softening_dm * (p.mass[i] / m_dm).cbrt()
            } else if cfg.softening_mass_scaling {
                eps * (p.mass[i] / m_min).cbrt()
            } else {
                eps
            };
        }
    }
}

/// The `[gravity]` section with `boundary_softening = "auto"` resolved for the run's ICs:
/// mass-scaled for generated zooms (`ic.kind` = "zoom" or "demo"), fixed otherwise.
pub fn resolved_gravity(cfg: &Config) -> GravityConfig {
    let mut g = cfg.gravity.clone();
    if g.boundary_softening == BoundarySoftening::Auto {
        g.boundary_softening = match cfg.ic.kind {
            IcKind::Zoom | IcKind::Demo => BoundarySoftening::MassScaled,
            _ => BoundarySoftening::Fixed,
        };
    }
    g
}

/// [`assign_softening`] with the run's resolved `[gravity]` ([`resolved_gravity`]).
pub fn assign_softening_for_run(p: &mut Particles, cfg: &Config) {
    assign_softening(p, &resolved_gravity(cfg));
}

/// [`assign_softening_for_run`] scaled by the smallest masses `minima` of all the particles,
/// of which `p` may be a share ([`assign_softening_with`]).
pub fn assign_softening_for_run_with(p: &mut Particles, cfg: &Config, minima: [f64; 3]) {
    assign_softening_with(p, &resolved_gravity(cfg), minima);
}

/// Gravitational potential energy W = ½ Σ m_i Φ_i, with Φ the potential of every particle
/// (`pot[i]` for particle `i`, as returned by a solver called with all particles active).
pub fn potential_energy(p: &Particles, pot: &[f64]) -> f64 {
    0.5 * p.mass.iter().zip(pot).map(|(m, f)| m * f).sum::<f64>()
}

/// Convenience: accelerations and potentials of *all* particles with `solver`.
pub fn compute_all(solver: &mut dyn GravitySolver, p: &Particles) -> (Vec<[f64; 3]>, Vec<f64>) {
    let active: Vec<usize> = (0..p.len()).collect();
    let mut acc = vec![[0.0; 3]; p.len()];
    let mut pot = vec![0.0; p.len()];
    solver.compute(p, &active, &mut acc, &mut pot);
    (acc, pot)
}

/// Human-readable name of an opening criterion with its parameter.
pub fn opening_name(opening: Opening, err_tol: f64, theta: f64) -> String {
    match opening {
        Opening::Relative => format!("relative opening, tol {err_tol}, first pass θ = {theta}"),
        Opening::Geometric => format!("geometric opening, θ = {theta}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn softening_per_type_and_mass_scaled() {
        let mut p = Particles::new(3);
        p.push(Kind::Gas, 0, 1.0, [0.0; 3], [0.0; 3]);
        p.push(Kind::DarkMatter, 1, 2.0, [1.0, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::DarkMatter, 2, 16.0, [2.0, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::Boundary, 3, 5.0, [3.0, 0.0, 0.0], [0.0; 3]);
        let mut cfg =
            GravityConfig { softening_gas: 0.1, softening_dm: 0.2, softening_boundary: 0.5, ..Default::default() };
        assign_softening(&mut p, &cfg);
        assert_eq!(p.softening, vec![0.1, 0.2, 0.2, 0.5]);
        cfg.softening_mass_scaling = true;
        assign_softening(&mut p, &cfg);
        assert!((p.softening[2] - 0.4).abs() < 1e-12, "(16/2)^(1/3) = 2");
        assert_eq!(p.softening[1], 0.2);
    }

    #[test]
    fn boundary_softening_scales_with_mass_relative_to_dark_matter() {
        let mut p = Particles::new(3);
        p.push(Kind::Gas, 0, 0.1, [0.0; 3], [0.0; 3]);
        p.push(Kind::DarkMatter, 1, 2.0, [1.0, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::Boundary, 2, 54.0, [3.0, 0.0, 0.0], [0.0; 3]);
        p.push(Kind::Boundary, 3, 2000.0, [4.0, 0.0, 0.0], [0.0; 3]);
        let mut cfg = Config::default();
        cfg.gravity.softening_dm = 0.2;
        cfg.gravity.softening_boundary = 0.5;
        // The demo (and any zoom) resolves "auto" to mass-scaled: ε = 0.2 (m/2)^(1/3).
        assign_softening_for_run(&mut p, &cfg);
        assert!((p.softening[2] - 0.6).abs() < 1e-12 && (p.softening[3] - 2.0).abs() < 1e-12, "{:?}", p.softening);
        assert_eq!(p.softening[1], 0.2);
        // ICs from a file keep the per-type value (GADGET's type 2 is a disk there).
        cfg.ic.kind = IcKind::File;
        assign_softening_for_run(&mut p, &cfg);
        assert_eq!(&p.softening[2..], &[0.5, 0.5]);
        cfg.gravity.boundary_softening = BoundarySoftening::MassScaled;
        assign_softening_for_run(&mut p, &cfg);
        assert!((p.softening[3] - 2.0).abs() < 1e-12);
    }

    #[test]
    fn config_selects_solver() {
        let mut cfg = GravityConfig::default();
        assert!(solver_from_config(&cfg, 1.0).is_some_and(|s| s.name().starts_with("tree")));
        cfg.solver = Solver::Direct;
        assert!(solver_from_config(&cfg, 1.0).is_some_and(|s| s.name().starts_with("direct")));
        cfg.solver = Solver::None;
        assert!(solver_from_config(&cfg, 1.0).is_none());
    }

    #[test]
    fn two_body_potential_energy() {
        let mut p = Particles::new(3);
        p.push(Kind::DarkMatter, 0, 2.0, [0.0; 3], [0.0; 3]);
        p.push(Kind::DarkMatter, 1, 3.0, [3.0, 4.0, 0.0], [0.0; 3]);
        let mut s = DirectSum::new(1.0, SofteningKernel::Plummer);
        let (acc, pot) = compute_all(&mut s, &p);
        // W = −G m1 m2 / r = −6/5; a_0 = G m_1 / r² toward particle 1.
        assert!((potential_energy(&p, &pot) + 1.2).abs() < 1e-14);
        assert!((acc[0][0] - 3.0 / 25.0 * 0.6).abs() < 1e-14 && (acc[0][1] - 3.0 / 25.0 * 0.8).abs() < 1e-14);
        assert!((acc[1][0] + 2.0 / 25.0 * 0.6).abs() < 1e-14);
    }
}
