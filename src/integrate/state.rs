//! Export and import of the integrator's complete state, for exact restarts: a run continued
//! from a checkpoint takes exactly the steps, and produces exactly the bits, of a run that was
//! never stopped. Saved: the particles (every field, predicted values included), the leapfrog's
//! kicked v, u, B, ψ, the rates dψ/dt, Ω, v_sig, the time bins, step starts and ends, the
//! minimum neighbour bins of the bin limiter, the current block (a checkpoint may fall
//! inside one), time, scale factor, counters, and the gravity solver's own state; cut among
//! ranks, each rank saves its share and the cut's state (`Integrator::restore_on_domains`
//! continues it on as many ranks). Not saved: what
//! the configuration determines (SPH/MHD parameters, time-step criteria, the block cap, Λ, the
//! comoving background), and the per-call scratch recomputed at every force call.

use super::{Block, IntegrateError, Integrator};
use crate::io::checkpoint::{particles_from_record, particles_record, Record};

fn setup(e: String) -> IntegrateError {
    IntegrateError::Setup(format!("restoring the checkpoint: {e}"))
}

impl Integrator {
    /// The complete dynamical state (see the module docs).
    pub fn save_state(&self) -> Record<'_> {
        let mut r = Record::new();
        if let Some(d) = self.save_domains() {
            r.put_record("domains", d); // this rank's share (see `domains`)
        }
        r.put_record("particles", particles_record(&self.p));
        r.put_u64("comoving", self.comoving.is_some() as u64);
        r.put_f64("t", self.t);
        r.put_f64("a_now", self.a_now);
        r.put_u64("steps", self.steps);
        r.put_u64("force_evaluations", self.force_evaluations);
        r.put_u64("initialised", self.initialised as u64);
        r.put_u64("levels", self.levels as u64);
        r.put_u8s("fixed", self.fixed.iter().map(|&f| f as u8).collect::<Vec<_>>());
        r.put_vec3s("vel_kick", &self.vel_kick);
        r.put_f64s("u_kick", &self.u_kick);
        if let Some(k) = &self.mhd_kick {
            r.put_vec3s("b_kick", &k.b);
            r.put_f64s("psi_kick", &k.psi);
            r.put_f64s("dpsi_dt", &k.dpsi_dt);
        }
        r.put_f64s("omega", &self.omega);
        r.put_f64s("vsig", &self.vsig);
        r.put_u8s("min_nb_bin", &self.min_nb_bin);
        r.put_u8s("bin", &self.bin);
        r.put_u64s("ti_begin", &self.ti_begin);
        r.put_u64s("ti_end", &self.ti_end);
        if let Some(b) = &self.block {
            r.put_f64s("block", vec![b.t0, b.dt, b.tick]);
            r.put_u64s("block_ticks", vec![b.ti, b.len]);
        }
        if let Some(g) = &self.gravity {
            r.put_record("gravity", g.save_state());
        }
        r
    }

    /// Continue from a state saved by [`Integrator::save_state`]. Call it on an integrator set up
    /// exactly as the saved one was (same configuration and builder calls, e.g.
    /// [`Integrator::with_comoving`]); it replaces the particles and every dynamical variable.
    pub fn restore_state(&mut self, r: &Record) -> Result<(), IntegrateError> {
        let p = particles_from_record(r.record("particles").map_err(setup)?).map_err(setup)?;
        p.validate()?;
        if (r.u64("comoving").map_err(setup)? != 0) != self.comoving.is_some() {
            return Err(setup("the checkpoint and the run disagree on comoving integration".into()));
        }
        let (n, ng) = (p.len(), p.n_gas());
        let block = self.saved_block(r)?;
        let levels = r.u64("levels").map_err(setup)?;
        if block.is_some() && levels != self.levels as u64 {
            return Err(setup(format!(
                "the checkpoint lies inside a block of 2^{levels} ticks; timestep.max_levels = {} cannot change there",
                self.levels
            )));
        }
        let f = |name: &str, len: usize| r.f64s(name, Some(len)).map(<[f64]>::to_vec).map_err(setup);
        let v3 = |name: &str, len: usize| r.vec3s(name, len).map_err(setup);
        let u8s = |name: &str, len: usize| r.u8s(name, Some(len)).map(<[u8]>::to_vec).map_err(setup);
        let u64s = |name: &str| r.u64s(name, Some(n)).map(<[u64]>::to_vec).map_err(setup);
        self.vel_kick = v3("vel_kick", n)?;
        self.u_kick = f("u_kick", ng)?;
        if let Some(k) = &mut self.mhd_kick {
            // (a pure-hydro run stores none; older checkpoints of one hold unused copies)
            k.b = v3("b_kick", ng)?;
            k.psi = f("psi_kick", ng)?;
            k.dpsi_dt = f("dpsi_dt", ng)?;
        }
        self.omega = f("omega", ng)?;
        self.vsig = f("vsig", ng)?;
        self.min_nb_bin = u8s("min_nb_bin", ng)?;
        self.bin = u8s("bin", n)?;
        self.fixed = u8s("fixed", n)?.into_iter().map(|x| x != 0).collect();
        self.ti_begin = u64s("ti_begin")?;
        self.ti_end = u64s("ti_end")?;
        self.max_nb_bin = vec![0; ng]; // set again by the next force loop, before it is read
        self.sph_tree = None; // rebuilt from the restored positions when the limiter needs it
        self.t = r.f64("t").map_err(setup)?;
        self.a_now = r.f64("a_now").map_err(setup)?;
        self.steps = r.u64("steps").map_err(setup)?;
        self.force_evaluations = r.u64("force_evaluations").map_err(setup)?;
        self.initialised = r.u64("initialised").map_err(setup)? != 0;
        self.block = block;
        match (&mut self.gravity, r.has("gravity")) {
            (Some(g), true) => g.restore_state(r.record("gravity").map_err(setup)?, &p).map_err(setup)?,
            (None, false) => {}
            _ => return Err(setup("the checkpoint and the run disagree on whether there is self-gravity".into())),
        }
        self.p = p;
        Ok(())
    }

    fn saved_block(&self, r: &Record) -> Result<Option<Block>, IntegrateError> {
        if !r.has("block") {
            return Ok(None);
        }
        let b = r.f64s("block", Some(3)).map_err(setup)?;
        let k = r.u64s("block_ticks", Some(2)).map_err(setup)?;
        if k[1] != 1u64 << self.levels.min(63) || k[0] > k[1] {
            return Err(setup(format!("block at tick {} of {} does not fit 2^{} ticks", k[0], k[1], self.levels)));
        }
        Ok(Some(Block { t0: b[0], dt: b[1], tick: b[2], ti: k[0], len: k[1] }))
    }
}
