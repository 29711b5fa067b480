//! Table B1: 20 cases, 1,000 seeds each, in both start modes; per case the distribution of the
//! convergence iteration and of the maximum offsets at convergence, against the paper's one run,
//! and the noise-free offsets that explain the iteration counts.

use std::collections::BTreeMap;

use super::markdown::{f6, f6o, int, pct, pct_f, quantile, Table};
use super::paper::{B1Case, TABLE_B1};
use super::run::{run_all, RunRecord, TrialRecord};
use super::ReproduceError;
use crate::experiment::{ExperimentSpec, PoseSource};
use crate::localization::{LoopConfig, StartFlags, StartMode};

/// `max(|x|, |y|, |z|)` (mm) and `max(|gamma|, |beta|, |alpha|)` (deg): the paper's "maximum
/// offset" columns.
pub(crate) fn max_offsets(o: &[f64; 6]) -> (f64, f64) {
    let m = |s: &[f64]| s.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    (m(&o[..3]), m(&o[3..]))
}

/// The noise-free trial of a case (sigma = 0, measured four times).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct NoiseFree {
    /// First measurement within tolerance.
    pub converged_at: Option<usize>,
    /// Maximum offsets at measurement 3 over their tolerances (mm axes, angles).
    pub k3_over_tolerance: Option<(f64, f64)>,
}

/// One case over its seeds.
pub(crate) struct CaseStats {
    pub label: String,
    pub paper: B1Case,
    pub flags: StartFlags,
    pub seeds: u64,
    /// Convergence iteration -> seeds.
    pub histogram: BTreeMap<usize, u64>,
    /// Outcome name -> seeds, for the trials that did not converge.
    pub failures: BTreeMap<&'static str, u64>,
    /// Maximum offsets at the converging measurement, ascending.
    pub max_mm: Vec<f64>,
    pub max_deg: Vec<f64>,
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
pub(crate) struct B1Mode {
    pub mode: StartMode,
    pub run: RunRecord,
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

    pub fn seeds(&self) -> u64 {
        self.cases.iter().map(|c| c.seeds).sum()
    }

    pub fn render(&self) -> String {
        let mut t = Table::new(&[
            "case",
            "start",
            ">paper: k",
            ">paper: max offset (mm, deg)",
            ">k <= 3",
            ">k = 4",
            ">k >= 5",
            ">not conv.",
            ">seeds at paper's k",
            ">max mm: median / p95",
            ">max deg: median / p95",
            ">paper's value: rank (mm, deg)",
        ]);
        for c in &self.cases {
            let [a, b, d, e] = c.buckets();
            let rank = c
                .paper_rank()
                .map_or("-".into(), |(m, g)| format!("{}, {}", pct_f(m), pct_f(g)));
            t.row(vec![
                c.label.clone(),
                flags(&c.flags),
                c.paper.iterations.to_string(),
                format!(
                    "{}, {}",
                    f6(c.paper.max_offset_mm),
                    f6(c.paper.max_offset_deg)
                ),
                pct(a, c.seeds),
                pct(b, c.seeds),
                pct(d, c.seeds),
                pct(e, c.seeds),
                pct(c.at_paper_count(), c.seeds),
                format!(
                    "{} / {}",
                    f6o(quantile(&c.max_mm, 0.5)),
                    f6o(quantile(&c.max_mm, 0.95))
                ),
                format!(
                    "{} / {}",
                    f6o(quantile(&c.max_deg, 0.5)),
                    f6o(quantile(&c.max_deg, 0.95))
                ),
                rank,
            ]);
        }
        let n = self.seeds();
        let [a, b, d, e] = self.buckets();
        let at_paper: u64 = self.cases.iter().map(|c| c.at_paper_count()).sum();
        let mut all_mm: Vec<f64> = self.cases.iter().flat_map(|c| c.max_mm.clone()).collect();
        let mut all_deg: Vec<f64> = self.cases.iter().flat_map(|c| c.max_deg.clone()).collect();
        all_mm.sort_by(f64::total_cmp);
        all_deg.sort_by(f64::total_cmp);
        t.row(vec![
            format!("all ({} seeds)", int(n)),
            String::new(),
            String::new(),
            String::new(),
            pct(a, n),
            pct(b, n),
            pct(d, n),
            pct(e, n),
            pct(at_paper, n),
            format!(
                "{} / {}",
                f6o(quantile(&all_mm, 0.5)),
                f6o(quantile(&all_mm, 0.95))
            ),
            format!(
                "{} / {}",
                f6o(quantile(&all_deg, 0.5)),
                f6o(quantile(&all_deg, 0.95))
            ),
            String::new(),
        ]);
        t.render()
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

/// `J` beyond the joint limits, `S` beyond a singularity from home, `-` neither.
pub(crate) fn flags(f: &StartFlags) -> String {
    let mut s = String::new();
    if f.beyond_joint_limits {
        s.push('J');
    }
    if f.beyond_singularity {
        s.push('S');
    }
    if s.is_empty() {
        s.push('-');
    }
    s
}

/// The noise-free table of both modes side by side.
pub(crate) fn render_noise_free(exact: &B1Mode, home: &B1Mode) -> String {
    let mut t = Table::new(&[
        "case",
        "start",
        ">paper: k",
        ">exact: noise-free k",
        ">exact: k = 3 max offset / tolerance (mm, deg)",
        ">from home: noise-free k",
        ">from home: k = 3 max offset / tolerance (mm, deg)",
    ]);
    let k = |n: &NoiseFree| n.converged_at.map_or("> 4".into(), |k| k.to_string());
    let r = |n: &NoiseFree| {
        n.k3_over_tolerance
            .map_or("-".into(), |(m, d)| format!("{m:.2}, {d:.2}"))
    };
    for (a, b) in exact.cases.iter().zip(&home.cases) {
        t.row(vec![
            a.label.clone(),
            flags(&a.flags),
            a.paper.iterations.to_string(),
            k(&a.noise_free),
            r(&a.noise_free),
            k(&b.noise_free),
            r(&b.noise_free),
        ]);
    }
    t.render()
}
