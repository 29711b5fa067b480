//! Shards: the K-th (from 0) of N contiguous, chunk-aligned ranges of an experiment's trials, and
//! where K and N come from (a flag, a Slurm job array, a Kubernetes Indexed Job).
//!
//! An experiment of `T` trials has `C = ceil(T / CHUNK_SIZE)` chunks ([`CHUNK_SIZE`] = 1024).
//! Shard `K` of `N` runs chunks `[floor(K C / N), floor((K + 1) C / N))`, i.e. trials
//! `[floor(K C / N) * CHUNK_SIZE, min(floor((K + 1) C / N) * CHUNK_SIZE, T))`: the shards tile
//! the experiment, each holds `floor(C / N)` or `ceil(C / N)` whole chunks (the last chunk may be
//! short), and chunk `c` belongs to the largest `K` with `floor(K C / N) <= c`.
//! When `N > C` some shards hold no chunk: such a shard is allowed, runs nothing and writes a
//! summary of 0 trials (an empty `trial_range`) that merges like any other.
//!
//! Inside a Slurm job array (`sbatch --array=MIN-MAX`), `K = SLURM_ARRAY_TASK_ID -
//! SLURM_ARRAY_TASK_MIN` and `N = SLURM_ARRAY_TASK_COUNT`; the array must be contiguous (no
//! `:step`, no list with holes), which is checked against `SLURM_ARRAY_TASK_MAX` and
//! `SLURM_ARRAY_TASK_STEP` when they are set. Inside a Kubernetes Indexed Job, `K =
//! JOB_COMPLETION_INDEX` and `N` is given by `--shard-count` (the Job's `completions`).

use std::collections::BTreeMap;
use std::fmt;
use std::str::FromStr;

use crate::experiment::runner::CHUNK_SIZE;
use crate::summary::TrialRange;

/// Shard `index` of `count` (`index < count`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Shard {
    index: u64,
    count: u64,
}

/// Where a run's shard came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShardSource {
    /// `--shard K/N`.
    Flag,
    /// A Slurm job array (`SLURM_ARRAY_TASK_*`).
    Slurm,
    /// A Kubernetes Indexed Job (`JOB_COMPLETION_INDEX` and `--shard-count`).
    Kubernetes,
}

impl ShardSource {
    /// The name recorded under `timing.facts.shard_source`: `flag`, `slurm` or `k8s`.
    pub fn name(self) -> &'static str {
        match self {
            ShardSource::Flag => "flag",
            ShardSource::Slurm => "slurm",
            ShardSource::Kubernetes => "k8s",
        }
    }
}

/// A shard and how it was chosen, with the environment facts worth recording.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardChoice {
    /// The shard.
    pub shard: Shard,
    /// Where it came from.
    pub source: ShardSource,
    /// Facts to record under `timing.facts` (`shard`, `shard_source`, the scheduler's ids).
    pub facts: BTreeMap<String, String>,
}

/// A bad shard specification: the flag or variable, its value and why.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ShardError {
    /// `--shard` is not `K/N` with `0 <= K < N`.
    #[error("--shard '{value}': {reason}")]
    BadSpec {
        /// The text given.
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// An environment variable is malformed, missing or inconsistent.
    #[error("{name}='{value}': {reason}")]
    BadVariable {
        /// The variable.
        name: &'static str,
        /// Its value (empty when unset).
        value: String,
        /// Why it is rejected.
        reason: String,
    },
    /// `SLURM_ARRAY_TASK_ID` is set but another variable of the array is not.
    #[error("{name} is not set, but SLURM_ARRAY_TASK_ID is (a Slurm job array sets both)")]
    MissingVariable {
        /// The variable.
        name: &'static str,
    },
    /// `--shard-count` was given outside a Kubernetes Indexed Job.
    #[error(
        "--shard-count {count}: JOB_COMPLETION_INDEX is not set (not in a Kubernetes Indexed \
         Job); use --shard K/N elsewhere"
    )]
    CountWithoutIndex {
        /// The count given.
        count: u64,
    },
    /// `JOB_COMPLETION_INDEX` is set but `--shard-count` is not.
    #[error(
        "JOB_COMPLETION_INDEX='{index}' is set (a Kubernetes Indexed Job) but --shard-count is \
         not: give --shard-count N (the Job's completions), or --shard 0/1 to run every trial"
    )]
    IndexWithoutCount {
        /// The variable's value.
        index: String,
    },
}

fn parse_u64(s: &str) -> Option<u64> {
    // `u64::from_str` accepts a leading '+'; only plain digits are allowed here.
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    s.parse().ok()
}

impl Shard {
    /// Shard `index` of `count`; `None` unless `index < count`.
    pub fn new(index: u64, count: u64) -> Option<Shard> {
        (index < count).then_some(Shard { index, count })
    }

    /// K, from 0.
    pub fn index(self) -> u64 {
        self.index
    }

    /// N.
    pub fn count(self) -> u64 {
        self.count
    }

    /// The chunks `[first, end)` of this shard among `chunks` chunks.
    pub fn chunks(self, chunks: u64) -> (u64, u64) {
        let at = |k: u64| (u128::from(k) * u128::from(chunks) / u128::from(self.count)) as u64;
        (at(self.index), at(self.index + 1))
    }

    /// The trials of this shard of an experiment of `trials` trials.
    pub fn range(self, trials: u64) -> TrialRange {
        let chunks = trials.div_ceil(CHUNK_SIZE);
        let (first, end) = self.chunks(chunks);
        let trial = |c: u64| c.saturating_mul(CHUNK_SIZE).min(trials);
        TrialRange {
            start: trial(first),
            end: trial(end),
        }
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;

    /// `K/N`: two plain non-negative integers with `K < N`, nothing else.
    fn from_str(s: &str) -> Result<Shard, ShardError> {
        let bad = |reason: &str| ShardError::BadSpec {
            value: s.to_string(),
            reason: reason.to_string(),
        };
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| bad("expected K/N, e.g. 0/4 (K counts from 0)"))?;
        let k = parse_u64(k).ok_or_else(|| bad("K must be a non-negative integer"))?;
        let n = parse_u64(n).ok_or_else(|| bad("N must be a positive integer"))?;
        if n == 0 {
            return Err(bad("N must be at least 1"));
        }
        Shard::new(k, n).ok_or_else(|| bad(&format!("K must be below N (0..={})", n - 1)))
    }
}

/// Reads one numeric variable; `Ok(None)` when unset.
fn var_u64(
    env: &dyn Fn(&str) -> Option<String>,
    name: &'static str,
) -> Result<Option<u64>, ShardError> {
    match env(name) {
        None => Ok(None),
        Some(v) => parse_u64(v.trim())
            .map(Some)
            .ok_or_else(|| ShardError::BadVariable {
                name,
                value: v,
                reason: "not a non-negative integer".into(),
            }),
    }
}

fn required(env: &dyn Fn(&str) -> Option<String>, name: &'static str) -> Result<u64, ShardError> {
    var_u64(env, name)?.ok_or(ShardError::MissingVariable { name })
}

fn slurm(env: &dyn Fn(&str) -> Option<String>, id: u64) -> Result<Shard, ShardError> {
    let count = required(env, "SLURM_ARRAY_TASK_COUNT")?;
    let min = required(env, "SLURM_ARRAY_TASK_MIN")?;
    let bad = |name, value: u64, reason: String| ShardError::BadVariable {
        name,
        value: value.to_string(),
        reason,
    };
    if count == 0 {
        return Err(bad(
            "SLURM_ARRAY_TASK_COUNT",
            0,
            "must be at least 1".into(),
        ));
    }
    if let Some(step) = var_u64(env, "SLURM_ARRAY_TASK_STEP")?.filter(|s| *s != 1) {
        return Err(bad(
            "SLURM_ARRAY_TASK_STEP",
            step,
            "the array must be contiguous (--array=MIN-MAX without :step)".into(),
        ));
    }
    if let Some(max) = var_u64(env, "SLURM_ARRAY_TASK_MAX")? {
        if max < min || max - min != count - 1 {
            return Err(bad(
                "SLURM_ARRAY_TASK_MAX",
                max,
                format!("with SLURM_ARRAY_TASK_MIN={min} and SLURM_ARRAY_TASK_COUNT={count} the array is not contiguous (--array=MIN-MAX, no list with holes)"),
            ));
        }
    }
    if id < min || id - min >= count {
        return Err(bad(
            "SLURM_ARRAY_TASK_ID",
            id,
            format!("outside SLURM_ARRAY_TASK_MIN={min} .. MIN + SLURM_ARRAY_TASK_COUNT={count}"),
        ));
    }
    Ok(Shard {
        index: id - min,
        count,
    })
}

/// The scheduler's ids found in the environment, under the names `timing.facts` records them:
/// `SLURM_JOB_ID`, `SLURM_ARRAY_JOB_ID`, `SLURM_ARRAY_TASK_ID` and Kubernetes'
/// `JOB_COMPLETION_INDEX`, each when set and not empty, whatever decided the shard (or that
/// there is none).
pub const SCHEDULER_VARIABLES: [(&str, &str); 4] = [
    ("SLURM_JOB_ID", "slurm_job_id"),
    ("SLURM_ARRAY_JOB_ID", "slurm_array_job_id"),
    ("SLURM_ARRAY_TASK_ID", "slurm_array_task_id"),
    ("JOB_COMPLETION_INDEX", "job_completion_index"),
];

/// The facts of [`SCHEDULER_VARIABLES`] that `env` sets.
pub fn scheduler_facts(env: &dyn Fn(&str) -> Option<String>) -> BTreeMap<String, String> {
    SCHEDULER_VARIABLES
        .iter()
        .filter_map(|(var, fact)| {
            let v = env(var)?.trim().to_string();
            (!v.is_empty()).then(|| (fact.to_string(), v))
        })
        .collect()
}

fn choice(shard: Shard, source: ShardSource, env: &dyn Fn(&str) -> Option<String>) -> ShardChoice {
    let mut facts = scheduler_facts(env);
    facts.insert("shard".to_string(), shard.to_string());
    facts.insert("shard_source".to_string(), source.name().to_string());
    ShardChoice {
        shard,
        source,
        facts,
    }
}

/// The shard a run should take: `flag` (`--shard`) first; else `--shard-count` with
/// `JOB_COMPLETION_INDEX`; else a Slurm array (`SLURM_ARRAY_TASK_ID` set); else none (`Ok(None)`:
/// every trial). `env` looks variables up (`std::env::var(..).ok()` in the binary). The choice's
/// facts hold the shard, its source and the [`scheduler_facts`].
pub fn choose(
    flag: Option<Shard>,
    shard_count: Option<u64>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<Option<ShardChoice>, ShardError> {
    if let Some(shard) = flag {
        return Ok(Some(choice(shard, ShardSource::Flag, env)));
    }
    if let Some(count) = shard_count {
        let index =
            var_u64(env, "JOB_COMPLETION_INDEX")?.ok_or(ShardError::CountWithoutIndex { count })?;
        let shard = Shard::new(index, count).ok_or_else(|| ShardError::BadVariable {
            name: "JOB_COMPLETION_INDEX",
            value: index.to_string(),
            reason: format!("must be below --shard-count {count}"),
        })?;
        return Ok(Some(choice(shard, ShardSource::Kubernetes, env)));
    }
    if let Some(id) = var_u64(env, "SLURM_ARRAY_TASK_ID")? {
        return Ok(Some(choice(slurm(env, id)?, ShardSource::Slurm, env)));
    }
    if let Some(index) = env("JOB_COMPLETION_INDEX") {
        return Err(ShardError::IndexWithoutCount { index });
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shard(s: &str) -> Shard {
        s.parse().unwrap_or_else(|e| panic!("{s}: {e}"))
    }

    fn env_of(vars: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let map: BTreeMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| map.get(k).cloned()
    }

    #[test]
    fn parses_k_of_n_and_rejects_everything_else() {
        assert_eq!(shard("0/1"), Shard::new(0, 1).unwrap());
        assert_eq!(shard("2/3").to_string(), "2/3");
        for (bad, why) in [
            ("3/3", "K must be below N (0..=2)"),
            ("1/0", "N must be at least 1"),
            ("-1/2", "K must be a non-negative integer"),
            ("+1/2", "K must be a non-negative integer"),
            ("x", "expected K/N"),
            ("", "expected K/N"),
            ("1/2x", "N must be a positive integer"),
            ("1/2/3", "N must be a positive integer"),
            (" 1/2", "K must be a non-negative integer"),
            ("1/", "N must be a positive integer"),
            ("1/99999999999999999999", "N must be a positive integer"),
        ] {
            let e = bad.parse::<Shard>().expect_err(bad).to_string();
            assert!(e.starts_with(&format!("--shard '{bad}': ")), "{e}");
            assert!(e.contains(why), "{bad}: {e}");
        }
    }

    #[test]
    fn shards_tile_the_trials_in_whole_chunks() {
        for trials in [1u64, 1023, 1024, 1025, 3500, 10 * 1024, 12_345, 100_000] {
            let chunks = trials.div_ceil(CHUNK_SIZE);
            for n in [1, 2, 3, 4, 7, 13, 50] {
                let mut next = 0;
                for k in 0..n {
                    let r = Shard::new(k, n).unwrap().range(trials);
                    assert_eq!(r.start, next, "{k}/{n} of {trials}");
                    assert!(r.start <= r.end);
                    assert!(r.start % CHUNK_SIZE == 0);
                    assert!(r.end % CHUNK_SIZE == 0 || r.end == trials);
                    // Each shard holds floor(C/N) or ceil(C/N) chunks.
                    let held = r.end.div_ceil(CHUNK_SIZE) - r.start / CHUNK_SIZE;
                    assert!(held == chunks / n || held == chunks.div_ceil(n), "{k}/{n}");
                    next = r.end;
                }
                assert_eq!(next, trials, "{n} shards of {trials}");
            }
        }
    }

    #[test]
    fn ranges_match_the_formula_and_empty_shards_are_allowed() {
        // 3500 trials: 4 chunks (the last holds 428 trials).
        let r: Vec<TrialRange> = (0..3)
            .map(|k| shard(&format!("{k}/3")).range(3500))
            .collect();
        let want = [(0, 1024), (1024, 2048), (2048, 3500)];
        for (r, (s, e)) in r.iter().zip(want) {
            assert_eq!((r.start, r.end), (s, e));
        }
        // 2000 trials: 2 chunks; of 4 shards, 0 and 2 are empty.
        let r: Vec<(u64, u64)> = (0..4)
            .map(|k| shard(&format!("{k}/4")).range(2000))
            .map(|r| (r.start, r.end))
            .collect();
        assert_eq!(r, [(0, 0), (0, 1024), (1024, 1024), (1024, 2000)]);
        // Huge counts do not overflow.
        let max = i64::MAX as u64;
        let last = Shard::new(u64::MAX - 1, u64::MAX).unwrap().range(max);
        assert_eq!(last.end, max);
        assert!(last.start < max);
    }

    #[test]
    fn the_flag_wins_and_nothing_means_every_trial() {
        let slurm = env_of(&[
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
        ]);
        let c = choose(Some(shard("1/4")), None, &slurm).unwrap().unwrap();
        assert_eq!((c.shard, c.source), (shard("1/4"), ShardSource::Flag));
        assert_eq!(c.facts["shard"], "1/4");
        assert_eq!(c.facts["shard_source"], "flag");
        assert_eq!(choose(None, None, &env_of(&[])).unwrap(), None);
    }

    #[test]
    fn scheduler_ids_are_recorded_whatever_decided_the_shard() {
        // submit.sh's path: the flag decides, inside a Slurm array task.
        let slurm = env_of(&[
            ("SLURM_JOB_ID", "1002"),
            ("SLURM_ARRAY_JOB_ID", "1000"),
            ("SLURM_ARRAY_TASK_ID", "2"),
            ("SLURM_ARRAY_TASK_COUNT", "5"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
        ]);
        let c = choose(Some(shard("2/5")), None, &slurm).unwrap().unwrap();
        let want: BTreeMap<String, String> = [
            ("shard", "2/5"),
            ("shard_source", "flag"),
            ("slurm_array_job_id", "1000"),
            ("slurm_array_task_id", "2"),
            ("slurm_job_id", "1002"),
        ]
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
        assert_eq!(c.facts, want);
        // A Slurm job that is not an array, running every trial: no shard, the job id still.
        let job = env_of(&[("SLURM_JOB_ID", "77"), ("SLURM_ARRAY_JOB_ID", " ")]);
        assert_eq!(choose(None, None, &job).unwrap(), None);
        let facts = scheduler_facts(&job);
        assert_eq!(facts.len(), 1, "{facts:?}");
        assert_eq!(facts["slurm_job_id"], "77");
        // The flag inside a Kubernetes Indexed Job records the index too.
        let k8s = env_of(&[("JOB_COMPLETION_INDEX", "3")]);
        let c = choose(Some(shard("0/1")), None, &k8s).unwrap().unwrap();
        assert_eq!(c.facts["job_completion_index"], "3");
        assert_eq!(c.facts["shard_source"], "flag");
        assert!(scheduler_facts(&env_of(&[])).is_empty());
    }

    #[test]
    fn slurm_arrays_count_from_their_minimum() {
        for (id, k) in [("1", 0), ("2", 1), ("3", 2)] {
            let env = env_of(&[
                ("SLURM_ARRAY_TASK_ID", id),
                ("SLURM_ARRAY_TASK_COUNT", "3"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "3"),
                ("SLURM_ARRAY_TASK_STEP", "1"),
                ("SLURM_ARRAY_JOB_ID", "777"),
            ]);
            let c = choose(None, None, &env).unwrap().unwrap();
            assert_eq!(c.shard, Shard::new(k, 3).unwrap());
            assert_eq!(c.source, ShardSource::Slurm);
            assert_eq!(c.facts["shard_source"], "slurm");
            assert_eq!(c.facts["slurm_array_task_id"], id);
            assert_eq!(c.facts["slurm_array_job_id"], "777");
        }
    }

    #[test]
    fn malformed_slurm_variables_are_named() {
        let base = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ];
        let with = |k: &'static str, v: &'static str| {
            let mut vars: Vec<(&str, &str)> =
                base.iter().filter(|(n, _)| *n != k).copied().collect();
            if !v.is_empty() {
                vars.push((k, v));
            }
            choose(None, None, &env_of(&vars)).expect_err(k).to_string()
        };
        let e = with("SLURM_ARRAY_TASK_ID", "x");
        assert!(
            e.starts_with("SLURM_ARRAY_TASK_ID='x': not a non-negative integer"),
            "{e}"
        );
        let e = with("SLURM_ARRAY_TASK_COUNT", "-3");
        assert!(e.starts_with("SLURM_ARRAY_TASK_COUNT='-3'"), "{e}");
        let e = with("SLURM_ARRAY_TASK_COUNT", "");
        assert!(
            e.starts_with("SLURM_ARRAY_TASK_COUNT is not set, but SLURM_ARRAY_TASK_ID is"),
            "{e}"
        );
        let e = with("SLURM_ARRAY_TASK_MIN", "");
        assert!(e.starts_with("SLURM_ARRAY_TASK_MIN is not set"), "{e}");
        let e = with("SLURM_ARRAY_TASK_COUNT", "0");
        assert!(e.contains("must be at least 1"), "{e}");
        let e = with("SLURM_ARRAY_TASK_ID", "4");
        assert!(e.starts_with("SLURM_ARRAY_TASK_ID='4': outside"), "{e}");
        let e = with("SLURM_ARRAY_TASK_ID", "0");
        assert!(e.starts_with("SLURM_ARRAY_TASK_ID='0': outside"), "{e}");
        let e = with("SLURM_ARRAY_TASK_STEP", "2");
        assert!(
            e.starts_with("SLURM_ARRAY_TASK_STEP='2': the array must be contiguous"),
            "{e}"
        );
        // --array=1,3,5: three tasks from 1 to 5.
        let e = with("SLURM_ARRAY_TASK_MAX", "5");
        assert!(e.starts_with("SLURM_ARRAY_TASK_MAX='5'"), "{e}");
        assert!(e.contains("not contiguous"), "{e}");
    }

    #[test]
    fn kubernetes_indexed_jobs_need_the_count_flag() {
        let env = env_of(&[("JOB_COMPLETION_INDEX", "4")]);
        let c = choose(None, Some(5), &env).unwrap().unwrap();
        assert_eq!((c.shard, c.source), (shard("4/5"), ShardSource::Kubernetes));
        assert_eq!(c.facts["shard_source"], "k8s");
        assert_eq!(c.facts["job_completion_index"], "4");
        let e = choose(None, Some(4), &env).unwrap_err().to_string();
        assert!(
            e.starts_with("JOB_COMPLETION_INDEX='4': must be below --shard-count 4"),
            "{e}"
        );
        let e = choose(None, None, &env).unwrap_err().to_string();
        assert!(e.starts_with("JOB_COMPLETION_INDEX='4' is set"), "{e}");
        assert!(e.contains("--shard-count"), "{e}");
        let e = choose(None, Some(4), &env_of(&[])).unwrap_err().to_string();
        assert!(
            e.starts_with("--shard-count 4: JOB_COMPLETION_INDEX is not set"),
            "{e}"
        );
        let bad = env_of(&[("JOB_COMPLETION_INDEX", "one")]);
        let e = choose(None, Some(4), &bad).unwrap_err().to_string();
        assert!(e.starts_with("JOB_COMPLETION_INDEX='one'"), "{e}");
    }
}
