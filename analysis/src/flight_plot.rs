//! PNG figures of one flight, after the paper's Figures 3, 4 and 8 (position, velocity, path
//! and heading errors over time) and Figure 9 (AOA and bank of guidance, control and
//! reference). Drawn with plotters into bitmaps, with the campaign figures' font
//! ([`crate::plot`]).

use crate::AnalysisError;
use crate::plot::{font, legend};
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One curve: label, colour, samples.
pub struct Curve<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Colour.
    pub color: RGBColor,
    /// Values, one per time sample.
    pub values: &'a [f64],
}

/// One panel: title, y-axis label and curves over the shared time axis.
pub struct Panel<'a> {
    /// Panel title.
    pub title: &'a str,
    /// Y-axis label with unit.
    pub y_label: &'a str,
    /// Curves.
    pub curves: Vec<Curve<'a>>,
}

fn err(path: &Path, e: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Draw `panels` stacked in a grid of `cols` columns against `t_s`, into a PNG at `path`.
pub fn draw_panels(
    path: &Path,
    title: &str,
    t_s: &[f64],
    panels: &[Panel],
    cols: usize,
) -> Result<(), AnalysisError> {
    font();
    let rows = panels.len().div_ceil(cols.max(1));
    let size = (700 * cols as u32, 320 * rows as u32 + 40);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root
        .titled(title, ("sans-serif", 22))
        .map_err(|e| err(path, e))?;
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        time_chart(path, area, panel, t_s)?;
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}

/// One panel of curves against `t_s` on `area` (errors name `path`).
fn time_chart<DB: DrawingBackend>(
    path: &Path,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    t_s: &[f64],
) -> Result<(), AnalysisError>
where
    DB::ErrorType: 'static,
{
    let (t0, t1) = (
        t_s.first().copied().unwrap_or(0.0),
        t_s.last().copied().unwrap_or(1.0),
    );
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for c in &panel.curves {
        for v in c.values.iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9);
    let mut chart = ChartBuilder::on(area)
        .caption(panel.title, ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-9), (lo - pad)..(hi + pad))
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("t (s)")
        .y_desc(panel.y_label)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| err(path, e))?;
    for c in &panel.curves {
        let color = c.color;
        chart
            .draw_series(LineSeries::new(
                t_s.iter()
                    .zip(c.values)
                    .filter(|(_, v)| v.is_finite())
                    .map(|(t, v)| (*t, *v)),
                color.stroke_width(2),
            ))
            .map_err(|e| err(path, e))?
            .label(c.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    if panel.curves.len() > 1 {
        legend(&mut chart).map_err(|e| err(path, e))?;
    }
    Ok(())
}

/// The vehicle's path limits and its velocity–altitude corridor, for the path figure.
pub struct PathLimits {
    /// Heating-rate limit, W/m².
    pub heat_rate_w_m2: f64,
    /// Dynamic-pressure limit, Pa.
    pub dynamic_pressure_pa: f64,
    /// Load-factor limit.
    pub load_factor: f64,
    /// The corridor's floors: label and (speed m/s, altitude m) points.
    pub floors: Vec<(&'static str, Vec<(f64, f64)>)>,
}

/// The three figures of a flight's history (its float columns by name, docs/simulation.md):
/// `errors.png` (Figures 3/4/8), `attitude.png` (Figure 9) and `path.png` (Figure 7: heating
/// rate, dynamic pressure and load factor against their limits, and the velocity–altitude
/// corridor), in `dir`. Returns their paths.
pub fn flight_figures(
    history: &[(&str, &[f64])],
    dir: &Path,
    title: &str,
    limits: &PathLimits,
) -> Result<Vec<PathBuf>, AnalysisError> {
    let col = |name: &str| -> Result<&[f64], AnalysisError> {
        history
            .iter()
            .find_map(|(n, v)| (*n == name).then_some(*v))
            .ok_or_else(|| AnalysisError::Io {
                path: dir.display().to_string(),
                message: format!("history has no column {name}"),
            })
    };
    let t = col("t_s")?;
    let blue = RGBColor(31, 119, 180);
    let orange = RGBColor(255, 127, 14);
    let green = RGBColor(44, 160, 44);
    let one = |title, y_label, values| Panel {
        title,
        y_label,
        curves: vec![Curve {
            label: title,
            color: blue,
            values,
        }],
    };
    let errors = [
        Panel {
            title: "position errors",
            y_label: "m",
            curves: vec![
                Curve {
                    label: "altitude",
                    color: blue,
                    values: col("altitude_error_m")?,
                },
                Curve {
                    label: "horizontal (great circle)",
                    color: orange,
                    values: col("position_error_m")?,
                },
            ],
        },
        one("speed error", "m/s", col("speed_error_mps")?),
        one(
            "flight-path-angle error",
            "deg",
            col("flight_path_error_deg")?,
        ),
        one("heading error", "deg", col("heading_error_deg")?),
    ];
    let three = |title, y_label, g, c, r| -> Result<Panel, AnalysisError> {
        Ok(Panel {
            title,
            y_label,
            curves: vec![
                Curve {
                    label: "guidance",
                    color: orange,
                    values: col(g)?,
                },
                Curve {
                    label: "control (flown)",
                    color: blue,
                    values: col(c)?,
                },
                Curve {
                    label: "reference",
                    color: green,
                    values: col(r)?,
                },
            ],
        })
    };
    let attitude = [
        three(
            "angle of attack",
            "deg",
            "cmd_alpha_deg",
            "alpha_deg",
            "ref_alpha_deg",
        )?,
        three(
            "bank angle",
            "deg",
            "cmd_bank_deg",
            "bank_deg",
            "ref_bank_deg",
        )?,
    ];
    let e_path = dir.join("errors.png");
    draw_panels(&e_path, &format!("{title}: tracking errors"), t, &errors, 2)?;
    let a_path = dir.join("attitude.png");
    draw_panels(&a_path, &format!("{title}: AOA and bank"), t, &attitude, 1)?;
    let p_path = dir.join("path.png");
    path_figure(&p_path, title, t, &col, limits)?;
    Ok(vec![e_path, a_path, p_path])
}

/// Figure 7: the truth's heating rate, dynamic pressure and load factor with their limits over
/// time, and altitude against speed inside the corridor's floors.
fn path_figure<'a>(
    path: &Path,
    title: &str,
    t: &[f64],
    col: &dyn Fn(&str) -> Result<&'a [f64], AnalysisError>,
    limits: &PathLimits,
) -> Result<(), AnalysisError> {
    let red = RGBColor(214, 39, 40);
    let blue = RGBColor(31, 119, 180);
    let scaled = |name: &str, k: f64| -> Result<Vec<f64>, AnalysisError> {
        Ok(col(name)?.iter().map(|v| v * k).collect())
    };
    let heat = scaled("heat_rate_w_m2", 1e-3)?;
    let pressure = scaled("dynamic_pressure_pa", 1e-3)?;
    let load = scaled("load_factor", 1.0)?;
    let flat = |v: f64| vec![v; t.len()];
    let (heat_lim, pressure_lim, load_lim) = (
        flat(limits.heat_rate_w_m2 * 1e-3),
        flat(limits.dynamic_pressure_pa * 1e-3),
        flat(limits.load_factor),
    );
    let pair = |title, y_label, values, limit| Panel {
        title,
        y_label,
        curves: vec![
            Curve {
                label: "flown (truth)",
                color: blue,
                values,
            },
            Curve {
                label: "limit",
                color: red,
                values: limit,
            },
        ],
    };
    let panels = [
        pair("heating rate", "kW/m²", &heat, &heat_lim),
        pair("dynamic pressure", "kPa", &pressure, &pressure_lim),
        pair("load factor", "g0", &load, &load_lim),
    ];
    font();
    let root = BitMapBackend::new(path, (1400, 720)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let root = root
        .titled(&format!("{title}: path constraints"), ("sans-serif", 22))
        .map_err(|e| err(path, e))?;
    let areas = root.split_evenly((2, 2));
    for (panel, area) in panels.iter().zip(areas.iter()) {
        time_chart(path, area, panel, t)?;
    }
    corridor(
        path,
        &areas[3],
        col("speed_mps")?,
        col("altitude_m")?,
        limits,
    )?;
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}

/// Altitude against speed, flown, above the corridor's floors (km against km/s).
fn corridor<DB: DrawingBackend>(
    path: &Path,
    area: &DrawingArea<DB, plotters::coord::Shift>,
    speed_mps: &[f64],
    altitude_m: &[f64],
    limits: &PathLimits,
) -> Result<(), AnalysisError>
where
    DB::ErrorType: 'static,
{
    let flown: Vec<(f64, f64)> = speed_mps
        .iter()
        .zip(altitude_m)
        .filter(|(v, h)| v.is_finite() && h.is_finite())
        .map(|(v, h)| (v * 1e-3, h * 1e-3))
        .collect();
    let all = flown.iter().copied().chain(
        limits
            .floors
            .iter()
            .flat_map(|(_, p)| p.iter().map(|(v, h)| (v * 1e-3, h * 1e-3))),
    );
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (x, y) in all.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
    }
    if !(x0 < x1 && y0 < y1) {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let mut chart = ChartBuilder::on(area)
        .caption("velocity–altitude corridor", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(path, e))?;
    chart
        .configure_mesh()
        .x_desc("speed (km/s)")
        .y_desc("altitude (km)")
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(|e| err(path, e))?;
    let blue = RGBColor(31, 119, 180);
    let colors = [RGBColor(214, 39, 40), RGBColor(148, 103, 189)];
    chart
        .draw_series(LineSeries::new(flown, blue.stroke_width(2)))
        .map_err(|e| err(path, e))?
        .label("flown (truth)")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], blue));
    for ((label, points), color) in limits.floors.iter().zip(colors.iter().cycle()) {
        let color = *color;
        chart
            .draw_series(LineSeries::new(
                points.iter().map(|(v, h)| (v * 1e-3, h * 1e-3)),
                color.stroke_width(2),
            ))
            .map_err(|e| err(path, e))?
            .label(*label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
    }
    legend(&mut chart).map_err(|e| err(path, e))
}
