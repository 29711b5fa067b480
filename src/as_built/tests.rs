use super::*;
use crate::geometry::Vec3;
use crate::mechanisms::Mechanism;

#[test]
fn the_play_loses_nothing_on_the_first_move_and_up_to_b_on_a_reversal() {
    let b = 0.004;
    let mut d = Drive::new([1.0; 6], b);
    d.drive(|m| *m = [1.01, 0.99, 1.0, 1.002, 1.0, 1.0]);
    // The first move of a joint takes up the slack in its direction and loses nothing.
    assert!((d.output()[0] - (1.01 - b / 2.0)).abs() < 1e-15);
    assert!((d.output()[1] - (0.99 + b / 2.0)).abs() < 1e-15);
    // An unmoved joint stands at its motor.
    assert_eq!(d.output()[2], 1.0);
    // Joint 0 reverses by less than the play: the output does not move.
    let out0 = d.output()[0];
    d.drive(|m| m[0] -= 0.003);
    assert_eq!(d.output()[0], out0);
    // ... and by more: it loses exactly the play.
    d.drive(|m| m[0] -= 0.003);
    let moved = d.output()[0] - out0;
    assert!((moved - (-0.006 + b)).abs() < 1e-12, "{moved}");
    // No play: the outputs are the motors.
    let mut n = Drive::new([0.5; 6], 0.0);
    n.drive(|m| *m = [0.7; 6]);
    assert_eq!(n.output(), n.motor());
    assert_eq!(n.output(), &[0.7; 6]);
}

#[test]
fn steering_at_its_defaults_sends_the_commanded_ray_and_its_errors_scale_the_angles() {
    let u = Vec3::new(0.01, 1.0, -0.02).normalized();
    let none = Steering {
        gain_error: [0.0; 2],
        offset_rad: [0.0; 2],
    };
    let s = none.sent(u);
    assert!((s - u).norm() < 1e-15);
    let g = Steering {
        gain_error: [1e-3, 0.0],
        offset_rad: [0.0, 2e-6],
    };
    let v = g.sent(u);
    let (ax, az) = (u.0[0].atan2(u.0[1]), u.0[2].atan2(u.0[1]));
    assert!((v.0[0].atan2(v.0[1]) - 1.001 * ax).abs() < 1e-15);
    assert!((v.0[2].atan2(v.0[1]) - (az + 2e-6)).abs() < 1e-15);
}

#[test]
fn the_response_scales_and_distorts_radially() {
    let r = PsdResponse {
        scale_error: [1e-5, -2e-5],
        distortion_per_mm2: 1e-6,
    };
    let [x, z] = r.read([3.0, 4.0]);
    assert!((x - 3.0 * (1.0 + 1e-5) * (1.0 + 25e-6)).abs() < 1e-15);
    assert!((z - 4.0 * (1.0 - 2e-5) * (1.0 + 25e-6)).abs() < 1e-15);
}

#[test]
fn a_nominal_description_builds_the_model_and_skips_every_transform() {
    let m = Mechanism::paper();
    let b = AsBuilt::NOMINAL
        .build::<_, rand_chacha::ChaCha8Rng>(&m, 0.02, None)
        .unwrap();
    assert!(b.mechanism.is_none() && b.joint_shift_mm.is_none());
    assert_eq!(b.los, BuiltLos::default());
    assert_eq!(b.gains, [1.0 + 0.02; 6]);
    // Zero tolerances draw (the stream moves) but change nothing.
    let mut t = AsBuilt::NOMINAL;
    t.tolerances.los.psd_scale = 1e-9;
    t.tolerances.los.psd_scale = 0.0;
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let d = t.build(&m, 0.02, Some(&mut rng)).unwrap();
    assert_eq!(d, b);
}

#[test]
fn the_hexapod_as_built_keeps_the_models_legs_for_its_joints() {
    use crate::hexapod::Hexapod;
    use crate::mechanism::Kinematics;
    let m = Hexapod::default_geometry();
    let mut g = m.geometry();
    g.as_mut_slice()[0] += 0.05;
    g.as_mut_slice()[20] -= 0.03;
    let (built, shift) = m.built(&g).unwrap();
    // At q = 0 the machine's legs are the model's home legs: l0_machine + shift = l0_model.
    for i in 0..6 {
        let l = built.home_lengths_mm()[i] + shift[i];
        assert!((l - m.home_lengths_mm()[i]).abs() < 1e-12);
    }
    assert!(shift.iter().any(|s| s.abs() > 1e-3));
}
