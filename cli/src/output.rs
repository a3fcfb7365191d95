//! What every subcommand shares: how it stops, how it prints, how it reads input files.

use std::path::Path;

/// Why a command stopped before its end.
pub enum Stop {
    /// An error, reported in one sentence on stderr.
    Error(String),
    /// Standard output was closed (`reentry summarize DIR | head -1`): stop quietly, as Unix
    /// tools do. Everything written to files before is complete.
    Closed,
    /// The sequential gate reached the campaign's last run without a verdict: one sentence on
    /// stderr and exit status [`UNDECIDED_EXIT`].
    Undecided(String),
}

/// Exit status of a gate that could not decide (1 is a failure or an error, 2 a usage error).
pub const UNDECIDED_EXIT: u8 = 3;

impl From<String> for Stop {
    fn from(message: String) -> Self {
        Stop::Error(message)
    }
}

/// The result of a subcommand.
pub type Outcome = Result<(), Stop>;

/// A failed write to standard output as a [`Stop`].
pub fn stdout_failed(e: std::io::Error) -> Stop {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Stop::Closed
    } else {
        Stop::Error(format!("cannot write to standard output: {e}"))
    }
}

/// `println!` that stops the command (with [`Stop::Closed`] on a closed pipe) instead of
/// panicking when standard output cannot be written.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout().lock(), $($arg)*).map_err($crate::output::stdout_failed)?
    }};
}

/// `eprintln!` that never panics: a closed stderr leaves nothing to report to.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}

/// An input file's display name and text, refused beyond the library's input bound
/// ([`reentry::input::MAX_INPUT_BYTES`]).
pub fn read(path: &Path) -> Result<(String, String), String> {
    use std::io::Read as _;
    let name = path.display().to_string();
    let max = reentry::input::MAX_INPUT_BYTES;
    let f = std::fs::File::open(path).map_err(|e| format!("cannot read {name}: {e}"))?;
    // Read one byte past the bound rather than trust the size of a pipe or a device.
    let mut text = String::new();
    f.take(max as u64 + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("cannot read {name}: {e}"))?;
    if text.len() > max {
        return Err(format!(
            "{name}: larger than {max} bytes, the most an input file may hold"
        ));
    }
    Ok((name, text))
}

/// `dir`, created if absent.
pub fn create_dir(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))
}

/// The key-value metadata of a file a command writes: the library's version first, then
/// `rest`.
pub fn metadata(rest: &[(&'static str, String)]) -> Vec<(&'static str, String)> {
    let mut m = vec![(
        reentry_schema::meta::REENTRY_VERSION,
        reentry::VERSION.to_string(),
    )];
    m.extend_from_slice(rest);
    m
}

/// Write `table` as `dir/file` with `meta`; the path written.
pub fn write_table(
    table: &reentry::results::Table,
    dir: &Path,
    file: &str,
    meta: &[(&str, String)],
) -> Result<std::path::PathBuf, String> {
    let p = dir.join(file);
    table.write_parquet(&p, meta).map_err(|e| e.to_string())?;
    Ok(p)
}

/// Write a flight's time history as `dir/history.parquet` and, with a `title`, its figures
/// (`errors.png`, `attitude.png`, `path.png` against `vehicle`'s limits); the paths written.
pub fn write_history(
    history: &reentry::simulation::History,
    vehicle: &reentry::vehicle::Vehicle,
    dir: &Path,
    meta: &[(&str, String)],
    title: Option<&str>,
) -> Result<Vec<std::path::PathBuf>, String> {
    let table = reentry::campaign::tables::history_table(history);
    let mut written = vec![write_table(&table, dir, "history.parquet", meta)?];
    if let Some(title) = title {
        let figs = reentry_analysis::flight_plot::flight_figures(
            &float_columns(&table),
            dir,
            title,
            &path_limits(vehicle),
        )
        .map_err(|e| e.to_string())?;
        written.extend(figs);
    }
    Ok(written)
}

/// The vehicle's path limits and its corridor's floors from 0.5 to 7 km/s, for the figures.
fn path_limits(v: &reentry::vehicle::Vehicle) -> reentry_analysis::flight_plot::PathLimits {
    let speeds: Vec<f64> = (0..=130).map(|i| 500.0 + 50.0 * f64::from(i)).collect();
    let floor = |k: usize| {
        speeds
            .iter()
            .map(|s| (*s, v.limit_floors_m(*s)[k]))
            // Above sea level only: at low speed the heating floor lies far below the ground.
            .filter(|(_, h)| *h >= 0.0)
            .collect()
    };
    reentry_analysis::flight_plot::PathLimits {
        heat_rate_w_m2: v.limits.heat_rate_max_w_m2,
        dynamic_pressure_pa: v.limits.dynamic_pressure_max_pa,
        load_factor: v.limits.load_factor_max,
        floors: vec![
            ("heating-rate limit", floor(0)),
            ("dynamic-pressure limit", floor(1)),
        ],
    }
}

/// A flight history's float columns, by name (what the figures draw).
fn float_columns(t: &reentry::results::Table) -> Vec<(&str, &[f64])> {
    t.columns()
        .iter()
        .filter_map(|(n, c)| match c {
            reentry::results::Column::F64(v) => Some((n.as_str(), v.as_slice())),
            _ => None,
        })
        .collect()
}

/// "name count, name count, …".
pub fn counts_line(counts: &[(String, usize)]) -> String {
    let parts: Vec<String> = counts.iter().map(|(k, v)| format!("{k} {v}")).collect();
    parts.join(", ")
}

/// A confidence level strictly between 0 and 1.
pub fn confidence_ok(c: f64) -> Result<(), String> {
    if c.is_finite() && c > 0.0 && c < 1.0 {
        Ok(())
    } else {
        Err(format!(
            "--confidence must lie strictly between 0 and 1, got {c}"
        ))
    }
}

/// The hidden `--inject-faults` option's faults (none without it).
pub fn faults(spec: Option<&str>) -> Result<reentry::campaign::runner::Faults, String> {
    spec.map_or(Ok(reentry::campaign::runner::Faults::none()), |s| {
        reentry::campaign::runner::Faults::parse(s)
    })
}
