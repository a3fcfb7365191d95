//! A general unscented Kalman filter over fixed-size nalgebra types (Merwe scaled sigma
//! points, additive process and measurement noise).
//!
//! Written here rather than taken from a crate: the estimator needs fixed-size types (no
//! allocation in the 10 Hz loop), covariance guards and innovation gating, which the Rust
//! filter crates on offer do not combine.

use nalgebra::{SMatrix, SVector};

/// Merwe scaled sigma-point parameters (Van der Merwe 2004).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SigmaParams {
    /// Spread α, in (0, 1]. docs/numerics.md: 0.1…1 for 12 states; α = 1e-3 gives weights of
    /// ±1e6 that cancel badly.
    pub alpha: f64,
    /// Prior-distribution parameter β (2 is optimal for Gaussians).
    pub beta: f64,
    /// Secondary scaling κ (3 − n is a common choice; 0 keeps the weights positive here).
    pub kappa: f64,
}

impl Default for SigmaParams {
    fn default() -> Self {
        Self {
            alpha: 0.5,
            beta: 2.0,
            kappa: 0.0,
        }
    }
}

/// Why a filter step was refused. The filter keeps its previous state in every case.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum UkfError {
    /// The covariance could not be factored even after symmetrizing and adding jitter.
    #[error("covariance is not positive definite ({0})")]
    NotPositiveDefinite(&'static str),
    /// A propagated or updated quantity was not finite.
    #[error("non-finite value in the {0}")]
    NonFinite(&'static str),
    /// The measurement's normalized innovation squared exceeded the gate.
    #[error("measurement rejected as an outlier: NIS {nis:.1} > gate {gate:.1}")]
    Outlier {
        /// Normalized innovation squared νᵀS⁻¹ν.
        nis: f64,
        /// The gate it exceeded.
        gate: f64,
    },
}

/// What an accepted update did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct UpdateInfo {
    /// Normalized innovation squared νᵀS⁻¹ν (χ² with M degrees of freedom when consistent).
    pub nis: f64,
}

/// The filter: state estimate, covariance and noise covariances.
#[derive(Debug, Clone)]
pub struct Ukf<const N: usize, const M: usize> {
    /// State estimate.
    pub x: SVector<f64, N>,
    /// State covariance.
    pub p: SMatrix<f64, N, N>,
    /// Process noise covariance (added once per prediction).
    pub q: SMatrix<f64, N, N>,
    /// Measurement noise covariance.
    pub r: SMatrix<f64, M, M>,
    /// Gate on the normalized innovation squared; `f64::INFINITY` disables gating.
    pub nis_gate: f64,
    params: SigmaParams,
    lambda: f64,
    wm: [f64; 2],
    wc: [f64; 2],
    /// Sigma-point storage reused across periods (no allocation in the loop).
    pts: Vec<SVector<f64, N>>,
    /// Measurement sigma points, reused likewise.
    zs: Vec<SVector<f64, M>>,
    /// The scaled factor √(n+λ)·chol(P) of the last update's positive-definiteness check,
    /// with the P it belongs to: the next prediction draws its points from the same P.
    factor: Option<(SMatrix<f64, N, N>, SMatrix<f64, N, N>)>,
}

impl<const N: usize, const M: usize> Ukf<N, M> {
    /// A filter at `x0` with covariance `p0`.
    pub fn new(
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
        q: SMatrix<f64, N, N>,
        r: SMatrix<f64, M, M>,
        params: SigmaParams,
    ) -> Self {
        let n = N as f64;
        let lambda = params.alpha * params.alpha * (n + params.kappa) - n;
        let w0 = lambda / (n + lambda);
        let wi = 0.5 / (n + lambda);
        Self {
            x: x0,
            p: p0,
            q,
            r,
            nis_gate: f64::INFINITY,
            params,
            lambda,
            wm: [w0, wi],
            wc: [w0 + 1.0 - params.alpha * params.alpha + params.beta, wi],
            pts: Vec::with_capacity(2 * N + 1),
            zs: Vec::with_capacity(2 * N + 1),
            factor: None,
        }
    }

    /// The sigma-point parameters.
    pub fn params(&self) -> SigmaParams {
        self.params
    }

    /// Standard deviations of the state (√diag P).
    pub fn std_dev(&self) -> SVector<f64, N> {
        SVector::from_fn(|i, _| self.p[(i, i)].max(0.0).sqrt())
    }

    /// Lower Cholesky factor of (n + λ)P, repairing a slightly indefinite P by symmetrizing
    /// and adding growing jitter.
    fn sqrt_scaled(&self) -> Result<SMatrix<f64, N, N>, UkfError> {
        if let Some((p, l)) = &self.factor
            && p.as_slice() == self.p.as_slice()
        {
            return Ok(*l);
        }
        let mut p = (self.p + self.p.transpose()) * 0.5;
        let scale = p
            .diagonal()
            .iter()
            .fold(0.0f64, |a, v| a.max(v.abs()))
            .max(1e-300);
        for attempt in 0..6 {
            if let Some(c) = (p * (N as f64 + self.lambda)).cholesky() {
                return Ok(c.l());
            }
            let jitter = scale * 1e-12 * 100f64.powi(attempt);
            for i in 0..N {
                p[(i, i)] += jitter;
            }
        }
        Err(UkfError::NotPositiveDefinite("sigma points"))
    }

    fn sigma_points(&self, pts: &mut Vec<SVector<f64, N>>) -> Result<(), UkfError> {
        let l = self.sqrt_scaled()?;
        pts.clear();
        pts.push(self.x);
        for i in 0..N {
            pts.push(self.x + l.column(i));
        }
        for i in 0..N {
            pts.push(self.x - l.column(i));
        }
        Ok(())
    }

    fn weight(&self, k: usize, w: &[f64; 2]) -> f64 {
        if k == 0 { w[0] } else { w[1] }
    }

    /// Time update with the transition x_k = f(x_{k−1}) + w.
    pub fn predict<F>(&mut self, mut f: F) -> Result<(), UkfError>
    where
        F: FnMut(&SVector<f64, N>) -> SVector<f64, N>,
    {
        self.predict_batch(|pts| {
            for p in pts.iter_mut() {
                *p = f(p);
            }
        })
    }

    /// [`Ukf::predict`] with the transition applied to all sigma points at once, in place:
    /// the mean's point first, then x + √((n+λ)P) eᵢ, then x − √((n+λ)P) eᵢ. A transition
    /// that can share work between points (points equal in some components) does it here.
    pub fn predict_batch<F>(&mut self, f: F) -> Result<(), UkfError>
    where
        F: FnOnce(&mut [SVector<f64, N>]),
    {
        let mut pts = std::mem::take(&mut self.pts);
        let drawn = self.sigma_points(&mut pts);
        let out = drawn.and_then(|()| {
            f(&mut pts);
            self.predict_from(&pts)
        });
        self.pts = pts;
        out
    }

    fn predict_from(&mut self, pts: &[SVector<f64, N>]) -> Result<(), UkfError> {
        let mut x = SVector::<f64, N>::zeros();
        for (k, p) in pts.iter().enumerate() {
            x += p * self.weight(k, &self.wm);
        }
        // The weighted outer products are most of a period's arithmetic: accumulate the lower
        // triangle only (plain arrays: nalgebra's views cost more than the sums here) and
        // mirror it, which also makes the result exactly symmetric.
        let mut acc = [[0.0f64; N]; N];
        for (k, p) in pts.iter().enumerate() {
            let d: [f64; N] = std::array::from_fn(|i| p[i] - x[i]);
            let w = self.weight(k, &self.wc);
            for (j, col) in acc.iter_mut().enumerate() {
                let wd = w * d[j];
                for i in j..N {
                    col[i] += wd * d[i];
                }
            }
        }
        let mut cov = SMatrix::<f64, N, N>::zeros();
        for j in 0..N {
            for i in j..N {
                let c = acc[j][i] + 0.5 * (self.q[(i, j)] + self.q[(j, i)]);
                cov[(i, j)] = c;
                cov[(j, i)] = c;
            }
        }
        if !all_finite(x.as_slice()) || !all_finite(cov.as_slice()) {
            return Err(UkfError::NonFinite("prediction"));
        }
        self.x = x;
        self.p = cov;
        Ok(())
    }

    /// Measurement update with z = h(x) + v.
    pub fn update<H>(&mut self, z: &SVector<f64, M>, mut h: H) -> Result<UpdateInfo, UkfError>
    where
        H: FnMut(&SVector<f64, N>) -> SVector<f64, M>,
    {
        let mut pts = std::mem::take(&mut self.pts);
        let mut zs = std::mem::take(&mut self.zs);
        let drawn = self.sigma_points(&mut pts);
        let out = drawn.and_then(|()| self.update_from(&pts, &mut zs, z, &mut h));
        self.pts = pts;
        self.zs = zs;
        out
    }

    fn update_from<H>(
        &mut self,
        pts: &[SVector<f64, N>],
        zs: &mut Vec<SVector<f64, M>>,
        z: &SVector<f64, M>,
        h: &mut H,
    ) -> Result<UpdateInfo, UkfError>
    where
        H: FnMut(&SVector<f64, N>) -> SVector<f64, M>,
    {
        zs.clear();
        zs.extend(pts.iter().map(h));
        let mut zm = SVector::<f64, M>::zeros();
        for (k, zk) in zs.iter().enumerate() {
            zm += zk * self.weight(k, &self.wm);
        }
        let mut s = self.r;
        let mut pxz = SMatrix::<f64, N, M>::zeros();
        for (k, (xk, zk)) in pts.iter().zip(zs.iter()).enumerate() {
            let dz = zk - zm;
            let dx = xk - self.x;
            let wc = self.weight(k, &self.wc);
            s.ger(wc, &dz, &dz, 1.0);
            pxz.ger(wc, &dx, &dz, 1.0);
        }
        self.finish_update(z, &zm, &pxz, s)
    }

    /// Measurement update with a linear measurement z = H x + v (eq. 16's navigation
    /// measurement is one). The unscented transform of a linear map is exact (the weighted
    /// sigma-point spread reproduces P), so this is the update the sigma points would give,
    /// S = H P Hᵀ + R and P_xz = P Hᵀ, without drawing and mapping them.
    pub fn update_linear(
        &mut self,
        z: &SVector<f64, M>,
        hm: &SMatrix<f64, M, N>,
    ) -> Result<UpdateInfo, UkfError> {
        // H of a navigation fix selects states: its products are formed over its nonzero
        // entries only (the zeros' products add nothing), three quarters of the work saved.
        let mut pxz = SMatrix::<f64, N, M>::zeros();
        let mut s = self.r;
        let mut zm = SVector::<f64, M>::zeros();
        for j in 0..N {
            for i in 0..M {
                let h = hm[(i, j)];
                if h != 0.0 {
                    for r in 0..N {
                        pxz[(r, i)] += self.p[(r, j)] * h;
                    }
                    zm[i] += h * self.x[j];
                }
            }
        }
        for j in 0..N {
            for i in 0..M {
                let h = hm[(i, j)];
                if h != 0.0 {
                    for c in 0..M {
                        s[(i, c)] += h * pxz[(j, c)];
                    }
                }
            }
        }
        self.finish_update(z, &zm, &pxz, s)
    }

    /// The Kalman gain and the state and covariance update from the predicted measurement
    /// `zm`, the cross covariance `pxz` and the innovation covariance `s`, with the gate and
    /// the positive-definiteness checks.
    fn finish_update(
        &mut self,
        z: &SVector<f64, M>,
        zm: &SVector<f64, M>,
        pxz: &SMatrix<f64, N, M>,
        s: SMatrix<f64, M, M>,
    ) -> Result<UpdateInfo, UkfError> {
        let s = (s + s.transpose()) * 0.5;
        let chol = s
            .cholesky()
            .ok_or(UkfError::NotPositiveDefinite("innovation covariance"))?;
        let innov = z - zm;
        let nis = innov.dot(&chol.solve(&innov));
        if !nis.is_finite() {
            return Err(UkfError::NonFinite("innovation"));
        }
        if nis > self.nis_gate {
            return Err(UkfError::Outlier {
                nis,
                gate: self.nis_gate,
            });
        }
        // K = Pxz S⁻¹, via the factor: Kᵀ = S⁻¹ Pxzᵀ.
        let k = chol.solve(&pxz.transpose()).transpose();
        let x = self.x + k * innov;
        // P − K S Kᵀ = P − K P_xzᵀ (K S = P_xz): one product fewer.
        let kp = k * pxz.transpose();
        let mut p = self.p;
        for j in 0..N {
            for i in j..N {
                let c = p[(i, j)] - 0.5 * (kp[(i, j)] + kp[(j, i)]);
                p[(i, j)] = c;
                p[(j, i)] = c;
            }
        }
        if !all_finite(x.as_slice()) || !all_finite(p.as_slice()) {
            return Err(UkfError::NonFinite("update"));
        }
        let Some(chol_p) = p.cholesky() else {
            return Err(UkfError::NotPositiveDefinite("updated covariance"));
        };
        self.factor = Some((p, chol_p.l() * (N as f64 + self.lambda).sqrt()));
        self.x = x;
        self.p = p;
        Ok(UpdateInfo { nis })
    }
}

fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// χ² quantile used as the default innovation gate for 4 measurements: P(χ²₄ > 30) ≈ 4.7e-6.
pub const NIS_GATE_4DOF: f64 = 30.0;

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2x4, Matrix4, Vector2, Vector4};

    /// On a linear system the unscented transform is exact, so the UKF must reproduce the
    /// Kalman filter.
    #[test]
    fn equals_the_kalman_filter_on_a_linear_system() {
        let a = Matrix4::new(
            1.0, 0.1, 0.0, 0.0, //
            0.0, 1.0, 0.1, 0.0, //
            0.0, 0.0, 0.9, 0.05, //
            0.02, 0.0, -0.1, 0.95,
        );
        let hm = Matrix2x4::new(1.0, 0.0, 0.3, 0.0, 0.0, 0.5, 0.0, 1.0);
        let q = Matrix4::from_diagonal(&Vector4::new(1e-3, 2e-3, 1e-2, 5e-3));
        let r = nalgebra::Matrix2::new(0.04, 0.01, 0.01, 0.09);
        let x0 = Vector4::new(1.0, -0.5, 0.2, 0.0);
        let p0 = Matrix4::from_diagonal(&Vector4::new(1.0, 0.5, 0.2, 0.3));
        for params in [
            SigmaParams::default(),
            SigmaParams {
                alpha: 0.1,
                beta: 2.0,
                kappa: 0.0,
            },
            SigmaParams {
                alpha: 1.0,
                beta: 0.0,
                kappa: 1.0,
            },
        ] {
            let mut ukf = Ukf::<4, 2>::new(x0, p0, q, r, params);
            let (mut x, mut p) = (x0, p0);
            for k in 0..50 {
                let z = Vector2::new((k as f64 * 0.3).sin(), (k as f64 * 0.17).cos());
                ukf.predict(|x| a * x).unwrap();
                x = a * x;
                p = a * p * a.transpose() + q;
                let mut linear = ukf.clone();
                ukf.update(&z, |x| hm * x).unwrap();
                linear.update_linear(&z, &hm).unwrap();
                assert!((linear.x - ukf.x).norm() < 1e-12, "step {k}");
                assert!((linear.p - ukf.p).norm() < 1e-12, "step {k}");
                let s = hm * p * hm.transpose() + r;
                let kg = p * hm.transpose() * s.try_inverse().unwrap();
                x += kg * (z - hm * x);
                p = (Matrix4::identity() - kg * hm) * p;
                assert!((ukf.x - x).norm() < 1e-9, "step {k}: {} vs {}", ukf.x, x);
                assert!((ukf.p - p).norm() < 1e-9, "step {k}");
            }
        }
    }

    #[test]
    fn rejects_an_outlier_and_keeps_its_state() {
        let mut ukf = Ukf::<2, 1>::new(
            SVector::from([0.0, 0.0]),
            SMatrix::identity(),
            SMatrix::identity() * 1e-3,
            SMatrix::from_element(0.01),
            SigmaParams::default(),
        );
        ukf.nis_gate = 20.0;
        let before = (ukf.x, ukf.p);
        let err = ukf
            .update(&SVector::from([1e3]), |x| SVector::from([x[0]]))
            .unwrap_err();
        assert!(matches!(err, UkfError::Outlier { .. }), "{err}");
        assert_eq!((ukf.x, ukf.p), before);
        // A sane measurement afterwards is taken.
        ukf.update(&SVector::from([0.5]), |x| SVector::from([x[0]]))
            .unwrap();
        assert!((ukf.x[0] - 0.5 / 1.01).abs() < 1e-12);
    }

    #[test]
    fn repairs_a_near_singular_covariance_and_reports_a_broken_one() {
        let mut ukf = Ukf::<3, 1>::new(
            SVector::from([1.0, 2.0, 3.0]),
            SMatrix::identity(),
            SMatrix::zeros(),
            SMatrix::from_element(0.1),
            SigmaParams::default(),
        );
        // Rank-deficient by rounding: two identical rows/columns and a tiny negative eigenvalue.
        ukf.p = SMatrix::<f64, 3, 3>::new(1.0, 1.0, 0.0, 1.0, 1.0 - 1e-14, 0.0, 0.0, 0.0, 1.0);
        ukf.predict(|x| *x).expect("repaired by jitter");
        assert!(ukf.p.iter().all(|v| v.is_finite()));
        // A covariance with a large negative eigenvalue is reported, not used.
        ukf.p = SMatrix::<f64, 3, 3>::from_diagonal(&SVector::from([1.0, -1.0, 1.0]));
        let before = ukf.x;
        assert!(matches!(
            ukf.predict(|x| *x),
            Err(UkfError::NotPositiveDefinite(_))
        ));
        assert_eq!(ukf.x, before);
        // A transition that returns NaN is reported too.
        ukf.p = SMatrix::identity();
        assert!(matches!(
            ukf.predict(|_| SVector::from([f64::NAN; 3])),
            Err(UkfError::NonFinite(_))
        ));
        assert_eq!(ukf.x, before);
    }
}
