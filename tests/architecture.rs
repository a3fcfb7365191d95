//! The crate's shape (docs/architecture.md), checked on its sources: modules import only
//! what lies before them in the closed loop's data flow (and the simulation no table
//! writer), no library file grows past 700 lines and no library function past 100, the
//! library reads no environment variable, no function of the command line (`cli/`) is longer
//! than 60 lines, and the SCP solve is a loop of at most 80. Each rule is a function of the
//! tree it reads, and each is also fed a planted violation in a temporary tree, where it must
//! object.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The closed loop's blocks in data-flow order: each may use those before it.
const FLOW: [&str; 9] = [
    "vehicle",
    "dynamics",
    "trajectory",
    "sensors",
    "estimation",
    "guidance",
    "control",
    "simulation",
    "campaign",
];
/// Shared by every block and importing none: numbers, input files, tables.
const LEAVES: [&str; 3] = ["scalar", "input", "results"];

fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            out.extend(rust_files(&p));
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
    out.sort();
    out
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The top-level module a file of the library tree `src` belongs to.
fn module_of(src: &Path, path: &Path) -> String {
    let rel = path.strip_prefix(src).unwrap();
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The top-level modules `text` names as `crate::X`.
fn crate_uses(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        // `$crate::` and `reentry_schema::`-like names are not paths of this crate.
        if i > 0 && text[..i].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let rest = &text[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        out.insert(name);
    }
    out
}

/// Every use in the library tree `src` of a block that lies after the user in the data flow,
/// every use of `results` by the simulation (which returns values: the campaign and the
/// command line write the files), and every module that is in neither FLOW nor LEAVES.
fn flow_violations(src: &Path) -> Vec<String> {
    let mut violations = Vec::new();
    for f in rust_files(src) {
        let m = module_of(src, &f);
        if m == "lib" {
            continue;
        }
        let allowed: BTreeSet<&str> = match FLOW.iter().position(|b| *b == m) {
            Some(k) => FLOW[..k]
                .iter()
                .chain(LEAVES.iter())
                .copied()
                .filter(|u| !(m == "simulation" && *u == "results"))
                .collect(),
            None if LEAVES.contains(&m.as_str()) => ["scalar", "input"].into_iter().collect(),
            None => {
                violations.push(format!(
                    "{}: module {m} is in neither FLOW nor LEAVES",
                    f.display()
                ));
                continue;
            }
        };
        let text = std::fs::read_to_string(&f).unwrap();
        for used in crate_uses(&text) {
            if used != m && !allowed.contains(used.as_str()) && used != "VERSION" {
                violations.push(format!("{} ({m}) uses crate::{used}", f.display()));
            }
        }
    }
    violations
}

/// The files of `dir` longer than `max` lines.
fn long_files(dir: &Path, max: usize) -> Vec<String> {
    rust_files(dir)
        .into_iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(&f).unwrap().lines().count();
            (n > max).then(|| format!("{}: {n} lines", f.display()))
        })
        .collect()
}

/// The reads of an environment variable in `dir`. `env!` (compile time) is not a read.
fn env_reads(dir: &Path) -> Vec<String> {
    let mut reads = Vec::new();
    for f in rust_files(dir) {
        let text = std::fs::read_to_string(&f).unwrap();
        for needle in ["env::var", "env::vars", "var_os("] {
            if text.contains(needle) {
                reads.push(format!("{}: {needle}", f.display()));
            }
        }
    }
    reads
}

/// Each function of the source `text`: its name, first line (1-based) and length in lines,
/// from the `fn` line to the first closing brace at its own indentation.
fn functions(text: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        let t = l.trim_start();
        let indent = &l[..l.len() - t.len()];
        let Some(rest) = ["fn ", "pub fn ", "pub(crate) fn ", "pub(super) fn "]
            .iter()
            .find_map(|p| t.strip_prefix(p))
        else {
            continue;
        };
        if t.ends_with(';') {
            continue;
        }
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        let close = format!("{indent}}}");
        if let Some(end) = (i + 1..lines.len()).find(|&j| lines[j] == close) {
            out.push((name, i + 1, end - i + 1));
        }
    }
    out
}

/// The functions of `dir` longer than `max` lines.
fn long_functions(dir: &Path, max: usize) -> Vec<String> {
    let mut long = Vec::new();
    for f in rust_files(dir) {
        let text = std::fs::read_to_string(&f).unwrap();
        for (_, line, n) in functions(&text) {
            if n > max {
                long.push(format!("{}:{line}: {n} lines", f.display()));
            }
        }
    }
    long
}

#[test]
fn blocks_import_only_what_lies_before_them_in_the_data_flow() {
    let violations = flow_violations(&root().join("src"));
    assert!(violations.is_empty(), "{violations:#?}");
}

#[test]
fn no_library_file_is_longer_than_700_lines() {
    let long = long_files(&root().join("src"), 700);
    assert!(long.is_empty(), "{long:#?}");
}

#[test]
fn the_library_reads_no_environment_variable() {
    // Tests reach fault paths through the API (`RunOptions::faults`), diagnostics through
    // `Gpm::set_observer`.
    let reads = env_reads(&root().join("src"));
    assert!(reads.is_empty(), "{reads:#?}");
}

/// The length of the one function `solve` in the source `text`, lines.
fn solve_lines(text: &str) -> Result<usize, String> {
    let solve: Vec<_> = functions(text)
        .into_iter()
        .filter(|(name, _, _)| name == "solve")
        .collect();
    match solve.as_slice() {
        [(_, _, n)] => Ok(*n),
        _ => Err(format!("{} functions named solve", solve.len())),
    }
}

/// The SCP solve reads as its loop of named steps (`trajectory::gpm::iteration`).
#[test]
fn the_scp_solve_is_a_loop_of_at_most_80_lines() {
    let text = std::fs::read_to_string(root().join("src/trajectory/gpm/scp.rs")).unwrap();
    let n = solve_lines(&text).unwrap();
    assert!(n <= 80, "Gpm::solve has {n} lines");
}

#[test]
fn no_library_function_is_longer_than_100_lines() {
    let long = long_functions(&root().join("src"), 100);
    assert!(long.is_empty(), "{long:#?}");
}

#[test]
fn no_command_line_function_is_longer_than_60_lines() {
    let long = long_functions(&root().join("cli/src"), 60);
    assert!(long.is_empty(), "{long:#?}");
}

/// A temporary source tree of `files` (path, text), removed when dropped.
struct Planted(PathBuf);

impl Planted {
    fn new(name: &str, files: &[(&str, String)]) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "reentry-architecture-{name}-{}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        for (path, text) in files {
            let p = dir.join(path);
            std::fs::create_dir_all(p.parent().unwrap()).unwrap();
            std::fs::write(p, text).unwrap();
        }
        Self(dir)
    }
}

impl Drop for Planted {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// `n` lines of a function body (one statement each) inside `fn f() { … }`.
fn function_of(lines: usize) -> String {
    let body: String = (0..lines - 2)
        .map(|i| format!("    let _x{i} = {i};\n"))
        .collect();
    format!("fn f() {{\n{body}}}\n")
}

#[test]
fn a_planted_backward_import_is_caught() {
    let tree = Planted::new(
        "flow",
        &[
            ("lib.rs", "pub mod vehicle;\npub mod campaign;\n".into()),
            ("vehicle/mod.rs", "use crate::scalar::Real;\n".into()),
            (
                "vehicle/aero.rs",
                "use crate::campaign::Definition;\n".into(),
            ),
            ("campaign/mod.rs", "use crate::vehicle::Vehicle;\n".into()),
            (
                "simulation/outcome.rs",
                "use crate::results::Table;\n".into(),
            ),
            ("radar.rs", "use crate::vehicle::Vehicle;\n".into()),
        ],
    );
    let v = flow_violations(&tree.0);
    assert_eq!(v.len(), 3, "{v:#?}");
    assert!(
        v[0].ends_with("radar.rs: module radar is in neither FLOW nor LEAVES"),
        "{v:#?}"
    );
    assert!(
        v[1].ends_with("outcome.rs (simulation) uses crate::results"),
        "{v:#?}"
    );
    assert!(
        v[2].ends_with("aero.rs (vehicle) uses crate::campaign"),
        "{v:#?}"
    );
}

#[test]
fn a_planted_long_file_is_caught() {
    let line = |n: usize| "// a line\n".repeat(n);
    let tree = Planted::new("file", &[("at.rs", line(700)), ("over.rs", line(701))]);
    let v = long_files(&tree.0, 700);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(v[0].ends_with("over.rs: 701 lines"), "{v:#?}");
}

#[test]
fn a_planted_environment_read_is_caught() {
    let tree = Planted::new(
        "env",
        &[
            (
                "compile_time.rs",
                "const D: &str = env!(\"CARGO_MANIFEST_DIR\");\n".into(),
            ),
            (
                "read.rs",
                "fn f() -> bool { std::env::var(\"X\").is_ok() }\n".into(),
            ),
            (
                "read_os.rs",
                "fn f() -> bool { std::env::var_os(\"X\").is_some() }\n".into(),
            ),
        ],
    );
    let v = env_reads(&tree.0);
    assert!(v.iter().any(|r| r.contains("read.rs")), "{v:#?}");
    assert!(v.iter().any(|r| r.contains("read_os.rs")), "{v:#?}");
    assert!(!v.iter().any(|r| r.contains("compile_time.rs")), "{v:#?}");
}

#[test]
fn a_planted_long_function_is_caught() {
    let tree = Planted::new(
        "function",
        &[
            ("at.rs", function_of(60)),
            ("over.rs", format!("pub fn g();\n{}", function_of(61))),
        ],
    );
    let v = long_functions(&tree.0, 60);
    assert_eq!(v.len(), 1, "{v:#?}");
    assert!(v[0].ends_with("over.rs:2: 61 lines"), "{v:#?}");
}

#[test]
fn a_planted_long_solve_is_caught() {
    let long = format!(
        "impl S {{\n{}}}\n",
        function_of(81).replace("fn f()", "pub fn solve()")
    );
    assert_eq!(solve_lines(&long), Ok(81));
    assert!(solve_lines(&function_of(10)).is_err());
}
