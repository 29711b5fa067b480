//! Maps (`[map]`): the bins hold every trial and sum to the summary's totals; the maps of shards
//! merge to one run's map byte for byte, and a run's map is the same at 1 and 2 threads; a study
//! of one fixed pose puts every trial in one bin; a sweep's points carry their maps; the heatmap
//! shows empty bins as empty.

mod common;

use common::svg::parse;
use losloc::experiment::app::{self, Request};
use losloc::experiment::runner::{self, RunOptions};
use losloc::experiment::shard::{Shard, ShardChoice, ShardSource};
use losloc::experiment::ExperimentSpec;
use losloc::report::merge;
use losloc::report::plot::{self, PlotError};
use losloc::stats::ExactSum;
use losloc::summary::map::MapSummary;
use losloc::summary::{Summary, TrialRange};

const MAP: &str = "\n[map]\naxes = [\"x\", \"gamma\"]\nbins = [5, 4]\n";

fn spec(text: &str) -> ExperimentSpec {
    ExperimentSpec::from_toml_str(text, "t.toml").expect("valid")
}

/// The default experiment with `trials` trials, `extra` appended and a map over x and gamma.
fn default_with(trials: u64, extra: &str) -> ExperimentSpec {
    let text = format!(
        "{}{extra}{MAP}",
        losloc::experiment::spec::DEFAULT_EXPERIMENT_TOML
            .replace("\ntrials = 10000\n", &format!("\ntrials = {trials}\n"))
    );
    spec(&text)
}

fn run(spec: &ExperimentSpec, threads: usize, shard: Option<Shard>) -> Summary<ExperimentSpec> {
    let request = Request {
        threads,
        shard: shard.map(|shard| ShardChoice {
            shard,
            source: ShardSource::Flag,
            facts: Default::default(),
        }),
        ..Request::default()
    };
    let mut s = app::run(spec.clone(), request).expect("runs");
    s.timing = None;
    s
}

fn map(s: &Summary<ExperimentSpec>) -> &MapSummary {
    assert_eq!(s.maps.len(), 1, "one map");
    &s.maps[0]
}

fn total(grid: &[Vec<u64>]) -> u64 {
    grid.iter().flatten().sum()
}

#[test]
fn the_bins_sum_to_the_summarys_totals() {
    // PSD noise on, so that the bound's counts are mapped too.
    let mut spec = default_with(400, "");
    spec.sensing.psd_noise_um = 0.05;
    spec.validate().expect("valid");
    let s = run(&spec, 2, None);
    let m = map(&s);
    assert_eq!(m.axes, ["x_mm".to_string(), "gamma_deg".to_string()]);
    assert_eq!(m.edges[0], vec![-15.0, -9.0, -3.0, 3.0, 9.0, 15.0]);
    assert_eq!(m.edges[1], vec![-10.0, -5.0, 0.0, 5.0, 10.0]);
    assert_eq!(total(&m.trials), s.trials);
    assert_eq!(s.trials, 400);
    for (name, count) in &s.outcomes {
        assert_eq!(total(&m.outcomes[name]), *count, "{name}");
    }
    // The bins' exact sums add up to the summary's exactly: converged counts, the converged-at
    // histogram, every series of the final offset.
    let bins: Vec<_> = m.state.bins().map(|(_, b)| b).collect();
    assert!(bins.len() > 10, "the trials spread over the bins");
    let converged: u64 = bins.iter().map(|b| b.converged_at.count()).sum();
    assert_eq!(converged, s.iterations.converged);
    for k in 0..6 {
        let mut sum = ExactSum::new();
        let mut n = 0;
        for b in &bins {
            sum.merge(&b.final_offset.axes[k].sum);
            n += b.final_offset.axes[k].count;
        }
        let whole = &s.state.final_offset.axes[k];
        assert_eq!(&sum, whole.sum(), "axis {k}");
        assert_eq!(n, whole.count(), "axis {k}");
        // Where the platform really ends, likewise.
        let mut sum = ExactSum::new();
        let mut n = 0;
        for b in &bins {
            sum.merge(&b.true_offset.axes[k].sum);
            n += b.true_offset.axes[k].count;
        }
        let whole = &s.state.true_offset.axes[k];
        assert_eq!(&sum, whole.sum(), "true offset, axis {k}");
        assert_eq!(n, whole.count(), "true offset, axis {k}");
    }
    let truly: u64 = bins.iter().map(|b| b.truly_within_tolerance).sum();
    // (None is: 50 nm of PSD noise keeps every platform off the tolerance.)
    assert_eq!(truly, s.true_offset.within_tolerance.ended_with_estimate);
    let sensing = s.state.sensing.as_ref().expect("a sensor model is on");
    for k in 0..6 {
        let above: u64 = bins
            .iter()
            .map(|b| b.sensing.as_ref().map_or(0, |x| x.above_tolerance[k]))
            .sum();
        assert_eq!(above, sensing.bound_above_tolerance[k], "axis {k}");
    }
    let with_bound: u64 = bins
        .iter()
        .map(|b| b.sensing.as_ref().map_or(0, |x| x.trials))
        .sum();
    assert_eq!(with_bound, sensing.trials);
    let grids = m.sensing.as_ref().expect("sensing grids");
    assert!(grids.bound["gamma_deg"]
        .mean
        .iter()
        .flatten()
        .any(Option::is_some));
    assert!(grids.above_tolerance_share.contains_key("any"));
}

#[test]
fn shards_merge_to_one_runs_map_byte_for_byte_at_any_thread_count() {
    let spec = default_with(2500, "");
    let one = run(&spec, 1, None);
    let two = run(&spec, 2, None);
    let json = |s: &Summary<ExperimentSpec>| s.to_json().unwrap();
    assert_eq!(json(&one), json(&two), "1 and 2 threads");
    // Without noise most platforms are truly within tolerance, and the bins count them all.
    let truly: u64 = map(&one)
        .state
        .bins()
        .map(|(_, b)| b.truly_within_tolerance)
        .sum();
    assert_eq!(truly, one.true_offset.within_tolerance.ended_with_estimate);
    assert!(truly > 2000, "{truly}");
    let parts: Vec<merge::Part> = (0..3)
        .map(|k| {
            let s = run(&spec, 1 + k as usize % 2, Some(Shard::new(k, 3).unwrap()));
            merge::read_part(&format!("shard-{k}.json"), &json(&s)).expect("a valid part")
        })
        .collect();
    // Reverse order: a merge does not depend on it.
    let parts: Vec<merge::Part> = parts.into_iter().rev().collect();
    let mut merged = merge::merge(&parts, false).expect("merges");
    merged.timing = None;
    assert_eq!(json(&merged), json(&one));
    // The shards' maps hold different trials, so the merge had something to add.
    let counts: Vec<u64> = parts
        .iter()
        .map(|p| total(&map(&p.summary).trials))
        .collect();
    assert_eq!(counts.iter().sum::<u64>(), 2500);
    assert!(counts.iter().all(|c| *c > 0), "{counts:?}");
}

#[test]
fn an_edited_map_is_refused_by_merge() {
    let spec = default_with(100, "");
    let s = run(&spec, 1, None);
    let mut v: serde_json::Value = serde_json::from_str(&s.to_json().unwrap()).unwrap();
    v["maps"][0]["convergence_rate"][0][0] = serde_json::json!(0.123);
    let e = merge::read_part("edited.json", &v.to_string()).unwrap_err();
    assert!(
        e.to_string().contains("do not follow from its state"),
        "{e}"
    );
    let mut v: serde_json::Value = serde_json::from_str(&s.to_json().unwrap()).unwrap();
    v["maps"] = serde_json::json!([]);
    let e = merge::read_part("no-map.json", &v.to_string()).unwrap_err();
    assert!(e.to_string().contains("[map]"), "{e}");
}

#[test]
fn one_fixed_pose_puts_every_trial_in_one_bin() {
    let text = format!(
        "name = \"fixed\"\n[poses]\nsource = \"cases\"\nrepeats = 60\ncases = [\n\
         {{ start = [1, 305, -2, 3, -4, 2], desired = [2, 298, -1, 1, 2, -3] }},\n]\n{MAP}"
    );
    let s = run(&spec(&text), 2, None);
    let m = map(&s);
    // A single value spans itself +- 0.5: the trials are in the middle bins.
    assert_eq!(m.edges[0].first(), Some(&1.5));
    assert_eq!(m.edges[0].last(), Some(&2.5));
    let nonzero: Vec<(usize, usize, u64)> = m
        .trials
        .iter()
        .enumerate()
        .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, n)| (i, j, *n)))
        .filter(|(_, _, n)| *n > 0)
        .collect();
    assert_eq!(nonzero, vec![(2, 2, 60)]);
    assert_eq!(m.convergence_rate[2][2], s.iterations.convergence_rate);
    assert_eq!(m.convergence_rate[0][0], None);
}

#[test]
fn several_cases_span_their_box() {
    let text = format!(
        "name = \"two\"\n[poses]\nsource = \"cases\"\nrepeats = 3\ncases = [\n\
         {{ start = [0, 300, 0, 0, 0, 0], desired = [-4, 300, 0, 2, 0, 0] }},\n\
         {{ start = [0, 300, 0, 0, 0, 0], desired = [6, 300, 0, -6, 0, 0] }},\n]\n{MAP}"
    );
    let s = run(&spec(&text), 1, None);
    let m = map(&s);
    assert_eq!(m.edges[0], vec![-4.0, -2.0, 0.0, 2.0, 4.0, 6.0]);
    assert_eq!(m.edges[1], vec![-6.0, -4.0, -2.0, 0.0, 2.0]);
    assert_eq!(m.trials[0][3], 3);
    assert_eq!(m.trials[4][0], 3);
    assert_eq!(total(&m.trials), 6);
}

#[test]
fn a_sweeps_points_carry_their_maps() {
    let mut s = default_with(60, "\n[sweep]\neta = [0.01, 0.03]\n");
    s.trials = 60;
    let out = app::run_sweep(&s, Request::default()).expect("runs");
    assert_eq!(out.points.len(), 2);
    for p in &out.points {
        let m = map(&p.summary);
        assert_eq!(total(&m.trials), 60);
        // Like the point's own state, the map's is left out.
        assert_eq!(m.state.bins().count(), 0);
    }
}

#[test]
fn the_heatmap_draws_every_bin_and_shows_empty_ones_as_empty() {
    let s = run(&default_with(40, ""), 1, None);
    let m = map(&s);
    let empty = m.trials.iter().flatten().filter(|n| **n == 0).count();
    assert!(empty > 0 && empty < 20, "{empty} empty bins");
    let svg = plot::map_svg(&s, "converged_at_mean").expect("draws");
    let els = parse(&svg);
    let grey: Vec<_> = els
        .iter()
        .filter(|e| e.name == "rect" && e.attr("fill") == "#E4E4E4")
        .collect();
    // The bins with nothing to average (no trial, or none converged), and the legend's swatch.
    let nothing = m
        .converged_at_mean
        .iter()
        .flatten()
        .filter(|v| v.is_none())
        .count();
    assert!(nothing >= empty);
    assert_eq!(grey.len(), nothing + 1);
    let texts: Vec<&str> = els
        .iter()
        .filter(|e| e.name == "text")
        .map(|e| e.text.as_str())
        .collect();
    assert!(texts.contains(&"desired x (mm)"), "{texts:?}");
    assert!(texts.contains(&"desired gamma (deg)"), "{texts:?}");
    assert!(texts.contains(&"measurement"), "{texts:?}");
    assert!(texts.contains(&"empty"), "{texts:?}");
    assert_eq!(
        svg,
        plot::map_svg(&s, "converged_at_mean").unwrap(),
        "same bytes"
    );
    match plot::map_svg(&s, "final_offset.q_mm.mean") {
        Err(PlotError::MapStatistic { known, .. }) => {
            assert!(
                known.contains(&"final_offset.x_mm.rms".to_string()),
                "{known:?}"
            );
            assert!(
                known.contains(&"outcomes.converged".to_string()),
                "{known:?}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_run_without_a_map_writes_none() {
    let mut spec = default_with(30, "");
    spec.map = None;
    let s = run(&spec, 1, None);
    assert!(s.maps.is_empty());
    assert!(!s.to_json().unwrap().contains("\"maps\""));
    let range = TrialRange { start: 0, end: 30 };
    let opts = || RunOptions {
        threads: 1,
        progress: None,
        rows: None,
        cancel: None,
    };
    assert!(runner::run_batch(&spec, range, opts())
        .unwrap()
        .map
        .is_none());
    assert!(matches!(
        plot::map_svg(&s, "trials"),
        Err(PlotError::NoData { .. })
    ));
}
