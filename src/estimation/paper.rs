//! The paper's recipe (Section III.B, Eq. 2-11): the ray lengths from the two cosine-law systems
//! of Eq. 6 (rays 1-3) and Eq. 7 (rays 1, 3, 4), solved by Newton and paired by their shared rays,
//! the repairs of a failed or ambiguous system, the joint solve, and the finish through Eq. 9
//! (`eq9.rs`) to the platform pose; the polish on exact readings.

use super::eq9::*;
use super::*;

pub(super) const NEWTON_MAX_ITERATIONS: usize = 40;
pub(super) const NEWTON_STEP_TOL_MM: f64 = 1e-11;

/// The rays of each triangle, in the order `(a, b, c)`; equations on pairs (a,b), (b,c), (a,c).
pub(super) const TRIANGLES: [(System, [usize; 3]); 2] =
    [(System::Eq6, [0, 1, 2]), (System::Eq7, [0, 2, 3])];

/// Squared chord `|u_i - u_j|^2` and squared hit distance `e_ij^2` for one triangle's pairs.
pub(super) struct Triangle {
    rays: [usize; 3],
    chord_sq: [f64; 3],
    e_sq: [f64; 3],
}

pub(super) const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (0, 2)];

impl Triangle {
    pub(super) fn new(rays: [usize; 3], aim: &Quad, r: &QuadReadings) -> Triangle {
        let mut chord_sq = [0.0; 3];
        let mut e_sq = [0.0; 3];
        for (k, &(i, j)) in PAIRS.iter().enumerate() {
            let (a, b) = (rays[i], rays[j]);
            chord_sq[k] = (aim.directions[a] - aim.directions[b]).norm_sq();
            e_sq[k] = (r[a][0] - r[b][0]).powi(2) + (r[a][1] - r[b][1]).powi(2);
            // Eq. 3
        }
        Triangle {
            rays,
            chord_sq,
            e_sq,
        }
    }

    /// Residuals and row-major Jacobian of the cancellation-free cosine law at `d`.
    pub(super) fn eval(&self, d: &[f64; 3]) -> ([f64; 3], [[f64; 3]; 3]) {
        cosine_law::eval(&self.chord_sq, &self.e_sq, d)
    }

    /// Newton from `start` and the Jacobian factors `lu` of an earlier solve (`None`: cold),
    /// which it updates; a root with every length positive.
    pub(super) fn solve(
        &self,
        system: System,
        start: [f64; 3],
        lu: &mut Option<linalg::Lu3>,
    ) -> Result<[f64; 3], EstimationError> {
        let eval = |d: &[f64; 3]| self.eval(d);
        match linalg::newton3(
            start,
            eval,
            self.residual_floor(),
            NEWTON_STEP_TOL_MM,
            NEWTON_MAX_ITERATIONS,
            lu,
        ) {
            Ok(root) => admissible(system, root.x),
            Err(linalg::NewtonFailure::Singular { .. }) => {
                Err(EstimationError::SingularSystem { system })
            }
            Err(linalg::NewtonFailure::NotConverged { residual, .. }) => {
                Err(EstimationError::NotConverged { system, residual })
            }
        }
    }

    /// Rounding level of the residuals (mm^2): below it Newton cannot improve the root.
    pub(super) fn residual_floor(&self) -> f64 {
        residual_floor(&self.e_sq)
    }

    /// A start for the other (mirror) root: the plane through the root's hits, reflected about
    /// the triangle's mean ray, intersected with the rays.
    pub(super) fn mirror_start(&self, aim: &Quad, root: &[f64; 3]) -> [f64; 3] {
        let u = self.rays.map(|r| aim.directions[r]);
        let p = [0, 1, 2].map(|k| u[k] * root[k]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalized();
        let m = (u[0] + u[1] + u[2]).normalized();
        let n2 = m * (2.0 * n.dot(m)) - n;
        let g = (p[0] + p[1] + p[2]) * (1.0 / 3.0);
        let along = n2.dot(g);
        u.map(|uk| along / n2.dot(uk))
    }
}

/// The paper's recipe (Eq. 2-11) with its repairs, from the warm start `warm`.
pub(super) fn paper(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    warm: &mut EstimatorWarm,
) -> Result<Estimate, EstimationError> {
    if !usable(aim, readings) {
        return Err(EstimationError::NonFinite);
    }
    let (quad, quad_readings) = Quad::of(aim, readings);
    let recipe = ray_lengths(&quad, &quad_readings, cfg, warm)
        .and_then(|(d, m)| finish(aim, &quad, readings, platform_from_psd, cfg, d, m));
    let repaired = || repair(aim, &quad, &quad_readings, readings, platform_from_psd, cfg);
    // Each estimate comes with its reading residual (`finish` computed it on its frame).
    let found = match recipe {
        Err(e) if e.is_repairable() => repaired().ok_or(e),
        // Exact readings reproduced only loosely: a root polished where two roots nearly merge.
        Ok((e, loose)) if cfg.noise_mm == 0.0 && loose > LOOSE_EXACT_RESIDUAL_MM => {
            match repaired() {
                Some((r, tight)) if tight < loose => Ok((r, tight)),
                _ => Ok((e, loose)),
            }
        }
        done => done,
    };
    found.map(|(e, residual_mm)| {
        if cfg.noise_mm == 0.0
            && (faces_the_source(aim, &e.world_from_psd) || residual_mm > POLISH_RESIDUAL_MM)
        {
            polished(aim, readings, platform_from_psd, e)
        } else {
            e
        }
    })
}

/// With exact readings, an estimate whose PSD normal lies within this angle (rad, 3 deg) of the
/// mean ray is polished on the readings ([`polished`]).
///
/// Facing the source, the PSD's tilt hardly changes the ray lengths (a tilt `t` changes them by
/// about `t` times the target spacing times the angle off face-on), and a triangle's true root and
/// its mirror merge: the cosine-law roots carry the readings' rounding into the tilt amplified,
/// up to 1.6e-8 deg about 1 deg from face-on (the committed `proptest-regressions/` cases) while
/// the estimate still reproduces every reading to 4e-11 mm. Random poses face the source this
/// closely in about 3% of the estimates (`tests/exact_readings.rs`, default targets), so the
/// polish costs little on average. Under noise the recipe's estimate is returned unchanged.
pub(crate) const FACE_ON_POLISH_RAD: f64 = 3.0 * std::f64::consts::PI / 180.0;

/// With exact readings, an estimate that misses a reading by more than this (mm, about 30 times
/// the rounding of a reading) is polished on the readings too: a target triangle nearly collinear
/// makes Eq. 9 carry a root's rounding into the angles (1.4e-8 deg with a random four-point
/// list). Fewer than 1 in 10^4 estimates with the default targets.
pub(super) const POLISH_RESIDUAL_MM: f64 = 1e-12;

/// Whether the PSD normal of `world_from_psd` is within [`FACE_ON_POLISH_RAD`] of the mean ray.
pub(super) fn faces_the_source(aim: &Aim, world_from_psd: &Isometry) -> bool {
    let n = world_from_psd.rot.column(1);
    let m = aim.mean_direction();
    n.dot(m).abs() >= FACE_ON_POLISH_RAD.cos() * n.norm() * m.norm()
}

/// An estimate from exact readings refined by Gauss-Newton on the readings themselves
/// ([`ml::polish`]), kept when it reproduces them more closely (the pose the readings determine,
/// to their rounding level); otherwise `e` unchanged. The ray lengths stay the cosine law's.
pub(super) fn polished(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    e: Estimate,
) -> Estimate {
    let Some(p) = ml::polish(aim, readings, &e.world_from_psd) else {
        return e;
    };
    if !(reading_residual(aim, readings, &p) < reading_residual(aim, readings, &e.world_from_psd)) {
        return e;
    }
    let world_from_platform = p.compose(&platform_from_psd.inverse());
    let pose = Pose::from_isometry(&world_from_platform);
    if !pose.is_finite() {
        return e;
    }
    Estimate {
        pose,
        world_from_psd: p,
        world_from_platform,
        ..e
    }
}

/// The paper's estimate by its recipe alone, without the complete-root repair of a failure: kept
/// for the bench that prices the repair (`benches/core.rs`); not part of the API.
#[doc(hidden)]
pub fn estimate_without_repair(
    aim: &Aim,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
) -> Result<Estimate, EstimationError> {
    if !usable(aim, readings) {
        return Err(EstimationError::NonFinite);
    }
    let (quad, quad_readings) = Quad::of(aim, readings);
    let (d, m) = ray_lengths(&quad, &quad_readings, cfg, &mut EstimatorWarm::default())?;
    finish(aim, &quad, readings, platform_from_psd, cfg, d, m).map(|(e, _)| e)
}

/// With exact readings an estimate that misses a reading by more than this (mm) is checked against
/// the complete root set (a good root reproduces them to about 1e-12 mm).
pub(super) const LOOSE_EXACT_RESIDUAL_MM: f64 = 1e-10;

/// One reading per ray, every reading and direction finite.
pub(super) fn usable(aim: &Aim, readings: &Readings) -> bool {
    readings.len() == aim.len()
        && readings.iter().flatten().all(|v| v.is_finite())
        && aim.directions().iter().all(|u| u.is_finite())
}

/// Eq. 9-11 and Eq. 2 from the ray lengths, checked against every reading; with the largest
/// difference between a reading and its prediction (mm).
pub(super) fn finish(
    aim: &Aim,
    quad: &Quad,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
    lengths_mm: [f64; RAYS],
    mismatch_mm: f64,
) -> Result<(Estimate, f64), EstimationError> {
    let world_from_psd_raw = solve_eq9(aim, quad, &lengths_mm, readings, cfg.eq9)?;
    // Eq. 11, then W_T_Da rebuilt from the Euler angles, then Eq. 2.
    let world_from_psd = Isometry::new(
        world_from_psd_raw.rot.euler_rebuilt(),
        world_from_psd_raw.trans,
    );
    let residual_mm = reading_residual(aim, readings, &world_from_psd);
    if !(residual_mm <= cfg.consistency_tol_mm()) {
        return Err(EstimationError::Inconsistent { residual_mm });
    }
    let world_from_platform = world_from_psd.compose(&platform_from_psd.inverse());
    let pose = Pose::from_isometry(&world_from_platform);
    if !pose.is_finite() {
        return Err(EstimationError::NonFinite);
    }
    let estimate = Estimate {
        pose,
        world_from_psd,
        world_from_platform,
        lengths_mm,
        mismatch_mm,
        fit: None,
    };
    Ok((estimate, residual_mm))
}

/// Whether an estimate picked the planar mirror solution: its PSD normal is closer to the true
/// normal reflected about the mean ray than to the true normal.
pub fn picks_mirror(aim: &Aim, true_psd: &Isometry, estimated_psd: &Isometry) -> bool {
    let m = aim.mean_direction();
    let n = true_psd.rot.column(1);
    let reflected = m * (2.0 * n.dot(m)) - n;
    let e = estimated_psd.rot.column(1);
    e.dot(reflected) > e.dot(n)
}

/// Ray lengths from Eq. 6 and Eq. 7, disambiguated by the shared `(d_1, d_3)`.
pub(super) fn ray_lengths(
    aim: &Quad,
    r: &QuadReadings,
    cfg: &EstimatorConfig,
    warm: &mut EstimatorWarm,
) -> Result<([f64; RAYS], f64), EstimationError> {
    let tri = TRIANGLES.map(|(_, rays)| Triangle::new(rays, aim, r));
    let start = |t: &Triangle| t.rays.map(|k| aim.lengths_mm[k]);
    let a = tri[0].solve(System::Eq6, start(&tri[0]), &mut warm.triangles[0]);
    let b = tri[1].solve(System::Eq7, start(&tri[1]), &mut warm.triangles[1]);
    if let (Ok(a), Ok(b)) = (&a, &b) {
        let m = mismatch(a, b);
        if m <= cfg.share_tol_mm() && !cfg.searches_mirrors() {
            return Ok((combine(a, b), m));
        }
    }
    // Search: each system seeded from the plane of the other's root (a shared root gives the
    // whole PSD plane, hence all four lengths), and in exhaustive mode from its own mirror plane.
    let seeded = |t: &Triangle, sys: System, other: &Root, other_rays: [usize; 3]| match other {
        Ok(o) => t.solve(sys, plane_lengths(aim, other_rays, o, t.rays), &mut None),
        Err(e) => Err(*e),
    };
    let mirrored = |t: &Triangle, sys: System, own: &Root| match own {
        Ok(p) if cfg.searches_mirrors() => t.solve(sys, t.mirror_start(aim, p), &mut None),
        Ok(_) => Err(EstimationError::NonFinite),
        Err(e) => Err(*e),
    };
    let (a_seeded, a_mirror) = (
        seeded(&tri[0], System::Eq6, &b, tri[1].rays),
        mirrored(&tri[0], System::Eq6, &a),
    );
    let (b_seeded, b_mirror) = (
        seeded(&tri[1], System::Eq7, &a, tri[0].rays),
        mirrored(&tri[1], System::Eq7, &b),
    );
    let pairs = Pairs::of(&[a, a_seeded, a_mirror], &[b, b_seeded, b_mirror]);
    pairs.decide(aim, r, cfg)
}

/// The pairs of a root of Eq. 6 and one of Eq. 7: the closest (its four lengths and mismatch),
/// the mismatch of the closest distinct runner-up, and the first failure met.
pub(super) struct Pairs {
    best: Option<([f64; RAYS], f64)>,
    runner_up: f64,
    first_err: Option<EstimationError>,
}

pub(super) type Root = Result<[f64; 3], EstimationError>;

impl Pairs {
    pub(super) fn of(ra: &[Root; 3], rb: &[Root; 3]) -> Pairs {
        let mut out = Pairs {
            best: None,
            runner_up: f64::INFINITY,
            first_err: None,
        };
        for x in ra {
            for y in rb {
                match (x, y) {
                    (Ok(x), Ok(y)) => out.add(x, y),
                    (Err(e), _) | (_, Err(e)) => {
                        out.first_err.get_or_insert(*e);
                    }
                }
            }
        }
        out
    }

    pub(super) fn add(&mut self, x: &[f64; 3], y: &[f64; 3]) {
        let m = mismatch(x, y);
        match self.best {
            Some((bl, bm)) if m >= bm => {
                if !same_root(&bl, &combine(x, y)) {
                    self.runner_up = self.runner_up.min(m);
                }
            }
            Some((bl, bm)) => {
                if !same_root(&bl, &combine(x, y)) {
                    self.runner_up = self.runner_up.min(bm);
                }
                self.best = Some((combine(x, y), m));
            }
            None => self.best = Some((combine(x, y), m)),
        }
    }

    /// The lengths: the closest pair when it shares `(d_1, d_3)` (and is not ambiguous with exact
    /// readings), else the joint system's root.
    pub(super) fn decide(
        self,
        aim: &Quad,
        r: &QuadReadings,
        cfg: &EstimatorConfig,
    ) -> Result<([f64; RAYS], f64), EstimationError> {
        match self.best {
            None => {
                // Neither system gave a usable pair: the joint system from the desired lengths.
                joint_solve(aim, r, aim.lengths_mm, cfg.share_tol_mm())
                    .map(|d| (d, 0.0))
                    .ok_or(self.first_err.unwrap_or(EstimationError::NonFinite))
            }
            Some((start, m)) if m > cfg.share_tol_mm() => [start, aim.lengths_mm]
                .iter()
                .find_map(|s| joint_solve(aim, r, *s, cfg.share_tol_mm()))
                .map(|d| (d, 0.0))
                .ok_or(EstimationError::SystemsDisagree { mismatch_mm: m }),
            Some(_) if cfg.noise_mm == 0.0 && self.runner_up <= cfg.agreement_tol_mm => {
                Err(EstimationError::Ambiguous {
                    mismatch_mm: self.runner_up,
                })
            }
            Some(found) => Ok(found),
        }
    }
}

/// Lengths of rays 1-4 from a root of Eq. 6 and one of Eq. 7.
pub(super) fn combine(a: &[f64; 3], b: &[f64; 3]) -> [f64; RAYS] {
    [a[0], a[1], a[2], b[2]]
}

/// Disagreement of the shared `(d_1, d_3)`: in both triangles d_1 is the first unknown and d_3
/// is `rays[2]` of Eq. 6, `rays[1]` of Eq. 7.
pub(super) fn mismatch(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    (a[0] - b[0]).abs().max((a[2] - b[1]).abs())
}

/// The repair of a failed recipe (issue 16): every root of each system
/// ([`cosine_law::roots`]); the pairs whose shared lengths agree within
/// [`EstimatorConfig::share_tol_mm`] are tried from the closest. Under noise the first whose
/// estimate reproduces the readings wins (as in the recipe, the closest pair); with exact readings
/// the one that reproduces them best (near a pose where two roots of a triangle merge, both can
/// pass the consistency test, microns apart). No ambiguity is reported: a mirror does not
/// reproduce every reading. The estimate and its reading residual (mm); None when no pair passes.
pub(super) fn repair(
    aim: &Aim,
    quad: &Quad,
    qr: &QuadReadings,
    readings: &Readings,
    platform_from_psd: &Isometry,
    cfg: &EstimatorConfig,
) -> Option<(Estimate, f64)> {
    let [ra, rb] = TRIANGLES.map(|(_, rays)| {
        let t = Triangle::new(rays, quad, qr);
        cosine_law::roots(&t.chord_sq, &t.e_sq)
    });
    const MOST: usize = cosine_law::MAX_ROOTS * cosine_law::MAX_ROOTS;
    let mut pairs = [([0.0; RAYS], 0.0); MOST];
    let mut n = 0;
    for a in ra.as_slice() {
        for b in rb.as_slice() {
            let m = mismatch(a, b);
            if m <= cfg.share_tol_mm() {
                pairs[n] = (combine(a, b), m);
                n += 1;
            }
        }
    }
    let pairs = &mut pairs[..n];
    pairs.sort_unstable_by(|x, y| x.1.total_cmp(&y.1));
    let mut found: Option<(Estimate, f64)> = None;
    for &(lengths, m) in pairs.iter() {
        if cfg.noise_mm != 0.0 {
            match finish(aim, quad, readings, platform_from_psd, cfg, lengths, m) {
                Ok(e) => return Some(e),
                Err(_) => continue,
            }
        }
        // Exact readings: also the pair polished on all six pairs of hits, which stay well
        // conditioned where one triangle's two roots merge and its root is accurate to ~1e-8 mm.
        let joint = joint_solve(quad, qr, lengths, cfg.share_tol_mm());
        for lengths in [Some(lengths), joint].into_iter().flatten() {
            let Ok(e) = finish(aim, quad, readings, platform_from_psd, cfg, lengths, m) else {
                continue;
            };
            if found.is_none_or(|(_, best)| e.1 < best) {
                found = Some(e);
            }
        }
    }
    found
}

/// Largest difference (mm) between a reading and the hit predicted by `world_from_psd`.
pub(crate) fn reading_residual(aim: &Aim, readings: &Readings, world_from_psd: &Isometry) -> f64 {
    let n = world_from_psd.rot.column(1);
    let along = n.dot(world_from_psd.trans);
    let mut worst = 0.0f64;
    for (u, r) in aim.directions().iter().zip(readings.iter()) {
        let local = world_from_psd.inverse_transform_point(*u * (along / n.dot(*u)));
        worst = worst
            .max((local.0[0] - r[0]).abs())
            .max((local.0[2] - r[1]).abs());
    }
    worst
}

/// The pairs of Eq. 6 and Eq. 7 together (the shared pair (1, 3) once), and the diagonal (2, 4)
/// that neither uses: without it a mirror configuration can satisfy the other five.
pub(super) const JOINT_PAIRS: [(usize, usize); 6] =
    [(0, 1), (1, 2), (0, 2), (2, 3), (0, 3), (1, 3)];

/// The cosine law over all six pairs of hits (Eq. 6 and Eq. 7 together, plus the diagonal (2, 4)),
/// solved for `(d_1 .. d_4)` by Gauss-Newton (normal equations on faer),
/// from the closest pair the separate solves found. Near a pose where a triangle's two roots
/// merge (the PSD nearly square to that triangle's rays) each system alone is ill-conditioned,
/// and the separate roots can disagree by more than the tolerance although the readings are
/// exact; the joint system is not degenerate there. Accepted only when every pair's implied
/// hit distance matches its reading within `tol_mm`.
pub(super) fn joint_solve(
    aim: &Quad,
    r: &QuadReadings,
    start: [f64; RAYS],
    tol_mm: f64,
) -> Option<[f64; RAYS]> {
    let mut chord_sq = [0.0; 6];
    let mut e = [0.0; 6];
    for (k, &(i, j)) in JOINT_PAIRS.iter().enumerate() {
        chord_sq[k] = (aim.directions[i] - aim.directions[j]).norm_sq();
        e[k] = ((r[i][0] - r[j][0]).powi(2) + (r[i][1] - r[j][1]).powi(2)).sqrt();
    }
    let e_sq = e.map(|v| v * v);
    let floor = residual_floor(&e_sq);
    let mut d = start;
    for _ in 0..NEWTON_MAX_ITERATIONS {
        let mut residual = 0.0f64;
        let mut jtj = [0.0; 16];
        let mut jtg = [0.0; 4];
        for (k, &(i, j)) in JOINT_PAIRS.iter().enumerate() {
            let diff = d[i] - d[j];
            let g = diff * diff + d[i] * d[j] * chord_sq[k] - e_sq[k];
            residual = residual.max(g.abs());
            let mut row = [0.0; 4];
            row[i] = 2.0 * diff + d[j] * chord_sq[k];
            row[j] = -2.0 * diff + d[i] * chord_sq[k];
            for a in 0..4 {
                jtg[a] += row[a] * g;
                for b in 0..4 {
                    jtj[b * 4 + a] += row[a] * row[b];
                }
            }
        }
        if residual <= floor {
            break;
        }
        linalg::solve_in_place(&mut jtj, 4, &mut jtg, 1).ok()?;
        let mut size = 0.0f64;
        for k in 0..4 {
            d[k] -= jtg[k];
            size = size.max(jtg[k].abs());
        }
        if !size.is_finite() {
            return None;
        }
        if size <= NEWTON_STEP_TOL_MM {
            break;
        }
    }
    // Accepted when every pair's implied hit distance matches its reading (also after the
    // iteration limit: near-degenerate poses stall at the rounding level without meeting the
    // step test).
    let consistent = JOINT_PAIRS.iter().enumerate().all(|(k, &(i, j))| {
        let diff = d[i] - d[j];
        let implied = (diff * diff + d[i] * d[j] * chord_sq[k]).max(0.0).sqrt();
        (implied - e[k]).abs() <= tol_mm
    });
    (consistent && d.iter().all(|&v| v > 0.0)).then_some(d)
}

/// Rounding level (mm^2) of cosine-law residuals whose right-hand sides are `e_sq`.
pub(super) fn residual_floor(e_sq: &[f64]) -> f64 {
    8.0 * f64::EPSILON * e_sq.iter().fold(1.0f64, |m, v| m.max(*v))
}

/// A converged root, if every length is positive.
pub(super) fn admissible(system: System, d: [f64; 3]) -> Result<[f64; 3], EstimationError> {
    if d.iter().all(|&v| v > 0.0) {
        Ok(d)
    } else {
        Err(EstimationError::NoAdmissibleRoot { system })
    }
}

/// Lengths along `want` rays to the plane through the hits `root` of rays `rays`.
pub(super) fn plane_lengths(
    aim: &Quad,
    rays: [usize; 3],
    root: &[f64; 3],
    want: [usize; 3],
) -> [f64; 3] {
    let p = [0, 1, 2].map(|k| aim.directions[rays[k]] * root[k]);
    let n = (p[1] - p[0]).cross(p[2] - p[0]);
    let along = n.dot(p[0]);
    want.map(|r| along / n.dot(aim.directions[r]))
}

/// True when two length vectors are the same root (within 1e-7 mm per ray).
pub(super) fn same_root(a: &[f64; RAYS], b: &[f64; RAYS]) -> bool {
    a.iter().zip(b).all(|(x, y)| (x - y).abs() <= 1e-7)
}
