use losloc::estimation::Method;
use losloc::sensing::{SensorNoise, Targets};
use losloc::summary::Accumulator;
use losloc::{streams, Localizer, Pose};
use rand::RngExt;

#[test]
fn explore() {
    for sigma_um in [0.0, 0.001, 0.01, 0.1, 1.0] {
        for method in [Method::Paper, Method::Ml] {
            for h in [4.0, 8.0] {
                let mut loc = Localizer::paper();
                loc.sensing.targets = Targets::square(h);
                loc.sensing.noise = SensorNoise {
                    psd_sigma_mm: sigma_um * 1e-3,
                    ..SensorNoise::EXACT
                };
                loc.method = method;
                let mut acc = Accumulator::default();
                let t0 = std::time::Instant::now();
                for i in 0..300u64 {
                    let mut pr = streams::pose_rng(5, i);
                    let desired = Pose::new(
                        pr.random_range(-10.0..10.0),
                        300.0 + pr.random_range(-10.0..10.0),
                        pr.random_range(-10.0..10.0),
                        pr.random_range(-8.0..8.0),
                        pr.random_range(-8.0..8.0),
                        pr.random_range(-8.0..8.0),
                    );
                    let start = loc.mechanism.home_pose();
                    let mut rng = streams::noise_rng(5, i);
                    let mut s = streams::sensing_rng(5, i);
                    if let Ok(r) = loc.run_streams_split(
                        &start,
                        &desired,
                        None,
                        &mut rng,
                        &mut s,
                        &mut acc.observer(),
                    ) {
                        acc.record(&r);
                    }
                }
                let el = t0.elapsed().as_secs_f64();
                let sum = losloc::summary::Summary::build(
                    (),
                    losloc::summary::TrialRange { start: 0, end: 300 },
                    acc,
                    true,
                );
                let sens = sum.sensing.as_ref().map(|s| {
                    s.estimators
                        .iter()
                        .map(|(k, e)| {
                            format!(
                                "{k}: fail {} mirror {} eff_g {:?}",
                                e.failed, e.mirror_picks, e.efficiency["gamma_deg"]
                            )
                        })
                        .collect::<Vec<_>>()
                        .join("; ")
                });
                eprintln!("sigma {sigma_um} {} h {h}: outcomes {:?} mean it {:?} details {:?} {:.1} us/trial | {:?}", method.name(), sum.outcomes, sum.iterations.mean, sum.outcome_details, el / 300.0 * 1e6, sens);
            }
        }
    }
}
