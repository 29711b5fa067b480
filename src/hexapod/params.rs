//! The hexapod's parameters as an experiment file's `[mechanism]` table gives them: the symmetric
//! geometry of docs/mechanisms.md or a user's datasheet joints, serde with every key path, and the
//! checks of each number ([`HexapodError`] names the key and its value).

use serde::{Deserialize, Serialize};

use crate::geometry::Vec3;

/// Two base joints (or two platform joints) closer than this (mm) are coincident.
pub const COINCIDENT_MM: f64 = 1e-6;

/// `docs/mechanisms.md`'s symmetric defaults: Rb, Rp (mm), bb, bp (deg).
const DEFAULT_SYMMETRIC: [f64; 4] = [150.0, 75.0, 10.0, 10.0];

/// Key-path prefix of every parameter (the experiment file's `[mechanism]` table).
pub(super) const PREFIX: &str = "mechanism";

/// The joints' positions: the symmetric design of docs/mechanisms.md or a user's datasheet points.
// Copy and allocation-free on purpose: the joints variant is 288 bytes, built once per run.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HexapodGeometry {
    /// Base joints at radius `Rb`, angles `theta`; platform joints at radius `Rp`, angles `psi`.
    Symmetric {
        /// `Rb` (mm).
        base_radius_mm: f64,
        /// `Rp` (mm).
        platform_radius_mm: f64,
        /// `bb` (deg): `theta = [-bb, bb, 120 - bb, 120 + bb, 240 - bb, 240 + bb]`.
        base_half_angle_deg: f64,
        /// `bp` (deg): `psi = [-60 + bp, 60 - bp, 60 + bp, 180 - bp, 180 + bp, 300 - bp]`.
        platform_half_angle_deg: f64,
    },
    /// Datasheet points `(a, b, c)` in the hexapod's base and platform frames (z from the base
    /// towards the platform), leg `i` joining `base_joints_mm[i]` and `platform_joints_mm[i]`.
    Joints {
        /// Base (universal) joints in the base frame (mm).
        base_joints_mm: [[f64; 3]; 6],
        /// Platform (spherical) joints in the platform frame (mm).
        platform_joints_mm: [[f64; 3]; 6],
    },
}

impl HexapodGeometry {
    /// The default symmetric design: Rb = 150, Rp = 75 mm, bb = bp = 10 deg.
    pub const DEFAULT: HexapodGeometry = HexapodGeometry::Symmetric {
        base_radius_mm: DEFAULT_SYMMETRIC[0],
        platform_radius_mm: DEFAULT_SYMMETRIC[1],
        base_half_angle_deg: DEFAULT_SYMMETRIC[2],
        platform_half_angle_deg: DEFAULT_SYMMETRIC[3],
    };

    /// The joints as datasheet points (base frame, platform frame); the symmetric design gives
    /// `(Rb cos theta_i, Rb sin theta_i, 0)` and `(Rp cos psi_i, Rp sin psi_i, 0)`.
    pub fn datasheet_joints(&self) -> ([[f64; 3]; 6], [[f64; 3]; 6]) {
        match *self {
            HexapodGeometry::Joints {
                base_joints_mm,
                platform_joints_mm,
            } => (base_joints_mm, platform_joints_mm),
            HexapodGeometry::Symmetric {
                base_radius_mm: rb,
                platform_radius_mm: rp,
                base_half_angle_deg: bb,
                platform_half_angle_deg: bp,
            } => {
                let theta = [-bb, bb, 120.0 - bb, 120.0 + bb, 240.0 - bb, 240.0 + bb];
                let psi = [
                    -60.0 + bp,
                    60.0 - bp,
                    60.0 + bp,
                    180.0 - bp,
                    180.0 + bp,
                    300.0 - bp,
                ];
                let on_circle = |r: f64, deg: f64| {
                    let (s, c) = deg.to_radians().sin_cos();
                    [r * c, r * s, 0.0]
                };
                (
                    theta.map(|t| on_circle(rb, t)),
                    psi.map(|p| on_circle(rp, p)),
                )
            }
        }
    }
}

/// Everything that defines a hexapod. Serialized flat, with the keys of the experiment file's
/// `[mechanism]` table: the four symmetric keys or `base_joints_mm` and `platform_joints_mm`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "RawHexapodParams", into = "RawHexapodParams")]
pub struct HexapodParams {
    /// Where the joints are.
    pub geometry: HexapodGeometry,
    /// `H`: the base lies this far behind the PSD plane at home (mm).
    pub home_height_mm: f64,
    /// Every joint is limited to `[-limit, limit]` (mm).
    pub joint_limit_mm: f64,
    /// `D`: distance of the LOS source from the PSD at home (mm).
    pub source_distance_mm: f64,
}

impl Default for HexapodParams {
    /// docs/mechanisms.md's defaults: [`HexapodGeometry::DEFAULT`], H = 180, limit 30, D = 300 mm.
    fn default() -> Self {
        HexapodParams {
            geometry: HexapodGeometry::DEFAULT,
            home_height_mm: 180.0,
            joint_limit_mm: 30.0,
            source_distance_mm: 300.0,
        }
    }
}

/// [`HexapodParams`] as written: every key optional (defaults filled in), at most one geometry.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHexapodParams {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_radius_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_radius_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_half_angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_half_angle_deg: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    base_joints_mm: Option<[[f64; 3]; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    platform_joints_mm: Option<[[f64; 3]; 6]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    home_height_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    joint_limit_mm: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    source_distance_mm: Option<f64>,
}

impl TryFrom<RawHexapodParams> for HexapodParams {
    type Error = HexapodError;
    fn try_from(r: RawHexapodParams) -> Result<Self, HexapodError> {
        let d = HexapodParams::default();
        let symmetric = [
            ("base_radius_mm", r.base_radius_mm),
            ("platform_radius_mm", r.platform_radius_mm),
            ("base_half_angle_deg", r.base_half_angle_deg),
            ("platform_half_angle_deg", r.platform_half_angle_deg),
        ];
        let geometry = match (r.base_joints_mm, r.platform_joints_mm) {
            (None, None) => {
                let [rb, rp, bb, bp] = DEFAULT_SYMMETRIC;
                HexapodGeometry::Symmetric {
                    base_radius_mm: r.base_radius_mm.unwrap_or(rb),
                    platform_radius_mm: r.platform_radius_mm.unwrap_or(rp),
                    base_half_angle_deg: r.base_half_angle_deg.unwrap_or(bb),
                    platform_half_angle_deg: r.platform_half_angle_deg.unwrap_or(bp),
                }
            }
            (Some(base), Some(platform)) => {
                if let Some((key, Some(value))) = symmetric.iter().find(|(_, v)| v.is_some()) {
                    return Err(HexapodError::BothGeometries {
                        key: format!("{PREFIX}.{key}"),
                        value: *value,
                    });
                }
                HexapodGeometry::Joints {
                    base_joints_mm: base,
                    platform_joints_mm: platform,
                }
            }
            (Some(_), None) => return Err(missing("platform_joints_mm", "base_joints_mm")),
            (None, Some(_)) => return Err(missing("base_joints_mm", "platform_joints_mm")),
        };
        Ok(HexapodParams {
            geometry,
            home_height_mm: r.home_height_mm.unwrap_or(d.home_height_mm),
            joint_limit_mm: r.joint_limit_mm.unwrap_or(d.joint_limit_mm),
            source_distance_mm: r.source_distance_mm.unwrap_or(d.source_distance_mm),
        })
    }
}

fn missing(key: &str, given: &str) -> HexapodError {
    HexapodError::MissingJoints {
        key: format!("{PREFIX}.{key}"),
        given: format!("{PREFIX}.{given}"),
    }
}

impl From<HexapodParams> for RawHexapodParams {
    fn from(p: HexapodParams) -> Self {
        let mut r = RawHexapodParams {
            home_height_mm: Some(p.home_height_mm),
            joint_limit_mm: Some(p.joint_limit_mm),
            source_distance_mm: Some(p.source_distance_mm),
            ..RawHexapodParams::default()
        };
        match p.geometry {
            HexapodGeometry::Symmetric {
                base_radius_mm,
                platform_radius_mm,
                base_half_angle_deg,
                platform_half_angle_deg,
            } => {
                r.base_radius_mm = Some(base_radius_mm);
                r.platform_radius_mm = Some(platform_radius_mm);
                r.base_half_angle_deg = Some(base_half_angle_deg);
                r.platform_half_angle_deg = Some(platform_half_angle_deg);
            }
            HexapodGeometry::Joints {
                base_joints_mm,
                platform_joints_mm,
            } => {
                r.base_joints_mm = Some(base_joints_mm);
                r.platform_joints_mm = Some(platform_joints_mm);
            }
        }
        r
    }
}

/// Parameters that do not make a hexapod. Every message starts with the key path and its value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HexapodError {
    /// A number that is NaN or infinite.
    #[error("{key} = {value}: must be a finite number")]
    NonFinite {
        /// Key path, e.g. `mechanism.base_joints_mm[3]`.
        key: String,
        /// The value as written.
        value: String,
    },
    /// A number outside its range.
    #[error("{key} = {value}: must be {range}")]
    OutOfRange {
        /// Key path.
        key: String,
        /// The value.
        value: f64,
        /// The allowed range, in words.
        range: &'static str,
    },
    /// Two base joints or two platform joints at the same point.
    #[error(
        "{key} = {value:?} and {other_key} = {other:?} are {distance_mm:e} mm apart: two joints \
         must be at least 1e-6 mm apart"
    )]
    CoincidentJoints {
        /// Key path of the later joint (or of the parameter that placed it).
        key: String,
        /// Its datasheet point (mm).
        value: [f64; 3],
        /// Key path of the earlier joint.
        other_key: String,
        /// Its datasheet point (mm).
        other: [f64; 3],
        /// Their distance (mm).
        distance_mm: f64,
    },
    /// A leg shorter than [`MIN_LEG_MM`](super::MIN_LEG_MM) at home.
    #[error(
        "{keys}: leg {leg} (0-based) is {length_mm} mm long at home; legs must be at least 1 mm"
    )]
    ShortLeg {
        /// The parameters that place the leg, with their values.
        keys: String,
        /// 0-based leg index.
        leg: usize,
        /// Its home length (mm).
        length_mm: f64,
    },
    /// A joint stroke that takes a leg below [`MIN_LEG_MM`](super::MIN_LEG_MM): `home length - joint_limit_mm < 1`.
    #[error(
        "{key} = {value}: leg {leg} (0-based) is {home_length_mm} mm long at home and would be \
         {shortest_mm} mm at the end of its stroke; legs must be at least 1 mm, so the limit must \
         be at most {max_limit_mm} mm"
    )]
    StrokeTooLong {
        /// Key path (`mechanism.joint_limit_mm`).
        key: String,
        /// The joint limit (mm).
        value: f64,
        /// 0-based index of the shortest leg at home.
        leg: usize,
        /// Its home length (mm).
        home_length_mm: f64,
        /// `home_length_mm - value` (mm).
        shortest_mm: f64,
        /// `home_length_mm - 1` (mm).
        max_limit_mm: f64,
    },
    /// The home pose is at (or too near) a direct-kinematic singularity.
    #[error(
        "{keys}: the home pose is at a direct-kinematic singularity of this geometry (twist \
         Jacobian det = {det:e}; normalized by the platform radius L, |det| / (L^3 prod of row \
         norms) = {ratio:e} < 1e-6)"
    )]
    SingularHome {
        /// The geometry's parameters, with their values.
        keys: String,
        /// Determinant of the twist Jacobian at home.
        det: f64,
        /// Hadamard's ratio (see [`SINGULAR_RATIO`](super::SINGULAR_RATIO)).
        ratio: f64,
    },
    /// Both the symmetric keys and the joint lists were given.
    #[error(
        "{key} = {value} conflicts with mechanism.base_joints_mm / mechanism.platform_joints_mm: \
         give the symmetric geometry (base_radius_mm, platform_radius_mm, base_half_angle_deg, \
         platform_half_angle_deg) or the joints, not both"
    )]
    BothGeometries {
        /// Key path of the symmetric key given.
        key: String,
        /// Its value.
        value: f64,
    },
    /// One joint list without the other.
    #[error("{key} is missing: {given} was given, and the joints need both lists")]
    MissingJoints {
        /// The missing key path.
        key: String,
        /// The key path that was given.
        given: String,
    },
}

pub(super) fn validate_numbers(p: &HexapodParams) -> Result<(), HexapodError> {
    const HALF_ANGLE: &str = "strictly between 0 and 60 (deg)";
    match p.geometry {
        HexapodGeometry::Symmetric {
            base_radius_mm,
            platform_radius_mm,
            base_half_angle_deg,
            platform_half_angle_deg,
        } => {
            positive("base_radius_mm", base_radius_mm)?;
            positive("platform_radius_mm", platform_radius_mm)?;
            for (key, v) in [
                ("base_half_angle_deg", base_half_angle_deg),
                ("platform_half_angle_deg", platform_half_angle_deg),
            ] {
                finite(key, v)?;
                if !(v > 0.0 && v < 60.0) {
                    return Err(out_of_range(key, v, HALF_ANGLE));
                }
            }
        }
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => {
            for (key, pts) in [
                ("base_joints_mm", base_joints_mm),
                ("platform_joints_mm", platform_joints_mm),
            ] {
                if let Some(i) = pts.iter().position(|p| !p.iter().all(|v| v.is_finite())) {
                    return Err(HexapodError::NonFinite {
                        key: format!("{PREFIX}.{key}[{i}]"),
                        value: format!("{:?}", pts[i]),
                    });
                }
            }
        }
    }
    positive("home_height_mm", p.home_height_mm)?;
    positive("joint_limit_mm", p.joint_limit_mm)?;
    positive("source_distance_mm", p.source_distance_mm)?;
    Ok(())
}

fn finite(key: &str, v: f64) -> Result<(), HexapodError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(HexapodError::NonFinite {
            key: format!("{PREFIX}.{key}"),
            value: v.to_string(),
        })
    }
}

fn positive(key: &str, v: f64) -> Result<(), HexapodError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(out_of_range(key, v, "positive (mm)"))
    }
}

fn out_of_range(key: &str, value: f64, range: &'static str) -> HexapodError {
    HexapodError::OutOfRange {
        key: format!("{PREFIX}.{key}"),
        value,
        range,
    }
}

/// Two datasheet points of one list closer than [`COINCIDENT_MM`]: an error naming both.
pub(super) fn check_distinct(
    p: &HexapodParams,
    pts: &[[f64; 3]; 6],
    list: &str,
) -> Result<(), HexapodError> {
    for j in 1..6 {
        for i in 0..j {
            let d = Vec3(pts[j]) - Vec3(pts[i]);
            let distance_mm = d.norm();
            if !(distance_mm >= COINCIDENT_MM) {
                let (key, other_key) = match p.geometry {
                    HexapodGeometry::Joints { .. } => (
                        format!("{PREFIX}.{list}[{j}]"),
                        format!("{PREFIX}.{list}[{i}]"),
                    ),
                    HexapodGeometry::Symmetric { .. } => {
                        let (angle, which) = if list == "base_joints_mm" {
                            ("base_half_angle_deg", "base")
                        } else {
                            ("platform_half_angle_deg", "platform")
                        };
                        (
                            format!("{}: {which} joint {j}", symmetric_key(p, angle)),
                            format!("{which} joint {i}"),
                        )
                    }
                };
                return Err(HexapodError::CoincidentJoints {
                    key,
                    value: pts[j],
                    other_key,
                    other: pts[i],
                    distance_mm,
                });
            }
        }
    }
    Ok(())
}

/// The four symmetric keys and their values (none for a user's joints).
fn symmetric_values(g: &HexapodGeometry) -> Option<[(&'static str, f64); 4]> {
    match *g {
        HexapodGeometry::Symmetric {
            base_radius_mm,
            platform_radius_mm,
            base_half_angle_deg,
            platform_half_angle_deg,
        } => Some([
            ("base_radius_mm", base_radius_mm),
            ("platform_radius_mm", platform_radius_mm),
            ("base_half_angle_deg", base_half_angle_deg),
            ("platform_half_angle_deg", platform_half_angle_deg),
        ]),
        HexapodGeometry::Joints { .. } => None,
    }
}

/// `mechanism.KEY = VALUE` for a symmetric key.
fn symmetric_key(p: &HexapodParams, key: &str) -> String {
    let value = symmetric_values(&p.geometry)
        .and_then(|kv| kv.iter().find(|(k, _)| *k == key).map(|(_, v)| *v))
        .unwrap_or(f64::NAN);
    format!("{PREFIX}.{key} = {value}")
}

/// The parameters that place leg `i`, with their values.
pub(super) fn leg_keys(p: &HexapodParams, i: usize) -> String {
    let h = format!("{PREFIX}.home_height_mm = {}", p.home_height_mm);
    match p.geometry {
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => format!(
            "{PREFIX}.base_joints_mm[{i}] = {:?}, {PREFIX}.platform_joints_mm[{i}] = {:?}, {h}",
            base_joints_mm[i], platform_joints_mm[i]
        ),
        HexapodGeometry::Symmetric { .. } => format!("{}, {h}", geometry_keys(p)),
    }
}

/// Every geometry parameter, with its value.
pub(super) fn geometry_keys(p: &HexapodParams) -> String {
    let h = format!("{PREFIX}.home_height_mm = {}", p.home_height_mm);
    match p.geometry {
        HexapodGeometry::Joints {
            base_joints_mm,
            platform_joints_mm,
        } => format!(
            "{PREFIX}.base_joints_mm = {base_joints_mm:?}, \
             {PREFIX}.platform_joints_mm = {platform_joints_mm:?}, {h}"
        ),
        HexapodGeometry::Symmetric { .. } => {
            let mut s: Vec<String> = symmetric_values(&p.geometry)
                .into_iter()
                .flatten()
                .map(|(k, v)| format!("{PREFIX}.{k} = {v}"))
                .collect();
            s.push(h);
            s.join(", ")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_serde() {
        let d = HexapodParams::default();
        let json = serde_json::to_string(&d).unwrap();
        assert_eq!(
            json,
            "{\"base_radius_mm\":150.0,\"platform_radius_mm\":75.0,\"base_half_angle_deg\":10.0,\
             \"platform_half_angle_deg\":10.0,\"home_height_mm\":180.0,\"joint_limit_mm\":30.0,\
             \"source_distance_mm\":300.0}"
        );
        assert_eq!(serde_json::from_str::<HexapodParams>(&json).unwrap(), d);
        assert_eq!(serde_json::from_str::<HexapodParams>("{}").unwrap(), d);
        let (base, platform) = HexapodGeometry::DEFAULT.datasheet_joints();
        let joints = HexapodParams {
            geometry: HexapodGeometry::Joints {
                base_joints_mm: base,
                platform_joints_mm: platform,
            },
            ..d
        };
        let json = serde_json::to_string(&joints).unwrap();
        assert_eq!(
            serde_json::from_str::<HexapodParams>(&json).unwrap(),
            joints
        );
        let err = |s: &str| {
            serde_json::from_str::<HexapodParams>(s)
                .unwrap_err()
                .to_string()
        };
        assert!(err("{\"link_mm\":1}").contains("unknown field `link_mm`"));
        let both = json.replacen('{', "{\"base_radius_mm\":100.0,", 1);
        assert!(err(&both).starts_with("mechanism.base_radius_mm = 100 conflicts with"));
        let one = format!(
            "{{\"base_joints_mm\":{}}}",
            serde_json::to_string(&base).unwrap()
        );
        assert!(err(&one).starts_with("mechanism.platform_joints_mm is missing"));
        let five = format!(
            "{{\"base_joints_mm\":{},\"platform_joints_mm\":{}}}",
            serde_json::to_string(&base[..5]).unwrap(),
            serde_json::to_string(&platform).unwrap()
        );
        assert!(
            err(&five).contains("expected an array of length 6"),
            "{}",
            err(&five)
        );
    }
}
