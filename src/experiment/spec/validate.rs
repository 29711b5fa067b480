//! The range and consistency checks of an [`ExperimentSpec`], run after deserialization and again
//! after command-line overrides. The first violation is reported with its key path and value.

use super::{
    CasesSpec, ExperimentSpec, MechanismSpec, PoseSource, PprsSpec, RandomPoses, SensingSpec,
    SpecError, MAX_READINGS_PER_RAY, MAX_TOML_INTEGER,
};
use crate::sensing::{Targets, MAX_RAYS, MIN_RAYS};

/// A float as TOML writes it: `-1`, `0.0333`, `1e-20`, `nan`, `inf`.
/// The largest systematic actuator error per mm of move (`actuation.eta`, `trial --eta`).
pub const MAX_ETA: f64 = 1.0;

/// The largest noise, in micrometres, of a joint or a reading: 1 m.
pub const MAX_LENGTH_UM: f64 = 1e6;

/// The smallest and largest dimension of a mechanism (mm).
const MIN_DIMENSION_MM: f64 = 1e-3;
const MAX_DIMENSION_MM: f64 = 1e6;

/// The largest pointing noise, in microradians: 1 rad.
pub const MAX_ANGLE_URAD: f64 = 1e6;

pub(crate) fn fmt_f64(v: f64) -> String {
    if v.is_nan() {
        "nan".to_string()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.to_string()
    } else if v == v.trunc() && v.abs() < 1e15 {
        format!("{v}")
    } else {
        format!("{v:?}")
    }
}

fn fmt_array(v: &[f64]) -> String {
    let items: Vec<String> = v.iter().map(|x| fmt_f64(*x)).collect();
    format!("[{}]", items.join(", "))
}

/// Collects the origin so that each check is one line.
pub(super) struct Checker<'a> {
    origin: &'a str,
}

impl Checker<'_> {
    pub(super) fn invalid(
        &self,
        path: &str,
        value: String,
        reason: impl Into<String>,
    ) -> SpecError {
        SpecError::Invalid {
            origin: self.origin.to_string(),
            path: path.to_string(),
            value,
            reason: reason.into(),
        }
    }

    pub(super) fn finite(&self, path: &str, v: f64) -> Result<(), SpecError> {
        if v.is_finite() {
            Ok(())
        } else {
            Err(self.invalid(path, fmt_f64(v), "must be a finite number"))
        }
    }

    /// Finite and `> 0`.
    pub(super) fn positive(&self, path: &str, v: f64) -> Result<(), SpecError> {
        self.finite(path, v)?;
        if v > 0.0 {
            Ok(())
        } else {
            Err(self.invalid(path, fmt_f64(v), "must be > 0"))
        }
    }

    /// Finite and `>= 0`.
    pub(super) fn non_negative(&self, path: &str, v: f64) -> Result<(), SpecError> {
        self.finite(path, v)?;
        if v >= 0.0 {
            Ok(())
        } else {
            Err(self.invalid(path, fmt_f64(v), "must be >= 0"))
        }
    }

    /// `v` >= 0 and at most `max` (`what` says what `max` is, e.g. `1 m`).
    pub(super) fn within(&self, path: &str, v: f64, max: f64, what: &str) -> Result<(), SpecError> {
        self.non_negative(path, v)?;
        if v <= max {
            Ok(())
        } else {
            Err(self.invalid(
                path,
                fmt_f64(v),
                format!("must be in [0, {}] ({what})", fmt_f64(max)),
            ))
        }
    }

    pub(super) fn count(&self, path: &str, v: u64, max: u64) -> Result<(), SpecError> {
        if v == 0 {
            Err(self.invalid(path, v.to_string(), "must be >= 1"))
        } else if v > max {
            Err(self.invalid(path, v.to_string(), format!("must be <= {max}")))
        } else {
            Ok(())
        }
    }
}

/// Checks every rule of the format on `spec`, naming `origin` in the error.
pub(crate) fn spec(spec: &ExperimentSpec, origin: &str) -> Result<(), SpecError> {
    let c = Checker { origin };
    name(&c, &spec.name)?;
    if spec.seed > MAX_TOML_INTEGER {
        return Err(c.invalid(
            "seed",
            spec.seed.to_string(),
            format!("must be <= {MAX_TOML_INTEGER} (TOML integers are 64-bit signed)"),
        ));
    }
    mechanism(&c, spec)?;
    actuation(&c, spec)?;
    sensing(&c, spec)?;
    super::as_built::validate(&c, spec)?;
    super::calibration::validate(&c, spec)?;
    estimator_and_loop(&c, spec)?;
    match &spec.poses {
        PoseSource::Random(r) => {
            random(&c, r, spec.mechanism.joint_limit_mm())?;
            c.count("trials", spec.trials, MAX_TOML_INTEGER)
        }
        PoseSource::Cases(cs) => cases(&c, cs, spec.trials),
    }
}

fn name(c: &Checker, name: &str) -> Result<(), SpecError> {
    let ok = |ch: char| ch.is_ascii_alphanumeric() || matches!(ch, '.' | '_' | '-');
    if !name.is_empty() && name.chars().all(ok) {
        Ok(())
    } else {
        Err(c.invalid(
            "name",
            format!("{name:?}"),
            "must be a non-empty name of letters, digits, '.', '_', '-'",
        ))
    }
}

fn mechanism(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    match &spec.mechanism {
        MechanismSpec::Pprs(m) => pprs(c, m),
        MechanismSpec::Hexapod(h) => match crate::hexapod::Hexapod::new(*h) {
            Ok(_) => Ok(()),
            Err(e) => Err(SpecError::mechanism(c.origin, e.to_string())),
        },
    }
}

/// The 3xPPRS's dimensions: positive, with a home pose, the stroke within reach.
fn pprs(c: &Checker, m: &PprsSpec) -> Result<(), SpecError> {
    for (path, v) in [
        ("mechanism.link_mm", m.link_mm),
        ("mechanism.platform_radius_mm", m.platform_radius_mm),
        ("mechanism.base_radius_mm", m.base_radius_mm),
        ("mechanism.source_distance_mm", m.source_distance_mm),
        ("mechanism.joint_limit_mm", m.joint_limit_mm),
    ] {
        c.positive(path, v)?;
        // Beyond these the kinematics' squares overflow or vanish, and the sampler would blame
        // the pose box for a mechanism with no usable workspace.
        if !(MIN_DIMENSION_MM..=MAX_DIMENSION_MM).contains(&v) {
            return Err(c.invalid(
                path,
                fmt_f64(v),
                format!(
                    "must be in [{}, {}] mm (1 um to 1 km)",
                    fmt_f64(MIN_DIMENSION_MM),
                    fmt_f64(MAX_DIMENSION_MM)
                ),
            ));
        }
    }
    let reach = m.base_radius_mm - m.platform_radius_mm;
    if reach <= 0.0 {
        return Err(c.invalid(
            "mechanism.platform_radius_mm",
            fmt_f64(m.platform_radius_mm),
            format!("must be < base_radius_mm = {}", fmt_f64(m.base_radius_mm)),
        ));
    }
    if m.link_mm <= reach {
        return Err(c.invalid(
            "mechanism.link_mm",
            fmt_f64(m.link_mm),
            format!(
                "must be > base_radius_mm - platform_radius_mm = {} (no home pose otherwise)",
                fmt_f64(reach)
            ),
        ));
    }
    if m.joint_limit_mm >= reach {
        return Err(c.invalid(
            "mechanism.joint_limit_mm",
            fmt_f64(m.joint_limit_mm),
            format!(
                "beyond the mechanism's reach: must be < base_radius_mm - platform_radius_mm = {}",
                fmt_f64(reach)
            ),
        ));
    }
    Ok(())
}

fn actuation(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    let a = &spec.actuation;
    if let super::Eta::One(v) = a.eta {
        eta(c, "actuation.eta", v)?;
    }
    c.within("actuation.sigma_um", a.sigma_um, MAX_LENGTH_UM, "1 m")
}

/// One proportional error: finite, in (-1, 1].
pub(super) fn eta(c: &Checker, path: &str, v: f64) -> Result<(), SpecError> {
    c.finite(path, v)?;
    if v <= -1.0 {
        return Err(c.invalid(path, fmt_f64(v), "must be > -1"));
    }
    if v > MAX_ETA {
        return Err(c.invalid(
            path,
            fmt_f64(v),
            "must be in (-1, 1] (at most a 100% systematic error per mm of move)",
        ));
    }
    Ok(())
}

/// Twice the area of triangle (a, b, c) relative to |b - a| |c - a|: the sine of the angle at a.
fn collinear(a: [f64; 2], b: [f64; 2], c: [f64; 2]) -> bool {
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - a[0], c[1] - a[1]]);
    let cross = u[0] * v[1] - u[1] * v[0];
    let scale = u[0].hypot(u[1]) * v[0].hypot(v[1]);
    scale == 0.0 || cross.abs() <= 1e-9 * scale
}

fn sensing(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    let s = &spec.sensing;
    c.positive("sensing.psd_half_size_mm", s.psd_half_size_mm)?;
    c.within("sensing.psd_noise_um", s.psd_noise_um, MAX_LENGTH_UM, "1 m")?;
    c.within(
        "sensing.psd_resolution_um",
        s.psd_resolution_um,
        MAX_LENGTH_UM,
        "1 m",
    )?;
    c.within(
        "sensing.pointing_noise_urad",
        s.pointing_noise_urad,
        MAX_ANGLE_URAD,
        "1 rad",
    )?;
    c.count(
        "sensing.readings_per_ray",
        u64::from(s.readings_per_ray),
        u64::from(MAX_READINGS_PER_RAY),
    )?;
    for (i, m) in s.compare.iter().enumerate() {
        if s.compare[..i].contains(m) {
            return Err(c.invalid(
                &format!("sensing.compare[{i}]"),
                format!("{:?}", m.name()),
                format!("{:?} is listed twice", m.name()),
            ));
        }
    }
    targets(c, s)
}

/// `sensing.targets_mm`: a usable count, on the PSD, and two non-degenerate triangles.
fn targets(c: &Checker, s: &SensingSpec) -> Result<(), SpecError> {
    let t = &s.targets_mm;
    if !(MIN_RAYS..=MAX_RAYS).contains(&t.len()) {
        return Err(c.invalid(
            "sensing.targets_mm",
            format!("[{} points]", t.len()),
            format!("need {MIN_RAYS} to {MAX_RAYS} target points"),
        ));
    }
    for (i, p) in t.iter().enumerate() {
        let path = format!("sensing.targets_mm[{i}]");
        if p.iter().any(|v| !v.is_finite()) {
            let reason = "coordinates must be finite numbers";
            return Err(c.invalid(&path, fmt_array(p), reason));
        }
        if p.iter().any(|v| v.abs() >= s.psd_half_size_mm) {
            return Err(c.invalid(
                &path,
                fmt_array(p),
                format!(
                    "off the PSD: |x_L| and |z_L| must be < psd_half_size_mm = {}",
                    fmt_f64(s.psd_half_size_mm)
                ),
            ));
        }
    }
    let q = Targets::new(t)
        .map_err(|e| {
            c.invalid(
                "sensing.targets_mm",
                format!("[{} points]", t.len()),
                e.to_string(),
            )
        })?
        .paper_rays();
    for (i, j, k) in [(q[0], q[1], q[2]), (q[0], q[2], q[3])] {
        if collinear(t[i], t[j], t[k]) {
            return Err(c.invalid(
                "sensing.targets_mm",
                format!(
                    "[{}, {}, {}]",
                    fmt_array(&t[i]),
                    fmt_array(&t[j]),
                    fmt_array(&t[k])
                ),
                format!(
                    "targets {}, {}, {} are collinear (Eq. 6-7 need two triangles: 1-2-3 and 1-3-4 of the estimator's four rays)",
                    i + 1,
                    j + 1,
                    k + 1
                ),
            ));
        }
    }
    Ok(())
}

fn estimator_and_loop(c: &Checker, spec: &ExperimentSpec) -> Result<(), SpecError> {
    c.positive(
        "estimator.agreement_tol_mm",
        spec.estimator.agreement_tol_mm,
    )?;
    let l = &spec.r#loop;
    c.positive("loop.tolerance_mm", l.tolerance_mm)?;
    c.positive("loop.tolerance_deg", l.tolerance_deg)?;
    c.count("loop.max_iterations", l.max_iterations as u64, 1000)
}

fn random(c: &Checker, r: &RandomPoses, joint_limit_mm: f64) -> Result<(), SpecError> {
    c.non_negative("poses.start_half_width_mm", r.start_half_width_mm)?;
    c.non_negative("poses.start_half_width_deg", r.start_half_width_deg)?;
    c.non_negative("poses.desired_half_width_mm", r.desired_half_width_mm)?;
    c.non_negative("poses.desired_half_width_deg", r.desired_half_width_deg)?;
    c.non_negative("poses.joint_margin_mm", r.joint_margin_mm)?;
    if r.joint_margin_mm >= joint_limit_mm {
        return Err(c.invalid(
            "poses.joint_margin_mm",
            fmt_f64(r.joint_margin_mm),
            format!(
                "must be < mechanism.joint_limit_mm = {}",
                fmt_f64(joint_limit_mm)
            ),
        ));
    }
    c.count("poses.max_draws", r.max_draws, u64::MAX)
}

fn cases(c: &Checker, cs: &CasesSpec, trials: u64) -> Result<(), SpecError> {
    c.count("poses.repeats", cs.repeats, MAX_TOML_INTEGER)?;
    if cs.cases.is_empty() {
        return Err(c.invalid("poses.cases", "[]".into(), "must list at least one case"));
    }
    for (i, case) in cs.cases.iter().enumerate() {
        for (key, pose) in [("start", &case.start), ("desired", &case.desired)] {
            if pose.iter().any(|v| !v.is_finite()) {
                let label = case
                    .label
                    .as_ref()
                    .map_or(String::new(), |l| format!(" (case {l:?})"));
                return Err(c.invalid(
                    &format!("poses.cases[{i}].{key}"),
                    fmt_array(pose),
                    format!("every component must be a finite number{label}"),
                ));
            }
        }
    }
    let derived = (cs.cases.len() as u64)
        .checked_mul(cs.repeats)
        .filter(|t| *t <= MAX_TOML_INTEGER);
    match derived {
        None => Err(c.invalid(
            "poses.repeats",
            cs.repeats.to_string(),
            format!(
                "{} cases x repeats exceeds {MAX_TOML_INTEGER} trials",
                cs.cases.len()
            ),
        )),
        Some(d) if d != trials => Err(c.invalid(
            "trials",
            trials.to_string(),
            format!(
                "must equal cases x repeats = {} x {} = {d} for poses.source = \"cases\" \
                 (leave it out, or change poses.repeats)",
                cs.cases.len(),
                cs.repeats
            ),
        )),
        Some(_) => Ok(()),
    }
}
