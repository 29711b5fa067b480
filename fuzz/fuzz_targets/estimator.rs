//! The estimator on arbitrary finite readings and desired poses: a pose (finite) or a typed
//! failure, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use losloc::estimation::{Estimator, EstimatorConfig, EstimatorWarm, Method};
use losloc::kinematics::Pprs;
use losloc::sensing::{Sensing, SensorNoise};
use losloc::Pose;

fuzz_target!(|data: &[u8]| {
    if data.len() < 8 * 14 + 1 {
        return;
    }
    let f: Vec<f64> = data.chunks_exact(8).take(14).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect();
    if !f.iter().all(|v| v.is_finite()) {
        return;
    }
    let m = Pprs::paper();
    let desired = Pose::new(f[0] % 40.0, 300.0 + f[1] % 40.0, f[2] % 40.0, f[3] % 40.0, f[4] % 40.0, f[5] % 40.0);
    let aim = Sensing::default().aim(&m.world_from_psd(&desired.to_isometry()));
    let readings = losloc::sensing::Readings::from_slice(&[[f[6], f[7]], [f[8], f[9]], [f[10], f[11]], [f[12], f[13]]]).unwrap();
    let cfg = EstimatorConfig { exhaustive: data[8 * 14] & 1 == 1, ..EstimatorConfig::default() };
    let paper = Estimator { method: Method::Paper, config: cfg, noise: SensorNoise::EXACT, platform_from_psd: m.platform_from_psd };
    if let Ok(e) = paper.estimate(&aim, &readings, &mut EstimatorWarm::default()).result {
        assert!(e.pose.is_finite());
    }
    // Every estimator, the maximum-likelihood fit included, with a noise model, on one warm start.
    let noise = SensorNoise { psd_sigma_mm: 1e-3 * f64::from(data[8 * 14] >> 1), ..SensorNoise::EXACT };
    let cfg = EstimatorConfig { noise_mm: noise.psd_sigma_mm, ..cfg };
    let mut warm = EstimatorWarm::default();
    for method in Method::ALL {
        let est = Estimator { method, config: cfg, noise, platform_from_psd: m.platform_from_psd };
        for e in est.estimate(&aim, &readings, &mut warm).by_method().iter().flatten().flatten() {
            assert!(e.pose.is_finite());
        }
    }
});
