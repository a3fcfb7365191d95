//! Fixed-step classical RK4 with event location.
//!
//! Fixed steps keep a closed-loop run deterministic and cheap (controllers run at fixed rates
//! anyway); an event (a zero of g(t, x), e.g. altitude − 24 km) found inside a step is located
//! by re-integrating that step with a shorter step τ and solving g(x(τ)) = 0 by the Illinois
//! variant of regula falsi, so the located state is an RK4 state, not an interpolant.

use nalgebra::SVector;

/// One classical RK4 step of size `h` from (t, x).
#[inline]
pub fn rk4_step<const N: usize, F>(
    f: &mut F,
    t: f64,
    x: &SVector<f64, N>,
    h: f64,
) -> SVector<f64, N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &(x + k1 * (0.5 * h)));
    let k3 = f(t + 0.5 * h, &(x + k2 * (0.5 * h)));
    let k4 = f(t + h, &(x + k3 * h));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0)
}

/// A located zero of the event function.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EventCrossing<const N: usize> {
    /// Time of the crossing, s.
    pub t: f64,
    /// State at the crossing.
    pub x: SVector<f64, N>,
}

/// The outcome of [`propagate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Propagation<const N: usize> {
    /// Final time: the event time, or `t_max`, or where the state stopped being finite.
    pub t: f64,
    /// Final state.
    pub x: SVector<f64, N>,
    /// The event, if it occurred.
    pub event: Option<EventCrossing<N>>,
    /// Number of full steps taken.
    pub steps: usize,
    /// False when a non-finite state ended the propagation.
    pub finite: bool,
}

/// Integrate ẋ = f(t, x) from (t0, x0) with step `h` until `t_max` or until `event` changes
/// sign from its initial side (a zero located to |g| ≤ `event_tol`). `observe` sees every
/// accepted (t, x), the initial and final ones included.
#[allow(clippy::too_many_arguments)]
pub fn propagate<const N: usize, F, G, O>(
    mut f: F,
    t0: f64,
    x0: SVector<f64, N>,
    h: f64,
    t_max: f64,
    mut event: G,
    event_tol: f64,
    mut observe: O,
) -> Propagation<N>
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    G: FnMut(f64, &SVector<f64, N>) -> f64,
    O: FnMut(f64, &SVector<f64, N>),
{
    let mut t = t0;
    let mut x = x0;
    let mut g = event(t, &x);
    let mut steps = 0;
    observe(t, &x);
    while t < t_max {
        let step = h.min(t_max - t);
        let xn = rk4_step(&mut f, t, &x, step);
        if !xn.iter().all(|v| v.is_finite()) {
            return Propagation {
                t,
                x,
                event: None,
                steps,
                finite: false,
            };
        }
        let gn = event(t + step, &xn);
        if g != 0.0 && (gn == 0.0 || gn.signum() != g.signum()) {
            let (tau, xe) = locate(&mut f, &mut event, t, &x, g, step, xn, gn, event_tol);
            let te = t + tau;
            observe(te, &xe);
            return Propagation {
                t: te,
                x: xe,
                event: Some(EventCrossing { t: te, x: xe }),
                steps,
                finite: true,
            };
        }
        t += step;
        x = xn;
        g = gn;
        steps += 1;
        observe(t, &x);
    }
    Propagation {
        t,
        x,
        event: None,
        steps,
        finite: true,
    }
}

#[allow(clippy::too_many_arguments)]
fn locate<const N: usize, F, G>(
    f: &mut F,
    event: &mut G,
    t: f64,
    x: &SVector<f64, N>,
    g0: f64,
    h: f64,
    x1: SVector<f64, N>,
    g1: f64,
    tol: f64,
) -> (f64, SVector<f64, N>)
where
    F: FnMut(f64, &SVector<f64, N>) -> SVector<f64, N>,
    G: FnMut(f64, &SVector<f64, N>) -> f64,
{
    // Bracket [a, b] in step length with g(a)·g(b) ≤ 0.
    let (mut a, mut ga) = (0.0, g0);
    let (mut b, mut gb, mut xb) = (h, g1, x1);
    let mut side = 0i8;
    for _ in 0..100 {
        if gb.abs() <= tol || (b - a) <= 1e-12 * h.abs().max(1.0) {
            break;
        }
        let tau = (a * gb - b * ga) / (gb - ga);
        let tau = if tau > a && tau < b {
            tau
        } else {
            0.5 * (a + b)
        };
        let xt = rk4_step(f, t, x, tau);
        let gt = event(t + tau, &xt);
        if gt.abs() <= tol {
            return (tau, xt);
        }
        if gt.signum() == gb.signum() {
            b = tau;
            gb = gt;
            xb = xt;
            if side == -1 {
                ga *= 0.5;
            }
            side = -1;
        } else {
            a = tau;
            ga = gt;
            if side == 1 {
                gb *= 0.5;
            }
            side = 1;
        }
    }
    (b, xb)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_event_at_quarter_period() {
        // x'' = −x from (1, 0): x crosses zero at t = π/2.
        let f = |_t: f64, x: &SVector<f64, 2>| SVector::<f64, 2>::new(x[1], -x[0]);
        let p = propagate(
            f,
            0.0,
            SVector::<f64, 2>::new(1.0, 0.0),
            1e-3,
            10.0,
            |_t, x| x[0],
            1e-13,
            |_, _| {},
        );
        let e = p.event.expect("event");
        assert!((e.t - std::f64::consts::FRAC_PI_2).abs() < 1e-11, "{}", e.t);
        assert!(e.x[0].abs() <= 1e-13);
    }
}
