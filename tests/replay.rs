//! Every path replays the same trial: with a sensor model on, the reproduction report's
//! trial-by-trial run (`report::reproduce::run_all`), the batch (`experiment::runner::run`, its
//! trial CSV and accumulator) and `losloc trial --from-experiment`'s report
//! (`report::trial::run`) give the same trials, bit for bit.

use losloc::experiment::rows::CsvRows;
use losloc::experiment::runner::{self, RunOptions, TrialContext};
use losloc::experiment::ExperimentSpec;
use losloc::report::reproduce::run_all;
use losloc::summary::{Summary, TrialRange};

/// Random poses, PSD and pointing noise, every estimator compared, the bound per measurement.
const NOISY: &str = "name = \"noisy-replay\"\nseed = 11\ntrials = 240\n\
    [sensing]\npsd_noise_um = 0.003\npointing_noise_urad = 0.002\n\
    compare = [\"paper\", \"paper-lsq\", \"ml\"]\nbound = \"per-measurement\"\n";

/// The batch's trial CSV, one row of fields per trial.
fn batch_rows(spec: &ExperimentSpec) -> (Vec<Vec<String>>, losloc::summary::Accumulator) {
    let mut csv = CsvRows::new(Vec::new());
    let range = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    let opts = RunOptions {
        threads: 2,
        progress: None,
        rows: Some(&mut csv),
        cancel: None,
    };
    let acc = runner::run(spec, range, opts).unwrap();
    let text = String::from_utf8(csv.into_inner()).unwrap();
    let rows = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (rows, acc)
}

#[test]
fn a_noisy_trial_replays_alike_on_every_path() {
    let spec = ExperimentSpec::from_toml_str(NOISY, "noisy-replay.toml").unwrap();
    let kept = run_all(&spec, 2).unwrap();
    let (rows, acc) = batch_rows(&spec);
    assert_eq!(rows.len(), kept.trials.len());

    // The same statistics: the reproduction report's summary is the batch's.
    let range = TrialRange {
        start: 0,
        end: spec.trials(),
    };
    assert_eq!(
        kept.summary,
        Summary::build(spec.clone(), range, acc, true).unwrap()
    );

    // The same trials: outcome, first convergence, measurements and final offset, to the bit
    // (the CSV writes each number in its shortest round-trip form).
    for (i, (row, t)) in rows.iter().zip(&kept.trials).enumerate() {
        let r = &t.result;
        assert_eq!(row[0], i.to_string());
        assert_eq!(row[13], r.outcome.name(), "trial {i}");
        assert_eq!(
            row[14],
            r.converged_at.map_or(String::new(), |k| k.to_string())
        );
        assert_eq!(row[15], r.iterations.to_string(), "trial {i}");
        let fin: Vec<String> = match r.final_offset {
            Some(o) => o.iter().map(|v| v.to_string()).collect(),
            None => vec![String::new(); 6],
        };
        assert_eq!(row[16..22], fin[..], "trial {i}");
        assert_eq!(t.offsets.len(), r.iterations, "trial {i}");
    }

    // `trial --from-experiment --index i`: the same measurements, offset by offset.
    let ctx = TrialContext::new(&spec);
    for i in [0u64, 7, 123, 239] {
        let input = ctx.poses(i).unwrap().input;
        let report =
            losloc::report::trial::run(&ctx.localizer, &input.start, &input.desired, spec.seed, i)
                .unwrap();
        let offsets: Vec<[f64; 6]> = report.iterations.iter().map(|it| it.offset).collect();
        assert_eq!(offsets, kept.trials[i as usize].offsets, "trial {i}");
        assert_eq!(
            report.outcome,
            kept.trials[i as usize].result.outcome.name()
        );
    }

    // Not vacuous: the sensing noise moves the trials (the study saw every measurement), so a
    // path drawing it from another stream would not replay them.
    let s = kept.summary.sensing.as_ref().expect("a sensing block");
    assert!(s.measurements.unwrap_or(0) > 0, "{s:?}");
    let exact = NOISY.replace("psd_noise_um = 0.003", "psd_noise_um = 0.0");
    let exact = ExperimentSpec::from_toml_str(&exact, "exact.toml").unwrap();
    let exact = run_all(&exact, 2).unwrap();
    let moved = (0..kept.trials.len())
        .filter(|&i| kept.trials[i].offsets != exact.trials[i].offsets)
        .count();
    assert_eq!(moved, kept.trials.len(), "trials moved by the PSD noise");
}
