//! `[mechanism]`: its `kind` and the kind's keys (`docs/mechanisms.md`).
//!
//! `kind = "3xPPRS"` (the default) takes the paper's keys (`link_mm`, `platform_radius_mm`,
//! `base_radius_mm`, `source_distance_mm`, `joint_limit_mm`); `kind = "6-UPS"` takes the hexapod's
//! ([`HexapodParams`]: the four symmetric keys or `base_joints_mm` and `platform_joints_mm`, with
//! `home_height_mm`, `source_distance_mm`, `joint_limit_mm`). A key of the other kind is an error
//! that says which kind it belongs to. Summaries echo the resolved table, every kind's with its
//! `kind` first (schema 3; schema 2 left it out for the 3xPPRS).

use serde::{Deserialize, Serialize};

use super::SpecError;
use crate::hexapod::{Hexapod, HexapodParams};
use crate::mechanisms::Mechanism;
pub use crate::pprs::PprsParams as PprsSpec;

/// The kinds `[mechanism] kind` takes.
pub use crate::mechanisms::KINDS;

/// The keys only a 3xPPRS has.
const PPRS_ONLY: [&str; 1] = ["link_mm"];

/// The keys only a hexapod has.
const HEXAPOD_ONLY: [&str; 5] = [
    "base_half_angle_deg",
    "platform_half_angle_deg",
    "home_height_mm",
    "base_joints_mm",
    "platform_joints_mm",
];

/// `[mechanism]`, resolved: the kind and its parameters.
// Held once per spec, cloned with it: inline, whatever the variants' sizes.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq)]
pub enum MechanismSpec {
    /// `kind = "3xPPRS"`.
    Pprs(PprsSpec),
    /// `kind = "6-UPS"`.
    Hexapod(HexapodParams),
}

impl Default for MechanismSpec {
    fn default() -> Self {
        MechanismSpec::Pprs(PprsSpec::default())
    }
}

impl MechanismSpec {
    /// The `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            MechanismSpec::Pprs(_) => crate::pprs::KIND,
            MechanismSpec::Hexapod(_) => crate::hexapod::KIND,
        }
    }

    /// Distance of the LOS source from the PSD at home (mm).
    pub fn source_distance_mm(&self) -> f64 {
        match self {
            MechanismSpec::Pprs(p) => p.source_distance_mm,
            MechanismSpec::Hexapod(h) => h.source_distance_mm,
        }
    }

    /// Every joint is limited to `[-limit, limit]` (mm).
    pub fn joint_limit_mm(&self) -> f64 {
        match self {
            MechanismSpec::Pprs(p) => p.joint_limit_mm,
            MechanismSpec::Hexapod(h) => h.joint_limit_mm,
        }
    }

    /// The mechanism (a 3xPPRS of any dimensions; a hexapod of checked parameters).
    ///
    /// # Panics
    /// For a hexapod whose parameters [`crate::experiment::ExperimentSpec::validate_as`] rejects
    /// (a spec built by hand and never validated).
    pub fn mechanism(&self) -> Mechanism {
        match self {
            MechanismSpec::Pprs(m) => Mechanism::Pprs(m.mechanism()),
            MechanismSpec::Hexapod(h) => Mechanism::Hexapod(
                Hexapod::new(*h).expect("the hexapod's parameters were validated with the spec"),
            ),
        }
    }
}

/// A mechanism's echo: its `kind`, then its keys.
#[derive(Serialize)]
struct Echo<'a, P> {
    kind: &'static str,
    #[serde(flatten)]
    params: &'a P,
}

impl Serialize for MechanismSpec {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let kind = self.kind();
        match self {
            MechanismSpec::Pprs(params) => Echo { kind, params }.serialize(s),
            MechanismSpec::Hexapod(params) => Echo { kind, params }.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for MechanismSpec {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        RawMechanism::deserialize(d)?
            .resolve()
            .map_err(|e| serde::de::Error::custom(e.to_string()))
    }
}

/// `[mechanism]` of the file `origin` resolved, or the error naming the key.
pub(super) fn resolve(raw: RawMechanism, origin: &str) -> Result<MechanismSpec, SpecError> {
    raw.resolve().map_err(|e| match e {
        RawMechanismError::UnknownKind(value) => SpecError::UnknownVariant {
            origin: origin.to_string(),
            path: "mechanism.kind".to_string(),
            suggestion: super::closest(&value, &KINDS.map(String::from)),
            value,
            expected: KINDS.map(String::from).to_vec(),
        },
        e => SpecError::mechanism(origin, e.to_string()),
    })
}

/// `[mechanism]` as written: every key of every kind, all optional.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMechanism {
    kind: Option<String>,
    link_mm: Option<f64>,
    platform_radius_mm: Option<f64>,
    base_radius_mm: Option<f64>,
    source_distance_mm: Option<f64>,
    joint_limit_mm: Option<f64>,
    base_half_angle_deg: Option<f64>,
    platform_half_angle_deg: Option<f64>,
    home_height_mm: Option<f64>,
    base_joints_mm: Option<Vec<[f64; 3]>>,
    platform_joints_mm: Option<Vec<[f64; 3]>>,
}

/// Why `[mechanism]` does not resolve, before any range check.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub(super) enum RawMechanismError {
    /// `kind` is none of [`KINDS`].
    #[error("mechanism.kind = \"{0}\": must be one of \"3xPPRS\", \"6-UPS\"")]
    UnknownKind(String),
    /// A key of another kind.
    #[error("mechanism.{key} = {value}: a key of kind \"{owner}\", not of kind \"{kind}\"")]
    OtherKind {
        /// The key.
        key: &'static str,
        /// Its value, as TOML writes it.
        value: String,
        /// The kind it belongs to.
        owner: &'static str,
        /// The kind given.
        kind: &'static str,
    },
    /// A joint list of the wrong length.
    #[error("mechanism.{key} = {value}: must list six joints [x, y, z] (it lists {count})")]
    JointCount {
        /// The key.
        key: &'static str,
        /// Its value.
        value: String,
        /// How many it lists.
        count: usize,
    },
    /// The hexapod's keys as its own parser reads them.
    #[error("{0}")]
    Hexapod(String),
}

impl RawMechanism {
    /// The `kind` given (the default: the 3xPPRS).
    pub(super) fn kind(&self) -> Result<&'static str, RawMechanismError> {
        match self.kind.as_deref() {
            None => Ok(crate::pprs::KIND),
            Some(k) => KINDS
                .into_iter()
                .find(|known| *known == k)
                .ok_or_else(|| RawMechanismError::UnknownKind(k.to_string())),
        }
    }

    /// The keys given, with their values as TOML writes them.
    fn given(&self) -> Vec<(&'static str, String)> {
        let num = |k: &'static str, v: Option<f64>| v.map(|v| (k, format!("{v:?}")));
        let joints =
            |k: &'static str, v: &Option<Vec<[f64; 3]>>| v.as_ref().map(|v| (k, format!("{v:?}")));
        [
            num("link_mm", self.link_mm),
            num("platform_radius_mm", self.platform_radius_mm),
            num("base_radius_mm", self.base_radius_mm),
            num("source_distance_mm", self.source_distance_mm),
            num("joint_limit_mm", self.joint_limit_mm),
            num("base_half_angle_deg", self.base_half_angle_deg),
            num("platform_half_angle_deg", self.platform_half_angle_deg),
            num("home_height_mm", self.home_height_mm),
            joints("base_joints_mm", &self.base_joints_mm),
            joints("platform_joints_mm", &self.platform_joints_mm),
        ]
        .into_iter()
        .flatten()
        .collect()
    }

    /// The resolved spec: the kind's keys, defaults filled in; no range checks yet.
    pub(super) fn resolve(self) -> Result<MechanismSpec, RawMechanismError> {
        let kind = self.kind()?;
        let (foreign, owner): (&[&str], _) = if kind == crate::pprs::KIND {
            (&HEXAPOD_ONLY, crate::hexapod::KIND)
        } else {
            (&PPRS_ONLY, crate::pprs::KIND)
        };
        if let Some((key, value)) = self.given().into_iter().find(|(k, _)| foreign.contains(k)) {
            return Err(RawMechanismError::OtherKind {
                key,
                value,
                owner,
                kind,
            });
        }
        if kind == crate::pprs::KIND {
            let d = PprsSpec::default();
            return Ok(MechanismSpec::Pprs(PprsSpec {
                link_mm: self.link_mm.unwrap_or(d.link_mm),
                platform_radius_mm: self.platform_radius_mm.unwrap_or(d.platform_radius_mm),
                base_radius_mm: self.base_radius_mm.unwrap_or(d.base_radius_mm),
                source_distance_mm: self.source_distance_mm.unwrap_or(d.source_distance_mm),
                joint_limit_mm: self.joint_limit_mm.unwrap_or(d.joint_limit_mm),
            }));
        }
        self.hexapod().map(MechanismSpec::Hexapod)
    }

    /// The hexapod's parameters, through its own reader (which refuses both geometries, or one
    /// joint list without the other, naming the key).
    fn hexapod(self) -> Result<HexapodParams, RawMechanismError> {
        let six = |key: &'static str, v: Option<Vec<[f64; 3]>>| match v {
            None => Ok(None),
            Some(v) => <[[f64; 3]; 6]>::try_from(v.as_slice())
                .map(Some)
                .map_err(|_| RawMechanismError::JointCount {
                    key,
                    value: format!("{v:?}"),
                    count: v.len(),
                }),
        };
        let mut table = toml::Table::new();
        for (k, v) in [
            ("base_radius_mm", self.base_radius_mm),
            ("platform_radius_mm", self.platform_radius_mm),
            ("base_half_angle_deg", self.base_half_angle_deg),
            ("platform_half_angle_deg", self.platform_half_angle_deg),
            ("home_height_mm", self.home_height_mm),
            ("joint_limit_mm", self.joint_limit_mm),
            ("source_distance_mm", self.source_distance_mm),
        ] {
            if let Some(v) = v {
                table.insert(k.to_string(), toml::Value::Float(v));
            }
        }
        let base = six("base_joints_mm", self.base_joints_mm)?;
        let platform = six("platform_joints_mm", self.platform_joints_mm)?;
        for (k, v) in [("base_joints_mm", base), ("platform_joints_mm", platform)] {
            if let Some(v) = v {
                let rows = v
                    .iter()
                    .map(|p| toml::Value::Array(p.map(toml::Value::Float).to_vec()));
                table.insert(k.to_string(), toml::Value::Array(rows.collect()));
            }
        }
        toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| RawMechanismError::Hexapod(e.message().to_string()))
    }
}
