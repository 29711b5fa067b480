//! Progress of `losloc run` on stderr: a bar (whole trials/s, elapsed, ETA) on a terminal, hidden
//! elsewhere or with `--quiet`; with `--log-every SECONDS`, plain lines instead, terminal or not
//! (for batch logs such as Slurm's `shard-K.out`); and the end-of-run lines on a terminal.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use indicatif::{HumanCount, HumanDuration, ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How progress is shown.
pub struct Progress {
    bar: ProgressBar,
    lines: Option<Lines>,
}

/// Plain progress lines: the first when a chunk first completes, then one per interval.
struct Lines {
    total: u64,
    done: AtomicU64,
    started: Instant,
    every: Duration,
    /// When the last line was printed (`None` before the first).
    last: Mutex<Option<Instant>>,
}

/// Whether the person at the terminal sees progress and end-of-run lines.
pub fn on_terminal(quiet: bool) -> bool {
    !quiet && std::io::stderr().is_terminal()
}

impl Progress {
    /// Progress over `total` trials: lines every `log_every` when given, else a bar on a terminal
    /// unless `quiet`, else nothing.
    pub fn new(total: u64, quiet: bool, log_every: Option<Duration>) -> Progress {
        let lines = log_every.map(|every| Lines {
            total,
            done: AtomicU64::new(0),
            started: Instant::now(),
            every,
            last: Mutex::new(None),
        });
        let bar = if lines.is_some() || !on_terminal(quiet) {
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden())
        } else {
            bar(total)
        };
        Progress { bar, lines }
    }

    /// `n` more trials are done (called from worker threads, once per chunk).
    pub fn inc(&self, n: u64) {
        self.bar.inc(n);
        if let Some(l) = &self.lines {
            let done = l.done.fetch_add(n, Ordering::Relaxed) + n;
            l.maybe_print(done);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Lines {
    fn maybe_print(&self, done: u64) {
        let Ok(mut last) = self.last.try_lock() else {
            return; // another worker is printing
        };
        let now = Instant::now();
        if last.is_some_and(|t| now.duration_since(t) < self.every) {
            return;
        }
        *last = Some(now);
        crate::stdio::note!("{}", self.line(done, now.duration_since(self.started)));
    }

    fn line(&self, done: u64, elapsed: Duration) -> String {
        let secs = elapsed.as_secs_f64();
        let rate = if secs > 0.0 { done as f64 / secs } else { 0.0 };
        let eta = if rate > 0.0 {
            let left = self.total.saturating_sub(done) as f64 / rate;
            // Beyond about 10^10 years a duration is not worth printing.
            if left < 3e17 {
                HumanDuration(Duration::from_secs_f64(left)).to_string()
            } else {
                "never".to_string()
            }
        } else {
            "unknown".to_string()
        };
        format!(
            "progress: {}/{} trials ({:.1}%), {} trials/s, elapsed {}, ETA {eta}",
            HumanCount(done),
            HumanCount(self.total),
            100.0 * done as f64 / self.total.max(1) as f64,
            HumanCount(rate.round() as u64),
            HumanDuration(elapsed),
        )
    }
}

/// A visible bar over `total` trials.
fn bar(total: u64) -> ProgressBar {
    let pb = ProgressBar::new(total);
    let rate = |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
        let _ = write!(w, "{} trials/s", HumanCount(s.per_sec().round() as u64));
    };
    let style = ProgressStyle::with_template(
        "{bar:40} {human_pos}/{human_len} trials  {rate}  elapsed {elapsed}  ETA {eta}",
    )
    .map(|s| s.with_key("rate", rate))
    .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb
}

/// The end-of-run lines of `losloc run -o PATH` on a terminal: what was written, and the headline.
pub fn end_of_run(
    written: &[&std::path::Path],
    trials: u64,
    converged: u64,
    mean_measurements: Option<f64>,
    wall_s: f64,
) -> String {
    let files: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    let share = if trials > 0 {
        format!("{:.1}%", 100.0 * converged as f64 / trials as f64)
    } else {
        "-".to_string()
    };
    let mean = mean_measurements.map_or("-".to_string(), |m| format!("{m:.2}"));
    format!(
        "wrote {}\n{} trials: {share} converged, mean {mean} measurements to converge, {:.2} s wall\n",
        files.join(" and "),
        HumanCount(trials),
        wall_s
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_give_whole_rates_and_an_eta() {
        let l = Lines {
            total: 10_000,
            done: AtomicU64::new(0),
            started: Instant::now(),
            every: Duration::from_secs(1),
            last: Mutex::new(None),
        };
        let s = l.line(2_500, Duration::from_secs(2));
        assert_eq!(
            s,
            "progress: 2,500/10,000 trials (25.0%), 1,250 trials/s, elapsed 2 seconds, ETA 6 seconds"
        );
        let huge = Lines {
            total: 1_000_000_000_000_000_000,
            ..l
        };
        let s = huge.line(1024, Duration::from_secs(1));
        assert!(s.contains(" 1,024 trials/s, "), "{s}");
        assert!(s.ends_with("ETA 30966594 years"), "{s}");
        // A rate so low that the ETA would not fit a duration.
        let s = huge.line(1, Duration::from_secs(100));
        assert!(s.ends_with("ETA never"), "{s}");
    }

    #[test]
    fn the_headline_names_the_file_and_the_figures() {
        let s = end_of_run(
            &[std::path::Path::new("out.json")],
            2000,
            1990,
            Some(3.456),
            1.5,
        );
        assert_eq!(
            s,
            "wrote out.json\n2,000 trials: 99.5% converged, mean 3.46 measurements to converge, 1.50 s wall\n"
        );
    }
}
