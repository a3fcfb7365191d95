//! One full closed-loop flight (paper section 4): the normal case on the offline reference
//! (no replanning), and the coefficient-error case with the scheduled replan at 120 s and the
//! event-driven ones after it. The offline reference is planned once, outside the timing.
//! Also the finite-horizon gain table on its own (computed once per reference).

use criterion::{Criterion, criterion_group, criterion_main};
use reentry::guidance::lqr::GainTable;
use reentry::simulation::{PaperScenario, fly};
use reentry::trajectory::planner::{paper_offline, plan};
use reentry::vehicle::CoeffFactors;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let (problem, spec, guess, settings) = paper_offline();
    let offline = plan(&problem, &spec, &guess, &settings).expect("offline plan");
    let reference = offline.reference;
    let nominal = CoeffFactors::NOMINAL;

    let mut g = c.benchmark_group("closed_loop");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let mut normal = PaperScenario::Normal.config();
    normal.history_hz = 0.0;
    g.bench_function("flight_without_replanning", |b| {
        b.iter(|| fly(&normal, &reference, &nominal).expect("valid config"))
    });
    let mut replan = PaperScenario::OnlineReplan.config();
    replan.history_hz = 0.0;
    g.bench_function("flight_with_replanning", |b| {
        b.iter(|| fly(&replan, &reference, &nominal).expect("valid config"))
    });
    let gd = normal.guidance;
    g.bench_function("finite_horizon_gain_table", |b| {
        b.iter(|| {
            GainTable::finite_horizon(
                &normal.vehicle,
                &nominal,
                &reference,
                &gd.weights,
                &gd.terminal_weights,
                gd.knot_spacing_s,
            )
            .expect("gains")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
