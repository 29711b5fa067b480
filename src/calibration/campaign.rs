//! A simulated calibration campaign (`losloc campaign`): trial `index`'s machine as built (the
//! values a run builds it from, [`draws::machine_values_of_trial`]), driven to admissible poses
//! drawn uniformly in the experiment's desired box from the trial's campaign pose stream
//! ([`streams::campaign_pose_rng`]), its rays aimed by the nominal aim at the pose the controller
//! believes, sent by the source as built and read by the PSD as built through the experiment's
//! sensor models (drawing from [`streams::campaign_sensing_rng`]), exactly as a trial's
//! measurement reads them (`Sensing::read_through_into`).
//!
//! The joints stand where the controller commands them (a campaign reads each joint's encoder,
//! whose zero error is the joint offset); eta and backlash act on moves and play no part. A pose
//! whose true FK fails or whose rays miss the PSD is drawn again (counted).

use rand::Rng;

use super::design::{self, Greedy};
use super::model::steering_angles;
use super::readings::RayReading;
use crate::as_built::{BuildError, Built, MachineValues};
use crate::draws::sampling::{self, Admitted, PoseBox, SamplingExhausted};
use crate::draws::{self, streams};
use crate::geometry::Pose;
use crate::localization::Localizer;
use crate::mechanism::Kinematics;
use crate::sensing::{Aim, Readings};

/// How a campaign's poses are drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Design {
    /// The centre of the box (the experiment's home).
    pub home: Pose,
    /// The experiment's desired box.
    pub pose_box: PoseBox,
    /// The joint margin of the admissibility (mm).
    pub margin_mm: f64,
    /// Most draws per pose (the experiment's `max_draws`), and most poses redrawn in all.
    pub max_draws: u64,
    /// The experiment's master seed.
    pub seed: u64,
    /// The trial whose machine is measured.
    pub index: u64,
    /// Poses measured.
    pub poses: usize,
    /// Choose the poses d-optimally from [`design::CANDIDATES_PER_POSE`] times as many
    /// candidates ([`design`]) instead of taking them as drawn.
    pub d_optimal: bool,
}

/// A campaign's readings and the machine they were read on.
#[derive(Clone, Debug, PartialEq)]
pub struct Campaign {
    /// One per ray, pose after pose.
    pub rows: Vec<RayReading>,
    /// The machine's values (explicit and drawn).
    pub truth: MachineValues,
    /// Admissible poses drawn again because their true FK failed or a ray missed the PSD.
    pub redrawn: u64,
}

/// Why a campaign could not be made.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CampaignError {
    /// The trial's machine cannot be built.
    #[error("trial's machine as built: {0}")]
    Machine(#[from] BuildError),
    /// No admissible pose in the box.
    #[error("{0}")]
    Sampling(#[from] SamplingExhausted),
    /// Too many poses whose rays miss the PSD of the machine as built (or whose FK fails).
    #[error("{redrawn} admissible poses missed the PSD of the machine as built or failed its FK")]
    Misses {
        /// Poses drawn again.
        redrawn: u64,
    },
}

/// The aim's directions as the source as built sends them.
fn sent<M>(built: &Built<M>, aim: &Aim) -> Aim {
    let mut out = *aim;
    if let Some(st) = built.los.steering {
        for d in &mut out.directions[..aim.len()] {
            *d = st.sent(*d);
        }
    }
    out
}

/// Reads pose `a` (number `pose`) on `built` into `rows`; `None` when its FK fails or a ray
/// misses.
fn measure<M: Kinematics, R: Rng + ?Sized>(
    loc: &Localizer<M>,
    built: &Built<M>,
    (pose, a): (u64, &Admitted<M::Warm>),
    rng: &mut R,
    rows: &mut Vec<RayReading>,
) -> Option<()> {
    let model = &loc.mechanism;
    let m = built.mechanism(model);
    let (q, mut warm) = (a.admissibility.ik.joints, a.admissibility.ik.warm);
    let truth = m.forward(&built.fk_joints(&q), &mut warm).ok()?.pose;
    let frame = built
        .los
        .reading_frame(&m.world_from_psd(&truth.to_isometry()));
    let aim = loc
        .sensing
        .aim(&model.world_from_psd(&a.pose.to_isometry()));
    let mut read = Readings::zeros(aim.len());
    let response = built.los.response.as_ref();
    loc.sensing
        .read_through_into(&sent(built, &aim), &frame, response, rng, &mut read)
        .ok()?;
    let noise = &loc.sensing.noise;
    for k in 0..aim.len() {
        rows.push(RayReading {
            pose,
            q_mm: q,
            steering_rad: steering_angles(aim.directions[k]),
            xz_mm: read[k],
            sigma_mm: (!noise.is_exact()).then(|| noise.reading_sigma_mm(aim.lengths_mm[k])),
        });
    }
    Some(())
}

/// The campaign of `design` on `loc`'s trial machine.
///
/// # Errors
/// The machine cannot be built, the box has no admissible pose, or too many poses miss.
pub fn campaign<M: Kinematics>(
    loc: &Localizer<M>,
    design: &Design,
) -> Result<Campaign, CampaignError> {
    let truth = draws::machine_values_of_trial(loc, design.seed, design.index);
    let built = truth.build(&loc.mechanism)?;
    let mut run = Run {
        loc,
        design,
        built: &built,
        poses_rng: streams::campaign_pose_rng(design.seed, design.index),
        sensing_rng: streams::campaign_sensing_rng(design.seed, design.index),
        rows: Vec::new(),
        redrawn: 0,
    };
    if design.d_optimal {
        run.d_optimal()?;
    } else {
        run.random()?;
    }
    Ok(Campaign {
        rows: run.rows,
        truth,
        redrawn: run.redrawn,
    })
}

/// A campaign in progress.
struct Run<'a, M: Kinematics> {
    loc: &'a Localizer<M>,
    design: &'a Design,
    built: &'a Built<M>,
    poses_rng: streams::TrialRng,
    sensing_rng: streams::TrialRng,
    rows: Vec<RayReading>,
    redrawn: u64,
}

impl<M: Kinematics> Run<'_, M> {
    fn draw(&mut self) -> Result<Admitted<M::Warm>, SamplingExhausted> {
        let d = self.design;
        sampling::draw_admissible(
            &mut self.poses_rng,
            &self.loc.mechanism,
            &d.home,
            &d.pose_box,
            d.margin_mm,
            d.max_draws,
            "campaign",
        )
    }

    /// Measures `a` as pose `pose`; false (counted, nothing kept) when it misses.
    fn measure(&mut self, pose: u64, a: &Admitted<M::Warm>) -> Result<bool, CampaignError> {
        let before = self.rows.len();
        let (loc, built) = (self.loc, self.built);
        if measure(loc, built, (pose, a), &mut self.sensing_rng, &mut self.rows).is_some() {
            return Ok(true);
        }
        self.rows.truncate(before);
        self.redrawn += 1;
        if self.redrawn > self.design.max_draws {
            return Err(CampaignError::Misses {
                redrawn: self.redrawn,
            });
        }
        Ok(false)
    }

    fn random(&mut self) -> Result<(), CampaignError> {
        let mut measured = 0u64;
        while measured < self.design.poses as u64 {
            let a = self.draw()?;
            measured += u64::from(self.measure(measured, &a)?);
        }
        Ok(())
    }

    fn d_optimal(&mut self) -> Result<(), CampaignError> {
        let count = design::CANDIDATES_PER_POSE * self.design.poses;
        let candidates = (0..count)
            .map(|_| self.draw())
            .collect::<Result<Vec<_>, _>>()?;
        let mut greedy = Greedy::new(self.loc, &candidates);
        let mut measured = 0u64;
        while measured < self.design.poses as u64 {
            let Some(i) = greedy.best() else {
                return Err(CampaignError::Misses {
                    redrawn: self.redrawn,
                });
            };
            let ok = self.measure(measured, &candidates[i])?;
            greedy.take(i, ok);
            measured += u64::from(ok);
        }
        Ok(())
    }
}
