//! Legendre–Gauss points, weights and the Gauss pseudospectral differentiation matrix.
//!
//! Written here rather than taken from a crate because we need the GPM's particular
//! N × (N+1) differentiation matrix (Lagrange basis on −1 and the N Gauss points, evaluated at
//! the Gauss points) and barycentric interpolation on the same supports; both are a few lines on
//! top of the nodes, which Newton's method on P_N gives to machine precision.

/// P_N(x) and P_N'(x) by the three-term recurrence.
fn legendre_and_derivative(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * x * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
    (p1, dp)
}

/// The N Legendre–Gauss points on (−1, 1), ascending, and their quadrature weights
/// (exact for polynomials of degree ≤ 2N − 1).
pub fn gauss_points(n: usize) -> (Vec<f64>, Vec<f64>) {
    assert!(n >= 1, "at least one Gauss point");
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n {
        // Chebyshev-like initial guess, descending in i; Newton converges quadratically.
        let mut xi = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        for _ in 0..100 {
            let (p, dp) = legendre_and_derivative(n, xi);
            let dx = p / dp;
            xi -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        let (_, dp) = legendre_and_derivative(n, xi);
        x[n - 1 - i] = xi;
        w[n - 1 - i] = 2.0 / ((1.0 - xi * xi) * dp * dp);
    }
    (x, w)
}

/// Barycentric weights b_i = 1 / Π_{j≠i} (s_i − s_j) of the support points `s`.
pub fn barycentric_weights(s: &[f64]) -> Vec<f64> {
    (0..s.len())
        .map(|i| {
            let prod: f64 = (0..s.len())
                .filter(|&j| j != i)
                .map(|j| s[i] - s[j])
                .product();
            1.0 / prod
        })
        .collect()
}

/// The GPM differentiation matrix: row k (k = 0..N−1) holds the derivatives at Gauss point
/// τ_{k+1} of the Lagrange basis on the supports (−1, τ_1, …, τ_N), so that
/// Σ_i `D[k][i]` X_i = dX/dτ(τ_{k+1}) for any polynomial X of degree ≤ N.
pub fn differentiation_matrix(tau: &[f64]) -> Vec<Vec<f64>> {
    let mut s = Vec::with_capacity(tau.len() + 1);
    s.push(-1.0);
    s.extend_from_slice(tau);
    let b = barycentric_weights(&s);
    let n = tau.len();
    (1..=n)
        .map(|k| {
            let mut row: Vec<f64> = (0..=n)
                .map(|i| {
                    if i == k {
                        0.0
                    } else {
                        (b[i] / b[k]) / (s[k] - s[i])
                    }
                })
                .collect();
            row[k] = -row.iter().sum::<f64>();
            row
        })
        .collect()
}

/// Barycentric interpolation (second form) of values `y` on supports `s` with weights `b`.
pub fn interpolate(s: &[f64], b: &[f64], y: &[f64], x: f64) -> f64 {
    let mut w = vec![0.0; s.len()];
    interpolation_weights(s, b, x, &mut w);
    w.iter().zip(y).map(|(wi, yi)| wi * yi).sum()
}

/// The second barycentric form's normalized weights at `x`, written into `w` (one per
/// support): the interpolant of any values y is Σ wᵢ yᵢ, so the components of a state are
/// interpolated as dot products with one set of divisions.
pub fn interpolation_weights(s: &[f64], b: &[f64], x: f64, w: &mut [f64]) {
    let mut den = 0.0;
    for i in 0..s.len() {
        let d = x - s[i];
        if d == 0.0 {
            w.fill(0.0);
            w[i] = 1.0;
            return;
        }
        w[i] = b[i] / d;
        den += w[i];
    }
    let inv = den.recip();
    for wi in w.iter_mut() {
        *wi *= inv;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_nodes_and_weights() {
        let (x, w) = gauss_points(2);
        let a = 1.0 / 3f64.sqrt();
        assert!((x[0] + a).abs() < 1e-15 && (x[1] - a).abs() < 1e-15);
        assert!((w[0] - 1.0).abs() < 1e-15 && (w[1] - 1.0).abs() < 1e-15);
        let (x, w) = gauss_points(3);
        let a = (3.0f64 / 5.0).sqrt();
        assert!((x[0] + a).abs() < 1e-15 && x[1].abs() < 1e-15 && (x[2] - a).abs() < 1e-15);
        assert!((w[0] - 5.0 / 9.0).abs() < 1e-15 && (w[1] - 8.0 / 9.0).abs() < 1e-15);
        // N = 5 from Abramowitz & Stegun, Table 25.4.
        let (x, w) = gauss_points(5);
        assert!((x[4] - 0.906_179_845_938_664).abs() < 1e-15);
        assert!((x[3] - 0.538_469_310_105_683).abs() < 1e-15);
        assert!((w[4] - 0.236_926_885_056_189).abs() < 1e-15);
        assert!((w[2] - 0.568_888_888_888_889).abs() < 1e-15);
    }

    #[test]
    fn quadrature_is_exact_to_degree_2n_minus_1() {
        for n in 1..=40 {
            let (x, w) = gauss_points(n);
            for deg in 0..2 * n {
                let q: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(deg as i32)).sum();
                let exact = if deg % 2 == 1 {
                    0.0
                } else {
                    2.0 / (deg as f64 + 1.0)
                };
                assert!(
                    (q - exact).abs() < 1e-13,
                    "n {n} degree {deg}: {q} vs {exact}"
                );
            }
        }
    }

    #[test]
    fn differentiation_matrix_is_exact_to_degree_n() {
        for n in 1..=20 {
            let (tau, _) = gauss_points(n);
            let d = differentiation_matrix(&tau);
            let mut s = vec![-1.0];
            s.extend_from_slice(&tau);
            for deg in 0..=n {
                for (k, row) in d.iter().enumerate() {
                    let approx: f64 = row
                        .iter()
                        .zip(&s)
                        .map(|(d, s)| d * s.powi(deg as i32))
                        .sum();
                    let exact = if deg == 0 {
                        0.0
                    } else {
                        deg as f64 * tau[k].powi(deg as i32 - 1)
                    };
                    assert!(
                        (approx - exact).abs() < 1e-13 * (1.0 + exact.abs()),
                        "n {n} degree {deg} row {k}: {approx} vs {exact}"
                    );
                }
            }
        }
    }

    #[test]
    fn interpolation_reproduces_polynomials() {
        let (tau, _) = gauss_points(7);
        let mut s = vec![-1.0];
        s.extend_from_slice(&tau);
        s.push(1.0);
        let b = barycentric_weights(&s);
        let p = |x: f64| 3.0 * x.powi(8) - x.powi(5) + 0.5 * x - 2.0;
        let y: Vec<f64> = s.iter().map(|&x| p(x)).collect();
        for k in 0..=50 {
            let x = -1.0 + 2.0 * k as f64 / 50.0;
            assert!((interpolate(&s, &b, &y, x) - p(x)).abs() < 1e-13);
        }
    }
}
