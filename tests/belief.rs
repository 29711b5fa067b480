//! What the controller believes (`[calibrated]`, `docs/calibration.md`): the two facts the
//! calibration issue states, on both shipped mechanisms with every static term of the machine
//! as built set. With the belief equal to the truth, eta = 0 and no noise, every trial converges
//! at its first measurement, on the truth; with the belief nominal, the trial is the model's,
//! bit for bit.

use losloc::actuation::Actuation;
use losloc::as_built::{AsBuilt, LosErrors, MachineValues};
use losloc::experiment::sampling::{draw_admissible, PoseBox};
use losloc::hexapod::Hexapod;
use losloc::localization::{Localizer, Outcome, TrialInput};
use losloc::mechanism::Kinematics;
use losloc::mechanisms::Mechanism;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn rng(seed: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(seed)
}

/// Every LOS term at a size a machine has.
const LOS: LosErrors = LosErrors {
    source_offset_mm: [0.012, -0.03, 0.007],
    steering_gain_error: [2e-4, -1.5e-4],
    steering_offset_rad: [30e-6, -20e-6],
    psd_offset_mm: [0.02, -0.01, 0.015],
    psd_rotation_rad: [40e-6, -25e-6, 60e-6],
    psd_scale_error: [1e-4, -2e-4],
    psd_distortion_per_mm2: 3e-6,
};

/// The localizer of `mechanism` on a machine whose every static term differs from the model's
/// (geometry by up to 20 um, joint offsets, every LOS term), with no actuation error or noise.
fn machine(mechanism: Mechanism) -> Localizer {
    let mut loc = Localizer::paper().with_mechanism(mechanism);
    loc.actuation = Actuation {
        eta: 0.0,
        sigma_mm: 0.0,
    };
    let model = loc.mechanism.geometry();
    let mut g = model;
    for (k, v) in g.as_mut_slice().iter_mut().enumerate() {
        *v += (k as f64 * 0.7).sin() * loc.mechanism.geometry_sigma(0.02, k, &model);
    }
    loc.as_built = AsBuilt {
        geometry: Some(g),
        joint_offset_mm: [0.011, -0.007, 0.004, -0.013, 0.009, 0.002],
        los: LOS,
        ..AsBuilt::NOMINAL
    };
    loc
}

/// Admissible (start, desired) pairs of the sampler, from a fixed stream.
fn pairs(loc: &Localizer, n: usize) -> Vec<TrialInput<<Mechanism as Kinematics>::Warm>> {
    let m = &loc.mechanism;
    let home = m.home_pose();
    let bx = PoseBox {
        half_width_mm: 10.0,
        half_width_deg: 3.0,
    };
    let mut r = rng(41);
    (0..n)
        .map(|_| {
            let s = draw_admissible(&mut r, m, &home, &bx, 0.5, 1000, "start").unwrap();
            let d = draw_admissible(&mut r, m, &home, &bx, 0.5, 1000, "desired").unwrap();
            TrialInput::admitted(&s.pose, &s.admissibility, &d.pose, &d.admissibility).unwrap()
        })
        .collect()
}

fn mechanisms() -> [Mechanism; 2] {
    [
        Mechanism::paper(),
        Mechanism::Hexapod(Hexapod::default_geometry()),
    ]
}

#[test]
fn believing_the_truth_converges_at_the_first_measurement_on_the_truth() {
    for mechanism in mechanisms() {
        let loc = machine(mechanism);
        let values: MachineValues = loc
            .as_built
            .values::<_, ChaCha8Rng>(&loc.mechanism, 0.0, None);
        let built = values.build(&loc.mechanism).unwrap();
        let belief = values.belief(&loc.mechanism).unwrap();
        for (i, input) in pairs(&loc, 20).iter().enumerate() {
            let r = loc.trial_believing(
                Ok(&built),
                Some(&belief),
                input,
                &mut rng(1),
                &mut rng(2),
                &mut (),
            );
            assert_eq!(
                r.outcome,
                Outcome::Converged { at: 1 },
                "{mechanism:?} pair {i}"
            );
            let t = r.final_true_offset.unwrap();
            assert!(
                t.iter().all(|v| v.abs() < 1e-9),
                "pair {i}: true offset {t:?}"
            );
            let f = r.final_offset.unwrap();
            assert!(f.iter().all(|v| v.abs() < 1e-9), "pair {i}: offset {f:?}");
            // Believing the model instead, the same machine never ends truly within tolerance
            // (or fails: the paper's agreement tests reject exact readings of a scaled PSD).
            let n = loc.trial_on(Ok(&built), input, &mut rng(1), &mut rng(2), &mut ());
            assert_ne!(n.true_within_tolerance, Some(true), "pair {i}: {n:?}");
        }
    }
}

#[test]
fn a_nominal_belief_is_the_models_trial_bit_for_bit() {
    for mechanism in mechanisms() {
        let mut loc = machine(mechanism);
        loc.actuation = Actuation::PAPER;
        let model = MachineValues {
            geometry: loc.mechanism.geometry(),
            joint_offset_mm: [0.0; 6],
            eta: [0.0; 6],
            backlash_mm: 0.0,
            los: LosErrors::NONE,
        };
        let belief = model.belief(&loc.mechanism).unwrap();
        let built = loc.machine::<ChaCha8Rng>(None).unwrap();
        for (i, input) in pairs(&loc, 20).iter().enumerate() {
            let a = loc.trial_on(Ok(&built), input, &mut rng(5), &mut rng(6), &mut ());
            let b = loc.trial_believing(
                Ok(&built),
                Some(&belief),
                input,
                &mut rng(5),
                &mut rng(6),
                &mut (),
            );
            assert_eq!(a, b, "{mechanism:?} pair {i}");
        }
    }
}

#[test]
fn a_believed_response_is_inverted_exactly() {
    let r = losloc::sensing::PsdResponse {
        scale_error: [1e-4, -2e-4],
        distortion_per_mm2: 3e-6,
    };
    for hit in [[0.0, 0.0], [3.0, -4.0], [-7.5, 2.25], [1e-3, 9.0]] {
        let back = r.hit(r.read(hit));
        for k in 0..2 {
            assert!(
                (back[k] - hit[k]).abs() <= 1e-14 * (1.0 + hit[k].abs()),
                "{hit:?} {back:?}"
            );
        }
    }
}
