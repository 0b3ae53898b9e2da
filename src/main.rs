//! The `frozenflux` command line (contract in README.md / DESIGN.md).

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use frozenflux::config::Config;
use frozenflux::particles::Kind;
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "frozenflux", version, about = "Cosmological SPMHD after Dolag, Bartelmann & Lesch (1999)")]
struct Cli {
    /// Only warnings and errors.
    #[arg(short, long, global = true)]
    quiet: bool,
    /// More log output (-v info+debug, -vv trace).
    #[arg(short, long, global = true, action = clap::ArgAction::Count)]
    verbose: u8,
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a simulation (no file: the built-in demo cluster).
    Run {
        /// Parameter file (TOML).
        params: Option<PathBuf>,
        /// Output directory (overrides output.dir).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a parameter: section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Restart from the latest checkpoint in OUT/restart/.
        #[arg(long)]
        restart: bool,
    },
    /// Write initial conditions only.
    Ic {
        /// Parameter file (TOML).
        params: PathBuf,
        /// Output HDF5 file.
        #[arg(long)]
        out: PathBuf,
        /// Override a parameter: section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Run a standard test problem (sod, sedov, brio-wu, evrard, ...); `problem NAME --help` describes NAME.
    #[command(disable_help_flag = true)]
    Problem {
        /// Problem name (`frozenflux problem --help` lists them).
        name: Option<String>,
        /// Resolution (its meaning depends on the problem: see `problem NAME --help`).
        #[arg(long)]
        n: Option<usize>,
        /// End time in the problem's units (default: the problem's standard end time).
        #[arg(long = "t-end")]
        t_end: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "problem-out")]
        out: PathBuf,
        /// Override a parameter: section.key=value (repeatable; run.threads sets the thread count).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
        /// Print help (with NAME: what the problem sets up, its --n and --t-end, its reference solution).
        #[arg(short, long)]
        help: bool,
    },
    /// Halos, B–ρ growth, slices, RM maps and statistics from snapshots (lengths in physical kpc).
    ///
    /// Every option defaults to the [analysis] section of --params (or the built-in defaults);
    /// a flag overrides it. Snapshots without gas still get their halo catalogue.
    Analyse {
        /// Snapshot files.
        #[arg(required = true)]
        snapshots: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "analysis")]
        out: PathBuf,
        #[command(flatten)]
        flags: AnalyseFlags,
    },
    /// Rotation-measure map of a snapshot as FITS + PNG.
    Rm {
        /// Snapshot file.
        snapshot: PathBuf,
        /// Line-of-sight axis.
        #[arg(long, default_value = "z")]
        axis: String,
        /// Map centre X,Y,Z in physical kpc (default: the main halo's centre).
        #[arg(long)]
        center: Option<String>,
        /// Map width in physical kpc.
        #[arg(long)]
        width: Option<f64>,
        /// Pixels per side.
        #[arg(long, default_value_t = 256)]
        pixels: usize,
        /// Output FITS file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Convert any readable IC/snapshot to a frozenflux HDF5 snapshot.
    Convert {
        /// Input file (GADGET format 1 or HDF5).
        input: PathBuf,
        /// Output HDF5 file.
        output: PathBuf,
        /// Overwrite an existing output.
        #[arg(long)]
        force: bool,
        /// Ω_m to write when the input's header lacks it (GADGET ICs carry 0).
        #[arg(long)]
        omega_m: Option<f64>,
        /// Ω_Λ to write when the input's header lacks it.
        #[arg(long)]
        omega_lambda: Option<f64>,
        /// HubbleParam (H0/100) of the input, used to remove the h-scalings of its lengths and masses.
        #[arg(long)]
        hubble: Option<f64>,
        /// BoxSize in the input's comoving length units (kpc/h for GADGET defaults).
        #[arg(long)]
        box_size: Option<f64>,
    },
    /// Print header, counts, units and field ranges of a snapshot or IC.
    Info {
        /// Snapshot or IC file.
        file: PathBuf,
    },
    /// Check that the distributed code agrees with one rank on this rank count (run it under
    /// `mpirun -np N` to check an MPI installation): the distributed gravity tree, every rank
    /// holding only its share of a Plummer sphere, must give forces bit-identical to the
    /// one-rank tree, the PM mesh in slabs (a 32³ mesh of a clustered periodic box) the
    /// one-rank mesh's long-range forces, and the SPH density and force loops with ghosts (a
    /// clumpy periodic gas of at most 20,000 particles), pure hydro and with every MHD term, the
    /// one-rank results.
    Selfcheck {
        /// Particles in the Plummer sphere.
        #[arg(long, default_value_t = 20000)]
        n: usize,
        /// Seed of the sphere.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Print the commented default parameter file, or validate one.
    Params {
        /// Print the parameter file of the built-in demo (what `frozenflux run` with no file runs).
        #[arg(long, conflicts_with = "check")]
        demo: bool,
        /// Validate this file and report every problem in it.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

/// The configuration `frozenflux run` uses: the file, or the built-in demo when there is none.
fn run_config(params: Option<&std::path::Path>, sets: &[String]) -> Result<Config> {
    Ok(Config::load(params, sets)?)
}

/// Size rayon's global pool from `run.threads` (0 = all cores).
fn set_threads(threads: usize) {
    if threads > 0 {
        if let Err(e) = rayon::ThreadPoolBuilder::new().num_threads(threads).build_global() {
            log::warn!("run.threads = {threads}: the thread pool was already set up ({e})");
        }
    }
    log::info!("{} thread(s)", rayon::current_num_threads());
}

/// `run.threads` from a problem's `--set` overrides (validated like the parameter file's key).
fn threads_from_sets(sets: &[String]) -> Result<usize> {
    let own: Vec<String> =
        sets.iter().filter(|s| s.split('=').next().map(str::trim) == Some("run.threads")).cloned().collect();
    Ok(Config::from_str_with("", "<command line>", &own)?.run.threads)
}

/// `frozenflux problem [NAME] --help`.
fn problem_help(name: Option<&str>) -> Result<()> {
    let mut cmd = <Cli as clap::CommandFactory>::command();
    let sub = cmd.find_subcommand_mut("problem").expect("problem subcommand");
    let generic = sub.clone().bin_name("frozenflux problem").render_long_help();
    match name {
        None => println!("{generic}\nProblems: {}\n", frozenflux::problems::names()),
        Some(n) => match frozenflux::problems::find(n) {
            Some(h) => println!("{}\n{generic}", h.text()),
            None => anyhow::bail!("unknown problem '{n}'; known problems: {}", frozenflux::problems::names()),
        },
    }
    Ok(())
}

/// The analyse options: `--params` (or the defaults), then every flag given, as `--set`
/// overrides of `[analysis]` so that they are range-checked like the file's keys.
fn analyse_options(f: &AnalyseFlags) -> Result<frozenflux::analysis::pipeline::AnalyseOptions> {
    let q = |s: &str| format!("{s:?}");
    let mut sets = Vec::new();
    let mut set = |k: &str, v: Option<String>| {
        if let Some(v) = v {
            sets.push(format!("analysis.{k}={v}"));
        }
    };
    set("pixels", f.pixels.map(|v| v.to_string()));
    set("n_beams", f.beams.map(|v| v.to_string()));
    set("beam_fwhm_kpc", f.beam_width.map(|v| format!("{v:?}")));
    set("beam", f.beam.as_deref().map(q));
    set(
        "axes",
        f.axes.as_deref().map(|a| format!("[{}]", a.split(',').map(|s| q(s.trim())).collect::<Vec<_>>().join(", "))),
    );
    set("axis", f.axis.as_deref().map(q));
    if let Some(c) = &f.centre {
        let c = frozenflux::analysis::pipeline::parse_center(c)?;
        set("centre_kpc", Some(format!("[{:?}, {:?}, {:?}]", c[0], c[1], c[2])));
    }
    set("halo", f.halo.map(|v| v.to_string()));
    set("map_width", f.width.as_deref().map(q));
    set("as_z0", f.as_z0.then(|| "true".to_string()));
    let cfg = Config::load(f.params.as_deref(), &sets)
        .map_err(anyhow::Error::from)
        .context("analyse options (flags override the [analysis] section of --params)")?;
    frozenflux::analysis::pipeline::AnalyseOptions::from_config(&cfg)
}

/// The options of `frozenflux analyse` (each one overrides its `[analysis]` key).
#[derive(clap::Args)]
struct AnalyseFlags {
    /// Parameter file whose [analysis] section (and run.seed) sets the defaults of the options below.
    #[arg(long)]
    params: Option<PathBuf>,
    /// Pixels per side of every map [analysis.pixels, default 256].
    #[arg(long)]
    pixels: Option<usize>,
    /// Number of random beams for the RM statistics [analysis.n_beams, default 10000].
    #[arg(long)]
    beams: Option<usize>,
    /// Beam width in physical kpc: FWHM (gaussian) or diameter (tophat) [analysis.beam_fwhm_kpc, default 10].
    #[arg(long = "beam-width", value_name = "KPC")]
    beam_width: Option<f64>,
    /// Beam profile: gaussian or tophat [analysis.beam].
    #[arg(long)]
    beam: Option<String>,
    /// Lines of sight of the maps, comma-separated, e.g. x,y,z [analysis.axes].
    #[arg(long, value_name = "AXES")]
    axes: Option<String>,
    /// Line of sight of the beams, RM profile and |B| slice: x, y or z [analysis.axis, default z].
    #[arg(long)]
    axis: Option<String>,
    /// Map centre X,Y,Z in physical kpc [analysis.centre_kpc, default: the halo's centre].
    #[arg(long, alias = "center", value_name = "X,Y,Z")]
    centre: Option<String>,
    /// Halo framing the maps: 0 = the most massive, 1 = the next, ... (id in halos.csv) [analysis.halo].
    #[arg(long)]
    halo: Option<usize>,
    /// Map side: 3000 (kpc), "3 Mpc", "1.2 r200" (of the halo) or "1 abell" (1.5/h Mpc) [analysis.map_width, default 1.2 r200].
    #[arg(long, value_name = "WIDTH")]
    width: Option<String>,
    /// Read each snapshot at z > 0 as z = 0 (paper section 3: H(z) for H0, normalisation x D(z)/D(0)) [analysis.as_z0].
    #[arg(long = "as-z0")]
    as_z0: bool,
}

/// Fix glibc malloc's mmap threshold at 1 MiB (unless `MALLOC_MMAP_THRESHOLD_` is set). By
/// default glibc raises the threshold to the size of each large block freed, so the next large
/// arrays of a run (trees, per-step buffers) come from the heap, whose freed fragments stay
/// resident: `lcdm_gas` peaked at 59.6 MB RSS for a 47.1 MB heap, 56.9 MB with the threshold fixed,
/// at ~1% more system time (pages of large blocks are faulted in again after each free).
fn fix_malloc_mmap_threshold() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    if std::env::var_os("MALLOC_MMAP_THRESHOLD_").is_none() {
        // SAFETY: mallopt only sets an allocator parameter; called before any thread starts.
        unsafe {
            libc::mallopt(libc::M_MMAP_THRESHOLD, 1 << 20);
        }
    }
}

fn main() {
    fix_malloc_mmap_threshold();
    let cli = Cli::parse();
    // MPI first (when started by mpirun): every rank but 0 logs errors only (rank 0 speaks for all)
    let session = frozenflux::parallel::start().unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2);
    });
    let (rank, ranks) = session.place();
    let level = if rank > 0 {
        "error"
    } else if cli.quiet {
        "warn"
    } else {
        match cli.verbose {
            0 => "info",
            1 => "debug",
            _ => "trace",
        }
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level)).format_timestamp_secs().init();
    if ranks > 1 {
        log::info!(
            "{ranks} MPI ranks share the work (rank 0 writes; `run` with the tree solver, TreePM or without gravity \
             and the test problems evrard, sedov and plummer cut the particles among the ranks unless run.domains \
             = false; direct summation replicates them)"
        );
    }
    if let Err(e) = dispatch(cli.cmd, cli.quiet || rank > 0) {
        // a run stopped by a signal or run.max_steps wrote a checkpoint: not a failure to report as one
        if let Some(stopped) = e.downcast_ref::<frozenflux::run::Stopped>() {
            if rank == 0 {
                eprintln!("frozenflux: {stopped}");
            }
            // every rank stops at the same step; leave together once rank 0's checkpoint is written
            let code = stopped.exit_code();
            session.finish();
            std::process::exit(code);
        }
        eprintln!("error{}: {e:#}", if ranks > 1 { format!(" (rank {rank})") } else { String::new() });
        // the other ranks may be waiting in an exchange: end them all (MPI_Abort with several)
        frozenflux::parallel::world().abort(1);
    }
}

fn dispatch(cmd: Cmd, quiet: bool) -> Result<()> {
    match cmd {
        Cmd::Params { demo: false, check: None } => {
            print!("{}", Config::default_toml());
            Ok(())
        }
        Cmd::Params { demo: true, .. } => {
            println!("# The built-in demo: what `frozenflux run` with no parameter file runs.");
            println!("# `frozenflux run THIS_FILE` runs the same.");
            print!("{}", run_config(None, &[])?.to_commented_toml());
            Ok(())
        }
        Cmd::Params { check: Some(file), .. } => {
            Config::load(Some(&file), &[])?;
            println!("{}: OK", file.display());
            Ok(())
        }
        Cmd::Selfcheck { n, seed } => {
            let world = frozenflux::parallel::world();
            let tree = frozenflux::gravity::tree::dist::selfcheck(world, n, seed)
                .map_err(|e| anyhow::anyhow!("selfcheck failed: {e}"))?;
            let pm = frozenflux::gravity::pm::slab::selfcheck(world, n, 32, seed)
                .map_err(|e| anyhow::anyhow!("selfcheck failed: {e}"))?;
            let sph = frozenflux::sph::ghosts::selfcheck(world, n.min(20_000), seed)
                .map_err(|e| anyhow::anyhow!("selfcheck failed: {e}"))?;
            let mhd = frozenflux::mhd::hooks::selfcheck(world, n.min(20_000), seed)
                .map_err(|e| anyhow::anyhow!("selfcheck failed: {e}"))?;
            let integ = frozenflux::integrate::selfcheck_domains(world, n)
                .map_err(|e| anyhow::anyhow!("selfcheck failed: {e}"))?;
            if frozenflux::parallel::is_root() {
                println!("{tree}\n{pm}\n{sph}\n{mhd}\n{integ}");
            }
            Ok(())
        }
        Cmd::Problem { help: true, name, .. } => problem_help(name.as_deref()),
        Cmd::Problem { name: None, .. } => anyhow::bail!(
            "problem needs a NAME; known problems: {} (`frozenflux problem NAME --help` describes one)",
            frozenflux::problems::names()
        ),
        Cmd::Problem { name: Some(name), n, t_end, out, sets, help: false } => {
            set_threads(threads_from_sets(&sets)?);
            let args = frozenflux::problems::ProblemArgs { n, t_end, out, sets };
            let summary = frozenflux::problems::run_problem(&name, &args)?;
            if frozenflux::parallel::is_root() {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            }
            Ok(())
        }
        Cmd::Run { params, out, sets, restart } => {
            let cfg = run_config(params.as_deref(), &sets)?;
            let out = out.unwrap_or_else(|| PathBuf::from(&cfg.output.dir));
            let base_dir = params.as_ref().and_then(|p| p.parent().map(PathBuf::from)).unwrap_or_default();
            let params_text = cfg.to_commented_toml();
            set_threads(cfg.run.threads);
            let opts = frozenflux::run::RunOptions { out: out.clone(), restart, quiet, base_dir, params_text };
            let file = params.as_ref().map_or("<defaults>".to_string(), |p| p.display().to_string());
            let report = frozenflux::run::run(&cfg, &opts).with_context(|| file)?;
            if !frozenflux::parallel::is_root() {
                return Ok(());
            }
            println!(
                "run finished: {} steps, {} snapshots in {}, {:.1} s wall",
                report.steps,
                report.snapshots.len(),
                out.display(),
                report.wall_s
            );
            Ok(())
        }
        Cmd::Ic { params, out, sets } => {
            let cfg = Config::load(Some(&params), &sets)?;
            let (p, info) = frozenflux::ic::generate(&cfg).with_context(|| format!("{}", params.display()))?;
            for line in info.lines() {
                println!("{line}");
            }
            let meta = frozenflux::run::ic_snapshot_meta(&cfg, &info);
            let frame = frozenflux::run::ic_frame(&cfg, &info);
            let moved = frame.map(|(f, hr)| frozenflux::run::snapshot_frame(&f, f.a_init, hr));
            let stored = frozenflux::io::Stored { p: &p, frame: moved.as_ref().map(|f| f as frozenflux::io::FrameMap) };
            frozenflux::io::write_stored(&out, stored, &meta)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Cmd::Analyse { snapshots, out, flags } => {
            let opts = analyse_options(&flags)?;
            let summary = frozenflux::analysis::pipeline::analyse(&snapshots, &out, &opts)?;
            println!(
                "wrote {} ({} snapshot(s))",
                out.join("summary.json").display(),
                summary["snapshots"].as_array().map_or(0, |a| a.len())
            );
            Ok(())
        }
        Cmd::Rm { snapshot, axis, center, width, pixels, out } => {
            let r =
                frozenflux::analysis::pipeline::rm_command(&snapshot, &axis, center.as_deref(), width, pixels, &out)?;
            println!("{}", serde_json::to_string_pretty(&r)?);
            Ok(())
        }
        Cmd::Convert { input, output, force, omega_m, omega_lambda, hubble, box_size } => {
            if output.exists() && !force {
                return Err(frozenflux::io::IoError::Exists { file: output }.into());
            }
            let (mut p, mut meta) = frozenflux::io::read_any(&input)?;
            if let Some(h) = hubble {
                anyhow::ensure!(h > 0.0 && h.is_finite(), "--hubble {h}: must be finite and > 0");
                frozenflux::io::rescale_hubble(&mut p, &mut meta, h);
            }
            if let Some(v) = omega_m {
                meta.omega_m = v;
            }
            if let Some(v) = omega_lambda {
                meta.omega_lambda = v;
            }
            if let Some(v) = box_size {
                anyhow::ensure!(v >= 0.0 && v.is_finite(), "--box-size {v}: must be finite and >= 0");
                meta.box_size = v;
            }
            if meta.params.is_empty() {
                meta.params = format!("# converted by frozenflux from {}\n", input.display());
            }
            frozenflux::io::write_snapshot(&output, &p, &meta)?;
            println!(
                "wrote {} ({} particles: {} gas, {} dark matter, {} boundary)",
                output.display(),
                p.len(),
                p.count(Kind::Gas),
                p.count(Kind::DarkMatter),
                p.count(Kind::Boundary)
            );
            Ok(())
        }
        Cmd::Info { file } => {
            let (p, meta) = frozenflux::io::read_any(&file)?;
            print!("{}", frozenflux::io::info::describe(&p, &meta));
            Ok(())
        }
    }
}
