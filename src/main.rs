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
    /// Run a standard test problem (sod, sedov, brio-wu, evrard, ...).
    Problem {
        /// Problem name.
        name: String,
        /// Resolution (shock tubes: particles in the dense half).
        #[arg(long)]
        n: Option<usize>,
        /// End time.
        #[arg(long = "t-end")]
        t_end: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "problem-out")]
        out: PathBuf,
        /// Override a parameter: section.key=value (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        sets: Vec<String>,
    },
    /// Halos, B–ρ growth, slices, RM maps and statistics from snapshots.
    Analyse {
        /// Snapshot files.
        #[arg(required = true)]
        snapshots: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "analysis")]
        out: PathBuf,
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
    /// Print the commented default parameter file, or validate one.
    Params {
        /// Print the demo-cluster parameters (the defaults are the demo).
        #[arg(long)]
        demo: bool,
        /// Validate this file and report every problem in it.
        #[arg(long)]
        check: Option<PathBuf>,
    },
}

fn main() {
    let cli = Cli::parse();
    let level = if cli.quiet {
        "warn"
    } else {
        match cli.verbose {
            0 => "info",
            1 => "debug",
            _ => "trace",
        }
    };
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(level)).format_timestamp_secs().init();
    if let Err(e) = dispatch(cli.cmd, cli.quiet) {
        // a run stopped by a signal or run.max_steps wrote a checkpoint: not a failure to report as one
        if let Some(stopped) = e.downcast_ref::<frozenflux::run::Stopped>() {
            eprintln!("frozenflux: {stopped}");
            std::process::exit(stopped.exit_code());
        }
        eprintln!("error: {e:#}");
        std::process::exit(1);
    }
}

fn dispatch(cmd: Cmd, quiet: bool) -> Result<()> {
    match cmd {
        Cmd::Params { demo: _, check: None } => {
            print!("{}", Config::default_toml());
            Ok(())
        }
        Cmd::Params { check: Some(file), .. } => {
            Config::load(Some(&file), &[])?;
            println!("{}: OK", file.display());
            Ok(())
        }
        Cmd::Problem { name, n, t_end, out, sets } => {
            let args = frozenflux::problems::ProblemArgs { n, t_end, out, sets };
            let summary = frozenflux::problems::run_problem(&name, &args)?;
            println!("{}", serde_json::to_string_pretty(&summary)?);
            Ok(())
        }
        Cmd::Run { params, out, sets, restart } => {
            let cfg = Config::load(params.as_deref(), &sets)?;
            let out = out.unwrap_or_else(|| PathBuf::from(&cfg.output.dir));
            let base_dir = params.as_ref().and_then(|p| p.parent().map(PathBuf::from)).unwrap_or_default();
            let params_text = cfg.to_commented_toml();
            if cfg.run.threads > 0 {
                rayon::ThreadPoolBuilder::new().num_threads(cfg.run.threads).build_global().ok();
            }
            let opts = frozenflux::run::RunOptions { out: out.clone(), restart, quiet, base_dir, params_text };
            let file = params.as_ref().map_or("<defaults>".to_string(), |p| p.display().to_string());
            let report = frozenflux::run::run(&cfg, &opts).with_context(|| file)?;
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
            let p = match frame {
                Some((f, hr)) => frozenflux::run::snapshot_frame(&p, &f, f.a_init, hr),
                None => p,
            };
            frozenflux::io::write_snapshot(&out, &p, &meta)?;
            println!("wrote {}", out.display());
            Ok(())
        }
        Cmd::Analyse { snapshots, out } => {
            let opts = frozenflux::analysis::pipeline::AnalyseOptions::default();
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
