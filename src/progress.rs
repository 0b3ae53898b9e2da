//! Progress reporting for long runs: an indicatif bar with ETA on a terminal, plain log lines
//! (at most one per `interval`) otherwise.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// Reports progress of a quantity running from `start` to `end` (time, or ln a).
pub struct Progress {
    bar: Option<ProgressBar>,
    start: f64,
    end: f64,
    /// Fraction already done when this process began (non-zero after a restart): the ETA
    /// extrapolates from the progress made since, not from the whole run.
    resumed: f64,
    began: Instant,
    last_log: Instant,
    interval: Duration,
}

const SCALE: f64 = 10_000.0;

impl Progress {
    /// A reporter; `quiet` suppresses everything.
    pub fn new(start: f64, end: f64, interval_s: f64, quiet: bool) -> Self {
        let quiet = quiet || !crate::parallel::is_root(); // rank 0 reports for all
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::new(SCALE as u64);
            b.set_style(
                ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {percent:>3}% ETA {eta_precise} {msg}")
                    .expect("valid template")
                    .progress_chars("=> "),
            );
            b
        });
        let now = Instant::now();
        Self {
            bar,
            start,
            end,
            resumed: 0.0,
            began: now,
            last_log: now,
            interval: Duration::from_secs_f64(interval_s.max(0.0)),
        }
    }

    /// Mark `current` as where this process picked the run up (a restart), so that the ETA
    /// counts only the progress made since.
    pub fn resume_at(mut self, current: f64) -> Self {
        self.resumed = self.fraction(current);
        if let Some(b) = &self.bar {
            b.set_position((self.resumed * SCALE) as u64);
            b.reset_eta();
        }
        self
    }

    /// Fraction done in [0, 1].
    fn fraction(&self, current: f64) -> f64 {
        let span = self.end - self.start;
        if span == 0.0 {
            1.0
        } else {
            ((current - self.start) / span).clamp(0.0, 1.0)
        }
    }

    /// Seconds left, extrapolated linearly from the wall time elapsed since this process began
    /// and the progress made in it.
    pub fn eta_s(&self, current: f64) -> Option<f64> {
        let f = self.fraction(current);
        let done = f - self.resumed;
        (done > 0.0).then(|| self.began.elapsed().as_secs_f64() * (1.0 - f) / done)
    }

    /// Report the current position with a message such as "step 120 z=3.2".
    pub fn update(&mut self, current: f64, msg: &str) {
        let f = self.fraction(current);
        if let Some(b) = &self.bar {
            b.set_position((f * SCALE) as u64);
            b.set_message(msg.to_string());
        } else if self.last_log.elapsed() >= self.interval {
            self.last_log = Instant::now();
            let eta = self.eta_s(current).map(|s| format!("{s:.0} s")).unwrap_or_else(|| "?".into());
            log::info!("{:5.1}% {msg}, elapsed {:.0} s, ETA {eta}", 100.0 * f, self.began.elapsed().as_secs_f64());
        }
    }

    /// Finish the bar.
    pub fn finish(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.finish_with_message(msg.to_string());
        } else {
            log::info!("done: {msg}, {:.1} s", self.began.elapsed().as_secs_f64());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_extrapolates_linearly() {
        let p = Progress::new(0.0, 10.0, 1.0, true);
        assert_eq!(p.fraction(5.0), 0.5);
        assert_eq!(p.fraction(20.0), 1.0);
        assert!(p.eta_s(0.0).is_none());
        std::thread::sleep(Duration::from_millis(20));
        let eta = p.eta_s(5.0).unwrap();
        assert!((0.015..1.0).contains(&eta), "{eta}");
    }

    #[test]
    fn eta_after_a_restart_counts_only_the_progress_since() {
        // Picked up at 40%: after 20 ms the run reached 50%, so 10% took 20 ms and 50% remain.
        let p = Progress::new(0.0, 10.0, 1.0, true).resume_at(4.0);
        assert!(p.eta_s(4.0).is_none());
        std::thread::sleep(Duration::from_millis(20));
        let eta = p.eta_s(5.0).unwrap();
        assert!((0.095..5.0).contains(&eta), "{eta}: a whole-run extrapolation would give ~0.02 s");
    }
}
