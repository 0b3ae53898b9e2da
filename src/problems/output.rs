//! The output contract of `frozenflux problem NAME --out DIR` (DESIGN.md): `final.csv`,
//! `summary.json`, `energies.csv`; PNG profiles are written by each problem.

use crate::io::{atomic_write, atomic_write_with};
use crate::particles::Particles;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::Instant;

/// One row of `energies.csv` (the integrator's energy ledger).
pub use crate::integrate::EnergyRow;

/// Write `energies.csv` with columns `t,kinetic,thermal,potential,magnetic,total`.
pub fn write_energies(dir: &Path, rows: &[EnergyRow]) -> std::io::Result<()> {
    let mut s = String::from("t,kinetic,thermal,potential,magnetic,total\n");
    for r in rows {
        let _ = writeln!(s, "{},{},{},{},{},{}", r.t, r.kinetic, r.thermal, r.potential, r.magnetic, r.total());
    }
    atomic_write(&dir.join("energies.csv"), s.as_bytes())
}

/// Write `final.csv`: one row per particle, columns `id,x,y,z,vx,vy,vz,rho,p,u,h,Bx,By,Bz,divB`.
/// `pressure[i]` is the gas pressure of gas particle i; collisionless particles get 0 in gas columns.
/// `b_scale` converts the internal field to the problem's field unit (e.g. 1/√(4π) for
/// Heaviside–Lorentz test problems).
pub fn write_final_csv(dir: &Path, p: &Particles, pressure: &[f64], b_scale: f64) -> std::io::Result<()> {
    // streamed row by row: at 10⁶ particles the whole text would be ~350 MB, the run's peak
    atomic_write_with(&dir.join("final.csv"), |f| {
        let mut w = std::io::BufWriter::with_capacity(1 << 20, f);
        writeln!(w, "id,x,y,z,vx,vy,vz,rho,p,u,h,Bx,By,Bz,divB")?;
        let ng = p.n_gas();
        for i in 0..p.len() {
            let [x, y, z] = p.pos[i];
            let [vx, vy, vz] = p.vel[i];
            let (rho, pr, u, h, b, db) = if i < ng {
                let g = &p.gas;
                (g.rho[i], pressure[i], g.u[i], g.h[i], g.b_at(i), g.div_b_at(i))
            } else {
                (0.0, 0.0, 0.0, 0.0, [0.0; 3], 0.0)
            };
            writeln!(
                w,
                "{},{x},{y},{z},{vx},{vy},{vz},{rho},{pr},{u},{h},{},{},{},{}",
                p.id[i],
                b[0] * b_scale,
                b[1] * b_scale,
                b[2] * b_scale,
                db * b_scale
            )?;
        }
        w.flush()
    })
}

/// `summary.json`: the contract's fields plus problem-specific extras.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Summary {
    /// Problem name.
    pub problem: String,
    /// Number of particles simulated (excluding fixed boundary particles, if any, which are listed in `extra`).
    pub n_particles: usize,
    /// End time reached.
    pub t_end: f64,
    /// Wall-clock seconds of the run.
    pub wall_s: f64,
    /// Error norms against the reference, e.g. `"L1": {"rho": …}`.
    #[serde(flatten)]
    pub norms: BTreeMap<String, BTreeMap<String, f64>>,
    /// Anything else the problem measures (shock radius, energy drift, steps …).
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Summary {
    /// The shared end of every problem run: the end time reached, the steps taken and the wall
    /// seconds since `start` go into the summary, which is written to `out/summary.json` and
    /// returned.
    pub fn finish(mut self, t_end: f64, steps: u64, start: Instant, out: &Path) -> std::io::Result<Self> {
        self.t_end = t_end;
        self.wall_s = start.elapsed().as_secs_f64();
        self.extra.insert("steps".into(), steps.into());
        if let Some(line) = crate::parallel::traffic_report(steps) {
            log::info!("{line}");
        }
        self.write(out)?;
        Ok(self)
    }

    /// Write `DIR/summary.json`.
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        atomic_write(&dir.join("summary.json"), text.as_bytes())
    }
}
