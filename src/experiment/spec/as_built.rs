//! The as-built keys (`docs/as-built.md`): `[machine]`, the as-built part of `[actuation]` (`eta`
//! as one number or six, `eta_sigma`, `backlash_um`) and of `[sensing]` (the LOS system's errors
//! and their sigmas). Every key is left out of the serialized spec at its default, so that an
//! experiment without them serializes (and hashes) as before they existed.

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::validate::{fmt_f64, Checker};
use super::{ExperimentSpec, SpecError};
use crate::as_built::{AsBuilt, GeometryValues, LosErrors, LosSigmas, Tolerances};
use crate::mechanism::Kinematics;

/// `[actuation] eta`: one proportional error for every joint, or one per joint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Eta {
    /// The same for every joint (the paper's model).
    One(f64),
    /// Per joint, in the mechanism's joint order.
    PerJoint([f64; 6]),
}

impl Eta {
    /// The one value, or the mean of the six.
    pub fn mean(&self) -> f64 {
        match self {
            Eta::One(v) => *v,
            Eta::PerJoint(v) => v.iter().sum::<f64>() / 6.0,
        }
    }

    /// The six values, where given per joint.
    pub fn per_joint(&self) -> Option<[f64; 6]> {
        match self {
            Eta::One(_) => None,
            Eta::PerJoint(v) => Some(*v),
        }
    }

    /// Every value given.
    pub fn values(&self) -> &[f64] {
        match self {
            Eta::One(v) => std::slice::from_ref(v),
            Eta::PerJoint(v) => v,
        }
    }
}

impl std::fmt::Display for Eta {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Eta::One(v) => write!(f, "{v}"),
            Eta::PerJoint(v) => write!(f, "{v:?}"),
        }
    }
}

impl Serialize for Eta {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            Eta::One(v) => s.serialize_f64(*v),
            Eta::PerJoint(v) => v.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for Eta {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Eta, D::Error> {
        struct EtaVisitor;
        impl<'de> Visitor<'de> for EtaVisitor {
            type Value = Eta;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number or a list of six numbers (one per joint)")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Eta, E> {
                Ok(Eta::One(v))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Eta, E> {
                Ok(Eta::One(v as f64))
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Eta, E> {
                Ok(Eta::One(v as f64))
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Eta, A::Error> {
                let mut v = [0.0; 6];
                for (i, slot) in v.iter_mut().enumerate() {
                    *slot = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::invalid_length(i, &self))?;
                }
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(7, &self));
                }
                Ok(Eta::PerJoint(v))
            }
        }
        d.deserialize_any(EtaVisitor)
    }
}

/// `[machine]`: the mechanism as built. Geometry keys are the mechanism kind's own.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MachineSpec {
    /// Joint zero errors (micrometres): a joint believed at `q` stands at `q + offset`.
    #[serde(skip_serializing_if = "all_zero")]
    pub joint_offset_um: [f64; 6],
    /// The hexapod's base joints as built (datasheet points, mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_joints_mm: Option<[[f64; 3]; 6]>,
    /// The hexapod's platform joints as built (datasheet points, mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub platform_joints_mm: Option<[[f64; 3]; 6]>,
    /// The 3xPPRS's link per chain as built (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link_mm: Option<[f64; 3]>,
    /// The 3xPPRS's base radius per chain as built (mm).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base_radius_mm: Option<[f64; 3]>,
    /// The 3xPPRS's rail direction per chain as built (deg).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chain_angle_deg: Option<[f64; 3]>,
    /// Tolerance of every geometry value (micrometres).
    #[serde(skip_serializing_if = "is_zero")]
    pub geometry_sigma_um: f64,
    /// Tolerance of every joint offset (micrometres).
    #[serde(skip_serializing_if = "is_zero")]
    pub joint_offset_sigma_um: f64,
}

impl MachineSpec {
    /// True when every key is at its default (the section is then left out).
    pub fn is_default(&self) -> bool {
        *self == MachineSpec::default()
    }
}

pub(super) fn all_zero<const N: usize>(v: &[f64; N]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

pub(super) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The geometry values of `[machine]`-style keys `m` (`None`: the model's), on `model`.
pub(super) fn geometry_of<M: Kinematics>(m: &MachineSpec, model: &M) -> Option<GeometryValues> {
    {
        let mut g = model.geometry();
        let mut set = |at: usize, v: &[f64]| {
            if let Some(slot) = g.as_mut_slice().get_mut(at..at + v.len()) {
                slot.copy_from_slice(v);
            }
        };
        let mut any = false;
        for (at, v) in [
            (0, m.link_mm),
            (3, m.base_radius_mm),
            (6, m.chain_angle_deg),
        ] {
            if let Some(v) = v {
                set(at, &v);
                any = true;
            }
        }
        for (at, v) in [(0, m.base_joints_mm), (18, m.platform_joints_mm)] {
            if let Some(v) = v {
                set(at, v.as_flattened());
                any = true;
            }
        }
        any.then_some(g)
    }
}

impl ExperimentSpec {
    /// The machine's geometry values as built (`None`: the model's), on `model`.
    fn geometry_values<M: Kinematics>(&self, model: &M) -> Option<GeometryValues> {
        geometry_of(&self.machine, model)
    }

    /// The as-built description of these keys on `model`: micrometres to mm (/ 1000),
    /// microradians to rad (/ 1e6).
    pub fn as_built_on<M: Kinematics>(&self, model: &M) -> AsBuilt {
        let (m, a, s) = (&self.machine, &self.actuation, &self.sensing);
        let um = |v: f64| v / 1000.0;
        let urad = |v: f64| v / 1e6;
        AsBuilt {
            geometry: self.geometry_values(model),
            joint_offset_mm: m.joint_offset_um.map(um),
            eta: a.eta.per_joint(),
            backlash_mm: um(a.backlash_um),
            los: los_errors(s),
            tolerances: Tolerances {
                geometry_sigma_mm: um(m.geometry_sigma_um),
                joint_offset_sigma_mm: um(m.joint_offset_sigma_um),
                eta_sigma: a.eta_sigma,
                los: LosSigmas {
                    source_offset_mm: um(s.source_offset_sigma_um),
                    steering_gain: s.steering_gain_sigma,
                    steering_offset_rad: urad(s.steering_offset_sigma_urad),
                    psd_offset_mm: um(s.psd_offset_sigma_um),
                    psd_rotation_rad: urad(s.psd_rotation_sigma_urad),
                    psd_scale: s.psd_scale_sigma,
                },
            },
        }
    }
}

/// The LOS system's errors of `[sensing]`-style keys `s`: micrometres to mm (/ 1000),
/// microradians to rad (/ 1e6).
pub(super) fn los_errors(s: &super::SensingSpec) -> LosErrors {
    let um = |v: f64| v / 1000.0;
    let urad = |v: f64| v / 1e6;
    LosErrors {
        source_offset_mm: s.source_offset_um.map(um),
        steering_gain_error: s.steering_gain_error,
        steering_offset_rad: s.steering_offset_urad.map(urad),
        psd_offset_mm: s.psd_offset_um.map(um),
        psd_rotation_rad: s.psd_rotation_urad.map(urad),
        psd_scale_error: s.psd_scale_error,
        psd_distortion_per_mm2: s.psd_distortion_per_mm2,
    }
}

/// The largest as-built error of a length (micrometres): 1 m.
const MAX_UM: f64 = 1e6;
/// The largest as-built angle (microradians): 0.1 rad.
const MAX_URAD: f64 = 1e5;
/// The largest gain or scale error (dimensionless).
const MAX_GAIN: f64 = 0.5;

fn each(
    c: &Checker,
    key: &str,
    v: &[f64],
    check: impl Fn(&Checker, &str, f64) -> Result<(), SpecError>,
) -> Result<(), SpecError> {
    for (i, x) in v.iter().enumerate() {
        let path = if v.len() == 1 {
            key.to_string()
        } else {
            format!("{key}[{i}]")
        };
        check(c, &path, *x)?;
    }
    Ok(())
}

fn bounded(max: f64) -> impl Fn(&Checker, &str, f64) -> Result<(), SpecError> {
    move |c, path, v| {
        c.finite(path, v)?;
        if v.abs() <= max {
            Ok(())
        } else {
            Err(c.invalid(
                path,
                fmt_f64(v),
                format!("must be within +-{}", fmt_f64(max)),
            ))
        }
    }
}

fn sigma(max: f64, what: &'static str) -> impl Fn(&Checker, &str, f64) -> Result<(), SpecError> {
    move |c, path, v| c.within(path, v, max, what)
}

/// The as-built keys' ranges, the geometry keys of the experiment's own kind only, and the
/// explicit machine buildable.
pub(super) fn validate(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    validate_machine_keys(c, "machine", &spec.machine, spec.mechanism.kind())?;
    validate_actuation(c, &spec.actuation)?;
    validate_los_keys(c, "sensing", &spec.sensing)?;
    let a = &spec.actuation;
    let model = spec.mechanism();
    if let Err(e) = spec
        .as_built_on(&model)
        .build::<_, rand_chacha::ChaCha8Rng>(&model, a.eta.mean(), None)
    {
        return Err(c.invalid(
            "machine",
            "(its explicit values)".to_string(),
            e.to_string(),
        ));
    }
    Ok(())
}

/// `[machine]`'s keys (in `section`): only the geometry keys of the experiment's `kind`, and
/// every value in range.
pub(super) fn validate_machine_keys(
    c: &Checker,
    section: &str,
    m: &MachineSpec,
    kind: &str,
) -> Result<(), SpecError> {
    let pprs_keys = [
        ("link_mm", m.link_mm.is_some()),
        ("base_radius_mm", m.base_radius_mm.is_some()),
        ("chain_angle_deg", m.chain_angle_deg.is_some()),
    ];
    let hex_keys = [
        ("base_joints_mm", m.base_joints_mm.is_some()),
        ("platform_joints_mm", m.platform_joints_mm.is_some()),
    ];
    let (other, theirs) = if kind == crate::pprs::KIND {
        (&hex_keys[..], crate::hexapod::KIND)
    } else {
        (&pprs_keys[..], crate::pprs::KIND)
    };
    if let Some((key, _)) = other.iter().find(|(_, set)| *set) {
        return Err(c.invalid(
            &format!("{section}.{key}"),
            "(set)".to_string(),
            format!("a key of kind = \"{theirs}\", but [mechanism] kind = \"{kind}\""),
        ));
    }
    each(
        c,
        &format!("{section}.joint_offset_um"),
        &m.joint_offset_um,
        bounded(MAX_UM),
    )?;
    for (key, v) in [("link_mm", m.link_mm), ("base_radius_mm", m.base_radius_mm)] {
        if let Some(v) = v {
            each(c, &format!("{section}.{key}"), &v, |c, p, x| {
                c.positive(p, x)
            })?;
        }
    }
    if let Some(v) = m.chain_angle_deg {
        each(c, &format!("{section}.chain_angle_deg"), &v, |c, p, x| {
            c.finite(p, x)
        })?;
    }
    for (key, v) in [
        ("base_joints_mm", m.base_joints_mm),
        ("platform_joints_mm", m.platform_joints_mm),
    ] {
        if let Some(v) = v {
            each(
                c,
                &format!("{section}.{key}"),
                v.as_flattened(),
                |c, p, x| c.finite(p, x),
            )?;
        }
    }
    each(
        c,
        &format!("{section}.geometry_sigma_um"),
        &[m.geometry_sigma_um],
        sigma(MAX_UM, "1 m"),
    )?;
    each(
        c,
        &format!("{section}.joint_offset_sigma_um"),
        &[m.joint_offset_sigma_um],
        sigma(MAX_UM, "1 m"),
    )?;
    Ok(())
}

/// `[actuation]`'s as-built keys: eta per joint, its sigma and the backlash.
fn validate_actuation(c: &Checker, a: &super::ActuationSpec) -> Result<(), SpecError> {
    if let Eta::PerJoint(v) = a.eta {
        for (i, e) in v.iter().enumerate() {
            super::validate::eta(c, &format!("actuation.eta[{i}]"), *e)?;
        }
    }
    each(
        c,
        "actuation.eta_sigma",
        &[a.eta_sigma],
        sigma(MAX_GAIN, "at most 0.5"),
    )?;
    each(
        c,
        "actuation.backlash_um",
        &[a.backlash_um],
        sigma(MAX_UM, "1 m"),
    )?;
    Ok(())
}

/// `[sensing]`'s as-built keys (in `section`): the LOS system's errors and their tolerances.
pub(super) fn validate_los_keys(
    c: &Checker,
    section: &str,
    s: &super::SensingSpec,
) -> Result<(), SpecError> {
    each(
        c,
        &format!("{section}.source_offset_um"),
        &s.source_offset_um,
        bounded(MAX_UM),
    )?;
    each(
        c,
        &format!("{section}.steering_gain_error"),
        &s.steering_gain_error,
        bounded(MAX_GAIN),
    )?;
    each(
        c,
        &format!("{section}.steering_offset_urad"),
        &s.steering_offset_urad,
        bounded(MAX_URAD),
    )?;
    each(
        c,
        &format!("{section}.psd_offset_um"),
        &s.psd_offset_um,
        bounded(MAX_UM),
    )?;
    each(
        c,
        &format!("{section}.psd_rotation_urad"),
        &s.psd_rotation_urad,
        bounded(MAX_URAD),
    )?;
    each(
        c,
        &format!("{section}.psd_scale_error"),
        &s.psd_scale_error,
        bounded(MAX_GAIN),
    )?;
    each(
        c,
        &format!("{section}.psd_distortion_per_mm2"),
        &[s.psd_distortion_per_mm2],
        bounded(1e-2),
    )?;
    validate_los_sigmas(c, section, s)
}

/// `[sensing]`'s tolerances of the LOS system (in `section`).
fn validate_los_sigmas(
    c: &Checker,
    section: &str,
    s: &super::SensingSpec,
) -> Result<(), SpecError> {
    for (key, v, max, what) in [
        (
            "source_offset_sigma_um",
            s.source_offset_sigma_um,
            MAX_UM,
            "1 m",
        ),
        (
            "steering_gain_sigma",
            s.steering_gain_sigma,
            MAX_GAIN,
            "at most 0.5",
        ),
        (
            "steering_offset_sigma_urad",
            s.steering_offset_sigma_urad,
            MAX_URAD,
            "0.1 rad",
        ),
        ("psd_offset_sigma_um", s.psd_offset_sigma_um, MAX_UM, "1 m"),
        (
            "psd_rotation_sigma_urad",
            s.psd_rotation_sigma_urad,
            MAX_URAD,
            "0.1 rad",
        ),
        (
            "psd_scale_sigma",
            s.psd_scale_sigma,
            MAX_GAIN,
            "at most 0.5",
        ),
    ] {
        each(c, &format!("{section}.{key}"), &[v], sigma(max, what))?;
    }
    Ok(())
}
