//! End-to-end: `analyse` and `rm` on small toy clusters written as snapshots, and bad input.

mod analysis_support;
mod results;
use analysis_support::*;
use frozenflux::analysis::pipeline::{self, AnalyseOptions, Observation};
use frozenflux::analysis::projection::{Map, MapGeometry};
use frozenflux::analysis::stats::{ks_2samp, random_beams, Beam, BeamError};
use frozenflux::io::{self, SnapshotMeta};
use std::path::PathBuf;

fn toy(seed: u64, b_ug: f64, lmax: f64) -> frozenflux::particles::Particles {
    let rmax = 400.0;
    lattice(
        [-rmax; 3],
        [rmax; 3],
        25.0,
        1.2,
        beta_model(5e-3, 120.0, 2.0 / 3.0, rmax),
        random_field(b_code(b_ug), 50.0, lmax, 30, seed),
    )
}

fn meta() -> SnapshotMeta {
    SnapshotMeta { hubble: 0.5, ..Default::default() }
}

fn opts(observed: Observation) -> AnalyseOptions {
    AnalyseOptions { pixels: 48, n_beams: 400, width: Some(700.0), observed, ..Default::default() }
}

#[test]
fn analyse_two_toy_clusters_writes_everything() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("chaotic.hdf5");
    let b = dir.path().join("ordered.hdf5");
    io::write_snapshot(&a, &toy(1, 2.0, 200.0), &meta()).unwrap();
    // the second snapshot is "later" (time 1), so the B–ρ growth figure is made
    io::write_snapshot(&b, &toy(2, 2.0, 800.0), &SnapshotMeta { time: 1.0, ..meta() }).unwrap();
    let out = dir.path().join("out");
    let clarke = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/data/faraday/clarke2001_cluster_rms.csv"));
    let s = pipeline::analyse(&[a.clone(), b], &out, &opts(Observation::File(clarke))).unwrap();
    for f in [
        "halos.csv",
        "summary.json",
        "fig5_excursion.png",
        "fig6_cumulative_rm.png",
        "fig8_rm_vs_radius.png",
        "fig7_rm_vs_r_kpc.png",
        "fig2_growth.png",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    for f in [
        "rm_x.fits",
        "rm_z.png",
        "xray_z.png",
        "fig3_bslice_z.png",
        "beams.csv",
        "halos.csv",
        "radio_1p4ghz_z.fits",
        "rm_profile.csv",
    ] {
        assert!(out.join("chaotic").join(f).exists(), "chaotic/{f} missing");
    }
    let s0 = &s["snapshots"][0];
    assert!(s0["m200_msun"].as_f64().unwrap() > 0.0);
    assert!(s0["axes"][2]["rms_rm_in_xray_90"].as_f64().unwrap() > 0.0);
    assert_eq!(s0["excursion_fractions_mean_3_axes"].as_array().unwrap().len(), 7);
    assert!(s["ks_between_snapshots"][0]["p"].as_f64().is_some());
    assert!(s0["ks_vs_observed"]["p"].as_f64().is_some());
    assert!(s0["emission"]["ratio_ic_over_thermal_0p1_2p4kev"].as_f64().unwrap() >= 0.0);
    // the map centre is the main halo's centre: the β-model sits at the origin
    let c = s0["centre_kpc"].as_array().unwrap();
    for x in c {
        assert!(x.as_f64().unwrap().abs() < 30.0, "centre {c:?}");
    }
    // FITS header
    let bytes = std::fs::read(out.join("chaotic/rm_z.fits")).unwrap();
    let head = String::from_utf8_lossy(&bytes[..2880 * 2]);
    assert!(
        head.contains("BUNIT   = 'rad/m^2") && head.contains("CDELT1") && head.contains("REDSHIFT"),
        "FITS header lacks keys"
    );
}

#[test]
fn rm_command_defaults_to_main_halo_and_refuses_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("toy.hdf5");
    io::write_snapshot(&a, &toy(3, 1.0, 300.0), &meta()).unwrap();
    let out = dir.path().join("map.fits");
    let r = pipeline::rm_command(&a, "z", None, None, 32, &out).unwrap();
    assert!(out.exists() && dir.path().join("map.png").exists(), "{r}");
    // empty region
    let e = pipeline::rm_command(&a, "x", Some("1e5,1e5,1e5"), Some(100.0), 16, &out).unwrap_err().to_string();
    assert!(e.contains("no magnetised gas"), "{e}");
    // bad axis / centre
    assert!(pipeline::rm_command(&a, "w", None, None, 16, &out).unwrap_err().to_string().contains("x, y or z"));
    assert!(pipeline::rm_command(&a, "z", Some("1,2"), Some(1.0), 16, &out).unwrap_err().to_string().contains("three"));
    // a snapshot without MagneticField (GADGET format-1 IC)
    let ic =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/data/gadget2-examples/ICs/gassphere_littleendian.dat"));
    if ic.exists() {
        let e = pipeline::rm_command(&ic, "z", None, None, 16, &out).unwrap_err().to_string();
        assert!(e.contains("MagneticField"), "{e}");
    }
}

#[test]
fn snapshot_without_field_still_gets_the_other_maps() {
    let dir = tempfile::tempdir().unwrap();
    let p = toy(4, 0.0, 300.0);
    let (s, res, _) =
        pipeline::analyse_snapshot(&p, &meta(), false, dir.path(), "nob", &opts(Observation::None), None).unwrap();
    assert!(dir.path().join("xray_z.fits").exists() && dir.path().join("sigma_x.fits").exists());
    assert!(!dir.path().join("rm_z.fits").exists());
    assert!(s["rm_skipped"].as_str().unwrap().contains("MagneticField"));
    assert!(res.beams.is_empty());
}

#[test]
fn bad_observed_csv_and_too_wide_beam_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("obs.csv");
    std::fs::write(&f, "source,rm_rad_m2,r_over_abell_h50\nA,12,0.3\nB,oops,0.4\n").unwrap();
    let e = pipeline::read_observed(&f).unwrap_err().to_string();
    assert!(e.contains("obs.csv:3") && e.contains("rm_rad_m2") && e.contains("oops"), "{e}");
    std::fs::write(&f, "source,rm\nA,12\n").unwrap();
    let e = pipeline::read_observed(&f).unwrap_err().to_string();
    assert!(e.contains("rm_rad_m2") && e.contains("missing"), "{e}");
    let map = Map { geom: MapGeometry::new(2, [0.0; 3], 10.0, 4), data: vec![1.0; 16] };
    let e = random_beams(&map, &[true; 16], &Beam::TopHat { diameter: 20.0 }, 10, 1).unwrap_err();
    assert!(matches!(e, BeamError::TooWide { .. }));
    assert_eq!(
        random_beams(&map, &[false; 16], &Beam::TopHat { diameter: 1.0 }, 10, 1).unwrap_err(),
        BeamError::EmptyRegion
    );
}

/// A sphere of radius R with uniform n_e and a uniform field B along z: every statistic of the
/// pipeline is known in closed form. Along z, RM(s) = 2 K n_e B √(R² − s²) at projected radius s
/// (eq. 1, K ≈ 812); along x and y it vanishes. The X-ray surface brightness ∝ √(R² − s²), so the
/// 90% luminosity region is the disc s < s90 with 1 − (1 − s90²/R²)^{3/2} = 0.9, i.e.
/// s90 = R √(1 − 0.1^{2/3}); inside it ⟨RM²⟩ = (2KnB)² (R² − s90²/2), the fraction with |RM| > T
/// is (R² − (T/2KnB)²)/s90² (clipped to [0, 1]; the 3-axis mean is a third of it), and a beam at
/// a uniformly random point of the disc has RM = 2KnB √(R² − s90² u), u uniform in [0, 1].
struct UniformSphere {
    r: f64,
    n_e: f64,
    b_ug: f64,
}

impl UniformSphere {
    const PAPER: Self = Self { r: 500.0, n_e: 1e-3, b_ug: 1.0 };
    fn particles(&self) -> frozenflux::particles::Particles {
        let (r, rho) = (self.r, rho_code(self.n_e));
        let b = b_code(self.b_ug);
        let inside = move |x: [f64; 3]| if x.iter().map(|c| c * c).sum::<f64>() < r * r { rho } else { 0.0 };
        lattice([-r - 50.0; 3], [r + 50.0; 3], 20.0, 1.2, inside, move |_| [0.0, 0.0, b])
    }
    /// RM through the centre (s = 0) [rad m⁻²].
    fn rm_max(&self) -> f64 {
        2.0 * frozenflux::units::rm_factor_rad_m2() * self.n_e * self.b_ug * self.r
    }
    fn s90(&self) -> f64 {
        self.r * (1.0 - 0.1f64.powf(2.0 / 3.0)).sqrt()
    }
    fn rm_at(&self, s: f64) -> f64 {
        self.rm_max() * (1.0 - (s / self.r).powi(2)).max(0.0).sqrt()
    }
    fn fraction_above(&self, t: f64) -> f64 {
        ((1.0 - (t / self.rm_max()).powi(2)) * (self.r / self.s90()).powi(2)).clamp(0.0, 1.0)
    }
    /// `n` RMs of beams at uniformly random points of the 90% disc (seeded).
    fn beam_sample(&self, n: usize, seed: u64, scale: f64) -> Vec<f64> {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        (0..n).map(|_| scale * self.rm_at(self.s90() * rng.random::<f64>().sqrt())).collect()
    }
}

/// The statistics table of docs/validation/analysis.md (`python3 validation/test_tables.py
/// analysis_rm_statistics_tests`), written by the test below next to its assertions.
const RM_TABLE: results::Table = results::Table {
    name: "analysis_rm_statistics_tests",
    columns: &[("statistic", ""), ("analytic", ""), ("measured", ""), ("asserted", "")],
    rows: &["s90", "rms", "xy", "fractions", "ks_same", "ks_scaled", "ks_observed", "ks_observed_scaled", "radial"],
    notes: "",
};

#[test]
fn uniform_field_sphere_gives_the_analytic_rm_statistics() {
    use results::{fill, nums, row};
    const TOL_S90: f64 = 0.01;
    const TOL_RMS: f64 = 0.02;
    const TOL_XY: f64 = 1e-9;
    const TOL_F: f64 = 0.01;
    const P_SAME: f64 = 0.01;
    const P_SCALED: f64 = 1e-6;
    const P_OBS: f64 = 0.01;
    const P_OBS_SCALED: f64 = 1e-3;
    const TOL_RADIAL: f64 = 0.035;
    let sph = UniformSphere::PAPER;
    let dir = tempfile::tempdir().unwrap();
    let rmax = sph.rm_max();
    let t_rel = [0.3, 0.5, 0.7, 0.8, 0.9];
    let observed = dir.path().join("observed.csv");
    // "observed" sources at 30–400 kpc (Abell radius 3 Mpc for h = 0.5) with the analytic RM;
    // beyond 0.8 R the kernel smoothing of the limb (h ≈ 24 kpc) lowers the RM by > 2%
    let obs_r: Vec<f64> = (0..40).map(|k| 30.0 + 370.0 * (k as f64 + 0.5) / 40.0).collect();
    let csv: String = std::iter::once("source,rm_rad_m2,r_over_abell_h50\n".to_string())
        .chain(obs_r.iter().enumerate().map(|(k, &s)| format!("S{k},{},{}\n", sph.rm_at(s), s / 3000.0)))
        .collect();
    std::fs::write(&observed, csv).unwrap();
    let o = AnalyseOptions {
        pixels: 110,
        n_beams: 1000,
        width: Some(1100.0),
        thresholds: t_rel.iter().map(|t| t * rmax).collect(),
        beam: Beam::Gaussian { fwhm: 5.0 },
        ..opts(Observation::None)
    };
    let obs = pipeline::read_observed(&observed).unwrap();
    let (s, res, _) =
        pipeline::analyse_snapshot(&sph.particles(), &meta(), true, dir.path(), "sphere", &o, Some(&obs)).unwrap();
    let ax = &s["axes"];
    // the 90% X-ray disc
    let area = ax[2]["xray_90_area_kpc2"].as_f64().unwrap();
    let s90 = (area / std::f64::consts::PI).sqrt();
    println!("s90: measured {s90:.1} kpc, analytic {:.1}", sph.s90());
    assert!((s90 / sph.s90() - 1.0).abs() < TOL_S90, "s90 {s90} vs {}", sph.s90());
    row(
        &RM_TABLE,
        "s90",
        vec![
            "s90 (from the 90% X-ray area)".into(),
            fill("{} kpc", &[sph.s90()], ".1f"),
            fill("{} kpc", &[s90], ".1f"),
            fill("{}%", &[100.0 * TOL_S90], ".3g"),
        ],
    );
    // rms RM inside it, and nothing along x and y
    let rms = ax[2]["rms_rm_in_xray_90"].as_f64().unwrap();
    let want = rmax * (1.0 - 0.5 * (sph.s90() / sph.r).powi(2)).sqrt();
    println!("rms RM (z, 90% X-ray): {rms:.2} vs analytic {want:.2} rad/m²");
    assert!((rms / want - 1.0).abs() < TOL_RMS, "rms RM {rms} vs {want}");
    row(
        &RM_TABLE,
        "rms",
        vec![
            "rms RM inside it, z [rad m⁻²]".into(),
            fill("2KnB √(R² − s90²/2) = {}", &[want], ".1f"),
            fill("{}", &[rms], ".1f"),
            fill("{}%", &[100.0 * TOL_RMS], ".3g"),
        ],
    );
    let mut xy = 0.0f64;
    for a in [0, 1] {
        assert!(ax[a]["max_abs_rm"].as_f64().unwrap() < TOL_XY * rmax, "RM along axis {a}");
        xy = xy.max(ax[a]["max_abs_rm"].as_f64().unwrap());
    }
    row(
        &RM_TABLE,
        "xy",
        vec![
            "max |RM| along x, y".into(),
            "0".into(),
            fill("{} RM_max", &[xy / rmax], ".1e"),
            fill("< {} RM_max", &[TOL_XY], ".0e"),
        ],
    );
    // excursion fractions (mean of the 3 axes = a third of the z axis')
    let f: Vec<f64> =
        s["excursion_fractions_mean_3_axes"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
    let mut wants = Vec::new();
    for (k, t) in t_rel.iter().enumerate() {
        let want = sph.fraction_above(t * rmax) / 3.0;
        println!("F(|RM| > {t} RM_max): {:.4} vs analytic {want:.4}", f[k]);
        assert!((f[k] - want).abs() < TOL_F, "F(> {t} RM_max) = {} vs {want}", f[k]);
        wants.push(want);
    }
    row(
        &RM_TABLE,
        "fractions",
        vec![
            format!(
                "F(|RM| > t·RM_max), 3-axis mean, t = {}",
                t_rel.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(" / ")
            )
            .into(),
            nums(&wants, ".4f", " / "),
            nums(&f[..t_rel.len()], ".4f", " / "),
            fill("{}", &[TOL_F], ".3g"),
        ],
    );
    // random beams against a sample of the analytic distribution: same → KS p not small; the
    // analytic distribution scaled by 1.1 → p small. 1000 beams resolve D ≈ 0.06, above what the
    // limb smoothing and the pixelised 90% contour give (measured D = 0.04 with 2000)
    let same = ks_2samp(&res.beams, &sph.beam_sample(1000, 7, 1.0)).unwrap();
    let other = ks_2samp(&res.beams, &sph.beam_sample(1000, 7, 1.1)).unwrap();
    println!(
        "KS beams vs analytic: D {:.4} p {:.3}; vs 1.1× analytic: D {:.4} p {:.2e}",
        same.d, same.p, other.d, other.p
    );
    assert!(same.p > P_SAME && other.p < P_SCALED, "KS same {same:?}, scaled {other:?}");
    let n_beams = res.beams.len();
    row(
        &RM_TABLE,
        "ks_same",
        vec![
            format!("KS, {n_beams} random beams vs 1000 draws of the analytic distribution").into(),
            "p uniform".into(),
            fill("D = {}, p = {}", &[same.d, same.p], ".2g"),
            fill("p > {}", &[P_SAME], ".3g"),
        ],
    );
    row(
        &RM_TABLE,
        "ks_scaled",
        vec![
            "same vs the analytic distribution × 1.1".into(),
            "p small".into(),
            fill("D = {}, p = {}", &[other.d, other.p], ".3g"),
            fill("p < {}", &[P_SCALED], ".0e"),
        ],
    );
    // beams at the observed radii against the observed (analytic) RMs: p not small; against the
    // observed RMs × 1.1: small. Each radial beam is the analytic RM at its radius to the map's
    // pixel accuracy (measured: the last row of the statistics table in docs/validation/analysis.md)
    let ks = &s["ks_vs_observed"];
    let p = ks["p"].as_f64().unwrap();
    let sim: Vec<f64> = res.radial_beams.iter().filter(|x| x.0 < 1.0).map(|x| x.1).collect();
    let off = ks_2samp(&sim, &obs.rm.iter().map(|v| 1.1 * v).collect::<Vec<_>>()).unwrap();
    println!("KS radial beams vs observed: D {} p {p:.3}; vs 1.1 × observed: D {:.3} p {:.2e}", ks["D"], off.d, off.p);
    assert_eq!(ks["observed_n_inside_1_abell"].as_u64(), Some(40));
    assert!(p > P_OBS && off.p < P_OBS_SCALED, "radial beams vs the analytic 'observed' RMs: {ks}, vs 1.1×: {off:?}");
    row(
        &RM_TABLE,
        "ks_observed",
        vec![
            "KS, radial beams at the observed radii vs the observed RMs (`ks_vs_observed`)".into(),
            "p not small".into(),
            fill("D = {}, p = {}", &[ks["D"].as_f64().unwrap(), p], ".2g"),
            fill("p > {}", &[P_OBS], ".3g"),
        ],
    );
    row(
        &RM_TABLE,
        "ks_observed_scaled",
        vec![
            "same vs the observed RMs × 1.1".into(),
            "p small".into(),
            fill("D = {}, p = {}", &[off.d, off.p], ".2g"),
            fill("p < {}", &[P_OBS_SCALED], ".0e"),
        ],
    );
    let mut dev = Vec::new();
    for (r_abell, rm) in &res.radial_beams {
        let want = sph.rm_at(r_abell * 3000.0);
        assert!((rm - want).abs() < TOL_RADIAL * rmax, "radial beam at {r_abell} A: {rm} vs {want}");
        dev.push((rm - want) / rmax);
    }
    let mean = dev.iter().sum::<f64>() / dev.len() as f64;
    let (lo, hi) = dev.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    row(
        &RM_TABLE,
        "radial",
        vec![
            "each radial beam vs RM(s)".into(),
            "0".into(),
            fill(
                "mean {}%, extremes {}% / {}% of RM_max (pixel accuracy)",
                &[100.0 * mean, 100.0 * lo, 100.0 * hi],
                "+.2g",
            ),
            fill("{}% of RM_max", &[100.0 * TOL_RADIAL], ".3g"),
        ],
    );
}

/// The documented demo (docs/validation/analysis.md): two toy clusters (`ic.kind = "toy-cluster"`)
/// of different mass, each with a homogeneous-like field (wavelengths 3–6 Mpc, coherent over the
/// cluster) and a chaotic one (Kolmogorov, 50–400 kpc), B ∝ n_e^½, analysed together against
/// Clarke et al. 2001. Slow in debug builds:
/// `FROZENFLUX_DEMO_OUT=dir cargo test --release --test analysis_pipeline -- --ignored demo`.
#[test]
#[ignore]
fn demo_toy_clusters() {
    let out = std::env::var("FROZENFLUX_DEMO_OUT")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("target/analysis-demo"));
    std::fs::create_dir_all(&out).unwrap();
    let mut snaps = Vec::new();
    for (mass, rc, rmax, n0) in [("m1", 120.0, 1500.0, 3e-3), ("m2", 200.0, 2000.0, 4e-3)] {
        for (kind, lmin, lmax) in [("homogeneous", 3000.0, 6000.0), ("chaotic", 50.0, 400.0)] {
            let text = format!(
                "[ic]\nkind = \"toy-cluster\"\nn_high_res = 150000\nb_kind = \"chaotic\"\nb_alpha = -3.6666667\nb_grid = 128\n\
                 b_lambda_min_kpc = {lmin}\nb_lambda_max_kpc = {lmax}\ntoy_r_core_kpc = {rc}\ntoy_r_max_kpc = {rmax}\n\
                 toy_n_e0 = {n0}\ntoy_b0_gauss = 3e-6\ntoy_eta = 0.5\n"
            );
            let cfg = frozenflux::config::Config::from_str_with(&text, "demo.toml", &[]).unwrap();
            let (p, _) = frozenflux::ic::generate(&cfg).unwrap();
            let path = out.join(format!("toy_{mass}_{kind}.hdf5"));
            io::write_snapshot(&path, &p, &meta()).unwrap();
            snaps.push(path);
        }
    }
    let o = AnalyseOptions { pixels: 256, width: Some(3000.0), ..Default::default() };
    let s = pipeline::analyse(&snaps, &out.join("analysis"), &o).unwrap();
    println!("{}", serde_json::to_string_pretty(&s["ks_between_snapshots"]).unwrap());
    demo_table(&s);
}

/// The demo table of docs/validation/analysis.md from the analysis summary, written to
/// validation/results/analysis_demo.json.
fn demo_table(s: &serde_json::Value) {
    use serde_json::Value;
    let f = |v: &Value| v.as_f64();
    let mut rows = Vec::new();
    for snap in s["snapshots"].as_array().unwrap() {
        let prim = snap["axes"].as_array().unwrap().iter().find(|a| a["axis"] == snap["primary_axis"]).unwrap();
        let thresholds: Vec<f64> =
            snap["thresholds_rad_m2"].as_array().unwrap().iter().map(|t| t.as_f64().unwrap()).collect();
        let frac = |t: f64| {
            thresholds.iter().position(|&x| x == t).map(|k| snap["excursion_fractions_mean_3_axes"][k].clone())
        };
        let (eq, ks, em) = (&snap["eq15"], &snap["ks_vs_observed"], &snap["emission"]);
        let p30 = &ks["p_30_beams_100_draws"];
        rows.push(vec![
            snap["snapshot"].clone(),
            snap["m200_msun"].clone(),
            snap["xray_radius_kpc"].clone(),
            prim["rms_rm_in_xray_90"].clone(),
            snap["beams"]["mean"].clone(),
            frac(10.0).unwrap_or(Value::Null),
            frac(100.0).unwrap_or(Value::Null),
            eq["coherence_length_kpc"].clone(),
            eq["path_length_kpc"].clone(),
            eq["mean_ne_cm3"].clone(),
            eq["mean_b_ug"].clone(),
            eq["rms_rm_estimate"].clone(),
            ks["p"].clone(),
            p30["median"].clone(),
            p30["p10"].clone(),
            p30["p90"].clone(),
            em["ratio_ic_over_thermal_0p1_2p4kev"].clone(),
            f(&em["l_sync_1p4ghz_erg_s_hz"]).map(|x| x * 1e-7).into(), // erg/s → W
        ]);
    }
    let ks: Vec<(f64, f64)> = s["ks_between_snapshots"]
        .as_array()
        .map(|a| a.iter().filter_map(|k| Some((f(&k["D"])?, f(&k["p"])?))).collect())
        .unwrap_or_default();
    let (dmin, dmax) = ks.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), k| (lo.min(k.0), hi.max(k.0)));
    let pmax = ks.iter().map(|k| k.1).fold(0.0, f64::max);
    use results::col;
    results::write(
        "analysis_demo",
        "FROZENFLUX_DEMO_OUT=target/analysis-demo cargo test --release --test analysis_pipeline -- --ignored demo --nocapture",
        &[
            col("snapshot", ""),
            col("M200 (gas) [M☉]", ".3g"),
            col("r_X [kpc]", ".0f"),
            col("rms RM (z, 90% X-ray)", ".0f"),
            col("mean RM (beams)", ".0f"),
            col("F(>10)", ".2f"),
            col("F(>100)", ".2f"),
            col("eq. (15): l [kpc]", ".0f"),
            col("L [kpc]", ".0f"),
            col("n̄_e [cm⁻³]", ".2g"),
            col("B̄ [µG]", ".2g"),
            col("→ rms", ".0f"),
            col("KS p, beams vs Clarke (< 1 A)", ".2g"),
            col("p of 30 beams vs Clarke: median", ".2g"),
            col("10%", ".2g"),
            col("90%", ".2g"),
            col("L_IC/L_th 0.1–2.4 keV", ".2g"),
            col("L_sync 1.4 GHz [W/Hz]", ".2g"),
        ],
        rows,
        &format!(
            "KS between the beam samples of any two of the {} snapshots: D = {dmin:.2}–{dmax:.2}, largest p = {pmax:.1e}.",
            s["snapshots"].as_array().map_or(0, |a| a.len())
        ),
    );
}
