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
