//! `reentry summarize` and `reentry check` through the binary, on datasets with known values
//! written with the campaign's own dataset writer.

mod common;

use reentry::results::Table;
use reentry::results::dataset::{Dataset, Manifest};
use reentry_schema::{SCHEMA_VERSION, Shard};
use std::path::Path;
use std::process::{Command, Stdio};

fn tmp(name: &str) -> common::Scratch {
    common::Scratch::new("analysis", name, false)
}

/// One synthetic run.
#[derive(Clone)]
struct Row {
    status: &'static str,
    success: bool,
    position_m: f64,
    driver: f64,
    noise: f64,
}

fn table(ids: &[u64], rows: &[Row]) -> Table {
    let mut t = Table::default();
    let f = |g: &dyn Fn(&Row) -> f64| rows.iter().map(g).collect::<Vec<f64>>();
    t.u64("run_id", ids.to_vec());
    t.u64("seed", ids.iter().map(|i| i * 7 + 1).collect());
    t.str(
        "status",
        rows.iter().map(|r| r.status.to_string()).collect(),
    );
    t.bool("success", rows.iter().map(|r| r.success).collect());
    t.opt_str(
        "reason",
        rows.iter()
            .map(|r| (!r.success).then(|| "position error".to_string()))
            .collect(),
    );
    // Rows whose drivers are all NaN stand for a campaign without dispersions: no columns
    // between `reason` and `failure_applied`.
    if rows.iter().any(|r| r.driver.is_finite()) {
        t.f64("eta_d0", f(&|r| r.driver));
        t.f64("nav_position_sigma_m", f(&|r| r.noise));
    }
    t.bool("failure_applied", vec![false; rows.len()]);
    t.f64("final_time_s", f(&|_| 2400.0));
    t.f64("final_altitude_error_m", f(&|r| -0.5 * r.position_m));
    t.f64("final_position_error_m", f(&|r| r.position_m));
    // A footprint at bearing 30° east of north for the even drivers, 210° for the odd.
    let sign = |r: &Row| {
        if (r.noise as u64).is_multiple_of(2) {
            1.0
        } else {
            -1.0
        }
    };
    t.f64("final_east_error_m", f(&|r| sign(r) * 0.5 * r.position_m));
    t.f64(
        "final_north_error_m",
        f(&|r| sign(r) * 0.75f64.sqrt() * r.position_m),
    );
    for c in [
        "final_speed_error_mps",
        "final_flight_path_error_deg",
        "final_heading_error_deg",
        "target_miss_m",
        "max_heat_rate_w_m2",
        "max_dynamic_pressure_pa",
        "max_load_factor",
        "dynamic_pressure_violation_s",
        "load_factor_violation_s",
        "flow_angle_violation_s",
        "alpha_min_deg",
        "alpha_max_deg",
        "bank_max_abs_deg",
        "attitude_error_std_deg",
        "replan_count",
        "replan_iterations",
        "cl_error_snapshot_pct",
        "cd_error_snapshot_pct",
        "run_wall_s",
    ] {
        t.f64(c, f(&|r| r.position_m / 1000.0));
    }
    t.f64(
        "heat_rate_violation_s",
        f(&|r| if r.position_m > 18.0 { 1.5 } else { 0.0 }),
    );
    // The runs with time over the heating limit are the ones over it; the other limits keep
    // a margin.
    t.f64(
        "heat_rate_excess_pct",
        f(&|r| if r.position_m > 18.0 { 2.5 } else { -5.0 }),
    );
    t.f64("dynamic_pressure_excess_pct", f(&|_| -30.0));
    t.f64("load_factor_excess_pct", f(&|_| -20.0));
    t.f64("path_guard_s", f(&|_| 0.0));
    t.f64("replan_planned_excess_max_pct", f(&|_| f64::NAN));
    t.f64("replan_wall_s", f(&|r| r.position_m / 10.0));
    t.str_list("replan_status", vec![Vec::new(); rows.len()]);
    t
}

/// Write `rows` (run ids 0…) into `dir` as parts of `per_part` rows, with the manifest of a
/// campaign of `runs` runs.
fn write(dir: &Path, rows: &[Row], runs: u64, per_part: usize) {
    write_shard(dir, rows, runs, per_part, (0, 1));
}

/// Write the rows of shard K/N (run ids ≡ K mod N, taken from `rows` by id) into `dir`.
fn write_shard(dir: &Path, rows: &[Row], runs: u64, per_part: usize, shard: (u64, u64)) {
    let m = Manifest {
        campaign: "synthetic".into(),
        campaign_hash: "0123456789abcdef".into(),
        schema_version: SCHEMA_VERSION,
        crate_version: "test".into(),
        master_seed: 1,
        runs,
        shard: Shard::ALL,
    };
    write_shard_of(dir, rows, per_part, shard, m);
}

/// [`write_shard`] with the campaign identity of `m` (its shard is set from `(k, n)`).
fn write_shard_of(dir: &Path, rows: &[Row], per_part: usize, (k, n): (u64, u64), m: Manifest) {
    let m = Manifest {
        shard: Shard::new(k, n).unwrap(),
        ..m
    };
    let mut ds = Dataset::open(dir, &m, "name = \"synthetic\"", false).unwrap();
    let ids: Vec<u64> = (0..rows.len() as u64).filter(|i| i % n == k).collect();
    let mine: Vec<Row> = ids.iter().map(|i| rows[*i as usize].clone()).collect();
    for (chunk_ids, chunk) in ids.chunks(per_part).zip(mine.chunks(per_part)) {
        ds.write_part(&table(chunk_ids, chunk)).unwrap();
    }
}

/// 20 runs: position errors 1…20 m, equal to the driver; successes are those under 16 m; run
/// 17 left the envelope ("failed").
fn twenty() -> Vec<Row> {
    (1..=20)
        .map(|k| {
            let p = k as f64;
            Row {
                status: if k == 17 { "failed" } else { "ok" },
                success: p < 16.0,
                position_m: p,
                driver: 1.0 + p / 100.0,
                noise: ((k * 7919) % 13) as f64,
            }
        })
        .collect()
}

fn reentry(args: &[&str], dir: &Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_reentry"))
        .args(&args[..1])
        .arg(dir)
        .args(&args[1..])
        .output()
        .unwrap()
}

#[test]
fn summaries_are_right() {
    let dir = tmp("summary");
    write(&dir, &twenty(), 20, 6);
    let o = reentry(&["summarize", "--json"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["runs"], 20);
    assert_eq!(s["successes"], 15);
    assert_eq!(s["missing_runs"], 0);
    assert_eq!(s["campaign"], "synthetic");
    // Wilson interval, computed independently from the tabulated z(0.975).
    let z = 1.959963984540054;
    let (k, n) = (15.0f64, 20.0f64);
    let p = k / n;
    let c = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
    let lo = s["success_interval"][0].as_f64().unwrap();
    let hi = s["success_interval"][1].as_f64().unwrap();
    assert!(
        (lo - (c - h)).abs() < 1e-9 && (hi - (c + h)).abs() < 1e-9,
        "{lo} {hi}"
    );
    // Statuses.
    let counts: Vec<(String, u64)> = s["status_counts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| (v[0].as_str().unwrap().to_string(), v[1].as_u64().unwrap()))
        .collect();
    assert_eq!(
        counts,
        vec![("ok".into(), 19), ("failed".into(), 1), ("error".into(), 0)]
    );
    // Percentiles of 1…20 (linear): p50 10.5, p90 18.1, p99 19.81, max 20.
    let pos = s["percentiles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["column"] == "final_position_error_m")
        .unwrap();
    for (key, want) in [("p50", 10.5), ("p90", 18.1), ("p99", 19.81), ("max", 20.0)] {
        assert!(
            (pos[key].as_f64().unwrap() - want).abs() < 1e-9,
            "{key}: {pos}"
        );
    }
    // Altitude errors are stored negative; the percentiles are of magnitudes.
    let alt = s["percentiles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["column"] == "final_altitude_error_m")
        .unwrap();
    assert!((alt["max"].as_f64().unwrap() - 10.0).abs() < 1e-12);
    // Heating violations in runs 19 and 20.
    let v = s["violation_counts"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v[0] == "heat_rate_violation_s")
        .unwrap();
    assert_eq!(v[1], 2);
    // The same two runs are the ones outside the path limits; the excess percentiles are
    // signed (18 runs at −5 %, 2 at +2.5 %: p90 lies 0.1 of the way from the 18th sorted value
    // to the 19th).
    assert_eq!(s["inside_path_limits"], 18);
    let heat = s["path_excess"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["column"] == "heat_rate_excess_pct")
        .unwrap();
    for (key, want) in [("p50", -5.0), ("p90", -5.0 + 0.1 * 7.5), ("max", 2.5)] {
        assert!(
            (heat[key].as_f64().unwrap() - want).abs() < 1e-9,
            "{key}: {heat}"
        );
    }
    // Worst runs: ids 19, 18, …, 10 (position errors 20…11).
    let worst: Vec<u64> = s["worst"]
        .as_array()
        .unwrap()
        .iter()
        .map(|w| w["run_id"].as_u64().unwrap())
        .collect();
    assert_eq!(worst, (10..20).rev().collect::<Vec<u64>>());
    // The driver that equals the miss ranks first, with rank correlation 1.
    let d0 = &s["drivers"][0];
    assert_eq!(d0["quantity"], "eta_d0");
    assert!((d0["rank_corr_position_error"].as_f64().unwrap() - 1.0).abs() < 1e-12);
    assert!(d0["rank_corr_failure"].as_f64().unwrap() > 0.7);
    // The failures (runs 15…19, the top values of eta_d0) make it the one significant driver:
    // 4 of 4 in its top quintile, 1 of 4 in the next.
    let f0 = &s["failure_drivers"][0];
    assert_eq!(f0["quantity"], "eta_d0");
    assert_eq!(f0["significant"], true, "{f0}");
    let fails: Vec<u64> = f0["bins"]
        .as_array()
        .unwrap()
        .iter()
        .map(|b| b["failures"].as_u64().unwrap())
        .collect();
    assert_eq!(fails, vec![0, 0, 0, 1, 4]);
    assert_eq!(s["failure_drivers"][1]["significant"], false);
    // 20 runs are too few for a 99.73 % / 90 % tolerance bound: it says how many it needs.
    let t = &s["tolerance_bounds"][0];
    assert!(t["bound"].is_null() && t["runs_needed"] == 852, "{t}");
    let o = reentry(
        &[
            "summarize",
            "--json",
            "--coverage",
            "0.9",
            "--tolerance-confidence",
            "0.8",
        ],
        &dir,
    );
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let pos = s["tolerance_bounds"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["column"] == "final_position_error_m")
        .unwrap();
    // 90 % / 80 % on 20 values: the rank 20 (P(Bin(20, 0.9) ≤ 19) = 0.878 ≥ 0.8, ≤ 18: 0.608).
    assert_eq!(pos["rank"], 20, "{pos}");
    assert!((pos["bound"].as_f64().unwrap() - 20.0).abs() < 1e-12);
    // The text form works too.
    let o = reentry(&["summarize"], &dir);
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("15 successes"));
}

#[test]
fn check_is_the_ci_gate() {
    // Good: 15/20, Wilson 95 % lower bound 0.531.
    let good = tmp("good");
    write(&good, &twenty(), 20, 6);
    let pass = reentry(&["check", "--min-success", "0.5"], &good);
    assert!(
        pass.status.success(),
        "{}",
        String::from_utf8_lossy(&pass.stderr)
    );
    // Below the threshold.
    let fail = reentry(&["check", "--min-success", "0.6"], &good);
    assert!(!fail.status.success());
    let err = String::from_utf8_lossy(&fail.stderr);
    assert!(
        err.contains("lower confidence bound") && err.contains("0.6"),
        "{err}"
    );
    assert_eq!(err.trim().lines().count(), 1);
    // A run with status error.
    let with_error = tmp("error");
    let mut rows = twenty();
    rows[3].status = "error";
    rows[3].success = false;
    write(&with_error, &rows, 20, 6);
    let o = reentry(&["check", "--min-success", "0.1"], &with_error);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("status error"));
    // Empty: a manifest and no part.
    let empty = tmp("empty");
    write(&empty, &[], 20, 6);
    let o = reentry(&["check", "--min-success", "0.1"], &empty);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no runs"));
    // Missing part files: one part of the good dataset removed.
    let missing = tmp("missing");
    write(&missing, &twenty(), 20, 6);
    std::fs::remove_file(missing.join("part-0-of-1-00001.parquet")).unwrap();
    let o = reentry(&["check", "--min-success", "0.1"], &missing);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("incomplete") && err.contains("6 of"), "{err}");
    // Sharded: shards 0/3 and 2/3 written, 1/3 never started; then 1/3 started but cut short.
    let sharded = tmp("sharded");
    write_shard(&sharded, &twenty(), 20, 6, (0, 3));
    write_shard(&sharded, &twenty(), 20, 6, (2, 3));
    let o = reentry(&["check", "--min-success", "0.1"], &sharded);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("7 of its campaign's 20 runs are missing")
            && err.contains("shard 1/3 never started"),
        "{err}"
    );
    assert!(
        !err.contains("shard 0/3") && !err.contains("shard 2/3"),
        "{err}"
    );
    let short: Vec<Row> = twenty();
    write_shard(&sharded, &short, 20, 3, (1, 3));
    std::fs::remove_file(sharded.join("part-1-of-3-00002.parquet")).unwrap();
    let o = reentry(&["check", "--min-success", "0.1"], &sharded);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && err.contains("shard 1/3 is missing 1 of its 7 runs"),
        "{err}"
    );
    let o = reentry(&["summarize", "--json"], &sharded);
    let s: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(s["missing_runs"], 1);
    assert_eq!(
        s["missing_shards"][0],
        "shard 1/3 is missing 1 of its 7 runs"
    );
    // Not a results directory at all.
    let o = reentry(&["check", "--min-success", "0.1"], &tmp("nothing"));
    assert!(!o.status.success());
}

/// Width and height from a PNG's IHDR chunk.
fn png_size(bytes: &[u8]) -> (u32, u32) {
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

#[test]
fn plot_writes_every_figure_as_png_and_svg() {
    let dir = tmp("plot");
    write(&dir, &twenty(), 20, 6);
    let out = dir.join("figures");
    let o = Command::new(env!("CARGO_BIN_EXE_reentry"))
        .arg("plot")
        .arg(&dir)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for (stem, size) in [
        ("footprint", (900, 900)),
        ("terminal_histograms", (1500, 900)),
        ("terminal_ecdf", (1500, 900)),
        ("replan_wall_time", (900, 560)),
        ("success_vs_driver", (900, 560)),
        ("failure_drivers", (1500, 520)),
    ] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert_eq!(png_size(&png), size, "{stem}");
        // Drawn, not blank: the decoded bitmap has non-white pixels, and it does not compress
        // as well as a white bitmap of the same size.
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
        assert!(inked > 0, "{stem}.png is blank");
        let mut blank = Vec::new();
        image::RgbImage::from_pixel(size.0, size.1, image::Rgb([255, 255, 255]))
            .write_to(
                &mut std::io::Cursor::new(&mut blank),
                image::ImageOutputFormat::Png,
            )
            .unwrap();
        assert!(
            png.len() > blank.len(),
            "{stem}.png is no larger than a blank one"
        );
        let svg = std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.starts_with("<svg"), "{stem}.svg");
        // A blank figure is one background rectangle; a drawn one has text and axis lines.
        assert!(
            svg.contains("<text") && svg.contains("<line"),
            "{stem}.svg is blank"
        );
    }
    let svg = |stem: &str| std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
    // The footprint: one circle per success that completed (15) plus the legend's, one
    // triangle per completed miss (runs 16, 18, 19, 20; 17 left the envelope) plus the legend's.
    let fp = svg("footprint");
    assert_eq!(fp.matches("<circle").count(), 15 + 1);
    assert!(
        fp.contains("19 completed runs (15 successes)"),
        "footprint title"
    );
    assert!(fp.contains("1 that did not complete not shown"));
    assert!(fp.contains("east error (m)") && fp.contains("north error (m)"));
    assert!(fp.contains("3σ ellipse"));
    // Histograms count the 19 completed runs in each panel.
    let h = svg("terminal_histograms");
    assert_eq!(h.matches("(19 runs)").count(), 6, "six panels of 19 runs");
    assert!(h.contains("truth − reference (m/s)"));
    // At least 5 bars per panel (the bin count is clamped to 5…60), plus the background.
    assert!(h.matches("<rect").count() > 6 * 5, "histogram bars");
    // Replan wall time: every synthetic run "replanned" (replan_count = position/1000 > 0).
    assert!(svg("replan_wall_time").contains("20 of 20 runs replanned"));
    // The driver: eta_d0 = 1 + position/100 ranks exactly with the position error, and the
    // failures are the largest errors, so it has the largest |ρ| with failure.
    let d = svg("success_vs_driver");
    assert!(d.contains("success rate against eta_d0"), "driver figure");
    assert!(
        d.contains("2 bins"),
        "20 continuous values make 2 bins of 10"
    );
}

/// `cargo test --release --test analysis_cli -- --ignored --nocapture`: summarize 100 000 rows
/// (50 parts of 2000) and print the wall time.
#[test]
#[ignore]
fn summarize_a_hundred_thousand_rows() {
    let dir = tmp("big");
    let rows: Vec<Row> = (0..100_000u64)
        .map(|k| Row {
            status: if k % 97 == 0 { "failed" } else { "ok" },
            success: k % 5 != 0,
            position_m: ((k * 2654435761) % 100_000) as f64 / 10.0,
            driver: (k % 1000) as f64,
            noise: (k % 13) as f64,
        })
        .collect();
    write(&dir, &rows, 100_000, 2000);
    let t = std::time::Instant::now();
    let o = reentry(&["summarize", "--json"], &dir);
    assert!(o.status.success());
    eprintln!("summarize 100 000 rows: {:.3} s", t.elapsed().as_secs_f64());
}

#[test]
fn empty_and_unrelated_directories_are_refused_in_one_sentence() {
    let empty = tmp("empty-summary");
    write(&empty, &[], 20, 6);
    let unrelated = tmp("unrelated");
    std::fs::create_dir_all(&unrelated).unwrap();
    std::fs::write(unrelated.join("notes.txt"), "not results").unwrap();
    for args in [&["summarize"][..], &["summarize", "--json"], &["plot"]] {
        for (dir, why) in [
            (
                &empty,
                "holds no runs yet (campaign synthetic, 20 runs expected)",
            ),
            (
                &unrelated,
                "has no manifest: it is not a campaign's results directory",
            ),
        ] {
            let o = reentry(args, dir);
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{args:?} on {}", dir.display());
            assert!(err.contains(why), "{args:?}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
            assert!(o.stdout.is_empty(), "{args:?} printed a summary of nothing");
        }
    }
}

#[test]
fn plot_draws_a_campaign_without_dispersions() {
    // The paper's scenarios: one run, nothing dispersed.
    let dir = tmp("plot-undispersed");
    let rows: Vec<Row> = twenty()
        .into_iter()
        .take(1)
        .map(|r| Row {
            driver: f64::NAN,
            ..r
        })
        .collect();
    write(&dir, &rows, 1, 1);
    let o = reentry(&["plot"], &dir);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for stem in [
        "footprint",
        "terminal_histograms",
        "terminal_ecdf",
        "replan_wall_time",
        "success_vs_driver",
        "failure_drivers",
    ] {
        for ext in ["png", "svg"] {
            let f = dir.join("plots").join(format!("{stem}.{ext}"));
            assert!(f.is_file(), "{} missing", f.display());
        }
    }
    let svg = std::fs::read_to_string(dir.join("plots/success_vs_driver.svg")).unwrap();
    assert!(
        svg.contains("no dispersed quantity"),
        "the figure says why it is empty"
    );
}

#[test]
fn a_closed_standard_output_ends_every_command_quietly() {
    let good = tmp("pipe-good");
    write(&good, &twenty(), 20, 6);
    let failing = tmp("pipe-failing");
    write(&failing, &twenty(), 20, 6);
    std::fs::remove_file(failing.join("part-0-of-1-00001.parquet")).unwrap();
    let bin = env!("CARGO_BIN_EXE_reentry");
    let dir = good.display().to_string();
    let bad = failing.display().to_string();
    let cases: [(&[&str], bool); 9] = [
        (&["simulate"], true),
        (&["summarize", &dir], true),
        (&["summarize", &dir, "--json"], true),
        (&["check", &dir, "--min-success", "0.1"], true),
        (&["plot", &dir], true),
        (&["--version"], true),
        (&["--help"], true),
        (&["summarize", "--help"], true),
        // The verdict is the exit status, printed or not.
        (&["check", &bad, "--min-success", "0.1"], false),
    ];
    for (args, ok) in cases {
        // A pipe whose reading end is gone: every write to it fails with EPIPE.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(bin)
            .args(args)
            .stdout(writer)
            .stderr(Stdio::piped())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.success(), ok, "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        if ok {
            assert!(err.is_empty(), "{args:?}: {err}");
        } else {
            assert!(err.contains("incomplete"), "{args:?}: {err}");
        }
    }
}

#[test]
fn a_manifest_with_an_impossible_shard_count_is_refused_not_walked() {
    // Walking 10^12 shards to list the missing ones would hang summarize and check.
    // The writer cannot pose such a shard (`Shard::new`), so the manifest is damaged by hand.
    let dir = tmp("shard-count");
    write_shard(&dir, &twenty(), 20, 6, (0, 1));
    let m = dir.join("manifest-0-of-1.json");
    let text = std::fs::read_to_string(&m).unwrap();
    assert!(text.contains("\"shard\": \"0/1\""), "{text}");
    std::fs::write(&m, text.replace("\"0/1\"", "\"0/1000000000000\"")).unwrap();
    for args in [&["summarize"][..], &["check", "--min-success", "0.1"]] {
        let o = reentry(args, &dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{args:?}");
        assert!(
            err.contains("manifest-0-of-1.json")
                && err.contains("shard 0/1000000000000: N may be at most 1000000"),
            "{args:?}: {err}"
        );
    }
}

#[test]
fn mixed_campaigns_and_edited_manifests_are_refused_naming_the_files() {
    let base = Manifest {
        campaign: "synthetic".into(),
        campaign_hash: "0123456789abcdef".into(),
        schema_version: SCHEMA_VERSION,
        crate_version: "test".into(),
        master_seed: 1,
        runs: 20,
        shard: Shard::ALL,
    };
    // Shard 0/2 of one campaign beside shard 1/2 of the same file with another seed (another
    // text, so another hash), and beside shard 1/2 of another schema version.
    let cases = [
        (
            "seed",
            Manifest {
                campaign_hash: "fedcba9876543210".into(),
                master_seed: 2,
                ..base.clone()
            },
            format!("campaign_hash fedcba9876543210, schema {SCHEMA_VERSION}, seed 2"),
        ),
        (
            "schema",
            Manifest {
                schema_version: SCHEMA_VERSION + 1,
                ..base.clone()
            },
            format!(
                "campaign_hash 0123456789abcdef, schema {}, seed 1",
                SCHEMA_VERSION + 1
            ),
        ),
    ];
    for (what, other, says) in cases {
        // The writer refuses to mix them (tests/campaign.rs); copying files in does not ask.
        let dir = tmp(&format!("mixed-{what}"));
        let elsewhere = tmp(&format!("mixed-{what}-other"));
        write_shard_of(&dir, &twenty(), 6, (0, 2), base.clone());
        write_shard_of(&elsewhere, &twenty(), 10, (1, 2), other);
        for f in std::fs::read_dir(&elsewhere).unwrap() {
            let p = f.unwrap().path();
            std::fs::copy(&p, dir.join(p.file_name().unwrap())).unwrap();
        }
        every_reader_refuses(
            &dir,
            &[
                "mixes the results of different campaigns",
                "part-1-of-2-00000.parquet",
                "manifest-1-of-2.json",
                &says,
            ],
        );
    }
    // A manifest whose run count was edited below the rows present.
    let edited = tmp("edited-runs");
    write(&edited, &twenty(), 20, 6);
    let m = edited.join("manifest-0-of-1.json");
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, text.replace("\"runs\": 20", "\"runs\": 10")).unwrap();
    let o = reentry(&["check", "--min-success", "0.1"], &edited);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("10 rows hold run ids beyond the 10 runs its manifests name (first: run 10)"),
        "{err}"
    );
    // A manifest listing a part with other rows than the file holds.
    let relisted = tmp("edited-rows");
    write(&relisted, &twenty(), 20, 6);
    let m = relisted.join("manifest-0-of-1.json");
    let text = std::fs::read_to_string(&m).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let first = v["parts"][0]["file"].as_str().unwrap().to_string();
    let mut v = v;
    v["parts"][0]["rows"] = serde_json::json!(5);
    std::fs::write(&m, serde_json::to_string(&v).unwrap()).unwrap();
    let o = reentry(&["summarize"], &relisted);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains(&format!("lists {first} with 5 rows, the file holds 6")),
        "{err}"
    );
}

#[test]
fn the_writer_refuses_a_directory_of_another_schema_version() {
    // The same campaign text written by a reentry of another results schema: resuming into it
    // would mix two row layouts.
    let dir = tmp("writer-schema");
    write(&dir, &twenty(), 20, 6);
    let m = Manifest {
        campaign: "synthetic".into(),
        campaign_hash: "0123456789abcdef".into(),
        schema_version: SCHEMA_VERSION + 1,
        crate_version: "test".into(),
        master_seed: 1,
        runs: 20,
        shard: Shard::ALL,
    };
    let err = Dataset::open(&dir, &m, "name = \"synthetic\"", true).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("manifest-0-of-1.json")
            && msg.contains(&format!("schema version {SCHEMA_VERSION}")),
        "{msg}"
    );
    // Without the manifest, the parts say the same.
    std::fs::remove_file(dir.join("manifest-0-of-1.json")).unwrap();
    let msg = Dataset::open(&dir, &m, "name = \"synthetic\"", true)
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("part-0-of-1-00000.parquet")
            && msg.contains(&format!("schema version {SCHEMA_VERSION}")),
        "{msg}"
    );
}

#[test]
fn a_dataset_of_another_schema_version_is_refused_by_every_reader() {
    // A whole directory written by a reentry of the next schema: consistent in itself, but
    // laid out otherwise than this reader knows.
    let dir = tmp("future-schema");
    let m = Manifest {
        campaign: "synthetic".into(),
        campaign_hash: "0123456789abcdef".into(),
        schema_version: SCHEMA_VERSION + 1,
        crate_version: "test".into(),
        master_seed: 1,
        runs: 20,
        shard: Shard::ALL,
    };
    write_shard_of(&dir, &twenty(), 6, (0, 1), m);
    let says = format!(
        "results schema version {}, but this reentry reads version {SCHEMA_VERSION} only",
        SCHEMA_VERSION + 1
    );
    every_reader_refuses(&dir, &[&says]);
}

/// `summarize`, `check`, `plot` and `replay` of `dir` each fail with one line holding every
/// one of `says`.
fn every_reader_refuses(dir: &Path, says: &[&str]) {
    for args in [
        &["summarize"][..],
        &["check", "--min-success", "0.1"],
        &["plot"],
        &["replay", "--run", "1"],
    ] {
        let o = reentry(args, dir);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{} {args:?}", dir.display());
        assert!(
            says.iter().all(|s| err.contains(s)),
            "{} {args:?}: {err}",
            dir.display()
        );
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}
