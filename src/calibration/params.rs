//! The parameters a calibration fits: the static terms of `docs/as-built.md`, in groups, each a
//! slot of [`MachineValues`] with its name in the experiment file's keys, its unit there, its
//! finite-difference step and its prior (the tolerance sigma, where the experiment sets one).

use crate::as_built::{MachineValues, Tolerances};
use crate::mechanism::Kinematics;

/// A group of parameters (`--fit`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Group {
    /// The six joint offsets.
    JointOffsets,
    /// The mechanism's geometry values.
    Geometry,
    /// The source's offset.
    Source,
    /// Steering gains and offsets.
    Steering,
    /// The PSD's mounting offset and rotation.
    PsdMounting,
    /// The PSD's scale errors.
    PsdScale,
    /// The PSD's radial distortion.
    PsdDistortion,
}

impl Group {
    /// Every group, in the order of the parameter vector.
    pub const ALL: [Group; 7] = [
        Group::JointOffsets,
        Group::Geometry,
        Group::Source,
        Group::Steering,
        Group::PsdMounting,
        Group::PsdScale,
        Group::PsdDistortion,
    ];

    /// The name `--fit` takes.
    pub fn name(self) -> &'static str {
        match self {
            Group::JointOffsets => "joint-offsets",
            Group::Geometry => "geometry",
            Group::Source => "source",
            Group::Steering => "steering",
            Group::PsdMounting => "psd-mounting",
            Group::PsdScale => "psd-scale",
            Group::PsdDistortion => "psd-distortion",
        }
    }

    /// The group of a name.
    pub fn parse(name: &str) -> Option<Group> {
        Group::ALL.into_iter().find(|g| g.name() == name)
    }
}

/// Where a parameter lives in [`MachineValues`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Slot {
    /// `joint_offset_mm[i]`.
    JointOffset(usize),
    /// `geometry[i]`.
    Geometry(usize),
    /// `los.source_offset_mm[i]`.
    Source(usize),
    /// `los.steering_gain_error[i]`.
    SteeringGain(usize),
    /// `los.steering_offset_rad[i]`.
    SteeringOffset(usize),
    /// `los.psd_offset_mm[i]`.
    PsdOffset(usize),
    /// `los.psd_rotation_rad[i]`.
    PsdRotation(usize),
    /// `los.psd_scale_error[i]`.
    PsdScale(usize),
    /// `los.psd_distortion_per_mm2`.
    PsdDistortion,
}

impl Slot {
    /// The value in `v` (library units).
    pub fn get(self, v: &MachineValues) -> f64 {
        let l = &v.los;
        match self {
            Slot::JointOffset(i) => v.joint_offset_mm[i],
            Slot::Geometry(i) => v.geometry.as_slice()[i],
            Slot::Source(i) => l.source_offset_mm[i],
            Slot::SteeringGain(i) => l.steering_gain_error[i],
            Slot::SteeringOffset(i) => l.steering_offset_rad[i],
            Slot::PsdOffset(i) => l.psd_offset_mm[i],
            Slot::PsdRotation(i) => l.psd_rotation_rad[i],
            Slot::PsdScale(i) => l.psd_scale_error[i],
            Slot::PsdDistortion => l.psd_distortion_per_mm2,
        }
    }

    /// Sets the value in `v` (library units).
    pub fn set(self, v: &mut MachineValues, x: f64) {
        let l = &mut v.los;
        let slot = match self {
            Slot::JointOffset(i) => &mut v.joint_offset_mm[i],
            Slot::Geometry(i) => &mut v.geometry.as_mut_slice()[i],
            Slot::Source(i) => &mut l.source_offset_mm[i],
            Slot::SteeringGain(i) => &mut l.steering_gain_error[i],
            Slot::SteeringOffset(i) => &mut l.steering_offset_rad[i],
            Slot::PsdOffset(i) => &mut l.psd_offset_mm[i],
            Slot::PsdRotation(i) => &mut l.psd_rotation_rad[i],
            Slot::PsdScale(i) => &mut l.psd_scale_error[i],
            Slot::PsdDistortion => &mut l.psd_distortion_per_mm2,
        };
        *slot = x;
    }

    /// True for a parameter of the mechanism (its change moves the platform's true pose).
    pub fn moves_the_platform(self) -> bool {
        matches!(self, Slot::JointOffset(_) | Slot::Geometry(_))
    }
}

/// One fitted parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct Parameter {
    /// Its group.
    pub group: Group,
    /// Where it lives.
    pub slot: Slot,
    /// Its name in the experiment file's keys: `machine.joint_offset_um[0]`.
    pub name: String,
    /// The unit of the file's key.
    pub unit: &'static str,
    /// The file's key's value per library unit (1000 for um, 1e6 for urad).
    pub per_library_unit: f64,
    /// The central-difference step (library units).
    pub step: f64,
    /// The prior's standard deviation (library units), where the experiment sets a tolerance.
    pub prior_sigma: Option<f64>,
}

/// The central-difference step of a length (mm): far above the FK's 1e-12 mm tolerance, far
/// below the curvature's scale (the readings' third derivatives are of order 1 / (100 mm)^2).
const LENGTH_STEP_MM: f64 = 1e-3;
/// The step of an angle (rad): 300 mm away, a few tenths of a micrometre.
const ANGLE_STEP_RAD: f64 = 1e-6;
/// The step of a gain or scale error.
const GAIN_STEP: f64 = 1e-6;
/// The step of the radial distortion (1/mm^2): at the default 4 mm targets, 3e-6 of a reading.
const DISTORTION_STEP: f64 = 1e-7;

fn geometry_name(len: usize, i: usize) -> (String, &'static str) {
    let xyz = ["x", "y", "z"];
    match len {
        36 => {
            let (key, j) = if i < 18 {
                ("base_joints_mm", i)
            } else {
                ("platform_joints_mm", i - 18)
            };
            (format!("machine.{key}[{}].{}", j / 3, xyz[j % 3]), "mm")
        }
        9 => {
            let (key, unit) = [
                ("link_mm", "mm"),
                ("base_radius_mm", "mm"),
                ("chain_angle_deg", "deg"),
            ][i / 3];
            (format!("machine.{key}[{}]", i % 3), unit)
        }
        _ => (format!("machine.geometry[{i}]"), "mechanism units"),
    }
}

fn positive(s: f64) -> Option<f64> {
    (s > 0.0).then_some(s)
}

/// The parameters of `groups` (in [`Group::ALL`]'s order) of `model` at `start`, their priors
/// from `tol`.
pub fn parameters<M: Kinematics>(
    model: &M,
    start: &MachineValues,
    tol: &Tolerances,
    groups: &[Group],
) -> Vec<Parameter> {
    let mut out = Vec::new();
    for g in Group::ALL.into_iter().filter(|g| groups.contains(g)) {
        group_parameters(model, start, tol, g, &mut out);
    }
    out
}

#[allow(clippy::too_many_arguments)]
fn push(
    out: &mut Vec<Parameter>,
    group: Group,
    slot: Slot,
    name: String,
    (unit, per_library_unit): (&'static str, f64),
    step: f64,
    prior_sigma: f64,
) {
    out.push(Parameter {
        group,
        slot,
        name,
        unit,
        per_library_unit,
        step,
        prior_sigma: positive(prior_sigma),
    });
}

const UM: (&str, f64) = ("um", 1000.0);
const URAD: (&str, f64) = ("urad", 1e6);
const ONE: (&str, f64) = ("1", 1.0);

fn group_parameters<M: Kinematics>(
    model: &M,
    start: &MachineValues,
    tol: &Tolerances,
    g: Group,
    out: &mut Vec<Parameter>,
) {
    match g {
        Group::JointOffsets => (0..6).for_each(|i| {
            let name = format!("machine.joint_offset_um[{i}]");
            let sigma = tol.joint_offset_sigma_mm;
            push(
                out,
                g,
                Slot::JointOffset(i),
                name,
                UM,
                LENGTH_STEP_MM,
                sigma,
            );
        }),
        Group::Geometry => {
            let geo = &start.geometry;
            for i in 0..geo.len() {
                let (name, unit) = geometry_name(geo.len(), i);
                let step = model.geometry_sigma(LENGTH_STEP_MM, i, geo);
                let sigma = model.geometry_sigma(tol.geometry_sigma_mm, i, geo);
                push(out, g, Slot::Geometry(i), name, (unit, 1.0), step, sigma);
            }
        }
        _ => los_parameters(tol, g, out),
    }
}

fn los_parameters(tol: &Tolerances, g: Group, out: &mut Vec<Parameter>) {
    let s = &tol.los;
    let xyz = ["x", "y", "z"];
    let xz = ["x", "z"];
    match g {
        Group::JointOffsets | Group::Geometry => {}
        Group::Source => (0..3).for_each(|i| {
            let name = format!("sensing.source_offset_um.{}", xyz[i]);
            let (slot, sigma) = (Slot::Source(i), s.source_offset_mm);
            push(out, g, slot, name, UM, LENGTH_STEP_MM, sigma);
        }),
        Group::Steering => {
            for i in 0..2 {
                let name = format!("sensing.steering_gain_error.{}", xz[i]);
                let (slot, sigma) = (Slot::SteeringGain(i), s.steering_gain);
                push(out, g, slot, name, ONE, GAIN_STEP, sigma);
            }
            for i in 0..2 {
                let name = format!("sensing.steering_offset_urad.{}", xz[i]);
                let (slot, sigma) = (Slot::SteeringOffset(i), s.steering_offset_rad);
                push(out, g, slot, name, URAD, ANGLE_STEP_RAD, sigma);
            }
        }
        Group::PsdMounting => {
            for i in 0..3 {
                let name = format!("sensing.psd_offset_um.{}", xyz[i]);
                let (slot, sigma) = (Slot::PsdOffset(i), s.psd_offset_mm);
                push(out, g, slot, name, UM, LENGTH_STEP_MM, sigma);
            }
            for i in 0..3 {
                let name = format!("sensing.psd_rotation_urad.{}", xyz[i]);
                let (slot, sigma) = (Slot::PsdRotation(i), s.psd_rotation_rad);
                push(out, g, slot, name, URAD, ANGLE_STEP_RAD, sigma);
            }
        }
        Group::PsdScale => (0..2).for_each(|i| {
            let name = format!("sensing.psd_scale_error.{}", xz[i]);
            push(out, g, Slot::PsdScale(i), name, ONE, GAIN_STEP, s.psd_scale);
        }),
        Group::PsdDistortion => {
            let name = "sensing.psd_distortion_per_mm2".to_string();
            let unit = ("1/mm^2", 1.0);
            push(
                out,
                g,
                Slot::PsdDistortion,
                name,
                unit,
                DISTORTION_STEP,
                0.0,
            );
        }
    }
}

/// The values of `params` in `v` (library units).
pub fn get_all(params: &[Parameter], v: &MachineValues) -> Vec<f64> {
    params.iter().map(|p| p.slot.get(v)).collect()
}

/// `base` with the values `theta` of `params` (library units).
pub fn with_values(params: &[Parameter], base: &MachineValues, theta: &[f64]) -> MachineValues {
    let mut v = *base;
    for (p, x) in params.iter().zip(theta) {
        p.slot.set(&mut v, *x);
    }
    v
}
