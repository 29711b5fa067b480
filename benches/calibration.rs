//! Criterion bench of one calibration (`docs/calibration.md`): the hexapod of
//! `experiments/hexapod-campaign.toml`, trial 0's machine measured at 48 random poses of 4 rays,
//! every group fitted (58 parameters), as `losloc calibrate` fits it. Beside it, in the same run,
//! the references its figure is given against: one evaluation of the residuals, and the
//! Jacobian at the start in closed form and by central differences. Results and commands:
//! BENCHMARKS.md ("Calibration").

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use losloc::calibration::campaign::{campaign, Design};
use losloc::calibration::model::{commanded_direction, PoseRays, Problem, Ray};
use losloc::calibration::readings::{self, RayReading};
use losloc::calibration::{calibrate, params, Group, Options, Start};
use losloc::experiment::sampling::PoseBox;
use losloc::experiment::spec::PoseSource;
use losloc::experiment::streams::TrialRng;
use losloc::experiment::ExperimentSpec;
use losloc::mechanisms::Mechanism;

const EXPERIMENT: &str = include_str!("../experiments/hexapod-campaign.toml");
const POSES: usize = 48;

/// The campaign's rows as the file gives them back, with their lines.
fn rows(spec: &ExperimentSpec) -> Vec<(usize, RayReading)> {
    let PoseSource::Random(r) = &spec.poses else {
        panic!("the experiment draws its poses")
    };
    let design = Design {
        home: spec.home_pose(),
        pose_box: PoseBox {
            half_width_mm: r.desired_half_width_mm,
            half_width_deg: r.desired_half_width_deg,
        },
        margin_mm: r.joint_margin_mm,
        max_draws: r.max_draws,
        seed: spec.seed,
        index: 0,
        poses: POSES,
        d_optimal: false,
    };
    let c = campaign(&spec.localizer(), &design).expect("a campaign");
    readings::parse_with_lines(&readings::write(&c.rows, &[])).expect("its rows")
}

/// The rows of each pose, as the calibration groups them (every row has its sigma).
fn poses(rows: &[(usize, RayReading)]) -> Vec<PoseRays> {
    let mut out: Vec<PoseRays> = Vec::new();
    for (_, r) in rows {
        if out.last().is_none_or(|p| p.pose != r.pose) {
            out.push(PoseRays {
                pose: r.pose,
                q_mm: r.q_mm,
                rays: Vec::new(),
            });
        }
        if let Some(p) = out.last_mut() {
            p.rays.push(Ray {
                commanded: commanded_direction(r.steering_rad),
                read_mm: r.xz_mm,
                sigma_mm: r.sigma_mm.unwrap_or(1e-6),
            });
        }
    }
    out
}

fn calibration(c: &mut Criterion) {
    let spec = ExperimentSpec::from_toml_str(EXPERIMENT, "hexapod-campaign").expect("the spec");
    let rows = rows(&spec);
    let loc = spec.localizer();
    let noise = loc.sensing.noise;
    let start = Start::<Mechanism> {
        model: &loc.mechanism,
        values: loc
            .as_built
            .values::<_, TrialRng>(&loc.mechanism, loc.actuation.eta, None),
        tolerances: loc.as_built.tolerances,
    };
    let opts = Options {
        groups: Group::ALL.to_vec(),
        holdout: 0,
        sensor_sigma_mm: (!noise.is_exact())
            .then(|| noise.reading_sigma_mm(spec.mechanism.source_distance_mm())),
    };
    let params = params::parameters(start.model, &start.values, &start.tolerances, &opts.groups);
    let poses = poses(&rows);
    let problem = Problem {
        model: start.model,
        base: start.values,
        params: &params,
        poses: &poses,
    };
    let theta0 = params::get_all(&params, &start.values);
    let mut g = c.benchmark_group("calibration");
    g.sample_size(20);
    g.bench_function("hexapod_48x4_every_group", |b| {
        b.iter(|| calibrate(black_box(&start), black_box(&rows), &opts))
    });
    g.bench_function("residuals", |b| {
        b.iter(|| problem.residuals(black_box(&theta0)))
    });
    g.bench_function("jacobian", |b| {
        b.iter(|| problem.jacobian(black_box(&theta0)))
    });
    g.bench_function("central_jacobian", |b| {
        b.iter(|| problem.central_jacobian(black_box(&theta0)))
    });
    g.finish();
}

criterion_group!(benches, calibration);
criterion_main!(benches);
