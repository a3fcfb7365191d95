//! The re-entry planner (3-DOF optimum, then the 12-state problem): offline J_GPM1 on
//! 186 nodes from an open-loop guess, online J_GPM2 on 89 nodes from the offline reference at
//! 120 s with η_D = 1.1, η_L0 = 0.8.

use criterion::{Criterion, criterion_group, criterion_main};
use reentry::trajectory::glide::{
    ReentryCost, ReentryProblem, TerminalConditions, guess_from_reference, online_spec,
};
use reentry::trajectory::planner::{PlannerSettings, paper_offline, plan};
use reentry::vehicle::CoeffFactors;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let (problem, spec, guess, off) = paper_offline();
    let v = problem.vehicle;
    let offline = plan(&problem, &spec, &guess, &off).expect("offline plan");
    eprintln!(
        "offline: {} iterations ({} 3-DOF)",
        offline.iterations(),
        offline.point_mass.as_ref().map_or(0, |p| p.iterations)
    );

    let on = PlannerSettings::online();
    let t0 = 120.0;
    let x0 = offline.reference.state_at(t0);
    let spec_on = online_spec(
        &v,
        t0,
        &x0,
        &TerminalConditions::default(),
        (t0 + on.final_time_min_s, t0 + on.final_time_max_s),
    );
    let online_problem = ReentryProblem {
        vehicle: v,
        eta: CoeffFactors {
            d0: 1.1,
            d1: 1.1,
            d2: 1.1,
            l0: 0.8,
            ..CoeffFactors::NOMINAL
        },
        cost: ReentryCost::TargetMiss {
            altitude_m: 30_000.0,
            longitude_deg: 50.0,
            latitude_deg: 25.0,
        },
        moment_weight: on.moment_weight,
    };
    let guess_on = guess_from_reference(&offline.reference, t0, 400);
    let p = plan(&online_problem, &spec_on, &guess_on, &on).expect("online plan");
    eprintln!(
        "online: {} iterations ({} 3-DOF)",
        p.iterations(),
        p.point_mass.as_ref().map_or(0, |p| p.iterations)
    );

    let mut g = c.benchmark_group("gpm");
    g.sample_size(10).measurement_time(Duration::from_secs(60));
    g.bench_function("online_89_nodes", |b| {
        b.iter(|| plan(&online_problem, &spec_on, &guess_on, &on).expect("online plan"))
    });
    g.bench_function("offline_186_nodes", |b| {
        b.iter(|| plan(&problem, &spec, &guess, &off).expect("offline plan"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
