//! Line-of-sight aiming and PSD readings (the paper's Section III.B, Figure 2), with optional
//! sensor models.
//!
//! The source sits at the world origin. At the desired pose it aims ray `i` at target point
//! `(x_Li, 0, z_Li)` of the PSD frame, giving the unit direction `u_i` (Eq. 4). A reading
//! intersects the ray `t u_i`, `t > 0`, with the actual PSD plane (the x-z plane of the PSD frame)
//! and expresses the hit in the PSD frame: `(x_L, z_L)`.
//!
//! The paper aims four rays; the galvanometer can aim any number `n` in
//! `MIN_RAYS..=MAX_RAYS` ([`Targets`]: the paper's square, a larger square, a ring, or a list).
//! The paper's readings are exact. [`SensorNoise`] adds, each off by default: Gaussian reading
//! noise per PSD coordinate, quantization of each coordinate to the PSD's resolution, Gaussian
//! galvanometer pointing error per ray (two independent angles perpendicular to the ray), and the
//! average of `M` repeated readings per ray. For a reading the order is: perturb the direction,
//! intersect, check the active area (a miss is an outcome), add the PSD noise, quantize; then
//! average the `M` readings. Draws come from the caller's stream, per ray in order, per repeat:
//! two normals for pointing (if on), then two for the PSD (if on), and none when a model is off.
//!
//! The variance of an averaged reading ([`SensorNoise::coordinate_variance_mm2`],
//! [`SensorNoise::reading_sigma_mm`], [`crate::fisher::reading_covariance`]): the Gaussian errors
//! (PSD noise and pointing, both drawn per reading) average down as `1 / M`, the rounding errors
//! do not: two readings of the same position round alike unless the Gaussian error spreads them
//! over several steps. Per coordinate, with `s^2` the Gaussian variance of one reading,
//! `Var = s^2 / M + res^2 / (12 M) + (M - 1) / M * C(s)`, where `C(s)` (the covariance of two
//! readings' rounding errors, [`quantizer_error_covariance_mm2`]) runs from `res^2 / 12` at
//! `s = 0` (averaging removes none of the rounding) to 0 for `s` above about `res / 2`. The
//! rounding error depends on where the true hit lies within a step; the model averages over that
//! position (uniform within a step, as random poses give), which also makes the rounding errors
//! mean-zero and uncorrelated with the Gaussian errors and between the two coordinates.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::geometry::{Isometry, Vec3};

/// Fewest rays: the paper's estimator needs four.
pub const MIN_RAYS: usize = 4;

/// Most rays (readings live on the stack, so a trial allocates nothing).
pub const MAX_RAYS: usize = 64;

/// The paper's number of rays.
pub const RAYS: usize = 4;

/// The default target points `(x_L, z_L)` in mm: a square of side 8 mm, in the order of Eq. 6-7
/// (rays 1, 2, 3 form the first triangle, rays 1, 3, 4 the second).
pub const DEFAULT_TARGETS_MM: [[f64; 2]; RAYS] =
    [[-4.0, -4.0], [4.0, -4.0], [4.0, 4.0], [-4.0, 4.0]];

/// Default half-size of the PSD's square active area (mm).
pub const DEFAULT_PSD_HALF_SIZE_MM: f64 = 10.0;

/// A list of `n` target points `(x_L, z_L)` (mm), `MIN_RAYS <= n <= MAX_RAYS`, stored inline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Targets {
    len: usize,
    points: [[f64; 2]; MAX_RAYS],
}

/// Why a target list or pattern is not usable.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TargetsError {
    /// Fewer than [`MIN_RAYS`] or more than [`MAX_RAYS`] points.
    #[error("{0} target points; need {MIN_RAYS} to {MAX_RAYS}")]
    Count(usize),
    /// A pattern string that does not parse.
    #[error("{0}")]
    Pattern(String),
}

impl Targets {
    /// The paper's square `(+-4, +-4)` mm.
    pub const PAPER: Targets = {
        let mut points = [[0.0; 2]; MAX_RAYS];
        let mut i = 0;
        while i < RAYS {
            points[i] = DEFAULT_TARGETS_MM[i];
            i += 1;
        }
        Targets { len: RAYS, points }
    };

    /// A list of points (not checked against the PSD: [`Sensing::read`] reports a ray off it).
    pub fn new(points: &[[f64; 2]]) -> Result<Targets, TargetsError> {
        if !(MIN_RAYS..=MAX_RAYS).contains(&points.len()) {
            return Err(TargetsError::Count(points.len()));
        }
        let mut t = Targets {
            len: points.len(),
            points: [[0.0; 2]; MAX_RAYS],
        };
        t.points[..points.len()].copy_from_slice(points);
        Ok(t)
    }

    /// The square `(+-h, +-h)` in the paper's order: `(-h,-h), (h,-h), (h,h), (-h,h)`.
    pub fn square(half_mm: f64) -> Targets {
        let h = half_mm;
        Targets::new(&[[-h, -h], [h, -h], [h, h], [-h, h]]).expect("4 points")
    }

    /// `n` points evenly on a circle of radius `r` mm, the first at angle 225 deg (the paper
    /// square's first corner), counter-clockwise like the square.
    pub fn ring(n: usize, radius_mm: f64) -> Result<Targets, TargetsError> {
        let mut pts = [[0.0; 2]; MAX_RAYS];
        if !(MIN_RAYS..=MAX_RAYS).contains(&n) {
            return Err(TargetsError::Count(n));
        }
        for (k, p) in pts.iter_mut().take(n).enumerate() {
            let a = (225.0f64).to_radians() + std::f64::consts::TAU * k as f64 / n as f64;
            *p = [radius_mm * a.cos(), radius_mm * a.sin()];
        }
        Targets::new(&pts[..n])
    }

    /// Parses a pattern: `square:H` (corners at `+-H` mm), `ring:N:R` (N points on radius R mm)
    /// or `list:x1,z1;x2,z2;...` (mm).
    pub fn parse(text: &str) -> Result<Targets, TargetsError> {
        let bad = |why: &str| TargetsError::Pattern(format!("targets '{text}': {why}"));
        let num = |s: &str, what: &str| -> Result<f64, TargetsError> {
            match s.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok(v),
                _ => Err(bad(&format!("{what} '{s}' is not a finite number"))),
            }
        };
        let (kind, rest) = text
            .split_once(':')
            .ok_or_else(|| bad("expected square:H, ring:N:R or list:x1,z1;x2,z2;... (mm)"))?;
        match kind.trim() {
            "square" => {
                let h = num(rest, "half-size")?;
                if !(h > 0.0) {
                    return Err(bad("the half-size must be > 0"));
                }
                Ok(Targets::square(h))
            }
            "ring" => {
                let (n, r) = rest
                    .split_once(':')
                    .ok_or_else(|| bad("expected ring:N:R"))?;
                let n: usize = n
                    .trim()
                    .parse()
                    .map_err(|_| bad(&format!("point count '{n}' is not an integer")))?;
                let r = num(r, "radius")?;
                if !(r > 0.0) {
                    return Err(bad("the radius must be > 0"));
                }
                Targets::ring(n, r).map_err(|e| bad(&e.to_string()))
            }
            "list" => {
                let mut pts = [[0.0; 2]; MAX_RAYS];
                let mut n = 0;
                for item in rest.split(';').filter(|s| !s.trim().is_empty()) {
                    let (x, z) = item
                        .split_once(',')
                        .ok_or_else(|| bad(&format!("point '{item}' is not x,z")))?;
                    if n == MAX_RAYS {
                        return Err(bad(&format!("more than {MAX_RAYS} points")));
                    }
                    pts[n] = [num(x, "coordinate")?, num(z, "coordinate")?];
                    n += 1;
                }
                Targets::new(&pts[..n]).map_err(|e| bad(&e.to_string()))
            }
            other => Err(bad(&format!(
                "unknown pattern '{other}' (square, ring or list)"
            ))),
        }
    }

    /// The points.
    pub fn as_slice(&self) -> &[[f64; 2]] {
        &self.points[..self.len]
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Never true (at least [`MIN_RAYS`] points).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The four rays the paper's estimator uses, `round(k n / 4)` for `k = 0..4`: rays 1-4 for the
    /// paper's square, an inscribed quadrilateral for a ring.
    pub fn paper_rays(&self) -> [usize; RAYS] {
        let n = self.len;
        [0, 1, 2, 3].map(|k| (k * n + 2) / 4 % n)
    }
}

impl Default for Targets {
    fn default() -> Self {
        Targets::PAPER
    }
}

/// Sensor models (all off by default: the paper's exact readings).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorNoise {
    /// Standard deviation of the Gaussian reading noise per PSD coordinate (mm).
    pub psd_sigma_mm: f64,
    /// Quantization step of each PSD coordinate (mm; 0 for none).
    pub resolution_mm: f64,
    /// Standard deviation of the galvanometer pointing error per ray, per perpendicular axis (rad).
    pub pointing_sigma_rad: f64,
    /// Readings averaged per ray (at least 1).
    pub readings_per_ray: u32,
}

impl SensorNoise {
    /// Exact readings.
    pub const EXACT: SensorNoise = SensorNoise {
        psd_sigma_mm: 0.0,
        resolution_mm: 0.0,
        pointing_sigma_rad: 0.0,
        readings_per_ray: 1,
    };

    /// True when readings are exact (no model on; repeats of exact readings change nothing).
    pub fn is_exact(&self) -> bool {
        self.psd_sigma_mm == 0.0 && self.resolution_mm == 0.0 && self.pointing_sigma_rad == 0.0
    }

    /// Variance (mm^2) per coordinate of one averaged reading from PSD noise and quantization
    /// (pointing error aside: see [`SensorNoise::reading_sigma_mm`] and
    /// [`crate::fisher::reading_covariance`]): `sigma^2 / M` plus
    /// [`SensorNoise::quantization_variance_mm2`] of `sigma^2`.
    pub fn coordinate_variance_mm2(&self) -> f64 {
        let m = f64::from(self.readings_per_ray.max(1));
        let g = self.psd_sigma_mm.powi(2);
        g / m + self.quantization_variance_mm2(g)
    }

    /// The quantization part (mm^2) of the variance of one coordinate averaged over `M`
    /// readings, when each reading's Gaussian error (PSD noise plus pointing, before rounding) has
    /// variance `gauss_mm2`: `res^2 / (12 M) + (M - 1) / M * C`, with `C`
    /// ([`quantizer_error_covariance_mm2`]) the covariance of the rounding errors of two readings
    /// of the same position. Averaged over where the position lies within a quantization cell;
    /// 0 without quantization.
    pub fn quantization_variance_mm2(&self, gauss_mm2: f64) -> f64 {
        let res = self.resolution_mm;
        if !(res > 0.0) {
            return 0.0;
        }
        let m = f64::from(self.readings_per_ray.max(1));
        let single = res * res / 12.0;
        if m == 1.0 {
            return single;
        }
        single / m + (m - 1.0) / m * quantizer_error_covariance_mm2(res, gauss_mm2.max(0.0).sqrt())
    }
}

/// Covariance (mm^2) of the rounding errors `q_j = Q(x + e_j) - (x + e_j)` of two readings of the
/// same position `x`, with independent Gaussian errors `e_j` of standard deviation `sigma_mm`,
/// rounded to steps of `res_mm`, averaged over `x` uniform within a step.
///
/// The rounding error is the sawtooth `q(v) = sum_{k != 0} c_k exp(2 pi i k v / res)`, `|c_k| =
/// res / (2 pi k)`; averaging over `x` keeps the terms `k, -k`, each weighted by the Gaussian's
/// characteristic function at `2 pi k / res` once per reading:
/// `C = sum_{k >= 1} res^2 / (2 pi^2 k^2) exp(-4 pi^2 k^2 sigma^2 / res^2)` (Sripad and Snyder,
/// *IEEE Trans. ASSP* 25(5), 1977; Widrow and Kollár, *Quantization Noise*, 2008, ch. 5).
/// `C = res^2 / 12` at `sigma = 0` (the readings round alike) and falls to 0 as `sigma / res`
/// grows. For `sigma <= res / 10` the sum converges slowly and its equivalent in position space is
/// used: `C = E[R(e_1 - e_2)]` with the sawtooth's autocorrelation `R(t) = res^2 / 12 - |t| (res -
/// |t|) / 2` for `|t| <= res`, i.e. `C = res^2 / 12 - res sigma / sqrt(pi) + sigma^2` (the part of
/// `e_1 - e_2` beyond one step weighs less than `exp(-25)`).
pub fn quantizer_error_covariance_mm2(res_mm: f64, sigma_mm: f64) -> f64 {
    let (res, s) = (res_mm, sigma_mm);
    if s <= 0.1 * res {
        return res * res / 12.0 - res * s / std::f64::consts::PI.sqrt() + s * s;
    }
    let pi2 = std::f64::consts::PI.powi(2);
    let a = 4.0 * pi2 * s * s / (res * res);
    let mut sum = 0.0;
    for k in 1..=40u32 {
        let k2 = f64::from(k * k);
        let term = (-a * k2).exp() / k2;
        sum += term;
        if term < 1e-18 * sum {
            break;
        }
    }
    res * res / (2.0 * pi2) * sum
}

impl SensorNoise {
    /// Standard deviation (mm) per coordinate of one averaged reading `range_mm` from the source,
    /// pointing error included (as if the ray met the PSD square on): the scale of the
    /// estimator's gross-error checks. The pointing error is drawn per reading, so it adds to the
    /// Gaussian error that each reading carries into the quantizer.
    pub fn reading_sigma_mm(&self, range_mm: f64) -> f64 {
        let m = f64::from(self.readings_per_ray.max(1));
        let (g, p) = (
            self.psd_sigma_mm.powi(2),
            (self.pointing_sigma_rad * range_mm).powi(2),
        );
        (g / m + p / m + self.quantization_variance_mm2(g + p)).sqrt()
    }
}

impl Default for SensorNoise {
    fn default() -> Self {
        SensorNoise::EXACT
    }
}

/// The PSD's response as built: a hit at `(x, z)` reads
/// `((1 + sx) x (1 + k r^2), (1 + sz) z (1 + k r^2))`, `r^2 = x^2 + z^2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsdResponse {
    /// `[sx, sz]`.
    pub scale_error: [f64; 2],
    /// `k` (1/mm^2).
    pub distortion_per_mm2: f64,
}

impl PsdResponse {
    /// What the PSD reads for a hit at `[x, z]`.
    pub fn read(&self, [x, z]: [f64; 2]) -> [f64; 2] {
        let radial = 1.0 + self.distortion_per_mm2 * (x * x + z * z);
        [
            (1.0 + self.scale_error[0]) * x * radial,
            (1.0 + self.scale_error[1]) * z * radial,
        ]
    }

    /// The hit that reads `reading` ([`PsdResponse::read`]'s inverse): the scale divided out,
    /// then the radius `r` of `rho = r (1 + k r^2)` by Newton's method from `r = rho` (to the
    /// last bits within a few steps for any `|k| r^2` a PSD has; exact when `k = 0`).
    pub fn hit(&self, [a, b]: [f64; 2]) -> [f64; 2] {
        let (u, w) = (
            a / (1.0 + self.scale_error[0]),
            b / (1.0 + self.scale_error[1]),
        );
        let k = self.distortion_per_mm2;
        let rho = (u * u + w * w).sqrt();
        if k == 0.0 || rho == 0.0 {
            return [u, w];
        }
        let mut r = rho;
        for _ in 0..8 {
            let step = (r * (1.0 + k * r * r) - rho) / (1.0 + 3.0 * k * r * r);
            r -= step;
            if step.abs() <= 1e-16 * rho {
                break;
            }
        }
        let radial = 1.0 + k * r * r;
        [u / radial, w / radial]
    }
}

/// The sensing set-up: target points, the PSD's active area and the sensor models.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sensing {
    /// Target points `(x_L, z_L)` on the PSD (mm).
    pub targets: Targets,
    /// Half-size of the square active area (mm); a hit outside it is a miss.
    pub psd_half_size_mm: f64,
    /// Sensor models.
    pub noise: SensorNoise,
}

impl Default for Sensing {
    fn default() -> Self {
        Sensing {
            targets: Targets::PAPER,
            psd_half_size_mm: DEFAULT_PSD_HALF_SIZE_MM,
            noise: SensorNoise::EXACT,
        }
    }
}

/// The rays aimed at the desired pose: unit directions and their lengths to the targets there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aim {
    len: usize,
    /// Unit direction of each ray in the world frame (the first `len()` entries).
    pub directions: [Vec3; MAX_RAYS],
    /// Distance from the source to each target at the desired pose (mm): Newton's start.
    pub lengths_mm: [f64; MAX_RAYS],
    /// The four rays of the paper's estimator.
    pub paper_rays: [usize; RAYS],
}

impl Aim {
    /// Number of rays.
    pub fn len(&self) -> usize {
        self.len
    }
    /// Never true.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// The unit directions.
    pub fn directions(&self) -> &[Vec3] {
        &self.directions[..self.len]
    }
    /// The lengths at the desired pose (mm).
    pub fn lengths(&self) -> &[f64] {
        &self.lengths_mm[..self.len]
    }
    /// The normalized mean of the ray directions.
    pub fn mean_direction(&self) -> Vec3 {
        self.directions()
            .iter()
            .fold(Vec3::ZERO, |s, u| s + *u)
            .normalized()
    }
}

/// One PSD reading per ray: `(x_L, z_L)` in mm, stored inline.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Readings {
    len: usize,
    xz: [[f64; 2]; MAX_RAYS],
}

impl Readings {
    /// `len` readings of `(0, 0)`: a buffer for [`Sensing::read_into`].
    ///
    /// # Panics
    /// When `len` is above [`MAX_RAYS`] (a caller bug: an [`Aim`] never has more rays).
    pub fn zeros(len: usize) -> Readings {
        assert!(len <= MAX_RAYS, "{len} readings: at most {MAX_RAYS}");
        Readings {
            len,
            xz: [[0.0; 2]; MAX_RAYS],
        }
    }

    /// Readings from a list (`MIN_RAYS..=MAX_RAYS` entries).
    pub fn from_slice(v: &[[f64; 2]]) -> Result<Readings, TargetsError> {
        let t = Targets::new(v)?;
        Ok(Readings {
            len: t.len,
            xz: t.points,
        })
    }
}

impl std::ops::Deref for Readings {
    type Target = [[f64; 2]];
    fn deref(&self) -> &[[f64; 2]] {
        &self.xz[..self.len]
    }
}

impl std::ops::DerefMut for Readings {
    fn deref_mut(&mut self) -> &mut [[f64; 2]] {
        &mut self.xz[..self.len]
    }
}

/// A ray that does not produce a reading.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsdMiss {
    /// 0-based ray index.
    pub ray: usize,
    /// The ray met the plane of the PSD from behind (its back face: the detector faces the
    /// source along -y of its frame), rather than outside the active area, parallel to the plane
    /// or behind the source.
    pub back_face: bool,
}

impl PsdMiss {
    /// Ray `ray` missed the active area (or the plane).
    pub fn off_area(ray: usize) -> PsdMiss {
        PsdMiss {
            ray,
            back_face: false,
        }
    }

    /// Ray `ray` met the PSD's back face.
    pub fn from_behind(ray: usize) -> PsdMiss {
        PsdMiss {
            ray,
            back_face: true,
        }
    }
}

/// Where a ray meets the PSD's plane.
enum Hit {
    /// On the detector's face (the side it faces the source with), in PSD coordinates.
    Front([f64; 2]),
    /// On its back.
    Back,
    /// Nowhere: parallel to the plane, or the plane behind the source.
    Nowhere,
}

/// Where ray `u` (from the origin) meets the PSD at `world_from_psd`. The detector faces the
/// source along -y of its frame (docs/model.md: normal y_D, facing the source), so a ray reads only
/// travelling along +y_D, with the PSD in front of the source (`t > 0`).
fn hit(world_from_psd: &Isometry, u: Vec3) -> Hit {
    let normal = world_from_psd.rot.column(1);
    let along = normal.dot(u);
    let t = normal.dot(world_from_psd.trans) / along;
    if !(t > 0.0 && t.is_finite()) {
        return Hit::Nowhere;
    }
    if !(along > 0.0) {
        return Hit::Back;
    }
    let local = world_from_psd.inverse_transform_point(u * t);
    Hit::Front([local.0[0], local.0[2]])
}

/// Where ray `u` (a unit direction from the origin) meets the face of the PSD at
/// `world_from_psd`, in PSD coordinates `[x, z]`, the active area unbounded: the exact reading's
/// geometry ([`Sensing::read`] also bounds the area). `None`: the ray is parallel to the plane,
/// meets it behind the source or on its back face.
pub fn front_hit(world_from_psd: &Isometry, u: Vec3) -> Option<[f64; 2]> {
    match hit(world_from_psd, u) {
        Hit::Front(xz) => Some(xz),
        Hit::Back | Hit::Nowhere => None,
    }
}

/// Two unit vectors perpendicular to `u` and to each other (`e1 x e2 = u`).
pub fn perpendicular_basis(u: Vec3) -> (Vec3, Vec3) {
    let a = if u.0[2].abs() < 0.9 {
        Vec3::new(0.0, 0.0, 1.0)
    } else {
        Vec3::new(1.0, 0.0, 0.0)
    };
    let e1 = a.cross(u).normalized();
    (e1, u.cross(e1))
}

impl Sensing {
    /// The paper's sensing with other targets.
    pub fn with_targets(targets: Targets) -> Sensing {
        Sensing {
            targets,
            ..Sensing::default()
        }
    }

    /// Aims the rays at the targets of the PSD at `world_from_psd` (the desired pose).
    pub fn aim(&self, world_from_psd: &Isometry) -> Aim {
        let mut directions = [Vec3::ZERO; MAX_RAYS];
        let mut lengths_mm = [0.0; MAX_RAYS];
        for (i, t) in self.targets.as_slice().iter().enumerate() {
            let w = world_from_psd.transform_point(Vec3::new(t[0], 0.0, t[1]));
            lengths_mm[i] = w.norm();
            directions[i] = w * (1.0 / lengths_mm[i]);
        }
        Aim {
            len: self.targets.len(),
            directions,
            lengths_mm,
            paper_rays: self.targets.paper_rays(),
        }
    }

    /// Reads the PSD at `world_from_psd` (the actual pose) exactly: the hit of each ray in the
    /// PSD frame. A ray parallel to the plane, hitting behind the source, meeting the PSD's back
    /// face, or landing outside the active area is a miss.
    pub fn read(&self, aim: &Aim, world_from_psd: &Isometry) -> Result<Readings, PsdMiss> {
        let mut out = Readings::zeros(aim.len());
        self.read_into(aim, world_from_psd, &mut out)?;
        Ok(out)
    }

    /// [`Sensing::read`] into `out` (the correction loop's buffer, reused from one measurement
    /// to the next: a [`Readings`] is 1 KiB, so moving one per measurement costs more than the
    /// four ray-plane intersections). `out` has `aim.len()` readings after an `Ok`; after a miss
    /// its contents are unspecified.
    pub fn read_into(
        &self,
        aim: &Aim,
        world_from_psd: &Isometry,
        out: &mut Readings,
    ) -> Result<(), PsdMiss> {
        out.len = aim.len();
        for (ray, u) in aim.directions().iter().enumerate() {
            out.xz[ray] = self.on_psd(world_from_psd, *u, ray)?;
        }
        Ok(())
    }

    fn on_psd(&self, world_from_psd: &Isometry, u: Vec3, ray: usize) -> Result<[f64; 2], PsdMiss> {
        match hit(world_from_psd, u) {
            Hit::Front([x, z])
                if x.abs() <= self.psd_half_size_mm && z.abs() <= self.psd_half_size_mm =>
            {
                Ok([x, z])
            }
            Hit::Back => Err(PsdMiss::from_behind(ray)),
            _ => Err(PsdMiss::off_area(ray)),
        }
    }

    /// Reads the PSD through the sensor models, drawing from `rng` (no draws when readings are
    /// exact, where it equals [`Sensing::read`]).
    pub fn read_noisy<R: Rng + ?Sized>(
        &self,
        aim: &Aim,
        world_from_psd: &Isometry,
        rng: &mut R,
    ) -> Result<Readings, PsdMiss> {
        let mut out = Readings::zeros(aim.len());
        self.read_noisy_into(aim, world_from_psd, rng, &mut out)?;
        Ok(out)
    }

    /// [`Sensing::read_noisy`] into `out` (see [`Sensing::read_into`]): the same draws, the same
    /// readings.
    pub fn read_noisy_into<R: Rng + ?Sized>(
        &self,
        aim: &Aim,
        world_from_psd: &Isometry,
        rng: &mut R,
        out: &mut Readings,
    ) -> Result<(), PsdMiss> {
        self.read_through_into(aim, world_from_psd, None, rng, out)
    }

    /// [`Sensing::read_noisy_into`] of a PSD whose response is `response` (`None`: the model's):
    /// each hit goes through the response before the sensor models act on what it reads. The
    /// active area bounds the hit, not the reading.
    pub fn read_through_into<R: Rng + ?Sized>(
        &self,
        aim: &Aim,
        world_from_psd: &Isometry,
        response: Option<&PsdResponse>,
        rng: &mut R,
        out: &mut Readings,
    ) -> Result<(), PsdMiss> {
        let n = &self.noise;
        if n.is_exact() {
            self.read_into(aim, world_from_psd, out)?;
            if let Some(response) = response {
                for v in &mut out.xz[..aim.len()] {
                    *v = response.read(*v);
                }
            }
            return Ok(());
        }
        let repeats = n.readings_per_ray.max(1);
        out.len = aim.len();
        for (ray, u) in aim.directions().iter().enumerate() {
            let basis = perpendicular_basis(*u);
            let mut sum = [0.0; 2];
            for _ in 0..repeats {
                let dir = if n.pointing_sigma_rad > 0.0 {
                    let a: f64 = StandardNormal.sample(rng);
                    let b: f64 = StandardNormal.sample(rng);
                    let s = n.pointing_sigma_rad;
                    (*u + basis.0 * (s * a) + basis.1 * (s * b)).normalized()
                } else {
                    *u
                };
                let mut r = self.on_psd(world_from_psd, dir, ray)?;
                if let Some(response) = response {
                    r = response.read(r);
                }
                if n.psd_sigma_mm > 0.0 {
                    for v in &mut r {
                        let z: f64 = StandardNormal.sample(rng);
                        *v += n.psd_sigma_mm * z;
                    }
                }
                if n.resolution_mm > 0.0 {
                    for v in &mut r {
                        *v = (*v / n.resolution_mm).round() * n.resolution_mm;
                    }
                }
                sum[0] += r[0];
                sum[1] += r[1];
            }
            let m = f64::from(repeats);
            out.xz[ray] = [sum[0] / m, sum[1] / m];
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Pose;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn reading_at_the_desired_pose_returns_the_targets() {
        for s in [
            Sensing::default(),
            Sensing::with_targets(Targets::ring(12, 6.0).unwrap()),
        ] {
            let psd = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0).to_isometry();
            let aim = s.aim(&psd);
            let r = s.read(&aim, &psd).unwrap();
            assert_eq!(r.len(), s.targets.len());
            for (i, t) in s.targets.as_slice().iter().enumerate() {
                assert!((r[i][0] - t[0]).abs() < 1e-12);
                assert!((r[i][1] - t[1]).abs() < 1e-12);
                assert!((aim.directions[i].norm() - 1.0).abs() < 1e-15);
            }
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
        assert_eq!(s.read(&aim, &moved), Err(PsdMiss::off_area(0)));
        // Shifted the other way: the (4, -4) target, ray 1, lands at (6, -4).
        let back = Pose::new(-2.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        assert_eq!(s.read(&aim, &back), Err(PsdMiss::off_area(1)));
        // Only the top two targets off the PSD: the first of them, ray 2, is named.
        let up = Pose::new(0.0, 300.0, -2.0, 0.0, 0.0, 0.0).to_isometry();
        assert_eq!(s.read(&aim, &up), Err(PsdMiss::off_area(2)));
        // Behind the source: the first ray already misses.
        let behind = Pose::new(0.0, -300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        assert_eq!(s.read(&aim, &behind), Err(PsdMiss::off_area(0)));
        // Edge-on: the plane contains the source's rays' direction.
        let edge = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 90.0).to_isometry();
        assert_eq!(s.read(&aim, &edge), Err(PsdMiss::off_area(0)));
        // A noisy read misses the same way.
        let noisy = Sensing {
            noise: SensorNoise {
                psd_sigma_mm: 1e-4,
                ..SensorNoise::EXACT
            },
            ..s
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        assert_eq!(
            noisy.read_noisy(&aim, &up, &mut rng),
            Err(PsdMiss::off_area(2))
        );
    }

    #[test]
    fn the_back_face_does_not_read() {
        let s = Sensing::default();
        // Turned half round about z: the plane is where it was, its detector faces away.
        let home = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        let aim = s.aim(&home);
        assert!(s.read(&aim, &home).is_ok());
        let turned = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 180.0).to_isometry();
        assert_eq!(s.read(&aim, &turned), Err(PsdMiss::from_behind(0)));
        // Aimed at a PSD behind the source's side (y < 0): every ray meets its back.
        let behind = Pose::new(0.0, -5.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        let aim = s.aim(&behind);
        assert_eq!(s.read(&aim, &behind), Err(PsdMiss::from_behind(0)));
        let noisy = Sensing {
            noise: SensorNoise {
                psd_sigma_mm: 1e-4,
                ..SensorNoise::EXACT
            },
            ..s
        };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        assert_eq!(
            noisy.read_noisy(&aim, &behind, &mut rng),
            Err(PsdMiss::from_behind(0))
        );
    }

    #[test]
    fn patterns_parse_and_bad_patterns_say_why() {
        assert_eq!(Targets::parse("square:4").unwrap(), Targets::PAPER);
        let r = Targets::parse("ring:12:6").unwrap();
        assert_eq!(r.len(), 12);
        assert!(r
            .as_slice()
            .iter()
            .all(|p| (p[0].hypot(p[1]) - 6.0).abs() < 1e-12));
        assert_eq!(r.paper_rays(), [0, 3, 6, 9]);
        assert_eq!(Targets::PAPER.paper_rays(), [0, 1, 2, 3]);
        let l = Targets::parse("list:-4,-4;4,-4;4,4;-4,4;0,5").unwrap();
        assert_eq!(l.len(), 5);
        assert_eq!(l.as_slice()[4], [0.0, 5.0]);
        for (bad, what) in [
            ("square:-1", "> 0"),
            ("square:x", "'x'"),
            ("ring:3:6", "3 target points"),
            ("ring:100:6", "100 target points"),
            ("ring:12", "ring:N:R"),
            ("list:1,2;3", "'3'"),
            ("hexagon:4", "unknown pattern 'hexagon'"),
            ("square", "expected"),
            ("square:nan", "finite"),
        ] {
            let e = Targets::parse(bad).unwrap_err().to_string();
            assert!(e.contains(what) && e.contains(bad), "{bad}: {e}");
        }
    }

    #[test]
    fn exact_model_draws_nothing_and_equals_read() {
        let s = Sensing::default();
        let psd = Pose::new(1.0, 301.0, -2.0, 3.0, 1.0, -2.0).to_isometry();
        let aim = s.aim(&Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry());
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        let before = rng.clone();
        assert_eq!(s.read_noisy(&aim, &psd, &mut rng), s.read(&aim, &psd));
        assert_eq!(rng, before);
    }

    #[test]
    fn noise_has_the_requested_spread_and_averaging_shrinks_it() {
        let psd = Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry();
        let spread = |noise: SensorNoise| {
            let s = Sensing {
                noise,
                ..Sensing::default()
            };
            let aim = s.aim(&psd);
            let mut rng = ChaCha8Rng::seed_from_u64(9);
            let n = 4000;
            let mut sq = 0.0;
            for _ in 0..n {
                let r = s.read_noisy(&aim, &psd, &mut rng).unwrap();
                sq += (r[0][0] + 4.0).powi(2);
            }
            (sq / n as f64).sqrt()
        };
        let one = SensorNoise {
            psd_sigma_mm: 1e-3,
            ..SensorNoise::EXACT
        };
        let s1 = spread(one);
        assert!((s1 / 1e-3 - 1.0).abs() < 0.05, "{s1}");
        let s4 = spread(SensorNoise {
            readings_per_ray: 4,
            ..one
        });
        assert!((s4 / 0.5e-3 - 1.0).abs() < 0.05, "{s4}");
        // Pointing error: 10 urad at ~300 mm is ~3 um on the PSD.
        let sp = spread(SensorNoise {
            pointing_sigma_rad: 10e-6,
            ..SensorNoise::EXACT
        });
        assert!((sp / 3.0e-3 - 1.0).abs() < 0.06, "{sp}");
    }

    #[test]
    fn rounding_errors_of_repeated_readings_decorrelate_as_the_noise_grows() {
        let res = 0.01;
        // Without noise two readings round alike: averaging keeps the whole `res^2 / 12`.
        assert_eq!(quantizer_error_covariance_mm2(res, 0.0), res * res / 12.0);
        // The position-space form and the Fourier series agree where they meet.
        let below = quantizer_error_covariance_mm2(res, 0.1 * res);
        let above = quantizer_error_covariance_mm2(res, 0.1 * res * (1.0 + 1e-12));
        assert!((below / above - 1.0).abs() < 1e-9, "{below} vs {above}");
        // The first harmonic alone at sigma = res / 2: exp(-pi^2) res^2 / (2 pi^2).
        let pi2 = std::f64::consts::PI.powi(2);
        let half = quantizer_error_covariance_mm2(res, 0.5 * res);
        let first = res * res / (2.0 * pi2) * (-pi2).exp();
        assert!((half / first - 1.0).abs() < 1e-3, "{half} vs {first}");
        // M readings of a noiseless coordinate: the single reading's variance, whatever M.
        let n = SensorNoise {
            resolution_mm: res,
            readings_per_ray: 10,
            ..SensorNoise::EXACT
        };
        assert!((n.coordinate_variance_mm2() / (res * res / 12.0) - 1.0).abs() < 1e-12);
        // Much noise: the rounding averages away like the noise, `(sigma^2 + res^2 / 12) / M`.
        let noisy = SensorNoise {
            psd_sigma_mm: 2.0 * res,
            ..n
        };
        let want = (4.0 * res * res + res * res / 12.0) / 10.0;
        assert!((noisy.coordinate_variance_mm2() / want - 1.0).abs() < 1e-12);
    }

    #[test]
    fn quantization_rounds_to_the_resolution() {
        let s = Sensing {
            noise: SensorNoise {
                resolution_mm: 0.01,
                ..SensorNoise::EXACT
            },
            ..Sensing::default()
        };
        let aim = s.aim(&Pose::new(0.0, 300.0, 0.0, 0.0, 0.0, 0.0).to_isometry());
        let psd = Pose::new(0.0123, 300.0, 0.0047, 0.0, 0.0, 0.0).to_isometry();
        let exact = s.read(&aim, &psd).unwrap();
        let q = s
            .read_noisy(&aim, &psd, &mut ChaCha8Rng::seed_from_u64(1))
            .unwrap();
        for (e, q) in exact.iter().zip(q.iter()) {
            for k in 0..2 {
                assert!((e[k] - q[k]).abs() <= 0.005 + 1e-12);
                let steps = q[k] / 0.01;
                assert!((steps - steps.round()).abs() < 1e-9, "{}", q[k]);
            }
        }
    }
}
