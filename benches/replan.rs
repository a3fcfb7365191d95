//! The planner regression set (tests/data/replan_problems.jsonl: 49 online replans captured
//! from dispersed flights, 23 of them starting beyond the heating limit), solved with the
//! online defaults (Clarabel) and with `campaigns/dispersion.toml`'s `[flight.replan.planner]`
//! (the segment-ordered interior-point method, the campaign's margins and tolerances): each
//! problem solved three times, its fastest solve kept, and the median, p95 and largest of those
//! over the set printed for each; then criterion on the set's slowest problem, both ways.

use criterion::{Criterion, criterion_group, criterion_main};
use reentry::campaign::Campaign;
use reentry::trajectory::planner::PlannerSettings;
use reentry::trajectory::replan::ReplanProblem;
use std::time::{Duration, Instant};

fn problems() -> Vec<ReplanProblem> {
    include_str!("../tests/data/replan_problems.jsonl")
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: serde_json::Value = serde_json::from_str(l).expect("a JSON line");
            serde_json::from_value(v["problem"].clone()).expect("a replan problem")
        })
        .collect()
}

fn solve_s(p: &ReplanProblem, s: &PlannerSettings) -> f64 {
    let t = Instant::now();
    let r = p.solve(s).expect("a solve");
    std::hint::black_box(&r);
    t.elapsed().as_secs_f64()
}

/// The planner settings of the shipped dispersion campaign's replans.
fn campaign_settings() -> PlannerSettings {
    let c = Campaign::from_toml(
        "campaigns/dispersion.toml",
        include_str!("../campaigns/dispersion.toml"),
    )
    .expect("the shipped campaign");
    c.flight.replan.planner
}

/// Each problem's fastest of three solves with `s`, sorted, with the problem's index.
fn fastest(set: &[ReplanProblem], s: &PlannerSettings) -> Vec<(f64, usize)> {
    let mut best: Vec<(f64, usize)> = set
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let t = (0..3).map(|_| solve_s(p, s)).fold(f64::INFINITY, f64::min);
            (t, k)
        })
        .collect();
    best.sort_by(|a, b| a.0.total_cmp(&b.0));
    best
}

fn bench(c: &mut Criterion) {
    let set = problems();
    let mut g = c.benchmark_group("replan");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    for (name, s) in [
        ("online_defaults", PlannerSettings::online()),
        ("dispersion_campaign", campaign_settings()),
    ] {
        let best = fastest(&set, &s);
        let q = |f: f64| best[((best.len() - 1) as f64 * f).round() as usize].0;
        eprintln!(
            "replan regression set, {} problems, {name}: median {:.3} s, p95 {:.3} s, max {:.3} s",
            best.len(),
            q(0.5),
            q(0.95),
            q(1.0)
        );
        let slowest = &set[best[best.len() - 1].1];
        g.bench_function(format!("slowest_of_the_regression_set_{name}"), |b| {
            b.iter(|| slowest.solve(&s).expect("a solve"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
