//! Summary parsing (what `merge` and `check` read): any bytes either parse into a summary whose
//! statistics can be rebuilt, or give an error.
#![no_main]
use libfuzzer_sys::fuzz_target;
use losloc::experiment::ExperimentSpec;
use losloc::summary::Summary;

fuzz_target!(|data: &[u8]| {
    if let Ok(s) = serde_json::from_slice::<Summary<ExperimentSpec>>(data) {
        // Rebuilding the derived statistics from the state never panics and never writes NaN.
        let mut acc = s.state.clone();
        acc.merge(&s.state);
        let rebuilt = Summary::build(s.experiment.clone(), s.trial_range, acc, true).expect("builds");
        let json = rebuilt.to_json().expect("serializes");
        assert!(!json.contains("NaN") && !json.contains("inf"));
    }
});
