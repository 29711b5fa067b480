//! A sensing study: which estimators run beside the loop's own on every measurement's readings,
//! and where the Cramér-Rao bound is evaluated; the observer that runs it. The loop's outcome
//! never depends on it (estimators draw no random numbers).

use super::observer::{BoundMode, Comparison, IterationRecord, Measurement, Observer};
use super::outcome::TrialResult;
use crate::estimation::{self, Estimate, EstimationError, EstimatorWarm, Method};
use crate::fisher;

/// An observer's sensing study with a sensor model on: which estimators run beside the loop's own
/// on every measurement's readings, and where the bound is evaluated. The loop's outcome never
/// depends on it (estimators draw no random numbers), only its cost and the `sensing` block do.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Study {
    /// Per method of [`Method::ALL`]: compared on every measurement.
    pub compare: [bool; 3],
    /// Where the bound is evaluated.
    pub bound: BoundMode,
}

impl Study {
    /// Every estimator compared, the bound at every measurement (the engine's behaviour before
    /// studies were opt-in).
    pub const FULL: Study = Study {
        compare: [true; 3],
        bound: BoundMode::PerMeasurement,
    };

    /// The study comparing `methods` (duplicates count once) with the bound where `bound` says.
    pub fn of(methods: &[Method], bound: BoundMode) -> Study {
        Study {
            compare: std::array::from_fn(|k| methods.contains(&Method::ALL[k])),
            bound,
        }
    }

    /// The compared methods, in the order of [`Method::ALL`].
    pub fn methods(&self) -> impl Iterator<Item = Method> + '_ {
        Method::ALL
            .into_iter()
            .zip(self.compare)
            .filter_map(|(m, on)| on.then_some(m))
    }

    /// True when the study does work at each measurement.
    pub fn per_measurement(&self) -> bool {
        self.compare.iter().any(|c| *c) || self.bound == BoundMode::PerMeasurement
    }
}

/// The sensing study as an observer in front of the caller's: at every measurement it runs the
/// compared estimators on the readings (the loop's own estimate reused, the others on a warm
/// start of their own) and the bound where the study asks for it, hands them on, and adds them
/// to the measurement's record.
pub(super) struct StudyObserver<'a, O: Observer + ?Sized> {
    study: Study,
    warm: EstimatorWarm,
    comparison: Option<Comparison>,
    crlb_std: Option<[f64; 6]>,
    inner: &'a mut O,
}

impl<'a, O: Observer + ?Sized> StudyObserver<'a, O> {
    pub(super) fn new(study: Study, inner: &'a mut O) -> Self {
        StudyObserver {
            study,
            warm: EstimatorWarm::default(),
            comparison: None,
            crlb_std: None,
            inner,
        }
    }
}

impl<O: Observer + ?Sized> Observer for StudyObserver<'_, O> {
    fn iteration(&mut self, record: &IterationRecord) {
        self.inner.iteration(&IterationRecord {
            comparison: self.comparison,
            crlb_std: self.crlb_std,
            ..*record
        });
    }

    fn measurement(&mut self, m: &Measurement<'_>) {
        let all = self.study.estimates(m, &mut self.warm);
        let crlb = match self.study.bound {
            BoundMode::PerMeasurement => {
                fisher::crlb(m.aim, &m.estimator.noise, m.true_pose, m.true_psd).map(|b| b.std)
            }
            BoundMode::Desired => None,
        };
        let comparison = compare(self.study.bound, m, &all);
        self.inner.measurement(m);
        self.inner
            .comparison(&comparison, crlb.as_ref().or(m.desired_crlb_std));
        self.comparison = Some(comparison);
        self.crlb_std = crlb;
    }

    fn comparison(&mut self, comparison: &Comparison, crlb_std: Option<&[f64; 6]>) {
        self.inner.comparison(comparison, crlb_std);
    }

    fn finished(&mut self, result: &TrialResult) {
        self.inner.finished(result);
    }
}

impl Study {
    /// The compared methods' estimates of a measurement's readings (`None` for one not
    /// compared): what the loop's estimator computed is reused (its own method, and the paper's
    /// start of the maximum-likelihood fit); the others run once each on `warm`, the paper's
    /// first, the maximum-likelihood fit from it.
    fn estimates(
        &self,
        m: &Measurement<'_>,
        warm: &mut EstimatorWarm,
    ) -> [Option<Result<Estimate, EstimationError>>; 3] {
        let mut all = m.estimates.by_method();
        let run = |method: Method, warm: &mut EstimatorWarm| {
            let e = m.estimator.with_method(method);
            Some(e.estimate(m.aim, m.readings, warm).result)
        };
        if all[0].is_none() && (self.compare[0] || self.compare[2]) {
            all[0] = run(Method::Paper, warm);
        }
        if all[1].is_none() && self.compare[1] {
            all[1] = run(Method::PaperLsq, warm);
        }
        if all[2].is_none() && self.compare[2] {
            all[2] = all[0].map(|p| m.estimator.ml_from(m.aim, m.readings, &p));
        }
        for (slot, on) in all.iter_mut().zip(self.compare) {
            if !on {
                *slot = None;
            }
        }
        all
    }
}

/// Estimation errors and mirror picks of the compared estimators.
fn compare(
    bound: BoundMode,
    m: &Measurement<'_>,
    all: &[Option<Result<Estimate, EstimationError>>; 3],
) -> Comparison {
    let error = |e: &Result<Estimate, EstimationError>| e.map(|e| e.pose.offset_from(m.true_pose));
    Comparison {
        bound,
        errors: all.map(|e| e.as_ref().map(error)),
        mirror: all.map(|e| match e {
            Some(Ok(e)) => estimation::picks_mirror(m.aim, m.true_psd, &e.world_from_psd),
            _ => false,
        }),
    }
}
