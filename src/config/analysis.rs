//! `[analysis]`: synthetic observations made from snapshots (`frozenflux analyse`, and `run` with
//! `on_the_fly`). Every length is physical kpc, as on the command line.
use super::{above, range};
use serde::{Deserialize, Serialize};

/// Profile of the synthetic telescope beam.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeamShape {
    /// Gaussian; `beam_fwhm_kpc` is its full width at half maximum.
    Gaussian,
    /// Uniform disc; `beam_fwhm_kpc` is its diameter.
    Tophat,
}

/// Side length of the square maps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MapWidth {
    /// A physical length [kpc].
    Kpc(f64),
    /// A multiple of R200 of the halo the maps are centred on.
    R200(f64),
    /// A multiple of the Abell radius 1.5 h⁻¹ Mpc (physical) of the snapshot's cosmology.
    Abell(f64),
}

impl MapWidth {
    /// Parse `3000`, `3000 kpc`, `3 Mpc`, `1.2 r200` or `2 abell` (case-insensitive, the space optional).
    pub fn parse(s: &str) -> Result<MapWidth, String> {
        let t = s.trim().to_ascii_lowercase();
        let split = t.find(|c: char| c.is_ascii_alphabetic() && c != 'e').unwrap_or(t.len());
        let (num, unit) = t.split_at(split);
        let bad = || {
            format!("{s:?}: expected a number > 0 followed by kpc, Mpc, r200 or abell (e.g. \"1.2 r200\", \"3 Mpc\")")
        };
        let x: f64 = num.trim().parse().map_err(|_| bad())?;
        if !(x > 0.0 && x.is_finite()) {
            return Err(bad());
        }
        match unit.trim() {
            "" | "kpc" => Ok(MapWidth::Kpc(x)),
            "mpc" => Ok(MapWidth::Kpc(1000.0 * x)),
            "r200" => Ok(MapWidth::R200(x)),
            "abell" => Ok(MapWidth::Abell(x)),
            _ => Err(bad()),
        }
    }
}

/// Parse a line-of-sight name `x`, `y`, `z` into 0, 1, 2.
pub fn parse_axis_name(s: &str) -> Result<usize, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "x" => Ok(0),
        "y" => Ok(1),
        "z" => Ok(2),
        _ => Err(format!("{s:?} is not an axis; allowed: x, y, z")),
    }
}

fn axes_ok(v: &[String]) -> Result<(), String> {
    if v.is_empty() {
        return Err("must list at least one of \"x\", \"y\", \"z\"".into());
    }
    let mut seen = [false; 3];
    for s in v {
        let a = parse_axis_name(s)?;
        if std::mem::replace(&mut seen[a], true) {
            return Err(format!("{s:?} is listed twice"));
        }
    }
    Ok(())
}

fn axis_ok(s: &str) -> Result<(), String> {
    parse_axis_name(s).map(|_| ())
}

fn centre_ok(v: &[f64]) -> Result<(), String> {
    if v.is_empty() || (v.len() == 3 && v.iter().all(|x| x.is_finite())) {
        Ok(())
    } else {
        Err("must be empty (the halo's centre) or three finite numbers [x, y, z] in physical kpc".into())
    }
}

fn width_ok(s: &str) -> Result<(), String> {
    MapWidth::parse(s).map(|_| ())
}

crate::section! {
    /// Analysis and synthetic observations.
    pub struct AnalysisConfig("analysis") {
        /// Run the analysis on every snapshot during `run` (each into OUT/analysis_NNN/).
        on_the_fly: bool = false;
        /// When a cosmological run with gas reaches its end, analyse all its snapshots together
        /// into OUT/analysis/ (Fig. 2 from z_init to z_final, Fig. 5 over z, slices, RM maps).
        after_run: bool = true;
        /// Grid points per side of the cube of side 2 R200 on which Table 1's |∇·B| is taken (the paper's estimator; its cell is reported).
        divb_grid: usize = 64, range(8, 512);
        /// Hydrogen mass fraction X of the fully ionised gas.
        hydrogen_fraction: f64 = 0.76, range(0.0, 1.0);
        /// Pixels per side of RM and X-ray maps.
        pixels: usize = 256, range(8, 16384);
        /// Number of random beams for RM statistics (paper: 10⁴).
        n_beams: usize = 10000, range(1, 10_000_000);
        /// Friends-of-friends linking length in units of the mean interparticle spacing.
        fof_linking_length: f64 = 0.2, above(0.0);
        /// Synthetic beam width [physical kpc]: the FWHM of a Gaussian beam, the diameter of a top-hat one.
        beam_fwhm_kpc: f64 = 10.0, above(0.0);
        /// Beam profile: "gaussian" or "tophat".
        beam: BeamShape = BeamShape::Gaussian;
        /// Relativistic-electron fraction n_rel/n_e for the synchrotron / inverse-Compton check.
        relativistic_fraction: f64 = 1e-4, above(0.0);
        /// Measurements per radial bin of |RM| profiles (paper: 15).
        profile_bin_size: usize = 15, range(1, 100_000);
        /// Lines of sight of the projected maps (Fig. 4); Fig. 5 averages the excursion sets over them.
        axes: Vec<String> = vec!["x".to_string(), "y".to_string(), "z".to_string()], axes_ok;
        /// Line of sight of the beams, RM profile, |B| slice, radio and PNG maps (Figs. 3, 6-8); added to axes if missing.
        axis: String = "z".to_string(), axis_ok;
        /// Map centre [x, y, z] in physical kpc (empty: the centre of the halo chosen by `halo`).
        centre_kpc: Vec<f64> = Vec::new(), centre_ok;
        /// Halo whose centre and R200 frame the maps: 0 = the most massive, 1 = the next, … (the id in halos.csv).
        halo: usize = 0, range(0, 10);
        /// Map side: "<x> r200" (of that halo), "<x> abell" (1.5/h Mpc), or physical "<x> kpc" / "<x> Mpc" (paper: ~3 Mpc, inside 2 R200).
        map_width: String = "1.2 r200".to_string(), width_ok;
        /// Re-read a snapshot at z > 0 as z = 0 (paper §3): H(z) becomes H0, Ω(z) the Ω today, normalisation × D(z)/D(0).
        as_z0: bool = false;
        /// Largest fraction of the main halo's M200 in boundary particles before `run`/`analyse` warn (zoom cleanliness).
        max_boundary_frac: f64 = 0.01, range(0.0, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_widths_parse_with_units() {
        assert_eq!(MapWidth::parse("3000"), Ok(MapWidth::Kpc(3000.0)));
        assert_eq!(MapWidth::parse("3 Mpc"), Ok(MapWidth::Kpc(3000.0)));
        assert_eq!(MapWidth::parse("2.5e3kpc"), Ok(MapWidth::Kpc(2500.0)));
        assert_eq!(MapWidth::parse("1.2 R200"), Ok(MapWidth::R200(1.2)));
        assert_eq!(MapWidth::parse("2abell"), Ok(MapWidth::Abell(2.0)));
        for bad in ["", "r200", "-1 kpc", "0", "3 parsec", "nan"] {
            assert!(MapWidth::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn axes_and_centre_are_checked() {
        let mut out = Vec::new();
        let c = AnalysisConfig {
            axes: vec!["x".into(), "x".into()],
            axis: "w".into(),
            centre_kpc: vec![1.0, 2.0],
            ..Default::default()
        };
        c.check(&mut out);
        let keys: Vec<_> = out.iter().map(|p| p.key.as_str()).collect();
        assert_eq!(keys, ["analysis.axes", "analysis.axis", "analysis.centre_kpc"]);
        assert!(out[0].message.contains("twice"), "{}", out[0].message);
    }
}
