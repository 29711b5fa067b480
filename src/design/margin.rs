//! The margin: how far inside the PSD's active area every target must lie so that every ray stays
//! on the PSD while the loop runs.
//!
//! Rays are aimed at the desired pose, where each hits its target exactly; the PSD is read at the
//! platform's true pose, which the loop's first move leaves furthest from the desired one: from the
//! start joints `q_0` (`IK(P_start)`, or `(1 + eta) IK(P_start)` from home) the move
//! `IK(P_d) - IK(P_start)` executes as `(1 + eta)` times itself, so the first measurement is made at
//! `FK(q_0 + (1 + eta) (IK(P_d) - IK(P_start)))`. Every later move corrects an estimate and is
//! `eta` times smaller, so its offsets are smaller unless the loop diverges (a failure either way).
//! For each pair the hit of rays aimed at the corners and the centre of the PSD's square is
//! computed at that pose (the hit moves from its target by a nearly affine function of the target,
//! so its largest move over the square is at a corner); the joint noise adds `4 sigma` per joint
//! through the hit's sensitivity to each joint (central differences at the centre). The margin is
//! the largest move of either coordinate over the pairs times [`SAFETY`] (pairs not drawn may
//! move a little further), and the targets may lie in `|x_L|, |z_L| <= a` with
//! `a = psd_half_size_mm - margin` rounded down to steps of `1 / TARGETS_PER_MM` mm. A pair whose first
//! pose cannot be solved (FK failure, a ray parallel to the PSD) is counted, not used: its trial
//! fails before any ray could miss.

use rayon::prelude::*;
use serde::Serialize;

use super::poses::Pair;
use super::TARGETS_PER_MM;
use crate::experiment::ExperimentSpec;
use crate::fisher;
use crate::geometry::Isometry;
use crate::localization::StartMode;
use crate::mechanism::{JointsMm, Kinematics};
use crate::mechanisms::{Mechanism, Warm};
use crate::sensing::{Sensing, Targets};

/// The factor on the largest move over the drawn pairs.
pub const SAFETY: f64 = 1.25;

/// Joint noise allowance, in standard deviations.
pub const NOISE_SIGMAS: f64 = 4.0;

/// The margin and the square the targets may lie in.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Margin {
    /// Largest move of a hit from its target over the pairs (mm), before the safety factor.
    pub largest_move_mm: f64,
    /// The margin: `SAFETY` times the largest move (mm).
    pub margin_mm: f64,
    /// Half-size of the square the targets lie in (mm): the PSD's half-size less the margin,
    /// rounded down to 0.1 um.
    pub usable_half_size_mm: f64,
    /// Pairs whose first measurement could not be solved (left out).
    pub pairs_left_out: usize,
}

/// The margin of `spec` over `pairs` (see the module's text).
pub(crate) fn margin(spec: &ExperimentSpec, pairs: &[Pair]) -> Margin {
    let m = spec.mechanism();
    let h = spec.sensing.psd_half_size_mm;
    let probes = Targets::new(&[[-h, -h], [h, -h], [h, h], [-h, h], [0.0, 0.0]]).expect("5 points");
    let sensing = Sensing::with_targets(probes);
    let moves: Vec<Option<f64>> = pairs
        .par_iter()
        .map(|p| largest_move(spec, &m, &sensing, p))
        .collect();
    let largest = moves.iter().flatten().fold(0.0f64, |a, b| a.max(*b));
    let margin_mm = SAFETY * largest;
    let usable = ((h - margin_mm) * TARGETS_PER_MM).floor() / TARGETS_PER_MM;
    Margin {
        largest_move_mm: largest,
        margin_mm,
        usable_half_size_mm: if usable > 0.0 { usable } else { 0.0 },
        pairs_left_out: moves.iter().filter(|v| v.is_none()).count(),
    }
}

/// The joints of the first measurement of `p`.
fn first_joints(spec: &ExperimentSpec, p: &Pair) -> JointsMm {
    // The nominal machine's gains: the experiment's eta, per joint where it gives six.
    let eta = &spec.actuation.eta;
    let gains: [f64; 6] = eta.per_joint().unwrap_or([eta.mean(); 6]).map(|e| 1.0 + e);
    std::array::from_fn(|i| {
        let gain = gains[i];
        let q0 = match spec.r#loop.start_mode {
            StartMode::Exact => p.start_joints[i],
            StartMode::FromHome => gain * p.start_joints[i],
        };
        q0 + gain * (p.desired_ik.joints[i] - p.start_joints[i])
    })
}

/// The hits of the probe rays (aimed at the desired pose) at the joints `q`.
fn hits(
    m: &Mechanism,
    sensing: &Sensing,
    (aim_psd, warm): (&Isometry, Warm),
    q: &JointsMm,
) -> Option<Vec<[f64; 2]>> {
    let pose = m.forward(q, &mut { warm }).ok()?.pose;
    let psd = m.world_from_psd(&pose.to_isometry());
    let aim = sensing.aim(aim_psd);
    aim.directions()
        .iter()
        .map(|u| fisher::local_reading(&psd, *u).map(|(r, _)| r))
        .collect()
}

/// The largest move of a probe ray's hit over the first measurement of `p`, joint noise included.
fn largest_move(spec: &ExperimentSpec, m: &Mechanism, sensing: &Sensing, p: &Pair) -> Option<f64> {
    let aim_psd = m.world_from_psd(&p.desired.to_isometry());
    let from = (&aim_psd, p.desired_ik.warm);
    let q = first_joints(spec, p);
    let at = hits(m, sensing, from, &q)?;
    let probes = sensing.targets.as_slice();
    let mut worst = 0.0f64;
    for (hit, target) in at.iter().zip(probes) {
        for c in 0..2 {
            worst = worst.max((hit[c] - target[c]).abs());
        }
    }
    let sigma = spec.actuation.sigma_um / 1000.0;
    if sigma > 0.0 {
        let step = 1e-3;
        let mut noise = [0.0f64; 2];
        for j in 0..6 {
            let (mut plus, mut minus) = (q, q);
            plus[j] += step;
            minus[j] -= step;
            let (hp, hm) = (
                hits(m, sensing, from, &plus)?,
                hits(m, sensing, from, &minus)?,
            );
            for c in 0..2 {
                noise[c] += ((hp[4][c] - hm[4][c]) / (2.0 * step)).abs();
            }
        }
        worst += NOISE_SIGMAS * sigma * noise[0].max(noise[1]);
    }
    worst.is_finite().then_some(worst)
}
