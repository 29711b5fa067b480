//! The (start, desired) pose pairs a design is made over: for random poses, pair `i` is drawn from
//! trial `i`'s pose stream of the design seed exactly as the runner draws a trial's (start first,
//! then desired, each redrawn until admissible), so with the experiment's own seed they are its
//! first `M` trials' poses; for cases, the listed pairs.

use rayon::prelude::*;

use super::DesignError;
use crate::experiment::sampling::{self, PoseBox};
use crate::experiment::{streams, ExperimentSpec, PoseSource};
use crate::geometry::Pose;
use crate::mechanism::{IkSolution, JointsMm, Kinematics};
use crate::mechanisms::Warm;

/// One pair and the joints of both poses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Pair {
    pub start: Pose,
    pub desired: Pose,
    pub start_joints: JointsMm,
    pub desired_ik: IkSolution<Warm>,
}

/// The first `count` pairs of `spec` drawn with `seed`, or its cases (see the module's text).
pub(crate) fn pairs(
    spec: &ExperimentSpec,
    seed: u64,
    count: usize,
) -> Result<Vec<Pair>, DesignError> {
    let m = spec.mechanism();
    let ik = |index: usize, p: &Pose| {
        m.inverse(p).map_err(|e| DesignError::Sampling {
            index,
            reason: e.to_string(),
        })
    };
    match &spec.poses {
        PoseSource::Cases(c) => c
            .cases
            .iter()
            .enumerate()
            .map(|(i, case)| {
                let (start, desired) = (case.start_pose(), case.desired_pose());
                Ok(Pair {
                    start,
                    desired,
                    start_joints: ik(i, &start)?.joints,
                    desired_ik: ik(i, &desired)?,
                })
            })
            .collect(),
        PoseSource::Random(r) => {
            let home = spec.home_pose();
            (0..count)
                .into_par_iter()
                .map(|i| {
                    let mut rng = streams::pose_rng(seed, i as u64);
                    let mut draw = |mm, deg, which| {
                        let bx = PoseBox {
                            half_width_mm: mm,
                            half_width_deg: deg,
                        };
                        sampling::draw_admissible(
                            &mut rng,
                            &m,
                            &home,
                            &bx,
                            r.joint_margin_mm,
                            r.max_draws,
                            which,
                        )
                        .map_err(|e| DesignError::Sampling {
                            index: i,
                            reason: e.to_string(),
                        })
                    };
                    let s = draw(r.start_half_width_mm, r.start_half_width_deg, "start")?;
                    let d = draw(r.desired_half_width_mm, r.desired_half_width_deg, "desired")?;
                    Ok(Pair {
                        start: s.pose,
                        desired: d.pose,
                        start_joints: s.admissibility.ik.joints,
                        desired_ik: d.admissibility.ik,
                    })
                })
                .collect::<Vec<Result<Pair, DesignError>>>()
                // In pose order: the first failure is the same at any thread count.
                .into_iter()
                .collect()
        }
    }
}
