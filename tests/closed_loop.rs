//! The paper's three closed-loop scenarios (section 4) against its figures.

use reentry::simulation::{FlightOutcome, PaperScenario, fly};
use reentry::trajectory::Status;
use reentry::trajectory::reentry::{Plan, paper_offline, plan};
use std::sync::OnceLock;

fn offline() -> &'static Plan {
    static P: OnceLock<Plan> = OnceLock::new();
    P.get_or_init(|| {
        let (problem, spec, guess, settings) = paper_offline();
        let p = plan(&problem, &spec, &guess, &settings).expect("offline plan");
        assert_eq!(p.reference.status, Status::Converged);
        p
    })
}

fn run(s: PaperScenario) -> FlightOutcome {
    let mut cfg = s.config();
    let env = |k: &str| std::env::var(k).ok().and_then(|v| v.parse::<f64>().ok());
    if std::env::var("P_NOERR").is_ok() {
        cfg.truth_eta = reentry::vehicle::CoeffFactors::NOMINAL;
    }
    if std::env::var("P_NOEVENT").is_ok() {
        cfg.replan.event = None;
    }
    if let Some(x) = env("P_THR") {
        if let Some(e) = cfg.replan.event.as_mut() {
            e.threshold = x;
        }
    }
    if std::env::var("P_NOEST").is_ok() {
        cfg.guidance.use_estimates = false;
    }
    if let Some(x) = env("P_NAVSIG") {
        cfg.estimator.position_sigma_m = x;
    }
    if std::env::var("P_FROZEN").is_ok() {
        cfg.guidance.gain_mode = reentry::simulation::GainMode::Frozen;
        cfg.guidance.knot_spacing_s = 20.0;
    }
    if let Some(x) = env("P_TPOS") {
        cfg.guidance.terminal_weights.position_m = x;
        cfg.guidance.terminal_weights.radius_m = x;
    }
    if let Some(x) = env("P_TSPD") {
        cfg.guidance.terminal_weights.speed_mps = x;
    }
    if let Some(x) = env("P_POS") {
        cfg.guidance.weights.position_m = x;
    }
    if let Some(x) = env("P_RAD") {
        cfg.guidance.weights.radius_m = x;
    }
    if let Some(x) = env("P_SPD") {
        cfg.guidance.weights.speed_mps = x;
    }
    if let Some(x) = env("P_ANG") {
        cfg.guidance.weights.path_angle_deg = x;
    }
    if let Some(x) = env("P_FLOW") {
        cfg.guidance.weights.flow_angle_deg = x;
    }
    if let Some(x) = env("P_MOM") {
        cfg.guidance.weights.moment_n_m = [
            x * std::f64::consts::PI / 45.0,
            x * std::f64::consts::PI / 180.0,
            x * std::f64::consts::PI / 90.0,
        ];
    }
    let o = fly(
        &cfg,
        &offline().reference,
        &reentry::vehicle::CoeffFactors::NOMINAL,
    )
    .unwrap();
    let te = &o.terminal;
    eprintln!(
        "{}: {:?} at {:.1} s (ref tf {:.1}): dh {:.1} m, dpos {:.1} m, dV {:.3} m/s, dgamma {:.4} deg, dpsi {:.4} deg; att std {:?} max {:?}; alpha {:.2}..{:.2} bank max {:.2}; Q {:.0} kW/m2 q {:.0} Pa n {:.2}; CL/CD err 100 s {:.2}/{:.2} %, end {:.2}/{:.2} %; reseeds {}, knots {} ({} shifted), replans {:?}, target miss {:.1} m, wall {:.3} s",
        s.name(),
        o.status,
        o.end_time_s,
        o.reference_final_time_s,
        te.altitude_m,
        te.position_m,
        te.speed_mps,
        te.flight_path_deg,
        te.heading_deg,
        o.attitude_error_std_deg,
        o.attitude_error_max_deg,
        o.path.alpha_min_rad.to_degrees(),
        o.path.alpha_max_rad.to_degrees(),
        o.path.bank_max_abs_rad.to_degrees(),
        o.path.heat_rate_max_w_m2 / 1e3,
        o.path.dynamic_pressure_max_pa,
        o.path.load_factor_max,
        o.cl_error_100s_pct,
        o.cd_error_100s_pct,
        o.cl_error_end_pct,
        o.cd_error_end_pct,
        o.command_reseeds,
        o.gain_knots,
        o.gain_knots_shifted,
        o.replans,
        o.target_miss_m,
        o.wall_s
    );
    o
}

#[test]
fn probe() {
    let o =
        run(PaperScenario::from_name(&std::env::var("P_SC").unwrap_or("normal".into())).unwrap());
    if let Some(h) = &o.history {
        let t = h.column("t_s").unwrap();
        let dh = h.column("altitude_error_m").unwrap();
        let dp = h.column("position_error_m").unwrap();
        let dv = h.column("speed_error_mps").unwrap();
        let ea = h.column("alpha_deg").unwrap();
        let ca = h.column("cmd_alpha_deg").unwrap();
        let ra = h.column("ref_alpha_deg").unwrap();
        let b = h.column("bank_deg").unwrap();
        let rb = h.column("ref_bank_deg").unwrap();
        {
            let a = h.column("alpha_deg").unwrap();
            let ra = h.column("ref_alpha_deg").unwrap();
            let ca = h.column("cmd_alpha_deg").unwrap();
            let t = h.column("t_s").unwrap();
            for i in 0..t.len() {
                if a[i] > 34.5 {
                    eprintln!(
                        "high alpha t {:.0} a {:.3} ref {:.3} cmd {:.3}",
                        t[i], a[i], ra[i], ca[i]
                    );
                }
            }
        }
        let lat = h.column("latitude_deg").unwrap();
        let lon = h.column("longitude_deg").unwrap();
        let rlat = h.column("ref_latitude_deg").unwrap();
        let rlon = h.column("ref_longitude_deg").unwrap();
        let rpsi = h.column("ref_heading_deg").unwrap();
        let step = std::env::var("P_STEP")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(100usize);
        let mgx = h.column("guidance_mx_n_m").unwrap();
        let mgy = h.column("guidance_my_n_m").unwrap();
        let mgz = h.column("guidance_mz_n_m").unwrap();
        for i in (0..t.len()).step_by(step) {
            eprintln!("   Mg {:.3} {:.3} {:.3}", mgx[i], mgy[i], mgz[i]);
            let e: Vec<String> = [
                "eta_d0",
                "eta_d1",
                "eta_d2",
                "eta_l0",
                "eta_l1",
                "eta_l2",
                "cl_error_pct",
                "cd_error_pct",
                "speed_mps",
            ]
            .iter()
            .map(|n| format!("{n} {:.4}", h.column(n).unwrap()[i]))
            .collect();
            eprintln!("   {}", e.join(" "));
            let n = (lat[i] - rlat[i]).to_radians() * 6.4e6;
            let e = (lon[i] - rlon[i]).to_radians() * 6.4e6 * rlat[i].to_radians().cos();
            let (sp, cp) = rpsi[i].to_radians().sin_cos();
            eprintln!(
                "   along {:.1} cross {:.1}",
                n * cp + e * sp,
                -n * sp + e * cp
            );
            eprintln!(
                "t {:.0} dh {:.1} dp {:.1} dv {:.2} a {:.3} ca {:.3} ra {:.3} b {:.3} rb {:.3}",
                t[i], dh[i], dp[i], dv[i], ea[i], ca[i], ra[i], b[i], rb[i]
            );
        }
    }
}

#[test]
fn probe_eigs() {
    use reentry::dynamics::six_dof_jacobian;
    use reentry::guidance::{LqrWeights, lqr_gain};
    let r = &offline().reference;
    let v = reentry::vehicle::Vehicle::default();
    let eta = reentry::vehicle::CoeffFactors::NOMINAL;
    let mut w = LqrWeights::default();
    if let Ok(p) = std::env::var("P_POS") {
        w.position_m = p.parse().unwrap();
    }
    for t in [0.0, 300.0, 800.0, 1200.0, 1600.0, 2000.0, 2300.0, 2400.0] {
        let x = r.state_at(t);
        let u = r.control_at(t);
        let (k, kind) = lqr_gain(&v, &eta, &x, &u, &w).unwrap();
        let (_, a, b) = six_dof_jacobian(&v, &x, &u, &eta);
        let acl = a - b * k;
        let mut ev: Vec<_> = acl
            .complex_eigenvalues()
            .iter()
            .map(|c| (c.re, c.im))
            .collect();
        ev.sort_by(|p, q| p.0.partial_cmp(&q.0).unwrap());
        let ol: Vec<_> = a
            .complex_eigenvalues()
            .iter()
            .map(|c| format!("{:.2e}{:+.2e}i", c.re, c.im))
            .collect();
        eprintln!(
            "t {t}: {kind:?} |K| {:.3e}\n  cl {:?}\n  ol {:?}",
            k.norm(),
            ev.iter()
                .map(|e| format!("{:.2e}{:+.2e}i", e.0, e.1))
                .collect::<Vec<_>>(),
            ol
        );
    }
}

#[test]
fn probe_gains() {
    use reentry::guidance::{LqrWeights, lqr_gain};
    let r = &offline().reference;
    let v = reentry::vehicle::Vehicle::default();
    let eta = reentry::vehicle::CoeffFactors::NOMINAL;
    let w = LqrWeights::default();
    let mut t = 1400.0;
    while t < 1800.0 {
        let x = r.state_at(t);
        let u = r.control_at(t);
        let (k, _) = lqr_gain(&v, &eta, &x, &u, &w).unwrap();
        let row: Vec<String> = (0..12)
            .map(|j| format!("{:.1e}", k.column(j).norm()))
            .collect();
        eprintln!(
            "t {t}: |K| {:.3e} cols {:?} u {:?} a {:.2} s {:.2} b {:.3e} wx {:.2e} wz {:.2e}",
            k.norm(),
            row,
            u,
            x[6].to_degrees(),
            x[8].to_degrees(),
            x[7].to_degrees(),
            x[9],
            x[11]
        );
        t += 10.0;
    }
}

#[test]
fn probe_online_nominal() {
    use reentry::trajectory::reentry::*;
    use reentry::vehicle::CoeffFactors;
    let o = offline();
    let t0 = 120.0;
    let x0 = o.reference.state_at(t0);
    let mut settings = PlannerSettings::online();
    if let Ok(s) = std::env::var("P_SEG") {
        settings.segments = s.parse().unwrap();
        settings.nodes = settings.segments * 10 - 1;
    }
    if let Ok(s) = std::env::var("P_MW") {
        settings.moment_weight = s.parse().unwrap();
    }
    let v = reentry::vehicle::Vehicle::default();
    let spec = online_spec(
        &v,
        t0,
        &x0,
        &TerminalConditions::default(),
        (
            t0 + settings.final_time_min_s,
            t0 + settings.final_time_max_s,
        ),
    );
    let eta = if std::env::var("P_ERR").is_ok() {
        PaperScenario::paper_errors()
    } else {
        CoeffFactors::NOMINAL
    };
    let eta_plan = if std::env::var("P_HAT").is_ok() {
        CoeffFactors {
            d0: 1.1230689022390632,
            d1: 1.0981109723656175,
            d2: 0.9881994646731518,
            l0: 0.8113550036117358,
            l1: 1.0022260789696293,
            l2: 1.01283064290576,
        }
    } else {
        eta
    };
    let problem = ReentryProblem {
        vehicle: v,
        eta: eta_plan,
        cost: ReentryCost::TargetMiss {
            altitude_m: 30_000.0,
            longitude_deg: 50.0,
            latitude_deg: 25.0,
        },
        moment_weight: settings.moment_weight,
    };
    let p = plan(
        &problem,
        &spec,
        &guess_from_reference(&o.reference, t0),
        &settings,
    )
    .unwrap();
    eprintln!(
        "plan {:?} {:.2} s tf {:.1}",
        p.reference.status, p.wall_s, p.reference.tf_s
    );
    // open-loop propagation of the reference's moments
    let mut x = x0;
    let mut t = t0;
    let h: f64 = 0.05;
    while t < p.reference.tf_s - 1e-9 {
        let hh = h.min(p.reference.tf_s - t);
        let f = |t: f64, x: &[f64; 12]| {
            reentry::dynamics::six_dof_rhs(&v, x, &p.reference.control_at(t), &eta)
        };
        let add = |a: &[f64; 12], k: &[f64; 12], s: f64| -> [f64; 12] {
            std::array::from_fn(|i| a[i] + s * k[i])
        };
        let k1 = f(t, &x);
        let k2 = f(t + hh / 2.0, &add(&x, &k1, hh / 2.0));
        let k3 = f(t + hh / 2.0, &add(&x, &k2, hh / 2.0));
        let k4 = f(t + hh, &add(&x, &k3, hh));
        x = std::array::from_fn(|i| x[i] + hh / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        t += hh;
        if ((t - t0) as usize) % 200 == 0 && ((t - t0) - (t - t0).round()).abs() < 1e-6 {
            let xr = p.reference.state_at(t);
            eprintln!(
                "  open loop t {t:.0}: dh {:.1} m dpos {:.1} m a {:.2} ref a {:.2}",
                x[0] - xr[0],
                6.4e6 * ((x[1] - xr[1]).powi(2) + (x[2] - xr[2]).powi(2)).sqrt(),
                x[6].to_degrees(),
                xr[6].to_degrees()
            );
        }
    }
    let mut cfg = PaperScenario::Normal.config();
    cfg.truth_eta = eta;
    cfg.guidance.use_estimates = false;
    let out = fly(&cfg, &p.reference, &eta).unwrap();
    eprintln!(
        "closed loop on online ref: {:?} dh {:.1} dpos {:.1} dV {:.3} alpha {:.2}..{:.2}",
        out.status,
        out.terminal.altitude_m,
        out.terminal.position_m,
        out.terminal.speed_mps,
        out.path.alpha_min_rad.to_degrees(),
        out.path.alpha_max_rad.to_degrees()
    );
    let h = out.history.unwrap();
    let t = h.column("t_s").unwrap();
    let dh = h.column("altitude_error_m").unwrap();
    let dp = h.column("position_error_m").unwrap();
    let ra = h.column("ref_alpha_deg").unwrap();
    let a = h.column("alpha_deg").unwrap();
    for i in (0..t.len()).step_by(100) {
        eprintln!(
            "  t {:.0} dh {:.1} dp {:.1} a {:.2} ra {:.2}",
            t[i], dh[i], dp[i], a[i], ra[i]
        );
    }
}
