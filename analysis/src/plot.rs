//! Figures of a campaign (`reentry plot`), each as PNG and SVG, drawn with plotters from the
//! columns polars loaded (docs/analysis.md describes every figure):
//!
//! - `footprint`: terminal position error east/north of the runs that completed, successes and
//!   misses apart, with the sample-covariance 1σ and 3σ ellipses;
//! - `terminal_histograms`: histograms of the signed terminal errors;
//! - `terminal_ecdf`: empirical CDFs of the absolute terminal errors (the percentiles of
//!   `reentry summarize` read off them);
//! - `replan_wall_time`: histogram of the replan wall time per run;
//! - `failure_drivers`: the failure rate per quantile bin of the three strongest failure
//!   drivers of the summary (permutation tests), with Wilson intervals.
//! - `success_vs_driver`: success rate with its Wilson interval in bins of the dispersed
//!   quantity most rank-correlated with failure.
//!
//! The text font (DejaVu Sans, bundled under `assets/fonts`) is compiled in, so the figures
//! need no system fonts.

use crate::{AnalysisError, Results, Summary, stats};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use reentry_schema::RunStatus;
use reentry_schema::run as cols;
use std::path::{Path, PathBuf};

mod footprint;

/// Registers the bundled font once (every figure of the crate draws with it).
pub(crate) fn font() {
    static FONT: std::sync::Once = std::sync::Once::new();
    // Registration fails only on unparsable bytes, which the figure tests would catch.
    FONT.call_once(|| {
        let ttf = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        let _ = register_font("sans-serif", FontStyle::Normal, ttf);
    });
}

const BLUE: RGBColor = RGBColor(31, 119, 180);
const ORANGE: RGBColor = RGBColor(255, 127, 14);
const GREEN: RGBColor = RGBColor(44, 160, 44);
const RED: RGBColor = RGBColor(214, 39, 40);

pub(crate) type Draw = Result<(), String>;

fn e(x: impl std::fmt::Display) -> String {
    x.to_string()
}

/// A figure that draws itself on any plotters backend (so PNG and SVG come from one code path).
trait Figure {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw;
}

/// Draw `fig` into `out/stem.png` and `out/stem.svg`.
fn write_both(
    fig: &impl Figure,
    out: &Path,
    stem: &str,
    size: (u32, u32),
) -> Result<Vec<PathBuf>, AnalysisError> {
    let fail = |p: &Path, m: String| AnalysisError::Io {
        path: p.display().to_string(),
        message: m,
    };
    let png = out.join(format!("{stem}.png"));
    {
        let root = BitMapBackend::new(&png, size).into_drawing_area();
        fig.draw(&root)
            .and_then(|_| root.present().map_err(e))
            .map_err(|m| fail(&png, m))?;
    }
    let svg = out.join(format!("{stem}.svg"));
    {
        let root = SVGBackend::new(&svg, size).into_drawing_area();
        fig.draw(&root)
            .and_then(|_| root.present().map_err(e))
            .map_err(|m| fail(&svg, m))?;
    }
    Ok(vec![png, svg])
}

/// The series legend, in the upper right corner.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
) -> Draw {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(e)
}

/// A centred message where a figure has no data (the file still says why it is empty).
fn no_data<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, title: &str, why: &str) -> Draw {
    let (w, h) = area.dim_in_pixel();
    area.draw(&Text::new(
        title.to_string(),
        (20, 20),
        ("sans-serif", 22).into_font(),
    ))
    .map_err(e)?;
    area.draw(&Text::new(
        why.to_string(),
        (w as i32 / 10, h as i32 / 2),
        ("sans-serif", 18).into_font(),
    ))
    .map_err(e)
}

/// Range of the finite values, widened when degenerate and padded by 5 %.
fn span(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let w = 0.5 * (1e-3 * lo.abs()).max(1e-6);
        return Some((lo - w, hi + w));
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

use footprint::Footprint;
pub use footprint::ellipse;

/// One terminal error: title, axis label with unit, values.
#[derive(Clone)]
struct Quantity {
    title: &'static str,
    axis: &'static str,
    values: Vec<f64>,
}

/// Every run's largest excess over the heating, dynamic-pressure and load-factor limits.
fn path_excess(r: &Results) -> Result<Vec<Quantity>, AnalysisError> {
    [
        (cols::HEAT_RATE_EXCESS_PCT.name, "heating rate"),
        (cols::DYNAMIC_PRESSURE_EXCESS_PCT.name, "dynamic pressure"),
        (cols::LOAD_FACTOR_EXCESS_PCT.name, "load factor"),
    ]
    .into_iter()
    .map(|(c, title)| {
        Ok(Quantity {
            title,
            axis: "excess over the limit, %",
            values: r.f64s(c)?,
        })
    })
    .collect()
}

const TERMINAL: [(&str, &str, &str); 6] = [
    (
        cols::FINAL_ALTITUDE_ERROR_M.name,
        "altitude error",
        "truth − reference (m)",
    ),
    (
        cols::FINAL_POSITION_ERROR_M.name,
        "position error (great circle)",
        "distance (m)",
    ),
    (
        cols::FINAL_SPEED_ERROR_MPS.name,
        "speed error",
        "truth − reference (m/s)",
    ),
    (
        cols::FINAL_FLIGHT_PATH_ERROR_DEG.name,
        "flight-path-angle error",
        "truth − reference (deg)",
    ),
    (
        cols::FINAL_HEADING_ERROR_DEG.name,
        "heading error",
        "truth − reference (deg)",
    ),
    (
        cols::TARGET_MISS_M.name,
        "miss of the replan target",
        "distance (m)",
    ),
];

/// Histogram bins: Freedman–Diaconis width, 5 to 60 bins. Returns (edges, counts).
pub fn histogram(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let Some((lo, hi)) = span(v.iter().copied()) else {
        return (Vec::new(), Vec::new());
    };
    let q = stats::percentiles(&v, &[25.0, 75.0]);
    let iqr = q[1] - q[0];
    let fd = 2.0 * iqr / (v.len() as f64).cbrt();
    let bins = if fd > 0.0 {
        ((hi - lo) / fd).ceil() as usize
    } else {
        (v.len() as f64).sqrt().ceil() as usize
    }
    .clamp(5, 60);
    let w = (hi - lo) / bins as f64;
    let edges: Vec<f64> = (0..=bins).map(|i| lo + w * i as f64).collect();
    let mut counts = vec![0usize; bins];
    for x in &v {
        let i = (((x - lo) / w) as usize).min(bins - 1);
        counts[i] += 1;
    }
    (edges, counts)
}

/// Bar chart of a histogram on `area`, captioned `title`.
fn bars<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    axis: &str,
    values: &[f64],
    color: RGBColor,
) -> Draw {
    let (edges, counts) = histogram(values);
    if counts.is_empty() {
        return no_data(area, title, "no finite values");
    }
    let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.08;
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 15))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(edges[0]..edges[edges.len() - 1], 0.0..top)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(axis)
        .y_desc("runs")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    chart
        .draw_series(counts.iter().enumerate().map(|(i, c)| {
            Rectangle::new(
                [(edges[i], 0.0), (edges[i + 1], *c as f64)],
                color.mix(0.75).filled(),
            )
        }))
        .map_err(e)?;
    Ok(())
}

struct Histograms {
    title: String,
    panels: Vec<Quantity>,
    cols: usize,
}

impl Figure for Histograms {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let root = root.titled(&self.title, ("sans-serif", 20)).map_err(e)?;
        let rows = self.panels.len().div_ceil(self.cols);
        for (q, area) in self
            .panels
            .iter()
            .zip(root.split_evenly((rows, self.cols)).iter())
        {
            let n = q.values.iter().filter(|v| v.is_finite()).count();
            bars(
                area,
                &format!("{} ({n} runs)", q.title),
                q.axis,
                &q.values,
                BLUE,
            )?;
        }
        Ok(())
    }
}

struct Ecdfs {
    panels: Vec<Quantity>,
}

impl Figure for Ecdfs {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let root = root
            .titled(
                "empirical CDFs of the absolute terminal errors (dashed: p50, p90, p99)",
                ("sans-serif", 20),
            )
            .map_err(e)?;
        let rows = self.panels.len().div_ceil(3);
        for (q, area) in self.panels.iter().zip(root.split_evenly((rows, 3)).iter()) {
            let mut v: Vec<f64> = q
                .values
                .iter()
                .map(|x| x.abs())
                .filter(|x| x.is_finite())
                .collect();
            if v.is_empty() {
                no_data(area, q.title, "no finite values")?;
                continue;
            }
            v.sort_by(f64::total_cmp);
            let n = v.len() as f64;
            let (_, hi) = span(v.iter().copied()).unwrap_or((0.0, 1.0));
            let mut chart = ChartBuilder::on(area)
                .caption(
                    format!("|{}| ({} runs)", q.title, v.len()),
                    ("sans-serif", 15),
                )
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(0.0..hi, 0.0..1.02)
                .map_err(e)?;
            chart
                .configure_mesh()
                .x_desc(q.axis.replace("truth − reference", "absolute error"))
                .y_desc("fraction of runs ≤ x")
                .label_style(("sans-serif", 12))
                .draw()
                .map_err(e)?;
            // The ECDF as a step function: F jumps by 1/n at every sorted value.
            let mut steps = vec![(0.0, 0.0)];
            for (i, x) in v.iter().enumerate() {
                steps.push((*x, i as f64 / n));
                steps.push((*x, (i + 1) as f64 / n));
            }
            steps.push((hi, 1.0));
            chart
                .draw_series(LineSeries::new(steps, BLUE.stroke_width(2)))
                .map_err(e)?;
            let p = stats::percentiles(&v, &[50.0, 90.0, 99.0]);
            for (x, f) in p.iter().zip([0.5, 0.9, 0.99]) {
                chart
                    .draw_series(DashedLineSeries::new(
                        [(0.0, f), (*x, f), (*x, 0.0)],
                        4,
                        3,
                        ORANGE.stroke_width(1),
                    ))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}

struct ReplanTimes {
    values: Vec<f64>,
    runs: usize,
}

impl Figure for ReplanTimes {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let title = "replan wall time per run (all replans of a run, summed)";
        if self.values.is_empty() {
            return no_data(
                root,
                title,
                &format!("none of the {} runs replanned", self.runs),
            );
        }
        let q = stats::percentiles(&self.values, &[50.0, 100.0]);
        let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
        bars(
            &root,
            &format!(
                "{} of {} runs replanned; median {:.2} s, max {:.2} s",
                self.values.len(),
                self.runs,
                q[0],
                q[1]
            ),
            "wall time (s)",
            &self.values,
            ORANGE,
        )
    }
}

/// Success rate in bins of one quantity, with Wilson intervals.
struct SuccessVsDriver {
    quantity: String,
    rho_failure: f64,
    /// Runs where the quantity was drawn.
    runs: usize,
    x: Vec<f64>,
    success: Vec<bool>,
    confidence: f64,
}

/// Bins of `x` for a rate plot: one per distinct value when the values repeat (at most ten
/// distinct ones, fewer than half the runs: a choice or a Bernoulli draw), else up to ten bins
/// of equal counts, at least ten runs each where there are enough. Returns (x centre, successes, runs) per bin.
pub fn rate_bins(x: &[f64], success: &[bool]) -> Vec<(f64, u64, u64)> {
    let mut pts: Vec<(f64, bool)> = x
        .iter()
        .zip(success)
        .filter(|(x, _)| x.is_finite())
        .map(|(x, s)| (*x, *s))
        .collect();
    if pts.is_empty() {
        // No draw to bin (a campaign without dispersions): no bins, not a zero-size chunk.
        return Vec::new();
    }
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut distinct: Vec<f64> = pts.iter().map(|p| p.0).collect();
    distinct.dedup();
    let groups: Vec<&[(f64, bool)]> = if distinct.len() <= 10 && 2 * distinct.len() < pts.len() {
        pts.chunk_by(|a, b| a.0 == b.0).collect()
    } else {
        let k = (pts.len() / 10).clamp(2, 10);
        let size = pts.len().div_ceil(k);
        pts.chunks(size).collect()
    };
    groups
        .iter()
        .map(|g| {
            let n = g.len() as u64;
            let s = g.iter().filter(|p| p.1).count() as u64;
            (g.iter().map(|p| p.0).sum::<f64>() / n as f64, s, n)
        })
        .collect()
}

impl Figure for SuccessVsDriver {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let title = format!(
            "success rate against {} (Spearman ρ with failure {:.3}, {} runs)",
            self.quantity, self.rho_failure, self.runs
        );
        let bins = rate_bins(&self.x, &self.success);
        if bins.is_empty() {
            return no_data(root, &title, "no dispersed quantity with finite values");
        }
        let (x0, x1) = span(bins.iter().map(|b| b.0)).unwrap_or((0.0, 1.0));
        let root = root.titled(&title, ("sans-serif", 20)).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{} bins (equal counts, or one per value of a discrete draw); bars: {:.0} % Wilson interval",
                    bins.len(),
                    100.0 * self.confidence
                ),
                ("sans-serif", 14),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(x0..x1, 0.0..1.05)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(format!("{} (bin mean)", self.quantity))
            .y_desc("success rate")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        let iv: Vec<(f64, f64, f64, f64)> = bins
            .iter()
            .map(|(x, s, n)| {
                let (lo, hi) = stats::wilson(*s, *n, self.confidence);
                (*x, lo, *s as f64 / *n as f64, hi)
            })
            .collect();
        chart
            .draw_series(
                iv.iter()
                    .map(|(x, lo, r, hi)| ErrorBar::new_vertical(*x, *lo, *r, *hi, BLUE, 10)),
            )
            .map_err(e)?
            .label("success rate per bin")
            .legend(|(x, y)| Circle::new((x + 8, y), 3, BLUE.filled()));
        chart
            .draw_series(LineSeries::new(
                iv.iter().map(|(x, _, r, _)| (*x, *r)),
                BLUE.mix(0.5).stroke_width(1),
            ))
            .map_err(e)?;
        legend(&mut chart)
    }
}

/// The failure rate per quantile bin of the strongest failure drivers (the summary's
/// permutation tests), one panel each, with the bins' Wilson 95 % intervals.
struct FailureDrivers {
    drivers: Vec<crate::drivers::FailureDriver>,
    failures: usize,
    runs: usize,
}

impl FailureDrivers {
    /// One panel: the driver's bins at their value ranges' mid-points.
    fn panel<DB: DrawingBackend>(
        d: &crate::drivers::FailureDriver,
        area: &DrawingArea<DB, Shift>,
    ) -> Draw {
        let mids: Vec<f64> = d.bins.iter().map(|b| 0.5 * (b.low + b.high)).collect();
        let (x0, x1) = span(mids.iter().copied()).unwrap_or((0.0, 1.0));
        let top = d
            .bins
            .iter()
            .map(|b| b.interval.1)
            .fold(0.0, f64::max)
            .clamp(0.05, 1.0);
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!(
                    "{}: p {:.4} (Holm {:.4}){}",
                    d.quantity,
                    d.p_value,
                    d.p_holm,
                    if d.significant { ", significant" } else { "" }
                ),
                ("sans-serif", 15),
            )
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(55)
            .build_cartesian_2d(x0..x1, 0.0..1.1 * top)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc(format!("{} (bin mid-point)", d.quantity))
            .y_desc("failure rate")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(e)?;
        chart
            .draw_series(d.bins.iter().zip(&mids).map(|(b, x)| {
                let rate = b.failures as f64 / b.runs.max(1) as f64;
                ErrorBar::new_vertical(*x, b.interval.0, rate, b.interval.1, RED, 10)
            }))
            .map_err(e)?;
        chart
            .draw_series(LineSeries::new(
                d.bins
                    .iter()
                    .zip(&mids)
                    .map(|(b, x)| (*x, b.failures as f64 / b.runs.max(1) as f64)),
                RED.mix(0.5).stroke_width(1),
            ))
            .map_err(e)?;
        Ok(())
    }
}

impl Figure for FailureDrivers {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let title = format!(
            "failure rate per quantile bin of the strongest drivers ({} failures in {} runs; bars: Wilson 95 %)",
            self.failures, self.runs
        );
        if self.drivers.is_empty() || self.failures == 0 {
            return no_data(root, &title, "no failure, or no dispersed quantity");
        }
        let root = root.titled(&title, ("sans-serif", 18)).map_err(e)?;
        let panels = root.split_evenly((1, self.drivers.len()));
        for (d, area) in self.drivers.iter().zip(&panels) {
            Self::panel(d, area)?;
        }
        Ok(())
    }
}

/// Write every campaign figure of `r` into `out` as PNG and SVG; returns the files.
pub fn campaign_figures(
    r: &Results,
    summary: &Summary,
    out: &Path,
) -> Result<Vec<PathBuf>, AnalysisError> {
    font();
    std::fs::create_dir_all(out).map_err(|x| AnalysisError::Io {
        path: out.display().to_string(),
        message: x.to_string(),
    })?;
    let n = r.frame.height();
    if n == 0 {
        return Err(AnalysisError::Io {
            path: r.dir.display().to_string(),
            message: "no runs to plot".into(),
        });
    }
    for c in [
        cols::FINAL_EAST_ERROR_M.name,
        cols::FINAL_NORTH_ERROR_M.name,
    ] {
        if r.frame.column(c).is_err() {
            return Err(AnalysisError::Io {
                path: r.dir.display().to_string(),
                message: format!(
                    "no column {c}: the dataset predates schema version 2 (docs/results.md); run the campaign again to plot its footprint"
                ),
            });
        }
    }
    let status = r.strs(cols::STATUS.name)?;
    let success = r.bools(cols::SUCCESS.name)?;
    let east = r.f64s(cols::FINAL_EAST_ERROR_M.name)?;
    let north = r.f64s(cols::FINAL_NORTH_ERROR_M.name)?;
    let completed: Vec<bool> = status
        .iter()
        .zip(east.iter().zip(&north))
        .map(|(s, (e, n))| {
            s.as_deref() == Some(RunStatus::Ok.as_str()) && e.is_finite() && n.is_finite()
        })
        .collect();
    let pick = |want: bool| -> Vec<(f64, f64)> {
        (0..n)
            .filter(|&i| completed[i] && success[i] == want)
            .map(|i| (east[i], north[i]))
            .collect()
    };
    let mut files = write_both(
        &Footprint {
            hits: pick(true),
            misses: pick(false),
            not_shown: completed.iter().filter(|c| !**c).count(),
        },
        out,
        "footprint",
        (900, 900),
    )?;

    let mut terminal = Vec::new();
    for (column, title, axis) in TERMINAL {
        let values: Vec<f64> = r
            .f64s(column)?
            .into_iter()
            .zip(&completed)
            .filter(|(_, c)| **c)
            .map(|(v, _)| v)
            .collect();
        // The target miss exists only where a replan set a target.
        if column == cols::TARGET_MISS_M.name && values.iter().all(|v| !v.is_finite()) {
            continue;
        }
        terminal.push(Quantity {
            title,
            axis,
            values,
        });
    }
    files.extend(write_both(
        &Histograms {
            title: "terminal errors of the runs that completed".into(),
            panels: terminal.clone(),
            cols: 3,
        },
        out,
        "terminal_histograms",
        (1500, 900),
    )?);
    files.extend(write_both(
        &Histograms {
            title: "each run against the path limits: largest excess over each, % (0: the limit; negative: margin left)".into(),
            panels: path_excess(r)?,
            cols: 3,
        },
        out,
        "path_limits",
        (1500, 450),
    )?);
    files.extend(write_both(
        &Ecdfs { panels: terminal },
        out,
        "terminal_ecdf",
        (1500, 900),
    )?);

    let count = r.f64s(cols::REPLAN_COUNT.name)?;
    let wall = r.f64s(cols::REPLAN_WALL_S.name)?;
    files.extend(write_both(
        &ReplanTimes {
            values: (0..n)
                .filter(|&i| count[i] > 0.0 && wall[i].is_finite())
                .map(|i| wall[i])
                .collect(),
            runs: n,
        },
        out,
        "replan_wall_time",
        (900, 560),
    )?);

    // The most influential quantity for the success rate: largest |ρ| with failure, else (all
    // runs alike) the top driver of the position error; among the quantities drawn in at
    // least half the runs (a failure time exists only where a failure was drawn, and a
    // correlation over a tenth of the runs should not outrank one over all of them).
    let mut columns = Vec::new();
    for d in &summary.drivers {
        let x = r.f64s(&d.quantity)?;
        let finite = x.iter().filter(|v| v.is_finite()).count();
        columns.push((d, x, finite));
    }
    let broad = |c: &&(&crate::Driver, Vec<f64>, usize)| 2 * c.2 >= n;
    let chosen = columns
        .iter()
        .filter(broad)
        .filter(|c| c.0.rank_corr_failure.is_finite())
        .max_by(|a, b| {
            a.0.rank_corr_failure
                .abs()
                .total_cmp(&b.0.rank_corr_failure.abs())
                .then(b.0.quantity.cmp(&a.0.quantity))
        })
        .or_else(|| columns.iter().find(broad))
        .or(columns.first());
    let fig = match chosen {
        Some((d, x, finite)) => SuccessVsDriver {
            quantity: d.quantity.clone(),
            rho_failure: d.rank_corr_failure,
            runs: *finite,
            x: x.clone(),
            success,
            confidence: summary.confidence,
        },
        None => SuccessVsDriver {
            quantity: "(no dispersed quantity)".into(),
            rho_failure: f64::NAN,
            runs: 0,
            x: Vec::new(),
            success,
            confidence: summary.confidence,
        },
    };
    files.extend(write_both(&fig, out, "success_vs_driver", (900, 560))?);
    let fig = FailureDrivers {
        drivers: summary.failure_drivers.iter().take(3).cloned().collect(),
        failures: summary.runs - summary.successes,
        runs: summary.runs,
    };
    files.extend(write_both(&fig, out, "failure_drivers", (1500, 520))?);
    Ok(files)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_ellipse_has_the_covariance_axes() {
        // σx = 3, σy = 1, rotated by 30°: the 1σ ellipse's points u satisfy uᵀ Σ⁻¹ u = 1.
        let th = 30f64.to_radians();
        let (s, c) = th.sin_cos();
        let (l1, l2) = (9.0, 1.0);
        let cov = [
            c * c * l1 + s * s * l2,
            s * c * (l1 - l2),
            s * s * l1 + c * c * l2,
        ];
        let det = cov[0] * cov[2] - cov[1] * cov[1];
        for k in [1.0, 3.0] {
            for (x, y) in ellipse((10.0, -5.0), cov, k, 36) {
                let (u, v) = (x - 10.0, y + 5.0);
                let m = (cov[2] * u * u - 2.0 * cov[1] * u * v + cov[0] * v * v) / det;
                assert!((m - k * k).abs() < 1e-9, "{m}");
            }
        }
    }

    #[test]
    fn histogram_counts_every_finite_value_once() {
        let v: Vec<f64> = (0..1000)
            .map(|i| (i as f64 * 0.37).sin() * 50.0)
            .chain([f64::NAN])
            .collect();
        let (edges, counts) = histogram(&v);
        assert_eq!(counts.iter().sum::<usize>(), 1000);
        assert_eq!(edges.len(), counts.len() + 1);
        assert!(edges[0] < -49.9 && edges[edges.len() - 1] > 49.9);
        let (_, one) = histogram(&[2.0; 7]);
        assert_eq!(one.iter().sum::<usize>(), 7);
    }

    #[test]
    fn rate_bins_group_distinct_values_or_equal_counts() {
        let x = [0.0, 1.0, 0.0, 1.0, 1.0, f64::NAN];
        let s = [true, false, true, true, false, true];
        assert_eq!(rate_bins(&x, &s), vec![(0.0, 2, 2), (1.0, 1, 3)]);
        let x: Vec<f64> = (0..100).map(f64::from).collect();
        let s: Vec<bool> = (0..100).map(|i| i < 50).collect();
        let b = rate_bins(&x, &s);
        assert_eq!(b.len(), 10);
        assert_eq!(b.iter().map(|b| b.2).sum::<u64>(), 100);
        assert_eq!((b[0].1, b[9].1), (10, 0));
        assert!((b[0].0 - 4.5).abs() < 1e-12);
    }

    #[test]
    fn rate_bins_of_nothing_to_bin_are_empty() {
        // A campaign without dispersions, or a quantity never drawn (all NaN), one run.
        assert!(rate_bins(&[], &[]).is_empty());
        assert!(rate_bins(&[f64::NAN; 3], &[true, false, true]).is_empty());
        assert_eq!(rate_bins(&[0.5], &[true]), vec![(0.5, 1, 1)]);
    }
}
