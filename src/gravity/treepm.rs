//! TreePM periodic gravity (GADGET-2, Springel 2005 section 3.2): the Newtonian potential of a
//! periodic cube is split in Fourier space as φ̂ = φ̂ exp(−k² r_s²) + φ̂ (1 − exp(−k² r_s²)).
//! The long-range part comes from the mesh ([`PmMesh`]), the short-range part from the octree
//! walk of [`TreeGravity`] in its periodic short-range mode ([`ShortRange`]: minimum images,
//! pair and node terms times erfc-type factors, nothing beyond `r_cut`).
//!
//! r_s = `asmth` × mesh spacing (GADGET-2: 1.25), r_cut = `rcut` × r_s (GADGET-2: 4.5).
//!
//! **Mesh updates.** The long-range field is smooth on scales ≳ r_s and changes on the Hubble
//! time, so, like GADGET-2's separate PM step, it is not recomputed for small active sets: the
//! mesh is solved again when at least `pm_min_active` of all particles are active (always at the
//! start of every time-step block, where every particle is active) and otherwise the last
//! mesh potential is interpolated at the current positions.
//!
//! **Potential.** Φ = mesh potential + short-range sum + 4πG ρ̄ r_s² (the short-range kernel's
//! share of the neutralising background, so that Φ matches the Ewald potential whose mean over
//! the box vanishes) + G m/(r_s√π) (the short-range kernel's finite self term,
//! lim_{r→0} (1 − erfc(r/2r_s))/r); the mesh part contains the particle's own smoothed
//! self-potential, so the sum is the Ewald potential including the self-image term.

pub mod dist;

use super::pm::PmMesh;
use super::tree::{ShortRange, TreeGravity, TreeParams};
use super::GravitySolver;
use crate::particles::Particles;
use rayon::prelude::*;

/// Parameters of [`TreePm`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreePmParams {
    /// Tree parameters of the short-range walk (its `short_range` field is set by [`TreePm`]).
    pub tree: TreeParams,
    /// Side of the periodic cube (positions in [0, L)).
    pub box_size: f64,
    /// Mesh points per side.
    pub pm_grid: usize,
    /// Split scale in mesh cells (GADGET-2's ASMTH, 1.25).
    pub asmth: f64,
    /// Short-range cut-off in units of r_s (GADGET-2's RCUT, 4.5).
    pub rcut: f64,
    /// Re-solve the mesh when at least this fraction of the particles is active.
    pub pm_min_active: f64,
}

/// TreePM solver for a periodic cube.
#[derive(Debug)]
pub struct TreePm {
    params: TreePmParams,
    tree: TreeGravity,
    pm: PmMesh,
    solved: bool,
    mesh_solves: u64,
}

/// Walk group size of the short-range tree (see [`TreePm::new`]).
pub const TREEPM_GROUP_SIZE: usize = 32;

impl TreePmParams {
    /// Split scale r_s: `asmth` mesh spacings.
    pub fn rs(&self) -> f64 {
        self.asmth * (self.box_size / self.pm_grid as f64)
    }

    /// The short-range walk's tree parameters; panics if the cut-off is not well inside the box
    /// (r_cut < L/4).
    pub fn short_range_tree(&self) -> TreeParams {
        let rs = self.rs();
        let r_cut = self.rcut * rs;
        assert!(r_cut < 0.25 * self.box_size, "TreePM cut-off {r_cut} must be below a quarter of the box");
        let sr = ShortRange { box_size: self.box_size, rs, r_cut };
        // Walks grouped by 32: with the lists evaluated in SIMD lanes (tree/lanes.rs), which hold
        // only the particles within the cut-off of the group's box, the extra interactions of a
        // group's conservative list cost less than the walks they save (docs/performance/gravity.md:
        // lcdm_gas 251.5 s per particle; in f32 lanes 108.5 s at group 16, 100.1 s at 32, 101.0 s at 64).
        TreeParams { short_range: Some(sr), group_size: TREEPM_GROUP_SIZE, ..self.tree }
    }

    /// The empty mesh of the long range.
    fn mesh(&self) -> PmMesh {
        PmMesh::new(self.pm_grid, self.box_size, self.rs(), self.tree.g)
    }

    /// Whether a call with `active` of `n` particles active solves the mesh again (module docs).
    fn mesh_due(&self, solved: bool, active: usize, n: usize) -> bool {
        !solved || active as f64 >= self.pm_min_active * n as f64
    }

    /// The potential's constant terms (module docs) for a box of total mass `m_tot`: the
    /// background's 4πG ρ̄ r_s², and the self term's G/(r_s√π) per unit mass.
    fn constants(&self, m_tot: f64) -> (f64, f64) {
        let (l, rs, g) = (self.box_size, self.rs(), self.tree.g);
        let background = 4.0 * std::f64::consts::PI * g * m_tot / (l * l * l) * rs * rs;
        (background, g / (rs * std::f64::consts::PI.sqrt()))
    }
}

/// Add the long range `long` (acceleration and potential per active particle) and the
/// potential's constant terms (`constants`, particle masses `mass` in the order of `active`) to
/// the short range's `acc` and `pot`.
fn add_long_range(
    acc: &mut [[f64; 3]],
    pot: &mut [f64],
    long: &[[f64; 4]],
    mass: impl Fn(usize) -> f64 + Sync,
    (background, self_short): (f64, f64),
) {
    acc.par_iter_mut().zip(pot.par_iter_mut()).zip(long.par_iter()).enumerate().for_each(|(k, ((a, f), l))| {
        for c in 0..3 {
            a[c] += l[c];
        }
        *f += l[3] + background + self_short * mass(k);
    });
}

impl TreePm {
    /// A solver; panics if the cut-off is not well inside the box (r_cut < L/4).
    pub fn new(params: TreePmParams) -> Self {
        let tree = TreeGravity::new(params.short_range_tree());
        TreePm { params, tree, pm: params.mesh(), solved: false, mesh_solves: 0 }
    }

    /// Split scale r_s.
    pub fn rs(&self) -> f64 {
        self.params.rs()
    }

    /// Number of mesh solves so far.
    pub fn mesh_solves(&self) -> u64 {
        self.mesh_solves
    }

    /// Short-range (tree) part only, for diagnostics and tests.
    pub fn short_range_only(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) {
        self.tree.compute(p, active, acc, pot);
    }

    /// Long-range (mesh) part only, for diagnostics and tests (solves the mesh).
    pub fn long_range_only(&mut self, p: &Particles, active: &[usize]) -> Vec<([f64; 3], f64)> {
        self.pm.solve(&p.pos, &p.mass);
        self.solved = true;
        self.mesh_solves += 1;
        active.par_iter().map(|&i| self.pm.interpolate(p.pos[i])).collect()
    }
}

impl GravitySolver for TreePm {
    fn name(&self) -> String {
        format!(
            "treepm (periodic box {}, {}³ mesh, r_s = {} cells, cut-off {} r_s; short range: {})",
            self.params.box_size,
            self.params.pm_grid,
            self.params.asmth,
            self.params.rcut,
            self.tree.name()
        )
    }

    fn compute(&mut self, p: &Particles, active: &[usize], acc: &mut [[f64; 3]], pot: &mut [f64]) {
        let l = self.params.box_size;
        debug_assert!(p.pos.iter().all(|x| x.iter().all(|c| (0.0..l).contains(c))), "positions outside [0, L)");
        if self.params.mesh_due(self.solved, active.len(), p.len()) {
            self.pm.solve(&p.pos, &p.mass);
            self.solved = true;
            self.mesh_solves += 1;
        }
        self.tree.compute(p, active, acc, pot);
        let m_tot: f64 = p.mass.iter().sum();
        let pm = &self.pm;
        // the mesh is solved on every rank; its interpolation is shared like the walk
        let long = crate::parallel::map_shared(active, |&i| {
            let (al, fl) = pm.interpolate(p.pos[i]);
            [al[0], al[1], al[2], fl]
        });
        add_long_range(acc, pot, &long, |k| p.mass[active[k]], self.params.constants(m_tot));
        self.tree.set_old_acc(active, acc);
    }

    fn interactions(&self) -> u64 {
        self.tree.interactions()
    }

    fn save_state(&self) -> crate::io::checkpoint::Record<'_> {
        let mut r = crate::io::checkpoint::Record::new();
        r.put_record("tree", self.tree.export_state());
        r.put_u64("solved", self.solved as u64);
        r.put_u64("mesh_solves", self.mesh_solves);
        r.put_u8s("phi_f32", self.pm.potential_bytes());
        r
    }

    fn restore_state(&mut self, state: &crate::io::checkpoint::Record, p: &Particles) -> Result<(), String> {
        self.tree.import_state(state.record("tree")?, p)?;
        self.solved = state.u64("solved")? != 0;
        self.mesh_solves = state.u64("mesh_solves")?;
        match state.has("phi_f32") {
            true => self.pm.set_potential_bytes(state.u8s("phi_f32", None)?),
            // checkpoints before 2026-12-24 hold the potential widened to f64
            false => self.pm.set_potential(state.f64s("phi", None)?),
        }
    }
}
