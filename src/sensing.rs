//! Line-of-sight aiming and PSD readings (the paper's Section III.B, Figure 2).
//!
//! The source sits at the world origin. At the desired pose it aims ray `i` at target point
//! `(x_Li, 0, z_Li)` of the PSD frame, giving the unit direction `u_i` (Eq. 4). A reading
//! intersects the ray `t u_i`, `t > 0`, with the actual PSD plane (the x-z plane of the PSD frame)
//! and expresses the hit in the PSD frame: `(x_L, z_L)`.

use crate::geometry::{Isometry, Vec3};

/// Number of rays of the paper's estimator.
pub const RAYS: usize = 4;

/// The default target points `(x_L, z_L)` in mm: a square of side 8 mm, in the order of Eq. 6-7
/// (rays 1, 2, 3 form the first triangle, rays 1, 3, 4 the second).
pub const DEFAULT_TARGETS_MM: [[f64; 2]; RAYS] =
    [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]];

/// Default half-size of the PSD's square active area (mm).
pub const DEFAULT_PSD_HALF_SIZE_MM: f64 = 10.0;

/// The sensing set-up: target points and the PSD's active area.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensing {
    /// Target points `(x_L, z_L)` on the PSD (mm).
    pub targets_mm: [[f64; 2]; RAYS],
    /// Half-size of the square active area (mm); a hit outside it is a miss.
    pub psd_half_size_mm: f64,
}

impl Default for Sensing {
    fn default() -> Self {
        Sensing {
            targets_mm: DEFAULT_TARGETS_MM,
            psd_half_size_mm: DEFAULT_PSD_HALF_SIZE_MM,
        }
    }
}

/// The rays aimed at the desired pose: unit directions and their lengths to the targets there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    /// Unit direction of each ray in the world frame.
    pub directions: [Vec3; RAYS],
    /// Distance from the source to each target at the desired pose (mm): Newton's start.
    pub lengths_mm: [f64; RAYS],
}

/// One PSD reading per ray: `(x_L, z_L)` in mm.
pub type Readings = [[f64; 2]; RAYS];

/// A ray that does not produce a reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsdMiss {
    /// 0-based ray index.
    pub ray: usize,
}

impl Sensing {
    /// Aims the rays at the targets of the PSD at `world_from_psd` (the desired pose).
    pub fn aim(&self, world_from_psd: &Isometry) -> Aim {
        let mut directions = [Vec3::ZERO; RAYS];
        let mut lengths_mm = [0.0; RAYS];
        for (i, t) in self.targets_mm.iter().enumerate() {
            let w = world_from_psd.transform_point(Vec3::new(t[0], 0.0, t[1]));
            lengths_mm[i] = w.norm();
            directions[i] = w * (1.0 / lengths_mm[i]);
        }
        Aim {
            directions,
            lengths_mm,
        }
    }

    /// Reads the PSD at `world_from_psd` (the actual pose): the hit of each ray in the PSD frame.
    /// A ray parallel to the plane, hitting behind the source, or landing outside the active area
    /// is a miss.
    pub fn read(&self, aim: &Aim, world_from_psd: &Isometry) -> Result<Readings, PsdMiss> {
        let normal = world_from_psd.rot.column(1);
        let origin = world_from_psd.trans;
        let along = normal.dot(origin);
        let mut out = [[0.0; 2]; RAYS];
        for (ray, u) in aim.directions.iter().enumerate() {
            let t = along / normal.dot(*u);
            if !(t > 0.0 && t.is_finite()) {
                return Err(PsdMiss { ray });
            }
            let local = world_from_psd.inverse_transform_point(*u * t);
            let (x, z) = (local.0[0], local.0[2]);
            if !(x.abs() <= self.psd_half_size_mm && z.abs() <= self.psd_half_size_mm) {
                return Err(PsdMiss { ray });
            }
            out[ray] = [x, z];
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;

    #[test]
    fn reading_at_the_desired_pose_returns_the_targets() {
        let s = Sensing::default();
        let psd = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0).to_isometry();
        let aim = s.aim(&psd);
        let r = s.read(&aim, &psd).unwrap();
        for i in 0..RAYS {
            assert!((r[i][0] - s.targets_mm[i][0]).abs() < 1e-12);
            assert!((r[i][1] - s.targets_mm[i][1]).abs() < 1e-12);
            assert!((aim.directions[i].norm() - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn misses() {
        let s = Sensing {
            psd_half_size_mm: 5.0,
            ..Sensing::default()
        };
        let aim = s.aim(&Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry());
        // Shifted by 2 mm: the (-4, -4) target lands at (-6, -4), off a 5 mm half-size PSD.
        let moved = Pose::new(2.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        assert_eq!(s.read(&aim, &moved), Err(PsdMiss { ray: 0 }));
        // Behind the source.
        let behind = Pose::new(0.0, -300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        assert!(s.read(&aim, &behind).is_err());
        // Edge-on: the plane contains the source's rays' direction.
        let edge = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 90.0).to_isometry();
        assert!(s.read(&aim, &edge).is_err());
    }
}
