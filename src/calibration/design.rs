//! The d-optimal choice of a campaign's poses (`losloc campaign --design d-optimal`): from
//! [`CANDIDATES_PER_POSE`] times as many admissible candidates as poses, greedily the pose that
//! most raises `log det` of the identification's Fisher information (Fedorov's sequential
//! D-optimal design, 1972): with `A` the information of the poses chosen so far (plus a tiny
//! ridge) and `G_i` candidate `i`'s whitened Jacobian rows in the identifiable coordinates of all
//! candidates, the next pose maximizes `log det(I + G_i A^-1 G_i^T)` (the determinant lemma).
//!
//! The information is evaluated at the experiment's explicit values (what a lab knows before it
//! measures), every group fitted, unit weights (the sensor model weighs every reading alike).

use faer::linalg::solvers::DenseSolveCore;
use faer::{Mat, Side};

use super::fit::split;
use super::model::{commanded_direction, steering_angles, PoseRays, Problem, Ray};
use super::params::{self, Group};
use crate::draws::sampling::Admitted;
use crate::draws::streams::TrialRng;
use crate::localization::Localizer;
use crate::mechanism::Kinematics;

/// Candidates drawn per pose of a d-optimal campaign.
pub const CANDIDATES_PER_POSE: usize = 10;

/// The greedy design over candidates' information blocks.
pub struct Greedy {
    /// Per candidate, its rows in the identifiable coordinates (`None`: the model cannot predict
    /// it).
    blocks: Vec<Option<Mat<f64>>>,
    info: Mat<f64>,
    taken: Vec<bool>,
}

/// The rays the nominal aim sends at candidate `a`'s believed pose (readings not needed).
fn rays_of<M: Kinematics>(loc: &Localizer<M>, a: &Admitted<M::Warm>) -> PoseRays {
    let model = &loc.mechanism;
    let aim = loc
        .sensing
        .aim(&model.world_from_psd(&a.pose.to_isometry()));
    PoseRays {
        pose: 0,
        q_mm: a.admissibility.ik.joints,
        rays: aim
            .directions()
            .iter()
            .map(|u| Ray {
                commanded: commanded_direction(steering_angles(*u)),
                read_mm: [0.0; 2],
                sigma_mm: 1.0,
            })
            .collect(),
    }
}

impl Greedy {
    /// The design over `candidates` on `loc`'s explicit values.
    pub fn new<M: Kinematics>(loc: &Localizer<M>, candidates: &[Admitted<M::Warm>]) -> Greedy {
        let model = &loc.mechanism;
        let values = loc
            .as_built
            .values::<M, TrialRng>(model, loc.actuation.eta, None);
        let ps = params::parameters(model, &values, &Default::default(), &Group::ALL);
        let theta = params::get_all(&ps, &values);
        let jacs: Vec<Option<(usize, Vec<f64>)>> = candidates
            .iter()
            .map(|a| {
                let poses = [rays_of(loc, a)];
                let p = Problem {
                    model,
                    base: values,
                    params: &ps,
                    poses: &poses,
                };
                p.jacobian(&theta).ok().map(|j| (p.len(), j))
            })
            .collect();
        let np = ps.len();
        let all: Vec<&(usize, Vec<f64>)> = jacs.iter().flatten().collect();
        let n: usize = all.iter().map(|(n, _)| n).sum();
        let mut stacked = vec![0.0; n * np];
        let mut row = 0;
        for (ni, j) in &all {
            for c in 0..np {
                stacked[c * n + row..c * n + row + ni].copy_from_slice(&j[c * ni..(c + 1) * ni]);
            }
            row += ni;
        }
        let s = split(&stacked, n.max(1));
        let blocks = jacs
            .iter()
            .map(|j| {
                let (ni, j) = j.as_ref()?;
                let s = s.as_ref()?;
                Some(Mat::from_fn(*ni, s.rank, |i, k| {
                    (0..np)
                        .map(|c| j[c * ni + i] * s.vector(k)[c] / s.scales[c])
                        .sum::<f64>()
                }))
            })
            .collect();
        let r = s.as_ref().map_or(0, |s| s.rank);
        Greedy {
            blocks,
            info: Mat::from_fn(r, r, |i, j| if i == j { 1e-9 } else { 0.0 }),
            taken: vec![false; candidates.len()],
        }
    }

    /// The candidate not yet taken that most raises `log det` of the information.
    pub fn best(&self) -> Option<usize> {
        let inv = self.info.llt(Side::Lower).ok()?.inverse();
        let gain = |g: &Mat<f64>| -> Option<f64> {
            let m = g * &inv * g.transpose();
            let m = Mat::from_fn(m.nrows(), m.ncols(), |i, j| {
                m[(i, j)] + if i == j { 1.0 } else { 0.0 }
            });
            let l = m.llt(Side::Lower).ok()?;
            Some((0..m.nrows()).map(|i| 2.0 * l.L()[(i, i)].ln()).sum())
        };
        let mut best: Option<(usize, f64)> = None;
        for (i, b) in self.blocks.iter().enumerate() {
            let Some(g) = b.as_ref().filter(|_| !self.taken[i]) else {
                continue;
            };
            if let Some(v) = gain(g).filter(|v| best.is_none_or(|(_, b)| *v > b)) {
                best = Some((i, v));
            }
        }
        best.map(|(i, _)| i)
    }

    /// Marks candidate `i` taken; its information is added when `measured`.
    pub fn take(&mut self, i: usize, measured: bool) {
        self.taken[i] = true;
        if let (true, Some(g)) = (measured, &self.blocks[i]) {
            self.info = &self.info + g.transpose() * g;
        }
    }
}
