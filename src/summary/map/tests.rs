use super::*;
use crate::localization::Outcome;

fn geometry() -> MapGeometry {
    MapGeometry {
        axes: [PoseAxis::X, PoseAxis::Gamma],
        bins: [4, 3],
        range: [[-2.0, 2.0], [-3.0, 3.0]],
    }
}

fn result(k: u32) -> TrialResult {
    let off = [
        f64::from(k) * 1e-5,
        -1e-6,
        3e-7,
        1e-4,
        -2e-5,
        f64::from(k % 7) * 1e-6,
    ];
    TrialResult {
        outcome: if k % 5 == 0 {
            Outcome::IterationLimit
        } else {
            Outcome::Converged {
                at: 3 + (k % 2) as usize,
            }
        },
        converged_at: None,
        iterations: 3,
        first_offset: Some(off),
        final_offset: Some(off),
        final_estimation_error: Some(off),
        desired_joints_mm: [0.0; 6],
        start_joints_mm: [0.0; 6],
        start_flags: Default::default(),
        desired_crlb_std: (k % 3 == 0).then_some([1e-4, 2e-4, 3e-4, 1e-3, 2e-3, 3e-3]),
        bound_above_tolerance: (k % 3 == 0).then_some([
            k % 2 == 0,
            false,
            true,
            false,
            false,
            false,
        ]),
        final_true_offset: Some(off.map(|v| v * 2.0)),
        true_within_tolerance: Some(k % 4 == 0),
    }
}

fn desired(k: u32) -> [f64; 6] {
    let x = -2.0 + f64::from(k % 17) * 0.25;
    let g = -3.0 + f64::from(k % 13) * 0.5;
    [x, 300.0, 0.0, g, 0.0, 0.0]
}

#[test]
fn bins_follow_the_edges_and_keep_the_ends_inside() {
    let g = geometry();
    assert_eq!(g.edges(0), vec![-2.0, -1.0, 0.0, 1.0, 2.0]);
    assert_eq!(g.edges(1), vec![-3.0, -1.0, 1.0, 3.0]);
    let at = |x: f64, gamma: f64| g.bin_of(&[x, 0.0, 0.0, gamma, 0.0, 0.0]);
    assert_eq!(at(-2.0, -3.0), 0);
    assert_eq!(at(-1.0, -3.0), 3); // an inner edge opens the next bin
    assert_eq!(at(-0.999, 0.0), 3 + 1);
    assert_eq!(at(2.0, 3.0), 3 * 3 + 2); // the upper edge is in the last bin
    assert_eq!(at(9.0, -9.0), 3 * 3); // outside: the nearest end bin
    assert_eq!(at(f64::NAN, 0.5), 1);
    assert!(g.is_valid());
    assert!(!MapGeometry { bins: [0, 3], ..g }.is_valid());
    assert!(!MapGeometry {
        bins: [513, 3],
        ..g
    }
    .is_valid());
    assert!(!MapGeometry {
        axes: [PoseAxis::X; 2],
        ..g
    }
    .is_valid());
    assert!(!MapGeometry {
        range: [[1.0, 1.0], [0.0, 1.0]],
        ..g
    }
    .is_valid());
}

#[test]
fn merge_equals_sequential_byte_for_byte() {
    let mut all = MapState::new(geometry());
    let (mut a, mut b) = (MapState::new(geometry()), MapState::new(geometry()));
    for k in 0..200u32 {
        let (d, r) = (desired(k), result(k));
        all.record(&d, &r);
        if k % 3 == 1 {
            a.record(&d, &r)
        } else {
            b.record(&d, &r)
        }
    }
    let json = |m: &MapState| serde_json::to_string(&MapSummary::of(m.clone())).unwrap();
    let mut ab = a.clone();
    ab.merge(&b).unwrap();
    let mut ba = b.clone();
    ba.merge(&a).unwrap();
    assert_eq!(json(&ab), json(&all));
    assert_eq!(json(&ba), json(&all));
    assert_eq!(all.trials(), 200);
    // The state survives a JSON round trip exactly.
    let back: MapState = serde_json::from_str(&serde_json::to_string(&all).unwrap()).unwrap();
    assert_eq!(back, all);
    assert_eq!(json(&back), json(&all));
    // Another geometry does not merge.
    let other = MapState::new(MapGeometry {
        bins: [4, 4],
        ..geometry()
    });
    assert!(ab.merge(&other).is_err());
}

#[test]
fn grids_sum_to_the_trials_and_give_each_bins_statistics() {
    let mut m = MapState::new(geometry());
    for k in 0..200u32 {
        m.record(&desired(k), &result(k));
    }
    let s = MapSummary::of(m.clone());
    let total: u64 = s.trials.iter().flatten().sum();
    assert_eq!(total, 200);
    let converged: u64 = s.outcomes["converged"].iter().flatten().sum();
    assert_eq!(converged, (0..200).filter(|k| k % 5 != 0).count() as u64);
    // One bin by hand: its trials' final x offsets' mean and rms.
    let (i, j) = (1, 2);
    let in_bin: Vec<u32> = (0..200)
        .filter(|k| m.geometry().bin_of(&desired(*k)) == i * 3 + j)
        .collect();
    assert!(!in_bin.is_empty());
    assert_eq!(s.trials[i][j], in_bin.len() as u64);
    let conv: Vec<f64> = in_bin
        .iter()
        .filter(|k| *k % 5 != 0)
        .map(|k| f64::from(*k) * 1e-5)
        .collect();
    let mean = conv.iter().sum::<f64>() / conv.len() as f64;
    let rms = (conv.iter().map(|x| x * x).sum::<f64>() / conv.len() as f64).sqrt();
    let got = &s.final_offset["x_mm"];
    assert!((got.mean[i][j].unwrap() - mean).abs() <= 1e-15 * mean.abs());
    assert!((got.rms[i][j].unwrap() - rms).abs() <= 1e-15 * rms);
    let rate = conv.len() as f64 / in_bin.len() as f64;
    assert_eq!(s.convergence_rate[i][j], Some(rate));
    // Sensing: the share of bound-carrying trials above tolerance on z is 1.
    let sensing = s.sensing.as_ref().unwrap();
    let with_bound = in_bin.iter().filter(|k| *k % 3 == 0).count();
    let z = sensing.above_tolerance_share["z_mm"][i][j];
    assert_eq!(z, (with_bound > 0).then_some(1.0));
    // An empty bin: zero counts, null statistics.
    let empty = MapSummary::of(MapState::new(geometry()));
    assert_eq!(empty.trials[0][0], 0);
    assert_eq!(empty.convergence_rate[0][0], None);
    assert!(empty.sensing.is_none());
}

#[test]
fn a_damaged_state_is_refused() {
    let mut m = MapState::new(geometry());
    m.record(&desired(1), &result(1));
    let good = serde_json::to_value(&m).unwrap();
    let mut outside = good.clone();
    outside["bins"][0]["bin"] = serde_json::json!([4, 0]);
    let e = serde_json::from_value::<MapState>(outside).unwrap_err();
    assert!(e.to_string().contains("outside its 4 x 3 bins"), "{e}");
    let mut twice = good.clone();
    let first = twice["bins"][0].clone();
    twice["bins"].as_array_mut().unwrap().push(first);
    assert!(serde_json::from_value::<MapState>(twice).is_err());
    let mut bad = good;
    bad["geometry"]["bins"] = serde_json::json!([0, 3]);
    assert!(serde_json::from_value::<MapState>(bad).is_err());
}
