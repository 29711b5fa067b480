//! The report's Markdown, section 5: the Table 1 motion on the 6-UPS hexapod beside the 3xPPRS
//! (no paper numbers exist for it).

use std::fmt::Write as _;

use losloc::experiment::spec::MechanismSpec;
use losloc::hexapod::HexapodGeometry;
use losloc::report::reproduce::b1::max_offsets;
use losloc::report::reproduce::hexapod::{ratio_range, ConvergedOffsets};
use losloc::report::reproduce::{Reproduction, Table1, Table1Noise, RUN_ALL};

use super::markdown::{f6, f6o, int, pct, Table};
use super::text::figure;

/// The mechanisms' names, hexapod first.
const HEX: &str = "6-UPS";
const PPRS: &str = "3xPPRS";

/// The measurements whose row ratios the text sums up (rows 2 / 1 to 4 / 3).
const RATIO_ROWS: usize = 4;

pub(super) fn hexapod(r: &Reproduction) -> String {
    // The sections above end with one newline: a blank line first.
    let mut s =
        String::from("\n## 5. The Table 1 motion on the 6-UPS hexapod (no paper numbers)\n\n");
    s.push_str(&intro(r));
    s.push_str(&noise_free(r));
    s.push_str(&with_noise(r));
    s
}

/// The hexapod's parameters, as the summaries echo them.
fn describe(m: &MechanismSpec) -> String {
    let MechanismSpec::Hexapod(h) = m else {
        return format!("a mechanism of kind {}", m.kind());
    };
    let geometry = match h.geometry {
        HexapodGeometry::Symmetric {
            base_radius_mm,
            platform_radius_mm,
            base_half_angle_deg,
            platform_half_angle_deg,
        } => format!(
            "base radius {base_radius_mm} mm, platform radius {platform_radius_mm} mm, half \
angles {base_half_angle_deg} and {platform_half_angle_deg} deg"
        ),
        HexapodGeometry::Joints { .. } => "joints given as datasheet coordinates".to_string(),
    };
    format!(
        "{geometry}, base {} mm behind the PSD plane at home, joints within +-{} mm, source at {} mm",
        h.home_height_mm, h.joint_limit_mm, h.source_distance_mm
    )
}

fn intro(r: &Reproduction) -> String {
    let e = &r.hexapod.noise.stop.summary.experiment;
    format!(
        "The paper studies the 3xPPRS alone and has no numbers for any other mechanism: this \
section sets the hexapod beside losloc's own 3xPPRS results of sections 1 and 2, not beside the \
paper, and no number in it is compared with a printed one. The mechanism is the default 6-UPS Gough-Stewart \
hexapod of [docs/mechanisms.md](mechanisms.md#the-6-ups-gough-stewart-hexapod) ({}). The experiments are `paper-table1.toml` and \
`paper-table1-noise.toml` with `[mechanism] kind = \"6-UPS\"` (embedded in losloc as \
`hexapod-table1` and `hexapod-table1-noise`), run through the same path as sections 1 and 2: 1 \
trial, and {} seeds (also measured {RUN_ALL} times without stopping). The rays, the PSD, the \
estimator, the loop, the actuation model (eta = {}, sigma = {} um) and the tolerances are the \
3xPPRS's; the inverse and forward kinematics, the admissibility and the joint limits are the \
hexapod's.\n\n",
        describe(&e.mechanism),
        int(r.hexapod.noise.trials()),
        e.actuation.eta,
        e.actuation.sigma_um,
    )
}

/// Table 1's layout with one row per mechanism and measurement.
fn offsets_table(hex: &Table1, pprs: &Table1) -> String {
    let mut t = Table::new(&[
        ">k",
        "",
        ">x [mm]",
        ">y [mm]",
        ">z [mm]",
        ">gamma [deg]",
        ">beta [deg]",
        ">alpha [deg]",
    ]);
    let n = hex.rows.len().max(pprs.rows.len());
    for k in 0..n {
        for (i, (name, t1)) in [(HEX, hex), (PPRS, pprs)].into_iter().enumerate() {
            let row = t1.rows.get(k).copied().unwrap_or([f64::NAN; 6]);
            let mut cells = vec![
                if i == 0 {
                    (k + 1).to_string()
                } else {
                    String::new()
                },
                name.to_string(),
            ];
            cells.extend(row.iter().map(|v| f6(*v)));
            t.row(cells);
        }
    }
    t.render()
}

/// The ratio of each row to the previous one, per mechanism.
fn ratios_table(hex: &Table1, pprs: &Table1) -> String {
    let mut t = Table::new(&["rows", "", ">x", ">y", ">z", ">gamma", ">beta", ">alpha"]);
    let n = hex.rows.len().min(pprs.rows.len());
    for k in 1..n {
        for (i, (name, t1)) in [(HEX, hex), (PPRS, pprs)].into_iter().enumerate() {
            let (a, b) = (t1.rows[k - 1], t1.rows[k]);
            let mut cells = vec![
                if i == 0 {
                    format!("{} / {}", k + 1, k)
                } else {
                    String::new()
                },
                name.to_string(),
            ];
            cells.extend((0..6).map(|x| format!("{:.4}", b[x] / a[x])));
            t.row(cells);
        }
    }
    t.render()
}

/// `between -0.0201 and -0.0199`, or why there is no range.
fn range_text(rows: &[[f64; 6]]) -> String {
    match ratio_range(rows, RATIO_ROWS) {
        Some((lo, hi)) => format!("between {lo:.4} and {hi:.4}"),
        None => format!("not defined (fewer than {RATIO_ROWS} measurements)"),
    }
}

/// Whether every ratio of rows 2 / 1 to 4 / 3 is within 1% of `-eta`.
fn near_minus_eta(rows: &[[f64; 6]], eta: f64) -> bool {
    ratio_range(rows, RATIO_ROWS)
        .is_some_and(|(lo, hi)| [lo, hi].iter().all(|r| (r + eta).abs() <= 0.01 * eta))
}

fn largest(rows: &[[f64; 6]]) -> (f64, f64) {
    rows.first().map_or((f64::NAN, f64::NAN), max_offsets)
}

fn noise_free(r: &Reproduction) -> String {
    let (hex, pprs) = (&r.hexapod.table1, &r.table1);
    let eta = r.hexapod.noise.stop.summary.experiment.actuation.eta.mean();
    let mut s = String::from("### 5.1 Systematic error only\n\n");
    s.push_str(
        "Table 1's start (home), desired pose and eta, no noise, five measurements (all run): the \
offsets per measurement on the hexapod and, below each, section 1's losloc row of the 3xPPRS.\n\n",
    );
    s.push_str(&offsets_table(hex, pprs));
    let (hex_range, pprs_range) = (range_text(&hex.rows), range_text(&pprs.rows));
    let verdict = if near_minus_eta(&hex.rows, eta) && near_minus_eta(&pprs.rows, eta) {
        format!(
            "within 1% of -eta = -{eta} on both mechanisms. Each correction is executed with the \
same (1 + eta) error, whatever Jacobian maps it to the pose"
        )
    } else {
        format!("not within 1% of -eta = -{eta} on both mechanisms")
    };
    let ((hm, hd), (pm, pd)) = (largest(&hex.rows), largest(&pprs.rows));
    let _ = write!(
        s,
        "\n**Row ratios.** From measurement 2 to 4 every ratio of a row to the previous one is \
{hex_range} on the hexapod and {pprs_range} on the 3xPPRS, {verdict}. The first offsets differ: \
the largest is {} mm and {} deg on the hexapod, {} mm and {} deg on the 3xPPRS, because the \
long-range move overshoots every joint by eta times its own displacement and each mechanism maps \
those joint errors to the pose through its own kinematics. Without noise the hexapod first meets \
the tolerance at measurement {} (the 3xPPRS at {}).\n\n",
        f6(hm),
        f6(hd),
        f6(pm),
        f6(pd),
        f6o_k(hex.report.converged_at),
        f6o_k(pprs.report.converged_at),
    );
    s.push_str(&ratios_table(hex, pprs));
    s.push('\n');
    s.push_str(&figure(
        "hexapod-table1.svg",
        "The Table 1 motion on the 6-UPS hexapod: absolute offsets per axis against the measurement",
    ));
    s
}

/// A measurement number, `none` for none.
fn f6o_k(k: Option<usize>) -> String {
    k.map_or("none".into(), |k| k.to_string())
}

/// The convergence histograms side by side, with the seeds that did not converge.
fn histogram_table(hex: &Table1Noise, pprs: &Table1Noise) -> String {
    let (hh, ph) = (
        &hex.stop.summary.state.converged_at,
        &pprs.stop.summary.state.converged_at,
    );
    let (hn, pn) = (hex.trials(), pprs.trials());
    let mut ks: Vec<u32> = hh.iter().chain(ph.iter()).map(|(k, _)| k).collect();
    ks.sort_unstable();
    ks.dedup();
    let mut t = Table::new(&[
        "measurement at convergence",
        ">6-UPS seeds",
        ">6-UPS share",
        ">3xPPRS seeds",
        ">3xPPRS share",
    ]);
    for k in ks {
        let (a, b) = (hh.get(k), ph.get(k));
        t.row(vec![k.to_string(), int(a), pct(a, hn), int(b), pct(b, pn)]);
    }
    let (hf, pf) = (hn - hh.count(), pn - ph.count());
    if hf + pf > 0 {
        t.row(vec![
            "not converged".into(),
            int(hf),
            pct(hf, hn),
            int(pf),
            pct(pf, pn),
        ]);
    }
    t.render()
}

/// The maximum offsets at convergence and the Figure 5 view, side by side.
fn offsets_stats_table(hex: &Table1Noise, pprs: &Table1Noise) -> String {
    let mut t = Table::new(&["", ">6-UPS", ">3xPPRS"]);
    let (ho, po) = (
        ConvergedOffsets::of(&hex.stop),
        ConvergedOffsets::of(&pprs.stop),
    );
    t.row(vec![
        "converged seeds".into(),
        int(ho.count()),
        int(po.count()),
    ]);
    let pair = |o: &ConvergedOffsets, mm: bool| {
        let (m50, d50) = o.quantile(0.5);
        let (m95, d95) = o.quantile(0.95);
        if mm {
            format!("{} / {}", f6o(m50), f6o(m95))
        } else {
            format!("{} / {}", f6o(d50), f6o(d95))
        }
    };
    t.row(vec![
        "max mm at convergence: median / p95".into(),
        pair(&ho, true),
        pair(&po, true),
    ]);
    t.row(vec![
        "max deg at convergence: median / p95".into(),
        pair(&ho, false),
        pair(&po, false),
    ]);
    let stayed = |n: &Table1Noise| {
        let (conv, stayed) = n.stayed_within();
        pct(stayed, conv)
    };
    t.row(vec![
        format!("within tolerance at every later measurement (of those converged, {RUN_ALL} measurements)"),
        stayed(hex),
        stayed(pprs),
    ]);
    t.render()
}

/// The shape of a convergence histogram, in words.
fn shape(n: &Table1Noise) -> &'static str {
    let h = &n.stop.summary.state.converged_at;
    let total = n.trials();
    let (at3, at4) = (h.get(3), h.get(4));
    if 2 * at3 > total && at3 + at4 == total {
        "most seeds at measurement 3, the rest at 4"
    } else if 2 * at3 > total {
        "most seeds at measurement 3, the rest elsewhere than 4 alone"
    } else {
        "fewer than half the seeds at measurement 3"
    }
}

fn with_noise(r: &Reproduction) -> String {
    let (hex, pprs) = (&r.hexapod.noise, &r.noise);
    let mut s = String::from("### 5.2 With the paper's noise\n\n");
    let _ = write!(
        s,
        "`hexapod-table1-noise`: the same motion with sigma = {} um, {} seeds with the master seed \
of section 2 (trial i draws the same random streams on both mechanisms), each stopping at \
convergence; beside it, section 2's 3xPPRS seeds.\n\n",
        hex.stop.summary.experiment.actuation.sigma_um,
        int(hex.trials()),
    );
    s.push_str(&histogram_table(hex, pprs));
    s.push('\n');
    s.push_str(&figure(
        "hexapod-table1-noise-iterations.svg",
        "The Table 1 motion on the 6-UPS hexapod with noise: histogram of the convergence iteration over the seeds",
    ));
    let (hh, ph) = (
        &hex.stop.summary.state.converged_at,
        &pprs.stop.summary.state.converged_at,
    );
    let (hx, px) = (
        r.hexapod.table1.row_over_tolerance(2, &hex.tolerance),
        r.table1.row_over_tolerance(2, &pprs.tolerance),
    );
    let same = if shape(hex) == shape(pprs) {
        "the same shape"
    } else {
        "not the same shape"
    };
    let _ = write!(
        s,
        "On the hexapod {} of the seeds converge at measurement 3 and {} at 4 ({} and {} on the \
3xPPRS): {same} on both mechanisms (on the hexapod: {}). Which seeds need a fourth measurement \
depends on the noise-free offset at measurement 3 against the tolerance: on the hexapod its \
largest is {:.2} of the tolerance in mm and {:.2} in deg, on the 3xPPRS {:.2} and {:.2} (section \
2). The maximum offsets at the converging measurement (max(|x|, |y|, |z|) and max(|gamma|, |beta|, \
|alpha|), order statistics of rank floor(q (n - 1)) over the converged seeds) and the Figure 5 \
view of section 2:\n\n",
        pct(hh.get(3), hex.trials()),
        pct(hh.get(4), hex.trials()),
        pct(ph.get(3), pprs.trials()),
        pct(ph.get(4), pprs.trials()),
        shape(hex),
        hx.0,
        hx.1,
        px.0,
        px.1,
    );
    s.push_str(&offsets_stats_table(hex, pprs));
    s
}
