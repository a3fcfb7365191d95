//! `reentry simulate`: the point-mass model open loop at constant AOA and bank.

use crate::outln;
use crate::output::{Outcome, Stop};
use reentry::dynamics::EntryState;
use reentry::dynamics::open_loop::{OpenLoopSettings, fly_constant_attitude};
use reentry::vehicle::{CoeffFactors, Vehicle};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct Args {
    /// Constant angle of attack, deg.
    #[arg(long, default_value_t = 15.0, allow_negative_numbers = true)]
    alpha_deg: f64,
    /// Constant bank angle, deg (positive turns right).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    bank_deg: f64,
    /// The flight ends when the altitude falls through this, m.
    #[arg(long, default_value_t = 24_000.0)]
    final_altitude_m: f64,
    /// Integration step, s.
    #[arg(long, default_value_t = 0.1)]
    dt_s: f64,
    /// Give up after this flight time, s.
    #[arg(long, default_value_t = 5000.0)]
    max_time_s: f64,
    /// Vehicle overrides (TOML with the fields of docs/vehicle.md).
    #[arg(long)]
    vehicle: Option<PathBuf>,
}

fn load_vehicle(path: Option<&PathBuf>) -> Result<Vehicle, String> {
    match path {
        None => Ok(Vehicle::default()),
        Some(p) => {
            let (name, text) = crate::output::read(p)?;
            Vehicle::from_toml(&name, &text).map_err(|e| e.to_string())
        }
    }
}

pub fn run(a: Args) -> Outcome {
    let vehicle = load_vehicle(a.vehicle.as_ref())?;
    for (name, v) in [("--dt-s", a.dt_s), ("--max-time-s", a.max_time_s)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Stop::Error(format!(
                "{name} must be a positive number, got {v}"
            )));
        }
    }
    let settings = OpenLoopSettings {
        alpha_rad: a.alpha_deg.to_radians(),
        sigma_rad: a.bank_deg.to_radians(),
        dt_s: a.dt_s,
        final_altitude_m: a.final_altitude_m,
        max_time_s: a.max_time_s,
    };
    let flight = fly_constant_attitude(
        &vehicle,
        &EntryState::default(),
        &CoeffFactors::NOMINAL,
        &settings,
    );
    let f = &flight.final_state;
    let h = a.final_altitude_m;
    if flight.reached_final_altitude {
        outln!("reached {h:.0} m after {:.2} s", flight.time_s);
    } else {
        outln!(
            "did not reach {h:.0} m within {:.0} s (altitude {:.0} m)",
            flight.time_s,
            f.altitude_m
        );
    }
    outln!("final speed          {:10.2} m/s", f.speed_mps);
    outln!("final longitude      {:10.4} deg", f.longitude_deg);
    outln!("final latitude       {:10.4} deg", f.latitude_deg);
    outln!("final flight path    {:10.4} deg", f.flight_path_deg);
    outln!("final heading        {:10.4} deg", f.heading_deg);
    outln!(
        "max heating rate     {:10.1} kW/m^2",
        flight.max_heat_rate_w_m2 / 1e3
    );
    outln!(
        "max dynamic pressure {:10.1} kPa",
        flight.max_dynamic_pressure_pa / 1e3
    );
    outln!("max load factor      {:10.3} g0", flight.max_load_factor);
    Ok(())
}
