//! Time integration (M-5): kick–drift–kick leapfrog with individual hierarchical (power-of-two)
//! time bins.
//!
//! Time advances in *blocks* of length ≤ `timestep.max_dt`, or ≤ a time-dependent cap set with
//! [`Integrator::with_block_cap`] (cosmological runs: Δln a ≤ `timestep.max_dlna`) (shortened so that [`Integrator::advance_to`]
//! lands exactly on the requested time). A block is divided into 2^L ticks (L = `timestep.max_levels`);
//! a particle in bin k takes steps of 2^k ticks that start on multiples of 2^k. At every tick
//! where some step ends, all particles are drifted (positions with the kicked velocity; velocity,
//! u, B, ρ and h *predicted* for the inactive ones), forces are computed for the active particles
//! only (density + hydro loop, gravity for the active set), the active particles get their
//! closing half kick, a new bin, and their opening half kick.
//!
//! Time-step criteria: Courant `C h / v_sig` (signal velocity from the force loop; MHD puts the
//! fast magnetosonic speed into it), acceleration `sqrt(2 η ε / |a|)` (ε = softening, or h for gas
//! without softening), energy `f u / |du/dt|` while du/dt < 0. Bin limiter (Saitoh & Makino 2009):
//! a particle's bin is at most `bin_limiter` above the smallest bin among its neighbours, and
//! inactive neighbours of a particle that drops to a short step are woken up immediately (their
//! step is shortened and the opening kick corrected). `RUST_LOG=frozenflux::integrate=debug`
//! logs one `stepstat` line per step: time, active count, how many of the bins chosen in it
//! each criterion set (the block end, acceleration, Courant, energy, alignment, limiter, woken)
//! and how many particles sit 0, 1, 2… levels below the block length.
//!
//! Fixed particles (e.g. beyond shock-tube ends) never move and keep their ρ, h, u, B; their ρ
//! and h are computed once at start only if they were not given (≤ 0). Collisionless particles
//! (dark matter, boundary) feel gravity only (and the optional Λ term).
//!
//! State convention: `particles().vel`, `.gas.u`, `.gas.b` always hold the values *at the current
//! time* (predicted for inactive particles); the leapfrog's kicked values are kept internally.
//!
//! **Comoving mode** ([`Integrator::with_comoving`], periodic cosmological boxes). Time is still
//! cosmic time t, but the state is comoving positions x ∈ [0, L)³ and the canonical momentum per
//! unit mass w = a v (v = peculiar velocity), so that dx/dt = w/a² and dw/dt = g_x/a + a f_hydro,
//! where g_x is the gravity of the comoving positions (periodic solver, mean density removed:
//! the peculiar field) and f_hydro the physical SPH/MHD acceleration. Drifts use the exact factor
//! ∫dt/a² over the drift interval; kicks use the force-time a, which is second-order accurate
//! since the opening and closing half kicks' errors cancel. The SPH loops see physical positions
//! a·x in a periodic box of side a·L and peculiar velocities; the Hubble flow's share of the
//! pair terms is added analytically: ∇·v gets +3H (density and h predictions), du/dt gets
//! −3(γ−1)H u (adiabatic expansion cooling), dB/dt gets −2H B (flux-frozen dilution); the
//! viscosity and the signal velocity see the full pair velocity v_ab + H r_ab (GADGET-2's way).
//! In this mode `particles()` holds x and w; [`Integrator::physical_particles`] gives physical
//! positions and peculiar velocities.
//!
//! **Hubble-flow mode** ([`Integrator::with_hubble_flow`], the paper's isolated sphere in physical
//! coordinates): the state stays physical (r, v = H(r − c) + v_pec), but the SPH loops see the
//! peculiar velocities and the Hubble flow's share is added exactly, as in comoving mode. Both
//! frames and why are described in [`frame`].
//!
//! The divergence-cleaning scalar `.gas.psi` (ψ/c_h, see [`crate::mhd`]) is evolved like B.
#![allow(clippy::needless_range_loop)] // component loops over [f64; 3] read best indexed

use crate::config::{Config, TimestepConfig};
use crate::gravity::GravitySolver;
use crate::particles::{Kind, ParticleError, Particles};
use crate::sph::density::{DensityInput, DensityResult};
use crate::sph::force::{for_each_neighbour, ForceInput, ForceSum};
use crate::sph::hooks::NoHook;
use crate::sph::{GasState, SphParams};
pub use crate::tree::Boundary;
use frame::SphView;
pub use frame::{Comoving, HubbleFlow};

mod domains;
pub use crate::parallel::share_of;
pub use domains::selfcheck as selfcheck_domains;
mod frame;
mod loops;
use loops::Loops;

/// The energy ledger of the particles at one time (a row of `energies.csv`).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EnergyRow {
    /// Time (code units).
    pub t: f64,
    /// Σ ½ m v² (peculiar velocities in comoving mode).
    pub kinetic: f64,
    /// Σ m u.
    pub thermal: f64,
    /// ½ Σ m Φ (0 without gravity).
    pub potential: f64,
    /// Σ (m/ρ) B²/8π (0 without field).
    pub magnetic: f64,
}

impl EnergyRow {
    /// Total energy.
    pub fn total(&self) -> f64 {
        self.kinetic + self.thermal + self.potential + self.magnetic
    }
}
use crate::tree::Tree;
use rayon::prelude::*;

mod state;

/// What can go wrong while integrating.
#[derive(Debug, thiserror::Error)]
pub enum IntegrateError {
    /// The initial particle set is malformed.
    #[error("invalid initial particles: {0}")]
    Particles(#[from] ParticleError),
    /// A quantity became NaN or infinite.
    #[error("step {step} (t = {time}): particle id {id}: {quantity} = {value} is not finite")]
    NonFinite {
        /// Particle id.
        id: u64,
        /// Step number.
        step: u64,
        /// Simulation time.
        time: f64,
        /// Which quantity.
        quantity: &'static str,
        /// The value.
        value: f64,
    },
    /// Two particles sit at the same position.
    #[error("particles id {a} and id {b} overlap (same position {pos:?})")]
    Overlap {
        /// First id.
        a: u64,
        /// Second id.
        b: u64,
        /// Their position.
        pos: [f64; 3],
    },
    /// A setting that cannot work.
    #[error("integrator set-up: {0}")]
    Setup(String),
    /// `run.max_steps` reached.
    #[error("stopped after run.max_steps = {0} steps at t = {1}")]
    StepLimit(u64, f64),
    /// Another rank (the particles cut among ranks) stopped with an error of its own.
    #[error("step {step} (t = {time}): another rank stopped with an error (its log says which)")]
    Elsewhere {
        /// Step number.
        step: u64,
        /// Simulation time.
        time: f64,
    },
}

/// Summary of one (sub)step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Time after the step.
    pub time: f64,
    /// Number of particles that were active (forces computed).
    pub active: usize,
    /// Smallest occupied bin (step = 2^bin ticks).
    pub min_bin: u8,
    /// Length of the current block.
    pub block_dt: f64,
}

#[derive(Debug, Clone, Copy)]
struct Block {
    t0: f64,
    dt: f64,
    tick: f64,
    ti: u64,
    len: u64,
}

/// Largest block length as a function of time (replaces `timestep.max_dt`).
pub type BlockCap = Box<dyn Fn(f64) -> f64 + Send + Sync>;

/// The density and force loops run over chunks of this many particles, each chunk's results
/// stored before the next one starts: their transient memory stays bounded (< 1 MB: 8,192
/// results of ~70–100 B, below glibc's mmap threshold, so the heap reuses the same block)
/// however many particles are active. Each particle's sums are independent of the chunking. At
/// 2¹⁶ the density results of `lcdm_gas`'s 32,768 gas were 2.4 MB of its peak.
const LOOP_CHUNK: usize = 1 << 13;

/// The leapfrog's MHD variables of the gas: B and ψ as kicked, and dψ/dt (the cleaning rate).
#[derive(Debug, Clone, Default)]
struct MhdKick {
    b: Vec<[f64; 3]>,
    psi: Vec<f64>,
    dpsi_dt: Vec<f64>,
}

/// The KDK leapfrog with hierarchical time bins over a [`Particles`] set.
pub struct Integrator {
    comoving: Option<Comoving>,
    /// Physical-frame Hubble flow taken out of the SPH sums (the paper's zoom sphere).
    hubble_flow: Option<HubbleFlow>,
    /// Scale factor at `t` (comoving mode; 1 otherwise), updated with `t`.
    a_now: f64,
    force_evaluations: u64,
    p: Particles,
    par: SphParams,
    mhd: Option<crate::mhd::MhdParams>,
    ts: TimestepConfig,
    boundary: Boundary,
    gravity: Option<Box<dyn GravitySolver>>,
    fixed: Vec<bool>,
    lambda: f64,
    block_cap: Option<BlockCap>,
    max_steps: u64,
    vel_kick: Vec<[f64; 3]>,
    u_kick: Vec<f64>,
    /// The leapfrog's MHD variables, only when MHD runs (pure hydro stores none of them).
    mhd_kick: Option<MhdKick>,
    /// Particles per chunk of the density and force loops ([`LOOP_CHUNK`]).
    loop_chunk: usize,
    omega: Vec<f64>,
    vsig: Vec<f64>,
    min_nb_bin: Vec<u8>,
    bin: Vec<u8>,
    ti_begin: Vec<u64>,
    ti_end: Vec<u64>,
    state: GasState,
    /// Largest neighbour bin of each gas particle at its last force computation: the bin
    /// limiter searches the tree only around particles whose neighbours may need waking.
    max_nb_bin: Vec<u8>,
    /// The SPH tree of the last force computation (positions and 2h supports of that moment),
    /// kept for the bin limiter until the particles drift; rebuilt when missing (after a
    /// restart).
    sph_tree: Option<Tree>,
    t: f64,
    block: Option<Block>,
    initialised: bool,
    steps: u64,
    levels: u32,
    /// `sph.h_min`, and the floor `sph.h_min_softening` · 1.4 ε_gas on h (support 2h ≥ fraction ·
    /// 2.8 ε, GADGET-2's MinGasHsml), in the softening's frame (comoving in comoving mode).
    h_min: f64,
    h_floor: f64,
    /// Per step: how many bins each [`Limit`] set (debug log).
    why_count: [u64; 7],
    /// Particles the bin limiter has woken since the start, on this rank (diagnostic).
    woken: u64,
    /// This rank's share when the particles are cut among ranks ([`Integrator::on_domains`]).
    domains: Option<Box<domains::Domains>>,
}

/// What set a particle's new bin (the debug log's per-step census).
#[derive(Debug, Clone, Copy)]
enum Limit {
    /// The block's end (the max_dlna / max_dt cap, or a sub-target).
    Block,
    /// sqrt(2 η ε / |a|).
    Accel,
    /// C h / v_sig.
    Courant,
    /// f u / |du/dt|.
    Energy,
    /// A longer bin would not start on a multiple of its length.
    Align,
    /// The neighbours' smallest bin + `bin_limiter`.
    Limiter,
    /// Woken by an active neighbour that dropped to a short bin.
    Woken,
}

/// A bin-limiter waker's search: its position, h, and the largest bin it allows its neighbours.
type Reach = ([f64; 3], f64, u8);

#[inline]
fn norm(a: [f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

impl Integrator {
    /// Set up from particles and the run configuration (`[sph]`, `[timestep]`, `run.t_begin`,
    /// `run.max_steps`). `gravity` is called for the active particles of every step (None =
    /// no self-gravity). Positions on periodic axes are wrapped into `[0, L)`.
    pub fn new(
        particles: Particles,
        cfg: &Config,
        gravity: Option<Box<dyn GravitySolver>>,
        boundary: Boundary,
    ) -> Result<Self, IntegrateError> {
        Self::new_on(particles, cfg, gravity, boundary, &crate::parallel::Serial)
    }

    /// [`Integrator::new`] from this rank's share of the particles, which the ranks of `comm`
    /// hold between them (for [`Integrator::on_domains_from_share`]): what depends on every
    /// particle (whether MHD runs, the softening floor of h) is decided over all ranks, alike
    /// on each. Collective; on one rank it is [`Integrator::new`].
    pub fn new_on(
        mut particles: Particles,
        cfg: &Config,
        gravity: Option<Box<dyn GravitySolver>>,
        boundary: Boundary,
        comm: &dyn crate::parallel::Comm,
    ) -> Result<Self, IntegrateError> {
        particles.validate()?;
        if !(1..=3).contains(&particles.dim) {
            return Err(IntegrateError::Setup(format!("particles.dim = {} must be 1, 2 or 3", particles.dim)));
        }
        for x in particles.pos.iter_mut() {
            *x = boundary.wrap(*x);
        }
        let n = particles.len();
        let ng = particles.n_gas();
        let par = SphParams::from_config(&cfg.sph, particles.dim);
        let levels = cfg.timestep.max_levels as u32;
        // MHD runs when enabled and some gas particle carries a field (hydro problems skip it)
        let has_field = comm.any(particles.gas.b.iter().any(|b| b.iter().any(|c| *c != 0.0)));
        if !has_field {
            // zero stays zero: no field columns to carry (every rank agrees: `comm.any`)
            particles.gas.drop_field();
        }
        // GADGET-2's MinGasHsml = MinGasHsmlFractional · 2.8 ε_gas bounds the kernel support 2h
        let mut eps_gas = [particles.softening[..ng].iter().copied().fold(f64::INFINITY, f64::min)];
        comm.all_reduce(&mut eps_gas, crate::parallel::Reduce::Min);
        let eps_gas = eps_gas[0];
        let h_floor = if cfg.sph.h_min_softening > 0.0 && eps_gas.is_finite() {
            cfg.sph.h_min_softening * 1.4 * eps_gas
        } else {
            0.0
        };
        let mhd =
            if has_field { crate::mhd::MhdParams::from_config(&cfg.mhd).map_err(IntegrateError::Setup)? } else { None };
        Ok(Self {
            comoving: None,
            hubble_flow: None,
            a_now: 1.0,
            force_evaluations: 0,
            mhd,
            vel_kick: particles.vel.clone(),
            u_kick: particles.gas.u.clone(),
            mhd_kick: mhd.map(|_| MhdKick {
                b: particles.gas.b.clone(),
                psi: particles.gas.psi.clone(),
                dpsi_dt: vec![0.0; ng],
            }),
            omega: vec![1.0; ng],
            vsig: vec![0.0; ng],
            min_nb_bin: vec![u8::MAX; ng],
            bin: vec![levels as u8; n],
            ti_begin: vec![0; n],
            ti_end: vec![0; n],
            state: GasState::default(),
            max_nb_bin: vec![0; ng],
            sph_tree: None,
            loop_chunk: LOOP_CHUNK,
            fixed: vec![false; n],
            lambda: 0.0,
            block_cap: None,
            max_steps: cfg.run.max_steps,
            t: cfg.run.t_begin,
            block: None,
            initialised: false,
            steps: 0,
            levels,
            h_min: cfg.sph.h_min,
            h_floor,
            why_count: [0; 7],
            woken: 0,
            domains: None,
            p: particles,
            par,
            ts: cfg.timestep.clone(),
            boundary,
            gravity,
        })
    }

    /// Mark particles as fixed (held still, never updated). Must be called before the first step.
    pub fn with_fixed(mut self, fixed: Vec<bool>) -> Result<Self, IntegrateError> {
        if fixed.len() != self.p.len() {
            return Err(IntegrateError::Setup(format!(
                "fixed mask has {} entries for {} particles",
                fixed.len(),
                self.p.len()
            )));
        }
        if self.initialised {
            return Err(IntegrateError::Setup("with_fixed must be called before the first step".into()));
        }
        for (i, &f) in fixed.iter().enumerate() {
            if f {
                self.p.vel[i] = [0.0; 3];
                self.vel_kick[i] = [0.0; 3];
            }
        }
        self.fixed = fixed;
        Ok(self)
    }

    /// Run the density and force loops over chunks of `n` particles instead of [`LOOP_CHUNK`]
    /// (results do not depend on it: a test checks that bit for bit).
    pub fn with_loop_chunk(mut self, n: usize) -> Self {
        self.loop_chunk = n.max(1);
        self
    }

    /// Add the cosmological-constant acceleration Ω_Λ H0² x (paper eq. 14) for runs in physical
    /// coordinates; `h0` in code units (1/time).
    pub fn with_lambda_acceleration(mut self, omega_lambda: f64, h0: f64) -> Self {
        self.lambda = omega_lambda * h0 * h0;
        self
    }

    /// Cap the block length by `cap(t)` at the block's start time instead of `timestep.max_dt`
    /// (e.g. Δln a / H(t) in cosmological runs, so late times are not forced into short blocks).
    pub fn with_block_cap(mut self, cap: BlockCap) -> Self {
        self.block_cap = Some(cap);
        self
    }

    /// Longest block (and step) allowed at time `t`.
    /// The longest block allowed at time `t` (`timestep.max_dt`, or the cosmological cap
    /// Δln a ≤ `timestep.max_dlna`): every particle is active at the end of a block.
    pub fn max_block(&self, t: f64) -> f64 {
        self.block_cap.as_ref().map_or(self.ts.max_dt, |f| f(t))
    }

    /// Integrate a periodic box in comoving coordinates (see the module docs). The particles
    /// given to [`Integrator::new`] are physical (positions, peculiar velocities at `run.t_begin`);
    /// they are converted to x = r/a (wrapped into the box) and w = a v. Softenings are comoving.
    /// Must be called before the first step.
    pub fn with_comoving(mut self, cm: Comoving) -> Result<Self, IntegrateError> {
        if self.initialised {
            return Err(IntegrateError::Setup("with_comoving must be called before the first step".into()));
        }
        if self.p.dim != 3 || cm.box_size <= 0.0 {
            return Err(IntegrateError::Setup("comoving integration needs 3D particles and a box size > 0".into()));
        }
        let a = cm.a(self.t);
        self.boundary = Boundary::periodic([cm.box_size; 3]);
        for i in 0..self.p.len() {
            let x = self.p.pos[i];
            self.p.pos[i] = self.boundary.wrap([x[0] / a, x[1] / a, x[2] / a]);
            for c in 0..3 {
                self.p.vel[i][c] *= a;
            }
        }
        self.vel_kick = self.p.vel.clone();
        self.lambda = 0.0;
        self.comoving = Some(cm);
        self.a_now = a;
        Ok(self)
    }

    /// Integrate in physical coordinates with the Hubble flow H(t)(r − c) of `flow` taken out of
    /// the SPH sums and added exactly (see [`frame`]); the particles keep their full velocities.
    /// Must be called before the first step; exclusive with [`Integrator::with_comoving`].
    pub fn with_hubble_flow(mut self, flow: HubbleFlow) -> Result<Self, IntegrateError> {
        if self.initialised || self.comoving.is_some() {
            return Err(IntegrateError::Setup(
                "with_hubble_flow must be called before the first step, without comoving".into(),
            ));
        }
        self.hubble_flow = Some(flow);
        Ok(self)
    }

    /// Hubble rate whose flow the SPH sums do not see at time `t` (0 outside expanding frames).
    fn hubble_at(&self, t: f64) -> f64 {
        match (&self.comoving, &self.hubble_flow) {
            (Some(cm), _) => cm.hubble(cm.a(t)),
            (None, Some(hf)) => hf.hubble_at(t),
            (None, None) => 0.0,
        }
    }

    /// The smallest h the SPH loops may use at scale factor `a` (1 outside comoving mode): the
    /// larger of `sph.h_min` and the softening floor, which is comoving like the softening.
    fn h_min_at(&self, a: f64) -> f64 {
        self.h_min.max(self.h_floor * a)
    }

    /// The comoving background, if integrating comoving.
    pub fn comoving(&self) -> Option<&Comoving> {
        self.comoving.as_ref()
    }

    /// Scale factor at the current time (1 unless comoving).
    pub fn scale_factor(&self) -> f64 {
        self.a_now
    }

    /// The particles, with velocities, u and B at the current time (comoving mode: comoving
    /// positions and canonical momenta w = a v; see [`Integrator::physical_particles`]). Cut
    /// among ranks, this rank's particles only ([`Integrator::whole`] has all).
    pub fn particles(&self) -> &Particles {
        &self.p
    }

    /// The particles in physical positions and peculiar velocities (a copy; in non-comoving runs
    /// the same as [`Integrator::particles`]).
    pub fn physical_particles(&self) -> Particles {
        let mut q = self.p.clone();
        self.to_physical(&mut q.pos, &mut q.vel);
        q
    }

    /// Comoving x and w = a v to physical a·x and v, particle by particle (none outside comoving
    /// mode): e.g. the snapshot frame of a comoving run's state, or of [`Integrator::whole`]'s.
    pub fn physical_frame(&self) -> Option<impl Fn(&[f64; 3], &[f64; 3]) -> crate::particles::PosVel + Sync + Copy> {
        let a = self.comoving.as_ref().map(|_| self.scale_factor())?;
        Some(move |x: &[f64; 3], v: &[f64; 3]| (x.map(|c| c * a), v.map(|c| c / a)))
    }

    /// [`Integrator::physical_frame`] applied in place.
    fn to_physical(&self, pos: &mut [[f64; 3]], vel: &mut [[f64; 3]]) {
        if let Some(f) = self.physical_frame() {
            for (x, v) in pos.iter_mut().zip(vel) {
                (*x, *v) = f(x, v);
            }
        }
    }

    /// Give the particles back.
    pub fn into_particles(self) -> Particles {
        self.p
    }

    /// Current time.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Number of (sub)steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Particle force evaluations so far (sum of the active-set sizes, GADGET-2's "total-Nf").
    pub fn force_evaluations(&self) -> u64 {
        self.force_evaluations
    }

    /// The resolved SPH parameters.
    pub fn params(&self) -> &SphParams {
        &self.par
    }

    /// The resolved MHD parameters (None: no field or `mhd.enabled = false`).
    pub fn mhd_params(&self) -> Option<&crate::mhd::MhdParams> {
        self.mhd.as_ref()
    }

    /// Boundary conditions.
    pub fn boundary(&self) -> Boundary {
        self.boundary
    }

    /// Gas pressure P = (γ−1)uρ at the current time, per gas particle.
    /// Cut among ranks: of all ranks' gas in the one-rank order (collective).
    pub fn pressure(&self) -> Vec<f64> {
        self.pressure_of(&self.whole())
    }

    /// Gas pressure P = (γ−1)uρ of the gas of `p` (e.g. [`Integrator::whole`]'s).
    pub fn pressure_of(&self, p: &Particles) -> Vec<f64> {
        let g = &p.gas;
        (0..g.len()).map(|i| crate::sph::pressure(self.par.gamma, g.u[i], g.rho[i])).collect()
    }

    /// Grad-h Ω per gas particle (ones unless `sph.grad_h`).
    pub fn omega(&self) -> &[f64] {
        &self.omega
    }

    /// True between blocks, when every particle is at the same time (kicked = predicted).
    pub fn is_synchronised(&self) -> bool {
        self.block.is_none()
    }

    /// Kinetic, thermal, potential and magnetic energy at the current time. Cut among ranks:
    /// of all ranks' particles, summed in the one-rank order (collective).
    pub fn energies(&self) -> EnergyRow {
        let (p, vs) = (&self.p, 1.0 / self.scale_factor());
        let ng = p.n_gas();
        let [kinetic, potential, thermal, magnetic] = self.sum_in_one_rank_order(|i| {
            let v = [p.vel[i][0] * vs, p.vel[i][1] * vs, p.vel[i][2] * vs];
            let (g, m) = (&p.gas, p.mass[i]);
            let (mut thermal, mut magnetic) = (0.0, 0.0);
            if i < ng {
                thermal = m * g.u[i];
                let b = g.b_at(i);
                if g.rho[i] > 0.0 {
                    magnetic = m / g.rho[i] * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]) / (8.0 * std::f64::consts::PI);
                }
            }
            [0.5 * m * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]), 0.5 * m * p.pot[i], thermal, magnetic]
        });
        EnergyRow { t: self.t, kinetic, potential, thermal, magnetic }
    }

    /// Total momentum Σ m v (peculiar velocities in comoving mode). Cut among ranks: of all
    /// ranks' particles, summed in the one-rank order (collective).
    pub fn momentum(&self) -> [f64; 3] {
        let (p, vs) = (&self.p, 1.0 / self.scale_factor());
        self.sum_in_one_rank_order(|i| [0, 1, 2].map(|c| p.mass[i] * p.vel[i][c] * vs))
    }

    /// What the SPH loops see (see [`frame`]): comoving mode: physical positions a·x in a box of
    /// side a·L and peculiar velocities w/a; Hubble-flow mode: peculiar velocities v − H(r − c).
    fn sph_view(&self) -> SphView {
        let ng = self.p.n_gas();
        if let Some(cm) = self.comoving {
            let a = self.a_now;
            return SphView {
                pos: Some((0..ng).map(|i| self.sph_position(i)).collect()),
                vel: Some(self.p.vel[..ng].iter().map(|v| [v[0] / a, v[1] / a, v[2] / a]).collect()),
                boundary: Some(Boundary::periodic([a * cm.box_size; 3])),
                hubble: cm.hubble(a),
            };
        }
        match &self.hubble_flow {
            Some(hf) => {
                let hubble = hf.hubble_at(self.t);
                SphView {
                    vel: Some(hf.peculiar(&self.p.pos[..ng], &self.p.vel[..ng], hubble)),
                    hubble,
                    ..SphView::default()
                }
            }
            None => SphView::default(),
        }
    }

    /// An error naming the first gas particle (in this rank's order) that shares its position
    /// with another: SPH cannot separate them (their kernel gradient vanishes).
    fn check_overlaps(&self) -> Result<(), IntegrateError> {
        match self.first_overlap() {
            Some((a, b)) => Err(self.overlap_error(a, b)),
            None => Ok(()),
        }
    }

    /// The first gas particle (local index, in this rank's order) that shares its position with
    /// another, and that other.
    fn first_overlap(&self) -> Option<(usize, usize)> {
        // a separation this small is a shared position; its square must not underflow to 0,
        // or the walk's node test (distance² < r²) would enter no node at all
        const SAME: f64 = 1e-150;
        let ng = self.p.n_gas();
        let tree = Tree::build(&self.p.pos[..ng], &vec![0.0; ng], None, self.boundary);
        let mut hits = Vec::new();
        (0..ng).find_map(|a| {
            tree.within(self.p.pos[a], SAME, &mut hits);
            hits.iter().find(|h| h.j != a).map(|h| (a, h.j))
        })
    }

    /// The error for local particles `a` and `b` at one position.
    fn overlap_error(&self, a: usize, b: usize) -> IntegrateError {
        IntegrateError::Overlap { a: self.p.id[a], b: self.p.id[b], pos: self.p.pos[a] }
    }

    /// Density, hydro forces and gravity for the `active` particles at the current positions.
    fn compute_forces(&mut self, active: &[usize]) -> Result<(), IntegrateError> {
        let active_total = self.sum_over_ranks(active.len() as u64);
        self.force_evaluations += active_total;
        let ng = self.p.n_gas();
        let gas_active: Vec<usize> = active.iter().copied().filter(|&i| i < ng && !self.fixed[i]).collect();
        let clock = crate::parallel::WorkClock::start();
        // (cut: a rank whose domain holds no gas still takes part in the loops' exchanges)
        if self.n_gas_total() > 0 {
            self.sph_step(&gas_active);
        }
        self.note_sph_cost(active, &gas_active, clock.seconds());
        for &i in active {
            if i >= ng {
                self.p.acc[i] = [0.0; 3];
            }
        }
        self.add_gravity(active, active_total as usize);
        if self.lambda != 0.0 {
            for &i in active {
                for c in 0..3 {
                    self.p.acc[i][c] += self.lambda * self.p.pos[i][c];
                }
            }
        }
        self.agree(self.check_finite(active))
    }

    /// The SPH (and MHD) part of a force computation: density loop, gas state, force loop, the
    /// frame's exact terms. Sets the gas accelerations (before gravity).
    fn sph_step(&mut self, gas_active: &[usize]) {
        self.par.h_min = self.h_min_at(self.a_now);
        let ng = self.p.n_gas();
        let view = self.sph_view();
        let boundary = view.boundary.unwrap_or(self.boundary);
        // The loops read positions and velocities while the step writes the gas fields: where
        // the frame does not replace them, the stored arrays are lent out for the step.
        let (lent_pos, lent_vel) = (view.pos.is_none(), view.vel.is_none());
        let pos = view.pos.unwrap_or_else(|| std::mem::take(&mut self.p.pos));
        let vel = view.vel.unwrap_or_else(|| std::mem::take(&mut self.p.vel));
        let (sph_pos, sph_vel) = (&pos[..ng], &vel[..ng]);
        self.sph_tree = None; // the previous step's tree goes before this one is built
        let mut dens_set = gas_active.to_vec();
        if !self.initialised {
            // fixed particles without a given density get it once, from the initial lattice
            dens_set.extend((0..ng).filter(|&i| self.fixed[i] && (self.p.gas.rho[i] <= 0.0 || self.p.gas.h[i] <= 0.0)));
        }
        let (mut loops, h_default) = match self.domains.take() {
            Some(d) => {
                let h_default = self.cut_default_h(&d, sph_pos, &dens_set);
                (Loops::Across(d, boundary), h_default)
            }
            None => {
                (Loops::Here(Tree::build(sph_pos, &vec![0.0; ng], None, boundary)), self.default_h(sph_pos, &dens_set))
            }
        };
        // (a particle's density reads only its own h, as the starting guess: chunks are free)
        for chunk in loops.chunks(&dens_set, self.loop_chunk) {
            let inp = DensityInput { pos: sph_pos, vel: sph_vel, mass: &self.p.mass[..ng], h: &self.p.gas.h };
            match &self.mhd {
                Some(_) => {
                    let hook = crate::mhd::hooks::DivB { b: &self.p.gas.b[..] };
                    let res = loops.density(&self.par, &inp, &hook, chunk, h_default);
                    self.store_density(chunk, &res, |&div_b| div_b);
                }
                None => {
                    let res = loops.density(&self.par, &inp, &NoHook, chunk, h_default);
                    self.store_density(chunk, &res, |_| 0.0);
                }
            }
        }
        self.update_gas_state();
        loops.set_support(&self.gas_support());
        self.sph_forces(&loops, sph_pos, sph_vel, view.hubble, gas_active);
        if lent_pos {
            self.p.pos = pos;
        }
        if lent_vel {
            self.p.vel = vel;
        }
        self.add_frame_terms(gas_active, view.hubble);
        match loops {
            Loops::Here(tree) => self.sph_tree = Some(tree),
            Loops::Across(d, _) => self.domains = Some(d),
        }
    }

    /// The kernel supports 2h of all gas (the SPH tree's search radii).
    fn gas_support(&self) -> Vec<f64> {
        self.p.gas.h.iter().map(|h| 2.0 * h).collect()
    }

    /// Gas particle i's position as the SPH loops see it (see [`frame`]; comoving: a·x).
    #[inline]
    fn sph_position(&self, i: usize) -> [f64; 3] {
        let x = self.p.pos[i];
        match self.comoving {
            Some(_) => {
                let a = self.a_now;
                [a * x[0], a * x[1], a * x[2]]
            }
            None => x,
        }
    }

    /// The SPH tree at the current positions with supports 2h, as the last force loop had it
    /// (positions and h have not changed since: the bin limiter runs before the next drift).
    fn limiter_tree(&self) -> Tree {
        let ng = self.p.n_gas();
        let view = self.sph_view();
        let pos = view.pos.as_deref().unwrap_or(&self.p.pos[..ng]);
        let mut tree = Tree::build(pos, &vec![0.0; ng], None, view.boundary.unwrap_or(self.boundary));
        tree.set_radius(&self.gas_support());
        tree
    }

    /// Keep the density loop's results for `set`; `div_b` reads the hook's ∇·B.
    fn store_density<E>(&mut self, set: &[usize], res: &[DensityResult<E>], div_b: impl Fn(&E) -> f64) {
        for (&a, r) in set.iter().zip(res) {
            let g = &mut self.p.gas;
            g.h[a] = r.h;
            g.rho[a] = r.rho;
            g.div_v[a] = r.div_v;
            g.curl_v[a] = r.curl_v;
            if g.field_stored {
                g.div_b[a] = div_b(&r.extra);
            }
            self.omega[a] = if self.par.grad_h { r.omega } else { 1.0 };
            if !r.converged {
                log::debug!("h iteration of particle id {} did not converge (N = {:.2})", self.p.id[a], r.n_ngb);
            }
        }
    }

    /// Pressure, wave speed (fast magnetosonic with MHD) and viscosity switch of all gas.
    fn update_gas_state(&mut self) {
        let g = &self.p.gas;
        self.state.update(&self.par, &g.u, &g.rho, &g.h, &g.div_v, &g.curl_v);
        if let Some(m) = &self.mhd {
            // fast magnetosonic speed in the Courant condition and viscosity signal speed
            for i in 0..g.len() {
                self.state.c[i] = m.wave_speed(self.state.c[i], g.b[i], g.rho[i]);
            }
        }
    }

    /// The force loop over `gas_active` (hydro, plus the MHD hook when there is a field), one
    /// chunk at a time.
    fn sph_forces(&mut self, loops: &Loops, pos: &[[f64; 3]], vel: &[[f64; 3]], hubble: f64, gas_active: &[usize]) {
        for chunk in loops.chunks(gas_active, self.loop_chunk) {
            let inp = self.force_input(pos, vel, hubble);
            match self.mhd {
                Some(m) => {
                    let g = &self.p.gas;
                    let hook = crate::mhd::hooks::MhdForce { par: &m, b: &g.b[..], psi: &g.psi[..] };
                    let sums = loops.force(&self.par, &inp, &hook, chunk);
                    for (&a, s) in chunk.iter().zip(sums) {
                        let g = &mut self.p.gas;
                        g.db_dt[a] = s.extra.db_dt;
                        let div_v = g.div_v[a] + 3.0 * hubble; // the full ∇·v dilutes ψ
                        let rate = m.psi_rate(g.psi[a], self.state.c[a], s.extra.div_b, div_v, g.h[a]);
                        self.mhd_kick.as_mut().expect("MHD runs with its leapfrog variables").dpsi_dt[a] = rate;
                        self.store_force(a, s);
                    }
                }
                None => {
                    let sums = loops.force(&self.par, &inp, &NoHook, chunk);
                    for (&a, s) in chunk.iter().zip(sums) {
                        if self.p.gas.field_stored {
                            self.p.gas.db_dt[a] = [0.0; 3];
                        }
                        self.store_force(a, s);
                    }
                }
            }
        }
    }

    /// What the force loop reads: the frame's positions and velocities, the rest from the gas.
    fn force_input<'a>(&'a self, pos: &'a [[f64; 3]], vel: &'a [[f64; 3]], hubble: f64) -> ForceInput<'a> {
        let ng = self.p.n_gas();
        let g = &self.p.gas;
        ForceInput {
            pos,
            vel,
            mass: &self.p.mass[..ng],
            h: &g.h,
            rho: &g.rho,
            u: &g.u,
            omega: &self.omega,
            state: &self.state,
            bin: &self.bin[..ng],
            hubble,
        }
    }

    /// Keep the force loop's hydro results of particle `a`.
    fn store_force<E>(&mut self, a: usize, s: ForceSum<E>) {
        self.p.acc[a] = s.acc;
        self.p.gas.du_dt[a] = s.du_dt;
        self.vsig[a] = s.vsig;
        self.min_nb_bin[a] = s.min_bin;
        self.max_nb_bin[a] = s.max_bin;
    }

    /// The frame's exact terms (see [`frame`]): the Hubble flow's share of du/dt and dB/dt, and
    /// in comoving mode dw/dt = a f_hydro.
    fn add_frame_terms(&mut self, gas_active: &[usize], hubble: f64) {
        if hubble != 0.0 {
            let gm1 = self.par.gamma - 1.0;
            for &i in gas_active {
                let g = &mut self.p.gas;
                g.du_dt[i] -= 3.0 * gm1 * hubble * g.u[i];
                if g.field_stored {
                    for c in 0..3 {
                        g.db_dt[i][c] -= 2.0 * hubble * g.b[i][c];
                    }
                }
            }
        }
        if self.comoving.is_some() {
            for &i in gas_active {
                for c in 0..3 {
                    self.p.acc[i][c] *= self.a_now;
                }
            }
        }
    }

    /// Gravity (comoving: dw/dt = g_x / a, physical peculiar potential Φ_x / a) added to the
    /// accelerations of `active` (`active_total` of all ranks when cut).
    fn add_gravity(&mut self, active: &[usize], active_total: usize) {
        let (acc, pot) = match (self.cut_gravity(active, active_total), self.gravity.as_mut()) {
            (Some(f), _) => f,
            (None, Some(grav)) => {
                let mut acc = vec![[0.0; 3]; active.len()];
                let mut pot = vec![0.0; active.len()];
                grav.compute(&self.p, active, &mut acc, &mut pot);
                (acc, pot)
            }
            (None, None) => return,
        };
        let ia = 1.0 / self.a_now;
        for (k, &i) in active.iter().enumerate() {
            for c in 0..3 {
                self.p.acc[i][c] += acc[k][c] * ia;
            }
            self.p.pot[i] = pot[k] * ia;
        }
    }

    fn check_finite(&self, active: &[usize]) -> Result<(), IntegrateError> {
        let ng = self.p.n_gas();
        for &i in active {
            let bad = |quantity: &'static str, value: f64| IntegrateError::NonFinite {
                id: self.p.id[i],
                step: self.steps,
                time: self.t,
                quantity,
                value,
            };
            for c in 0..3 {
                if !self.p.acc[i][c].is_finite() {
                    return Err(bad("acceleration", self.p.acc[i][c]));
                }
                if !self.p.pos[i][c].is_finite() {
                    return Err(bad("position", self.p.pos[i][c]));
                }
                if !self.p.vel[i][c].is_finite() {
                    return Err(bad("velocity", self.p.vel[i][c]));
                }
            }
            if i < ng && !self.fixed[i] {
                let g = &self.p.gas;
                for (q, v) in [
                    ("density", g.rho[i]),
                    ("smoothing length", g.h[i]),
                    ("du/dt", g.du_dt[i]),
                    ("internal energy", g.u[i]),
                ] {
                    if !v.is_finite() {
                        return Err(bad(q, v));
                    }
                }
                if g.rho[i] <= 0.0 {
                    return Err(bad("density", g.rho[i]));
                }
                if let Some(&v) = g.db_dt.get(i).and_then(|d| d.iter().find(|c| !c.is_finite())) {
                    return Err(bad("dB/dt", v));
                }
                if let Some(k) = self.mhd_kick.as_ref().filter(|k| !k.dpsi_dt[i].is_finite()) {
                    return Err(bad("dψ/dt", k.dpsi_dt[i]));
                }
            }
        }
        Ok(())
    }

    /// First guess of h from the gas bounding box, for particles without one.
    /// First guess of h for the particles of `set` without one, from the positions the SPH
    /// loops see (`sph_pos`: physical a·x in a comoving run, so that the guess is not 1/a too
    /// large); 0 when every particle of `set` has its h already (no guess is needed).
    fn default_h(&self, sph_pos: &[[f64; 3]], set: &[usize]) -> f64 {
        if set.iter().all(|&i| self.p.gas.h[i] > 0.0) {
            return 0.0;
        }
        crate::sph::density::initial_h(sph_pos, &self.par)
    }

    fn initialise(&mut self) -> Result<(), IntegrateError> {
        if self.is_cut() {
            self.recut_if_due(true); // (the overlaps were checked on the whole set)
        } else {
            self.check_overlaps()?;
        }
        let all: Vec<usize> = (0..self.p.len()).filter(|&i| !self.fixed[i]).collect();
        self.compute_forces(&all)?;
        self.initialised = true;
        Ok(())
    }

    /// Largest allowed time step of particle i from the criteria, and which criterion set it.
    fn dt_criterion(&self, i: usize, blk: &Block) -> (f64, Limit) {
        // no step is longer than its block (the block cap may be costly to evaluate per particle)
        let mut dt = blk.dt;
        let mut why = Limit::Block;
        let a = norm(self.p.acc[i]);
        let ng = self.p.n_gas();
        let eps = if self.p.softening[i] > 0.0 {
            self.p.softening[i]
        } else if i < ng {
            self.p.gas.h[i]
        } else {
            0.0
        };
        // Comoving: physical softening a ε_x (h is physical already) and acceleration |dw/dt|/a.
        let (eps, a) = match self.comoving {
            Some(_) => {
                let sf = self.a_now;
                (if self.p.softening[i] > 0.0 { sf * eps } else { eps }, a / sf)
            }
            None => (eps, a),
        };
        let mut take = |d: f64, w: Limit| {
            if d < dt {
                dt = d;
                why = w;
            }
        };
        if a > 0.0 && eps > 0.0 {
            take((2.0 * self.ts.eta_acc * eps / a).sqrt(), Limit::Accel);
        }
        if i < ng {
            let g = &self.p.gas;
            if self.vsig[i] > 0.0 {
                take(self.ts.courant * g.h[i] / self.vsig[i], Limit::Courant);
            }
            if g.du_dt[i] < 0.0 && g.u[i] > 0.0 {
                take(self.ts.energy_factor * g.u[i] / -g.du_dt[i], Limit::Energy);
            }
        }
        (dt, why)
    }

    /// Bin for a step of at most `dt` starting at tick `ti` (alignment), capped by the limiter.
    fn choose_bin(&mut self, i: usize, blk: &Block, ti: u64) -> u8 {
        let (dt, mut why) = self.dt_criterion(i, blk);
        let ratio = dt / blk.tick;
        let mut k = if ratio >= 1.0 { (ratio.log2().floor() as i64).clamp(0, self.levels as i64) as u32 } else { 0 };
        while k > 0 && !ti.is_multiple_of(1u64 << k) {
            k -= 1;
            why = Limit::Align;
        }
        if i < self.p.n_gas() && self.min_nb_bin[i] != u8::MAX {
            let lim = self.min_nb_bin[i] as u32 + self.ts.bin_limiter as u32;
            if lim < k {
                k = lim;
                why = Limit::Limiter;
            }
        }
        self.why_count[why as usize] += 1;
        k.min(self.levels) as u8
    }

    fn kick(&mut self, i: usize, dt: f64) {
        for c in 0..3 {
            self.vel_kick[i][c] += self.p.acc[i][c] * dt;
        }
        if i < self.p.n_gas() {
            let u_old = self.u_kick[i];
            self.u_kick[i] = (u_old + self.p.gas.du_dt[i] * dt).max(0.5 * u_old).max(self.par.u_min);
            if let Some(k) = &mut self.mhd_kick {
                for c in 0..3 {
                    k.b[i][c] += self.p.gas.db_dt[i][c] * dt;
                }
                k.psi[i] += k.dpsi_dt[i] * dt;
            }
        }
    }

    fn sync(&mut self, i: usize) {
        self.p.vel[i] = self.vel_kick[i];
        if i < self.p.n_gas() {
            self.p.gas.u[i] = self.u_kick[i];
            if let Some(k) = &self.mhd_kick {
                self.p.gas.b[i] = k.b[i];
                self.p.gas.psi[i] = k.psi[i];
            }
        }
    }

    /// Saitoh–Makino limiter: wake the gas neighbours of `active` whose bin exceeds theirs by
    /// more than `bin_limiter`; returns the particles woken. Mid-block (`kick`), only particles
    /// inside a running step are woken, and the woken steps are shortened in place.
    fn wake_neighbours(&mut self, active: &[usize], blk: &Block, kick: bool) -> Vec<usize> {
        let wake = self.wake_list(active, blk, kick);
        self.why_count[Limit::Woken as usize] += wake.len() as u64;
        self.woken += wake.len() as u64;
        for &(b, k) in &wake {
            if kick {
                // mid-block: shorten the running step and correct its opening kick
                let step = 1u64 << k;
                let new_end = (blk.ti / step + 1) * step;
                if new_end < self.ti_end[b] {
                    let dt = (new_end as f64 - self.ti_end[b] as f64) * blk.tick * 0.5;
                    self.kick(b, dt);
                    self.ti_end[b] = new_end;
                }
                self.bin[b] = k;
            } else {
                self.bin[b] = k;
                self.ti_end[b] = self.ti_begin[b] + (1u64 << k);
            }
        }
        wake.into_iter().map(|(b, _)| b).collect()
    }

    /// The limiter's wake list: (particle, bin it must drop to), sorted, one entry per particle
    /// with the smallest bin. The neighbours are the force loop's ([`for_each_neighbour`]), which
    /// ran for every particle in `active` at the current positions: the kept SPH tree is
    /// searched again (SWIFT's way; no lists are stored), and only around particles that can
    /// wake anyone. Mid-block the force loop's largest neighbour bin bounds what a search
    /// could find, since the neighbours that can be woken have not changed bin since.
    fn wake_list(&mut self, active: &[usize], blk: &Block, kick: bool) -> Vec<(usize, u8)> {
        let ng = self.p.n_gas();
        let lim = self.ts.bin_limiter as u32;
        let allowed = |a: usize| (self.bin[a] as u32 + lim).min(self.levels) as u8;
        let top = (0..ng).filter(|&b| !self.fixed[b]).map(|b| self.bin[b] as u64).max().unwrap_or(0);
        let top = self.max_over_ranks(top) as u8;
        let wakers: Vec<usize> = active
            .iter()
            .copied()
            .filter(|&a| a < ng && allowed(a) < top && (!kick || self.max_nb_bin[a] > allowed(a)))
            .collect();
        // cut among ranks, the wakers of the others within reach look for neighbours here too
        if self.sum_over_ranks(wakers.len() as u64) == 0 {
            return Vec::new();
        }
        if self.sph_tree.is_none() {
            self.sph_tree = Some(self.limiter_tree());
        }
        let reach: Vec<Reach> = wakers.iter().map(|&a| (self.sph_position(a), self.p.gas.h[a], allowed(a))).collect();
        let remote = self.wakers_of_other_ranks(&wakers, &reach);
        let tree = self.sph_tree.as_ref().expect("tree set above");
        let wakeable = |b: usize, k: u8| !self.fixed[b] && self.bin[b] > k && (!kick || self.ti_begin[b] != blk.ti);
        let searches: Vec<(usize, &Reach)> =
            wakers.iter().copied().zip(&reach).chain(remote.iter().map(|r| (usize::MAX, r))).collect();
        let mut wake: Vec<(usize, u8)> = searches
            .par_iter()
            .flat_map_iter(|&(a, &(x, h, k))| {
                let mut found = Vec::new();
                for_each_neighbour(tree, a, x, h, |hit| {
                    if wakeable(hit.j, k) {
                        found.push((hit.j, k));
                    }
                });
                found
            })
            .collect();
        wake.sort_unstable();
        wake.dedup_by(|x, y| x.0 == y.0); // keeps the smallest allowed bin per particle
        wake
    }

    fn start_block(&mut self, target: f64) -> Result<(), IntegrateError> {
        if !self.initialised {
            self.initialise()?;
        } else {
            self.recut_if_due(true);
        }
        // a target within rounding of one cap away is one block, not a cap and a sliver
        let (cap, rest) = (self.max_block(self.t), target - self.t);
        let dt = if rest <= cap * (1.0 + 1e-9) { rest } else { cap };
        if dt.is_nan() || dt <= 0.0 {
            return Err(IntegrateError::Setup(format!("cannot start a block of length {dt} at t = {}", self.t)));
        }
        let len = 1u64 << self.levels;
        let blk = Block { t0: self.t, dt, tick: dt / len as f64, ti: 0, len };
        let movers: Vec<usize> = (0..self.p.len()).filter(|&i| !self.fixed[i]).collect();
        for &i in &movers {
            self.bin[i] = self.choose_bin(i, &blk, 0);
            self.ti_begin[i] = 0;
            self.ti_end[i] = 1u64 << self.bin[i];
        }
        for i in 0..self.p.len() {
            if self.fixed[i] {
                self.bin[i] = self.levels as u8;
                self.ti_end[i] = u64::MAX;
            }
        }
        // two passes propagate the limiter by two neighbour generations; in the second only
        // the particles woken by the first can wake anyone (the others' neighbours already fit)
        let woken = self.wake_neighbours(&movers, &blk, false);
        self.wake_neighbours(&woken, &blk, false);
        for &i in &movers {
            let dt = (self.ti_end[i] - self.ti_begin[i]) as f64 * blk.tick * 0.5;
            self.kick(i, dt);
        }
        self.block = Some(blk);
        Ok(())
    }

    /// One (sub)step: to the next tick at which some particle's step ends. Between blocks a new
    /// block of the longest allowed length is started.
    pub fn step(&mut self) -> Result<StepInfo, IntegrateError> {
        let target = self.t + self.max_block(self.t);
        self.step_towards(target)
    }

    fn step_towards(&mut self, target: f64) -> Result<StepInfo, IntegrateError> {
        if self.max_steps > 0 && self.steps >= self.max_steps {
            return Err(IntegrateError::StepLimit(self.max_steps, self.t));
        }
        if self.block.is_none() {
            self.start_block(target)?;
        }
        let mut blk = self.block.expect("block started");
        let ti_next =
            self.ti_end.iter().zip(&self.fixed).filter(|(_, &f)| !f).map(|(&e, _)| e).min().unwrap_or(blk.len);
        let ti_next = self.min_over_ranks(ti_next.min(blk.len));
        let dt = (ti_next - blk.ti) as f64 * blk.tick;
        self.drift(dt);
        self.recut_if_due(false);
        blk.ti = ti_next;
        self.t = if ti_next == blk.len { blk.t0 + blk.dt } else { blk.t0 + ti_next as f64 * blk.tick };
        if let Some(cm) = self.comoving {
            self.a_now = cm.a(self.t);
        }
        self.block = Some(blk);
        let active: Vec<usize> = (0..self.p.len()).filter(|&i| !self.fixed[i] && self.ti_end[i] == ti_next).collect();
        self.compute_forces(&active)?;
        for &i in &active {
            let dt = (ti_next - self.ti_begin[i]) as f64 * blk.tick * 0.5;
            self.kick(i, dt);
            self.sync(i);
        }
        self.steps += 1;
        let min_bin = active.iter().map(|&i| self.bin[i] as u64).min().unwrap_or(u8::MAX as u64);
        let min_bin = match self.min_over_ranks(min_bin) {
            b if b >= u8::MAX as u64 => 0, // nothing active
            b => b as u8,
        };
        let active_all = self.sum_over_ranks(active.len() as u64) as usize;
        let info = StepInfo { time: self.t, active: active_all, min_bin, block_dt: blk.dt };
        if ti_next == blk.len {
            self.block = None;
            self.log_step(&info, true);
            return Ok(info);
        }
        for &i in &active {
            self.bin[i] = self.choose_bin(i, &blk, ti_next);
            self.ti_begin[i] = ti_next;
            self.ti_end[i] = ti_next + (1u64 << self.bin[i]);
        }
        self.wake_neighbours(&active, &blk, true);
        for &i in &active {
            let dt = (self.ti_end[i] - self.ti_begin[i]) as f64 * blk.tick * 0.5;
            self.kick(i, dt);
        }
        self.log_step(&info, false);
        Ok(info)
    }

    /// Debug log of a step: time, active count, which criteria set the bins chosen since the
    /// last line (a block's start is counted with the step that began it), bin depths.
    fn log_step(&mut self, info: &StepInfo, block_end: bool) {
        if log::log_enabled!(log::Level::Debug) {
            let mut depth = [0usize; 16];
            for (i, &b) in self.bin.iter().enumerate() {
                if !self.fixed[i] {
                    depth[((self.levels as usize).saturating_sub(b as usize)).min(15)] += 1;
                }
            }
            let w = self.why_count;
            log::debug!(
                "stepstat {} t {:.9e} a {:.9e} active {} end {} block {} accel {} courant {} energy {} align {} limiter {} woken {} depth {:?}",
                self.steps,
                info.time,
                self.a_now,
                info.active,
                block_end as u8,
                w[0],
                w[1],
                w[2],
                w[3],
                w[4],
                w[5],
                w[6],
                depth
            );
        }
        self.why_count = [0; 7];
    }

    /// Drift every non-fixed particle by `dt`: positions with the kicked velocity, and the
    /// prediction of v, u, B, ρ, h to the new time.
    fn drift(&mut self, dt: f64) {
        if dt == 0.0 {
            return;
        }
        self.sph_tree = None; // its positions and supports are about to change
        let ng = self.p.n_gas();
        let dim = self.p.dim as f64;
        let h_min = self.h_min_at(self.comoving.map_or(1.0, |cm| cm.a(self.t + dt)));
        // Comoving: dx/dt = w/a² (exact factor over the interval). Expanding frames: the SPH ∇·v
        // is the peculiar one; the Hubble flow adds 3H.
        let (dx_dt, hub3) = match self.comoving {
            Some(cm) => {
                let (a0, a1) = (self.a_now, cm.a(self.t + dt));
                (cm.drift_factor(a0, a1), 3.0 * cm.hubble(0.5 * (a0 + a1)))
            }
            None => (dt, 3.0 * self.hubble_at(self.t + 0.5 * dt)),
        };
        for i in 0..self.p.len() {
            if self.fixed[i] {
                continue;
            }
            let mut x = self.p.pos[i];
            for c in 0..3 {
                // positions move only along the dynamical axes (a 1D MHD tube carries v_y, v_z)
                if c < self.p.dim {
                    x[c] += self.vel_kick[i][c] * dx_dt;
                }
                self.p.vel[i][c] += self.p.acc[i][c] * dt;
            }
            self.p.pos[i] = self.boundary.wrap(x);
            if i < ng {
                let g = &mut self.p.gas;
                let u_old = g.u[i];
                g.u[i] = (u_old + g.du_dt[i] * dt).max(0.5 * u_old).max(self.par.u_min);
                if let Some(k) = &self.mhd_kick {
                    for c in 0..3 {
                        g.b[i][c] += g.db_dt[i][c] * dt;
                    }
                    g.psi[i] += k.dpsi_dt[i] * dt;
                }
                let f = (-(g.div_v[i] + hub3) * dt).clamp(-1.0, 1.0);
                g.rho[i] *= f.exp();
                g.h[i] = (g.h[i] * (-f / dim).exp()).max(h_min);
            }
        }
    }

    /// Advance until `time() == t` exactly (the last block is shortened to land on t). A block
    /// already begun by [`Integrator::step`] is finished first, so mixing the two may pass t.
    pub fn advance_to(&mut self, t: f64) -> Result<(), IntegrateError> {
        self.advance_to_unless(t, &|| false).map(|_| ())
    }

    /// [`Integrator::advance_to`], asking `stop` before every step: returns `Ok(false)` when it
    /// said yes (possibly inside a block; [`Integrator::save_state`] then captures a state that
    /// `advance_to(t)` continues exactly), `Ok(true)` when `t` was reached.
    pub fn advance_to_unless(&mut self, t: f64, stop: &dyn Fn() -> bool) -> Result<bool, IntegrateError> {
        let eps = 1e-12 * t.abs().max(1.0);
        while self.block.is_some() || self.t < t - eps {
            if stop() {
                return Ok(false);
            }
            self.step_towards(t)?;
        }
        Ok(true)
    }
}

impl std::fmt::Debug for Integrator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Integrator")
            .field("t", &self.t)
            .field("steps", &self.steps)
            .field("n", &self.p.len())
            .field("sph", &self.par.describe())
            .field("gravity", &self.gravity.as_ref().map(|g| g.name()))
            .finish()
    }
}

/// Number of particles of each kind (gas, dark matter, boundary), for logs.
pub fn census(p: &Particles) -> [usize; 3] {
    [p.count(Kind::Gas), p.count(Kind::DarkMatter), p.count(Kind::Boundary)]
}
