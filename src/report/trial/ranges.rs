//! The range of every numeric option of a trial, each rule written once: [`TrialOptions::
//! validate`](super::TrialOptions::validate) checks a set of options against them, and the CLI's
//! parsers of `losloc trial`'s flags check each flag against the same table as they read it (so
//! that clap's message names the flag).

use super::{TrialOptionError, MAX_COUNT};
use crate::experiment::spec::MAX_ETA;

/// A range that an option's value must lie in; NaN and infinities lie in none.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum Range {
    /// `(-1, 1]`: a systematic error per mm of move, at most 100%.
    Eta,
    /// `>= 0`.
    NonNegative,
    /// `> 0`.
    Positive,
    /// A whole count in `1..=1000` ([`MAX_COUNT`]).
    Count,
}

impl Range {
    /// Whether `v` lies in the range.
    pub fn admits(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Eta => v > -1.0 && v <= MAX_ETA,
                Range::NonNegative => v >= 0.0,
                Range::Positive => v > 0.0,
                Range::Count => v.fract() == 0.0 && (1.0..=f64::from(MAX_COUNT)).contains(&v),
            }
    }

    /// The rule, as a message says it after "must be".
    pub fn rule(self) -> &'static str {
        match self {
            Range::Eta => "in (-1, 1] (at most a 100% systematic error per mm of move)",
            Range::NonNegative => ">= 0",
            Range::Positive => "> 0",
            Range::Count => "in 1..=1000",
        }
    }
}

/// A numeric option of a trial: a field of [`TrialOptions`](super::TrialOptions), a keyword of
/// Python's `trial()`, a flag of `losloc trial` (its [`name`](Self::name) in kebab-case).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum TrialOption {
    /// `eta`.
    Eta,
    /// `sigma_um`.
    SigmaUm,
    /// `max_iterations`.
    MaxIterations,
    /// `iterations`.
    Iterations,
    /// `tolerance_mm`.
    ToleranceMm,
    /// `tolerance_deg`.
    ToleranceDeg,
    /// `psd_noise_um`.
    PsdNoiseUm,
    /// `psd_resolution_um`.
    PsdResolutionUm,
    /// `pointing_noise_urad`.
    PointingNoiseUrad,
    /// `readings_per_ray`.
    ReadingsPerRay,
}

impl TrialOption {
    /// Every option, in the order [`TrialOptions::validate`](super::TrialOptions::validate)
    /// checks them.
    pub const ALL: [TrialOption; 10] = [
        TrialOption::Eta,
        TrialOption::SigmaUm,
        TrialOption::MaxIterations,
        TrialOption::Iterations,
        TrialOption::ToleranceMm,
        TrialOption::ToleranceDeg,
        TrialOption::PsdNoiseUm,
        TrialOption::PsdResolutionUm,
        TrialOption::PointingNoiseUrad,
        TrialOption::ReadingsPerRay,
    ];

    /// The option's name (`sigma_um`): the field, and Python's keyword.
    pub fn name(self) -> &'static str {
        match self {
            TrialOption::Eta => "eta",
            TrialOption::SigmaUm => "sigma_um",
            TrialOption::MaxIterations => "max_iterations",
            TrialOption::Iterations => "iterations",
            TrialOption::ToleranceMm => "tolerance_mm",
            TrialOption::ToleranceDeg => "tolerance_deg",
            TrialOption::PsdNoiseUm => "psd_noise_um",
            TrialOption::PsdResolutionUm => "psd_resolution_um",
            TrialOption::PointingNoiseUrad => "pointing_noise_urad",
            TrialOption::ReadingsPerRay => "readings_per_ray",
        }
    }

    /// The option's range: the one table of them.
    pub fn range(self) -> Range {
        match self {
            TrialOption::Eta => Range::Eta,
            TrialOption::SigmaUm
            | TrialOption::PsdNoiseUm
            | TrialOption::PsdResolutionUm
            | TrialOption::PointingNoiseUrad => Range::NonNegative,
            TrialOption::ToleranceMm | TrialOption::ToleranceDeg => Range::Positive,
            TrialOption::MaxIterations | TrialOption::Iterations | TrialOption::ReadingsPerRay => {
                Range::Count
            }
        }
    }

    /// `v` if it lies in the option's range.
    ///
    /// # Errors
    /// The option, the value and the rule it breaks.
    pub fn check(self, v: f64) -> Result<f64, TrialOptionError> {
        let range = self.range();
        if range.admits(v) {
            Ok(v)
        } else {
            Err(TrialOptionError {
                option: self.name(),
                value: v.to_string(),
                rule: range.rule(),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_range_admits_its_values_and_refuses_the_rest() {
        let cases: [(Range, &[f64], &[f64]); 4] = [
            (
                Range::Eta,
                &[-0.999, 0.0, 0.02, 1.0],
                &[-1.0, 1.0001, 1e300],
            ),
            (Range::NonNegative, &[0.0, 1e-9, 1e300], &[-1e-12, -1.0]),
            (Range::Positive, &[1e-12, 4.0], &[0.0, -1.0]),
            (
                Range::Count,
                &[1.0, 10.0, 1000.0],
                &[0.0, 1001.0, 1.5, -1.0],
            ),
        ];
        for (range, good, bad) in cases {
            for v in good {
                assert!(range.admits(*v), "{range:?} refuses {v}");
            }
            for v in bad
                .iter()
                .chain(&[f64::NAN, f64::INFINITY, f64::NEG_INFINITY])
            {
                assert!(!range.admits(*v), "{range:?} admits {v}");
            }
        }
        // The rules' texts say the limits the checks use.
        assert!(Range::Count.rule().ends_with(&MAX_COUNT.to_string()));
        assert!(Range::Eta
            .rule()
            .starts_with(&format!("in (-1, {MAX_ETA}]")));
    }

    #[test]
    fn every_option_has_its_own_name_and_refuses_by_its_rule() {
        let mut names: Vec<&str> = TrialOption::ALL.iter().map(|o| o.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), TrialOption::ALL.len());
        let e = TrialOption::ReadingsPerRay.check(0.0).unwrap_err();
        assert_eq!(e.to_string(), "readings_per_ray=0: must be in 1..=1000");
        assert_eq!(TrialOption::ToleranceMm.check(0.5), Ok(0.5));
    }
}
