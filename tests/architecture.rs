//! The crate's shape (docs/architecture.md), checked on its sources: modules import only
//! what lies before them in the closed loop's data flow, no library file grows past 700
//! lines, the library reads no environment variable, and no function of the command line
//! (`cli/`) is longer than 60 lines.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The closed loop's blocks in data-flow order: each may use those before it.
const FLOW: [&str; 8] = [
    "vehicle",
    "dynamics",
    "trajectory",
    "estimation",
    "guidance",
    "control",
    "simulation",
    "campaign",
];
/// Shared by every block and importing none: numbers, input files, tables.
const LEAVES: [&str; 3] = ["scalar", "config", "results"];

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

/// The top-level module a file of `src/` belongs to.
fn module_of(path: &Path) -> String {
    let rel = path.strip_prefix(root().join("src")).unwrap();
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

#[test]
fn blocks_import_only_what_lies_before_them_in_the_data_flow() {
    let mut violations = Vec::new();
    for f in rust_files(&root().join("src")) {
        let m = module_of(&f);
        if m == "lib" {
            continue;
        }
        let allowed: BTreeSet<&str> = match FLOW.iter().position(|b| *b == m) {
            Some(k) => FLOW[..k].iter().chain(LEAVES.iter()).copied().collect(),
            None if LEAVES.contains(&m.as_str()) => ["scalar", "config"].into_iter().collect(),
            None => panic!("{}: module {m} is in neither FLOW nor LEAVES", f.display()),
        };
        let text = std::fs::read_to_string(&f).unwrap();
        for used in crate_uses(&text) {
            if used != m && !allowed.contains(used.as_str()) && used != "VERSION" {
                violations.push(format!("{} ({m}) uses crate::{used}", f.display()));
            }
        }
    }
    assert!(violations.is_empty(), "{violations:#?}");
}

#[test]
fn no_library_file_is_longer_than_700_lines() {
    let long: Vec<String> = rust_files(&root().join("src"))
        .into_iter()
        .filter_map(|f| {
            let n = std::fs::read_to_string(&f).unwrap().lines().count();
            (n > 700).then(|| format!("{}: {n} lines", f.display()))
        })
        .collect();
    assert!(long.is_empty(), "{long:#?}");
}

#[test]
fn the_library_reads_no_environment_variable() {
    // Tests reach fault paths through the API (`RunOptions::faults`), diagnostics through
    // `Gpm::set_observer`. `env!` (compile time) is not a read.
    let mut reads = Vec::new();
    for f in rust_files(&root().join("src")) {
        let text = std::fs::read_to_string(&f).unwrap();
        for needle in ["env::var", "env::vars", "var_os("] {
            if text.contains(needle) {
                reads.push(format!("{}: {needle}", f.display()));
            }
        }
    }
    assert!(reads.is_empty(), "{reads:#?}");
}

#[test]
fn no_command_line_function_is_longer_than_60_lines() {
    let mut long = Vec::new();
    for f in rust_files(&root().join("cli/src")) {
        let text = std::fs::read_to_string(&f).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, l) in lines.iter().enumerate() {
            let t = l.trim_start();
            let indent = &l[..l.len() - t.len()];
            let is_fn =
                t.starts_with("fn ") || t.starts_with("pub fn ") || t.starts_with("pub(crate) fn ");
            if !is_fn || t.ends_with(';') {
                continue;
            }
            // The function ends at the first closing brace at its own indentation.
            let close = format!("{indent}}}");
            if let Some(end) = (i + 1..lines.len()).find(|&j| lines[j] == close) {
                let n = end - i + 1;
                if n > 60 {
                    long.push(format!("{}:{}: {n} lines", f.display(), i + 1));
                }
            }
        }
    }
    assert!(long.is_empty(), "{long:#?}");
}
