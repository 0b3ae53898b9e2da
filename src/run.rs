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
use crate::parallel::Placement;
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

/// Position and velocity as a snapshot stores them about the expansion centre: a point fixed in
/// comoving coordinates at the box centre, peculiar velocities v − H(r − c).
pub fn snapshot_frame(
    frame: &Frame,
    a: f64,
    hubble_rate: f64,
) -> impl Fn(&[f64; 3], &[f64; 3]) -> crate::particles::PosVel + Sync {
    let (stretch, centre) = (a / frame.a_init, frame.centre);
    move |r: &[f64; 3], v: &[f64; 3]| {
        let d = [r[0] - centre[0], r[1] - centre[1], r[2] - centre[2]];
        let x = std::array::from_fn(|c| centre[c] * stretch + d[c]);
        (x, std::array::from_fn(|c| v[c] - hubble_rate * d[c]))
    }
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

/// Sub-targets of the output interval (`t_prev`, `t_next`], ending with `t_next`: the integrator
/// is advanced to each in turn, and energy rows, progress and checkpoints fall on them. Each ends
/// a block, where every particle is active, so they are the ends of consecutive blocks of the
/// cap (`Integrator::max_block`, taken 0.1% inside it) from `t_prev`, stretched by the one factor
/// λ ≤ 1 that puts the last on `t_next`: as few all-active steps as the cap allows and no short
/// block before an output. The cap never shrinks with t, so a stretched interval still fits the
/// cap at its own start. A cap too small for `MAX_SUBSTEPS` blocks gives that many even pieces.
/// Depends only on the interval and the cap, so a restart finds the same sub-targets.
fn sub_targets(integ: &Integrator, t_prev: f64, t_next: f64) -> Vec<f64> {
    let mut ends = vec![t_prev];
    while ends.len() <= MAX_SUBSTEPS {
        let t = ends[ends.len() - 1];
        let cap = 0.999 * integ.max_block(t);
        if t >= t_next || !(cap > 0.0 && cap.is_finite()) {
            break;
        }
        ends.push(t + cap);
    }
    let end = ends[ends.len() - 1];
    let n = ends.len() - 1;
    if n == 0 || end < t_next {
        let n = if n == 0 { 1 } else { MAX_SUBSTEPS };
        return (1..=n).map(|k| t_prev + (t_next - t_prev) * k as f64 / n as f64).collect();
    }
    let lambda = (t_next - t_prev) / (end - t_prev);
    let mut out: Vec<f64> = ends[1..].iter().map(|&x| t_prev + (x - t_prev) * lambda).collect();
    out[n - 1] = t_next;
    out
}

/// Upper bound of the sub-targets per output interval (a very long interval still gets its
/// energy rows and checkpoints, at blocks of the cap).
const MAX_SUBSTEPS: usize = 10_000;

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
    /// The checkpoint file (cut among ranks: rank 0's of the set).
    pub checkpoint: PathBuf,
    /// The rank count a checkpoint of particles cut among ranks must be continued on.
    pub cut_ranks: Option<usize>,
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
        let mpirun = self.cut_ranks.map(|n| format!("mpirun -np {n} ")).unwrap_or_default();
        write!(
            f,
            "; checkpoint written to {}: continue with `{mpirun}frozenflux run --restart`",
            self.checkpoint.display()
        )?;
        if self.signal.is_none() {
            write!(f, " and a larger run.max_steps (0 = no limit)")?;
        }
        Ok(())
    }
}

impl std::error::Error for Stopped {}

/// A fresh run's initial particles, frame and box: its particles, cosmological frame, periodic
/// box side, and (`share`: a cut run) the one-rank index of this rank's first particle.
struct Initial {
    particles: Particles,
    frame: Option<Frame>,
    box_size: f64,
    first: Option<u64>,
}

/// Initial particles, cosmological frame and periodic box side of a fresh (not restarted) run.
/// With `share` (a run cut among the ranks) each rank keeps only its share of the one-rank
/// order ([`crate::integrate::share_of`]): an IC file is read by ranges, generated ICs are
/// made by shares ([`crate::ic::generate_share`]), and what depends on every particle (the softenings'
/// mass scale, the field check) is reduced over the ranks.
fn initial_state(cfg: &Config, opts: &RunOptions, units: &UnitSystem, periodic: bool, share: bool) -> Result<Initial> {
    let world = crate::parallel::world();
    let place = if share { Placement::Shares(world) } else { Placement::Whole(world) };
    let mut box_size = cfg.gravity.box_size;
    let (mut particles, frame, first) = match cfg.ic.kind {
        IcKind::File => {
            if cfg.run.cosmological && !periodic {
                bail!(
                    "ic.kind = \"file\" with run.cosmological = true is integrated as a periodic comoving box and \
                     needs gravity.solver = \"treepm\"; set run.cosmological = false for non-cosmological GADGET ICs"
                );
            }
            let path = opts.base_dir.join(&cfg.ic.file);
            let (mut p, mut meta, range) = io::read_any_share(&path, |n| place.range(n))?;
            let total = place.count(p.len());
            log::info!("read {total} particles from {} ({})", path.display(), meta.source);
            if periodic {
                // The file's h-units (GADGET kpc/h, 1e10 Msun/h) with the run's h.
                let file_box = meta.box_size / cfg.cosmology.hubble;
                io::rescale_hubble(&mut p, &mut meta, cfg.cosmology.hubble);
                if box_size <= 0.0 {
                    box_size = file_box;
                }
                set_initial_gas_energy(&mut p, cfg, units, place);
            }
            (p, None, share.then_some(range.start as u64))
        }
        _ => {
            let (p, info, first) = if share {
                crate::ic::generate_share(cfg, world)?
            } else {
                let (p, info) = crate::ic::generate_on(cfg, world)?;
                (p, info, 0)
            };
            for line in info.lines() {
                log::info!("ic: {line}");
            }
            (p, ic_frame(cfg, &info).map(|f| f.0), share.then_some(first as u64))
        }
    };
    if cfg.mhd.enabled && world.any(particles.gas.b.iter().any(|b| *b != [0.0; 3])) {
        check_initial_field(&particles, units)?;
    }
    if cfg.gravity.collisionless_gas && world.any(particles.n_gas() > 0) {
        log::info!("gravity.collisionless_gas: the gas particles become collisionless");
        let mut q = Particles::new(particles.dim);
        for i in 0..particles.len() {
            let kind = if i < particles.n_gas() { crate::particles::Kind::DarkMatter } else { particles.kind[i] };
            q.push(kind, particles.id[i], particles.mass[i], particles.pos[i], particles.vel[i]);
        }
        particles = q;
    }
    particles.shrink_to_fit();
    Ok(Initial { particles, frame, box_size, first })
}

/// [`crate::mhd::check_field`] of the initial field of all ranks' particles (each checks its
/// own gas, the largest |B| is found over all; replicated ranks find their common one). Collective.
fn check_initial_field(p: &Particles, units: &UnitSystem) -> Result<()> {
    if !crate::parallel::world().any(p.n_gas() > 0) {
        Err(crate::mhd::FieldError::NoGas)?;
    }
    let (bmax, id) = crate::mhd::field_peak(p)?;
    let all = crate::parallel::world().all_gather(&[bmax, id as f64]);
    // (the first largest, in rank order, as one rank's check finds it)
    let peak = all.chunks(2).fold([f64::NEG_INFINITY, 0.0], |a, b| if b[0] > a[0] { [b[0], b[1]] } else { a });
    for w in crate::mhd::field_warnings(peak[0], peak[1] as u64, units.magnetic_gauss()) {
        log::warn!("{w}");
    }
    Ok(())
}

/// Run a simulation as configured.
pub fn run(cfg: &Config, opts: &RunOptions) -> Result<RunReport> {
    let began = Instant::now();
    let units = unit_system(cfg);
    check_output_dir(&opts.out, cfg.output.force, opts.restart)?;
    let cosmo = if cfg.run.cosmological { Some(Cosmology::from_config(&cfg.cosmology)?) } else { None };
    // Periodic comoving box: cosmological file ICs with the TreePM solver.
    let periodic = cfg.run.cosmological && cfg.gravity.solver == crate::config::Solver::Treepm;
    check_periodic(cfg, periodic)?;
    let cut = is_cut(cfg, periodic);
    // Initial conditions (or the checkpoint).
    let restart_dir = opts.out.join("restart");
    let saved = if opts.restart { Some(read_checkpoint(&opts.out, &restart_dir, cut)?) } else { None };
    // A fresh cut run holds only its share from here; the first cut moves them to their owners.
    let Initial { mut particles, frame, box_size, first } = match &saved {
        Some(s) => {
            let p = s.integrator.record("particles").and_then(crate::io::checkpoint::particles_from_record);
            let particles = p.map_err(anyhow::Error::msg).context("reading the checkpoint's particles")?;
            Initial { particles, frame: s.frame, box_size: s.box_size, first: None }
        }
        None => initial_state(cfg, opts, &units, periodic, cut)?,
    };
    if periodic && box_size <= 0.0 {
        bail!("a periodic box needs its side: set gravity.box_size (comoving, code length units)");
    }
    // (replicated, every rank holds every particle: the minima over ranks are each rank's)
    let mut minima = crate::gravity::mass_minima(&particles);
    crate::parallel::world().all_reduce(&mut minima, crate::parallel::Reduce::Min);
    crate::gravity::assign_softening_for_run_with(&mut particles, cfg, minima);
    let rc = RunCtx { cfg, opts, units, cosmo, periodic, frame, box_size, restart_dir };
    // the self-gravity on domains (None: no self-gravity)
    let gravity = cut.then(|| crate::gravity::DomainGravity::from_config(&cfg.gravity, units.g, box_size));
    let (t_start_run, t_end) = rc.time_span();
    let outputs = output_times(cfg, rc.cosmo.as_ref(), &units, t_start_run, t_end)?;
    // The potential of the starting state, so the first energies.csv row has it too (cut:
    // after the cut, on the domains). A checkpoint has it already.
    if saved.is_none() && !cut {
        rc.initial_potential(&mut particles, rc.new_solver()?, t_start_run);
    }
    let mut integ = rc.integrator(particles, t_start_run)?;
    // `saved` is consumed here: the decoded checkpoint is the size of the state.
    let (energies, next_output, resume_at) = match saved {
        Some(s) => {
            match gravity {
                Some(g) => integ = integ.restore_on_domains(crate::parallel::world(), cfg, g, &s.integrator)?,
                None => integ.restore_state(&s.integrator)?,
            }
            let (k, at) = checkpoint::resume(&s.cursor, &outputs, integ.time());
            log::info!("restarting from t = {} (step {}), next output {k}", integ.time(), integ.steps());
            (s.energies, k, at)
        }
        None => {
            if let Some(g) = gravity {
                log::info!("the particles are cut among {} ranks (run.domains)", crate::parallel::world().size());
                integ = integ.on_domains_from_share(crate::parallel::world(), g, first.expect("a share"))?;
                integ.set_starting_potential(rc.potential_divisor(t_start_run));
            }
            (Vec::new(), 0, None)
        }
    };
    let progress =
        Progress::new(rc.progress_x(t_start_run), rc.progress_x(t_end), cfg.output.log_interval_s, opts.quiet)
            .resume_at(rc.progress_x(integ.time()));
    let mut st = LoopState {
        energies,
        next_output,
        resume_at,
        progress,
        last_checkpoint: Instant::now(),
        signals: signals::StopSignals::listen()?,
        report: RunReport::default(),
    };
    rc.output_loop(&mut integ, &outputs, &mut st)?;
    rc.finish(integ, st, outputs.len(), began)
}

/// Whether the run's particles are cut among the ranks: with several ranks and `run.domains`,
/// for the tree solver, TreePM in a periodic comoving box, or no self-gravity. Direct summation
/// (and TreePM outside a periodic box) replicates the particles on every rank (stage 1).
fn is_cut(cfg: &Config, periodic: bool) -> bool {
    use crate::config::Solver;
    let ranks = crate::parallel::world().size();
    if ranks == 1 || !cfg.run.domains {
        return false;
    }
    match cfg.gravity.solver {
        Solver::Tree | Solver::None => true,
        Solver::Treepm if periodic => true,
        s => {
            log::info!(
                "gravity.solver = {s:?}: the particles are replicated on the {ranks} ranks, which share the work (the \
                 cut among ranks needs the tree solver or TreePM in a periodic box)"
            );
            false
        }
    }
}

/// The combinations a periodic comoving run (run.cosmological with TreePM) cannot do:
/// divergence cleaning, and generated (isolated-sphere) initial conditions.
fn check_periodic(cfg: &Config, periodic: bool) -> Result<()> {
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
    Ok(())
}

/// `run --restart`: remove the temporaries an interrupted write left in `out` and
/// `restart_dir`, then read the checkpoint.
fn read_checkpoint(out: &Path, restart_dir: &Path, cut: bool) -> Result<checkpoint::Saved> {
    for d in [out, restart_dir] {
        let n = io::remove_stale_temporaries(d);
        if n > 0 {
            log::info!("removed {n} temporary file(s) of an interrupted write in {}", d.display());
        }
    }
    checkpoint::read(restart_dir, cut)
}

/// What the pieces of a run share once its starting state is known: configuration, units,
/// background cosmology (cosmological runs), frame and box.
struct RunCtx<'a> {
    cfg: &'a Config,
    opts: &'a RunOptions,
    units: UnitSystem,
    cosmo: Option<Cosmology>,
    /// A periodic comoving box (cosmological file ICs with TreePM).
    periodic: bool,
    /// The physical frame of an isolated cosmological sphere.
    frame: Option<Frame>,
    /// Periodic box side (comoving code units; 0 if not periodic).
    box_size: f64,
    restart_dir: PathBuf,
}

/// The output loop's state: what a checkpoint saves and what the loop reports.
struct LoopState {
    /// energies.csv rows so far.
    energies: Vec<[f64; 7]>,
    /// Index of the next snapshot.
    next_output: usize,
    /// Where a restarted run continues inside its first interval.
    resume_at: Option<Cursor>,
    progress: Progress,
    /// When the last periodic checkpoint was written.
    last_checkpoint: Instant,
    signals: signals::StopSignals,
    report: RunReport,
}

impl RunCtx<'_> {
    /// Scale factor at time `t` (1 for non-cosmological runs).
    fn scale_factor(&self, t: f64) -> f64 {
        self.cosmo.as_ref().map(|c| c.a_of_time(t, &self.units)).unwrap_or(1.0)
    }

    /// What the progress display counts in: ln a for cosmological runs, else time.
    fn progress_x(&self, t: f64) -> f64 {
        if self.cosmo.is_some() {
            self.scale_factor(t).ln()
        } else {
            t
        }
    }

    /// Start and end time: t(z_init), t(z_final) of the background cosmology, else
    /// `run.t_begin`, `run.t_end`.
    fn time_span(&self) -> (f64, f64) {
        let cfg = self.cfg;
        match &self.cosmo {
            Some(c) => (
                c.time(1.0 / (1.0 + cfg.cosmology.z_init), &self.units),
                c.time(1.0 / (1.0 + cfg.cosmology.z_final), &self.units),
            ),
            None => (cfg.run.t_begin, cfg.run.t_end),
        }
    }

    /// A gravity solver as configured for the run's box (none for `gravity.solver = "none"`).
    fn new_solver(&self) -> Result<Option<Box<dyn crate::gravity::GravitySolver>>> {
        crate::gravity::solver_for_box(&self.cfg.gravity, self.units.g, self.box_size).map_err(anyhow::Error::msg)
    }

    /// The gravitational potential of the starting state (periodic: of the comoving positions,
    /// as the integrator computes it, over [`RunCtx::potential_divisor`]), so the first
    /// energies.csv row has it too.
    fn initial_potential(
        &self,
        particles: &mut Particles,
        solver: Option<Box<dyn crate::gravity::GravitySolver>>,
        t_start: f64,
    ) {
        let Some(mut g) = solver else { return };
        let a = self.potential_divisor(t_start);
        if self.periodic {
            // the comoving positions stand in for the physical ones during the call (a copy of
            // the positions, not of the whole set)
            let b = Boundary::periodic([self.box_size; 3]);
            let comoving = particles.pos.iter().map(|x| b.wrap([x[0] / a, x[1] / a, x[2] / a])).collect();
            let physical = std::mem::replace(&mut particles.pos, comoving);
            let pot = crate::gravity::compute_all(g.as_mut(), particles).1;
            particles.pos = physical;
            particles.pot = pot.iter().map(|f| f / a).collect();
        } else {
            particles.pot = crate::gravity::compute_all(g.as_mut(), particles).1;
        }
    }

    /// What the starting potential of the integrator's particles is divided by: the scale
    /// factor in a periodic comoving box (the physical peculiar potential), else 1.
    fn potential_divisor(&self, t_start: f64) -> f64 {
        if self.periodic {
            self.scale_factor(t_start)
        } else {
            1.0
        }
    }

    /// The integrator of the run from `t_start`: comoving in a periodic box, else physical with
    /// (optionally) the Hubble flow about the sphere's centre taken out of the SPH sums and the
    /// Ω_Λ term; cosmological runs cap their blocks at Δln a ≤ `timestep.max_dlna`.
    fn integrator(&self, particles: Particles, t_start: f64) -> Result<Integrator> {
        let (cfg, units, box_size) = (self.cfg, self.units, self.box_size);
        let mut cfg_run = cfg.clone();
        cfg_run.run.t_begin = t_start;
        let gravity = self.new_solver()?;
        if let Some(g) = &gravity {
            log::info!("gravity: {}", g.name());
        }
        // (a rank's share when cut: what depends on all particles is decided over the ranks)
        let mut integ = Integrator::new_on(particles, &cfg_run, gravity, Boundary::open(), crate::parallel::world())?;
        match &self.cosmo {
            Some(c) if self.periodic => {
                integ = integ.with_comoving(Comoving { cosmo: *c, h0: c.h0_code(&units), box_size })?;
                log::info!("comoving integration in a periodic box of side {box_size} (code units, comoving)");
            }
            Some(c) => {
                if let (Some(f), true) = (&self.frame, cfg.cosmology.exact_hubble_flow) {
                    integ =
                        integ.with_hubble_flow(HubbleFlow { cosmo: *c, h0: c.h0_code(&units), centre: f.centre })?;
                    log::info!(
                        "physical frame: the Hubble flow about the sphere's centre is taken out of the SPH sums"
                    );
                }
                if cfg.cosmology.omega_lambda != 0.0 {
                    integ = integ.with_lambda_acceleration(cfg.cosmology.omega_lambda, c.h0_code(&units));
                }
            }
            None => {}
        }
        if let Some(c) = &self.cosmo {
            // blocks of Δln a ≤ max_dlna: dt = Δln a / H(a(t))
            let (c, u, dlna) = (*c, units, cfg.timestep.max_dlna);
            integ = integ.with_block_cap(Box::new(move |t| dlna / c.hubble_rate(c.a_of_time(t, &u), &u)));
        }
        log::info!("sph: {}", integ.params().describe());
        Ok(integ)
    }

    /// Snapshot metadata at time `t` (a periodic box carries its side in GADGET's h-units).
    fn meta_at(&self, t: f64) -> SnapshotMeta {
        let a = self.cosmo.as_ref().map(|_| self.scale_factor(t));
        let mut m = snapshot_meta(self.cfg, a, t, self.frame.as_ref(), &self.opts.params_text);
        if self.periodic {
            m.box_size = self.box_size * self.cfg.cosmology.hubble;
        }
        m
    }

    /// Write snapshot `k` of the integrator's current state (isolated spheres: in the comoving
    /// frame of [`snapshot_frame`]), its halo catalogue (cosmological runs) and, with
    /// `analysis.on_the_fly`, its analysis.
    fn write_snapshot(&self, integ: &Integrator, k: usize, report: &mut RunReport) -> Result<()> {
        let (cfg, out, t) = (self.cfg, &self.opts.out, integ.time());
        let path = snapshot_name(out, k);
        // cut among ranks: gathered onto rank 0 (collective), which writes and analyses
        let whole = integ.whole_on_root();
        report.snapshots.push(path.clone());
        let Some(whole) = whole.filter(|_| crate::parallel::is_root()) else { return Ok(()) };
        let p = &*whole;
        let a = self.scale_factor(t);
        let sphere = self
            .cosmo
            .as_ref()
            .zip(self.frame.as_ref())
            .map(|(c, f)| snapshot_frame(f, a, c.hubble_rate(a, &self.units)));
        let comoving = integ.physical_frame();
        let frame: Option<io::FrameMap> = match (&sphere, &comoving) {
            (Some(f), _) => Some(f),
            (None, Some(f)) => Some(f),
            (None, None) => None,
        };
        let meta = self.meta_at(t);
        let stored = io::Stored { p, frame };
        io::write_stored(&path, stored, &meta)?;
        if self.cosmo.is_some() {
            self.snapshot_halos(stored, &meta, k, t)?;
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
            if self.cosmo.is_some() { format!(", z = {:.3}", 1.0 / self.scale_factor(t) - 1.0) } else { String::new() }
        );
        Ok(())
    }

    /// The halo catalogue of cosmological snapshot `k` (DESIGN.md), physical kpc and M☉, with a
    /// warning when the main halo holds too much boundary mass.
    fn snapshot_halos(&self, s: io::Stored, meta: &SnapshotMeta, k: usize, t: f64) -> Result<()> {
        let (cfg, units) = (self.cfg, &self.units);
        let halos = crate::analysis::pipeline::stored_halos(s, meta, cfg.analysis.fof_linking_length);
        let msun = units.mass_g / crate::units::cgs::M_SUN;
        let csv = crate::analysis::halos::halos_csv(&halos, units.length_cm / crate::units::cgs::KPC, msun);
        io::atomic_write(&self.opts.out.join(format!("halos_{k:03}.csv")), csv.as_bytes())?;
        let limit = cfg.analysis.max_boundary_frac;
        if let Some(w) = crate::analysis::halos::contamination_warning(&halos, limit, msun) {
            log::warn!("halos_{k:03}.csv (z = {:.3}): {w}", 1.0 / self.scale_factor(t) - 1.0);
        }
        Ok(())
    }

    /// Write the checkpoint of the integrator and the output loop at `cursor`.
    fn save(&self, integ: &Integrator, cursor: Cursor, energies: &[[f64; 7]]) -> Result<PathBuf> {
        checkpoint::write(&self.restart_dir, integ, cursor, self.frame, self.box_size, energies)
    }

    /// Write energies.csv.
    fn write_energies(&self, energies: &[[f64; 7]]) -> Result<()> {
        write_energies(&self.opts.out, energies, self.cosmo.is_some())
    }

    /// The snapshots from `st.next_output` on (snapshot 0 and its energies row first, unless
    /// restarting past it), each after the interval that ends at its time.
    fn output_loop(&self, integ: &mut Integrator, outputs: &[f64], st: &mut LoopState) -> Result<()> {
        if st.next_output == 0 {
            self.write_snapshot(integ, 0, &mut st.report)?;
            st.energies.push(energy_row_array(&integ.energies(), self.scale_factor(integ.time())));
            st.next_output = 1;
        }
        while st.next_output < outputs.len() {
            let t_next = outputs[st.next_output];
            // The interval's start and first sub-target; a restart continues the saved ones, so
            // the sub-targets (and with them the blocks) are those of an uninterrupted run.
            let (t_prev, first) = match st.resume_at.take() {
                Some(c) => (c.t_prev, c.substep),
                None => (outputs[st.next_output - 1].max(integ.time()), 1),
            };
            let targets = sub_targets(integ, t_prev, t_next);
            for s in first..=targets.len() {
                let at = Cursor { next_output: st.next_output, t_prev, t_next, substep: s };
                self.substep(integ, st, at, targets[s - 1])?;
            }
            self.write_snapshot(integ, st.next_output, &mut st.report)?;
            self.write_energies(&st.energies)?;
            st.next_output += 1;
        }
        Ok(())
    }

    /// Advance to sub-target `at.substep` (time `target`) of the interval (`at.t_prev`, `at.t_next`]: an
    /// energies row, progress, and a checkpoint every `output.checkpoint_minutes`. A signal or
    /// `run.max_steps` stops the run with a checkpoint ([`Stopped`]); an integration error
    /// ends it naming the last good snapshot.
    fn substep(&self, integ: &mut Integrator, st: &mut LoopState, at: Cursor, target: f64) -> Result<()> {
        if target <= integ.time() {
            return Ok(());
        }
        let signals = &st.signals;
        // a signal to any rank stops all of them at the same step
        let stop = || crate::parallel::world().any(signals.received().is_some());
        let reached = match integ.advance_to_unless(target, &stop) {
            Ok(reached) => reached,
            Err(IntegrateError::StepLimit(..)) => false,
            Err(e) => {
                let _ = self.write_energies(&st.energies);
                bail!(
                    "{e}; the last good snapshot is {}",
                    st.report.snapshots.last().map(|p| p.display().to_string()).unwrap_or_else(|| "(none)".into())
                )
            }
        };
        if !reached {
            let file = self.save(integ, at, &st.energies)?;
            self.write_energies(&st.energies)?;
            st.progress.finish("stopped");
            if let Some(line) = crate::parallel::traffic_report(integ.steps()) {
                log::info!("{line}");
            }
            let stopped = Stopped {
                signal: st.signals.received(),
                time: integ.time(),
                steps: integ.steps(),
                checkpoint: file,
                cut_ranks: integ.is_cut().then(|| crate::parallel::world().size()),
            };
            return Err(stopped.into());
        }
        st.energies.push(energy_row_array(&integ.energies(), self.scale_factor(target)));
        let msg = match &self.cosmo {
            Some(_) => format!("step {} z={:.3}", integ.steps(), 1.0 / self.scale_factor(target) - 1.0),
            None => format!("step {} t={target:.4}", integ.steps()),
        };
        st.progress.update(self.progress_x(target), &msg);
        if st.last_checkpoint.elapsed().as_secs_f64() > 60.0 * self.cfg.output.checkpoint_minutes {
            self.save(integ, Cursor { substep: at.substep + 1, ..at }, &st.energies)?;
            st.last_checkpoint = Instant::now();
        }
        Ok(())
    }

    /// The end of a run: energies.csv, the final checkpoint, the report, and with
    /// `analysis.after_run` the analysis of every snapshot of a cosmological run with gas.
    /// The last checkpoint and energies, then (`analysis.after_run`) the analysis, with the
    /// integrator already dropped so that its memory is not added to the analysis's.
    fn finish(&self, integ: Integrator, st: LoopState, n_outputs: usize, began: Instant) -> Result<RunReport> {
        self.write_energies(&st.energies)?;
        let cursor = Cursor { next_output: st.next_output, t_prev: integ.time(), t_next: f64::NAN, substep: 0 };
        self.save(&integ, cursor, &st.energies)?;
        let mut report = st.report;
        report.steps = integ.steps();
        report.wall_s = began.elapsed().as_secs_f64();
        st.progress.finish(&format!("{} steps, {} snapshots", report.steps, report.snapshots.len()));
        log::info!("{} steps, {} particle force evaluations", integ.steps(), integ.force_evaluations());
        if let Some(line) = crate::parallel::traffic_report(integ.steps()) {
            log::info!("{line}");
        }
        let has_gas = integ.n_gas_total() > 0;
        drop(integ);
        if self.cfg.analysis.after_run && self.cosmo.is_some() && has_gas && crate::parallel::is_root() {
            analyse_run(self.cfg, &self.opts.out, n_outputs)?;
        }
        report.energies = st
            .energies
            .iter()
            .map(|r| EnergyRow { t: r[0], kinetic: r[1], thermal: r[2], potential: r[3], magnetic: r[4] })
            .collect();
        Ok(report)
    }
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
/// Collective (the count logged is of all ranks' particles, which `p` holds as `place` says).
fn set_initial_gas_energy(p: &mut Particles, cfg: &Config, units: &UnitSystem, place: Placement) {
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
    let set = place.count(set); // (of all ranks' particles; collective)
    if set > 0 {
        log::info!("{set} gas particles without u get T = {t} K (u = {u:.4e} code units)");
    }
}
