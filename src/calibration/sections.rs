//! A machine's values in the keys and units of the experiment file's as-built sections
//! (`[machine]`, `[actuation]`, `[sensing]`): the campaign's `x.truth.json` and `calibrate
//! --toml`'s fragment.

use serde_json::{json, Map, Value};

use super::params::Group;
use crate::as_built::MachineValues;

fn um3(v: [f64; 3]) -> Value {
    json!(v.map(|x| x * 1000.0))
}

fn geometry(v: &MachineValues, out: &mut Map<String, Value>) {
    let g = v.geometry.as_slice();
    let point = |k: usize| [g[3 * k], g[3 * k + 1], g[3 * k + 2]];
    match g.len() {
        36 => {
            let base: Vec<[f64; 3]> = (0..6).map(point).collect();
            let platform: Vec<[f64; 3]> = (6..12).map(point).collect();
            out.insert("base_joints_mm".into(), json!(base));
            out.insert("platform_joints_mm".into(), json!(platform));
        }
        9 => {
            out.insert("link_mm".into(), json!(&g[0..3]));
            out.insert("base_radius_mm".into(), json!(&g[3..6]));
            out.insert("chain_angle_deg".into(), json!(&g[6..9]));
        }
        _ => {}
    }
}

/// The `[machine]` keys of `groups` (joint offsets and geometry).
pub fn machine(v: &MachineValues, groups: &[Group]) -> Map<String, Value> {
    let mut m = Map::new();
    if groups.contains(&Group::JointOffsets) {
        m.insert(
            "joint_offset_um".into(),
            json!(v.joint_offset_mm.map(|x| x * 1000.0)),
        );
    }
    if groups.contains(&Group::Geometry) {
        geometry(v, &mut m);
    }
    m
}

/// The `[sensing]` keys of `groups` (the LOS system's terms).
pub fn sensing(v: &MachineValues, groups: &[Group]) -> Map<String, Value> {
    let l = &v.los;
    let mut s = Map::new();
    let mut put = |g: Group, key: &str, val: Value| {
        if groups.contains(&g) {
            s.insert(key.into(), val);
        }
    };
    put(Group::Source, "source_offset_um", um3(l.source_offset_mm));
    put(
        Group::Steering,
        "steering_gain_error",
        json!(l.steering_gain_error),
    );
    put(
        Group::Steering,
        "steering_offset_urad",
        json!(l.steering_offset_rad.map(|x| x * 1e6)),
    );
    put(Group::PsdMounting, "psd_offset_um", um3(l.psd_offset_mm));
    put(
        Group::PsdMounting,
        "psd_rotation_urad",
        json!(l.psd_rotation_rad.map(|x| x * 1e6)),
    );
    put(Group::PsdScale, "psd_scale_error", json!(l.psd_scale_error));
    put(
        Group::PsdDistortion,
        "psd_distortion_per_mm2",
        json!(l.psd_distortion_per_mm2),
    );
    s
}

/// Every as-built value of a machine: `{"machine": .., "actuation": {"eta", "backlash_um"},
/// "sensing": ..}`.
pub fn all(v: &MachineValues) -> Value {
    json!({
        "machine": machine(v, &Group::ALL),
        "actuation": {"eta": v.eta, "backlash_um": v.backlash_mm * 1000.0},
        "sensing": sensing(v, &Group::ALL),
    })
}

/// A TOML value of a JSON number or array of them.
fn toml_value(v: &Value) -> String {
    match v {
        Value::Array(a) => {
            let items: Vec<String> = a.iter().map(toml_value).collect();
            format!("[{}]", items.join(", "))
        }
        Value::Number(n) => {
            let x = n.as_f64().unwrap_or(f64::NAN);
            format!("{x:?}")
        }
        other => other.to_string(),
    }
}

/// The `[machine]` and `[sensing]` sections of `groups` as TOML, after the comment lines.
pub fn toml_fragment(v: &MachineValues, groups: &[Group], comments: &[String]) -> String {
    let mut out = String::new();
    for c in comments {
        out.push_str(&format!("# {c}\n"));
    }
    for (name, keys) in [
        ("machine", machine(v, groups)),
        ("sensing", sensing(v, groups)),
    ] {
        if keys.is_empty() {
            continue;
        }
        out.push_str(&format!("[{name}]\n"));
        for (k, val) in &keys {
            out.push_str(&format!("{k} = {}\n", toml_value(val)));
        }
    }
    out
}
