//! The terminal footprint: east/north position errors of the completed runs, successes and
//! misses apart, with the sample-covariance 1σ and 3σ ellipses.

use super::*;

/// Mean and sample covariance of 2-D points (None for fewer than three points).
fn mean_cov(pts: &[(f64, f64)]) -> Option<((f64, f64), [f64; 3])> {
    let n = pts.len();
    if n < 3 {
        return None;
    }
    let nf = n as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / nf;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / nf;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for (x, y) in pts {
        sxx += (x - mx) * (x - mx);
        sxy += (x - mx) * (y - my);
        syy += (y - my) * (y - my);
    }
    let d = nf - 1.0;
    Some(((mx, my), [sxx / d, sxy / d, syy / d]))
}

/// The k-sigma ellipse {μ + k Σ^{1/2} u : |u| = 1} of a 2-D covariance [σxx, σxy, σyy].
pub fn ellipse(mean: (f64, f64), cov: [f64; 3], k: f64, samples: usize) -> Vec<(f64, f64)> {
    let [a, b, c] = cov;
    // Eigen-decomposition of the symmetric 2×2 matrix in closed form.
    let half_tr = 0.5 * (a + c);
    let disc = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = ((half_tr + disc).max(0.0), (half_tr - disc).max(0.0));
    let theta = 0.5 * (2.0 * b).atan2(a - c);
    let (s, co) = theta.sin_cos();
    (0..=samples)
        .map(|i| {
            let t = std::f64::consts::TAU * i as f64 / samples as f64;
            let (u, v) = (k * l1.sqrt() * t.cos(), k * l2.sqrt() * t.sin());
            (mean.0 + co * u - s * v, mean.1 + s * u + co * v)
        })
        .collect()
}

pub(super) struct Footprint {
    /// (east, north) of successes and of completed misses, m.
    pub(super) hits: Vec<(f64, f64)>,
    pub(super) misses: Vec<(f64, f64)>,
    /// Runs that did not complete (no footprint point).
    pub(super) not_shown: usize,
}

impl Figure for Footprint {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Draw {
        root.fill(&WHITE).map_err(e)?;
        let title = "terminal footprint: position error at the reference's final point";
        let all: Vec<(f64, f64)> = self.hits.iter().chain(&self.misses).copied().collect();
        let Some((mean, cov)) = mean_cov(&all) else {
            return no_data(
                root,
                title,
                &format!(
                    "fewer than three runs completed ({} did not and are not shown)",
                    self.not_shown
                ),
            );
        };
        let e1 = ellipse(mean, cov, 1.0, 120);
        let e3 = ellipse(mean, cov, 3.0, 120);
        // Equal scales on both axes, so the ellipses keep their shape.
        let (x0, x1) = span(all.iter().chain(&e3).map(|p| p.0)).unwrap_or((-1.0, 1.0));
        let (y0, y1) = span(all.iter().chain(&e3).map(|p| p.1)).unwrap_or((-1.0, 1.0));
        let half = 0.5 * (x1 - x0).max(y1 - y0);
        let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
        let subtitle = format!(
            "{} completed runs ({} successes){}; mean ({:.1}, {:.1}) m, σ_E {:.1} m, σ_N {:.1} m",
            all.len(),
            self.hits.len(),
            if self.not_shown > 0 {
                format!(", {} that did not complete not shown", self.not_shown)
            } else {
                String::new()
            },
            mean.0,
            mean.1,
            cov[0].sqrt(),
            cov[2].sqrt()
        );
        let root = root.titled(title, ("sans-serif", 20)).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(subtitle, ("sans-serif", 14))
            .margin(12)
            .margin_right(36)
            .x_label_area_size(40)
            .y_label_area_size(80)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("east error (m)")
            .y_desc("north error (m)")
            .label_style(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        chart
            .draw_series(
                self.hits
                    .iter()
                    .map(|p| Circle::new(*p, 3, BLUE.mix(0.7).filled())),
            )
            .map_err(e)?
            .label("success")
            .legend(|(x, y)| Circle::new((x + 8, y), 3, BLUE.filled()));
        chart
            .draw_series(
                self.misses
                    .iter()
                    .map(|p| TriangleMarker::new(*p, 4, RED.filled())),
            )
            .map_err(e)?
            .label("completed, missed a criterion")
            .legend(|(x, y)| TriangleMarker::new((x + 8, y), 4, RED.filled()));
        for (pts, color, label) in [
            (e1, GREEN, "1σ ellipse (39 % of a normal)"),
            (e3, ORANGE, "3σ ellipse (98.9 %)"),
        ] {
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(e)?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], color));
        }
        legend(&mut chart)
    }
}
