//! `frozenflux run`: initial conditions → integrator → snapshots, energies, checkpoints.
//!
//! Cosmological runs are integrated the paper's way: an isolated sphere in *physical*
//! coordinates with the Hubble flow in the velocities, plain Newtonian gravity, plus the Ω_Λ H0² x
//! term of eq. (14) when Ω_Λ ≠ 0. Time runs from t(z_init) to t(z_final) of the background
//! cosmology. Snapshots are written in GADGET's comoving conventions about the sphere's centre
//! (see [`snapshot_frame`]), so yt and pynbody see a comoving box.
//!
//! **Periodic boxes** (`ic.kind = "file"`, `run.cosmological = true`, `gravity.solver =
//! "treepm"`, e.g. GADGET-2's `lcdm_gas`): integrated in comoving coordinates with periodic
//! TreePM gravity ([`Integrator::with_comoving`]); the box side is `gravity.box_size` (comoving
//! code units) or the file's BoxSize; snapshots carry it as the periodic BoxSize.
//!
//! Checkpoints (`OUT/restart/checkpoint.bin`, see [`checkpoint`]) hold the complete state of the
//! integrator and of the output loop, bit for bit; `run --restart` continues from one exactly: its
//! snapshots are bit-identical to those of a run that was never stopped (same configuration).
//! A checkpoint is written every `output.checkpoint_minutes`, at the end, after `run.max_steps`
//! steps, and on SIGINT/SIGTERM ([`signals`]); all files are written atomically, so a SIGKILL at
//! any moment leaves the previous snapshot and checkpoint intact.

use crate::config::{Config, IcKind, Units};
use crate::cosmology::Cosmology;
use crate::ic::IcInfo;
use crate::integrate::EnergyRow;
use crate::integrate::{Boundary, Comoving, HubbleFlow, IntegrateError, Integrator};
use crate::io::{self, SnapshotMeta};
use crate::particles::Particles;
use crate::progress::Progress;
use crate::units::UnitSystem;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod checkpoint;
pub mod signals;

use checkpoint::Cursor;

/// How `run` was invoked.
#[derive(Debug, Clone)]
pub struct RunOptions {
    /// Output directory.
    pub out: PathBuf,
    /// Continue from `OUT/restart/`.
    pub restart: bool,
    /// No progress output.
    pub quiet: bool,
    /// Directory that relative paths in the parameter file are relative to.
    pub base_dir: PathBuf,
    /// The parameter file as run (written into every snapshot).
    pub params_text: String,
}

/// The cosmological frame of a run in physical coordinates.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
pub struct Frame {
    /// Expansion centre (physical, fixed).
    pub centre: [f64; 3],
    /// Scale factor at the start.
    pub a_init: f64,
    /// Side of the enclosing box at the start (physical).
    pub box_size: f64,
}

/// What the run did.
#[derive(Debug, Clone, Default)]
pub struct RunReport {
    /// Snapshot files written.
    pub snapshots: Vec<PathBuf>,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds.
    pub wall_s: f64,
    /// Energy rows.
    pub energies: Vec<EnergyRow>,
}

/// The internal unit system a run's config asks for.
pub fn unit_system(cfg: &Config) -> UnitSystem {
    match cfg.run.units {
        Units::KpcMsunKms => UnitSystem::cluster(),
        Units::Dimensionless => UnitSystem::dimensionless(),
    }
}

/// Positions and velocities as a snapshot stores them about the expansion centre: a point fixed
/// in comoving coordinates at the box centre, peculiar velocities v − H(r − c).
pub fn snapshot_frame(p: &Particles, frame: &Frame, a: f64, hubble_rate: f64) -> Particles {
    let mut q = p.clone();
    let stretch = a / frame.a_init;
    for i in 0..q.len() {
        for c in 0..3 {
            let d = p.pos[i][c] - frame.centre[c];
            q.pos[i][c] = frame.centre[c] * stretch + d;
            q.vel[i][c] = p.vel[i][c] - hubble_rate * d;
        }
    }
    q
}

fn snapshot_name(out: &Path, k: usize) -> PathBuf {
    out.join(format!("snap_{k:03}.hdf5"))
}

/// Refuse to run into a directory that already holds snapshots (unless forced or restarting).
fn check_output_dir(out: &Path, force: bool, restart: bool) -> Result<()> {
    if force || restart || !out.exists() {
        return Ok(());
    }
    let existing: Vec<_> = std::fs::read_dir(out)
        .with_context(|| format!("cannot list output directory {}", out.display()))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("snap_") && n.ends_with(".hdf5"))
        .collect();
    if !existing.is_empty() {
        bail!(
            "output directory {} already holds {} snapshot(s) (e.g. {}); refusing to overwrite: choose another --out, \
             pass --set output.force=true, or --restart to continue",
            out.display(),
            existing.len(),
            existing[0]
        );
    }
    Ok(())
}

/// Times at which snapshots are written (index 0 = the start). An output redshift outside the
/// run is an error (also caught by `Config::check`), never dropped silently.
fn output_times(cfg: &Config, cosmo: Option<&Cosmology>, units: &UnitSystem, t0: f64, t1: f64) -> Result<Vec<f64>> {
    let n = cfg.output.n_snapshots;
    match cosmo {
        Some(c) => {
            let (a0, a1) = (c.a_of_time(t0, units), c.a_of_time(t1, units));
            let mut ts = vec![t0];
            if cfg.output.redshifts.is_empty() {
                for k in 1..=n {
                    let a = a0 * (a1 / a0).powf(k as f64 / n as f64);
                    ts.push(if k == n { t1 } else { c.time(a, units) });
                }
            } else {
                let mut zs = cfg.output.redshifts.clone();
                zs.sort_by(|a, b| b.total_cmp(a));
                for z in zs {
                    let t = c.time(1.0 / (1.0 + z), units);
                    if !(t > t0 && t <= t1 * (1.0 + 1e-12)) {
                        bail!(
                            "output.redshifts: {z} is outside the run's range; allowed: cosmology.z_final = {} <= z < \
                             cosmology.z_init = {}",
                            cfg.cosmology.z_final,
                            cfg.cosmology.z_init
                        );
                    }
                    ts.push(t);
                }
            }
            Ok(ts)
        }
        None => Ok((0..=n.max(1)).map(|k| t0 + (t1 - t0) * k as f64 / n.max(1) as f64).collect()),
    }
}

fn energy_row_array(r: &EnergyRow, a: f64) -> [f64; 7] {
    [r.t, r.kinetic, r.thermal, r.potential, r.magnetic, r.total(), a]
}

fn write_energies(out: &Path, rows: &[[f64; 7]], cosmological: bool) -> Result<()> {
    let mut s = String::from("t,kinetic,thermal,potential,magnetic,total");
    s.push_str(if cosmological { ",a,z\n" } else { "\n" });
    for r in rows {
        let _ = write!(s, "{},{},{},{},{},{}", r[0], r[1], r[2], r[3], r[4], r[5]);
        if cosmological {
            let _ = write!(s, ",{},{}", r[6], 1.0 / r[6] - 1.0);
        }
        s.push('\n');
    }
    io::atomic_write(&out.join("energies.csv"), s.as_bytes())
        .with_context(|| format!("writing {}/energies.csv", out.display()))
}

/// Snapshot metadata at time `t` (scale factor `a` for cosmological runs).
pub fn snapshot_meta(cfg: &Config, a: Option<f64>, t: f64, frame: Option<&Frame>, params: &str) -> SnapshotMeta {
    let cosmological = a.is_some();
    SnapshotMeta {
        time: a.unwrap_or(t),
        redshift: a.map(|a| 1.0 / a - 1.0).unwrap_or(0.0),
        cosmological,
        hubble: if cosmological { cfg.cosmology.hubble } else { 1.0 },
        omega_m: if cosmological { cfg.cosmology.omega_m } else { 0.0 },
        omega_lambda: if cosmological { cfg.cosmology.omega_lambda } else { 0.0 },
        box_size: frame.map(|f| f.box_size / f.a_init * cfg.cosmology.hubble).unwrap_or(0.0),
        units: unit_system(cfg),
        kernel: serde_json::to_value(cfg.sph.kernel)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        params: params.to_string(),
        source: String::new(),
    }
}

/// The frame and initial Hubble rate of generated cosmological ICs (None for other ICs).
pub fn ic_frame(cfg: &Config, info: &IcInfo) -> Option<(Frame, f64)> {
    if !cfg.run.cosmological {
        return None;
    }
    let a_init = info.scale_factor?;
    Some((Frame { centre: info.centre, a_init, box_size: info.box_size }, info.hubble_rate?))
}

/// Metadata of a snapshot holding generated ICs.
pub fn ic_snapshot_meta(cfg: &Config, info: &IcInfo) -> SnapshotMeta {
    let frame = ic_frame(cfg, info).map(|f| f.0);
    let mut m =
        snapshot_meta(cfg, frame.map(|f| f.a_init), info.time.unwrap_or(0.0), frame.as_ref(), &cfg.to_commented_toml());
    if frame.is_none() && info.box_size > 0.0 {
        m.box_size = info.box_size;
    }
    m
}

/// Sub-targets per output interval: the integrator is advanced to 20 evenly spaced times between
/// outputs (energy rows, progress, checkpoints fall on them).
const SUBSTEPS: usize = 20;

/// The run stopped early and wrote a checkpoint: a SIGINT/SIGTERM arrived, or `run.max_steps`
/// steps were taken. `run --restart` continues exactly where it stopped.
#[derive(Debug, Clone)]
pub struct Stopped {
    /// The signal that stopped it (None: `run.max_steps`).
    pub signal: Option<i32>,
    /// Time of the checkpoint.
    pub time: f64,
    /// Steps taken by the whole run (including before earlier restarts).
    pub steps: u64,
    /// The checkpoint file.
    pub checkpoint: PathBuf,
}

impl Stopped {
    /// Process exit status: 128 + the signal number (the shell convention), 1 for `run.max_steps`.
    pub fn exit_code(&self) -> i32 {
        self.signal.map_or(1, |s| 128 + s)
    }
}

impl std::fmt::Display for Stopped {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.signal {
            Some(s) => write!(f, "stopped by {} at t = {} after {} steps", signals::name(s), self.time, self.steps)?,
            None => write!(f, "stopped after run.max_steps = {} steps at t = {}", self.steps, self.time)?,
        }
        write!(f, "; checkpoint written to {}: continue with `frozenflux run --restart`", self.checkpoint.display())?;
        if self.signal.is_none() {
            write!(f, " and a larger run.max_steps (0 = no limit)")?;
        }
        Ok(())
    }
}

impl std::error::Error for Stopped {}

/// Initial particles, cosmological frame and periodic box side of a fresh (not restarted) run.
fn initial_state(
    cfg: &Config,
    opts: &RunOptions,
    units: &UnitSystem,
    periodic: bool,
) -> Result<(Particles, Option<Frame>, f64)> {
    let mut box_size = cfg.gravity.box_size;
    let (mut particles, frame) = match cfg.ic.kind {
        IcKind::File => {
            if cfg.run.cosmological && !periodic {
                bail!(
                    "ic.kind = \"file\" with run.cosmological = true is integrated as a periodic comoving box and \
                     needs gravity.solver = \"treepm\"; set run.cosmological = false for non-cosmological GADGET ICs"
                );
            }
            let path = opts.base_dir.join(&cfg.ic.file);
            let (mut p, mut meta) = io::read_any(&path)?;
            log::info!("read {} particles from {} ({})", p.len(), path.display(), meta.source);
            if periodic {
                // The file's h-units (GADGET kpc/h, 1e10 Msun/h) with the run's h.
                let file_box = meta.box_size / cfg.cosmology.hubble;
                io::rescale_hubble(&mut p, &mut meta, cfg.cosmology.hubble);
                if box_size <= 0.0 {
                    box_size = file_box;
                }
                set_initial_gas_energy(&mut p, cfg, units);
            }
            (p, None)
        }
        _ => {
            let (p, info) = crate::ic::generate(cfg)?;
            for line in info.lines() {
                log::info!("ic: {line}");
            }
            (p, ic_frame(cfg, &info).map(|f| f.0))
        }
    };
    if cfg.mhd.enabled && particles.gas.b.iter().any(|b| *b != [0.0; 3]) {
        for w in crate::mhd::check_field(&particles, units.magnetic_gauss())? {
            log::warn!("{w}");
        }
    }
    if cfg.gravity.collisionless_gas && particles.n_gas() > 0 {
        log::info!("gravity.collisionless_gas: {} gas particles become collisionless", particles.n_gas());
        let mut q = Particles::new(particles.dim);
        for i in 0..particles.len() {
            let kind = if i < particles.n_gas() { crate::particles::Kind::DarkMatter } else { particles.kind[i] };
            q.push(kind, particles.id[i], particles.mass[i], particles.pos[i], particles.vel[i]);
        }
        particles = q;
    }
    Ok((particles, frame, box_size))
}

/// Run a simulation as configured.
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunReport> {
    let began = Instant::now();
    let units = unit_system(cfg);
    let out = &opts.out;
    check_output_dir(out, cfg.output.force, opts.restart)?;
    let cosmo = if cfg.run.cosmological { Some(Cosmology::from_config(&cfg.cosmology)?) } else { None };

    // Initial conditions (or the checkpoint).
    let restart_dir = out.join("restart");
    // Periodic comoving box: cosmological file ICs with the TreePM solver.
    let periodic = cfg.run.cosmological && cfg.gravity.solver == crate::config::Solver::Treepm;
    if periodic && cfg.mhd.enabled && cfg.mhd.cleaning {
        bail!(
            "mhd.cleaning = true is not available in a periodic comoving run (run.cosmological = true with \
             gravity.solver = \"treepm\"): the cleaning equations lack their comoving factors (the a-scaling of c_h, \
             of the ψ damping and of the ∇·B source); set mhd.cleaning = false, or run the isolated physical-frame \
             sphere (gravity.solver = \"tree\")"
        );
    }
    if periodic && cfg.ic.kind != IcKind::File {
        bail!(
            "gravity.solver = \"treepm\" integrates a periodic comoving box from an IC file (ic.kind = \"file\"); the \
             generated cosmological ICs are isolated spheres: use solver = \"tree\" for them"
        );
    }
    let saved = if opts.restart {
        for d in [out.as_path(), restart_dir.as_path()] {
            let n = io::remove_stale_temporaries(d);
            if n > 0 {
                log::info!("removed {n} temporary file(s) of an interrupted write in {}", d.display());
            }
        }
        Some(checkpoint::read(&restart_dir)?)
    } else {
        None
    };
    let (mut particles, frame, box_size) = match &saved {
        Some(s) => {
            let p = s.integrator.record("particles").and_then(crate::io::checkpoint::particles_from_record);
            (p.map_err(anyhow::Error::msg).context("reading the checkpoint's particles")?, s.frame, s.box_size)
        }
        None => initial_state(cfg, opts, &units, periodic)?,
    };
    if periodic && box_size <= 0.0 {
        bail!("a periodic box needs its side: set gravity.box_size (comoving, code length units)");
    }
    crate::gravity::assign_softening_for_run(&mut particles, cfg);
    let a_start = |t: f64| cosmo.as_ref().map(|c| c.a_of_time(t, &units)).unwrap_or(1.0);
    let new_solver = || crate::gravity::solver_for_box(&cfg.gravity, units.g, box_size).map_err(anyhow::Error::msg);
    let (t_start_run, t_end) = match &cosmo {
        Some(c) => {
            (c.time(1.0 / (1.0 + cfg.cosmology.z_init), &units), c.time(1.0 / (1.0 + cfg.cosmology.z_final), &units))
        }
        None => (cfg.run.t_begin, cfg.run.t_end),
    };
    let outputs = output_times(cfg, cosmo.as_ref(), &units, t_start_run, t_end)?;
    // The potential of the starting state, so the first energies.csv row has it too (periodic:
    // of the comoving positions, as the integrator computes it). A checkpoint has it already.
    match new_solver()? {
        Some(mut g) if saved.is_none() => {
            if periodic {
                let a = a_start(t_start_run);
                let mut q = particles.clone();
                let b = Boundary::periodic([box_size; 3]);
                q.pos.iter_mut().for_each(|x| *x = b.wrap([x[0] / a, x[1] / a, x[2] / a]));
                particles.pot = crate::gravity::compute_all(g.as_mut(), &q).1.iter().map(|f| f / a).collect();
            } else {
                particles.pot = crate::gravity::compute_all(g.as_mut(), &particles).1;
            }
        }
        _ => {}
    }

    let mut cfg_run = cfg.clone();
    cfg_run.run.t_begin = t_start_run;
    let gravity = new_solver()?;
    if let Some(g) = &gravity {
        log::info!("gravity: {}", g.name());
    }
    let mut integ = Integrator::new(particles, &cfg_run, gravity, Boundary::open())?;
    match &cosmo {
        Some(c) if periodic => {
            integ = integ.with_comoving(Comoving { cosmo: *c, h0: c.h0_code(&units), box_size })?;
            log::info!("comoving integration in a periodic box of side {box_size} (code units, comoving)");
        }
        Some(c) => {
            if let (Some(f), true) = (&frame, cfg.cosmology.exact_hubble_flow) {
                integ = integ.with_hubble_flow(HubbleFlow { cosmo: *c, h0: c.h0_code(&units), centre: f.centre })?;
                log::info!("physical frame: the Hubble flow about the sphere's centre is taken out of the SPH sums");
            }
            if cfg.cosmology.omega_lambda != 0.0 {
                integ = integ.with_lambda_acceleration(cfg.cosmology.omega_lambda, c.h0_code(&units));
            }
        }
        None => {}
    }
    if let Some(c) = &cosmo {
        // blocks of Δln a ≤ max_dlna: dt = Δln a / H(a(t))
        let (c, u, dlna) = (*c, units, cfg.timestep.max_dlna);
        integ = integ.with_block_cap(Box::new(move |t| dlna / c.hubble_rate(c.a_of_time(t, &u), &u)));
    }
    log::info!("sph: {}", integ.params().describe());
    let (mut energies, mut next_output, mut resume_at) = match &saved {
        Some(s) => {
            integ.restore_state(&s.integrator)?;
            let (k, at) = checkpoint::resume(&s.cursor, &outputs, integ.time());
            log::info!("restarting from t = {} (step {}), next output {k}", integ.time(), integ.steps());
            (s.energies.clone(), k, at)
        }
        None => (Vec::new(), 0, None),
    };

    let scale_factor = |t: f64| cosmo.as_ref().map(|c| c.a_of_time(t, &units)).unwrap_or(1.0);
    let meta_at = |t: f64| {
        let mut m = snapshot_meta(cfg, cosmo.as_ref().map(|_| scale_factor(t)), t, frame.as_ref(), &opts.params_text);
        if periodic {
            m.box_size = box_size * cfg.cosmology.hubble;
        }
        m
    };
    let mut report = RunReport::default();
    let write_snap = |integ: &Integrator, k: usize, report: &mut RunReport| -> Result<()> {
        let t = integ.time();
        let p = match (&cosmo, &frame) {
            (Some(c), Some(f)) => {
                snapshot_frame(integ.particles(), f, scale_factor(t), c.hubble_rate(scale_factor(t), &units))
            }
            _ => integ.physical_particles(),
        };
        let path = snapshot_name(out, k);
        let meta = meta_at(t);
        io::write_snapshot(&path, &p, &meta)?;
        if cosmo.is_some() {
            // The halo catalogue of every cosmological snapshot (DESIGN.md), physical kpc and M☉.
            let halos = crate::analysis::pipeline::snapshot_halos(&p, &meta, cfg.analysis.fof_linking_length);
            let msun = units.mass_g / crate::units::cgs::M_SUN;
            let csv = crate::analysis::halos::halos_csv(&halos, units.length_cm / crate::units::cgs::KPC, msun);
            io::atomic_write(&out.join(format!("halos_{k:03}.csv")), csv.as_bytes())?;
            let limit = cfg.analysis.max_boundary_frac;
            if let Some(w) = crate::analysis::halos::contamination_warning(&halos, limit, msun) {
                log::warn!("halos_{k:03}.csv (z = {:.3}): {w}", 1.0 / scale_factor(t) - 1.0);
            }
        }
        if cfg.analysis.on_the_fly {
            let opts = crate::analysis::pipeline::AnalyseOptions::from_config(cfg)?;
            crate::analysis::pipeline::analyse(
                std::slice::from_ref(&path),
                &out.join(format!("analysis_{k:03}")),
                &opts,
            )?;
        }
        log::info!(
            "wrote {} (t = {t:.6e}{})",
            path.display(),
            if cosmo.is_some() { format!(", z = {:.3}", 1.0 / scale_factor(t) - 1.0) } else { String::new() }
        );
        report.snapshots.push(path);
        Ok(())
    };

    let progress_x = |t: f64| if cosmo.is_some() { scale_factor(t).ln() } else { t };
    let mut progress = Progress::new(progress_x(t_start_run), progress_x(t_end), cfg.output.log_interval_s, opts.quiet)
        .resume_at(progress_x(integ.time()));
    let mut last_checkpoint = Instant::now();
    let signals = signals::StopSignals::listen()?;
    let save = |integ: &Integrator, cursor: Cursor, energies: &[[f64; 7]]| {
        checkpoint::write(&restart_dir, integ, cursor, frame, box_size, energies)
    };
    if next_output == 0 {
        write_snap(&integ, 0, &mut report)?;
        energies.push(energy_row_array(&integ.energies(), scale_factor(integ.time())));
        next_output = 1;
    }
    while next_output < outputs.len() {
        let t_next = outputs[next_output];
        // The interval's start and first sub-target; a restart continues the saved ones, so
        // the sub-targets (and with them the blocks) are those of an uninterrupted run.
        let (t_prev, first) = match resume_at.take() {
            Some(c) => (c.t_prev, c.substep),
            None => (outputs[next_output - 1].max(integ.time()), 1),
        };
        for s in first..=SUBSTEPS {
            let target = t_prev + (t_next - t_prev) * s as f64 / SUBSTEPS as f64;
            if target <= integ.time() {
                continue;
            }
            let reached = match integ.advance_to_unless(target, &|| signals.received().is_some()) {
                Ok(reached) => reached,
                Err(IntegrateError::StepLimit(..)) => false,
                Err(e) => {
                    let _ = write_energies(out, &energies, cosmo.is_some());
                    bail!(
                        "{e}; the last good snapshot is {}",
                        report.snapshots.last().map(|p| p.display().to_string()).unwrap_or_else(|| "(none)".into())
                    )
                }
            };
            if !reached {
                let cursor = Cursor { next_output, t_prev, t_next, substep: s };
                let file = save(&integ, cursor, &energies)?;
                write_energies(out, &energies, cosmo.is_some())?;
                progress.finish("stopped");
                let stopped =
                    Stopped { signal: signals.received(), time: integ.time(), steps: integ.steps(), checkpoint: file };
                return Err(stopped.into());
            }
            energies.push(energy_row_array(&integ.energies(), scale_factor(target)));
            let msg = match &cosmo {
                Some(_) => format!("step {} z={:.3}", integ.steps(), 1.0 / scale_factor(target) - 1.0),
                None => format!("step {} t={target:.4}", integ.steps()),
            };
            progress.update(progress_x(target), &msg);
            if last_checkpoint.elapsed().as_secs_f64() > 60.0 * cfg.output.checkpoint_minutes {
                save(&integ, Cursor { next_output, t_prev, t_next, substep: s + 1 }, &energies)?;
                last_checkpoint = Instant::now();
            }
        }
        write_snap(&integ, next_output, &mut report)?;
        write_energies(out, &energies, cosmo.is_some())?;
        next_output += 1;
    }
    write_energies(out, &energies, cosmo.is_some())?;
    save(&integ, Cursor { next_output, t_prev: integ.time(), t_next: f64::NAN, substep: 0 }, &energies)?;
    report.steps = integ.steps();
    report.wall_s = began.elapsed().as_secs_f64();
    progress.finish(&format!("{} steps, {} snapshots", report.steps, report.snapshots.len()));
    log::info!("{} steps, {} particle force evaluations", integ.steps(), integ.force_evaluations());
    if cfg.analysis.after_run && cosmo.is_some() && integ.particles().n_gas() > 0 {
        analyse_run(cfg, out, outputs.len())?;
    }
    report.energies = energies
        .iter()
        .map(|r| EnergyRow { t: r[0], kinetic: r[1], thermal: r[2], potential: r[3], magnetic: r[4] })
        .collect();
    Ok(report)
}

/// `analysis.after_run`: every snapshot of the run (also those of a run before a restart),
/// analysed together into OUT/analysis/.
fn analyse_run(cfg: &Config, out: &Path, n_outputs: usize) -> Result<()> {
    let snaps: Vec<PathBuf> = (0..n_outputs).map(|k| snapshot_name(out, k)).filter(|p| p.exists()).collect();
    let dir = out.join("analysis");
    log::info!("analysing {} snapshots into {} (analysis.after_run = false skips this)", snaps.len(), dir.display());
    let t0 = Instant::now();
    let opts = crate::analysis::pipeline::AnalyseOptions::from_config(cfg)?;
    crate::analysis::pipeline::analyse(&snaps, &dir, &opts)?;
    log::info!("wrote {} in {:.1} s", dir.join("summary.json").display(), t0.elapsed().as_secs_f64());
    Ok(())
}

/// Gas with u = 0 in a periodic-box IC file (GADGET-2's convention) gets the temperature
/// `ic.t_init_k` (GADGET-2's InitGasTemp; 0 = the CMB-coupled/adiabatic temperature at z_init),
/// with the neutral mean molecular weight 4/(1 + 3 X), X = 0.76, below 10⁴ K (ionised above).
fn set_initial_gas_energy(p: &mut Particles, cfg: &Config, units: &UnitSystem) {
    let t = if cfg.ic.t_init_k > 0.0 {
        cfg.ic.t_init_k
    } else {
        crate::ic::zoom::gas_temperature(cfg.cosmology.z_init, cfg.cosmology.omega_b, cfg.cosmology.hubble)
    };
    let x = 0.76;
    let mu = if t < 1e4 { 4.0 / (1.0 + 3.0 * x) } else { crate::units::mu_ionised(x) };
    let u = t / crate::units::temperature_k(1.0, cfg.sph.gamma, mu) / units.specific_energy_cgs();
    let mut set = 0;
    for k in 0..p.n_gas() {
        if p.gas.u[k] <= 0.0 {
            p.gas.u[k] = u;
            set += 1;
        }
    }
    if set > 0 {
        log::info!("{set} gas particles without u get T = {t} K (u = {u:.4e} code units)");
    }
}
