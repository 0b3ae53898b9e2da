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
use crate::config::{parse_axis_name, BeamShape, MapWidth};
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

/// Default map side in units of R200 of the framing halo (`analysis.map_width = "1.2 r200"`):
/// the paper's Fig. 4 shows ~3 Mpc of a 10¹⁵ M☉ cluster (R200 ≈ 2.6 Mpc at H0 = 50), "the
/// virial radius outside the box".
pub const DEFAULT_WIDTH_R200: f64 = 1.2;

/// Options of the analysis (CLI / `[analysis]` defaults). Lengths are physical kpc.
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
    /// Map width in physical kpc; overrides `framing` when given.
    pub width: Option<f64>,
    /// How the map width follows the object when `width` is `None`.
    pub framing: MapWidth,
    /// Map centre in physical kpc (`None`: the centre of halo `halo`).
    pub centre: Option<[f64; 3]>,
    /// Index of the halo (0 = most massive) whose centre and R200 frame the maps.
    pub halo: usize,
    /// Lines of sight of the projected maps (0, 1, 2 = x, y, z); contains `axis`.
    pub axes: Vec<usize>,
    /// Line of sight of the beams, RM profile, slice, radio map and PNGs.
    pub axis: usize,
    /// Re-read snapshots at z > 0 as z = 0 ([`as_z0`]).
    pub as_z0: bool,
    /// Telescope beam (physical kpc).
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
    /// Grid points per side of the cube 2 R200 on which Table 1's ∇·B is taken.
    pub divb_grid: usize,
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
            framing: MapWidth::R200(DEFAULT_WIDTH_R200),
            centre: None,
            halo: 0,
            axes: vec![0, 1, 2],
            axis: 2,
            as_z0: false,
            beam: Beam::Gaussian { fwhm: 10.0 },
            thresholds: vec![1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0],
            observed: Observation::Clarke2001,
            per_bin: 15,
            electrons: Electrons::default(),
            seed: 1999,
            max_boundary_frac: crate::config::AnalysisConfig::default().max_boundary_frac,
            divb_grid: crate::config::AnalysisConfig::default().divb_grid,
        }
    }
}

impl AnalyseOptions {
    /// Options from the `[analysis]` section (seed from `[run]`, γ and thresholds at their
    /// defaults). The keys were range-checked by `Config::check`; a hand-built invalid
    /// configuration is an error naming its key.
    pub fn from_config(cfg: &crate::config::Config) -> Result<Self> {
        let c = &cfg.analysis;
        let axis_of = |key: &str, s: &str| parse_axis_name(s).map_err(|e| anyhow::anyhow!("analysis.{key}: {e}"));
        let mut axes = c.axes.iter().map(|s| axis_of("axes", s)).collect::<Result<Vec<_>>>()?;
        let axis = axis_of("axis", &c.axis)?;
        if !axes.contains(&axis) {
            axes.push(axis);
        }
        let centre = match c.centre_kpc.as_slice() {
            [] => None,
            &[x, y, z] => Some([x, y, z]),
            v => bail!("analysis.centre_kpc = {v:?}: must be empty or three numbers [x, y, z] (physical kpc)"),
        };
        let framing = MapWidth::parse(&c.map_width).map_err(|e| anyhow::anyhow!("analysis.map_width = {e}"))?;
        let beam = match c.beam {
            BeamShape::Gaussian => Beam::Gaussian { fwhm: c.beam_fwhm_kpc },
            BeamShape::Tophat => Beam::TopHat { diameter: c.beam_fwhm_kpc },
        };
        Ok(Self {
            pixels: c.pixels,
            n_beams: c.n_beams,
            hydrogen_fraction: c.hydrogen_fraction,
            fof_b: c.fof_linking_length,
            framing,
            centre,
            halo: c.halo,
            axes,
            axis,
            as_z0: c.as_z0,
            beam,
            per_bin: c.profile_bin_size,
            electrons: Electrons { fraction: c.relativistic_fraction, ..Electrons::default() },
            seed: cfg.run.seed,
            max_boundary_frac: c.max_boundary_frac,
            divb_grid: c.divb_grid,
            ..Self::default()
        })
    }
}

/// The paper's re-reading of an output at redshift z > 0 as the present epoch (section 3):
/// "we then have to use H(z) instead of H0, and the normalisation is reduced by (1+z)⁻¹".
///
/// The particles (physical kpc, M☉, km/s, µG) are unchanged; what changes is the cosmology
/// the analysis reads them with: redshift 0 (a = 1), hubble → hubble·E(z) (so every h-scaled
/// length such as the Abell radius 1.5 h⁻¹ Mpc shrinks by E(z)), Ω_m → Ω_m(z) =
/// Ω_m(1+z)³/E², Ω_Λ → Ω_Λ/E² (both unchanged in EdS), the box side re-expressed in the new
/// h-units, and the CMB of the inverse-Compton check at z = 0. ρ_crit, hence R200 and M200,
/// stays what it was (3H(z)²/8πG). The linear normalisation of the model is D(z)/D(0) of the
/// original one ((1+z)⁻¹ in EdS); it is reported (with σ8 when the snapshot carries its
/// parameter file), since it labels the model the snapshot now stands for.
pub fn as_z0(meta: &SnapshotMeta) -> Result<(SnapshotMeta, Value)> {
    if !meta.cosmological {
        bail!("analysis.as_z0 (--as-z0): the snapshot is not cosmological; there is no redshift to re-read as z = 0");
    }
    let z = meta.redshift;
    if !(z > 0.0 && z.is_finite()) {
        bail!("analysis.as_z0 (--as-z0): the snapshot is at z = {z}; re-reading as z = 0 needs z > 0");
    }
    let e = halos::e_of_z(z, meta.omega_m, meta.omega_lambda);
    let a = meta.scale_factor();
    let norm = crate::cosmology::Cosmology::new(meta.omega_m, meta.omega_lambda, meta.hubble)?.growth(a);
    let mut m = meta.clone();
    m.hubble = meta.hubble * e;
    m.omega_m = meta.omega_m * (1.0 + z).powi(3) / (e * e);
    m.omega_lambda = meta.omega_lambda / (e * e);
    m.redshift = 0.0;
    m.time = 1.0;
    m.box_size = meta.box_size * a / meta.hubble * m.hubble;
    let sigma8 = crate::config::Config::from_str_with(&meta.params, "snapshot parameters", &[])
        .ok()
        .filter(|_| !meta.params.trim().is_empty())
        .map(|c| c.cosmology.sigma8);
    let info = json!({
        "redshift_read": z, "hubble_read": meta.hubble, "omega_m_read": meta.omega_m,
        "omega_lambda_read": meta.omega_lambda,
        "hubble_as_z0": m.hubble, "omega_m_as_z0": m.omega_m, "omega_lambda_as_z0": m.omega_lambda,
        "normalisation_factor_D_z_over_D_0": norm,
        "sigma8_read": sigma8, "sigma8_as_z0": sigma8.map(|s| s * norm),
    });
    Ok((m, info))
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
    stored_halos(p.into(), meta, b)
}

/// [`snapshot_halos`] of a snapshot's particles with their positions given apart (a run's
/// output, before it is written).
pub fn stored_halos(s: crate::io::Stored, meta: &SnapshotMeta, b: f64) -> Vec<Halo> {
    let p = s.p;
    let hi_res = p.count(Kind::Gas) + p.count(Kind::DarkMatter);
    let all = s.positions();
    let pos = &all[..hi_res];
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
    halos::find_halos(&all, &p.mass, hi_res, link, if l > 0.0 { Some(l) } else { None }, rho_crit(meta), 11)
}

/// Read a snapshot; also whether it carries a magnetic field. Gas without density or smoothing
/// length gets them from an SPH density pass; a snapshot without gas is returned as it is.
pub fn read(path: &Path) -> Result<(Particles, SnapshotMeta, bool)> {
    let (mut p, meta) = crate::io::read_any(path).with_context(|| format!("reading {}", path.display()))?;
    let has_b = crate::io::snapshot::has_magnetic_field(path);
    if p.n_gas() == 0 {
        return Ok((p, meta, has_b));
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

/// Title of an RM map with the key to its contours (printed under the map).
fn rm_title(head: &str, abell_kpc: f64) -> String {
    format!(
        "{head}\ngrey: projected gas density at 3, 10, 30% of its peak; green: half the central density;\n\
         black: 90% of the X-ray luminosity; dotted circle: Abell radius ({abell_kpc:.0} kpc)"
    )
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

/// Line colours of the cross-snapshot figures, cycled over the snapshots.
const SNAPSHOT_COLOURS: [RGBColor; 5] =
    [RGBColor(0, 0, 0), RGBColor(200, 30, 30), RGBColor(30, 30, 200), RGBColor(0, 140, 0), RGBColor(160, 0, 160)];

/// Run the whole analysis on `snapshots`, writing into `out`; returns the summary.
pub fn analyse(snapshots: &[PathBuf], out: &Path, opts: &AnalyseOptions) -> Result<Value> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let observed = load_observed(&opts.observed)?;
    let all = analyse_each(snapshots, out, opts, observed.as_ref())?;
    if snapshots.len() > 1 {
        write(&out.join("halos.csv"), all.halos_csv.as_bytes())?;
    }
    let results = &all.results;
    let mut summary = json!({ "snapshots": all.summaries });
    fig5_excursion(out, results, opts)?;
    summary["ks_between_snapshots"] = ks_between_snapshots(results);
    fig6_cumulative(out, results, observed.as_ref())?;
    fig7_rm_vs_kpc(out, results)?;
    if let Some(o) = &observed {
        summary["observed"] = fig8_profile(out, results, o, opts)?;
    }
    if let (Some(first), Some(last)) = (&all.first, &all.last) {
        let (key, value) = fig2_growth(out, first, last, opts)?;
        if let Some(key) = key {
            summary[key] = value;
        }
    }
    write(&out.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    Ok(summary)
}

/// The observed RM sample the options compare with: a CSV file, the built-in Clarke et al.
/// (2001) table, or none.
fn load_observed(which: &Observation) -> Result<Option<Observed>> {
    Ok(match which {
        Observation::File(p) => Some(read_observed(p)?),
        Observation::Clarke2001 => Some(observed_from(observe::parse_rm_csv(
            CLARKE_2001_CSV,
            "clarke2001_cluster_rms.csv (built in)",
            &["rm_rad_m2", "r_over_abell_h50"],
        )?)),
        Observation::None => None,
    })
}

/// A snapshot as written (not re-read at z = 0): its particles, scale factor and time, for the
/// growth figure.
struct Written {
    p: Particles,
    a: f64,
    time: f64,
}

/// What the per-snapshot analyses hand to the cross-snapshot figures and the summary.
struct PerSnapshot {
    /// Each snapshot's summary.
    summaries: Vec<Value>,
    /// Each snapshot's results for the figures.
    results: Vec<SnapResult>,
    /// The halo catalogues of all snapshots, with a `snapshot` column.
    halos_csv: String,
    /// The first snapshot and (when there are several) the last.
    first: Option<Written>,
    last: Option<Written>,
}

/// Analyse every snapshot into its own folder (`out` itself for a single one), collecting what
/// the cross-snapshot products need.
fn analyse_each(
    snapshots: &[PathBuf],
    out: &Path,
    opts: &AnalyseOptions,
    observed: Option<&Observed>,
) -> Result<PerSnapshot> {
    let mut all = PerSnapshot {
        summaries: Vec::new(),
        results: Vec::new(),
        halos_csv: format!("{},snapshot\n", halos::HALOS_CSV_HEADER),
        first: None,
        last: None,
    };
    let names = snapshot_labels(snapshots);
    for (path, stem) in snapshots.iter().zip(names) {
        let dir = if snapshots.len() == 1 { out.to_path_buf() } else { out.join(&stem) };
        std::fs::create_dir_all(&dir)?;
        let (summary, res, hcsv, written) = analyse_file(path, &dir, &stem, opts, observed)?;
        for line in hcsv.lines().skip(1) {
            all.halos_csv.push_str(&format!("{line},{stem}\n"));
        }
        all.summaries.push(summary);
        all.results.push(res);
        if all.first.is_none() {
            all.first = Some(written);
        } else {
            all.last = Some(written);
        }
    }
    Ok(all)
}

/// Read one snapshot (re-read at z = 0 under `as_z0`, which its summary then records) and
/// analyse it into `dir`; also returns the snapshot as written, since the growth figure
/// compares the snapshots as written (also under `--as-z0`).
fn analyse_file(
    path: &Path,
    dir: &Path,
    stem: &str,
    opts: &AnalyseOptions,
    observed: Option<&Observed>,
) -> Result<(Value, SnapResult, String, Written)> {
    let (p, meta_read, has_b) = read(path)?;
    let (meta, reread) = match opts.as_z0 {
        true => {
            let (m, info) = as_z0(&meta_read).with_context(|| path.display().to_string())?;
            (m, Some(info))
        }
        false => (meta_read.clone(), None),
    };
    let (mut summary, res, hcsv) = analyse_snapshot(&p, &meta, has_b, dir, stem, opts, observed)?;
    if let Some(info) = reread {
        summary["as_z0"] = info;
        write(&dir.join("summary.json"), serde_json::to_string_pretty(&summary)?.as_bytes())?;
    }
    let written = Written { p, a: meta_read.scale_factor(), time: meta_read.time };
    Ok((summary, res, hcsv, written))
}

/// Line style of snapshot `k` in the cross-snapshot figures (alternating solid and dashed).
fn snapshot_style(k: usize) -> Style {
    if k.is_multiple_of(2) {
        Style::Line
    } else {
        Style::Dashed
    }
}

/// Fig. 5: the excursion sets (area fraction above each |RM| threshold) of every snapshot,
/// when any snapshot has them.
fn fig5_excursion(out: &Path, results: &[SnapResult], opts: &AnalyseOptions) -> Result<()> {
    if !results.iter().any(|r| !r.fractions.is_empty()) {
        return Ok(());
    }
    let cols = SNAPSHOT_COLOURS;
    let series = results
        .iter()
        .enumerate()
        .map(|(k, r)| Series {
            label: r.name.clone(),
            points: opts.thresholds.iter().cloned().zip(r.fractions.iter().cloned()).collect(),
            color: cols[k % cols.len()],
            style: snapshot_style(k),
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
    plot::line_png(&out.join("fig5_excursion.png"), &lp).map_err(anyhow::Error::msg)
}

/// Fig. 6's statistics: the two-sample KS test of the beam RMs of every pair of snapshots.
fn ks_between_snapshots(results: &[SnapResult]) -> Value {
    let mut ks = Vec::new();
    for i in 0..results.len() {
        for j in i + 1..results.len() {
            if let Some(r) = stats::ks_2samp(&results[i].beams, &results[j].beams) {
                ks.push(json!({"a": results[i].name, "b": results[j].name, "D": r.d, "p": r.p, "exact": r.exact}));
            }
        }
    }
    json!(ks)
}

/// The empirical cumulative distribution of `values` (sorted in place) as plot points.
fn cumulative_points(values: &mut [f64]) -> Vec<(f64, f64)> {
    values.sort_by(f64::total_cmp);
    let n = values.len() as f64;
    values.iter().enumerate().map(|(i, v)| (*v, (i + 1) as f64 / n)).collect()
}

/// Fig. 6: cumulative distributions of the beam RMs of every snapshot, and of the observed RMs
/// inside one Abell radius (raw and control-corrected).
fn fig6_cumulative(out: &Path, results: &[SnapResult], observed: Option<&Observed>) -> Result<()> {
    let cols = SNAPSHOT_COLOURS;
    let mut cum_series = Vec::new();
    for (k, r) in results.iter().enumerate() {
        if r.beams.is_empty() {
            continue;
        }
        cum_series.push(Series {
            label: r.name.clone(),
            points: cumulative_points(&mut r.beams.clone()),
            color: cols[k % cols.len()],
            style: snapshot_style(k),
        });
    }
    if let Some(o) = observed {
        let (corr, _) = observe::control_corrected(&o.rm, &o.r_abell, &o.cluster, 1.0);
        for (lab, vals, col) in [
            ("observed r<1 A", &o.rm, RGBColor(230, 120, 0)),
            ("observed, control-corrected", &corr, RGBColor(160, 0, 160)),
        ] {
            let mut s: Vec<f64> = vals.iter().zip(&o.r_abell).filter(|(_, r)| **r < 1.0).map(|(v, _)| *v).collect();
            cum_series.push(Series {
                label: lab.into(),
                points: cumulative_points(&mut s),
                color: col,
                style: Style::Points,
            });
        }
    }
    if cum_series.is_empty() {
        return Ok(());
    }
    let lp = LinePlot {
        title: "Cumulative RM distribution of beams".into(),
        xlabel: "RM [rad/m^2]".into(),
        ylabel: "N(<RM)/N".into(),
        logx: false,
        logy: false,
        series: cum_series,
    };
    plot::line_png(&out.join("fig6_cumulative_rm.png"), &lp).map_err(anyhow::Error::msg)
}

/// Fig. 7: |RM| against projected radius in kpc — Coma (built-in RMTable sample) and the
/// simulated radial beams; drawn only when some snapshot has radial beams.
fn fig7_rm_vs_kpc(out: &Path, results: &[SnapResult]) -> Result<()> {
    let cols = SNAPSHOT_COLOURS;
    let coma =
        observe::parse_rm_csv(COMA_CSV, "coma_a1656_rmtable_rms.csv (built in)", &["rm_rad_m2", "r_kpc_h50_eds"])?;
    let mut series = vec![Series {
        label: "Coma (RMTable), H0=50".into(),
        points: coma.col("r_kpc_h50_eds").iter().cloned().zip(coma.col("rm_rad_m2").iter().map(|v| v.abs())).collect(),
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
    if series.len() <= 1 {
        return Ok(());
    }
    let lp = LinePlot {
        title: "|RM| vs projected radius: simulated beams and Coma".into(),
        xlabel: "r [kpc]".into(),
        ylabel: "|RM| [rad/m^2]".into(),
        logx: true,
        logy: true,
        series,
    };
    plot::line_png(&out.join("fig7_rm_vs_r_kpc.png"), &lp).map_err(anyhow::Error::msg)
}

/// One `fig8_profile.csv` row per radial bin of `profile`, labelled `sample`.
fn profile_rows(csv: &mut String, sample: &str, profile: &[observe::ProfileBin]) {
    for b in profile {
        csv.push_str(&format!(
            "{sample},{},{},{},{},{},{},{},{}\n",
            b.r_min, b.r_max, b.r_median, b.n, b.mean, b.median, b.p25, b.p75
        ));
    }
}

/// Fig. 8's observed series: every measured |RM|, and the median and 25/75 percentiles of the
/// radial profile `prof`.
fn observed_profile_series(o: &Observed, prof: &[observe::ProfileBin]) -> Vec<Series> {
    let black = RGBColor(0, 0, 0);
    let along =
        |f: fn(&observe::ProfileBin) -> f64| -> Vec<(f64, f64)> { prof.iter().map(|b| (b.r_median, f(b))).collect() };
    vec![
        Series {
            label: "observed |RM|".into(),
            points: o.r_abell.iter().cloned().zip(o.rm.iter().map(|v| v.abs())).collect(),
            color: RGBColor(100, 100, 100),
            style: Style::Points,
        },
        Series { label: "observed median".into(), points: along(|b| b.median), color: black, style: Style::Line },
        Series { label: "25/75 percentiles".into(), points: along(|b| b.p25), color: black, style: Style::Dashed },
        Series { label: "".into(), points: along(|b| b.p75), color: black, style: Style::Dashed },
    ]
}

/// Fig. 8: the observed cluster sample's radial |RM| profile (raw and control-corrected)
/// against the simulated medians, as CSV and PNG; returns the summary's `observed` entry.
fn fig8_profile(out: &Path, results: &[SnapResult], o: &Observed, opts: &AnalyseOptions) -> Result<Value> {
    let cols = SNAPSHOT_COLOURS;
    let prof = observe::radial_profile(&o.r_abell, &o.rm, opts.per_bin);
    let (corr, offsets) = observe::control_corrected(&o.rm, &o.r_abell, &o.cluster, 1.0);
    let prof_c = observe::radial_profile(&o.r_abell, &corr, opts.per_bin);
    let mut csv = String::from("sample,r_min,r_max,r_median,n,mean,median,p25,p75\n");
    profile_rows(&mut csv, "observed", &prof);
    profile_rows(&mut csv, "observed_control_corrected", &prof_c);
    let mut series = observed_profile_series(o, &prof);
    for (k, r) in results.iter().enumerate() {
        if r.radial_beams.is_empty() {
            continue;
        }
        let (rr, vv): (Vec<f64>, Vec<f64>) = r.radial_beams.iter().cloned().unzip();
        let sp = observe::radial_profile(&rr, &vv, opts.per_bin.max(rr.len() / 20));
        profile_rows(&mut csv, &format!("sim_{}", r.name), &sp);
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
    Ok(json!({
        "file": match &opts.observed { Observation::File(p) => p.display().to_string(), _ => "data/faraday/clarke2001_cluster_rms.csv".into() },
        "n": o.rm.len(),
        "profile": prof,
        "profile_control_corrected": prof_c,
        "control_offsets_rad_m2": offsets,
    }))
}

/// Fig. 2: growth of |B| against density between the first and last snapshot, when they are
/// two times of one run. Returns the summary key (`growth` or `growth_skipped`; none when no
/// gas particle with a field matches) and its value.
fn fig2_growth(
    out: &Path,
    first: &Written,
    last: &Written,
    opts: &AnalyseOptions,
) -> Result<(Option<&'static str>, Value)> {
    let (t0, t1) = (first.time, last.time);
    if t1 <= t0 {
        log::info!("field growth skipped: the last snapshot is not later than the first (time {t1} vs {t0})");
        return Ok((Some("growth_skipped"), json!("the snapshots are not successive times of one run")));
    }
    let g = growth::field_growth(&first.p, first.a, &last.p, last.a, opts.gamma);
    if g.density_ratio.is_empty() {
        log::warn!("field growth: no gas particle with a field matched by id between first and last snapshot");
        return Ok((None, Value::Null));
    }
    let slope = growth::growth_slope(&g);
    growth_png(&out.join("fig2_growth.png"), &g)?;
    let mut csv = String::from("density_ratio,field_ratio,alfven_over_sound\n");
    for k in 0..g.density_ratio.len() {
        csv.push_str(&format!("{},{},{}\n", g.density_ratio[k], g.field_ratio[k], g.alfven_over_sound[k]));
    }
    write(&out.join("growth.csv"), csv.as_bytes())?;
    let va: Vec<f64> = g.alfven_over_sound.iter().cloned().filter(|v| v.is_finite()).collect();
    Ok((
        Some("growth"),
        json!({
            "n_matched": g.density_ratio.len(),
            "slope_dlnB_dlnrho": slope,
            "alfven_over_sound_median": stats::percentile(&va, 50.0),
            "alfven_over_sound_p90": stats::percentile(&va, 90.0),
            "medians": growth::growth_summary(&g),
        }),
    ))
}

/// Fig. 2's image: the 2-D histogram of |B|/|B_init| against ρ/ρ_init with the isotropic
/// compression line (ρ/ρ0)^(2/3) across the density range.
fn growth_png(path: &Path, g: &growth::Growth) -> Result<()> {
    let (lo, hi) = g.density_ratio.iter().fold((f64::INFINITY, 0.0f64), |a, &d| (a.0.min(d), a.1.max(d)));
    let line = Series {
        label: "(ρ/ρ0)^(2/3)".into(),
        points: (0..=50).map(|k| lo * (hi / lo).powf(k as f64 / 50.0)).map(|d| (d, d.powf(2.0 / 3.0))).collect(),
        color: RGBColor(0, 200, 255),
        style: Style::Line,
    };
    plot::hist2d_png(
        path,
        "|B|/|B_init| vs ρ/ρ_init (comoving)",
        ("ρ/ρ_init", "|B|/|B_init|"),
        &g.density_ratio,
        &g.field_ratio,
        &[line],
    )
    .map_err(anyhow::Error::msg)
}

/// One label per snapshot for its output folder and legends: the file stem, or, when stems
/// repeat (the same output of two runs, e.g. homogeneous vs chaotic), `parent_stem`, made
/// unique with an index if that still repeats.
fn snapshot_labels(snapshots: &[PathBuf]) -> Vec<String> {
    let stem = |p: &PathBuf| p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "snap".into());
    let stems: Vec<String> = snapshots.iter().map(stem).collect();
    let unique = |v: &[String]| v.iter().collect::<std::collections::HashSet<_>>().len() == v.len();
    if unique(&stems) {
        return stems;
    }
    let parent = |p: &PathBuf| {
        let abs = p.canonicalize().unwrap_or_else(|_| p.clone());
        abs.parent().and_then(|d| d.file_name()).map(|s| s.to_string_lossy().into_owned()).unwrap_or_default()
    };
    let long: Vec<String> = snapshots.iter().zip(&stems).map(|(p, s)| format!("{}_{s}", parent(p))).collect();
    if unique(&long) {
        return long;
    }
    long.iter().enumerate().map(|(k, s)| format!("{k}_{s}")).collect()
}

/// What every product of one snapshot needs: where to write, names, unit conversions, options.
struct Ctx<'a> {
    dir: &'a Path,
    name: &'a str,
    /// Redshift the snapshot is read at.
    z: f64,
    /// One code length in kpc.
    lk: f64,
    /// One code mass in M☉.
    msun: f64,
    /// Abell radius of the snapshot's cosmology [kpc].
    abell_kpc: f64,
    opts: &'a AnalyseOptions,
}

/// Where the maps look: centre and side (code units), the R200 of the framing halo (0: none),
/// and how the side was chosen.
struct Frame {
    centre: [f64; 3],
    width: f64,
    r200: f64,
    rule: String,
}

/// The map frame from the options: an explicit centre or the chosen halo's (else the densest
/// gas particle), an explicit width or the framing rule (R200 of that halo, Abell radii, kpc).
/// Without a halo containing dark matter, an R200 rule falls back to one Abell radius (the
/// paper's ~3 Mpc at H0 = 50).
fn map_frame(p: &Particles, hal: &[Halo], c: &Ctx) -> Result<Frame> {
    let (o, lk) = (c.opts, c.lk);
    let halo = hal.get(o.halo);
    if halo.is_none() && o.halo > 0 {
        bail!(
            "{}: analysis.halo = {}: the catalogue has {} halo(s); allowed: 0..={}",
            c.name,
            o.halo,
            hal.len(),
            hal.len().saturating_sub(1)
        );
    }
    // before clusters form (z > 2) a snapshot without a halo is expected: said, not warned
    let note = |msg: String| if c.z > 2.0 { log::info!("{msg}") } else { log::warn!("{msg}") };
    let centre = match (o.centre, halo) {
        (Some(x), _) => [x[0] / lk, x[1] / lk, x[2] / lk],
        (None, Some(h)) => h.centre,
        (None, None) if p.n_gas() > 0 => {
            note(format!(
                "{}: no halo found (no FOF group with an SO radius); maps centred on the densest gas particle",
                c.name
            ));
            let k = (0..p.n_gas()).max_by(|&a, &b| p.gas.rho[a].total_cmp(&p.gas.rho[b])).unwrap_or(0);
            p.pos[k]
        }
        (None, None) => {
            note(format!("{}: no halo found and no gas; maps centred on the centre of mass", c.name));
            centre_of_mass(p)
        }
    };
    // R200 frames an object with dark matter; a gas-only one (a toy cluster) has no virial R200
    let r200 = if p.count(Kind::DarkMatter) > 0 { halo.map_or(0.0, |h| h.r200) } else { 0.0 };
    let abell = |f: f64| (f * c.abell_kpc / lk, format!("{f} Abell radii ({:.0} kpc each)", c.abell_kpc));
    let (width, rule) = match (o.width, o.framing) {
        (Some(w), _) | (None, MapWidth::Kpc(w)) => (w / lk, format!("{w} kpc")),
        (None, MapWidth::R200(f)) if r200 > 0.0 => (f * r200, format!("{f} R200 ({:.0} kpc)", r200 * lk)),
        (None, MapWidth::R200(_)) => {
            note(format!("{}: no halo with dark matter, so no R200 to frame the maps; using one Abell radius", c.name));
            abell(1.0)
        }
        (None, MapWidth::Abell(f)) => abell(f),
    };
    if !positive(width) {
        bail!("{}: map width {} kpc: must be finite and > 0 (analysis.map_width / --width)", c.name, width * lk);
    }
    Ok(Frame { centre, width, r200, rule })
}

/// Mass-weighted mean position of all particles.
fn centre_of_mass(p: &Particles) -> [f64; 3] {
    let m: f64 = p.mass.iter().sum();
    let mut c = [0.0; 3];
    for (x, mi) in p.pos.iter().zip(&p.mass) {
        for k in 0..3 {
            c[k] += mi * x[k] / m;
        }
    }
    c
}

/// Projected dark-matter surface density along the primary axis (FITS + PNG), high-resolution
/// dark matter only (boundary particles are a tidal stand-in, not the object).
fn dm_map(p: &Particles, geom: MapGeometry, c: &Ctx) -> Result<()> {
    let idx: Vec<usize> = p.range(Kind::DarkMatter).collect();
    if idx.len() < 2 {
        return Ok(());
    }
    let pos: Vec<[f64; 3]> = idx.iter().map(|&i| p.pos[i]).collect();
    let mass: Vec<f64> = idx.iter().map(|&i| p.mass[i]).collect();
    let h = super::dm::smoothing_lengths(&pos, super::dm::N_NGB);
    let m = super::projection::project(&geom, &pos, &h, &mass);
    let cgs = Map { geom, data: m.data.iter().map(|v| v * c.msun / (c.lk * c.lk)).collect() };
    let an = axis_name(geom.axis);
    let unit = "Msun/kpc^2";
    write_fits(&c.dir.join(format!("dm_sigma_{an}.fits")), &cgs, c.z, unit, "dark-matter surface density", c.lk)?;
    let title = format!("{}: dark-matter surface density along {an}", c.name);
    log_png(&c.dir.join(format!("dm_sigma_{an}.png")), &cgs, c.lk, &title, unit, vec![])
}

/// The maps of one line of sight (and what the snapshot summary and the primary-axis products
/// need from them).
struct AxisMaps {
    summary: Value,
    fractions: Vec<f64>,
    xray_mask: Vec<bool>,
    xray_area_kpc2: f64,
    sigma: Map,
    rm: Option<Map>,
}

/// Σ, X-ray and emission-measure FITS (and RM when `has_b`) along `geom.axis`; the PNGs of the
/// primary axis.
fn axis_maps(g: &GasPhysics, geom: MapGeometry, c: &Ctx, has_b: bool, primary: bool) -> Result<AxisMaps> {
    let (dir, name, z, lk, msun) = (c.dir, c.name, c.z, c.lk, c.msun);
    let an = axis_name(geom.axis);
    let sigma = maps::surface_density(g, &geom);
    let xray = maps::xray_surface_brightness(g, &geom);
    let em = maps::emission_measure(g, &geom);
    let (mask, level) = maps::luminosity_region(&xray, 0.9);
    let area = maps::mask_area(&xray, &mask) * lk * lk;
    let sig_cgs = Map { geom, data: sigma.data.iter().map(|v| v * msun / (lk * lk)).collect() };
    write_fits(&dir.join(format!("sigma_{an}.fits")), &sig_cgs, z, "Msun/kpc^2", "surface density", lk)?;
    write_fits(&dir.join(format!("xray_{an}.fits")), &xray, z, "erg/s/cm^2", "bolometric bremsstrahlung", lk)?;
    write_fits(&dir.join(format!("em_{an}.fits")), &em, z, "cm^-6 kpc", "emission measure", lk)?;
    if primary {
        let white = Overlay::Contour(mask.clone(), RGBColor(255, 255, 255));
        let title = format!("{name}: X-ray surface brightness along {an}, 90% contour");
        log_png(&dir.join(format!("xray_{an}.png")), &xray, lk, &title, "erg/s/cm^2", vec![white])?;
        let title = format!("{name}: gas surface density along {an}");
        log_png(&dir.join(format!("sigma_{an}.png")), &sig_cgs, lk, &title, "Msun/kpc^2", vec![])?;
    }
    let mut ax = json!({"axis": an, "xray_90_area_kpc2": area, "xray_90_level": level});
    let mut out = AxisMaps {
        summary: Value::Null,
        fractions: Vec::new(),
        xray_mask: mask,
        xray_area_kpc2: area,
        sigma,
        rm: None,
    };
    if has_b {
        let rm = maps::rotation_measure(g, &geom);
        write_fits(&dir.join(format!("rm_{an}.fits")), &rm, z, "rad/m^2", "rotation measure", lk)?;
        let title = rm_title(&format!("{name}: RM along {an}"), c.abell_kpc);
        rm_png(
            &dir.join(format!("rm_{an}.png")),
            &rm,
            Some(&out.sigma),
            Some(&out.xray_mask),
            lk,
            Some(c.abell_kpc),
            &title,
        )?;
        out.fractions = stats::excursion_fractions(&rm, &out.xray_mask, &c.opts.thresholds);
        let inside: Vec<f64> = rm.data.iter().zip(&out.xray_mask).filter(|(_, m)| **m).map(|(v, _)| *v).collect();
        let mean_in = if inside.is_empty() { 0.0 } else { inside.iter().sum::<f64>() / inside.len() as f64 };
        ax["rms_rm_in_xray_90"] = json!(maps::rms_in(&rm, &out.xray_mask));
        ax["mean_rm_in_xray_90"] = json!(mean_in);
        ax["max_abs_rm"] = json!(rm.data.iter().map(|v| v.abs()).fold(0.0, f64::max));
        ax["excursion_fractions"] = json!(out.fractions);
        out.rm = Some(rm);
    }
    out.summary = ax;
    Ok(out)
}

/// Volume-weighted mean n_e and rms |B| of the gas within `radius` of `centre`, and its
/// Alfvén-to-sound speed ratios (for eq. 15 and M-14).
fn core_means(g: &GasPhysics, centre: [f64; 3], radius: f64, opts: &AnalyseOptions) -> (f64, f64, Vec<f64>) {
    let (mut sv, mut sn, mut sb2) = (0.0, 0.0, 0.0);
    let mu = crate::units::mu_ionised(opts.hydrogen_fraction);
    let mut va_cs = Vec::new();
    for j in 0..g.pos.len() {
        let r2: f64 = (0..3).map(|c| (g.pos[j][c] - centre[c]).powi(2)).sum();
        if r2 < radius * radius {
            let (cs, va) = sound_and_alfven(g.temp[j], g.rho_cgs[j], g.b_ug[j], opts.gamma, mu);
            if cs > 0.0 {
                va_cs.push(va / cs);
            }
            sv += g.vol[j];
            sn += g.vol[j] * g.n_e[j];
            sb2 += g.vol[j] * g.b_ug[j].iter().map(|x| x * x).sum::<f64>();
        }
    }
    let (ne, b) = if sv > 0.0 { (sn / sv, (sb2 / sv).sqrt()) } else { (0.0, 0.0) };
    (ne, b, va_cs)
}

/// Analyse one snapshot (already in memory) into `dir`: halos.csv, FITS maps, PNGs, beams,
/// statistics and its summary.json. Returns the summary, what the cross-snapshot figures need,
/// and the halos.csv text. `has_b = false` skips everything that needs a magnetic field; a
/// snapshot without gas (N-body) gets its halo catalogue and summary only.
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
    let hal = snapshot_halos(p, meta, opts.fof_b);
    let hcsv = halos::halos_csv(&hal, lk, msun);
    write(&dir.join("halos.csv"), hcsv.as_bytes())?;
    let abell_kpc = halos::abell_radius_kpc(meta.hubble);
    let c = Ctx { dir, name, z: meta.redshift, lk, msun, abell_kpc, opts };
    let mut out = SnapOut {
        summary: halo_summary(p, meta, has_b, &hal, &c),
        res: SnapResult { name: name.into(), abell_kpc, ..Default::default() },
    };
    let frame = map_frame(p, &hal, &c)?;
    let centre = frame.centre;
    out.summary["map_centre_kpc"] = json!([centre[0] * lk, centre[1] * lk, centre[2] * lk]);
    out.summary["map_width_kpc"] = json!(frame.width * lk);
    out.summary["map_width_rule"] = json!(frame.rule);
    dm_map(p, MapGeometry::new(opts.axis, centre, frame.width, opts.pixels), &c)?;
    if p.n_gas() == 0 {
        log::warn!("{name}: no gas particles: halo catalogue and dark-matter map only (gas maps, RM, emission and the slice need gas)");
        out.summary["gas_products_skipped"] = json!("the snapshot has no gas particles");
    } else {
        let scene = GasScene { p, g: gas_physics(p, &u, opts.hydrogen_fraction, opts.gamma), units: u, frame };
        gas_products(&scene, &c, has_b, observed, &mut out)?;
    }
    write(&dir.join("summary.json"), serde_json::to_string_pretty(&out.summary)?.as_bytes())?;
    Ok((out.summary, out.res, hcsv))
}

/// What the analysis of one snapshot builds: its summary.json and the results the
/// cross-snapshot figures need.
struct SnapOut {
    summary: Value,
    res: SnapResult,
}

/// The gas of one snapshot and where the maps look, shared by all its gas products.
struct GasScene<'a> {
    p: &'a Particles,
    g: GasPhysics,
    units: crate::units::UnitSystem,
    frame: Frame,
}

/// The volume-weighted means of the core (inside the X-ray radius `r_avg`) for eq. (15).
struct CoreMeans {
    /// Averaging radius (code units).
    r_avg: f64,
    /// Mean n_e [cm⁻³].
    ne_bar: f64,
    /// rms |B| [μG].
    b_bar: f64,
}

/// The primary axis's RM map, its 90% X-ray mask and the excursion fractions averaged over
/// the axes: what the magnetic products start from.
struct FieldMaps {
    rm: Map,
    mask: Vec<bool>,
    fractions: Vec<f64>,
}

/// The snapshot summary's counts and halo catalogue, and the framing halo's mass, radius,
/// centre and boundary contamination (warned about when above `max_boundary_frac`).
fn halo_summary(p: &Particles, meta: &SnapshotMeta, has_b: bool, hal: &[Halo], c: &Ctx) -> Value {
    let (lk, msun, opts) = (c.lk, c.msun, c.opts);
    let contamination = halos::contamination_warning(hal, opts.max_boundary_frac, msun);
    if let Some(w) = &contamination {
        log::warn!("{}: {w}", c.name);
    }
    let mut s = json!({
        "snapshot": c.name,
        "redshift": c.z,
        "has_magnetic_field": has_b,
        "n_gas": p.n_gas(),
        "n_dark_matter": p.count(Kind::DarkMatter),
        "n_boundary": p.count(Kind::Boundary),
        "halos": hal.iter().map(|h| json!({
            "id": h.id, "centre_kpc": [h.centre[0]*lk, h.centre[1]*lk, h.centre[2]*lk],
            "r200_kpc": h.r200*lk, "m200_msun": h.m200*msun, "n_particles": h.n_particles,
            "m200_boundary_frac": h.boundary_frac})).collect::<Vec<_>>(),
        "abell_radius_kpc": c.abell_kpc,
        "rho_crit_code": rho_crit(meta),
    });
    if let Some(h) = hal.get(opts.halo) {
        s["framing_halo"] = json!(h.id);
        s["m200_msun"] = json!(h.m200 * msun);
        s["r200_kpc"] = json!(h.r200 * lk);
        s["centre_kpc"] = json!([h.centre[0] * lk, h.centre[1] * lk, h.centre[2] * lk]);
        s["m200_boundary_frac"] = json!(h.boundary_frac);
        s["contamination_warning"] = json!(contamination);
    }
    s
}

/// Everything made from the gas: the maps of every axis, the core means, and with a magnetic
/// field the RM products (else the summary says why they are missing).
fn gas_products(scene: &GasScene, c: &Ctx, has_b: bool, observed: Option<&Observed>, out: &mut SnapOut) -> Result<()> {
    let (fractions, pm) = all_axis_maps(scene, c, has_b, &mut out.summary)?;
    let core = core_summary(scene, &pm, c, &mut out.summary);
    match pm.rm {
        Some(rm) if has_b => {
            field_products(scene, c, FieldMaps { rm, mask: pm.xray_mask, fractions }, &core, observed, out)
        }
        _ => {
            log::warn!("{}: the snapshot has no MagneticField; RM maps, beams and RM statistics are skipped (density and X-ray maps were made)", c.name);
            out.summary["rm_skipped"] = json!("snapshot has no MagneticField");
            Ok(())
        }
    }
}

/// The maps of every line of sight in `analysis.axes` (recorded in the summary); returns the
/// excursion fractions averaged over the axes and the maps of the primary axis.
fn all_axis_maps(scene: &GasScene, c: &Ctx, has_b: bool, s: &mut Value) -> Result<(Vec<f64>, AxisMaps)> {
    let opts = c.opts;
    let mut fractions = vec![0.0; opts.thresholds.len()];
    let mut axes = Vec::new();
    let mut primary = None;
    for &axis in &opts.axes {
        let geom = MapGeometry::new(axis, scene.frame.centre, scene.frame.width, opts.pixels);
        let m = axis_maps(&scene.g, geom, c, has_b, axis == opts.axis)?;
        for (s, f) in fractions.iter_mut().zip(&m.fractions) {
            *s += f / opts.axes.len() as f64;
        }
        axes.push(m.summary.clone());
        if axis == opts.axis {
            primary = Some(m);
        }
    }
    let pm = primary.ok_or_else(|| anyhow::anyhow!("analysis.axis must be one of analysis.axes"))?;
    s["axes"] = json!(axes);
    s["primary_axis"] = json!(axis_name(opts.axis));
    s["thresholds_rad_m2"] = json!(opts.thresholds);
    Ok((fractions, pm))
}

/// Mean n_e, B (volume weighted) for eq. (15) inside the radius r_X of the circle with the
/// area of the 90% X-ray region of the primary axis (else R200, else half the map side), and
/// the Alfvén-to-sound ratios there, into the summary; the path length is L = 2 r_X.
fn core_summary(scene: &GasScene, pm: &AxisMaps, c: &Ctx, s: &mut Value) -> CoreMeans {
    let (frame, lk) = (&scene.frame, c.lk);
    let r_x = (pm.xray_area_kpc2 / std::f64::consts::PI).sqrt() / lk;
    let r_avg = if r_x > 0.0 {
        r_x
    } else if frame.r200 > 0.0 {
        frame.r200
    } else {
        0.5 * frame.width
    };
    let (ne_bar, b_bar, va_cs) = core_means(&scene.g, frame.centre, r_avg, c.opts);
    s["xray_radius_kpc"] = json!(r_avg * lk);
    s["mean_ne_cm3_inside_xray_radius"] = json!(ne_bar);
    s["rms_b_ug_inside_xray_radius"] = json!(b_bar);
    s["alfven_over_sound_inside_xray_radius"] =
        json!({"p50": stats::percentile(&va_cs, 50.0), "p90": stats::percentile(&va_cs, 90.0)});
    CoreMeans { r_avg, ne_bar, b_bar }
}

/// The products that need a magnetic field: excursion sets, eq. (15), the RM profile, beams
/// and their statistics, ∇·B, the |B| slice, the emission check and the radio map.
fn field_products(
    scene: &GasScene,
    c: &Ctx,
    f: FieldMaps,
    core: &CoreMeans,
    observed: Option<&Observed>,
    out: &mut SnapOut,
) -> Result<()> {
    let (frame, opts) = (&scene.frame, c.opts);
    excursion_products(&f.fractions, c, out)?;
    out.summary["eq15"] = eq15(&f.rm, &f.mask, core, c.lk);
    write(&c.dir.join("rm_profile.csv"), rm_profile_csv(&f.rm, c.lk).as_bytes())?;
    beam_statistics(&f.rm, &f.mask, c, observed, &mut out.summary, &mut out.res)?;
    out.summary["divb_h_over_b"] = divb_percentiles(scene.p);
    if frame.r200 > 0.0 {
        let divb = super::divb_table::virial_divb(scene.p, &scene.units, frame.centre, frame.r200, opts.divb_grid);
        out.summary["table1_divb"] = json!(divb);
    }
    bslice_png(&scene.g, &f.rm.geom, &f.mask, c)?;
    out.summary["emission"] = emission_check(&scene.g, frame.centre, core.r_avg, c.z, &opts.electrons);
    radio_map(&scene.g, &f.rm.geom, f.mask, c)
}

/// The excursion fractions averaged over the axes: into the cross-snapshot results, the
/// summary and `excursion.csv`.
fn excursion_products(fractions: &[f64], c: &Ctx, out: &mut SnapOut) -> Result<()> {
    out.res.fractions = fractions.to_vec();
    out.summary["excursion_fractions_mean_3_axes"] = json!(fractions);
    out.summary["excursion_axes"] = json!(c.opts.axes.iter().map(|&a| axis_name(a)).collect::<Vec<_>>());
    let mut csv = String::from("threshold_rad_m2,F_mean_over_axes\n");
    for (t, f) in c.opts.thresholds.iter().zip(fractions) {
        csv.push_str(&format!("{t},{f}\n"));
    }
    write(&c.dir.join("excursion.csv"), csv.as_bytes())
}

/// Eq. (15): the rms RM estimated from the coherence length of the RM map inside the X-ray
/// region, the path length 2 r_X and the core means, next to the measured rms.
fn eq15(rm: &Map, mask: &[bool], core: &CoreMeans, lk: f64) -> Value {
    let l_coh = coherence_length(rm, mask) * lk;
    let big_l = 2.0 * core.r_avg * lk;
    let (ne_bar, b_bar) = (core.ne_bar, core.b_bar);
    json!({
        "coherence_length_kpc": l_coh, "path_length_kpc": big_l, "mean_ne_cm3": ne_bar, "mean_b_ug": b_bar,
        "rms_rm_estimate": if l_coh > 0.0 { maps::rm_rms_estimate(l_coh, big_l, ne_bar, b_bar) } else { 0.0 },
        "rms_rm_measured": maps::rms_in(rm, mask),
    })
}

/// σ_RM(r) in 20 annuli out to half the map width: `r_kpc,mean_rm,sigma_rm,n_pixels`.
fn rm_profile_csv(rm: &Map, lk: f64) -> String {
    let nb = 20;
    let rmax = 0.5 * rm.geom.width;
    let mut acc = vec![(0.0, 0.0, 0usize); nb];
    for j in 0..rm.geom.pixels {
        for i in 0..rm.geom.pixels {
            let k = (rm.geom.pixel_radius(i, j) / rmax * nb as f64) as usize;
            if k < nb {
                let v = rm.at(i, j);
                acc[k].0 += v;
                acc[k].1 += v * v;
                acc[k].2 += 1;
            }
        }
    }
    let mut csv = String::from("r_kpc,mean_rm,sigma_rm,n_pixels\n");
    for (k, a) in acc.iter().enumerate().filter(|(_, a)| a.2 > 0) {
        let m = a.0 / a.2 as f64;
        let sd = (a.1 / a.2 as f64 - m * m).max(0.0).sqrt();
        csv.push_str(&format!("{},{m},{sd},{}\n", (k as f64 + 0.5) * rmax / nb as f64 * lk, a.2));
    }
    csv
}

/// Random beams inside the X-ray boundary (Fig. 6) and beams following the observed radial
/// distribution with their KS tests against the observed RMs (Figs. 7, 8).
fn beam_statistics(
    rm: &Map,
    mask: &[bool],
    c: &Ctx,
    observed: Option<&Observed>,
    s: &mut Value,
    res: &mut SnapResult,
) -> Result<()> {
    let (opts, lk, name) = (c.opts, c.lk, c.name);
    let beam = match opts.beam {
        Beam::Gaussian { fwhm } => Beam::Gaussian { fwhm: fwhm / lk },
        Beam::TopHat { diameter } => Beam::TopHat { diameter: diameter / lk },
    };
    s["beam"] = json!(match opts.beam {
        Beam::Gaussian { fwhm } => json!({"shape": "gaussian", "fwhm_kpc": fwhm}),
        Beam::TopHat { diameter } => json!({"shape": "tophat", "diameter_kpc": diameter}),
    });
    match stats::random_beams(rm, mask, &beam, opts.n_beams, opts.seed) {
        Ok(b) => {
            let mut csv = String::from("u_kpc,v_kpc,rm_rad_m2\n");
            for x in &b {
                csv.push_str(&format!("{},{},{}\n", x[0] * lk, x[1] * lk, x[2]));
            }
            write(&c.dir.join("beams.csv"), csv.as_bytes())?;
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
    let Some(o) = observed else { return Ok(()) };
    let abell = c.abell_kpc;
    let radii: Vec<f64> = o.r_abell.iter().map(|r| r * abell / lk).collect();
    let inner: Vec<f64> = o.rm.iter().zip(&o.r_abell).filter(|(_, r)| **r < 1.0).map(|(v, _)| *v).collect();
    let inner_r: Vec<f64> = o.r_abell.iter().filter(|r| **r < 1.0).map(|r| r * abell / lk).collect();
    match stats::radial_beams(rm, &beam, &radii, opts.n_beams, opts.seed ^ 0x5eed) {
        Ok(b) => {
            let cen = rm.geom.center;
            let (ua, va) = rm.geom.uv();
            res.radial_beams = b
                .iter()
                .map(|x| (((x[0] - cen[ua]).powi(2) + (x[1] - cen[va]).powi(2)).sqrt() * lk / abell, x[2]))
                .collect();
            let sim_inner: Vec<f64> = res.radial_beams.iter().filter(|x| x.0 < 1.0).map(|x| x.1).collect();
            let ks_all = stats::ks_2samp(&sim_inner, &inner);
            let ps = stats::ks_p_distribution(rm, &beam, &inner_r, &inner, 30, 100, opts.seed ^ 0xc0ffee)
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
    Ok(())
}

/// 50/90/99th percentiles of h|∇·B|/|B| over the magnetised gas particles.
fn divb_percentiles(p: &Particles) -> Value {
    let mut div: Vec<f64> = (0..p.n_gas())
        .filter_map(|j| {
            let b = p.gas.b_at(j);
            let bn = (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt();
            (bn > 0.0).then(|| p.gas.div_b_at(j).abs() * p.gas.h[j] / bn)
        })
        .collect();
    div.sort_by(f64::total_cmp);
    json!({"p50": stats::percentile(&div, 50.0), "p90": stats::percentile(&div, 90.0), "p99": stats::percentile(&div, 99.0)})
}

/// Arrows per side of the slice's field-direction grid.
const ARROWS_PER_SIDE: usize = 16;

/// Fig. 3: |B| slice through the map centre (FITS + PNG, axes in Mpc), the in-plane field
/// direction as arrows of equal length where |B_plane| exceeds 1% of its maximum, and the 90%
/// X-ray contour.
fn bslice_png(g: &GasPhysics, geom: &MapGeometry, mask: &[bool], c: &Ctx) -> Result<()> {
    let (lk, n) = (c.lk, ARROWS_PER_SIDE);
    let bmag: Vec<f64> = g.b_ug.iter().map(|b| (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]).sqrt()).collect();
    let sl = maps::slice_of(g, geom, &bmag);
    let an = axis_name(geom.axis);
    write_fits(&c.dir.join(format!("bslice_{an}.fits")), &sl, c.z, "uG", "|B| slice", lk)?;
    let (ua, va) = geom.uv();
    let coarse = MapGeometry { pixels: n, ..*geom };
    let bu = maps::slice_of(g, &coarse, &g.b_ug.iter().map(|b| b[ua]).collect::<Vec<_>>());
    let bv = maps::slice_of(g, &coarse, &g.b_ug.iter().map(|b| b[va]).collect::<Vec<_>>());
    let norm: Vec<f64> = bu.data.iter().zip(&bv.data).map(|(a, b)| (a * a + b * b).sqrt()).collect();
    let bmax = norm.iter().cloned().fold(0.0, f64::max);
    let len = coarse.pixel_size() * lk / 1000.0 * 0.8;
    let arrows: Vec<[f64; 4]> = (0..n * n)
        .filter(|&k| bmax > 0.0 && norm[k] > 0.01 * bmax)
        .map(|k| {
            let (pu, pv) = coarse.pixel_center(k % n, k / n);
            let (du, dv) = (bu.data[k] / norm[k] * len, bv.data[k] / norm[k] * len);
            [pu * lk / 1000.0 - 0.5 * du, pv * lk / 1000.0 - 0.5 * dv, du, dv]
        })
        .collect();
    let hi = sl.max();
    if !positive(hi) {
        return Ok(());
    }
    let lo = sl.data.iter().cloned().filter(|v| *v > 0.0).fold(hi, f64::min);
    plot::map_png(
        &c.dir.join(format!("fig3_bslice_{an}.png")),
        &MapImage {
            data: &sl.data,
            n: sl.geom.pixels,
            extent: extent(&sl, lk, 1000.0),
            title: format!(
                "{}: |B| slice through the map centre\narrows: direction of the field in the slice plane (where \
                 |B_plane| > 1% of its maximum); red: 90% of the slice's X-ray luminosity",
                c.name
            ),
            labels: labels(&sl, "Mpc"),
            bar_label: "|B| [uG]".into(),
            cmap: Colormap::Grey,
            scale: Scale::Log(lo.max(hi * 1e-3).min(0.5 * hi), hi),
            overlays: vec![
                Overlay::Contour(mask.to_vec(), RGBColor(255, 60, 60)),
                Overlay::Arrows(arrows, RGBColor(40, 110, 255)),
            ],
        },
    )
    .map_err(anyhow::Error::msg)
}

/// Projected 1.4 GHz synchrotron emission of the relativistic electrons (FITS + PNG).
fn radio_map(g: &GasPhysics, geom: &MapGeometry, mask: Vec<bool>, c: &Ctx) -> Result<()> {
    let e = &c.opts.electrons;
    let sync: Vec<f64> = (0..g.pos.len())
        .map(|j| {
            let b = 1e-6 * g.b_ug[j].iter().map(|x| x * x).sum::<f64>().sqrt();
            emission::synchrotron_emissivity(1.4e9, b, g.n_e[j], e)
        })
        .collect();
    let radio = maps::project_emissivity(g, geom, &sync);
    let an = axis_name(geom.axis);
    let fits = c.dir.join(format!("radio_1p4ghz_{an}.fits"));
    write_fits(&fits, &radio, c.z, "erg/s/cm^2/Hz", "synchrotron 1.4 GHz (4pi)", c.lk)?;
    log_png(
        &c.dir.join(format!("radio_1p4ghz_{an}.png")),
        &radio,
        c.lk,
        &format!("{}: synchrotron 1.4 GHz along {an}", c.name),
        "erg/s/cm^2/Hz",
        vec![Overlay::Contour(mask, RGBColor(255, 255, 255))],
    )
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
/// the main halo, width to the analysis default (1.2 R200). Refuses snapshots without a magnetic field.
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
    if p.n_gas() == 0 {
        bail!("{}: the snapshot has no gas particles; a rotation-measure map needs magnetised gas", snapshot.display());
    }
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
        None if r200 > 0.0 => DEFAULT_WIDTH_R200 * r200,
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
        &rm_title(&format!("RM along {}", axis_name(axis)), halos::abell_radius_kpc(meta.hubble)),
    )?;
    Ok(
        json!({"fits": out.display().to_string(), "png": png.display().to_string(), "rms_rm_in_xray_90": maps::rms_in(&rm, &mask), "max_abs_rm": rm.data.iter().map(|v| v.abs()).fold(0.0, f64::max)}),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_stems_get_their_run_folder() {
        let p = |s: &str| PathBuf::from(s);
        assert_eq!(snapshot_labels(&[p("a/snap_001.hdf5"), p("a/snap_002.hdf5")]), ["snap_001", "snap_002"]);
        assert_eq!(
            snapshot_labels(&[p("hom/snap_007.hdf5"), p("cha/snap_007.hdf5")]),
            ["hom_snap_007", "cha_snap_007"]
        );
        assert_eq!(snapshot_labels(&[p("x/s.hdf5"), p("x/s.hdf5")]), ["0_x_s", "1_x_s"]);
    }

    #[test]
    fn as_z0_in_lcdm_keeps_the_physical_box_and_flatness() {
        // ΛCDM 0.3/0.7, h = 0.7, z = 1: E² = 0.3·8 + 0.7 = 3.1
        let meta = SnapshotMeta {
            cosmological: true,
            time: 0.5,
            redshift: 1.0,
            hubble: 0.7,
            omega_m: 0.3,
            omega_lambda: 0.7,
            box_size: 50_000.0,
            ..Default::default()
        };
        let (m, info) = as_z0(&meta).unwrap();
        assert!((m.hubble - 0.7 * 3.1f64.sqrt()).abs() < 1e-12);
        assert!((m.omega_m - 2.4 / 3.1).abs() < 1e-12 && (m.omega_lambda - 0.7 / 3.1).abs() < 1e-12);
        assert!((box_physical(&m) - box_physical(&meta)).abs() < 1e-9 * box_physical(&meta));
        assert!((rho_crit(&m) / rho_crit(&meta) - 1.0).abs() < 1e-12, "ρ_crit(z) = 3H(z)²/8πG is kept");
        // ΛCDM growth is suppressed relative to EdS: D(z=1)/D(0) ≈ 0.61 (Carroll, Press & Turner 1992 fit: 0.609)
        let d = info["normalisation_factor_D_z_over_D_0"].as_f64().unwrap();
        assert!((d - 0.61).abs() < 0.01, "{d}");
        assert!(info["sigma8_read"].is_null(), "no parameter file, no σ8");
        assert!(as_z0(&SnapshotMeta { redshift: 0.0, time: 1.0, ..meta.clone() }).is_err());
    }

    #[test]
    fn default_options_are_the_default_analysis_section() {
        let from_cfg = AnalyseOptions::from_config(&crate::config::Config::default()).unwrap();
        let d = AnalyseOptions::default();
        assert_eq!(
            (from_cfg.pixels, from_cfg.n_beams, from_cfg.framing, from_cfg.axes.clone(), from_cfg.axis, from_cfg.beam),
            (d.pixels, d.n_beams, d.framing, d.axes, d.axis, d.beam)
        );
    }
}
