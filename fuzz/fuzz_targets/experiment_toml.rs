//! Experiment parsing: any text either parses into a spec that validates, or gives an error.
#![no_main]
use libfuzzer_sys::fuzz_target;
use losloc::experiment::ExperimentSpec;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    if let Ok(spec) = ExperimentSpec::from_toml_str(text, "fuzz.toml") {
        // A parsed spec is valid, and its resolved form round-trips through JSON.
        spec.validate().expect("parsed specs validate");
        let json = serde_json::to_string(&spec).expect("serializes");
        let back: ExperimentSpec = serde_json::from_str(&json).expect("round-trips");
        assert_eq!(back.trials(), spec.trials());
        // Building the trial set-up never panics.
        let _ = spec.localizer();
    }
});
