//! The scalar type the models are written over, so that one right-hand side serves plain
//! simulation (`f64`) and exact Jacobians (forward-mode dual numbers from `num-dual`).

use num_dual::DualNum;

/// A real number or a forward-mode dual number over `f64`.
pub trait Real: DualNum<Primitive = f64> + Copy {}

impl<T: DualNum<Primitive = f64> + Copy> Real for T {}

/// Lift a constant into `T`.
#[inline(always)]
pub fn c<T: Real>(x: f64) -> T {
    T::from(x)
}

/// Largest argument for which [`exp_small`] and [`sin_cos_small`] may be used: their
/// truncation errors there are below 2e-21, under f64 rounding.
pub const SERIES_MAX: f64 = 0.02;

/// True when every increment lies within [`SERIES_MAX`]: the test each model's `shifted`
/// makes before carrying its terms, falling back to library calls otherwise.
#[inline]
pub fn series_fits(increments: &[f64]) -> bool {
    increments.iter().all(|x| x.abs() <= SERIES_MAX)
}

/// e^x for |x| ≤ [`SERIES_MAX`], Taylor to x⁸ (remainder below x⁹/9! ≈ 1.4e-21).
///
/// With [`sin_cos_small`] this carries a model's transcendental terms from one state to a
/// nearby one (an integrator's later stages from its first) by the addition theorems, at a
/// fraction of a library call's cost.
#[inline]
pub fn exp_small(x: f64) -> f64 {
    // Horner with the reciprocal factorials as constants: no division in the chain.
    const C: [f64; 8] = [
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5040.0,
        1.0 / 40320.0,
    ];
    let mut e = C[7];
    for c in C[..7].iter().rev() {
        e = e * x + c;
    }
    e * x + 1.0
}

/// (sin x, cos x) for |x| ≤ [`SERIES_MAX`], Taylor to x⁹ and x⁸ (remainders below 3e-24).
#[inline]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    const S: [f64; 5] = [1.0, -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
    const C: [f64; 5] = [1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40320.0];
    let x2 = x * x;
    let s = x * ((((S[4] * x2 + S[3]) * x2 + S[2]) * x2 + S[1]) * x2 + S[0]);
    let c = (((C[4] * x2 + C[3]) * x2 + C[2]) * x2 + C[1]) * x2 + C[0];
    (s, c)
}

/// (sin, cos) of a + δ from (sin a, cos a) and a small δ, by the angle-addition theorem.
#[inline]
pub fn rotate_small((sa, ca): (f64, f64), delta: f64) -> (f64, f64) {
    let (sd, cd) = sin_cos_small(delta);
    (sa * cd + ca * sd, ca * cd - sa * sd)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn series_match_the_library_up_to_the_bound() {
        for k in -200..=200 {
            let x = SERIES_MAX * k as f64 / 200.0;
            assert!((exp_small(x) - x.exp()).abs() <= 2.5e-16, "exp {x}");
            let (s, c) = sin_cos_small(x);
            assert!((s - x.sin()).abs() <= 1e-17 + 1e-16 * x.abs(), "sin {x}");
            assert!((c - x.cos()).abs() <= 1.2e-16, "cos {x}");
            let a = 1.3 + 7.0 * x;
            let (sr, cr) = rotate_small(a.sin_cos(), x);
            let (se, ce) = (a + x).sin_cos();
            assert!(
                (sr - se).abs() <= 4e-16 && (cr - ce).abs() <= 4e-16,
                "rotate {x}"
            );
        }
    }
}
