//! Run configuration: one typed TOML schema for the whole run.
//!
//! Each section lives in its own file and is declared with [`section!`](crate::section), which
//! gives every key a default, a one-line doc and its allowed range. [`Config::load`] reports
//! *every* problem of a file (unknown keys, wrong types, out-of-range values) with file, line,
//! key, value and what is allowed; [`Config::default_toml`] prints the complete commented file.

mod analysis;
mod cosmology;
mod gravity;
mod ic;
mod mhd;
mod output;
mod run;
mod section;
mod sph;
mod timestep;

pub use analysis::{parse_axis_name, AnalysisConfig, BeamShape, MapWidth};
pub use cosmology::{CosmologyConfig, TransferKind};
pub use gravity::{BoundarySoftening, GravityConfig, Opening, SofteningKernel, Solver};
pub use ic::{Axis, IcConfig, IcKind, ResimSelect, SeedField};
pub use mhd::{ForceForm, MhdConfig, ResistivitySignal, TensileCorrection};
pub use output::OutputConfig;
pub use run::{RunConfig, Units};
pub use section::{above, at_least, range, Problem};
pub use sph::{KernelKind, SphConfig, ViscosityForm};
pub use timestep::TimestepConfig;

use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The complete configuration of a run.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// `[run]`
    pub run: RunConfig,
    /// `[cosmology]`
    pub cosmology: CosmologyConfig,
    /// `[ic]`
    pub ic: IcConfig,
    /// `[sph]`
    pub sph: SphConfig,
    /// `[mhd]`
    pub mhd: MhdConfig,
    /// `[gravity]`
    pub gravity: GravityConfig,
    /// `[timestep]`
    pub timestep: TimestepConfig,
    /// `[output]`
    pub output: OutputConfig,
    /// `[analysis]`
    pub analysis: AnalysisConfig,
}

/// Every section: name, one-line doc, key docs. The order is the order of the printed file.
type SectionDocs = (&'static str, &'static str, Vec<(&'static str, String)>);

fn sections() -> Vec<SectionDocs> {
    vec![
        (RunConfig::SECTION, "What is simulated and for how long.", RunConfig::docs()),
        (CosmologyConfig::SECTION, "Background cosmology (paper: EdS, H0 = 50).", CosmologyConfig::docs()),
        (IcConfig::SECTION, "Initial conditions.", IcConfig::docs()),
        (SphConfig::SECTION, "SPH hydrodynamics (paper section 2.2, eqs. 3-7).", SphConfig::docs()),
        (MhdConfig::SECTION, "Ideal MHD (paper section 2.3, eqs. 8-13).", MhdConfig::docs()),
        (GravityConfig::SECTION, "Self-gravity (paper eq. 2).", GravityConfig::docs()),
        (TimestepConfig::SECTION, "Individual hierarchical time steps.", TimestepConfig::docs()),
        (OutputConfig::SECTION, "Snapshots, energies and checkpoints.", OutputConfig::docs()),
        (AnalysisConfig::SECTION, "Synthetic observations.", AnalysisConfig::docs()),
    ]
}

/// Why a configuration could not be loaded: every problem found, with where it is.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read parameter file {file}")]
    Io {
        /// Path.
        file: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// The file (or a --set override) has problems.
    #[error("{}", format_problems(.file, .problems))]
    Invalid {
        /// File (or `<command line>` / `<defaults>`).
        file: String,
        /// Each problem with its line (when known).
        problems: Vec<(Option<usize>, Problem)>,
    },
}

fn format_problems(file: &str, problems: &[(Option<usize>, Problem)]) -> String {
    let mut s = format!("{} problem(s) in {file}:", problems.len());
    for (line, p) in problems {
        let at = line.map(|l| format!("{file}:{l}: ")).unwrap_or_default();
        let _ = write!(s, "\n  {at}{} = {}: {}", p.key, p.value, p.message);
    }
    s
}

impl Config {
    /// Load a parameter file (or the defaults when `path` is `None`), apply `--set key=value`
    /// overrides, and validate. Every problem is reported, not just the first.
    pub fn load(path: Option<&Path>, sets: &[String]) -> Result<Config, ConfigError> {
        let (text, file) = match path {
            Some(p) => (
                std::fs::read_to_string(p).map_err(|source| ConfigError::Io { file: p.to_path_buf(), source })?,
                p.display().to_string(),
            ),
            None => (String::new(), "<defaults>".to_string()),
        };
        Self::from_str_with(&text, &file, sets)
    }

    /// Parse TOML text (named `file` in messages), apply overrides, validate.
    pub fn from_str_with(text: &str, file: &str, sets: &[String]) -> Result<Config, ConfigError> {
        let invalid = |problems| ConfigError::Invalid { file: file.to_string(), problems };
        let mut table: toml::Table = match text.parse() {
            Ok(t) => t,
            Err(e) => {
                let line = e.span().map(|s| line_of_offset(text, s.start));
                let p = Problem { key: "<syntax>".into(), value: String::new(), message: e.message().to_string() };
                return Err(invalid(vec![(line, p)]));
            }
        };
        let mut problems = Vec::new();
        for set in sets {
            if let Err(p) = apply_set(&mut table, set) {
                problems.push((None, p));
            }
        }
        let key_problems = check_keys(&table, text);
        // Drop the keys already reported so the range checks of the rest still run: every
        // problem of the file is reported at once.
        for (_, p) in &key_problems {
            match p.key.split_once('.') {
                Some((sec, key)) => {
                    if let Some(t) = table.get_mut(sec).and_then(|v| v.as_table_mut()) {
                        t.remove(key);
                    }
                }
                None => {
                    table.remove(&p.key);
                }
            }
        }
        problems.extend(key_problems);
        let cfg: Config = match toml::Value::Table(table).try_into() {
            Ok(cfg) => cfg,
            Err(e) => {
                let e: toml::de::Error = e;
                problems.push((
                    None,
                    Problem { key: "<file>".into(), value: String::new(), message: e.message().to_string() },
                ));
                return Err(invalid(problems));
            }
        };
        let mut range_problems = Vec::new();
        cfg.check(&mut range_problems);
        problems.extend(range_problems.into_iter().map(|p| (find_line(text, &p.key), p)));
        if !problems.is_empty() {
            return Err(invalid(problems));
        }
        Ok(cfg)
    }

    /// Range and cross-section consistency checks.
    pub fn check(&self, out: &mut Vec<Problem>) {
        self.run.check(out);
        self.cosmology.check(out);
        self.ic.check(out);
        self.sph.check(out);
        self.mhd.check(out);
        self.gravity.check(out);
        self.timestep.check(out);
        self.output.check(out);
        self.analysis.check(out);
        if self.run.cosmological && self.cosmology.z_final >= self.cosmology.z_init {
            out.push(Problem {
                key: "cosmology.z_final".into(),
                value: self.cosmology.z_final.to_string(),
                message: format!("must be below cosmology.z_init = {}", self.cosmology.z_init),
            });
        }
        if self.run.cosmological {
            self.output.check_redshifts(self.cosmology.z_init, self.cosmology.z_final, out);
        }
        if !self.run.cosmological && self.run.t_end <= self.run.t_begin {
            out.push(Problem {
                key: "run.t_end".into(),
                value: self.run.t_end.to_string(),
                message: format!("must be after run.t_begin = {}", self.run.t_begin),
            });
        }
    }

    /// The complete parameter file with every key, its value and its one-line doc.
    pub fn to_commented_toml(&self) -> String {
        let value = toml::Value::try_from(self).expect("config serialises");
        let mut s = String::from(
            "# frozenflux parameter file. Every key is listed with its value and a one-line doc.\n\
             # Lengths, masses, velocities are in the units of run.units (see README: Units).\n",
        );
        for (name, doc, docs) in sections() {
            let tbl = value.get(name).and_then(|v| v.as_table()).expect("section present");
            let _ = write!(s, "\n# {doc}\n[{name}]\n");
            for (key, kdoc) in docs {
                let v = tbl.get(key).map(|v| v.to_string()).unwrap_or_else(|| "<unset>".into());
                let _ = writeln!(s, "# {kdoc}\n{key} = {v}");
            }
        }
        s
    }

    /// The default parameter file, commented.
    pub fn default_toml() -> String {
        Config::default().to_commented_toml()
    }
}

/// 1-based line of a byte offset.
fn line_of_offset(text: &str, offset: usize) -> usize {
    text[..offset.min(text.len())].matches('\n').count() + 1
}

/// Line where `section.key` is written in `text`, if it is.
fn find_line(text: &str, dotted: &str) -> Option<usize> {
    let (sec, key) = dotted.split_once('.')?;
    let mut in_sec = false;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with('[') {
            in_sec = t.trim_matches(|c| c == '[' || c == ']').trim() == sec;
        } else if in_sec {
            if let Some((k, _)) = t.split_once('=') {
                if k.trim() == key {
                    return Some(i + 1);
                }
            }
        }
    }
    None
}

/// Per-key check of unknown sections/keys and wrong types, so every problem is found at once.
fn check_keys(table: &toml::Table, text: &str) -> Vec<(Option<usize>, Problem)> {
    let mut out = Vec::new();
    let known = sections();
    for (sec, val) in table {
        let Some((_, _, docs)) = known.iter().find(|(n, _, _)| n == sec) else {
            let names: Vec<_> = known.iter().map(|(n, _, _)| *n).collect();
            let line = text.lines().position(|l| l.trim().trim_matches(|c| c == '[' || c == ']').trim() == sec);
            out.push((
                line.map(|l| l + 1),
                Problem {
                    key: sec.clone(),
                    value: String::new(),
                    message: format!("unknown section; allowed: {}", names.join(", ")),
                },
            ));
            continue;
        };
        let Some(tbl) = val.as_table() else {
            out.push((
                None,
                Problem { key: sec.clone(), value: val.to_string(), message: "must be a [section] table".into() },
            ));
            continue;
        };
        for (key, v) in tbl {
            let dotted = format!("{sec}.{key}");
            let line = find_line(text, &dotted);
            if !docs.iter().any(|(k, _)| k == key) {
                let names: Vec<_> = docs.iter().map(|(k, _)| *k).collect();
                out.push((
                    line,
                    Problem {
                        key: dotted,
                        value: v.to_string(),
                        message: format!("unknown key; allowed in [{sec}]: {}", names.join(", ")),
                    },
                ));
                continue;
            }
            // Deserialize a config holding just this key: a type error names this key alone.
            let mut one = toml::Table::new();
            let mut inner = toml::Table::new();
            inner.insert(key.clone(), v.clone());
            one.insert(sec.clone(), toml::Value::Table(inner));
            if let Err(e) = toml::Value::Table(one).try_into::<Config>() {
                let doc = docs.iter().find(|(k, _)| k == key).map(|(_, d)| d.as_str()).unwrap_or("");
                out.push((
                    line,
                    Problem {
                        key: dotted,
                        value: v.to_string(),
                        message: format!("{} (expected: {doc})", e.message().trim()),
                    },
                ));
            }
        }
    }
    out
}

/// Apply one `section.key=value` override; the value is parsed as TOML, else taken as a string.
fn apply_set(table: &mut toml::Table, set: &str) -> Result<(), Problem> {
    let bad = |message: &str| Problem { key: set.to_string(), value: String::new(), message: message.to_string() };
    let (path, raw) = set.split_once('=').ok_or_else(|| bad("--set needs section.key=value"))?;
    let (sec, key) = path.trim().split_once('.').ok_or_else(|| bad("--set key must be section.key"))?;
    let raw = raw.trim();
    let value = format!("v = {raw}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(raw.to_string()));
    let entry = table.entry(sec.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
    let tbl = entry.as_table_mut().ok_or_else(|| bad("section is not a table"))?;
    tbl.insert(key.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn printed_defaults_parse_back_identically() {
        let text = Config::default_toml();
        let cfg = Config::from_str_with(&text, "defaults.toml", &[]).unwrap();
        assert_eq!(cfg, Config::default());
    }

    #[test]
    fn every_key_is_documented_and_printed() {
        let value = toml::Value::try_from(Config::default()).unwrap();
        let text = Config::default_toml();
        for (sec, _, docs) in sections() {
            let tbl = value.get(sec).unwrap().as_table().unwrap();
            // Keys with empty-vec defaults still serialise, so the sets must agree exactly.
            let mut keys: Vec<_> = tbl.keys().cloned().collect();
            keys.sort();
            let mut documented: Vec<_> = docs.iter().map(|(k, _)| k.to_string()).collect();
            documented.sort();
            assert_eq!(keys, documented, "section [{sec}]");
            for (k, d) in docs {
                assert!(!d.is_empty(), "{sec}.{k} has no doc");
                assert!(text.contains(&format!("\n{k} = ")), "{sec}.{k} not printed");
            }
        }
    }

    #[test]
    fn all_problems_reported_with_lines() {
        let text = "[sph]\ngamma = 0.5\nalpah = 1.0\n[gravity]\nsolver = \"grape\"\n[nonsense]\nx = 1\n";
        let err = Config::from_str_with(text, "bad.toml", &[]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("bad.toml:3: sph.alpah"), "{msg}");
        assert!(msg.contains("allowed in [sph]"), "{msg}");
        assert!(msg.contains("bad.toml:5: gravity.solver"), "{msg}");
        assert!(msg.contains("grape"), "{msg}");
        assert!(msg.contains("bad.toml:6: nonsense"), "{msg}");
    }

    #[test]
    fn out_of_range_values_name_key_value_and_range() {
        let text = "[sph]\ngamma = 0.5\n";
        let msg = Config::from_str_with(text, "r.toml", &[]).unwrap_err().to_string();
        assert!(msg.contains("r.toml:2: sph.gamma = 0.5: must be in [1.0001, 10]"), "{msg}");
    }

    #[test]
    fn wrong_type_is_reported() {
        let msg = Config::from_str_with("[run]\ndim = \"three\"\n", "t.toml", &[]).unwrap_err().to_string();
        assert!(msg.contains("t.toml:2: run.dim"), "{msg}");
    }

    #[test]
    fn set_overrides_keys() {
        let cfg = Config::from_str_with("", "x", &["sph.alpha=0.5".into(), "gravity.solver=direct".into()]).unwrap();
        assert_eq!(cfg.sph.alpha, 0.5);
        assert_eq!(cfg.gravity.solver, Solver::Direct);
        assert!(Config::from_str_with("", "x", &["sph.nokey=1".into()]).is_err());
        assert!(Config::from_str_with("", "x", &["nodot=1".into()]).is_err());
    }

    #[test]
    fn cosmological_redshift_order_checked() {
        let msg = Config::from_str_with("[cosmology]\nz_final = 20.0\n", "z.toml", &[]).unwrap_err().to_string();
        assert!(msg.contains("cosmology.z_final"), "{msg}");
    }
}
