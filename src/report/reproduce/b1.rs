//! Table B1: 20 cases, 1,000 seeds each, in both start modes; per case the distribution of the
//! convergence iteration and of the maximum offsets at convergence, against the paper's one run,
//! and the noise-free offsets that explain the iteration counts.

use std::collections::BTreeMap;

use super::paper::{B1Case, TABLE_B1};
use super::run::{run_all, RunRecord, TrialRecord};
use super::ReproduceError;
use crate::experiment::{ExperimentSpec, PoseSource};
use crate::localization::{LoopConfig, StartFlags, StartMode};

/// `max(|x|, |y|, |z|)` (mm) and `max(|gamma|, |beta|, |alpha|)` (deg): the paper's "maximum
/// offset" columns.
pub fn max_offsets(o: &[f64; 6]) -> (f64, f64) {
    let m = |s: &[f64]| s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (m(&o[..3]), m(&o[3..]))
}

/// The noise-free trial of a case (sigma = 0, measured four times).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NoiseFree {
    /// First measurement within tolerance.
    pub converged_at: Option<usize>,
    /// Maximum offsets at measurement 3 over their tolerances (mm axes, angles).
    pub k3_over_tolerance: Option<(f64, f64)>,
}

/// One case over its seeds.
#[derive(Clone, Debug)]
pub struct CaseStats {
    /// The case's label (`B1-1` ..).
    pub label: String,
    /// The paper's row.
    pub paper: B1Case,
    /// Where the start pose lies (beyond the joint limits, beyond a singularity from home).
    pub flags: StartFlags,
    /// Seeds run.
    pub seeds: u64,
    /// Convergence iteration -> seeds.
    pub histogram: BTreeMap<usize, u64>,
    /// Outcome name -> seeds, for the trials that did not converge.
    pub failures: BTreeMap<&'static str, u64>,
    /// Maximum offsets (mm) at the converging measurement, ascending.
    pub max_mm: Vec<f64>,
    /// The same in deg, ascending.
    pub max_deg: Vec<f64>,
    /// The case without noise.
    pub noise_free: NoiseFree,
}

impl CaseStats {
    fn new(label: String, paper: B1Case, trials: &[TrialRecord], noise_free: NoiseFree) -> Self {
        let mut s = CaseStats {
            label,
            paper,
            flags: trials
                .first()
                .map(|t| t.result.start_flags)
                .unwrap_or_default(),
            seeds: trials.len() as u64,
            histogram: BTreeMap::new(),
            failures: BTreeMap::new(),
            max_mm: Vec::new(),
            max_deg: Vec::new(),
            noise_free,
        };
        for t in trials {
            match t.result.converged_at {
                Some(k) => {
                    *s.histogram.entry(k).or_default() += 1;
                    if let Some(o) = t.offsets.get(k - 1) {
                        let (mm, deg) = max_offsets(o);
                        s.max_mm.push(mm);
                        s.max_deg.push(deg);
                    }
                }
                None => *s.failures.entry(t.result.outcome.name()).or_default() += 1,
            }
        }
        s.max_mm.sort_by(f64::total_cmp);
        s.max_deg.sort_by(f64::total_cmp);
        s
    }

    fn count(&self, keep: impl Fn(usize) -> bool) -> u64 {
        self.histogram
            .iter()
            .filter(|(k, _)| keep(**k))
            .map(|(_, c)| c)
            .sum()
    }

    /// Seeds converging at 3 or fewer, at 4, at 5 or more, and not converging.
    pub fn buckets(&self) -> [u64; 4] {
        let converged = self.count(|_| true);
        [
            self.count(|k| k <= 3),
            self.count(|k| k == 4),
            self.count(|k| k >= 5),
            self.seeds - converged,
        ]
    }

    /// Seeds converging at exactly the paper's count.
    pub fn at_paper_count(&self) -> u64 {
        self.count(|k| k == self.paper.iterations as usize)
    }

    /// The most common convergence iteration (the smaller on a tie).
    pub fn modal(&self) -> Option<usize> {
        let best = self.histogram.values().copied().max()?;
        self.histogram
            .iter()
            .find(|(_, c)| **c == best)
            .map(|(k, _)| *k)
    }

    /// The larger of the noise-free maximum offsets at measurement 3 over their tolerances;
    /// infinite when the trial had no measurement 3.
    pub fn noise_free_ratio(&self) -> f64 {
        self.noise_free
            .k3_over_tolerance
            .map_or(f64::INFINITY, |(m, d)| m.max(d))
    }

    /// Share of converged seeds whose maximum offset is at most the paper's (mm, deg).
    pub fn paper_rank(&self) -> Option<(f64, f64)> {
        let n = self.max_mm.len();
        if n == 0 {
            return None;
        }
        let le = |v: &[f64], p: f64| v.iter().filter(|x| **x <= p).count() as f64 / n as f64;
        Some((
            le(&self.max_mm, self.paper.max_offset_mm),
            le(&self.max_deg, self.paper.max_offset_deg),
        ))
    }
}

/// Table B1 in one start mode.
#[derive(Clone, Debug)]
pub struct B1Mode {
    /// The start mode.
    pub mode: StartMode,
    /// Every trial of the mode and its summary.
    pub run: RunRecord,
    /// The cases, in the paper's order.
    pub cases: Vec<CaseStats>,
}

fn check_cases(spec: &ExperimentSpec) -> Result<(Vec<String>, u64), ReproduceError> {
    let PoseSource::Cases(c) = &spec.poses else {
        return Err(ReproduceError::Experiment(format!(
            "{}: not a list of cases",
            spec.name
        )));
    };
    let same = c.cases.len() == TABLE_B1.len()
        && c.cases
            .iter()
            .zip(&TABLE_B1)
            .all(|(a, b)| a.start == b.start && a.desired == b.desired);
    if !same {
        return Err(ReproduceError::Experiment(format!(
            "{}: the cases are not Table B1's",
            spec.name
        )));
    }
    let labels = c
        .cases
        .iter()
        .enumerate()
        .map(|(i, k)| k.label.clone().unwrap_or_else(|| format!("B1-{}", i + 1)))
        .collect();
    Ok((labels, c.repeats))
}

fn noise_free(spec: &ExperimentSpec, threads: usize) -> Result<Vec<NoiseFree>, ReproduceError> {
    let mut s = spec.clone();
    s.name = format!("{}-noise-free", spec.name);
    s.actuation.sigma_um = 0.0;
    s.r#loop.run_all = true;
    s.r#loop.max_iterations = 4;
    if let PoseSource::Cases(c) = &mut s.poses {
        c.repeats = 1;
    }
    s.trials = TABLE_B1.len() as u64;
    let cfg: LoopConfig = s.localizer().config;
    let run = run_all(&s, threads).map_err(ReproduceError::Run)?;
    Ok(run
        .trials
        .iter()
        .map(|t| NoiseFree {
            converged_at: t.result.converged_at,
            k3_over_tolerance: t.offsets.get(2).map(|o| {
                let (mm, deg) = max_offsets(o);
                (mm / cfg.tolerance_mm, deg / cfg.tolerance_deg)
            }),
        })
        .collect())
}

impl B1Mode {
    /// Runs `spec` (Table B1's cases) in start mode `mode`, and its noise-free view, on
    /// `threads` worker threads (0: all cores).
    ///
    /// # Errors
    /// The experiment is not Table B1's, or a batch failed.
    pub fn compute(
        spec: &ExperimentSpec,
        mode: StartMode,
        threads: usize,
    ) -> Result<B1Mode, ReproduceError> {
        let mut spec = spec.clone();
        spec.r#loop.start_mode = mode;
        if mode != StartMode::Exact {
            spec.name = format!("{}-{}", spec.name, mode.name());
        }
        let (labels, repeats) = check_cases(&spec)?;
        let free = noise_free(&spec, threads)?;
        let run = run_all(&spec, threads).map_err(ReproduceError::Run)?;
        let cases = run
            .trials
            .chunks(repeats.max(1) as usize)
            .zip(labels)
            .zip(TABLE_B1.iter().zip(free))
            .map(|((trials, label), (paper, nf))| CaseStats::new(label, *paper, trials, nf))
            .collect();
        Ok(B1Mode { mode, run, cases })
    }

    /// Cases whose most common convergence iteration is the paper's count.
    pub fn matching_cases(&self) -> usize {
        self.cases
            .iter()
            .filter(|c| c.modal() == Some(c.paper.iterations as usize))
            .count()
    }

    /// The chance that one seed per case gives the paper's count in all 20 cases.
    pub fn chance_all_match(&self) -> f64 {
        self.cases
            .iter()
            .map(|c| c.at_paper_count() as f64 / c.seeds.max(1) as f64)
            .product()
    }

    /// All seeds of all cases: converging at <= 3, 4, >= 5, and not converging.
    pub fn buckets(&self) -> [u64; 4] {
        let mut b = [0; 4];
        for c in &self.cases {
            for (t, v) in b.iter_mut().zip(c.buckets()) {
                *t += v;
            }
        }
        b
    }

    /// Seeds run, over all cases.
    pub fn seeds(&self) -> u64 {
        self.cases.iter().map(|c| c.seeds).sum()
    }

    /// The maximum offsets at convergence of every converged seed of every case, ascending
    /// (mm, deg).
    pub fn pooled_max_offsets(&self) -> (Vec<f64>, Vec<f64>) {
        let mut mm: Vec<f64> = self.cases.iter().flat_map(|c| c.max_mm.clone()).collect();
        let mut deg: Vec<f64> = self.cases.iter().flat_map(|c| c.max_deg.clone()).collect();
        mm.sort_by(f64::total_cmp);
        deg.sort_by(f64::total_cmp);
        (mm, deg)
    }

    /// Cases whose paper value lies within losloc's 5-95% range of the maximum offset at
    /// convergence, (mm, deg).
    pub fn paper_inside_5_95(&self) -> (usize, usize) {
        let ranks: Vec<(f64, f64)> = self.cases.iter().filter_map(|c| c.paper_rank()).collect();
        let count = |f: fn(&(f64, f64)) -> f64| {
            ranks
                .iter()
                .filter(|r| (0.05..=0.95).contains(&f(r)))
                .count()
        };
        (count(|r| r.0), count(|r| r.1))
    }

    /// Outcomes of the seeds that did not converge, over all cases.
    pub fn failures(&self) -> BTreeMap<&'static str, u64> {
        let mut out = BTreeMap::new();
        for c in &self.cases {
            for (k, v) in &c.failures {
                *out.entry(*k).or_default() += v;
            }
        }
        out
    }
}

/// The element of rank `floor(q (n - 1))` of `sorted` (ascending), the rank convention of the
/// summaries' quantiles; none for an empty slice.
pub fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    if sorted.is_empty() {
        return None;
    }
    let rank = (q * (sorted.len() - 1) as f64).floor() as usize;
    sorted.get(rank.min(sorted.len() - 1)).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantile_uses_the_floor_rank() {
        let v = [1.0, 2.0, 3.0, 4.0, 5.0];
        assert_eq!(quantile(&v, 0.5), Some(3.0));
        assert_eq!(quantile(&v, 0.95), Some(4.0));
        assert_eq!(quantile(&v, 1.0), Some(5.0));
        assert_eq!(quantile(&[], 0.5), None);
    }
}
