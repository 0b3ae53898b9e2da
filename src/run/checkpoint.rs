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

/// The checkpoint file in `restart_dir` (one rank, or ranks that replicate the particles).
pub fn path(restart_dir: &Path) -> PathBuf {
    restart_dir.join("checkpoint.bin")
}

/// Rank `rank`'s checkpoint file of a run cut among `ranks` ranks.
pub fn rank_path(restart_dir: &Path, rank: usize, ranks: usize) -> PathBuf {
    restart_dir.join(format!("checkpoint.{rank}-of-{ranks}.bin"))
}

/// A rank's file of a set being written: it replaces the rank's file once every rank wrote.
fn pending(file: &Path) -> PathBuf {
    let mut s = file.as_os_str().to_owned();
    s.push(".new");
    PathBuf::from(s)
}

/// The rank counts of the cut checkpoint sets in `restart_dir` (from the file names).
fn cut_counts(restart_dir: &Path) -> Vec<usize> {
    let Ok(entries) = std::fs::read_dir(restart_dir) else { return Vec::new() };
    let mut counts: Vec<usize> = entries
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let rest = name.strip_prefix("checkpoint.")?.strip_suffix(".bin")?;
            rest.split_once("-of-")?.1.parse().ok()
        })
        .collect();
    counts.sort_unstable();
    counts.dedup();
    counts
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
    let file = if integ.is_cut() { write_cut(restart_dir, &r)? } else { write_whole(restart_dir, &r)? };
    log::debug!("checkpoint at t = {} in {}", integ.time(), file.display());
    Ok(file)
}

/// Remove the files of the cut set of `ranks` ranks (a set the newest checkpoint replaced).
fn remove_set(restart_dir: &Path, ranks: usize) {
    (0..ranks).for_each(|k| drop(std::fs::remove_file(rank_path(restart_dir, k, ranks))));
}

/// The one checkpoint file (rank 0 writes), replacing any cut set.
fn write_whole(restart_dir: &Path, r: &Record) -> Result<PathBuf> {
    let file = path(restart_dir);
    r.write(&file)?;
    if crate::parallel::is_root() {
        cut_counts(restart_dir).into_iter().for_each(|n| remove_set(restart_dir, n));
    }
    Ok(file)
}

/// This rank's file of a cut set. In two phases, so that a rank dying mid-write never leaves a
/// set of mixed steps: each rank writes its pending file (`.new`), and once every rank has,
/// each renames its own into place. A stop before every rank has written leaves the previous
/// set whole; a stop between the renames leaves the new set whole across files and pending
/// files ([`read`] tells them apart by their steps). Collective.
fn write_cut(restart_dir: &Path, r: &Record) -> Result<PathBuf> {
    let world = crate::parallel::world();
    let (rank, ranks) = (world.rank(), world.size());
    let file = rank_path(restart_dir, rank, ranks);
    let written = r.write_here(&pending(&file));
    if world.any(written.is_err()) {
        let why = written.err().map(|e| format!("{e:#}")).unwrap_or_else(|| "this rank's file was written".into());
        anyhow::bail!("a rank could not write its checkpoint; the previous set is kept (rank {rank}: {why})");
    }
    std::fs::rename(pending(&file), &file).with_context(|| format!("renaming {}", pending(&file).display()))?;
    if rank == 0 {
        let _ = std::fs::remove_file(path(restart_dir));
        cut_counts(restart_dir).into_iter().filter(|&n| n != ranks).for_each(|n| remove_set(restart_dir, n));
    }
    Ok(rank_path(restart_dir, 0, ranks))
}

/// Which file this rank continues from: the one file, or (`cut`) its own of the set written
/// by as many ranks, with a clear error (the same on every rank) when the directory holds the
/// checkpoint of another layout or rank count.
fn file_to_read(restart_dir: &Path, cut: bool) -> Result<PathBuf> {
    let world = crate::parallel::world();
    let (rank, ranks) = (world.rank(), world.size());
    let counts = cut_counts(restart_dir);
    let whole = path(restart_dir).exists();
    let dir = restart_dir.display();
    if !cut {
        if !whole {
            if let Some(n) = counts.first() {
                anyhow::bail!(
                    "{dir} holds the checkpoint of a run cut among {n} ranks: continue it with `mpirun -np {n}` and \
                     run.domains = true (a cut checkpoint cannot change its rank count)"
                );
            }
        }
        return Ok(path(restart_dir));
    }
    if !counts.contains(&ranks) {
        match (counts.first(), whole) {
            (Some(n), _) => anyhow::bail!(
                "{dir} holds the checkpoint of a run cut among {n} ranks, not {ranks}: continue it with `mpirun -np \
                 {n}` (a cut checkpoint cannot change its rank count)"
            ),
            (None, true) => anyhow::bail!(
                "{} was written by one rank (or by ranks replicating the particles): continue it on one rank, or \
                 with --set run.domains=false on {ranks}",
                path(restart_dir).display()
            ),
            (None, false) => return Ok(rank_path(restart_dir, rank, ranks)), // read() names what is missing
        }
    }
    Ok(rank_path(restart_dir, rank, ranks))
}

/// Read the checkpoint in `restart_dir`: the one file, or (`cut`: the particles cut among the
/// ranks) this rank's file of the set. Where a write of a set was cut short, a rank may hold a
/// pending file (`.new`, written whole) besides its file: each rank first takes its pending file
/// if it has one, else its file, and that newest set is continued (its pending files renamed
/// into place) when all ranks' are of one step — as after a stop between the renames. Otherwise
/// (a stop before every rank had written) the pending files are removed and the previous set is
/// read, which must be of one step too.
pub fn read(restart_dir: &Path, cut: bool) -> Result<Saved> {
    let file = file_to_read(restart_dir, cut)?;
    if !cut {
        return read_file(restart_dir, &file);
    }
    let world = crate::parallel::world();
    let new = pending(&file);
    let has_new = new.exists();
    match read_set(restart_dir, if has_new { &new } else { &file }) {
        Ok(saved) => {
            if has_new {
                std::fs::rename(&new, &file).with_context(|| format!("renaming {}", new.display()))?;
                log::info!("continuing from the checkpoint set whose writing a stop interrupted (it was whole)");
            }
            Ok(saved)
        }
        Err(e) if world.any(has_new) => {
            log::warn!("the newest checkpoint files are not a whole set ({e:#}); continuing from the previous set");
            let _ = std::fs::remove_file(&new);
            read_set(restart_dir, &file)
        }
        Err(e) => Err(e),
    }
}

/// This rank's file `file` of a cut set, checked with the other ranks': every rank read its
/// own, and all are of the same step (collective; an error on every rank otherwise).
fn read_set(restart_dir: &Path, file: &Path) -> Result<Saved> {
    let world = crate::parallel::world();
    let saved = read_file(restart_dir, file);
    let step = saved.as_ref().ok().and_then(|s| s.integrator.u64("steps").ok());
    let mut w = [step.map_or(-1.0, |s| s as f64), step.map_or(-1.0, |s| -(s as f64))];
    world.all_reduce(&mut w, crate::parallel::Reduce::Min);
    if world.any(saved.is_err()) {
        let why = saved.err().map(|e| format!("{e:#}")).unwrap_or_else(|| "this rank's file is sound".into());
        anyhow::bail!("a rank could not read its checkpoint (rank {}: {why})", world.rank());
    }
    if w[0] != -w[1] {
        anyhow::bail!(
            "the ranks' checkpoint files in {} are of different steps ({} to {}): no set can be continued exactly",
            restart_dir.display(),
            w[0],
            -w[1]
        );
    }
    saved
}

/// Read the checkpoint file `file` of `restart_dir`.
fn read_file(restart_dir: &Path, file: &Path) -> Result<Saved> {
    let file = file.to_path_buf();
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
