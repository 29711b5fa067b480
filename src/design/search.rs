//! The search: argmin's Nelder-Mead over `p`, the targets being `a sin(p)` (so every `p` is a
//! layout inside the square `|x_L|, |z_L| <= a`), from several starts, the best polished by a
//! restart; then rounded to steps of `1 / TARGETS_PER_MM` mm and ordered counter-clockwise around the layout's
//! centroid from 225 deg, as `Targets::ring` orders its points (so that the paper estimator's four
//! rays span the layout).
//!
//! Starts, in order, up to `starts`: the experiment's own layout (when it has `N` points, clamped
//! into the square), a ring of `N` points of radius `0.7 a`, then layouts uniform in the square
//! from the ChaCha8 stream `u64::MAX` of the design seed's key (`crate::experiment::streams::key`;
//! a stream no trial uses). Nelder-Mead starts from a simplex of steps of 0.25 on each parameter
//! and stops when its costs' standard deviation is below `1e-10` of the start's cost or after
//! `max_iterations`. The result is never worse than the experiment's own layout when that lies in
//! the square: if rounding made it so, the own layout is returned.

use argmin::core::{CostFunction, Error, Executor, State};
use argmin::solver::neldermead::NelderMead;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::{DesignError, DesignSettings, Problem, StartReport, TARGETS_PER_MM as PER_MM};
use crate::experiment::streams;
use crate::sensing::Targets;

/// A layout's parameters as argmin's cost function.
struct Cost<'a> {
    problem: &'a Problem,
    half_mm: f64,
}

impl Cost<'_> {
    fn targets(&self, p: &[f64]) -> Targets {
        let pts: Vec<[f64; 2]> = p
            .chunks_exact(2)
            .map(|c| [self.half_mm * c[0].sin(), self.half_mm * c[1].sin()])
            .collect();
        Targets::new(&pts).expect("rays validated")
    }
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, p: &Self::Param) -> Result<f64, Error> {
        Ok(self.problem.evaluate(&self.targets(p)).cost)
    }
}

/// The parameters of a layout inside the square.
fn params_of(t: &Targets, half_mm: f64) -> Vec<f64> {
    t.as_slice()
        .iter()
        .flat_map(|xz| xz.map(|v| (v / half_mm).clamp(-1.0, 1.0).asin()))
        .collect()
}

/// One Nelder-Mead run from `p0`: its best parameters and how it ended.
fn run(
    cost: &Cost<'_>,
    p0: Vec<f64>,
    step: f64,
    settings: &DesignSettings,
    kind: &'static str,
) -> Result<(Vec<f64>, StartReport), DesignError> {
    let fail = |e: Error| DesignError::Search(e.to_string());
    let c0 = cost.cost(&p0).map_err(fail)?;
    let mut simplex = vec![p0.clone()];
    for i in 0..p0.len() {
        let mut v = p0.clone();
        v[i] += if v[i] > 0.0 { -step } else { step };
        simplex.push(v);
    }
    let tol = (1e-10 * c0.abs()).max(1e-300);
    let solver = NelderMead::new(simplex)
        .with_sd_tolerance(tol)
        .map_err(fail)?;
    let res = Executor::new(
        Cost {
            problem: cost.problem,
            half_mm: cost.half_mm,
        },
        solver,
    )
    .configure(|s| s.max_iters(settings.max_iterations))
    .timer(false)
    .run()
    .map_err(fail)?;
    let state = res.state();
    let best = state.get_best_param().cloned().unwrap_or(p0);
    let report = StartReport {
        kind,
        cost: state.get_best_cost(),
        iterations: state.get_iter(),
        stopped: state
            .get_termination_reason()
            .map_or_else(|| "unknown".to_string(), |r| r.text().to_string()),
    };
    Ok((best, report))
}

/// The starts' parameters (see the module's text).
fn starts(own: &Targets, half_mm: f64, settings: &DesignSettings) -> Vec<(&'static str, Vec<f64>)> {
    let n = settings.rays;
    let mut out = Vec::new();
    if own.len() == n {
        out.push(("own", params_of(own, half_mm)));
    }
    if let Ok(ring) = Targets::ring(n, 0.7 * half_mm) {
        out.push(("ring", params_of(&ring, half_mm)));
    }
    let mut rng = ChaCha8Rng::from_seed(streams::key(settings.seed));
    rng.set_stream(u64::MAX);
    let half_pi = std::f64::consts::FRAC_PI_2;
    while out.len() < settings.starts {
        let p = (0..2 * n)
            .map(|_| rng.random_range(-half_pi..=half_pi))
            .collect();
        out.push(("random", p));
    }
    out.truncate(settings.starts);
    out
}

/// `t` rounded to steps of `1 / TARGETS_PER_MM` mm within `[-half, half]`, ordered counter-clockwise around
/// its centroid from 225 deg, then arranged for the paper's estimator ([`for_paper_rays`]).
pub(crate) fn finish(t: &Targets, half_mm: f64) -> Targets {
    let mut pts: Vec<[f64; 2]> = t
        .as_slice()
        .iter()
        .map(|xz| {
            xz.map(|v| (v * PER_MM).round() / PER_MM)
                .map(|v| v.clamp(-half_mm, half_mm))
        })
        .collect();
    let n = pts.len() as f64;
    let c = pts
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let key = |p: &[f64; 2]| {
        let a = (p[1] - c[1]).atan2(p[0] - c[0]).to_degrees() - 225.0;
        a.rem_euclid(360.0)
    };
    pts.sort_by(|p, q| {
        key(p)
            .total_cmp(&key(q))
            .then(p[0].total_cmp(&q[0]))
            .then(p[1].total_cmp(&q[1]))
    });
    let pts = for_paper_rays(&pts);
    Targets::new(&pts).expect("as many points")
}

/// `pts` (in angle order) arranged so that the paper estimator's four rays
/// ([`Targets::paper_rays`]) are four of its distinct points spread around the layout, the others
/// after them in angle order: an optimal layout repeats points (two rays at each corner), and
/// rays at one point would make the estimator's triangles degenerate. With three distinct points
/// rays 2 and 4 share a point that repeats; with fewer the order is kept (the experiment's validation
/// then refuses the layout).
pub(crate) fn for_paper_rays(pts: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut unique: Vec<[f64; 2]> = Vec::new();
    for p in pts {
        if !unique.contains(p) {
            unique.push(*p);
        }
    }
    let quad: [[f64; 2]; 4] = match unique.len() {
        0..=2 => return pts.to_vec(),
        3 => {
            // Rays 2 and 4 at a point that repeats, rays 1 and 3 at the other two.
            let count = |q: &[f64; 2]| pts.iter().filter(|p| *p == q).count();
            let d = unique.iter().position(|q| count(q) > 1).unwrap_or(1);
            let o: Vec<[f64; 2]> = (0..3).filter(|&i| i != d).map(|i| unique[i]).collect();
            [o[0], unique[d], o[1], unique[d]]
        }
        u => [0, 1, 2, 3].map(|k| unique[(k * u + 2) / 4 % u]),
    };
    let mut rest = pts.to_vec();
    for q in &quad {
        if let Some(i) = rest.iter().position(|p| p == q) {
            rest.remove(i);
        }
    }
    let n = pts.len();
    let positions = Targets::new(pts).map_or([0, 1, 2, 3], |t| t.paper_rays());
    let mut rest = rest.into_iter();
    (0..n)
        .map(|i| match positions.iter().position(|&p| p == i) {
            Some(k) => quad[k],
            None => rest.next().unwrap_or(quad[0]),
        })
        .collect()
}

/// The designed layout and the starts' reports.
pub(crate) fn search(
    problem: &Problem,
    own: &Targets,
    half_mm: f64,
    settings: &DesignSettings,
) -> Result<(Targets, Vec<StartReport>), DesignError> {
    let cost = Cost { problem, half_mm };
    let mut reports = Vec::new();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for (kind, p0) in starts(own, half_mm, settings) {
        let (p, report) = run(&cost, p0, 0.25, settings, kind)?;
        if best.as_ref().is_none_or(|(c, _)| report.cost < *c) {
            best = Some((report.cost, p));
        }
        reports.push(report);
    }
    let (c, p) = best.ok_or_else(|| DesignError::Search("no start".into()))?;
    let (polished, report) = run(&cost, p.clone(), 0.05, settings, "polish")?;
    let p = if report.cost < c { polished } else { p };
    reports.push(report);
    let mut layout = finish(&cost.targets(&p), half_mm);
    let inside = own.len() == settings.rays
        && own
            .as_slice()
            .iter()
            .all(|xz| xz.iter().all(|v| v.abs() <= half_mm));
    if inside && problem.evaluate(own).cost <= problem.evaluate(&layout).cost {
        layout = *own;
    }
    Ok((layout, reports))
}
