//! The campaign engine through the binary: reproducibility across threads and shards, resume
//! after SIGKILL, per-run failures, and the corpus of bad campaign files.

mod common;

use arrow::array::{Array, BooleanArray, Float64Array, ListArray, StringArray, UInt64Array};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

fn tmp(name: &str) -> common::Scratch {
    common::Scratch::new("campaign", name, true)
}

/// A small campaign: a coarse offline mesh (faster to plan), no replanning, a few dispersions.
fn small_campaign(dir: &Path, runs: u64, sampling: &str) -> PathBuf {
    let text = format!(
        r#"name = "small"
runs = {runs}
seed = 11
sampling = "{sampling}"

[mission.planner]
segments = 12
nodes = 96

[dispersions]
eta_d0 = {{ dist = "truncated_normal", mean = 1.0, sigma = 0.02, low = 0.9, high = 1.1 }}
eta_l1 = {{ dist = "log_normal", median = 1.0, sigma_log = 0.01 }}
initial_speed_mps = {{ dist = "normal", mean = 0.0, sigma = 2.0 }}
nav_position_sigma_m = {{ dist = "uniform", low = 5.0, high = 15.0 }}
failure_occurs = {{ dist = "bernoulli", p = 0.3 }}
failure_axis = {{ dist = "choice", values = [0.0, 1.0, 2.0] }}

[[correlated]]
quantities = ["eta_l0", "eta_d1"]
mean = [1.0, 1.0]
covariance = [[0.0004, 0.0002], [0.0002, 0.0004]]

[output]
part_runs = 2
"#
    );
    let p = dir.join("small.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn reentry() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reentry"))
}

/// `reentry run CAMPAIGN --out OUT EXTRA…`, its output whatever it is.
fn run_output(campaign: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    reentry()
        .arg("run")
        .arg(campaign)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

fn run(campaign: &Path, out: &Path, extra: &[&str]) {
    let o = run_output(campaign, out, extra);
    assert!(
        o.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Every row of every complete part in `dir`, keyed by run id; each row is the list of
/// (column, value) with wall times left out. Values are compared exactly (floats by bits).
fn rows(dir: &Path) -> BTreeMap<u64, Vec<(String, String)>> {
    let mut out = BTreeMap::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "parquet"))
        .collect();
    files.sort();
    for f in files {
        let reader = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(&f).unwrap())
            .unwrap()
            .build()
            .unwrap();
        for batch in reader {
            let batch = batch.unwrap();
            let schema = batch.schema();
            let ids = batch
                .column_by_name("run_id")
                .unwrap()
                .as_any()
                .downcast_ref::<UInt64Array>()
                .unwrap()
                .clone();
            for r in 0..batch.num_rows() {
                let mut row = Vec::new();
                for (c, field) in schema.fields().iter().enumerate() {
                    let name = field.name();
                    if name.ends_with("wall_s") {
                        continue;
                    }
                    let col = batch.column(c);
                    let any = col.as_any();
                    let v = if col.is_null(r) {
                        "null".to_string()
                    } else if let Some(a) = any.downcast_ref::<Float64Array>() {
                        format!("{:016x}", a.value(r).to_bits())
                    } else if let Some(a) = any.downcast_ref::<UInt64Array>() {
                        a.value(r).to_string()
                    } else if let Some(a) = any.downcast_ref::<BooleanArray>() {
                        a.value(r).to_string()
                    } else if let Some(a) = any.downcast_ref::<StringArray>() {
                        a.value(r).to_string()
                    } else if let Some(a) = any.downcast_ref::<ListArray>() {
                        let item = a.value(r);
                        let s = item.as_any().downcast_ref::<StringArray>().unwrap();
                        let v: Vec<&str> = (0..s.len()).map(|j| s.value(j)).collect();
                        format!("[{}]", v.join(","))
                    } else {
                        panic!("unexpected column type of {name}")
                    };
                    row.push((name.clone(), v));
                }
                assert!(
                    out.insert(ids.value(r), row).is_none(),
                    "run {} appears twice",
                    ids.value(r)
                );
            }
        }
    }
    out
}

#[test]
fn threads_and_shards_give_the_same_rows() {
    let dir = tmp("repro");
    for sampling in ["random", "latin_hypercube"] {
        let c = small_campaign(&dir, 6, sampling);
        let one = dir.join(format!("{sampling}-t1"));
        let two = dir.join(format!("{sampling}-t2"));
        run(&c, &one, &["--threads", "1"]);
        run(&c, &two, &["--threads", "2"]);
        let a = rows(&one);
        assert_eq!(a.len(), 6);
        assert_eq!(a, rows(&two), "{sampling}: threads 1 vs 2");
        // Three shards into one directory: their union is the unsharded campaign.
        let shards = dir.join(format!("{sampling}-shards"));
        for k in 0..3 {
            run(
                &c,
                &shards,
                &["--shard", &format!("{k}/3"), "--threads", "1"],
            );
        }
        assert_eq!(a, rows(&shards), "{sampling}: union of shards");
        // The dispersed inputs really vary, and runs are distinct.
        let eta: Vec<&String> = a
            .values()
            .map(|r| &r.iter().find(|(n, _)| n == "eta_d0").unwrap().1)
            .collect();
        assert!(eta.windows(2).any(|w| w[0] != w[1]));
    }
}

#[test]
fn a_killed_campaign_resumes_to_exactly_the_uninterrupted_rows() {
    let dir = tmp("resume");
    let c = small_campaign(&dir, 8, "random");
    let full = dir.join("full");
    run(&c, &full, &["--threads", "1"]);
    let expected = rows(&full);
    assert_eq!(expected.len(), 8);
    // Kill points: during the offline solve (nothing written), after one part, after three.
    for (k, parts_before_kill) in [0usize, 1, 3].iter().enumerate() {
        let out = dir.join(format!("killed{k}"));
        let mut child = reentry()
            .arg("run")
            .arg(&c)
            .arg("--out")
            .arg(&out)
            .args(["--threads", "1"])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let t0 = std::time::Instant::now();
        loop {
            let parts = std::fs::read_dir(&out)
                .map(|d| {
                    d.filter(|e| {
                        let n = e.as_ref().unwrap().file_name();
                        let n = n.to_string_lossy();
                        n.starts_with("part-") && n.ends_with(".parquet")
                    })
                    .count()
                })
                .unwrap_or(0);
            let planning = *parts_before_kill == 0 && t0.elapsed().as_secs_f64() > 1.0;
            if (*parts_before_kill > 0 && parts >= *parts_before_kill) || planning {
                break;
            }
            if child.try_wait().unwrap().is_some() {
                panic!("campaign finished before the kill point {parts_before_kill}");
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        if out.exists() {
            // Whatever is there under a final name is complete data.
            let partial = rows(&out);
            assert!(partial.len() < 8);
            for (id, row) in &partial {
                assert_eq!(Some(row), expected.get(id), "run {id} before resume");
            }
        }
        run(&c, &out, &["--threads", "1", "--resume"]);
        assert_eq!(rows(&out), expected, "kill point {parts_before_kill}");
    }
    // Resuming a finished campaign flies nothing and changes nothing.
    run(&c, &full, &["--resume"]);
    assert_eq!(rows(&full), expected);
    // Without --resume an existing result directory is refused.
    let o = reentry()
        .arg("run")
        .arg(&c)
        .arg("--out")
        .arg(&full)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    // A changed campaign file refuses to resume into the old directory.
    let text = std::fs::read_to_string(&c)
        .unwrap()
        .replace("seed = 11", "seed = 12");
    let changed = dir.join("changed.toml");
    std::fs::write(&changed, text).unwrap();
    let o = reentry()
        .arg("run")
        .arg(&changed)
        .arg("--out")
        .arg(&full)
        .arg("--resume")
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("different campaign"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn a_panicking_or_non_finite_run_is_an_error_row_and_the_others_complete() {
    let dir = tmp("faults");
    let c = small_campaign(&dir, 6, "random");
    let out = dir.join("out");
    let o = run_output(&c, &out, &["--inject-faults", "panic:1,nonfinite:4"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r = rows(&out);
    assert_eq!(r.len(), 6);
    let get = |id: u64, col: &str| {
        r[&id]
            .iter()
            .find(|(n, _)| n == col)
            .map(|x| x.1.clone())
            .unwrap()
    };
    assert_eq!(get(1, "status"), "error");
    assert!(get(1, "reason").contains("panic"), "{}", get(1, "reason"));
    assert_eq!(get(4, "status"), "error");
    assert!(
        get(4, "reason").contains("non_finite"),
        "{}",
        get(4, "reason")
    );
    for id in [0, 2, 3, 5] {
        assert_ne!(
            get(id, "status"),
            "error",
            "run {id}: {}",
            get(id, "reason")
        );
    }
    // A state that overflowed has no terminal errors: all NaN, none a number among NaNs.
    let nan = format!("{:016x}", f64::NAN.to_bits());
    for c in [
        "final_altitude_error_m",
        "final_position_error_m",
        "final_speed_error_mps",
        "final_flight_path_error_deg",
        "final_heading_error_deg",
    ] {
        assert_eq!(get(4, c), nan, "run 4's {c}");
    }
    // The panic is the row's; the hook prints no raw panic line of its own.
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!err.contains("panicked at"), "{err}");
    let s = reentry().arg("summarize").arg(&out).output().unwrap();
    let text = String::from_utf8_lossy(&s.stdout);
    let pos = text
        .lines()
        .find(|l| l.starts_with("final_position_error_m"))
        .unwrap_or_else(|| panic!("{text}"));
    let n: usize = pos.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert_eq!(n, 4, "the percentiles count the 4 runs with errors: {pos}");
}

/// `reentry run FILE --out OUT` must fail in one sentence naming the file, `key` and `line`,
/// and create no output directory.
fn assert_refused(file: &Path, out: &Path, key: &str, line: usize) {
    let o = run_output(file, out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    let name = file.file_name().unwrap().to_string_lossy();
    assert!(!o.status.success(), "{name} was accepted");
    assert!(err.contains(&*name), "{name}: {err}");
    assert!(err.contains(key), "{name}: expected key {key}: {err}");
    assert!(
        err.contains(&format!("line {line}")),
        "{name}: expected line {line}: {err}"
    );
    assert_eq!(err.trim().lines().count(), 1, "{name}: {err}");
    assert!(!out.exists(), "{name}: an output directory was created");
}

#[test]
fn bad_campaign_files_name_line_and_key_and_write_nothing() {
    let dir = tmp("bad");
    let head = "name = \"bad\"\nruns = 4\nseed = 1\n";
    // (text after the header, key expected in the message, line expected)
    let cases: &[(&str, &str, usize)] = &[
        ("colour = \"red\"\n", "colour", 4),
        (
            "[dispersions]\neta_d0 = { dist = \"normal\", mean = 1.0, sigma = -0.1 }\n",
            "dispersions.eta_d0",
            5,
        ),
        (
            "[dispersions]\neta_d0 = { dist = \"uniform\", low = 1.2, high = 0.8 }\n",
            "dispersions.eta_d0",
            5,
        ),
        (
            "[dispersions]\neta_d0 = { dist = \"uniform\", low = 0.0, high = 1.2 }\n",
            "dispersions.eta_d0",
            5,
        ),
        (
            "[dispersions]\nfailure_occurs = { dist = \"bernoulli\", p = 1.5 }\n",
            "dispersions.failure_occurs",
            5,
        ),
        (
            "[dispersions]\nwind_speed = { dist = \"fixed\", value = 3.0 }\n",
            "dispersions.wind_speed",
            5,
        ),
        (
            "[dispersions]\neta_d0 = { dist = \"gamma\", k = 2.0 }\n",
            "dispersions.eta_d0",
            5,
        ),
        (
            "[dispersions]\nnav_position_sigma_m = { dist = \"normal\", mean = 10.0, sigma = 3.0 }\n",
            "dispersions.nav_position_sigma_m",
            5,
        ),
        (
            "[dispersions]\neta_l0 = { dist = \"log_normal\", median = -1.0, sigma_log = 0.1 }\n",
            "dispersions.eta_l0",
            5,
        ),
        (
            "[dispersions]\nfailure_axis = { dist = \"choice\", values = [0.0, 3.0] }\n",
            "dispersions.failure_axis",
            5,
        ),
        (
            "[dispersions]\nfailure_axis = { dist = \"choice\", values = [0.0, 1.0], weights = [1.0] }\n",
            "dispersions.failure_axis",
            5,
        ),
        (
            "[[correlated]]\nquantities = [\"eta_d0\", \"eta_d1\"]\nmean = [1.0, 1.0]\ncovariance = [[1.0, 2.0], [2.0, 1.0]]\n",
            "correlated.0.covariance",
            7,
        ),
        (
            "[flight.rates]\ncontrol_hz = -50.0\n",
            "flight.rates.control_hz",
            5,
        ),
        ("[flight.truth_eta]\nl1 = 0.0\n", "flight.truth_eta.l1", 5),
        ("[mission.planner]\nsegments = \"many\"\n", "segments", 5),
        (
            "[success]\nmax_position_error_m = -5.0\n",
            "success.max_position_error_m",
            5,
        ),
        ("[flight.vehicle]\nmass_kg = 900.0\n", "flight.vehicle", 4),
        ("[output]\npart_runs = 0\n", "output.part_runs", 5),
        // Correlated groups keep the quantities' range rules.
        (
            "[[correlated]]\nquantities = [\"failure_occurs\"]\nmean = [0.5]\ncovariance = [[0.01]]\n",
            "correlated.0.mean",
            6,
        ),
        (
            "[[correlated]]\nquantities = [\"eta_d0\", \"nav_position_sigma_m\"]\nmean = [1.0, 10.0]\ncovariance = [[0.01, 0.0], [0.0, 9.0]]\n",
            "correlated.0.mean",
            6,
        ),
        (
            "[[correlated]]\nquantities = [\"eta_l0\"]\nmean = [0.3]\ncovariance = [[0.01]]\n",
            "correlated.0.mean",
            6,
        ),
        // Draws that would overflow to ±inf.
        (
            "[dispersions]\ninitial_altitude_m = { dist = \"uniform\", low = -1.7e308, high = 1.7e308 }\n",
            "dispersions.initial_altitude_m",
            5,
        ),
        (
            "[dispersions]\ninitial_speed_mps = { dist = \"normal\", mean = 0.0, sigma = 1e308 }\n",
            "dispersions.initial_speed_mps",
            5,
        ),
        // NaN and out-of-range mission and planner numbers, before they reach the planner.
        (
            "[mission.cost]\nkind = \"target_miss\"\naltitude_m = 30000.0\nlongitude_deg = 50.0\nlatitude_deg = nan\n",
            "mission.cost.latitude_deg",
            8,
        ),
        (
            "[mission.cost]\nkind = \"target_miss\"\naltitude_m = nan\nlongitude_deg = 50.0\nlatitude_deg = 25.0\n",
            "mission.cost.altitude_m",
            6,
        ),
        (
            "[mission.guess]\nalpha_deg = nan\n",
            "mission.guess.alpha_deg",
            5,
        ),
        (
            "[mission.guess]\nbank_deg = 400.0\n",
            "mission.guess.bank_deg",
            5,
        ),
        (
            "[flight.replan.target]\nlatitude_deg = nan\n",
            "flight.replan.target.latitude_deg",
            5,
        ),
        (
            "[flight.replan.target]\naltitude_m = -inf\n",
            "flight.replan.target.altitude_m",
            5,
        ),
        (
            "[mission.planner]\ncost_tolerance = nan\n",
            "mission.planner.cost_tolerance",
            5,
        ),
        (
            "[mission.planner]\nnodes = 100000000\n",
            "mission.planner.nodes",
            5,
        ),
        ("[vehicle]\nmass_kg = -1.0\n", "vehicle.mass_kg", 5),
    ];
    assert!(cases.len() >= 15);
    for (k, (body, key, line)) in cases.iter().enumerate() {
        let file = dir.join(format!("bad{k}.toml"));
        std::fs::write(&file, format!("{head}{body}")).unwrap();
        assert_refused(&file, &dir.join(format!("out{k}")), key, *line);
    }
    // Missing required keys and a non-positive run count.
    for (k, text) in ["runs = 3\nseed = 1\n", "name = \"x\"\nruns = 0\nseed = 1\n"]
        .iter()
        .enumerate()
    {
        let file = dir.join(format!("req{k}.toml"));
        std::fs::write(&file, text).unwrap();
        let o = reentry().arg("run").arg(&file).output().unwrap();
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("req{k}.toml")), "{err}");
    }
}

#[test]
fn sizes_and_counts_are_bounded_before_any_work() {
    let dir = tmp("bounds");
    std::fs::create_dir_all(&dir).unwrap();
    // Campaign sizes: (file text, key, line).
    let files: &[(&str, &str, usize)] = &[
        ("name = \"b\"\nruns = 1000000000000\nseed = 1\n", "runs", 2),
        (
            "name = \"b\"\nruns = 9223372036854775807\nseed = 1\n",
            "runs",
            2,
        ),
        (
            "name = \"b\"\nruns = 4\nseed = 1\n[output]\npart_runs = 9223372036854775807\n",
            "output.part_runs",
            5,
        ),
        (
            "name = \"b\"\nruns = 4\nseed = 1\n[output]\npart_runs = 1000000000\n",
            "output.part_runs",
            5,
        ),
    ];
    for (k, (text, key, line)) in files.iter().enumerate() {
        let file = dir.join(format!("size{k}.toml"));
        std::fs::write(&file, text).unwrap();
        assert_refused(&file, &dir.join(format!("size-out{k}")), key, *line);
    }
    // A campaign file larger than any input may be, padded with a comment.
    let big = dir.join("big.toml");
    let pad = "#".repeat(2 << 20);
    std::fs::write(&big, format!("name = \"b\"\nruns = 4\nseed = 1\n{pad}\n")).unwrap();
    let o = reentry().arg("run").arg(&big).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("bytes"), "{err}");
    // Run options: (extra arguments, what the message names).
    let c = small_campaign(&dir, 4, "latin_hypercube");
    let file_out = dir.join("a-file");
    std::fs::write(&file_out, "not a directory").unwrap();
    let file_out = file_out.display().to_string();
    let options: &[(&[&str], &str)] = &[
        (&["--shard", "0/1000000000000"], "--shard"),
        (&["--shard", "0/18446744073709551615"], "--shard"),
        (&["--shard", "0/5"], "exceeds the campaign's 4 runs"),
        (&["--threads", "10000"], "--threads"),
        (&["--threads", "18446744073709551615"], "--threads"),
        (&["--out", &file_out], "not a directory"),
    ];
    for (k, (extra, says)) in options.iter().enumerate() {
        let out = dir.join(format!("opt-out{k}"));
        let mut cmd = reentry();
        cmd.arg("run").arg(&c);
        if !extra.contains(&"--out") {
            cmd.arg("--out").arg(&out);
        }
        let o = cmd.args(*extra).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} was accepted");
        assert!(err.contains(says), "{extra:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{extra:?}: {err}");
        assert!(!err.contains("offline reference"), "{extra:?}: {err}");
        assert!(!out.exists(), "{extra:?}: an output directory was created");
    }
    assert_eq!(
        std::fs::read_to_string(&file_out).unwrap(),
        "not a directory"
    );
}

#[test]
fn another_campaigns_parts_are_refused_with_or_without_their_manifest() {
    let dir = tmp("foreign");
    let a = small_campaign(&dir, 4, "random");
    let done = dir.join("done");
    run(&a, &done, &[]);
    // The same campaign with another seed: another text, another hash.
    let b = dir.join("other-seed.toml");
    let text = std::fs::read_to_string(&a).unwrap();
    std::fs::write(&b, text.replace("seed = 11", "seed = 12")).unwrap();
    // A copy of the finished directory that lost its manifest and its second part.
    let lost = dir.join("lost");
    std::fs::create_dir_all(&lost).unwrap();
    std::fs::copy(
        done.join("part-0-of-1-00000.parquet"),
        lost.join("part-0-of-1-00000.parquet"),
    )
    .unwrap();
    for extra in [&[][..], &["--resume"]] {
        let o = run_output(&b, &lost, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{extra:?} mixed two campaigns");
        assert!(
            err.contains("part-0-of-1-00000.parquet")
                && err.contains("holds results of a different campaign file"),
            "{extra:?}: {err}"
        );
        assert!(!err.contains("offline reference"), "{extra:?}: {err}");
    }
    let names: Vec<String> = std::fs::read_dir(&lost)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert_eq!(names, ["part-0-of-1-00000.parquet"], "nothing was written");
    // The same campaign without --resume is refused too (the parts are the data); with it,
    // the lost runs are flown again and the rows equal the uninterrupted ones.
    let o = run_output(&a, &lost, &[]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--resume"));
    run(&a, &lost, &["--resume"]);
    assert_eq!(rows(&lost), rows(&done));
}

#[test]
fn a_write_failure_stops_the_campaign_and_keeps_the_complete_parts() {
    let dir = tmp("write-fault");
    let c = small_campaign(&dir, 10, "random");
    let out = dir.join("out");
    // Parts of 2 runs; the second part's write fails, as on a full disk.
    let o = run_output(&c, &out, &["--threads", "1", "--inject-faults", "write:1"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{err}");
    assert!(
        err.contains("injected write failure")
            && err.contains("stopped after 4 of the 10 runs to fly"),
        "{err}"
    );
    assert_eq!(rows(&out).len(), 2, "the first part stays, complete");
    // Resume flies the rest, and the rows equal an uninterrupted campaign's.
    run(&c, &out, &["--resume"]);
    let whole = dir.join("whole");
    run(&c, &whole, &[]);
    assert_eq!(rows(&out), rows(&whole));
}

#[test]
fn replay_reproduces_a_dispersed_run_exactly_and_reports_a_mismatch() {
    let dir = tmp("replay");
    let c = small_campaign(&dir, 4, "latin_hypercube");
    let out = dir.join("out");
    run(&c, &out, &[]);
    let stored = rows(&out);
    // A run with an actuator failure drawn, if any, else run 1: either way every quantity is
    // dispersed, so nothing about the run is the campaign's nominal.
    let get = |id: u64, col: &str| {
        stored[&id]
            .iter()
            .find(|(n, _)| n == col)
            .map(|x| x.1.clone())
            .unwrap()
    };
    let id = (0..4)
        .find(|id| get(*id, "failure_applied") == "true")
        .unwrap_or(1);
    let replay = dir.join("replay");
    let o = reentry()
        .args(["replay"])
        .arg(&out)
        .args(["--run", &id.to_string(), "--out"])
        .arg(&replay)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(stdout.contains("reproduced exactly"), "{stdout}");
    // Independently of the binary's own comparison: the replayed row, read back with arrow,
    // equals the stored one bit for bit (wall times aside).
    let only = dir.join("replayed-row");
    std::fs::create_dir_all(&only).unwrap();
    std::fs::copy(replay.join("run.parquet"), only.join("run.parquet")).unwrap();
    let replayed = rows(&only);
    assert_eq!(replayed.len(), 1);
    assert_eq!(replayed[&id], stored[&id]);
    // The full history: 10 Hz over the whole flight.
    let h = ParquetRecordBatchReaderBuilder::try_new(
        std::fs::File::open(replay.join("history.parquet")).unwrap(),
    )
    .unwrap();
    let n = h.metadata().file_metadata().num_rows() as f64;
    let final_time: f64 =
        f64::from_bits(u64::from_str_radix(&get(id, "final_time_s"), 16).unwrap());
    assert!(
        (n - 10.0 * final_time).abs() < 3.0,
        "{n} history rows for {final_time} s"
    );
    for f in ["errors.png", "attitude.png", "path.png", "replans.parquet"] {
        assert!(replay.join(f).is_file(), "{f}");
    }
    // A replay that does not reproduce (a fault injected into the re-flown run) is reported
    // with the columns that differ, and exits non-zero.
    let o = reentry()
        .args(["replay"])
        .arg(&out)
        .args(["--run", &id.to_string(), "--no-plots", "--out"])
        .arg(dir.join("bad"))
        .args(["--inject-faults", &format!("panic:{id}")])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("replay of run {id} differs")) && err.contains("status"),
        "{err}"
    );
    // A run the dataset does not hold.
    let o = reentry()
        .args(["replay"])
        .arg(&out)
        .args(["--run", "9"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("no part file holds run 9"));
}

#[test]
fn one_directory_holds_one_shard_count_and_one_writer_per_shard() {
    let dir = tmp("shardlock");
    let c = small_campaign(&dir, 3, "random");
    let out = dir.join("out");
    run(&c, &out, &["--shard", "0/3"]);
    // Another shard count into the same directory would overlap the run sets.
    let o = reentry()
        .arg("run")
        .arg(&c)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "0/1"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("same count N") && err.contains("0/3"), "{err}");
    // A shard whose lock another process holds (a retried task whose first attempt still
    // runs) is refused, and nothing of it is written.
    let lock = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(out.join(".lock-1-of-3"))
        .unwrap();
    lock.lock().unwrap();
    let o = reentry()
        .arg("run")
        .arg(&c)
        .arg("--out")
        .arg(&out)
        .args(["--shard", "1/3", "--resume"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("being written by another process"), "{err}");
    assert!(!out.join("manifest-1-of-3.json").exists());
    drop(lock);
    run(&c, &out, &["--shard", "1/3", "--resume"]);
    assert!(out.join("manifest-1-of-3.json").exists());
}

/// Run `cmd`, killing it if it has not ended within a minute (a reader that opens a FIFO
/// blocks forever): its output, or a panic naming what hung.
fn bounded(cmd: &mut Command, what: &str) -> std::process::Output {
    let mut child = cmd
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed().as_secs() > 60 {
            let _ = child.kill();
            panic!("{what} hung");
        }
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    child.wait_with_output().unwrap()
}

/// A finished 4-run dataset (two parts) of the small campaign, its file and directory.
fn finished(name: &str) -> (common::Scratch, PathBuf, PathBuf) {
    let dir = tmp(name);
    let c = small_campaign(&dir, 4, "random");
    let out = dir.join("out");
    run(&c, &out, &[]);
    (dir, c, out)
}

/// A name in a dataset that is not a regular file (a FIFO under a part's or a manifest's
/// name) is refused by every reader and by resume, naming it, instead of blocking on it.
#[test]
fn non_regular_files_in_a_dataset_are_refused_by_name() {
    let (dir, c, out) = finished("fifo");
    for name in ["part-0-of-1-00099.parquet", "manifest-1-of-1.json"] {
        let d = dir.join(format!("with-{name}"));
        std::fs::create_dir_all(&d).unwrap();
        for e in std::fs::read_dir(&out).unwrap() {
            let p = e.unwrap().path();
            std::fs::copy(&p, d.join(p.file_name().unwrap())).unwrap();
        }
        let fifo = d.join(name);
        let made = Command::new("mkfifo").arg(&fifo).status().unwrap();
        assert!(made.success());
        for (what, mut cmd) in [
            ("summarize", {
                let mut c = reentry();
                c.arg("summarize").arg(&d);
                c
            }),
            ("check", {
                let mut c = reentry();
                c.arg("check").arg(&d).arg("--min-success").arg("0.1");
                c
            }),
            ("run --resume", {
                let mut cmd = reentry();
                cmd.arg("run").arg(&c).arg("--out").arg(&d).arg("--resume");
                cmd
            }),
        ] {
            let o = bounded(&mut cmd, &format!("{what} with a FIFO {name}"));
            let err = String::from_utf8_lossy(&o.stderr);
            assert!(!o.status.success(), "{what} accepted a FIFO {name}");
            assert!(
                err.contains(name) && err.contains("not a regular file"),
                "{what}: {err}"
            );
            assert!(!err.contains("offline reference"), "{what}: {err}");
        }
    }
}

/// A manifest that lists a part that is gone, and a part copied under another part's name,
/// are damage: `check` fails naming the part, resume refuses naming the copy.
#[test]
fn manifests_and_parts_that_disagree_are_refused() {
    let (_dir, c, out) = finished("disagree");
    let manifest = out.join("manifest-0-of-1.json");
    let text = std::fs::read_to_string(&manifest).unwrap();
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["parts"]
        .as_array_mut()
        .unwrap()
        .push(serde_json::json!({"file": "part-0-of-1-00077.parquet", "rows": 2}));
    std::fs::write(&manifest, serde_json::to_string_pretty(&m).unwrap()).unwrap();
    let o = reentry()
        .args(["check", "--min-success", "0.1"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "check passed with a listed part gone");
    assert!(err.contains("part-0-of-1-00077.parquet"), "{err}");
    let o = run_output(&c, &out, &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "resume accepted a listed part gone");
    assert!(err.contains("part-0-of-1-00077.parquet"), "{err}");
    // The manifest restored, a part copied under a new name: resume refuses, naming it.
    std::fs::write(&manifest, &text).unwrap();
    std::fs::copy(
        out.join("part-0-of-1-00000.parquet"),
        out.join("part-0-of-1-00050.parquet"),
    )
    .unwrap();
    let o = run_output(&c, &out, &["--resume"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "resume accepted a duplicated part");
    assert!(err.contains("part-0-of-1-00050.parquet"), "{err}");
    let after = std::fs::read_to_string(&manifest).unwrap();
    assert!(!after.contains("00050"), "the copy reached the manifest");
}

/// An output that cannot be written fails before the offline solve, and a fault named for a
/// run that does not exist is refused.
#[test]
fn an_unwritable_out_and_a_fault_beyond_the_runs_fail_before_any_work() {
    let dir = tmp("early");
    let c = small_campaign(&dir, 3, "random");
    let file = dir.join("a-file");
    std::fs::write(&file, "x").unwrap();
    for (out, extra) in [
        (PathBuf::from("/dev/full/x"), &[][..]),
        (file.join("below"), &[][..]),
        (dir.join("fine"), &["--inject-faults", "panic:999999"][..]),
    ] {
        let o = run_output(&c, &out, extra);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{}: accepted", out.display());
        assert!(!err.contains("offline reference"), "{err}");
        assert_eq!(err.lines().count(), 1, "one sentence: {err}");
    }
    assert!(
        !dir.join("fine").exists(),
        "a refused campaign writes nothing"
    );
}

/// `replay` writes beside the dataset by default, so the readers' globs over the dataset see
/// its rows only.
#[test]
fn replay_writes_outside_the_dataset_by_default() {
    let (dir, _c, out) = finished("replay-out");
    let o = reentry()
        .args(["replay", "--run", "0", "--no-plots"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("out-replay-run-0").join("run.parquet").exists());
    let inside: Vec<PathBuf> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_dir())
        .collect();
    assert!(inside.is_empty(), "{inside:?}");
    assert_eq!(rows(&out).len(), 4);
}

/// A dispersion that draws a flight beyond a flight setting's bound (an unbounded normal of
/// the initial altitude with σ = 8 km against the ±10 km bound) is refused before the first
/// run, naming the run and the key.
#[test]
fn a_draw_beyond_a_flight_bound_is_refused_before_any_run() {
    let dir = tmp("draws");
    let c = dir.join("wide.toml");
    std::fs::write(
        &c,
        "name = \"wide\"\nruns = 40\nseed = 3\nsampling = \"latin_hypercube\"\n\n\
         [dispersions]\ninitial_altitude_m = { dist = \"normal\", mean = 0.0, sigma = 8000.0 }\n",
    )
    .unwrap();
    let out = dir.join("out");
    let o = run_output(&c, &out, &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "accepted");
    assert!(
        err.contains("run ") && err.contains("flight.initial_offset.altitude_m"),
        "{err}"
    );
    assert!(!err.contains("offline reference"), "{err}");
    assert!(!out.exists(), "a refused campaign writes nothing");
}

/// The gate's line ("gate PASS: …") of a command's standard output or error.
fn gate_line(o: &std::process::Output) -> String {
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    all.lines()
        .find(|l| l.contains("gate "))
        .unwrap_or_else(|| panic!("no gate line in {all}"))
        .trim_start_matches("error: ")
        .to_string()
}

#[test]
fn the_sequential_gate_decides_on_a_prefix_whatever_the_threads() {
    let dir = tmp("gate");
    let c = small_campaign(&dir, 12, "random");
    let full = dir.join("full");
    run(&c, &full, &["--threads", "2"]);
    let all = rows(&full);
    let success: Vec<bool> = all
        .values()
        .map(|r| r.iter().find(|(n, _)| n == "success").unwrap().1 == "true")
        .collect();
    // The campaign's outcomes decide the gate early at a threshold far from their rate.
    let k = success.iter().filter(|s| **s).count();
    let threshold = if k * 2 >= success.len() { "0.3" } else { "0.7" };
    let args = ["--gate", threshold, "--alpha", "0.2"];
    let mut lines = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.join(format!("gate-t{threads}"));
        let o = run_output(&c, &out, &[&["--threads", threads][..], &args].concat());
        lines.push((gate_line(&o), o.status.code()));
        // What it flew is a normal dataset: its rows are the full campaign's.
        let flown = rows(&out);
        assert!(
            flown.len() < 12,
            "the gate stopped nothing: {}",
            flown.len()
        );
        for (id, row) in &flown {
            assert_eq!(Some(row), all.get(id), "run {id}");
        }
        // `check --gate` on it gives the same verdict; `--resume` completes the campaign.
        let o = reentry()
            .args(["check"])
            .arg(&out)
            .args(args)
            .output()
            .unwrap();
        assert_eq!(
            (gate_line(&o), o.status.code()),
            lines[0],
            "check on t{threads}"
        );
        run(&c, &out, &["--resume"]);
        assert_eq!(rows(&out), all);
    }
    assert_eq!(lines[0], lines[1], "1 and 2 threads");
    // Two shards flown into one directory: the same prefix, the same verdict.
    let shards = dir.join("gate-shards");
    for k in 0..2 {
        run(
            &c,
            &shards,
            &["--shard", &format!("{k}/2"), "--threads", "1"],
        );
    }
    let o = reentry()
        .arg("check")
        .arg(&shards)
        .args(args)
        .output()
        .unwrap();
    assert_eq!((gate_line(&o), o.status.code()), lines[0], "two shards");
    // The SPRT form through the same flags.
    let o = reentry()
        .arg("check")
        .arg(&full)
        .args([
            "--gate",
            threshold,
            "--alpha",
            "0.2",
            "--indifference",
            "0.1",
        ])
        .output()
        .unwrap();
    assert!(
        gate_line(&o).contains("SPRT of P + 0.1 against P"),
        "{}",
        gate_line(&o)
    );
    assert!(
        lines[0].0.contains("PASS") || lines[0].0.contains("FAIL"),
        "{:?}",
        lines[0]
    );
    // At a threshold equal to the rate, eight runs cannot decide at α = 0.01: UNDECIDED, exit 3.
    let eight = small_campaign(&dir, 8, "random");
    let out = dir.join("undecided");
    let o = run_output(&eight, &out, &["--gate", "0.5", "--alpha", "0.01"]);
    assert!(gate_line(&o).contains("UNDECIDED"), "{}", gate_line(&o));
    assert_eq!(o.status.code(), Some(3));
    assert_eq!(rows(&out).len(), 8);
    // A gate on one shard is refused before any work.
    let o = run_output(&c, &dir.join("shard"), &["--shard", "0/2", "--gate", "0.8"]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("--shard"));
    assert!(!dir.join("shard").exists());
}

#[test]
fn a_run_logs_progress_lines_when_stderr_is_not_a_terminal() {
    let dir = tmp("progress");
    let c = small_campaign(&dir, 10, "random");
    let o = run_output(&c, &dir.join("out"), &["--threads", "2"]);
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("progress: "))
        .collect();
    // One line at each tenth: 10 runs, 10 lines, the last one complete.
    assert_eq!(lines.len(), 10, "{err}");
    assert!(
        lines[9].starts_with("progress: 10/10 runs (100 %)"),
        "{}",
        lines[9]
    );
    assert!(
        lines
            .iter()
            .all(|l| l.contains("successes") && l.contains("ETA"))
    );
}
