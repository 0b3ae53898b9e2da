//! `OUT/restart/checkpoint.bin`: the run's exact state in one file written atomically (so the
//! particles, the integrator and the output loop can never be out of step with each other): the
//! integrator's complete state ([`Integrator::save_state`]), where the output loop stands (output
//! index, the interval's start, its sub-target), the cosmological frame, the periodic box and
//! the energy rows so far. Floats are stored as bit patterns.

use super::Frame;
use crate::integrate::Integrator;
use crate::io::checkpoint::Record;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Where the output loop of `run` stands: it continues at sub-target `substep` of the interval
/// (`t_prev`, `t_next`] that ends at output `next_output`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cursor {
    /// Index of the next snapshot.
    pub next_output: usize,
    /// Start of the current interval (the sub-targets are fractions of it).
    pub t_prev: f64,
    /// Output time the interval ends at (NaN once every output is written).
    pub t_next: f64,
    /// Next sub-target (1-based; above the count: only the snapshot is left).
    pub substep: usize,
}

/// A checkpoint as read back.
pub struct Saved {
    /// Output loop position.
    pub cursor: Cursor,
    /// Cosmological frame of isolated-sphere runs.
    pub frame: Option<Frame>,
    /// Periodic box side (code units; 0 if not periodic).
    pub box_size: f64,
    /// energies.csv rows so far.
    pub energies: Vec<[f64; 7]>,
    /// [`Integrator::save_state`].
    pub integrator: Record<'static>,
}

/// The checkpoint file in `restart_dir`.
pub fn path(restart_dir: &Path) -> PathBuf {
    restart_dir.join("checkpoint.bin")
}

/// Write the checkpoint (atomically).
pub fn write(
    restart_dir: &Path,
    integ: &Integrator,
    cursor: Cursor,
    frame: Option<Frame>,
    box_size: f64,
    energies: &[[f64; 7]],
) -> Result<PathBuf> {
    let mut r = Record::new();
    r.put_text("format", &format!("frozenflux {} checkpoint", env!("CARGO_PKG_VERSION")));
    r.put_u64s("cursor", vec![cursor.next_output as u64, cursor.substep as u64]);
    r.put_f64s("cursor_times", vec![cursor.t_prev, cursor.t_next]);
    if let Some(f) = frame {
        r.put_f64s("frame", vec![f.centre[0], f.centre[1], f.centre[2], f.a_init, f.box_size]);
    }
    r.put_f64("box_size", box_size);
    r.put_f64s("energies", energies.iter().flatten().copied().collect::<Vec<_>>());
    r.put_record("integrator", integ.save_state());
    let file = path(restart_dir);
    r.write(&file)?;
    log::debug!("checkpoint at t = {} in {}", integ.time(), file.display());
    Ok(file)
}

/// Read the checkpoint in `restart_dir`.
pub fn read(restart_dir: &Path) -> Result<Saved> {
    let file = path(restart_dir);
    if !file.exists() && restart_dir.join("state.json").exists() {
        anyhow::bail!(
            "{} holds a checkpoint of an older frozenflux (checkpoint.hdf5 + state.json) that cannot be continued \
             exactly; start the run again",
            restart_dir.display()
        );
    }
    let r = Record::read(&file).context("reading the checkpoint (run --restart)")?;
    let bad = |e: String| anyhow::anyhow!("{}: {e}", file.display());
    let c = r.u64s("cursor", Some(2)).map_err(bad)?;
    let ct = r.f64s("cursor_times", Some(2)).map_err(bad)?;
    let frame = match r.has("frame") {
        true => {
            let f = r.f64s("frame", Some(5)).map_err(bad)?;
            Some(Frame { centre: [f[0], f[1], f[2]], a_init: f[3], box_size: f[4] })
        }
        false => None,
    };
    let e = r.f64s("energies", None).map_err(bad)?;
    if e.len() % 7 != 0 {
        return Err(bad(format!("energies hold {} values, not rows of 7", e.len())));
    }
    Ok(Saved {
        cursor: Cursor { next_output: c[0] as usize, substep: c[1] as usize, t_prev: ct[0], t_next: ct[1] },
        frame,
        box_size: r.f64("box_size").map_err(bad)?,
        energies: e.chunks_exact(7).map(|w| w.try_into().expect("7 values")).collect(),
        integrator: r.record("integrator").map_err(bad)?.clone(),
    })
}

/// Where to continue with the output times `outputs` (which may differ from the saved run's,
/// e.g. a later end time): exactly at the saved cursor when its interval is still among the
/// outputs, else at the first output after `time` with a fresh interval (returned as None).
pub fn resume(c: &Cursor, outputs: &[f64], time: f64) -> (usize, Option<Cursor>) {
    if c.next_output > 0 && outputs.get(c.next_output).is_some_and(|t| t.to_bits() == c.t_next.to_bits()) {
        return (c.next_output, Some(*c));
    }
    let k = outputs.iter().position(|&t| t > time + 1e-12 * time.abs().max(1.0)).unwrap_or(outputs.len());
    if c.t_next.is_finite() {
        log::warn!(
            "the output times changed since the checkpoint: continuing from t = {time} with output {k} (the sub-steps \
             differ from an uninterrupted run's, so it is not bit-identical)"
        );
    }
    (k, None)
}
