//! The LOS system as built: the source's position and steering, the PSD's mounting and its
//! response (`docs/as-built.md`).

use rand::Rng;

use super::perturb;
use crate::geometry::{Isometry, Rot3, Vec3};
pub use crate::sensing::PsdResponse;

/// The LOS system's errors (library units: mm, rad; all zero: the model).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LosErrors {
    /// The rays leave from this point (world, mm) instead of the origin.
    pub source_offset_mm: [f64; 3],
    /// Steering gain errors `[gx, gz]`: angle `a` is sent as `(1 + g) a + o`.
    pub steering_gain_error: [f64; 2],
    /// Steering offsets `[ox, oz]` (rad).
    pub steering_offset_rad: [f64; 2],
    /// The PSD's mounting offset in the nominal PSD frame (mm).
    pub psd_offset_mm: [f64; 3],
    /// The PSD's mounting rotation, a rotation vector in the nominal PSD frame (rad).
    pub psd_rotation_rad: [f64; 3],
    /// Scale errors `[sx, sz]` of the PSD's readings.
    pub psd_scale_error: [f64; 2],
    /// Radial distortion `k` (1/mm^2): a hit at radius `r` reads `(1 + k r^2)` times as far out.
    pub psd_distortion_per_mm2: f64,
}

/// Standard deviations of the LOS system's tolerances, per component (mm, rad).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LosSigmas {
    /// Of each source offset component (mm).
    pub source_offset_mm: f64,
    /// Of each steering gain error.
    pub steering_gain: f64,
    /// Of each steering offset (rad).
    pub steering_offset_rad: f64,
    /// Of each PSD offset component (mm).
    pub psd_offset_mm: f64,
    /// Of each PSD rotation component (rad).
    pub psd_rotation_rad: f64,
    /// Of each PSD scale error.
    pub psd_scale: f64,
}

impl LosSigmas {
    /// No tolerances.
    pub const NONE: LosSigmas = LosSigmas {
        source_offset_mm: 0.0,
        steering_gain: 0.0,
        steering_offset_rad: 0.0,
        psd_offset_mm: 0.0,
        psd_rotation_rad: 0.0,
        psd_scale: 0.0,
    };

    /// True when any is positive.
    pub fn any(&self) -> bool {
        [
            self.source_offset_mm,
            self.steering_gain,
            self.steering_offset_rad,
            self.psd_offset_mm,
            self.psd_rotation_rad,
            self.psd_scale,
        ]
        .iter()
        .any(|s| *s > 0.0)
    }
}

fn nonzero(v: &[f64]) -> bool {
    v.iter().any(|x| *x != 0.0)
}

impl LosErrors {
    /// The model's LOS system.
    pub const NONE: LosErrors = LosErrors {
        source_offset_mm: [0.0; 3],
        steering_gain_error: [0.0; 2],
        steering_offset_rad: [0.0; 2],
        psd_offset_mm: [0.0; 3],
        psd_rotation_rad: [0.0; 3],
        psd_scale_error: [0.0; 2],
        psd_distortion_per_mm2: 0.0,
    };

    /// Adds the tolerance draws (15, in the order of the fields; the distortion has none).
    pub(super) fn perturb<R: Rng + ?Sized>(&mut self, s: &LosSigmas, rng: &mut R) {
        perturb(&mut self.source_offset_mm, |_| s.source_offset_mm, rng);
        perturb(&mut self.steering_gain_error, |_| s.steering_gain, rng);
        perturb(
            &mut self.steering_offset_rad,
            |_| s.steering_offset_rad,
            rng,
        );
        perturb(&mut self.psd_offset_mm, |_| s.psd_offset_mm, rng);
        perturb(&mut self.psd_rotation_rad, |_| s.psd_rotation_rad, rng);
        perturb(&mut self.psd_scale_error, |_| s.psd_scale, rng);
    }

    /// The transforms these errors make, each `None` where its values are all zero.
    pub fn built(&self) -> BuiltLos {
        let [sx, sy, sz] = self.source_offset_mm;
        let steering = nonzero(&self.steering_gain_error) || nonzero(&self.steering_offset_rad);
        let mount = nonzero(&self.psd_offset_mm) || nonzero(&self.psd_rotation_rad);
        let response = nonzero(&self.psd_scale_error) || self.psd_distortion_per_mm2 != 0.0;
        let [ox, oy, oz] = self.psd_offset_mm;
        let [rx, ry, rz] = self.psd_rotation_rad;
        BuiltLos {
            source_mm: nonzero(&self.source_offset_mm).then(|| Vec3::new(sx, sy, sz)),
            steering: steering.then_some(Steering {
                gain_error: self.steering_gain_error,
                offset_rad: self.steering_offset_rad,
            }),
            mount: mount.then(|| {
                Isometry::new(
                    Rot3::from_rotation_vector(Vec3::new(rx, ry, rz)),
                    Vec3::new(ox, oy, oz),
                )
            }),
            response: response.then_some(PsdResponse {
                scale_error: self.psd_scale_error,
                distortion_per_mm2: self.psd_distortion_per_mm2,
            }),
        }
    }
}

/// The source's steering as built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Steering {
    /// `[gx, gz]`.
    pub gain_error: [f64; 2],
    /// `[ox, oz]` (rad).
    pub offset_rad: [f64; 2],
}

impl Steering {
    /// The direction really sent for the commanded unit direction `u`: its steering angles
    /// `ax = atan2(u_x, u_y)`, `az = atan2(u_z, u_y)` become `(1 + g) a + o`, and the ray is
    /// `normalize(tan ax', 1, tan az')`.
    pub fn sent(&self, u: Vec3) -> Vec3 {
        let [x, y, z] = u.0;
        let ax = (1.0 + self.gain_error[0]) * x.atan2(y) + self.offset_rad[0];
        let az = (1.0 + self.gain_error[1]) * z.atan2(y) + self.offset_rad[1];
        Vec3::new(ax.tan(), 1.0, az.tan()).normalized()
    }

    /// The direction to command for the ray to be sent along the unit direction `u`
    /// ([`Steering::sent`]'s inverse: each angle `a'` of `u` commanded as `(a' - o) / (1 + g)`).
    pub fn commanded_for(&self, u: Vec3) -> Vec3 {
        let [x, y, z] = u.0;
        let ax = (x.atan2(y) - self.offset_rad[0]) / (1.0 + self.gain_error[0]);
        let az = (z.atan2(y) - self.offset_rad[1]) / (1.0 + self.gain_error[1]);
        Vec3::new(ax.tan(), 1.0, az.tan()).normalized()
    }
}

/// The LOS system as built, as transforms (each `None`: skipped).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BuiltLos {
    /// The source's position (world, mm).
    pub source_mm: Option<Vec3>,
    /// The steering.
    pub steering: Option<Steering>,
    /// `nominal_psd_from_psd`: the PSD's mounting.
    pub mount: Option<Isometry>,
    /// The PSD's response.
    pub response: Option<PsdResponse>,
}

impl BuiltLos {
    /// The frame the rays are read in, for the nominal PSD frame `world_from_psd` of the true
    /// pose: the mounted PSD, expressed from the source (rays from the source at `s` meet the
    /// PSD where rays from the origin meet the PSD moved by `-s`).
    pub fn reading_frame(&self, world_from_psd: &Isometry) -> Isometry {
        let mut f = match &self.mount {
            None => *world_from_psd,
            Some(m) => world_from_psd.compose(m),
        };
        if let Some(s) = self.source_mm {
            f.trans = f.trans - s;
        }
        f
    }
}
