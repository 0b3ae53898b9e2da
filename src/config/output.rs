//! `[output]`: snapshots, energies, checkpoints.
use super::{above, at_least, range, Problem};

fn redshifts_ok(v: &[f64]) -> Result<(), String> {
    match v.iter().find(|z| !(z.is_finite() && **z >= 0.0)) {
        Some(z) => Err(format!("{z} is not a redshift; every value must be finite and >= 0")),
        None => Ok(()),
    }
}

crate::section! {
    /// Output.
    pub struct OutputConfig("output") {
        /// Output directory (the command line's --out overrides it).
        dir: String = "out".to_string();
        /// Number of snapshots written over the run (evenly in time, or in ln a for cosmological runs), besides the initial one.
        n_snapshots: usize = 5, range(0, 100000);
        /// Explicit output redshifts for cosmological runs, each in [z_final, z_init) (overrides n_snapshots when not empty).
        redshifts: Vec<f64> = Vec::new(), redshifts_ok;
        /// Wall-clock minutes between restart checkpoints.
        checkpoint_minutes: f64 = 10.0, above(0.0);
        /// Overwrite existing snapshots in the output directory (otherwise refuse).
        force: bool = false;
        /// Minimum interval between progress log lines in seconds (when not on a terminal).
        log_interval_s: f64 = 10.0, at_least(0.0);
    }
}

impl OutputConfig {
    /// Cross-check of `redshifts` against the run's range: every value must lie in
    /// `[z_final, z_init)` (the initial snapshot at z_init is always written), none twice.
    /// Values outside are refused rather than dropped, so a requested output cannot go missing.
    pub fn check_redshifts(&self, z_init: f64, z_final: f64, out: &mut Vec<Problem>) {
        let mut seen: Vec<f64> = Vec::new();
        for &z in &self.redshifts {
            let message = if !(z >= z_final && z < z_init) {
                format!(
                    "{z} is outside the run's range; allowed: cosmology.z_final = {z_final} <= z < cosmology.z_init = {z_init} \
                     (the initial snapshot at z_init is always written)"
                )
            } else if seen.contains(&z) {
                format!("{z} is listed twice")
            } else {
                seen.push(z);
                continue;
            };
            out.push(Problem { key: "output.redshifts".into(), value: format!("{:?}", self.redshifts), message });
        }
    }
}
