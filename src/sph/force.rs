//! The force loop (gather–scatter over max(2h_a, 2h_b)): dv/dt eq. (6), du/dt eq. (7), the
//! maximum signal velocity for the Courant condition, and the smallest time bin among the
//! neighbours (for the Saitoh & Makino limiter).
//!
//! Each active particle's sums are formed by one thread in the tree's fixed neighbour order, so
//! the result does not depend on the number of threads. MHD plugs its pair terms (eq. 12 dB/dt,
//! eq. 13 magnetic force) into [`ForceSum`] at the marked place in [`force`].
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use super::pair::{hydro, PairGeometry, Side};
use super::{GasState, SphParams};
use crate::tree::Tree;
use rayon::prelude::*;

/// Inputs of the force loop (arrays indexed by gas index).
#[derive(Debug, Clone, Copy)]
pub struct ForceInput<'a> {
    /// Positions.
    pub pos: &'a [[f64; 3]],
    /// Velocities predicted to the current time.
    pub vel: &'a [[f64; 3]],
    /// Masses.
    pub mass: &'a [f64],
    /// Smoothing lengths.
    pub h: &'a [f64],
    /// Densities.
    pub rho: &'a [f64],
    /// Internal energies predicted to the current time.
    pub u: &'a [f64],
    /// Grad-h Ω (ones with the symmetrised kernel).
    pub omega: &'a [f64],
    /// Pressure, wave speed and viscosity switch.
    pub state: &'a GasState,
    /// Time bin of every gas particle (for the bin limiter).
    pub bin: &'a [u8],
    /// Magnetic field (read only when `mhd` is set).
    pub b: &'a [[f64; 3]],
    /// Divergence-cleaning ψ/c_h (read only when `mhd` cleans).
    pub psi: &'a [f64],
    /// MHD pair terms (None = hydro only).
    pub mhd: Option<&'a crate::mhd::MhdParams>,
    /// Hubble rate H of the flow H r taken out of `vel` (0 = `vel` holds the full velocities);
    /// see [`hydro`].
    pub hubble: f64,
}

/// Accumulated right-hand sides of one particle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ForceSum {
    /// Hydrodynamic acceleration dv/dt.
    pub acc: [f64; 3],
    /// du/dt.
    pub du_dt: f64,
    /// dB/dt (0 without MHD).
    pub db_dt: [f64; 3],
    /// ∇·B conjugate to the cleaning's ∇ψ (0 without cleaning).
    pub div_b: f64,
    /// Largest pair signal velocity.
    pub vsig: f64,
    /// Smallest time bin among the neighbours.
    pub min_bin: u8,
    /// The neighbours interacted with (gas indices, tree order): the integrator's time-bin
    /// limiter reuses them instead of searching the tree again.
    pub neighbours: Vec<u32>,
}

impl ForceSum {
    #[inline]
    fn add_hydro(&mut self, dv: [f64; 3], du: f64, vsig: f64) {
        for c in 0..3 {
            self.acc[c] += dv[c];
        }
        self.du_dt += du;
        self.vsig = self.vsig.max(vsig);
    }
}

/// Side of a pair for gas index i.
#[inline]
pub fn side(inp: &ForceInput, i: usize) -> Side {
    Side {
        m: inp.mass[i],
        v: inp.vel[i],
        rho: inp.rho[i],
        p: inp.state.p[i],
        u: inp.u[i],
        c: inp.state.c[i],
        h: inp.h[i],
        omega: inp.omega[i],
        f_visc: inp.state.f_visc[i],
    }
}

/// Run the force loop for the gas particles `active`. The tree must hold the gas particles with
/// search radius 2h. Results come in the order of `active`.
pub fn force(par: &SphParams, tree: &Tree, inp: &ForceInput, active: &[usize]) -> Vec<ForceSum> {
    active
        .par_iter()
        .map(|&a| {
            let sa = side(inp, a);
            let mut sum = ForceSum { vsig: 2.0 * sa.c, min_bin: u8::MAX, ..Default::default() };
            tree.for_each_symmetric(inp.pos[a], 2.0 * sa.h, |hit| {
                let b = hit.j;
                if b == a || hit.r <= 0.0 {
                    return;
                }
                let sb = side(inp, b);
                let g = PairGeometry::new(par, hit.dx, hit.r, sa.h, sb.h);
                let f = hydro(par, &sa, &sb, &g, inp.hubble);
                sum.add_hydro(f.dv, f.du, f.vsig);
                if let Some(m) = inp.mhd {
                    let psi = if m.cleaning_sigma.is_some() { (inp.psi[a], inp.psi[b]) } else { (0.0, 0.0) };
                    let t = m.pair(&sa, &sb, inp.b[a], inp.b[b], psi, &g, par.grad_h, f.vsig);
                    for c in 0..3 {
                        sum.acc[c] += t.dv[c];
                        sum.db_dt[c] += t.db[c];
                    }
                    sum.du_dt += t.du;
                    sum.div_b += t.div_b;
                }
                sum.min_bin = sum.min_bin.min(inp.bin[b]);
                sum.neighbours.push(b as u32);
            });
            sum
        })
        .collect()
}
