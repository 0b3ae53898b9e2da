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
//! Checkpoints (`OUT/restart/`) hold the particles in internal units, written bit-exactly, and a
//! JSON state (time, next output, energies so far). A restart continues from the checkpoint's time
//! with time bins re-initialised there: the continuation is not bit-identical to an uninterrupted
//! run (documented in the README), but no output is lost or overwritten.

use crate::config::{Config, IcKind, Units};
use crate::cosmology::Cosmology;
use crate::ic::IcInfo;
use crate::integrate::{Boundary, Comoving, Integrator};
use crate::io::{self, SnapshotMeta};
use crate::particles::Particles;
use crate::problems::output::EnergyRow;
use crate::progress::Progress;
use crate::units::UnitSystem;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

/// What a checkpoint remembers besides the particles.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct State {
    time: f64,
    steps: u64,
    next_output: usize,
    frame: Option<Frame>,
    energies: Vec<[f64; 7]>,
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

/// Times at which snapshots are written (index 0 = the start).
fn output_times(cfg: &Config, cosmo: Option<&Cosmology>, units: &UnitSystem, t0: f64, t1: f64) -> Vec<f64> {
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
                ts.extend(
                    zs.iter().map(|z| c.time(1.0 / (1.0 + z), units)).filter(|&t| t > t0 && t <= t1 * (1.0 + 1e-12)),
                );
            }
            ts
        }
        None => (0..=n.max(1)).map(|k| t0 + (t1 - t0) * k as f64 / n.max(1) as f64).collect(),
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
    if periodic && cfg.ic.kind != IcKind::File {
        bail!(
            "gravity.solver = \"treepm\" integrates a periodic comoving box from an IC file (ic.kind = \"file\"); the \
             generated cosmological ICs are isolated spheres: use solver = \"tree\" for them"
        );
    }
    let mut box_size = cfg.gravity.box_size;
    let (mut particles, frame, state) = if opts.restart {
        let (p, _) = io::read_snapshot(&restart_dir.join("checkpoint.hdf5")).context("reading the checkpoint")?;
        let text = std::fs::read_to_string(restart_dir.join("state.json")).context("reading restart/state.json")?;
        let st: State = serde_json::from_str(&text).context("parsing restart/state.json")?;
        log::info!("restarting from t = {} (step {}), next output {}", st.time, st.steps, st.next_output);
        (p, st.frame, Some(st))
    } else {
        match cfg.ic.kind {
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
                    set_initial_gas_energy(&mut p, cfg, &units);
                }
                (p, None, None)
            }
            _ => {
                let (p, info) = crate::ic::generate(cfg)?;
                for line in info.lines() {
                    log::info!("ic: {line}");
                }
                (p, ic_frame(cfg, &info).map(|f| f.0), None)
            }
        }
    };
    if cfg.mhd.enabled && particles.gas.b.iter().any(|b| *b != [0.0; 3]) {
        for w in crate::mhd::check_field(&particles, units.magnetic_gauss())? {
            log::warn!("{w}");
        }
    }
    if cfg.gravity.collisionless_gas && particles.n_gas() > 0 && !opts.restart {
        log::info!("gravity.collisionless_gas: {} gas particles become collisionless", particles.n_gas());
        let mut q = Particles::new(particles.dim);
        for i in 0..particles.len() {
            let kind = if i < particles.n_gas() { crate::particles::Kind::DarkMatter } else { particles.kind[i] };
            q.push(kind, particles.id[i], particles.mass[i], particles.pos[i], particles.vel[i]);
        }
        particles = q;
    }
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
    let outputs = output_times(cfg, cosmo.as_ref(), &units, t_start_run, t_end);
    let t_now = state.as_ref().map(|s| s.time).unwrap_or(t_start_run);
    // The potential of the starting state, so the first energies.csv row has it too (periodic:
    // of the comoving positions, as the integrator computes it).
    if let Some(mut g) = new_solver()? {
        if periodic {
            let a = a_start(t_now);
            let mut q = particles.clone();
            let b = Boundary::periodic([box_size; 3]);
            q.pos.iter_mut().for_each(|x| *x = b.wrap([x[0] / a, x[1] / a, x[2] / a]));
            particles.pot = crate::gravity::compute_all(g.as_mut(), &q).1.iter().map(|f| f / a).collect();
        } else {
            particles.pot = crate::gravity::compute_all(g.as_mut(), &particles).1;
        }
    }
    // After a restart, continue with the first output after the checkpoint's time (so a restart
    // may also extend the run to a later end time).
    let mut next_output = match &state {
        Some(s) => outputs.iter().position(|&t| t > s.time + 1e-12 * s.time.abs().max(1.0)).unwrap_or(outputs.len()),
        None => 0,
    };
    let mut energies: Vec<[f64; 7]> = state.as_ref().map(|s| s.energies.clone()).unwrap_or_default();
    let steps_before = state.as_ref().map(|s| s.steps).unwrap_or(0);

    let mut cfg_run = cfg.clone();
    cfg_run.run.t_begin = t_now;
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
        Some(c) if cfg.cosmology.omega_lambda != 0.0 => {
            integ = integ.with_lambda_acceleration(cfg.cosmology.omega_lambda, c.h0_code(&units));
        }
        _ => {}
    }
    if let Some(c) = &cosmo {
        // blocks of Δln a ≤ max_dlna: dt = Δln a / H(a(t))
        let (c, u, dlna) = (*c, units, cfg.timestep.max_dlna);
        integ = integ.with_block_cap(Box::new(move |t| dlna / c.hubble_rate(c.a_of_time(t, &u), &u)));
    }
    log::info!("sph: {}", integ.params().describe());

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
            let opts = crate::analysis::pipeline::AnalyseOptions::from_config(cfg);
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
    let mut progress = Progress::new(progress_x(t_start_run), progress_x(t_end), cfg.output.log_interval_s, opts.quiet);
    let mut last_checkpoint = Instant::now();
    let substeps = 20usize;
    if next_output == 0 {
        write_snap(&integ, 0, &mut report)?;
        energies.push(energy_row_array(&integ.energies(), scale_factor(t_now)));
        next_output = 1;
    }
    while next_output < outputs.len() {
        let (t_prev, t_next) = (outputs[next_output - 1].max(integ.time()), outputs[next_output]);
        for s in 1..=substeps {
            let target = t_prev + (t_next - t_prev) * s as f64 / substeps as f64;
            if target <= integ.time() {
                continue;
            }
            integ.advance_to(target).map_err(|e| {
                let _ = write_energies(out, &energies, cosmo.is_some());
                anyhow::anyhow!(
                    "{e}; the last good snapshot is {}",
                    report.snapshots.last().map(|p| p.display().to_string()).unwrap_or_else(|| "(none)".into())
                )
            })?;
            energies.push(energy_row_array(&integ.energies(), scale_factor(target)));
            let msg = match &cosmo {
                Some(_) => format!("step {} z={:.3}", steps_before + integ.steps(), 1.0 / scale_factor(target) - 1.0),
                None => format!("step {} t={target:.4}", steps_before + integ.steps()),
            };
            progress.update(progress_x(target), &msg);
            if last_checkpoint.elapsed().as_secs_f64() > 60.0 * cfg.output.checkpoint_minutes {
                checkpoint(&restart_dir, &integ, frame, next_output, &energies, steps_before)?;
                last_checkpoint = Instant::now();
            }
        }
        write_snap(&integ, next_output, &mut report)?;
        write_energies(out, &energies, cosmo.is_some())?;
        next_output += 1;
    }
    write_energies(out, &energies, cosmo.is_some())?;
    checkpoint(&restart_dir, &integ, frame, next_output, &energies, steps_before)?;
    report.steps = steps_before + integ.steps();
    report.wall_s = began.elapsed().as_secs_f64();
    progress.finish(&format!("{} steps, {} snapshots", report.steps, report.snapshots.len()));
    log::info!("{} steps, {} particle force evaluations in this session", integ.steps(), integ.force_evaluations());
    report.energies = energies
        .iter()
        .map(|r| EnergyRow { t: r[0], kinetic: r[1], thermal: r[2], potential: r[3], magnetic: r[4] })
        .collect();
    Ok(report)
}

/// Write `restart/checkpoint.hdf5` (internal units, exact) and `restart/state.json`.
fn checkpoint(
    dir: &Path,
    integ: &Integrator,
    frame: Option<Frame>,
    next_output: usize,
    energies: &[[f64; 7]],
    steps_before: u64,
) -> Result<()> {
    let meta = SnapshotMeta { time: integ.time(), units: UnitSystem::dimensionless(), ..SnapshotMeta::default() };
    io::write_snapshot(&dir.join("checkpoint.hdf5"), &integ.physical_particles(), &meta)?;
    let st = State {
        time: integ.time(),
        steps: steps_before + integ.steps(),
        next_output,
        frame,
        energies: energies.to_vec(),
    };
    io::atomic_write(&dir.join("state.json"), serde_json::to_string(&st)?.as_bytes())?;
    log::debug!("checkpoint at t = {}", integ.time());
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
