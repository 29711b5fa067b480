//! Merging summaries of disjoint trial ranges of one experiment (shards) into one summary.
//!
//! Each summary carries its exact mergeable state (`state`, an [`Accumulator`]); merging adds the
//! states, which is exact and independent of order, and re-derives the summary of the whole
//! experiment with [`Summary::build`]. So the merge of shards that cover every trial is
//! byte-identical, `timing` aside, to a single run of the experiment.
//!
//! Each input is checked before anything is merged: it parses as a summary of this schema, was
//! written by this engine (name and version: the statistics are re-derived by this code), its
//! `experiment_hash` matches its `experiment`, and its statistics follow from its `state` (so an
//! edited or damaged file is refused). Together, the inputs must share the experiment hash, may
//! not overlap, may not repeat a file or a shard (`timing.facts.shard`), and must cover every
//! trial unless partial merges are allowed.
//!
//! A partial merge covers the experiment's full `trial_range` and lists the uncovered trials under
//! `missing_ranges`; such a summary merges again with summaries of the missing ranges. The merged
//! `timing` adds the inputs' `wall_s` (time spent, not elapsed) and their trials per second of
//! it, keeps the largest thread count and a host shared by all, and records
//! `facts.merged_inputs` and `facts.merged_shards`.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt;

use serde_json::Value;

use crate::experiment::shard::Shard;
use crate::experiment::ExperimentSpec;
use crate::report::check::{json_differences, JsonDifference};
use crate::report::read;
use crate::summary::map::MapState;
use crate::summary::{experiment_hash, Accumulator, Engine, Summary, Timing, TrialRange};

/// A summary read for merging, with the trials it covers.
#[derive(Clone, Debug)]
pub struct Part {
    /// Its name in messages (the file name).
    pub name: String,
    /// The summary.
    pub summary: Summary<ExperimentSpec>,
    /// The trials it covers: `trial_range` less `missing_ranges`, sorted, non-empty pieces.
    pub covered: Vec<TrialRange>,
}

/// Why summaries cannot be merged. Every variant names the file(s) at fault.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MergeError {
    /// No summary was given.
    #[error("no summaries to merge")]
    NoInputs,
    /// A file is not a valid, self-consistent summary (truncated, edited, not a summary).
    #[error("{file}: {reason}")]
    Invalid {
        /// The file.
        file: String,
        /// What is wrong.
        reason: String,
    },
    /// A file was written by another engine or engine version.
    #[error(
        "{file}: written by {engine}, this is {}: merge it with the engine that wrote it",
        this_engine()
    )]
    OtherEngine {
        /// The file.
        file: String,
        /// Its engine, `name version`.
        engine: String,
    },
    /// Two files summarize different experiments.
    #[error(
        "{other} is a different experiment from {first}{}",
        listed("", .differences, "; ")
    )]
    DifferentExperiment {
        /// The first file.
        first: String,
        /// The other file.
        other: String,
        /// Where their experiments differ (a few).
        differences: Vec<JsonDifference>,
    },
    /// Two files summarize experiments on different mechanisms (kinds).
    #[error(
        "{other} is a different experiment from {first}: mechanism differs: {first_kind} in \
         {first}, {other_kind} in {other} (a merge sums the trials of one experiment)"
    )]
    DifferentMechanism {
        /// The first file.
        first: String,
        /// Its mechanism's kind.
        first_kind: &'static str,
        /// The other file.
        other: String,
        /// Its mechanism's kind.
        other_kind: &'static str,
    },
    /// The same file was given twice.
    #[error("{file} is given twice")]
    SameFileTwice {
        /// The file.
        file: String,
    },
    /// Two files are the same shard.
    #[error("{first} and {other} are the same shard {shard}")]
    SameShard {
        /// The first file.
        first: String,
        /// The other file.
        other: String,
        /// The shard, `K/N`.
        shard: String,
    },
    /// Two files cover common trials.
    #[error(
        "{first} and {other} overlap: both cover trials {}",
        describe_ranges(&[*.common])
    )]
    Overlap {
        /// The first file.
        first: String,
        /// The other file.
        other: String,
        /// Trials both cover.
        common: TrialRange,
    },
    /// The merged summary could not be serialized (a broken invariant: every spec serializes).
    #[error("serializing the merged summary: {0}")]
    Json(String),
    /// Some trials are covered by no file (and partial merges were not allowed).
    #[error(
        "no summary covers trials {}{}: run the missing shards, or pass --allow-partial",
        describe_ranges(.missing),
        listed("shard ", .shards, ", ")
    )]
    Gap {
        /// The uncovered ranges.
        missing: Vec<TrialRange>,
        /// The shards that would fill them, when every file names a shard of the same count.
        shards: Vec<Shard>,
    },
}

fn fmt_range(r: &TrialRange) -> String {
    format!("{}..{}", r.start, r.end)
}

/// `a..b, c..d` (N trials).
pub fn describe_ranges(ranges: &[TrialRange]) -> String {
    let n: u64 = ranges.iter().map(TrialRange::len).sum();
    let list: Vec<String> = ranges.iter().map(fmt_range).collect();
    format!(
        "{} ({n} trial{})",
        list.join(", "),
        if n == 1 { "" } else { "s" }
    )
}

/// `name version` of this engine.
fn this_engine() -> String {
    let me = Engine::current();
    format!("{} {}", me.name, me.version)
}

/// ` (<prefix>a<separator>b)`, or nothing for an empty list.
fn listed<T: fmt::Display>(prefix: &str, items: &[T], separator: &str) -> String {
    if items.is_empty() {
        return String::new();
    }
    let list: Vec<String> = items.iter().map(T::to_string).collect();
    format!(" ({prefix}{})", list.join(separator))
}

impl MergeError {
    fn from_json(e: serde_json::Error) -> MergeError {
        MergeError::Json(e.to_string())
    }
}

fn invalid(file: &str, reason: impl Into<String>) -> MergeError {
    MergeError::Invalid {
        file: file.to_string(),
        reason: reason.into(),
    }
}

/// `range` less the sorted, disjoint `holes` inside it; `None` when they are not.
fn complement(range: TrialRange, holes: &[TrialRange]) -> Option<Vec<TrialRange>> {
    let mut out = Vec::new();
    let mut at = range.start;
    for h in holes {
        if h.is_empty() || h.start < at || h.end > range.end {
            return None;
        }
        if h.start > at {
            out.push(TrialRange {
                start: at,
                end: h.start,
            });
        }
        at = h.end;
    }
    if at < range.end {
        out.push(TrialRange {
            start: at,
            end: range.end,
        });
    }
    Some(out)
}

/// Parses a summary's text (see [`crate::report::read`]).
fn parse(name: &str, text: &str) -> Result<(Value, Summary<ExperimentSpec>), MergeError> {
    let d = read::single(name, text).map_err(|e| invalid(name, e.problem.to_string()))?;
    Ok((d.value, d.summary))
}

/// Checks that a summary's statistics are what its state gives.
fn check_derived(
    name: &str,
    mut value: Value,
    s: &Summary<ExperimentSpec>,
) -> Result<(), MergeError> {
    let random = s.experiment.random_poses();
    let cannot = |e: serde_json::Error| invalid(name, format!("cannot re-derive: {e}"));
    let map = s.maps.first().map(|m| m.state.clone());
    let mut rebuilt = Summary::build(s.experiment.clone(), s.trial_range, s.state.clone(), random)
        .map_err(cannot)?
        .with_map(map);
    rebuilt.missing_ranges = s.missing_ranges.clone();
    let mut rebuilt: Value =
        serde_json::from_str(&rebuilt.to_json().map_err(cannot)?).map_err(cannot)?;
    for v in [&mut value, &mut rebuilt] {
        if let Some(o) = v.as_object_mut() {
            o.remove("timing");
        }
    }
    match json_differences(&value, &rebuilt, 1).first() {
        None => Ok(()),
        Some(d) => Err(invalid(
            name,
            format!("its statistics do not follow from its state (edited or damaged?): {d}"),
        )),
    }
}

/// Checks that a summary has the map its experiment asks for (`[map]`: its geometry), holding
/// its trials, and no other.
fn check_map(name: &str, s: &Summary<ExperimentSpec>) -> Result<(), MergeError> {
    let want = s.experiment.map_geometry();
    let have: Vec<_> = s.maps.iter().map(|m| *m.state.geometry()).collect();
    if have != want.into_iter().collect::<Vec<_>>() {
        return Err(invalid(
            name,
            format!(
                "its maps ({} of them) are not the one its experiment's [map] asks for                  (edited or damaged?)",
                have.len()
            ),
        ));
    }
    match s.maps.first() {
        Some(m) if m.state.trials() != s.state.trials => Err(invalid(
            name,
            format!(
                "its map holds {} trials, its state {} (edited or damaged?)",
                m.state.trials(),
                s.state.trials
            ),
        )),
        _ => Ok(()),
    }
}

/// Reads one summary for merging and checks it on its own.
pub fn read_part(name: &str, text: &str) -> Result<Part, MergeError> {
    let (value, summary) = parse(name, text)?;
    if summary.engine != Engine::current() {
        return Err(MergeError::OtherEngine {
            file: name.to_string(),
            engine: format!("{} {}", summary.engine.name, summary.engine.version),
        });
    }
    let hash = experiment_hash(&summary.engine, &summary.experiment)
        .map_err(|e| invalid(name, format!("cannot hash its experiment: {e}")))?;
    if hash != summary.experiment_hash {
        return Err(invalid(
            name,
            "its experiment_hash does not match its experiment (edited? or a number of 17 \
             significant digits in the experiment, which serde_json without its float_roundtrip \
             feature may read back 1 ulp off)",
        ));
    }
    summary
        .experiment
        .validate_as(name)
        .map_err(|e| invalid(name, format!("its experiment is invalid: {e}")))?;
    let range = summary.trial_range;
    if range.start > range.end || range.end > summary.experiment.trials() {
        return Err(invalid(
            name,
            format!(
                "trial_range {} is not within the experiment's {} trials",
                fmt_range(&range),
                summary.experiment.trials()
            ),
        ));
    }
    let covered = complement(range, &summary.missing_ranges).ok_or_else(|| {
        invalid(
            name,
            "missing_ranges are not sorted, disjoint ranges inside trial_range",
        )
    })?;
    let n: u64 = covered.iter().map(TrialRange::len).sum();
    if summary.state.trials != n || summary.trials != n {
        return Err(invalid(
            name,
            format!(
                "it holds {} trials but covers {}",
                summary.state.trials,
                describe_ranges(&covered)
            ),
        ));
    }
    check_map(name, &summary)?;
    check_derived(name, value, &summary)?;
    Ok(Part {
        name: name.to_string(),
        summary,
        covered,
    })
}

fn shard_fact(p: &Part) -> Option<&str> {
    p.summary
        .timing
        .as_ref()?
        .facts
        .get("shard")
        .map(String::as_str)
}

/// The first summary added: what the others must match.
#[derive(Debug)]
struct Reference {
    name: String,
    experiment: ExperimentSpec,
    hash: String,
}

/// Sums of the inputs' timing.
#[derive(Debug, Default)]
struct TimingSum {
    timings: usize,
    wall_s: f64,
    threads: usize,
    /// `None`: no host yet; `Some(None)`: hosts differ or are unknown.
    host: Option<Option<String>>,
}

/// Merges summaries one at a time, keeping only their exact states' sum and the little needed
/// to check the set (names, shards, ranges), so memory does not grow with the number of inputs.
#[derive(Debug, Default)]
pub struct Merger {
    reference: Option<Reference>,
    names: BTreeSet<String>,
    /// Shard `K/N` -> the file that is it.
    shards: BTreeMap<String, String>,
    /// Covered ranges and the file covering each.
    pieces: Vec<(TrialRange, String)>,
    acc: Accumulator,
    /// The sum of the inputs' map states (`[map]`), when the experiment asks for one.
    map: Option<MapState>,
    timing: TimingSum,
    inputs: usize,
}

impl Merger {
    /// An empty merge.
    pub fn new() -> Merger {
        Merger::default()
    }

    fn check_experiment(&mut self, p: &Part) -> Result<(), MergeError> {
        let Some(r) = &self.reference else {
            self.reference = Some(Reference {
                name: p.name.clone(),
                experiment: p.summary.experiment.clone(),
                hash: p.summary.experiment_hash.clone(),
            });
            return Ok(());
        };
        if p.summary.experiment_hash == r.hash {
            return Ok(());
        }
        let (first_kind, other_kind) = (
            r.experiment.mechanism.kind(),
            p.summary.experiment.mechanism.kind(),
        );
        if first_kind != other_kind {
            return Err(MergeError::DifferentMechanism {
                first: r.name.clone(),
                first_kind,
                other: p.name.clone(),
                other_kind,
            });
        }
        let a = serde_json::to_value(&r.experiment).unwrap_or(Value::Null);
        let b = serde_json::to_value(&p.summary.experiment).unwrap_or(Value::Null);
        Err(MergeError::DifferentExperiment {
            first: r.name.clone(),
            other: p.name.clone(),
            differences: json_differences(&a, &b, 3),
        })
    }

    fn check_distinct(&mut self, p: &Part) -> Result<(), MergeError> {
        if self.names.contains(&p.name) {
            return Err(MergeError::SameFileTwice {
                file: p.name.clone(),
            });
        }
        if let Some(s) = shard_fact(p) {
            if let Some(first) = self.shards.get(s) {
                return Err(MergeError::SameShard {
                    first: first.clone(),
                    other: p.name.clone(),
                    shard: s.to_string(),
                });
            }
            self.shards.insert(s.to_string(), p.name.clone());
        }
        self.names.insert(p.name.clone());
        Ok(())
    }

    fn add_timing(&mut self, t: &Timing) {
        let sum = &mut self.timing;
        sum.timings += 1;
        sum.wall_s += t.wall_s;
        sum.threads = sum.threads.max(t.threads);
        sum.host = Some(match &sum.host {
            None => t.host.clone(),
            Some(h) => h.clone().filter(|h| t.host.as_ref() == Some(h)),
        });
    }

    /// Adds one summary (checked by [`read_part`]): refuses another experiment, a file or a
    /// shard seen before. Overlaps and gaps are found by [`Merger::finish`].
    pub fn add(&mut self, p: &Part) -> Result<(), MergeError> {
        self.check_experiment(p)?;
        self.check_distinct(p)?;
        self.pieces
            .extend(p.covered.iter().map(|r| (*r, p.name.clone())));
        if let Some(m) = p.summary.maps.first() {
            match self.map.as_mut() {
                None => self.map = Some(m.state.clone()),
                Some(a) => a
                    .merge(&m.state)
                    .map_err(|e| invalid(&p.name, e.to_string()))?,
            }
        }
        self.acc.merge(&p.summary.state);
        if let Some(t) = &p.summary.timing {
            self.add_timing(t);
        }
        self.inputs += 1;
        Ok(())
    }

    /// The uncovered ranges of `0..trials`, or the first overlap.
    fn gaps(&mut self, trials: u64) -> Result<Vec<TrialRange>, MergeError> {
        self.pieces.sort();
        let mut gaps = Vec::new();
        let mut at = 0;
        let mut last: Option<&(TrialRange, String)> = None;
        for piece in &self.pieces {
            let r = piece.0;
            if let Some((prev, prev_name)) = last.filter(|(prev, _)| r.start < prev.end) {
                return Err(MergeError::Overlap {
                    first: prev_name.clone(),
                    other: piece.1.clone(),
                    common: TrialRange {
                        start: r.start,
                        end: r.end.min(prev.end),
                    },
                });
            }
            if r.start > at {
                gaps.push(TrialRange {
                    start: at,
                    end: r.start,
                });
            }
            at = r.end;
            last = Some(piece);
        }
        if at < trials {
            gaps.push(TrialRange {
                start: at,
                end: trials,
            });
        }
        Ok(gaps)
    }

    /// The shards that would fill `gaps`, when every input names a shard of one count N.
    fn missing_shards(&self, gaps: &[TrialRange], trials: u64) -> Vec<Shard> {
        let shards: Vec<Shard> = self.shards.keys().filter_map(|s| s.parse().ok()).collect();
        let Some(n) = shards.first().map(|s| s.count()) else {
            return Vec::new();
        };
        if shards.len() != self.inputs || shards.iter().any(|s| s.count() != n) {
            return Vec::new();
        }
        (0..n.min(1_000_000))
            .filter_map(|k| Shard::new(k, n))
            .filter(|s| {
                let r = s.range(trials);
                !r.is_empty() && gaps.iter().any(|g| g.start < r.end && r.start < g.end)
            })
            .collect()
    }

    fn merged_timing(&self, trials: u64) -> Option<Timing> {
        let sum = &self.timing;
        if sum.timings == 0 {
            return None;
        }
        let mut shards: Vec<Shard> = self.shards.keys().filter_map(|s| s.parse().ok()).collect();
        shards.sort();
        let mut facts = BTreeMap::new();
        facts.insert("merged_inputs".to_string(), self.inputs.to_string());
        if !shards.is_empty() {
            let s: Vec<String> = shards.iter().map(|s| s.to_string()).collect();
            facts.insert("merged_shards".to_string(), s.join(","));
        }
        Some(Timing {
            wall_s: sum.wall_s,
            trials_per_s: if sum.wall_s > 0.0 {
                trials as f64 / sum.wall_s
            } else {
                0.0
            },
            threads: sum.threads,
            host: sum.host.clone().flatten(),
            facts,
        })
    }

    /// The summary of the whole experiment. With `allow_partial`, a set that leaves trials
    /// uncovered merges too, and the result lists them under `missing_ranges`.
    pub fn finish(mut self, allow_partial: bool) -> Result<Summary<ExperimentSpec>, MergeError> {
        let experiment = self
            .reference
            .as_ref()
            .ok_or(MergeError::NoInputs)?
            .experiment
            .clone();
        let trials = experiment.trials();
        let gaps = self.gaps(trials)?;
        if !gaps.is_empty() && !allow_partial {
            return Err(MergeError::Gap {
                shards: self.missing_shards(&gaps, trials),
                missing: gaps,
            });
        }
        let random = experiment.random_poses();
        let all = TrialRange {
            start: 0,
            end: trials,
        };
        let acc = std::mem::take(&mut self.acc);
        let mut summary = Summary::build(experiment, all, acc, random)
            .map_err(MergeError::from_json)?
            .with_map(self.map.take());
        summary.missing_ranges = gaps;
        summary.timing = self.merged_timing(summary.trials);
        Ok(summary)
    }
}

/// Merges parts (any order) into the summary of the whole experiment (see [`Merger`]).
pub fn merge(parts: &[Part], allow_partial: bool) -> Result<Summary<ExperimentSpec>, MergeError> {
    let mut m = Merger::new();
    for p in parts {
        m.add(p)?;
    }
    m.finish(allow_partial)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::runner::{self, RunOptions};
    use crate::summary::SCHEMA_VERSION;

    fn spec(trials: u64, seed: u64) -> ExperimentSpec {
        let mut s = ExperimentSpec::default_experiment();
        s.trials = trials;
        s.seed = seed;
        s
    }

    fn part_text(spec: &ExperimentSpec, start: u64, end: u64, shard: Option<&str>) -> String {
        let range = TrialRange { start, end };
        let opts = RunOptions {
            threads: 1,
            progress: None,
            rows: None,
            cancel: None,
        };
        let acc = runner::run(spec, range, opts).expect("runs");
        let mut s = Summary::build(spec.clone(), range, acc, true).unwrap();
        let mut t = Timing {
            wall_s: 1.0,
            trials_per_s: range.len() as f64,
            threads: 1,
            host: Some("h".into()),
            facts: BTreeMap::new(),
        };
        if let Some(k) = shard {
            t.facts.insert("shard".into(), k.into());
        }
        s.timing = Some(t);
        s.to_json().unwrap()
    }

    fn part(spec: &ExperimentSpec, name: &str, start: u64, end: u64, shard: Option<&str>) -> Part {
        read_part(name, &part_text(spec, start, end, shard)).unwrap_or_else(|e| panic!("{e}"))
    }

    fn before_timing(s: &str) -> &str {
        &s[..s.find("\"timing\"").expect("timing")]
    }

    #[test]
    fn complement_of_holes() {
        let r = |start, end| TrialRange { start, end };
        assert_eq!(complement(r(0, 10), &[]), Some(vec![r(0, 10)]));
        assert_eq!(
            complement(r(0, 10), &[r(0, 3), r(5, 10)]),
            Some(vec![r(3, 5)])
        );
        assert_eq!(complement(r(0, 10), &[r(5, 3)]), None);
        assert_eq!(complement(r(0, 10), &[r(2, 5), r(4, 6)]), None);
        assert_eq!(complement(r(0, 10), &[r(8, 11)]), None);
        assert_eq!(complement(r(4, 4), &[]), Some(vec![]));
    }

    #[test]
    fn shards_merge_to_the_whole_in_any_order() {
        let s = spec(300, 7);
        let whole = part_text(&s, 0, 300, None);
        let a = part(&s, "a", 0, 100, Some("0/3"));
        let b = part(&s, "b", 100, 100, Some("1/3"));
        let c = part(&s, "c", 100, 300, Some("2/3"));
        for order in [[&a, &b, &c], [&c, &a, &b], [&b, &c, &a]] {
            let parts: Vec<Part> = order.iter().map(|p| (*p).clone()).collect();
            let m = merge(&parts, false).unwrap().to_json().unwrap();
            assert_eq!(before_timing(&m), before_timing(&whole));
        }
        let m = merge(&[a, b, c], false).unwrap();
        let t = m.timing.unwrap();
        assert_eq!(t.wall_s, 3.0);
        assert_eq!(t.host.as_deref(), Some("h"));
        assert_eq!(t.facts["merged_inputs"], "3");
        assert_eq!(t.facts["merged_shards"], "0/3,1/3,2/3");
    }

    #[test]
    fn refusals_name_the_files() {
        let s = spec(300, 7);
        let a = part(&s, "a.json", 0, 100, Some("0/3"));
        let b = part(&s, "b.json", 50, 300, Some("2/3"));
        let e = merge(&[b.clone(), a.clone()], false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "a.json and b.json overlap: both cover trials 50..100 (50 trials)"
        );
        let a2 = part(&s, "a2.json", 0, 100, Some("0/3"));
        let e = merge(&[a.clone(), a2], false).unwrap_err();
        assert_eq!(e.to_string(), "a.json and a2.json are the same shard 0/3");
        let e = merge(&[a.clone(), a.clone()], false).unwrap_err();
        assert_eq!(e.to_string(), "a.json is given twice");
        let c = part(&s, "c.json", 200, 300, None);
        let e = merge(&[c.clone(), a.clone()], false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no summary covers trials 100..200 (100 trials): run the missing shards, or pass --allow-partial"
        );
        let other = part(&spec(300, 8), "other.json", 100, 200, Some("1/3"));
        let e = merge(&[a.clone(), other], false).unwrap_err().to_string();
        assert_eq!(
            e,
            "other.json is a different experiment from a.json (seed: 7 -> 8)"
        );
        // Partial: the missing range is listed, and the result merges again with it.
        let partial = merge(&[c, a], true).unwrap();
        assert_eq!(
            partial.missing_ranges,
            vec![TrialRange {
                start: 100,
                end: 200
            }]
        );
        assert_eq!(partial.trials, 200);
        let p = read_part("partial.json", &partial.to_json().unwrap()).unwrap();
        let rest = part(&s, "b.json", 100, 200, None);
        let whole = merge(&[p, rest], false).unwrap().to_json().unwrap();
        assert_eq!(
            before_timing(&whole),
            before_timing(&part_text(&s, 0, 300, None))
        );
    }

    #[test]
    fn another_mechanism_is_refused_naming_both_kinds() {
        let s = spec(300, 7);
        let mut hex = s.clone();
        hex.mechanism = crate::experiment::spec::MechanismSpec::Hexapod(Default::default());
        let a = part(&s, "a.json", 0, 100, Some("0/3"));
        let b = part(&hex, "b.json", 100, 200, Some("1/3"));
        for (first, other, kinds) in [
            (&a, &b, ["3xPPRS in a.json", "6-UPS in b.json"]),
            (&b, &a, ["6-UPS in b.json", "3xPPRS in a.json"]),
        ] {
            let e = merge(&[first.clone(), other.clone()], false)
                .unwrap_err()
                .to_string();
            let want = format!("mechanism differs: {}, {}", kinds[0], kinds[1]);
            assert!(e.contains(&want), "{e}");
        }
    }

    #[test]
    fn a_gap_names_the_missing_shards() {
        // 2100 trials: 3 chunks, one per shard of 3.
        let s = spec(2100, 7);
        let a = part(&s, "a.json", 0, 1024, Some("0/3"));
        let c = part(&s, "c.json", 2048, 2100, Some("2/3"));
        let e = merge(&[c, a], false).unwrap_err();
        assert_eq!(
            e.to_string(),
            "no summary covers trials 1024..2048 (1024 trials) (shard 1/3): run the missing shards, or pass --allow-partial"
        );
    }

    #[test]
    fn damaged_and_foreign_files_are_refused() {
        let s = spec(200, 3);
        let text = part_text(&s, 0, 200, None);
        let e = read_part("t.json", &text[..text.len() / 2])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("t.json: not valid JSON (truncated?)"), "{e}");
        let e = read_part("t.json", "{\"a\": 1}").unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "t.json: not a losloc summary of schema {SCHEMA_VERSION}"
            )),
            "{e}"
        );
        let edited = text.replacen("\"converged\": ", "\"converged\": 1", 1);
        let e = read_part("t.json", &edited).unwrap_err().to_string();
        assert!(e.contains("do not follow from its state"), "{e}");
        let seed = text.replacen("\"seed\": 3", "\"seed\": 4", 1);
        let e = read_part("t.json", &seed).unwrap_err().to_string();
        assert!(e.contains("experiment_hash does not match"), "{e}");
        let old = text.replacen("\"version\": \"", "\"version\": \"0.0.0-", 1);
        let e = read_part("t.json", &old).unwrap_err().to_string();
        assert!(e.starts_with("t.json: written by losloc 0.0.0-"), "{e}");
        let missing = text.replacen("\"state\"", "\"stat\"", 1);
        let e = read_part("t.json", &missing).unwrap_err().to_string();
        assert!(e.starts_with("t.json: not a losloc summary"), "{e}");
        assert!(read_part("t.json", &text).is_ok());
    }
}
