//! What `frozenflux analyse` and `frozenflux rm` run: snapshots in, maps / catalogues / figures /
//! `summary.json` out.

use super::emission::{self, Electrons, KEV};
use super::gas::{gas_physics, sound_and_alfven, GasPhysics};
use super::growth;
use super::halos::{self, Halo};
use super::maps::{self, FitsMeta};
use super::observe;
use super::projection::{Map, MapGeometry};
use super::stats::{self, Beam};
use crate::io::SnapshotMeta;
use crate::particles::{Kind, Particles};
use crate::plot::{self, Colormap, LinePlot, MapImage, Overlay, Scale, Series, Style};
use crate::units::cgs;
use anyhow::{bail, Context, Result};
use plotters::style::RGBColor;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};

/// The Clarke, Kronberg & Böhringer (2001) RM table shipped in `data/faraday/` (compiled in).
pub const CLARKE_2001_CSV: &str = include_str!("../../data/faraday/clarke2001_cluster_rms.csv");

/// RMs around Coma (A1656) from RMTable, shipped in `data/faraday/` (compiled in; Fig. 7).
pub const COMA_CSV: &str = include_str!("../../data/faraday/coma_a1656_rmtable_rms.csv");

/// Which observed RM sample the simulations are compared with.
#[derive(Debug, Clone, PartialEq)]
pub enum Observation {
    /// No comparison.
    None,
    /// The shipped Clarke et al. (2001) sample.
    Clarke2001,
    /// A CSV file with the columns of `data/faraday/README.md` (at least `rm_rad_m2`,
    /// `r_over_abell_h50`; `cluster` for the control correction).
    File(PathBuf),
}

/// Options of the analysis (CLI / `[analysis]` defaults).
#[derive(Debug, Clone)]
pub struct AnalyseOptions {
    /// Pixels per side of the maps.
    pub pixels: usize,
    /// Number of random beams.
    pub n_beams: usize,
    /// Hydrogen mass fraction.
    pub hydrogen_fraction: f64,
    /// Adiabatic index.
    pub gamma: f64,
    /// FOF linking length in units of the mean interparticle spacing.
    pub fof_b: f64,
    /// Map width in physical kpc (`None`: 4 R200 of the main halo).
    pub width: Option<f64>,
    /// Telescope beam.
    pub beam: Beam,
    /// |RM| thresholds for the excursion sets [rad m⁻²].
    pub thresholds: Vec<f64>,
    /// Observed RM table for the Fig. 6–8 comparison.
    pub observed: Observation,
    /// Measurements per radial bin.
    pub per_bin: usize,
    /// Relativistic electrons for the emission check.
    pub electrons: Electrons,
    /// Random seed for beams.
    pub seed: u64,
    /// Warn when the main halo's M200 holds more than this fraction of boundary mass.
    pub max_boundary_frac: f64,
}

impl Default for AnalyseOptions {
    fn default() -> Self {
        Self {
            pixels: 256,
            n_beams: 10_000,
            hydrogen_fraction: 0.76,
            gamma: 5.0 / 3.0,
            fof_b: 0.2,
            width: None,
            beam: Beam::Gaussian { fwhm: 10.0 },
            thresholds: vec![1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            observed: Observation::Clarke2001,
            per_bin: 15,
            electrons: Electrons::default(),
            seed: 1999,
            max_boundary_frac: crate::config::AnalysisConfig::default().max_boundary_frac,
        }
    }
}

impl AnalyseOptions {
    /// Options from the `[analysis]` section (seed from `[run]`, other fields at their defaults).
    pub fn from_config(cfg: &crate::config::Config) -> Self {
        let c = &cfg.analysis;
        Self {
            pixels: c.pixels,
            n_beams: c.n_beams,
            hydrogen_fraction: c.hydrogen_fraction,
            fof_b: c.fof_linking_length,
            beam: Beam::Gaussian { fwhm: c.beam_fwhm_kpc },
            per_bin: c.profile_bin_size,
            electrons: Electrons { fraction: c.relativistic_fraction, ..Electrons::default() },
            seed: cfg.run.seed,
            max_boundary_frac: c.max_boundary_frac,
            ..Self::default()
        }
    }
}

/// Finite and > 0.
fn positive(x: f64) -> bool {
    x > 0.0 && x.is_finite()
}

/// Physical box side [code length] (0 when unknown).
fn box_physical(meta: &SnapshotMeta) -> f64 {
    if meta.cosmological {
        meta.box_size * meta.scale_factor() / meta.hubble
    } else {
        meta.box_size
    }
}

/// ρ_crit(z) in code units for the snapshot's cosmology (H0 = 100 h; E(z) = 1 when not cosmological).
pub fn rho_crit(meta: &SnapshotMeta) -> f64 {
    let u = &meta.units;
    let e = if meta.cosmological { halos::e_of_z(meta.redshift, meta.omega_m, meta.omega_lambda) } else { 1.0 };
    u.critical_density(u.hubble_code(meta.hubble) * e)
}

/// The halo catalogue of a snapshot: FOF (b × mean spacing of gas + dark matter) and SO R200.
pub fn snapshot_halos(p: &Particles, meta: &SnapshotMeta, b: f64) -> Vec<Halo> {
    let hi_res = p.count(Kind::Gas) + p.count(Kind::DarkMatter);
    let pos = &p.pos[..hi_res];
    if pos.is_empty() {
        return Vec::new();
    }
    let l = box_physical(meta);
    let vol = if l > 0.0 {
        l * l * l
    } else {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for x in pos {
            for c in 0..3 {
                lo[c] = lo[c].min(x[c]);
                hi[c] = hi[c].max(x[c]);
            }
        }
        (0..3).map(|c| (hi[c] - lo[c]).max(1e-30)).product()
    };
    let link = b * (vol / pos.len() as f64).cbrt();
    halos::find_halos(&p.pos, &p.mass, hi_res, link, if l > 0.0 { Some(l) } else { None }, rho_crit(meta), 11)
}

/// Read a snapshot; also whether it carries a magnetic field.
pub fn read(path: &Path) -> Result<(Particles, SnapshotMeta, bool)> {
    let (mut p, meta) = crate::io::read_any(path).with_context(|| format!("reading {}", path.display()))?;
    let has_b = crate::io::snapshot::has_magnetic_field(path);
    if p.n_gas() == 0 {
        bail!("{}: the snapshot has no gas particles; nothing to project", path.display());
    }
    // files from other codes (or initial conditions) may lack Density/SmoothingLength: solve them
    let par = crate::sph::SphParams::from_config(&crate::config::SphConfig::default(), p.dim);
    let filled = crate::sph::density::fill_missing(&mut p, &par);
    if filled > 0 {
        log::info!(
            "{}: {filled} gas particles had no density or smoothing length; computed them with {:.0} neighbours",
            path.display(),
            par.n_target
        );
    }
    Ok((p, meta, has_b))
}

fn axis_name(a: usize) -> &'static str {
    ["x", "y", "z"][a]
}

/// Parse `x`, `y`, `z` (or 0, 1, 2) into an axis index.
pub fn parse_axis(s: &str) -> Result<usize> {
    match s.trim().to_ascii_lowercase().as_str() {
        "x" | "0" => Ok(0),
        "y" | "1" => Ok(1),
        "z" | "2" => Ok(2),
        other => bail!("--axis {other:?}: must be x, y or z"),
    }
}

/// Parse `X,Y,Z` (physical kpc).
pub fn parse_center(s: &str) -> Result<[f64; 3]> {
    let v: Vec<f64> = s
        .split(',')
        .map(|t| t.trim().parse::<f64>().map_err(|_| anyhow::anyhow!("--center {s:?}: {t:?} is not a number")))
        .collect::<Result<_>>()?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        bail!("--center {s:?}: expected three finite numbers X,Y,Z (physical kpc)");
    }
    Ok([v[0], v[1], v[2]])
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::io::atomic_write(path, bytes).with_context(|| format!("writing {}", path.display()))
}

fn write_fits(path: &Path, map: &Map, z: f64, bunit: &str, btype: &str, lk: f64) -> Result<()> {
    let meta = FitsMeta { redshift: z, bunit: bunit.into(), btype: btype.into(), length_kpc: lk };
    let bytes = maps::fits_bytes(map, &meta).map_err(anyhow::Error::msg)?;
    write(path, &bytes)
}

/// Boundary of `data ≥ level` as a mask.
fn level_mask(map: &Map, level: f64) -> Vec<bool> {
    map.data.iter().map(|v| *v >= level).collect()
}

/// Extent of a map in the unit `unit_kpc` (1 for kpc, 1000 for Mpc).
fn extent(map: &Map, lk: f64, unit_kpc: f64) -> ((f64, f64), (f64, f64)) {
    let (u0, v0) = map.geom.origin();
    let w = map.geom.width;
    let f = lk / unit_kpc;
    ((u0 * f, (u0 + w) * f), (v0 * f, (v0 + w) * f))
}

/// Axis labels of a map.
fn labels(map: &Map, unit: &str) -> (String, String) {
    let (u, v) = map.geom.uv();
    (format!("{} [{unit}]", axis_name(u)), format!("{} [{unit}]", axis_name(v)))
}

/// RM map PNG (Fig. 4): diverging colours, density contours, half-central-density contour, 90%
/// X-ray contour, Abell-radius circle.
#[allow(clippy::too_many_arguments)]
fn rm_png(
    path: &Path,
    rm: &Map,
    sigma: Option<&Map>,
    xmask: Option<&[bool]>,
    lk: f64,
    abell: Option<f64>,
    title: &str,
) -> Result<()> {
    let vmax = rm.data.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-30);
    let mut ov = Vec::new();
    if let Some(s) = sigma {
        let peak = s.max();
        for f in [0.03, 0.1, 0.3] {
            ov.push(Overlay::Contour(level_mask(s, f * peak), RGBColor(120, 120, 120)));
        }
        ov.push(Overlay::Contour(level_mask(s, 0.5 * peak), RGBColor(0, 150, 0)));
    }
    if let Some(m) = xmask {
        ov.push(Overlay::Contour(m.to_vec(), RGBColor(0, 0, 0)));
    }
    if let Some(a) = abell {
        let (u, v) = rm.geom.uv();
        ov.push(Overlay::Circle((rm.geom.center[u] * lk, rm.geom.center[v] * lk), a, RGBColor(80, 80, 80)));
    }
    plot::map_png(
        path,
        &MapImage {
            data: &rm.data,
            n: rm.geom.pixels,
            extent: extent(rm, lk, 1.0),
            title: title.into(),
            labels: labels(rm, "kpc"),
            bar_label: "RM [rad/m^2]".into(),
            cmap: Colormap::Diverging,
            scale: Scale::Linear(-vmax, vmax),
            overlays: ov,
        },
    )
    .map_err(anyhow::Error::msg)
}

/// Positive-map PNG with log colours.
fn log_png(path: &Path, m: &Map, lk: f64, title: &str, bar: &str, ov: Vec<Overlay>) -> Result<()> {
    let hi = m.max();
    let lo = (hi * 1e-5).max(m.data.iter().cloned().filter(|v| *v > 0.0).fold(f64::INFINITY, f64::min));
    if !positive(hi) {
        log::warn!("{}: map is empty, PNG skipped", path.display());
        return Ok(());
    }
    plot::map_png(
        path,
        &MapImage {
            data: &m.data,
            n: m.geom.pixels,
            extent: extent(m, lk, 1.0),
            title: title.into(),
            labels: labels(m, "kpc"),
            bar_label: bar.into(),
            cmap: Colormap::Heat,
            scale: Scale::Log(lo.min(hi * 0.999), hi),
            overlays: ov,
        },
    )
    .map_err(anyhow::Error::msg)
}

/// Coherence length of a map inside a mask: the lag (map units) where the autocorrelation along
/// u and v (averaged) first drops below 1/e.
pub fn coherence_length(map: &Map, mask: &[bool]) -> f64 {
    let n = map.geom.pixels;
    let c0: f64 = map.data.iter().zip(mask).filter(|(_, m)| **m).map(|(v, _)| v * v).sum();
    if c0 <= 0.0 {
        return 0.0;
    }
    for lag in 1..n {
        let (mut s, mut cnt, mut s0) = (0.0, 0usize, 0.0);
        for j in 0..n {
            for i in 0..n {
                let k = j * n + i;
                if !mask[k] {
                    continue;
                }
                if i + lag < n && mask[k + lag] {
                    s += map.data[k] * map.data[k + lag];
                    s0 += map.data[k] * map.data[k];
                    cnt += 1;
                }
                if j + lag < n && mask[k + lag * n] {
                    s += map.data[k] * map.data[k + lag * n];
                    s0 += map.data[k] * map.data[k];
                    cnt += 1;
                }
            }
        }
        if cnt == 0 || s / s0 < (-1f64).exp() {
            return lag as f64 * map.geom.pixel_size();
        }
    }
    map.geom.width
}

/// Per-snapshot results kept for the cross-snapshot figures.
#[derive(Debug, Clone, Default)]
pub struct SnapResult {
    /// Snapshot name.
    pub name: String,
    /// Beam RMs inside the X-ray boundary (z axis).
    pub beams: Vec<f64>,
    /// Excursion fractions averaged over the three axes.
    pub fractions: Vec<f64>,
    /// (r / Abell radius, RM) of beams following the observed radial distribution.
    pub radial_beams: Vec<(f64, f64)>,
    /// Abell radius of the snapshot's cosmology [kpc].
    pub abell_kpc: f64,
}

/// Observed sample for comparisons.
#[derive(Debug, Clone, Default)]
pub struct Observed {
    /// Projected radius in Abell radii.
    pub r_abell: Vec<f64>,
    /// RM [rad m⁻²].
    pub rm: Vec<f64>,
    /// Cluster name per row.
    pub cluster: Vec<String>,
}

/// Read an observed RM table with columns `rm_rad_m2`, `r_over_abell_h50` (and `cluster`).
pub fn read_observed(path: &Path) -> Result<Observed> {
    let t = observe::read_rm_csv(path, &["rm_rad_m2", "r_over_abell_h50"])?;
    Ok(observed_from(t))
}

fn observed_from(t: observe::RmTable) -> Observed {
    Observed {
        r_abell: t.col("r_over_abell_h50").to_vec(),
        rm: t.col("rm_rad_m2").to_vec(),
        cluster: t.cluster.clone(),
    }
}

/// Run the whole analysis on `snapshots`, writing into `out`; returns the summary.
pub fn analyse(snapshots: &[PathBuf], out: &Path, opts: &AnalyseOptions) -> Result<Value> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let observed = match &opts.observed {
        Observation::File(p) => Some(read_observed(p)?),
        Observation::Clarke2001 => Some(observed_from(observe::parse_rm_csv(
            CLARKE_2001_CSV,
            "clarke2001_cluster_rms.csv (built in)",
            &["rm_rad_m2", "r_over_abell_h50"],
        )?)),
        Observation::None => None,
    };
    let mut per_snap = Vec::new();
    let mut results: Vec<SnapResult> = Vec::new();
    let mut all_halos = format!("{},snapshot\n", halos::HALOS_CSV_HEADER);
    let mut first: Option<(Particles, f64, f64)> = None;
    let mut last: Option<(Particles, f64, f64)> = None;
    for path in snapshots {
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "snap".into());
        let dir = if snapshots.len() == 1 { out.to_path_buf() } else { out.join(&stem) };
        std::fs::create_dir_all(&dir)?;
        let (p, meta, has_b) = read(path)?;
        let (summary, res, hcsv) = analyse_snapshot(&p, &meta, has_b, &dir, &stem, opts, observed.as_ref())?;
        for line in hcsv.lines().skip(1) {
            all_halos.push_str(&format!("{line},{stem}\n"));
        }
        per_snap.push(summary);
        results.push(res);
        let a = meta.scale_factor();
        if first.is_none() {
            first = Some((p, a, meta.time));
        } else {
            last = Some((p, a, meta.time));
        }
    }
    if snapshots.len() > 1 {
        write(&out.join("halos.csv"), all_halos.as_bytes())?;
    }
    let mut summary = json!({ "snapshots": per_snap });
    // Fig. 5: excursion sets of every snapshot
    let cols =
        [RGBColor(0, 0, 0), RGBColor(200, 30, 30), RGBColor(30, 30, 200), RGBColor(0, 140, 0), RGBColor(160, 0, 160)];
    if results.iter().any(|r| !r.fractions.is_empty()) {
        let series = results
            .iter()
            .enumerate()
            .map(|(k, r)| Series {
                label: r.name.clone(),
                points: opts.thresholds.iter().cloned().zip(r.fractions.iter().cloned()).collect(),
                color: cols[k % cols.len()],
                style: if k % 2 == 0 { Style::Line } else { Style::Dashed },
            })
            .collect();
        let lp = LinePlot {
            title: "Excursion sets: area fraction with |RM| > threshold (3 axes)".into(),
            xlabel: "threshold [rad/m^2]".into(),
            ylabel: "F".into(),
            logx: true,
            logy: true,
            series,
        };
        plot::line_png(&out.join("fig5_excursion.png"), &lp).map_err(anyhow::Error::msg)?;
    }
    // Fig. 6: cumulative beam distributions, KS between snapshots and vs observation
    let mut ks = Vec::new();
    for i in 0..results.len() {
        for j in i + 1..results.len() {
            if let Some(r) = stats::ks_2samp(&results[i].beams, &results[j].beams) {
                ks.push(json!({"a": results[i].name, "b": results[j].name, "D": r.d, "p": r.p, "exact": r.exact}));
            }
        }
    }
    summary["ks_between_snapshots"] = json!(ks);
    let mut cum_series = Vec::new();
    for (k, r) in results.iter().enumerate() {
        if r.beams.is_empty() {
            continue;
        }
        let mut s = r.beams.clone();
        s.sort_by(f64::total_cmp);
        let n = s.len() as f64;
        cum_series.push(Series {
            label: r.name.clone(),
            points: s.iter().enumerate().map(|(i, v)| (*v, (i + 1) as f64 / n)).collect(),
            color: cols[k % cols.len()],
            style: if k % 2 == 0 { Style::Line } else { Style::Dashed },
        });
    }
    if let Some(o) = &observed {
        let (corr, _) = observe::control_corrected(&o.rm, &o.r_abell, &o.cluster, 1.0);
        for (lab, vals, col) in [
            ("observed r<1 A", &o.rm, RGBColor(230, 120, 0)),
            ("observed, control-corrected", &corr, RGBColor(160, 0, 160)),
        ] {
            let mut s: Vec<f64> = vals.iter().zip(&o.r_abell).filter(|(_, r)| **r < 1.0).map(|(v, _)| *v).collect();
            s.sort_by(f64::total_cmp);
            let n = s.len() as f64;
            cum_series.push(Series {
                label: lab.into(),
                points: s.iter().enumerate().map(|(i, v)| (*v, (i + 1) as f64 / n)).collect(),
                color: col,
                style: Style::Points,
            });
        }
    }
    if !cum_series.is_empty() {
        let lp = LinePlot {
            title: "Cumulative RM distribution of beams".into(),
            xlabel: "RM [rad/m^2]".into(),
            ylabel: "N(<RM)/N".into(),
            logx: false,
            logy: false,
            series: cum_series,
        };
        plot::line_png(&out.join("fig6_cumulative_rm.png"), &lp).map_err(anyhow::Error::msg)?;
    }
    // Fig. 7: |RM| against projected radius in kpc — Coma and the simulated radial beams
    {
        let coma =
            observe::parse_rm_csv(COMA_CSV, "coma_a1656_rmtable_rms.csv (built in)", &["rm_rad_m2", "r_kpc_h50_eds"])?;
        let mut series = vec![Series {
            label: "Coma (RMTable), H0=50".into(),
            points: coma
                .col("r_kpc_h50_eds")
                .iter()
                .cloned()
                .zip(coma.col("rm_rad_m2").iter().map(|v| v.abs()))
                .collect(),
            color: RGBColor(0, 0, 0),
            style: Style::Points,
        }];
        for (k, r) in results.iter().enumerate() {
            if !r.radial_beams.is_empty() {
                series.push(Series {
                    label: r.name.clone(),
                    points: r.radial_beams.iter().take(2000).map(|&(ra, v)| (ra * r.abell_kpc, v.abs())).collect(),
                    color: cols[(k + 1) % cols.len()],
                    style: Style::Points,
                });
            }
        }
        if series.len() > 1 {
            let lp = LinePlot {
                title: "|RM| vs projected radius: simulated beams and Coma".into(),
                xlabel: "r [kpc]".into(),
                ylabel: "|RM| [rad/m^2]".into(),
                logx: true,
                logy: true,
                series,
            };
            plot::line_png(&out.join("fig7_rm_vs_r_kpc.png"), &lp).map_err(anyhow::Error::msg)?;
        }
    }
    // Fig. 8: cluster sample vs simulated medians
    if let Some(o) = &observed {
        let prof = observe::radial_profile(&o.r_abell, &o.rm, opts.per_bin);
        let (corr, offsets) = observe::control_corrected(&o.rm, &o.r_abell, &o.cluster, 1.0);
        let prof_c = observe::radial_profile(&o.r_abell, &corr, opts.per_bin);
        let mut csv = String::from("sample,r_min,r_max,r_median,n,mean,median,p25,p75\n");
        for (lab, pr) in [("observed", &prof), ("observed_control_corrected", &prof_c)] {
            for b in pr.iter() {
                csv.push_str(&format!(
                    "{lab},{},{},{},{},{},{},{},{}\n",
                    b.r_min, b.r_max, b.r_median, b.n, b.mean, b.median, b.p25, b.p75
                ));
            }
        }
        let mut series = vec![
            Series {
                label: "observed |RM|".into(),
                points: o.r_abell.iter().cloned().zip(o.rm.iter().map(|v| v.abs())).collect(),
                color: RGBColor(100, 100, 100),
                style: Style::Points,
            },
            Series {
                label: "observed median".into(),
                points: prof.iter().map(|b| (b.r_median, b.median)).collect(),
                color: RGBColor(0, 0, 0),
                style: Style::Line,
            },
            Series {
                label: "25/75 percentiles".into(),
                points: prof.iter().map(|b| (b.r_median, b.p25)).collect(),
                color: RGBColor(0, 0, 0),
                style: Style::Dashed,
            },
            Series {
                label: "".into(),
                points: prof.iter().map(|b| (b.r_median, b.p75)).collect(),
                color: RGBColor(0, 0, 0),
                style: Style::Dashed,
            },
        ];
        for (k, r) in results.iter().enumerate() {
            if r.radial_beams.is_empty() {
                continue;
            }
            let (rr, vv): (Vec<f64>, Vec<f64>) = r.radial_beams.iter().cloned().unzip();
            let sp = observe::radial_profile(&rr, &vv, opts.per_bin.max(rr.len() / 20));
            for b in &sp {
                csv.push_str(&format!(
                    "sim_{},{},{},{},{},{},{},{},{}\n",
                    r.name, b.r_min, b.r_max, b.r_median, b.n, b.mean, b.median, b.p25, b.p75
                ));
            }
            series.push(Series {
                label: format!("median {}", r.name),
                points: sp.iter().map(|b| (b.r_median, b.median)).collect(),
                color: cols[(k + 1) % cols.len()],
                style: Style::Dashed,
            });
        }
        write(&out.join("fig8_profile.csv"), csv.as_bytes())?;
        let lp = LinePlot {
            title: "|RM| vs radius: observed cluster sample and simulations".into(),
            xlabel: "r / r_Abell".into(),
            ylabel: "|RM| [rad/m^2]".into(),
            logx: true,
            logy: true,
            series,
        };
        plot::line_png(&out.join("fig8_rm_vs_radius.png"), &lp).map_err(anyhow::Error::msg)?;
        summary["observed"] = json!({
            "file": match &opts.observed { Observation::File(p) => p.display().to_string(), _ => "data/faraday/clarke2001_cluster_rms.csv".into() },
            "n": o.rm.len(),
            "profile": prof,
            "profile_control_corrected": prof_c,
            "control_offsets_rad_m2": offsets,
        });
    }
    // Fig. 2: growth between the first and last snapshot, when they are two times of one run
    if let (Some((p0, a0, t0)), Some((p1, a1, t1))) = (&first, &last) {
        if t1 <= t0 {
            log::info!("field growth skipped: the last snapshot is not later than the first (time {t1} vs {t0})");
            summary["growth_skipped"] = json!("the snapshots are not successive times of one run");
        } else {
            let g = growth::field_growth(p0, *a0, p1, *a1, opts.gamma);
            if g.density_ratio.is_empty() {
                log::warn!("field growth: no gas particle with a field matched by id between first and last snapshot");
            } else {
                let slope = growth::growth_slope(&g);
                let (lo, hi) = g.density_ratio.iter().fold((f64::INFINITY, 0.0f64), |a, &d| (a.0.min(d), a.1.max(d)));
                let line = Series {
                    label: "(ρ/ρ0)^(2/3)".into(),
                    points: (0..=50)
                        .map(|k| lo * (hi / lo).powf(k as f64 / 50.0))
                        .map(|d| (d, d.powf(2.0 / 3.0)))
                        .collect(),
                    color: RGBColor(0, 200, 255),
                    style: Style::Line,
                };
                plot::hist2d_png(
                    &out.join("fig2_growth.png"),
                    "|B|/|B_init| vs ρ/ρ_init (comoving)",
                    ("ρ/ρ_init", "|B|/|B_init|"),
                    &g.density_ratio,
                    &g.field_ratio,
                    &[line],
                )
                .map_err(anyhow::Error::msg)?;
                let mut csv = String::from("density_ratio,field_ratio,alfven_over_sound\n");
                for k in 0..g.density_ratio.len() {
                    csv.push_str(&format!("{},{},{}\n", g.density_ratio[k], g.field_ratio[k], g.alfven_over_sound[k]));
                }
                write(&out.join("growth.csv"), csv.as_bytes())?;
                let va: Vec<f64> = g.alfven_over_sound.iter().cloned().filter(|v| v.is_finite()).collect();
                summary["growth"] = json!({
                    "n_matched": g.density_ratio.len(),
                    "slope_dlnB_dlnrho": slope,
                    "alfven_over_sound_median": stats::percentile(&va, 50.0),
                    "alfven_over_sound_p90": stats::percentile(&va, 90.0),
                });
            }
        }
    }
    write(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}

/// Analyse one snapshot (already in memory) into `dir`: halos.csv, FITS maps, PNGs, beams,
/// statistics and its summary.json. Returns the summary, what the cross-snapshot figures need,
/// and the halos.csv text. `has_b = false` skips everything that needs a magnetic field.
#[allow(clippy::too_many_arguments)]
pub fn analyse_snapshot(
    p: &Particles,
    meta: &SnapshotMeta,
    has_b: bool,
    dir: &Path,
    name: &str,
    opts: &AnalyseOptions,
    observed: Option<&Observed>,
) -> Result<(Value, SnapResult, String)> {
    let u = meta.units;
    let lk = u.length_cm / cgs::KPC;
    let msun = u.mass_g / cgs::M_SUN;
    let z = meta.redshift;
    let hal = snapshot_halos(p, meta, opts.fof_b);
    let hcsv = halos::halos_csv(&hal, lk, msun);
    write(&dir.join("halos.csv"), hcsv.as_bytes())?;
    let contamination = halos::contamination_warning(&hal, opts.max_boundary_frac, msun);
    if let Some(w) = &contamination {
        log::warn!("{name}: {w}");
    }
    let g = gas_physics(p, &u, opts.hydrogen_fraction, opts.gamma);
    let (centre, r200) = match hal.first() {
        Some(h) => (h.centre, h.r200),
        None => {
            log::warn!(
                "{name}: no halo found (no FOF group with an SO radius); maps centred on the densest gas particle"
            );
            let k = (0..p.n_gas()).max_by(|&a, &b| p.gas.rho[a].total_cmp(&p.gas.rho[b])).unwrap_or(0);
            let ext = p.pos[..p.n_gas()]
                .iter()
                .map(|x| (0..3).map(|c| (x[c] - p.pos[k][c]).abs()).fold(0.0, f64::max))
                .fold(0.0, f64::max);
            (p.pos[k], 0.5 * ext)
        }
    };
    let width = opts.width.map(|w| w / lk).unwrap_or(4.0 * r200);
    if !positive(width) {
        bail!("{name}: map width is zero (no extent); give --width");
    }
    let abell_kpc = halos::abell_radius_kpc(meta.hubble);
    let mut fractions_sum = vec![0.0; opts.thresholds.len()];
    let mut axes = Vec::new();
    let mut rm_z: Option<(Map, Vec<bool>)> = None;
    for axis in 0..3 {
        let geom = MapGeometry::new(axis, centre, width, opts.pixels);
        let an = axis_name(axis);
        let sigma = maps::surface_density(&g, &geom);
        let xray = maps::xray_surface_brightness(&g, &geom);
        let em = maps::emission_measure(&g, &geom);
        let (mask, level) = maps::luminosity_region(&xray, 0.9);
        let area = maps::mask_area(&xray, &mask) * lk * lk;
        let sig_cgs = Map { geom, data: sigma.data.iter().map(|v| v * msun / (lk * lk)).collect() };
        write_fits(&dir.join(format!("sigma_{an}.fits")), &sig_cgs, z, "Msun/kpc^2", "surface density", lk)?;
        write_fits(&dir.join(format!("xray_{an}.fits")), &xray, z, "erg/s/cm^2", "bolometric bremsstrahlung", lk)?;
        write_fits(&dir.join(format!("em_{an}.fits")), &em, z, "cm^-6 kpc", "emission measure", lk)?;
        if axis == 2 {
            log_png(
                &dir.join("xray_z.png"),
                &xray,
                lk,
                &format!("{name}: X-ray (90% contour)"),
                "erg/s/cm^2",
                vec![Overlay::Contour(mask.clone(), RGBColor(255, 255, 255))],
            )?;
            log_png(
                &dir.join("sigma_z.png"),
                &sig_cgs,
                lk,
                &format!("{name}: gas surface density"),
                "Msun/kpc^2",
                vec![],
            )?;
        }
        let mut ax = json!({"axis": an, "xray_90_area_kpc2": area, "xray_90_level": level});
        if has_b {
            let rm = maps::rotation_measure(&g, &geom);
            write_fits(&dir.join(format!("rm_{an}.fits")), &rm, z, "rad/m^2", "rotation measure", lk)?;
            rm_png(
                &dir.join(format!("rm_{an}.png")),
                &rm,
                Some(&sigma),
                Some(&mask),
                lk,
                Some(abell_kpc),
                &format!("{name}: RM along {an}"),
            )?;
            let fr = stats::excursion_fractions(&rm, &mask, &opts.thresholds);
            for (s, f) in fractions_sum.iter_mut().zip(&fr) {
                *s += f / 3.0;
            }
            let mean_in = {
                let v: Vec<f64> = rm.data.iter().zip(&mask).filter(|(_, m)| **m).map(|(v, _)| *v).collect();
                if v.is_empty() {
                    0.0
                } else {
                    v.iter().sum::<f64>() / v.len() as f64
                }
            };
            ax["rms_rm_in_xray_90"] = json!(maps::rms_in(&rm, &mask));
            ax["mean_rm_in_xray_90"] = json!(mean_in);
            ax["max_abs_rm"] = json!(rm.data.iter().map(|v| v.abs()).fold(0.0, f64::max));
            ax["excursion_fractions"] = json!(fr);
            if axis == 2 {
                rm_z = Some((rm, mask.clone()));
            }
        }
        axes.push(ax);
    }
    let mut s = json!({
        "snapshot": name,
        "redshift": z,
        "has_magnetic_field": has_b,
        "n_gas": p.n_gas(),
        "halos": hal.iter().map(|h| json!({
            "id": h.id, "centre_kpc": [h.centre[0]*lk, h.centre[1]*lk, h.centre[2]*lk],
            "r200_kpc": h.r200*lk, "m200_msun": h.m200*msun, "n_particles": h.n_particles,
            "m200_boundary_frac": h.boundary_frac})).collect::<Vec<_>>(),
        "map_centre_kpc": [centre[0]*lk, centre[1]*lk, centre[2]*lk],
        "map_width_kpc": width * lk,
        "abell_radius_kpc": abell_kpc,
        "rho_crit_code": rho_crit(meta),
        "axes": axes,
        "thresholds_rad_m2": opts.thresholds,
    });
    if let Some(h) = hal.first() {
        s["m200_msun"] = json!(h.m200 * msun);
        s["r200_kpc"] = json!(h.r200 * lk);
        s["centre_kpc"] = json!([h.centre[0] * lk, h.centre[1] * lk, h.centre[2] * lk]);
        s["m200_boundary_frac"] = json!(h.boundary_frac);
        s["contamination_warning"] = json!(contamination);
    }
    // mean n_e, B (volume weighted) for eq. (15) inside the radius r_X of the circle with the
    // area of the 90% X-ray region (z axis); path length L = 2 r_X
    let r_x = (axes[2]["xray_90_area_kpc2"].as_f64().unwrap_or(0.0) / std::f64::consts::PI).sqrt() / lk;
    let r_avg = if r_x > 0.0 { r_x } else { r200 };
    let (mut sv, mut sn, mut sb2) = (0.0, 0.0, 0.0);
    let mu = crate::units::mu_ionised(opts.hydrogen_fraction);
    let mut va_cs = Vec::new();
    for j in 0..g.pos.len() {
        let r2: f64 = (0..3).map(|c| (g.pos[j][c] - centre[c]).powi(2)).sum();
        if r2 < r_avg * r_avg {
            let (cs, va) = sound_and_alfven(g.temp[j], g.rho_cgs[j], g.b_ug[j], opts.gamma, mu);
            if cs > 0.0 {
                va_cs.push(va / cs);
            }
            let b2: f64 = g.b_ug[j].iter().map(|x| x * x).sum();
            sv += g.vol[j];
            sn += g.vol[j] * g.n_e[j];
            sb2 += g.vol[j] * b2;
        }
    }
    let (ne_bar, b_bar) = if sv > 0.0 { (sn / sv, (sb2 / sv).sqrt()) } else { (0.0, 0.0) };
    s["xray_radius_kpc"] = json!(r_avg * lk);
    s["mean_ne_cm3_inside_xray_radius"] = json!(ne_bar);
    s["rms_b_ug_inside_xray_radius"] = json!(b_bar);
    s["alfven_over_sound_inside_xray_radius"] =
        json!({"p50": stats::percentile(&va_cs, 50.0), "p90": stats::percentile(&va_cs, 90.0)});
    let mut res = SnapResult { name: name.into(), abell_kpc, ..Default::default() };
    if !has_b {
        log::warn!("{name}: the snapshot has no MagneticField; RM maps, beams and RM statistics are skipped (density and X-ray maps were made)");
        s["rm_skipped"] = json!("snapshot has no MagneticField");
    } else if let Some((rm, mask)) = rm_z {
        res.fractions = fractions_sum.clone();
        s["excursion_fractions_mean_3_axes"] = json!(fractions_sum);
        let mut csv = String::from("threshold_rad_m2,F_mean_3_axes\n");
        for (t, f) in opts.thresholds.iter().zip(&fractions_sum) {
            csv.push_str(&format!("{t},{f}\n"));
        }
        write(&dir.join("excursion.csv"), csv.as_bytes())?;
        let l_coh = coherence_length(&rm, &mask) * lk;
        let big_l = 2.0 * r_avg * lk;
        s["eq15"] = json!({
            "coherence_length_kpc": l_coh, "path_length_kpc": big_l, "mean_ne_cm3": ne_bar, "mean_b_ug": b_bar,
            "rms_rm_estimate": if l_coh > 0.0 { maps::rm_rms_estimate(l_coh, big_l, ne_bar, b_bar) } else { 0.0 },
            "rms_rm_measured_z": maps::rms_in(&rm, &mask),
        });
        // σ_RM(r) profile in annuli
        let nb = 20;
        let rmax = 0.5 * rm.geom.width;
        let mut acc = vec![(0.0, 0.0, 0usize); nb];
        for j in 0..rm.geom.pixels {
            for i in 0..rm.geom.pixels {
                let r = rm.geom.pixel_radius(i, j);
                let k = (r / rmax * nb as f64) as usize;
                if k < nb {
                    let v = rm.at(i, j);
                    acc[k].0 += v;
                    acc[k].1 += v * v;
                    acc[k].2 += 1;
                }
            }
        }
        let mut csv = String::from("r_kpc,mean_rm,sigma_rm,n_pixels\n");
        for (k, a) in acc.iter().enumerate() {
            if a.2 > 0 {
                let m = a.0 / a.2 as f64;
                csv.push_str(&format!(
                    "{},{},{},{}\n",
                    (k as f64 + 0.5) * rmax / nb as f64 * lk,
                    m,
                    (a.1 / a.2 as f64 - m * m).max(0.0).sqrt(),
                    a.2
                ));
            }
        }
        write(&dir.join("rm_profile.csv"), csv.as_bytes())?;
        // beams
        let beam = match opts.beam {
            Beam::Gaussian { fwhm } => Beam::Gaussian { fwhm: fwhm / lk },
            Beam::TopHat { diameter } => Beam::TopHat { diameter: diameter / lk },
        };
        match stats::random_beams(&rm, &mask, &beam, opts.n_beams, opts.seed) {
            Ok(b) => {
                let mut csv = String::from("u_kpc,v_kpc,rm_rad_m2\n");
                for x in &b {
                    csv.push_str(&format!("{},{},{}\n", x[0] * lk, x[1] * lk, x[2]));
                }
                write(&dir.join("beams.csv"), csv.as_bytes())?;
                res.beams = b.iter().map(|x| x[2]).collect();
                let v = &res.beams;
                s["beams"] = json!({"n": v.len(), "mean": v.iter().sum::<f64>() / v.len() as f64,
                    "rms": (v.iter().map(|x| x*x).sum::<f64>() / v.len() as f64).sqrt(),
                    "p25": stats::percentile(v, 25.0), "median": stats::percentile(v, 50.0), "p75": stats::percentile(v, 75.0)});
            }
            Err(e) => {
                log::warn!("{name}: beams skipped: {e}");
                s["beams_skipped"] = json!(e.to_string());
            }
        }
        if let Some(o) = observed {
            let radii: Vec<f64> = o.r_abell.iter().map(|r| r * abell_kpc / lk).collect();
            let inner: Vec<f64> = o.rm.iter().zip(&o.r_abell).filter(|(_, r)| **r < 1.0).map(|(v, _)| *v).collect();
            let inner_r: Vec<f64> = o.r_abell.iter().filter(|r| **r < 1.0).map(|r| r * abell_kpc / lk).collect();
            match stats::radial_beams(&rm, &beam, &radii, opts.n_beams, opts.seed ^ 0x5eed) {
                Ok(b) => {
                    let cen = rm.geom.center;
                    let (ua, va) = rm.geom.uv();
                    res.radial_beams = b
                        .iter()
                        .map(|x| (((x[0] - cen[ua]).powi(2) + (x[1] - cen[va]).powi(2)).sqrt() * lk / abell_kpc, x[2]))
                        .collect();
                    let sim_inner: Vec<f64> = res.radial_beams.iter().filter(|x| x.0 < 1.0).map(|x| x.1).collect();
                    let ks_all = stats::ks_2samp(&sim_inner, &inner);
                    let ps = stats::ks_p_distribution(&rm, &beam, &inner_r, &inner, 30, 100, opts.seed ^ 0xc0ffee)
                        .unwrap_or_default();
                    s["ks_vs_observed"] = json!({
                        "observed_n_inside_1_abell": inner.len(),
                        "radial_beams_inside_1_abell": sim_inner.len(),
                        "D": ks_all.map(|r| r.d), "p": ks_all.map(|r| r.p),
                        "p_30_beams_100_draws": {"p10": stats::percentile(&ps, 10.0), "median": stats::percentile(&ps, 50.0), "p90": stats::percentile(&ps, 90.0)},
                    });
                }
                Err(e) => {
                    s["ks_vs_observed_skipped"] = json!(e.to_string());
                }
            }
        }
        // ∇·B: |∇·B| h / |B| percentiles
        let mut div: Vec<f64> = (0..p.n_gas())
            .filter_map(|j| {
                let b = p.gas.b[j];
                let bn = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
                (bn > 0.0).then(|| p.gas.div_b[j].abs() * p.gas.h[j] / bn)
            })
            .collect();
        div.sort_by(f64::total_cmp);
        s["divb_h_over_b"] = json!({"p50": stats::percentile(&div, 50.0), "p90": stats::percentile(&div, 90.0), "p99": stats::percentile(&div, 99.0)});
        // Fig. 3: |B| slice with arrows and the 90% X-ray contour, axes in Mpc
        let geom = rm.geom;
        let bmag: Vec<f64> = g.b_ug.iter().map(|b| (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()).collect();
        let sl = maps::slice_of(&g, &geom, &bmag);
        write_fits(&dir.join("bslice_z.fits"), &sl, z, "uG", "|B| slice", lk)?;
        let (ua, va) = geom.uv();
        let coarse = MapGeometry { pixels: 24, ..geom };
        let bu = maps::slice_of(&g, &coarse, &g.b_ug.iter().map(|b| b[ua]).collect::<Vec<_>>());
        let bv = maps::slice_of(&g, &coarse, &g.b_ug.iter().map(|b| b[va]).collect::<Vec<_>>());
        let bmax = bu.data.iter().zip(&bv.data).map(|(a, b)| (a * a + b * b).sqrt()).fold(0.0, f64::max).max(1e-300);
        let step = coarse.pixel_size() * lk / 1000.0 * 0.9;
        let arrows: Vec<[f64; 4]> = (0..24 * 24)
            .map(|k| {
                let (i, j) = (k % 24, k / 24);
                let (pu, pv) = coarse.pixel_center(i, j);
                let (a, b) = (bu.data[k] / bmax, bv.data[k] / bmax);
                [pu * lk / 1000.0, pv * lk / 1000.0, a * step, b * step]
            })
            .collect();
        let hi = sl.max();
        if hi > 0.0 {
            plot::map_png(
                &dir.join("fig3_bslice_z.png"),
                &MapImage {
                    data: &sl.data,
                    n: sl.geom.pixels,
                    extent: extent(&sl, lk, 1000.0),
                    title: format!("{name}: |B| slice, field arrows, 90% X-ray contour"),
                    labels: labels(&sl, "Mpc"),
                    bar_label: "|B| [uG]".into(),
                    cmap: Colormap::Grey,
                    scale: Scale::Log((hi * 1e-3).max(1e-300), hi),
                    overlays: vec![
                        Overlay::Contour(mask.clone(), RGBColor(255, 60, 60)),
                        Overlay::Arrows(arrows, RGBColor(60, 120, 255)),
                    ],
                },
            )
            .map_err(anyhow::Error::msg)?;
        }
        // M-19: emission check inside R200
        s["emission"] = emission_check(&g, centre, r_avg, z, &opts.electrons);
        let nu = 1.4e9;
        let sync: Vec<f64> = (0..g.pos.len())
            .map(|j| {
                emission::synchrotron_emissivity(
                    nu,
                    1e-6 * g.b_ug[j].iter().map(|x| x * x).sum::<f64>().sqrt(),
                    g.n_e[j],
                    &opts.electrons,
                )
            })
            .collect();
        let radio = maps::project_emissivity(&g, &geom, &sync);
        write_fits(&dir.join("radio_1p4ghz_z.fits"), &radio, z, "erg/s/cm^2/Hz", "synchrotron 1.4 GHz (4pi)", lk)?;
        log_png(
            &dir.join("radio_1p4ghz_z.png"),
            &radio,
            lk,
            &format!("{name}: synchrotron 1.4 GHz"),
            "erg/s/cm^2/Hz",
            vec![Overlay::Contour(mask, RGBColor(255, 255, 255))],
        )?;
    }
    write(&dir.join("summary.json"), serde_json::to_string_pretty(&s)?.as_bytes())?;
    Ok((s, res, hcsv))
}

/// Thermal vs non-thermal luminosities of the gas within `radius` of `centre` (M-19; the analysis
/// uses the radius of the 90% X-ray area).
pub fn emission_check(g: &GasPhysics, centre: [f64; 3], radius: f64, z: f64, e: &Electrons) -> Value {
    let l3 = (g.length_kpc * cgs::KPC).powi(3);
    let (mut sync, mut ic_hard, mut th_hard, mut ic_soft, mut th_soft) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for j in 0..g.pos.len() {
        let r2: f64 = (0..3).map(|c| (g.pos[j][c] - centre[c]).powi(2)).sum();
        if r2 >= radius * radius {
            continue;
        }
        let v = g.vol[j] * l3;
        let b = 1e-6 * g.b_ug[j].iter().map(|x| x * x).sum::<f64>().sqrt();
        sync += v * emission::synchrotron_emissivity(1.4e9, b, g.n_e[j], e);
        ic_hard += v * emission::inverse_compton_band(20.0 * KEV, 80.0 * KEV, z, g.n_e[j], e);
        th_hard += v * emission::bremsstrahlung_band(20.0 * KEV, 80.0 * KEV, g.n_e[j], g.rho_cgs[j], g.temp[j]);
        ic_soft += v * emission::inverse_compton_band(0.1 * KEV, 2.4 * KEV, z, g.n_e[j], e);
        th_soft += v * emission::bremsstrahlung_band(0.1 * KEV, 2.4 * KEV, g.n_e[j], g.rho_cgs[j], g.temp[j]);
    }
    json!({
        "electrons": e,
        "l_sync_1p4ghz_erg_s_hz": sync,
        "l_ic_20_80kev_erg_s": ic_hard, "l_thermal_20_80kev_erg_s": th_hard,
        "l_ic_0p1_2p4kev_erg_s": ic_soft, "l_thermal_0p1_2p4kev_erg_s": th_soft,
        "ratio_ic_over_thermal_20_80kev": if th_hard > 0.0 { ic_hard / th_hard } else { f64::NAN },
        "ratio_ic_over_thermal_0p1_2p4kev": if th_soft > 0.0 { ic_soft / th_soft } else { f64::NAN },
    })
}

/// `frozenflux rm`: one RM map as FITS (+ PNG beside it with the same stem). Centre defaults to
/// the main halo, width to 4 R200. Refuses snapshots without a magnetic field.
pub fn rm_command(
    snapshot: &Path,
    axis: &str,
    center: Option<&str>,
    width: Option<f64>,
    pixels: usize,
    out: &Path,
) -> Result<Value> {
    let axis = parse_axis(axis)?;
    if pixels == 0 {
        bail!("--pixels must be at least 1");
    }
    if snapshot.exists() && !crate::io::snapshot::has_magnetic_field(snapshot) {
        bail!("{}: the snapshot has no PartType0/MagneticField; a rotation-measure map needs B (use `frozenflux analyse` for density and X-ray maps)", snapshot.display());
    }
    let (p, meta, _) = read(snapshot)?;
    let u = meta.units;
    let lk = u.length_cm / cgs::KPC;
    let (centre, r200) = match center {
        Some(c) => {
            let c = parse_center(c)?;
            ([c[0] / lk, c[1] / lk, c[2] / lk], 0.0)
        }
        None => {
            let h = snapshot_halos(&p, &meta, 0.2);
            let h0 = h.first().ok_or_else(|| {
                anyhow::anyhow!("{}: no halo found to centre on; give --center X,Y,Z", snapshot.display())
            })?;
            (h0.centre, h0.r200)
        }
    };
    let width = match width {
        Some(w) if w > 0.0 && w.is_finite() => w / lk,
        Some(w) => bail!("--width {w}: must be finite and > 0 (physical kpc)"),
        None if r200 > 0.0 => 4.0 * r200,
        None => bail!("--width is needed when --center is given"),
    };
    let g = gas_physics(&p, &u, 0.76, 5.0 / 3.0);
    let geom = MapGeometry::new(axis, centre, width, pixels);
    let rm = maps::rotation_measure(&g, &geom);
    if rm.data.iter().all(|v| *v == 0.0) {
        bail!(
            "the map region (centre {:?} kpc, width {} kpc) contains no magnetised gas; nothing to show",
            [centre[0] * lk, centre[1] * lk, centre[2] * lk],
            width * lk
        );
    }
    write_fits(out, &rm, meta.redshift, "rad/m^2", "rotation measure", lk)?;
    let xray = maps::xray_surface_brightness(&g, &geom);
    let (mask, _) = maps::luminosity_region(&xray, 0.9);
    let sigma = maps::surface_density(&g, &geom);
    let png = out.with_extension("png");
    rm_png(
        &png,
        &rm,
        Some(&sigma),
        Some(&mask),
        lk,
        Some(halos::abell_radius_kpc(meta.hubble)),
        &format!("RM along {}", axis_name(axis)),
    )?;
    Ok(
        json!({"fits": out.display().to_string(), "png": png.display().to_string(), "rms_rm_in_xray_90": maps::rms_in(&rm, &mask), "max_abs_rm": rm.data.iter().map(|v| v.abs()).fold(0.0, f64::max)}),
    )
}
