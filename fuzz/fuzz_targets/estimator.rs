//! The estimator on arbitrary finite readings and desired poses: a pose (finite) or a typed
//! failure, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use losloc::estimation::{estimate, EstimatorConfig};
use losloc::kinematics::Mechanism;
use losloc::sensing::Sensing;
use losloc::Pose;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 * 14 + 1 {
        return;
    }
    let f: Vec<f64> = data.chunks_exact(8).take(14).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    if !f.iter().all(|v| v.is_finite()) {
        return;
    }
    let m = Mechanism::paper();
    let desired = Pose::new(f[0] % 40.0, 300.0 + f[1] % 40.0, f[2] % 40.0, f[3] % 40.0, f[4] % 40.0, f[5] % 40.0);
    let aim = Sensing::default().aim(&m.world_from_psd(&desired.to_isometry()));
    let readings = losloc::sensing::Readings::from_slice(&[[f[6], f[7]], [f[8], f[9]], [f[10], f[11]], [f[12], f[13]]]).unwrap();
    let cfg = EstimatorConfig { exhaustive: data[8 * 14] & 1 == 1, ..EstimatorConfig::default() };
    if let Ok(e) = estimate(&aim, &readings, &m.platform_from_psd, &cfg) {
        assert!(e.pose.is_finite());
    }
    // Every estimator, the maximum-likelihood fit included, with a noise model.
    let noise = losloc::sensing::SensorNoise {
        psd_sigma_mm: 1e-3 * f64::from(data[8 * 14] >> 1),
        ..losloc::sensing::SensorNoise::EXACT
    };
    let cfg = EstimatorConfig { noise_mm: noise.psd_sigma_mm, ..cfg };
    let all = losloc::estimation::estimate_all(
        &aim,
        &readings,
        &m.platform_from_psd,
        &cfg,
        &noise,
        &mut losloc::estimation::EstimatorCache::default(),
    );
    for e in all.iter().flatten() {
        assert!(e.pose.is_finite());
    }
});
