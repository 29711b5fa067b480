//! Criterion benches of the per-trial hot functions: IK, FK, the estimator, one full trial, and
//! the 3x3 solve (linalg's fixed-size kernel, faer's LU, a hand-written elimination); the 6-UPS
//! hexapod's IK and FK. Results and commands: BENCHMARKS.md.

use std::hint::black_box;

use criterion::measurement::WallTime;
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkGroup, Criterion};
use losloc::estimation::{
    estimate_without_repair, Estimator, EstimatorConfig, EstimatorWarm, Method,
};
use losloc::experiment::streams;
use losloc::linalg::{self, faer_reference, SingularPivot, PIVOT_RTOL};
use losloc::localization::TrialInput;
use losloc::mechanism::Kinematics;
use losloc::sensing::{Sensing, Targets};
use losloc::{Localizer, Pose};

const DESIRED: Pose = Pose::new(9.0, 306.0, -10.0, -5.0, 7.0, -2.0);

fn kinematics(c: &mut Criterion) {
    let m = losloc::pprs::Pprs::paper();
    let ik = m.inverse(&DESIRED).unwrap();
    let mut g = c.benchmark_group("kinematics");
    g.bench_function("ik", |b| b.iter(|| m.inverse(black_box(&DESIRED))));
    // Warm start as in the loop: from angles a correction step away.
    let phi = m.angles_of(&ik.warm.heights_mm);
    let warm = m.warm_at(&[phi[0] + 1e-4, phi[1] - 1e-4, phi[2] + 1e-4]);
    g.bench_function("fk_warm", |b| {
        b.iter(|| m.forward(black_box(&ik.joints), &mut black_box(warm)))
    });
    g.bench_function("fk_cold", |b| {
        b.iter(|| m.forward(black_box(&ik.joints), &mut black_box(m.cold_start())))
    });
    g.finish();
}

fn estimator(c: &mut Criterion) {
    let loc = Localizer::paper();
    let m = loc.mechanism;
    let aim = loc.sensing.aim(&m.world_from_psd(&DESIRED.to_isometry()));
    let actual = Pose::new(9.19, 306.12, -10.23, -5.12, 7.15, -2.05);
    let r = loc
        .sensing
        .read(&aim, &m.world_from_psd(&actual.to_isometry()))
        .unwrap();
    let mut g = c.benchmark_group("estimation");
    let cfg = EstimatorConfig::default();
    let paper = Estimator {
        method: Method::Paper,
        config: cfg,
        noise: loc.sensing.noise,
        platform_from_psd: m.platform_from_psd(),
    };
    let estimate = |e: &Estimator, aim, r| e.estimate(aim, r, &mut EstimatorWarm::default());
    g.bench_function("paper", |b| {
        b.iter(|| estimate(&paper, black_box(&aim), black_box(&r)))
    });
    let ex = Estimator {
        config: EstimatorConfig {
            exhaustive: true,
            ..cfg
        },
        ..paper
    };
    g.bench_function("paper_exhaustive", |b| {
        b.iter(|| estimate(&ex, black_box(&aim), black_box(&r)))
    });
    // Issue 16's case: the recipe finds no shared root (six listed targets, exact readings), so
    // `estimate` repairs it from the complete root set; the recipe alone, for the ratio.
    let s = Sensing::with_targets(Targets::parse("list:-4,-4;4,-4;4,4;-4,4;0,6;6,0").unwrap());
    let desired = Pose::new(
        -3.214131625565444,
        289.1516600395274,
        -10.66396281786324,
        -1.0817175195067543,
        8.10995233224972,
        0.9216499856265619,
    );
    let mut actual = desired;
    actual.0[3] -= 0.29712159351541334;
    actual.0[5] -= 0.16870907671387378;
    let aim_f = s.aim(&m.world_from_psd(&desired.to_isometry()));
    let r_f = s
        .read(&aim_f, &m.world_from_psd(&actual.to_isometry()))
        .unwrap();
    assert!(estimate_without_repair(&aim_f, &r_f, &m.platform_from_psd(), &cfg).is_err());
    g.bench_function("paper_repaired", |b| {
        b.iter(|| estimate(&paper, black_box(&aim_f), black_box(&r_f)))
    });
    g.bench_function("paper_recipe_only_failing", |b| {
        b.iter(|| {
            estimate_without_repair(
                black_box(&aim_f),
                black_box(&r_f),
                &m.platform_from_psd(),
                &cfg,
            )
        })
    });
    g.bench_function("read_psd", |b| {
        b.iter(|| {
            loc.sensing
                .read(black_box(&aim), &m.world_from_psd(&actual.to_isometry()))
        })
    });
    g.finish();
}

#[path = "support/solve3_hand.rs"]
mod solve3_hand;

/// `solve_in_place`'s signature: the kernel's (`linalg::solve_in_place`) or faer's
/// (`linalg::faer_reference::solve_in_place`).
type SolveInPlace = fn(&mut [f64], usize, &mut [f64], usize) -> Result<(), SingularPivot>;

/// A 3x3 solve through a `solve_in_place` (column-major copies).
fn solve3_general(
    solve: SolveInPlace,
    a: &[[f64; 3]; 3],
    b: [f64; 3],
) -> Result<[f64; 3], SingularPivot> {
    let mut m = [
        a[0][0], a[1][0], a[2][0], a[0][1], a[1][1], a[2][1], a[0][2], a[1][2], a[2][2],
    ];
    let mut x = b;
    solve(&mut m, 3, &mut x, 1)?;
    Ok(x)
}

fn solve3(c: &mut Criterion) {
    let a = [[0.21, 1.6, 0.0], [0.0, 0.2, -1.1], [0.4, 0.0, 0.19]];
    let rhs = [1.0, -2.0, 0.5];
    let mut g = c.benchmark_group("solve3");
    g.bench_function("kernel", |b| {
        b.iter(|| linalg::solve3(black_box(&a), black_box(rhs)))
    });
    g.bench_function("kernel_general_solve", |b| {
        b.iter(|| solve3_general(linalg::solve_in_place, black_box(&a), black_box(rhs)))
    });
    g.bench_function("faer_lu", |b| {
        b.iter(|| faer_reference::solve3(black_box(&a), black_box(rhs)))
    });
    g.bench_function("faer_lu_general_solve", |b| {
        let solve = faer_reference::solve_in_place;
        b.iter(|| solve3_general(solve, black_box(&a), black_box(rhs)))
    });
    g.bench_function("hand", |b| {
        b.iter(|| solve3_hand::solve3_hand(black_box(&a), black_box(rhs)))
    });
    g.finish();
}

/// Times `Localizer::trial` of the noisy Table 1 motion from `loc`'s home on fresh streams per
/// index (built outside the timing); the trial's `TrialInput` is built inside it.
fn bench_trial(g: &mut BenchmarkGroup<'_, WallTime>, name: &str, loc: &Localizer) {
    let home = loc.mechanism.home_pose();
    let mut index = 0u64;
    g.bench_function(name, |b| {
        b.iter_batched(
            || {
                index += 1;
                (
                    streams::actuation_rng(1, index),
                    streams::sensing_rng(1, index),
                )
            },
            |(mut rng, mut sensing)| {
                let input = TrialInput::new(&loc.mechanism, &home, black_box(&DESIRED))?;
                Ok::<_, losloc::localization::PoseError>(loc.trial(
                    &input,
                    &mut rng,
                    &mut sensing,
                    &mut (),
                ))
            },
            BatchSize::SmallInput,
        )
    });
}

fn trial(c: &mut Criterion) {
    let mut g = c.benchmark_group("trial");
    bench_trial(&mut g, "table1_with_noise", &Localizer::paper());
    // The same trial (poses, streams, loop) on the default 6-UPS hexapod (docs/mechanisms.md).
    let hex = Localizer {
        mechanism: losloc::mechanisms::Mechanism::Hexapod(
            losloc::hexapod::Hexapod::default_geometry(),
        ),
        ..Localizer::paper()
    };
    bench_trial(&mut g, "hexapod_table1_with_noise", &hex);
    g.finish();
}

#[path = "support/floor.rs"]
mod floor_trial;

/// The floor (issue 13): the same noisy Table 1 trial hand-written with fixed-size arrays
/// (`support/floor.rs`; `tests/floor.rs` shows it matches `Localizer::trial`), set up as
/// `trial/table1_with_noise` (fresh streams per index, outside the timing), so
/// `cargo bench --bench core -- trial/` gives library / floor in one run. Beside it the library's
/// trial with its `TrialInput` (two IKs and two admissibility round trips) built outside the
/// timing, as the floor has no such checks: the share of the ratio that is the input's.
fn floor(c: &mut Criterion) {
    let loc = Localizer::paper();
    let home = loc.mechanism.home_pose();
    let fl = floor_trial::Floor::paper();
    let mut g = c.benchmark_group("trial");
    let mut index = 0u64;
    g.bench_function("floor_table1_with_noise", |b| {
        b.iter_batched(
            || {
                index += 1;
                streams::actuation_rng(1, index)
            },
            |mut rng| fl.trial(&home.0, black_box(&DESIRED.0), &mut rng),
            BatchSize::SmallInput,
        )
    });
    let input = TrialInput::new(&loc.mechanism, &home, &DESIRED).unwrap();
    let mut index = 0u64;
    g.bench_function("table1_with_noise_input_outside", |b| {
        b.iter_batched(
            || {
                index += 1;
                (
                    streams::actuation_rng(1, index),
                    streams::sensing_rng(1, index),
                )
            },
            |(mut rng, mut sensing)| loc.trial(black_box(&input), &mut rng, &mut sensing, &mut ()),
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

/// The sensing extensions: the maximum-likelihood estimator and the Cramér-Rao bound on noisy
/// readings (0.1 um), with the paper's four rays and a ring of 12.
fn sensing(c: &mut Criterion) {
    use losloc::fisher;
    use losloc::sensing::{SensorNoise, Targets};
    let mut g = c.benchmark_group("sensing");
    for (label, targets) in [
        ("4", Targets::PAPER),
        ("ring12", Targets::ring(12, 6.0).unwrap()),
    ] {
        let mut loc = Localizer::paper();
        loc.sensing.targets = targets;
        loc.sensing.noise = SensorNoise {
            psd_sigma_mm: 1e-4,
            ..SensorNoise::EXACT
        };
        let m = loc.mechanism;
        let aim = loc.sensing.aim(&m.world_from_psd(&DESIRED.to_isometry()));
        let psd = m.world_from_psd(&DESIRED.to_isometry());
        let r = loc
            .sensing
            .read_noisy(&aim, &psd, &mut streams::sensing_rng(1, 0))
            .unwrap();
        let cfg = EstimatorConfig {
            noise_mm: 1e-4,
            ..EstimatorConfig::default()
        };
        let noise = loc.sensing.noise;
        g.bench_function(format!("ml_{label}"), |b| {
            b.iter(|| {
                let ml = Estimator {
                    method: Method::Ml,
                    config: cfg,
                    noise,
                    platform_from_psd: m.platform_from_psd(),
                };
                ml.estimate(
                    black_box(&aim),
                    black_box(&r),
                    &mut EstimatorWarm::default(),
                )
            })
        });
        // The paper's estimate of the same readings, which `ml` starts from: the fit's own share
        // is the difference.
        g.bench_function(format!("paper_{label}"), |b| {
            b.iter(|| {
                let paper = Estimator {
                    method: Method::Paper,
                    config: cfg,
                    noise,
                    platform_from_psd: m.platform_from_psd(),
                };
                paper.estimate(
                    black_box(&aim),
                    black_box(&r),
                    &mut EstimatorWarm::default(),
                )
            })
        });
        g.bench_function(format!("crlb_{label}"), |b| {
            b.iter(|| fisher::crlb(black_box(&aim), &noise, black_box(&DESIRED), &psd))
        });
    }
    g.finish();
}

/// Adding values to a quantile sketch (1,024 values spanning nine decades per iteration, into a
/// sketch whose range is already covered), against the platform's `f64::ln` of the same values as
/// the reference measured in the same run.
fn stats(c: &mut Criterion) {
    use losloc::stats::LogSketch;
    let values: Vec<f64> = (0..1024)
        .map(|i| {
            1e-6 * 10f64.powf(9.0 * f64::from(i) / 1024.0) * if i % 3 == 0 { -1.0 } else { 1.0 }
        })
        .collect();
    let mut g = c.benchmark_group("stats");
    g.throughput(criterion::Throughput::Elements(values.len() as u64));
    let mut sketch = LogSketch::new();
    values.iter().for_each(|&v| sketch.add(v));
    g.bench_function("sketch_add_1024", |b| {
        b.iter(|| {
            for &v in black_box(&values) {
                sketch.add(v);
            }
        })
    });
    g.bench_function("reference_ln_1024", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for &v in black_box(&values) {
                acc += v.abs().ln();
            }
            acc
        })
    });
    g.finish();
}

/// The sampler's admissibility on 1,024 seeded draws of the default start box (about 30% rejected
/// by the joint limits before any FK): the criterion as first written (cold FK to a pose, then the
/// round trip) against `sampling::admissible` (the same Newton, the pose skipped when the root is
/// provably at the IK's angles). The two decide every draw alike (tests/admissibility.rs).
fn admissibility(c: &mut Criterion) {
    use losloc::experiment::sampling::{self, PoseBox};
    use losloc::pprs::Pprs;
    let m = Pprs::paper();
    let home = m.home_pose();
    let bx = PoseBox {
        half_width_mm: 20.0,
        half_width_deg: 15.0,
    };
    let mut rng = streams::pose_rng(1, 0);
    let draws: Vec<Pose> = (0..1024)
        .map(|_| sampling::draw(&mut rng, &home, &bx))
        .collect();
    let mut g = c.benchmark_group("kinematics");
    g.throughput(criterion::Throughput::Elements(draws.len() as u64));
    g.bench_function("admissible_old", |b| {
        b.iter(|| {
            black_box(&draws)
                .iter()
                .filter(|p| losloc::pprs::admissible_cold_fk(&m, p, 0.5))
                .count()
        })
    });
    g.bench_function("admissible_new", |b| {
        b.iter(|| {
            black_box(&draws)
                .iter()
                .filter(|p| m.admissible(p, 0.5))
                .count()
        })
    });
    g.finish();
}

/// The 6-UPS hexapod (docs/mechanisms.md) on 256 seeded admissible poses of the desired box
/// +-(15 mm, 10 deg) (margin 0.5 mm), per pose: closed-form IK, FK warm-started from a pose up to
/// (0.2 mm, 0.1 deg) away (a correction step) without factors (`fk_warm`) and on the factors
/// carried from the solve before it (`fk_warm_carried`, as the correction loop's warm state
/// does), FK cold from home. Inputs and warm states are built outside the timing.
fn hexapod(c: &mut Criterion) {
    use losloc::experiment::sampling::{self, PoseBox};
    use losloc::hexapod::{HexWarm, Hexapod};
    let h = Hexapod::default_geometry();
    let home = h.home_pose();
    let desired_box = PoseBox {
        half_width_mm: 15.0,
        half_width_deg: 10.0,
    };
    let step = PoseBox {
        half_width_mm: 0.2,
        half_width_deg: 0.1,
    };
    let mut rng = streams::pose_rng(1, 0);
    let mut cases = Vec::new();
    while cases.len() < 256 {
        let p = sampling::draw(&mut rng, &home, &desired_box);
        if h.admissible(&p, 0.5) {
            let q = h.inverse(&p).unwrap();
            cases.push((p, q, sampling::draw(&mut rng, &p, &step)));
        }
    }
    // The pose each case's solve above lands on, with its factors, and the joints of the next
    // correction step from there.
    let carried: Vec<(HexWarm, [f64; 6])> = cases
        .iter()
        .map(|(p, q, warm)| {
            let mut state = HexWarm::at(*warm);
            h.forward_warm(q, &mut state).unwrap();
            let next = (0..)
                .map(|_| sampling::draw(&mut rng, p, &step))
                .find(|n| h.admissible(n, 0.5))
                .unwrap();
            (state, h.inverse(&next).unwrap())
        })
        .collect();
    let mut g = c.benchmark_group("hexapod");
    g.throughput(criterion::Throughput::Elements(cases.len() as u64));
    g.bench_function("ik", |b| {
        b.iter(|| {
            for (p, _, _) in black_box(&cases) {
                black_box(h.inverse(p)).ok();
            }
        })
    });
    g.bench_function("fk_warm", |b| {
        b.iter(|| {
            for (_, q, warm) in black_box(&cases) {
                black_box(h.forward(q, warm)).ok();
            }
        })
    });
    g.bench_function("fk_warm_carried", |b| {
        b.iter(|| {
            for (state, q) in black_box(&carried) {
                let mut state = *state;
                black_box(h.forward_warm(q, &mut state)).ok();
            }
        })
    });
    g.bench_function("fk_cold", |b| {
        b.iter(|| {
            for (_, q, _) in black_box(&cases) {
                black_box(h.forward_cold(q)).ok();
            }
        })
    });
    g.finish();
}

criterion_group!(
    benches,
    kinematics,
    estimator,
    solve3,
    trial,
    floor,
    sensing,
    stats,
    admissibility,
    hexapod
);
criterion_main!(benches);
