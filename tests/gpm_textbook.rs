//! The optimal-control layer on textbook problems with known optima, through the public API.

use reentry::input::Validate;
use reentry::scalar::Real;
use reentry::trajectory::gpm::QpSolver;
use reentry::trajectory::{
    Boundary, Bounds, FinalTime, Gpm, InitialGuess, Mesh, OptimalControlProblem, ProblemSpec,
    ScpSettings, Solution, Status,
};

/// A transcription of `problem` with the default SCP settings.
fn transcription<P: OptimalControlProblem<3, 1>>(
    problem: &P,
    spec: &ProblemSpec<3, 1>,
    mesh: &Mesh,
    guess: &InitialGuess<3, 1>,
) -> Gpm<3, 1> {
    Gpm::new(problem, spec, mesh, ScpSettings::default(), guess).unwrap()
}

/// Bryson–Denham problem (Bryson, Denham & Dreyfus, AIAA J. 1963; Bryson & Ho, *Applied
/// Optimal Control*, 1975, §3.11): min ½∫u² dt, ẋ = v, v̇ = u, x(0) = 0, v(0) = 1,
/// x(1) = 0, v(1) = −1, path constraint x ≤ ℓ. For ℓ ≤ 1/6 the optimum is J = 4/(9ℓ),
/// with the constraint active on [3ℓ, 1 − 3ℓ].
struct BrysonDenham {
    l: f64,
}

impl OptimalControlProblem<2, 1> for BrysonDenham {
    fn dynamics<T: Real>(&self, x: &[T; 2], u: &[T; 1], _t: T) -> [T; 2] {
        [x[1], u[0]]
    }
    fn path_count(&self) -> usize {
        1
    }
    fn path_bounds(&self, _i: usize) -> (f64, f64) {
        (f64::NEG_INFINITY, self.l)
    }
    fn path<T: Real>(&self, x: &[T; 2], _u: &[T; 1], _t: T, out: &mut [T]) {
        out[0] = x[0];
    }
    fn lagrange_residual_count(&self) -> usize {
        1
    }
    fn lagrange_residuals<T: Real>(&self, _x: &[T; 2], u: &[T; 1], _t: T, out: &mut [T]) {
        out[0] = u[0];
    }
}

/// Bryson–Denham's data from x(0) = `x0`, v(0) = 1 to x(1) = 0, v(1) = −1 with |v| ≤ `v_max`,
/// |u| ≤ 20, and a straight-line guess.
fn bryson_denham_spec(x0: f64, v_max: f64) -> (ProblemSpec<2, 1>, InitialGuess<2, 1>) {
    let mut spec = ProblemSpec::<2, 1>::new(0.0, FinalTime::Fixed(1.0));
    spec.state_bounds = Bounds {
        lower: [-1.0, -v_max],
        upper: [1.0, v_max],
    };
    spec.control_bounds = Bounds::symmetric([20.0]);
    spec.initial = [Boundary::Fixed(x0), Boundary::Fixed(1.0)];
    spec.terminal = [Boundary::Fixed(0.0), Boundary::Fixed(-1.0)];
    let guess = InitialGuess {
        times_s: vec![0.0, 1.0],
        states: vec![[x0, 1.0], [0.0, -1.0]],
        controls: vec![[0.0], [0.0]],
    };
    (spec, guess)
}

#[test]
fn bryson_denham_with_active_state_constraint() {
    let l = 1.0 / 9.0;
    let (spec, guess) = bryson_denham_spec(0.0, 2.0);
    // Junctions of the optimal arcs at 1/3 and 2/3 lie on segment breaks of a uniform 6-segment
    // mesh; within each arc the optimal state is a cubic, which the collocation represents.
    let mesh = Mesh::uniform(6, 5);
    let mut gpm = Gpm::new(
        &BrysonDenham { l },
        &spec,
        &mesh,
        ScpSettings::default(),
        &guess,
    )
    .unwrap();
    let sol = gpm.solve(&BrysonDenham { l }, &spec, &guess).unwrap();
    for h in &sol.history {
        eprintln!("{h:?}");
    }
    assert_eq!(sol.status, Status::Converged, "{}", sol.message);
    let exact = 4.0 / (9.0 * l);
    eprintln!(
        "Bryson–Denham: J = {} (exact {exact}), {} iterations, {:.3} s",
        sol.cost, sol.iterations, sol.wall_s
    );
    assert!((sol.cost - exact).abs() <= 1e-4 * exact, "J = {}", sol.cost);
    // The constraint is active in the middle arc and respected everywhere.
    let mid = sol.state_at(0.5);
    assert!((mid[0] - l).abs() < 1e-3 * l, "x(0.5) = {}", mid[0]);
    for x in &sol.node_states {
        assert!(x[0] <= l + 1e-7);
    }
}

/// Brachistochrone (Bernoulli 1696; the GPOPS-II example form, Patterson & Rao, ACM TOMS 2014):
/// min t_f, ẋ = v sin θ, ẏ = v cos θ, v̇ = g cos θ (y down, θ from the vertical), from rest at
/// the origin to (x_f, y_f). The optimum is the cycloid x = R(φ − sin φ), y = R(1 − cos φ)
/// through the end point, reached at t_f = φ_f √(R/g).
struct Brachistochrone {
    g: f64,
}

impl OptimalControlProblem<3, 1> for Brachistochrone {
    fn dynamics<T: Real>(&self, x: &[T; 3], u: &[T; 1], _t: T) -> [T; 3] {
        let (s, c) = u[0].sin_cos();
        [x[2] * s, x[2] * c, c * self.g]
    }
    fn mayer<T: Real>(&self, _x0: &[T; 3], _xf: &[T; 3], tf: T) -> Option<T> {
        Some(tf)
    }
}

/// Cycloid through (xf, yf) from the origin: returns the minimum time.
fn cycloid_time(xf: f64, yf: f64, g: f64) -> f64 {
    // Solve (φ − sin φ)/(1 − cos φ) = xf/yf for φ by Newton's method.
    let k = xf / yf;
    let mut phi: f64 = 2.0;
    for _ in 0..100 {
        let f = (phi - phi.sin()) - k * (1.0 - phi.cos());
        let df = (1.0 - phi.cos()) - k * phi.sin();
        let d = f / df;
        phi -= d;
        if d.abs() < 1e-15 {
            break;
        }
    }
    let r = yf / (1.0 - phi.cos());
    phi * (r / g).sqrt()
}

/// The brachistochrone from rest at the origin to (xf, yf), t_f free in [0.1, 5] s, no state
/// bounds, θ in [0, π]; a straight-line guess ending at speed `vf`.
fn brachistochrone_spec(xf: f64, yf: f64, vf: f64) -> (ProblemSpec<3, 1>, InitialGuess<3, 1>) {
    let mut spec = ProblemSpec::<3, 1>::new(
        0.0,
        FinalTime::Free {
            lower: 0.1,
            upper: 5.0,
        },
    );
    spec.control_bounds = Bounds {
        lower: [0.0],
        upper: [std::f64::consts::PI],
    };
    spec.initial = [
        Boundary::Fixed(0.0),
        Boundary::Fixed(0.0),
        Boundary::Fixed(0.0),
    ];
    spec.terminal = [Boundary::Fixed(xf), Boundary::Fixed(yf), Boundary::Free];
    let guess = InitialGuess {
        times_s: vec![0.0, 1.0],
        states: vec![[0.0, 0.0, 0.0], [xf, yf, vf]],
        controls: vec![[1.0], [1.0]],
    };
    (spec, guess)
}

/// The brachistochrone to (2, 2) with g = 10 on a 4 × 8 mesh, solved with `settings`: the
/// solution, g, and the cycloid's time.
fn brachistochrone_to_2_2(settings: ScpSettings) -> (Solution<3, 1>, f64, f64) {
    let (xf, yf, g) = (2.0, 2.0, 10.0);
    let (mut spec, guess) = brachistochrone_spec(xf, yf, 6.0);
    spec.state_bounds = Bounds {
        lower: [0.0, 0.0, 0.0],
        upper: [10.0, 10.0, 10.0],
    };
    let mesh = Mesh::uniform(4, 8);
    let problem = Brachistochrone { g };
    let sol = Gpm::new(&problem, &spec, &mesh, settings, &guess)
        .unwrap()
        .solve(&problem, &spec, &guess)
        .unwrap();
    (sol, g, cycloid_time(xf, yf, g))
}

#[test]
fn brachistochrone_with_free_final_time() {
    let (sol, g, exact) = brachistochrone_to_2_2(ScpSettings::default());
    for h in &sol.history {
        eprintln!("{h:?}");
    }
    assert_eq!(sol.status, Status::Converged, "{}", sol.message);
    eprintln!(
        "brachistochrone: tf = {} (cycloid {exact}), {} iterations, {:.3} s",
        sol.tf_s, sol.iterations, sol.wall_s
    );
    assert!(
        (sol.tf_s - exact).abs() <= 1e-4 * exact,
        "tf = {}",
        sol.tf_s
    );
    // Energy: v = √(2 g y) along the way.
    for (x, t) in sol.node_states.iter().zip(&sol.node_times_s) {
        assert!(
            (x[2] - (2.0 * g * x[1]).sqrt()).abs() < 1e-3,
            "t {t}: {x:?}"
        );
    }
}

/// The planner's own interior-point method (`qp_solver = SegmentOrdered`) reaches both
/// textbook optima, and the same points as Clarabel to the SCP's tolerances.
#[test]
fn the_segment_ordered_solver_reaches_the_textbook_optima() {
    let ours = ScpSettings {
        qp_solver: QpSolver::SegmentOrdered,
        ..ScpSettings::default()
    };
    let l = 1.0 / 9.0;
    let (spec, guess) = bryson_denham_spec(0.0, 2.0);
    let mesh = Mesh::uniform(6, 5);
    let bd = BrysonDenham { l };
    let solve = |s: ScpSettings| {
        Gpm::new(&bd, &spec, &mesh, s, &guess)
            .unwrap()
            .solve(&bd, &spec, &guess)
            .unwrap()
    };
    let (a, b) = (solve(ScpSettings::default()), solve(ours));
    assert_eq!(b.status, Status::Converged, "{}", b.message);
    let exact = 4.0 / (9.0 * l);
    assert!((b.cost - exact).abs() <= 1e-4 * exact, "J = {}", b.cost);
    assert!(
        (b.cost - a.cost).abs() <= 1e-6 * exact,
        "J {} against Clarabel's {}",
        b.cost,
        a.cost
    );
    for x in &b.node_states {
        assert!(x[0] <= l + 1e-7);
    }
    let (sol, _, exact) = brachistochrone_to_2_2(ours);
    assert_eq!(sol.status, Status::Converged, "{}", sol.message);
    assert!(
        (sol.tf_s - exact).abs() <= 1e-4 * exact,
        "tf = {}",
        sol.tf_s
    );
}

/// Bryson–Denham started beyond its limit (x(0) = 0.2 > ℓ = 1/9, moving away from it at
/// v(0) = 1): with the path constraint hard at every collocation point no control can satisfy
/// it at the first points, and the solve cannot converge; with a recovery window of 0.4 the
/// problem is well posed, the solve converges, and the limit holds at every point after the
/// window.
#[test]
fn a_start_beyond_a_path_limit_converges_with_a_recovery_window() {
    let l = 1.0 / 9.0;
    let (mut spec, guess) = bryson_denham_spec(0.2, 3.0);
    let mesh = Mesh::uniform(8, 5);
    let settings = ScpSettings {
        max_iterations: 60,
        ..ScpSettings::default()
    };
    let hard = Gpm::new(&BrysonDenham { l }, &spec, &mesh, settings, &guess)
        .unwrap()
        .solve(&BrysonDenham { l }, &spec, &guess)
        .unwrap();
    assert_ne!(
        hard.status,
        Status::Converged,
        "{:?}",
        hard.max_path_violation
    );

    spec.path_recovery_s = 0.4;
    let sol = Gpm::new(&BrysonDenham { l }, &spec, &mesh, settings, &guess)
        .unwrap()
        .solve(&BrysonDenham { l }, &spec, &guess)
        .unwrap();
    assert_eq!(sol.status, Status::Converged, "{}", sol.message);
    assert!(sol.max_defect <= 1e-6, "defect {}", sol.max_defect);
    let mut excess_inside: f64 = 0.0;
    for (x, t) in sol.node_states.iter().zip(&sol.node_times_s) {
        if *t >= 0.4 {
            assert!(x[0] <= l + 1e-6, "t {t}: x {} over the limit {l}", x[0]);
        } else {
            excess_inside = excess_inside.max(x[0] - l);
        }
    }
    // No control does better than full braking: x rises by v(0)²/(2·u_max) = 0.025 after the
    // start, so the peak excess is at least 0.225 − ℓ.
    eprintln!(
        "largest excess inside the window: {excess_inside:.4} (bound {:.4})",
        0.225 - l
    );
    assert!(excess_inside >= 0.225 - l - 1e-3, "{excess_inside}");
}

/// The brachistochrone posed in millimetres with no state bounds: the solver scales each
/// state by its guess (the half range), reports the scales it used, and reaches the same
/// cycloid time as in metres.
#[test]
fn unbounded_states_are_scaled_by_the_guess() {
    let (xf, yf, g) = (2000.0, 2000.0, 10_000.0);
    let (mut spec, guess) = brachistochrone_spec(xf, yf, 6000.0);
    let mesh = Mesh::uniform(4, 8);
    let solve = |spec: &ProblemSpec<3, 1>| {
        Gpm::new(
            &Brachistochrone { g },
            spec,
            &mesh,
            ScpSettings::default(),
            &guess,
        )
        .unwrap()
        .solve(&Brachistochrone { g }, spec, &guess)
        .unwrap()
    };
    let sol = solve(&spec);
    assert_eq!(sol.status, Status::Converged, "{}", sol.message);
    assert_eq!(sol.state_scale, [1000.0, 1000.0, 3000.0]);
    assert_eq!(sol.control_scale, [0.5 * std::f64::consts::PI]);
    let exact = cycloid_time(xf, yf, g);
    assert!(
        (sol.tf_s - exact).abs() <= 1e-4 * exact,
        "tf = {} (cycloid {exact})",
        sol.tf_s
    );
    // At scale 1 (what an unbounded state used to get) the same problem does not converge.
    spec.state_scale = Some([1.0; 3]);
    let unscaled = solve(&spec);
    assert_ne!(unscaled.status, Status::Converged, "{}", unscaled.tf_s);
}

#[test]
fn the_observer_sees_every_trial_and_changes_nothing() {
    use reentry::trajectory::ScpEvent;
    use std::sync::{Arc, Mutex};
    let (xf, yf, g) = (2.0, 2.0, 10.0);
    let (mut spec, guess) = brachistochrone_spec(xf, yf, 6.0);
    spec.state_bounds = Bounds {
        lower: [0.0, 0.0, 0.0],
        upper: [10.0, 10.0, 10.0],
    };
    let mesh = Mesh::uniform(4, 8);
    let plain = Gpm::new(
        &Brachistochrone { g },
        &spec,
        &mesh,
        ScpSettings::default(),
        &guess,
    )
    .unwrap()
    .solve(&Brachistochrone { g }, &spec, &guess)
    .unwrap();
    let events = Arc::new(Mutex::new(Vec::new()));
    let seen = events.clone();
    let mut gpm = transcription(&Brachistochrone { g }, &spec, &mesh, &guess);
    gpm.set_observer(move |e: &ScpEvent| seen.lock().unwrap().push(*e));
    let observed = gpm.solve(&Brachistochrone { g }, &spec, &guess).unwrap();
    assert_eq!(observed.status, Status::Converged);
    // The same iterates to the bit (the QP wall times aside).
    assert_eq!(observed.tf_s.to_bits(), plain.tf_s.to_bits());
    let key = |h: &reentry::trajectory::IterationLog| {
        (
            h.cost.to_bits(),
            h.max_defect.to_bits(),
            h.step.to_bits(),
            h.ratio.to_bits(),
            h.qp_iterations,
            h.accepted,
        )
    };
    assert_eq!(
        observed.history.iter().map(key).collect::<Vec<_>>(),
        plain.history.iter().map(key).collect::<Vec<_>>()
    );
    let events = events.lock().unwrap();
    let qp = events
        .iter()
        .filter(|e| matches!(e, ScpEvent::QpStructure { .. }))
        .count();
    assert_eq!(qp, 1, "the QP is built once");
    // One trial per logged iteration, numbered in order, each with the merit of its log.
    let trials: Vec<(usize, f64)> = events
        .iter()
        .filter_map(|e| match e {
            ScpEvent::Trial {
                iteration,
                trial_merit,
                ..
            } => Some((*iteration, *trial_merit)),
            _ => None,
        })
        .collect();
    assert_eq!(trials.len(), observed.history.len());
    assert!(trials.iter().enumerate().all(|(k, (it, _))| *it == k));
    assert!(trials.iter().all(|(_, m)| m.is_finite()));
    let accepted = observed.history.iter().filter(|h| h.accepted).count();
    let duals = events
        .iter()
        .filter(|e| matches!(e, ScpEvent::Duals { .. }))
        .count();
    assert_eq!(
        duals, accepted,
        "multipliers reported for each accepted step"
    );
}

#[test]
fn scp_settings_out_of_range_are_refused_naming_the_setting() {
    assert!(ScpSettings::default().validate().is_ok());
    let (spec, guess) = brachistochrone_spec(2.0, 2.0, 6.0);
    let mesh = Mesh::uniform(4, 8);
    let cases: [(&str, ScpSettings); 10] = [
        (
            "max_iterations",
            ScpSettings {
                max_iterations: 0,
                ..Default::default()
            },
        ),
        (
            "trust_weight",
            ScpSettings {
                trust_weight: f64::NAN,
                ..Default::default()
            },
        ),
        (
            "accept_ratio",
            ScpSettings {
                accept_ratio: 0.3,
                ..Default::default()
            },
        ),
        (
            "expand_ratio",
            ScpSettings {
                expand_ratio: 1.0,
                ..Default::default()
            },
        ),
        (
            "expand_factor",
            ScpSettings {
                expand_factor: 2.0,
                ..Default::default()
            },
        ),
        (
            "reject_factor",
            ScpSettings {
                reject_factor: 0.5,
                ..Default::default()
            },
        ),
        (
            "time_limit_s",
            ScpSettings {
                time_limit_s: 0.0,
                ..Default::default()
            },
        ),
        (
            "cost_tolerance",
            ScpSettings {
                cost_tolerance: -1.0,
                ..Default::default()
            },
        ),
        (
            "virtual_control_cap",
            ScpSettings {
                virtual_control_cap: 10.0,
                ..Default::default()
            },
        ),
        (
            "residual_tolerance",
            ScpSettings {
                residual_tolerance: f64::NAN,
                ..Default::default()
            },
        ),
    ];
    for (name, s) in cases {
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains(name), "{name}: {e}");
        let err = match Gpm::new(&Brachistochrone { g: 9.81 }, &spec, &mesh, s, &guess) {
            Ok(_) => panic!("{name}: accepted"),
            Err(e) => e.to_string(),
        };
        assert!(
            err.starts_with("SCP setting") && err.contains(name),
            "{err}"
        );
    }
}
