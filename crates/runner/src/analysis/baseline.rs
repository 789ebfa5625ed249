//! Regression baselines: the best value of every metric per group of a results table,
//! kept in a TOML file and checked against new results (`wmr check`).
//!
//! ```toml
//! # wmr baseline; regenerate with `wmr check RESULTS --baseline FILE --update`
//! spec = "sweeps/smoke.toml"      # informational: the sweep file it was made from
//! spec_hash = "9f2c…"             # SHA-256 of that file's text (the manifest's spec_text)
//! runs = 48                       # rows of the table
//! group_by = ["preset", "trajectory"]
//!
//! [defaults]                      # tolerances of every metric without its own
//! rtol = 1e-6
//! atol = 1e-12
//!
//! [[group]]
//! key = { preset = "fosmc-sta", trajectory = "circle" }
//! max_diverged = 0                # more diverged (failed) runs in the group: regression
//! max_failed = 0
//! [group.metrics]
//! ise_x = { best = 0.0300238, direction = "lower" }
//! recovery_time = { best = 0.254, direction = "lower", atol = 0.002 }
//! ise_x_post = { direction = "lower", no_value = true }   # no run of the group has one
//! ```
//!
//! A group is identified by the values of its `group_by` columns, never by run ids
//! (which change whenever the scenario gains a field). For each group and metric the
//! best value among the group's `ok` rows (lower or higher, as `direction` says) is
//! compared with `best`: worse by more than `atol + rtol·|best|` is a regression,
//! better by more than that an improvement. A group or metric without a value in the
//! results, more diverged or failed runs than allowed, and a different number of rows
//! are regressions. A table made from another sweep file (its spec hash differs) is
//! refused unless the caller allows it.
//!
//! [`Baseline::from_results`] makes a baseline from a table, keeping the tolerances of
//! an earlier baseline; [`Baseline::to_toml`] writes it in the format above and
//! [`write_atomically`] puts it in place.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use indexmap::IndexMap;
use thiserror::Error;
use wmr_model::{METRICS, closest, did_you_mean};

use crate::analysis::query::{self, Direction, QueryError};
use wmr_store::table::{Cell, ResultsTable, format_number};

/// Relative tolerance of a new baseline.
pub const DEFAULT_RTOL: f64 = 1e-6;
/// Absolute tolerance of a new baseline.
pub const DEFAULT_ATOL: f64 = 1e-12;
/// Grouping of a new baseline.
pub const DEFAULT_GROUP_BY: [&str; 2] = ["preset", "trajectory"];

/// Per-metric tolerances a new baseline starts with, beyond the defaults.
///
/// The recovery and convergence times are multiples of the solver step: a change in the
/// last digits of the error can move them by a step, so they get two default steps (2 ms)
/// of slack.
pub fn initial_atol(metric: &str) -> Option<f64> {
    matches!(metric, "recovery_time" | "convergence_time").then_some(2e-3)
}

/// A problem with a baseline file or with checking against it.
#[derive(Debug, Error)]
pub enum BaselineError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file cannot be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// Not TOML.
    #[error("{path}:{line}: {message}")]
    Syntax {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The parser's message.
        message: String,
    },
    /// A key with a value of the wrong kind, or a missing key.
    #[error("{path}: key `{key}`: expected {expected}")]
    Key {
        /// The file.
        path: PathBuf,
        /// Dotted key (array elements as `group[i]`, from 0).
        key: String,
        /// What it should be.
        expected: String,
    },
    /// A key the format does not have.
    #[error("{path}: unknown key `{key}`; expected one of {expected}{}", did_you_mean(.suggestion.as_deref()))]
    UnknownKey {
        /// The file.
        path: PathBuf,
        /// Dotted key.
        key: String,
        /// The key it was probably meant to be, if one is close.
        suggestion: Option<String>,
        /// The keys allowed there.
        expected: String,
    },
    /// The results come from a different sweep file.
    #[error(
        "{table}: made from another sweep spec than {baseline} (spec sha256 {} ≠ {}); pass --allow-other-spec to check anyway",
        &table_hash[..12.min(table_hash.len())],
        &baseline_hash[..12.min(baseline_hash.len())]
    )]
    OtherSpec {
        /// The results table.
        table: String,
        /// Its spec hash.
        table_hash: String,
        /// The baseline file.
        baseline: PathBuf,
        /// The baseline's spec hash.
        baseline_hash: String,
    },
    /// A group-by column with empty cells (TOML cannot write a null key).
    #[error("{path}: --group-by {column}: {empty} of {rows} rows have no value there; group by columns every row has")]
    EmptyGroupKey {
        /// The table.
        path: PathBuf,
        /// The column.
        column: String,
        /// Rows without a value.
        empty: usize,
        /// Rows in all.
        rows: usize,
    },
    /// A group column unknown to the table.
    #[error("{path}: {source}")]
    Query {
        /// The baseline file.
        path: PathBuf,
        /// The problem.
        source: QueryError,
    },
    /// A baseline from an interrupted sweep would be wrong.
    #[error("{table}: an interrupted sweep ({rows} of {runs} runs); resume it before making a baseline from it")]
    Interrupted {
        /// The table.
        table: String,
        /// Rows in it.
        rows: usize,
        /// Runs of the sweep.
        runs: usize,
    },
}

/// Relative and absolute tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative to `|best|`.
    pub rtol: f64,
    /// Absolute, in the metric's unit.
    pub atol: f64,
}

impl Tolerance {
    /// The allowed difference from `best`.
    pub fn allowed(self, best: f64) -> f64 {
        self.atol + self.rtol * best.abs()
    }
}

/// One metric of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricBaseline {
    /// The best value; `None` when no run of the group had one.
    pub best: Option<f64>,
    /// Whether lower or higher is better.
    pub direction: Direction,
    /// Own relative tolerance, if any.
    pub rtol: Option<f64>,
    /// Own absolute tolerance, if any.
    pub atol: Option<f64>,
}

/// One group.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupBaseline {
    /// Values of the `group_by` columns, in that order.
    pub key: Vec<Cell>,
    /// Diverged runs allowed.
    pub max_diverged: usize,
    /// Failed runs allowed.
    pub max_failed: usize,
    /// Metrics by name.
    pub metrics: IndexMap<String, MetricBaseline>,
}

/// A baseline file.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    /// The sweep file it was made from (informational).
    pub spec: Option<String>,
    /// SHA-256 of the sweep file text.
    pub spec_hash: String,
    /// Rows of the table.
    pub runs: usize,
    /// Group columns.
    pub group_by: Vec<String>,
    /// Tolerances of metrics without their own.
    pub defaults: Tolerance,
    /// Groups.
    pub groups: Vec<GroupBaseline>,
}

/// What a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FindingKind {
    /// Worse than the baseline: the check fails.
    Regression,
    /// Better than the baseline beyond tolerance: worth updating it.
    Improvement,
    /// In the results but not in the baseline (not a failure).
    New,
}

impl FindingKind {
    /// `regression`, `improvement` or `new`.
    pub fn name(self) -> &'static str {
        match self {
            FindingKind::Regression => "regression",
            FindingKind::Improvement => "improvement",
            FindingKind::New => "new",
        }
    }
}

/// One difference between results and baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    /// What it is.
    pub kind: FindingKind,
    /// The group, as `col=value, …` (empty for the whole table).
    pub group: String,
    /// The metric, or `runs`, `group`, `diverged`, `failed`.
    pub what: String,
    /// The baseline's value, as shown.
    pub baseline: String,
    /// The results' value, as shown.
    pub result: String,
    /// Signed relative change `(result − best) / |best|`, for metrics.
    pub change: Option<f64>,
    /// The allowed difference, for metrics.
    pub allowed: Option<f64>,
}

/// The outcome of [`check`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct CheckReport {
    /// Every regression, improvement and new group, in baseline order.
    pub findings: Vec<Finding>,
    /// Groups of the baseline.
    pub groups: usize,
    /// Metric values compared.
    pub metrics: usize,
}

impl CheckReport {
    /// Number of findings of a kind.
    pub fn count(&self, kind: FindingKind) -> usize {
        self.findings.iter().filter(|f| f.kind == kind).count()
    }

    /// True when there is no regression.
    pub fn passed(&self) -> bool {
        self.count(FindingKind::Regression) == 0
    }
}

fn cell_toml(c: &Cell) -> String {
    match c {
        Cell::Float(x) => float_toml(*x),
        Cell::UInt(x) => x.to_string(),
        Cell::Text(s) => toml::Value::String(s.clone()).to_string(),
        Cell::Bool(b) => b.to_string(),
        Cell::Null => "\"\"".into(),
    }
}

fn float_toml(x: f64) -> String {
    if x.is_nan() { "nan".into() } else { format!("{x:?}") }
}

fn key_toml(k: &str) -> String {
    if !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-') {
        k.to_owned()
    } else {
        toml::Value::String(k.to_owned()).to_string()
    }
}

/// Shows a group key as `col=value, …`.
pub fn describe_key(columns: &[String], key: &[Cell]) -> String {
    columns.iter().zip(key).map(|(c, v)| format!("{c}={v}")).collect::<Vec<_>>().join(", ")
}

/// True when a baseline key value matches a table cell (numbers compare as numbers).
pub fn same_cell(a: &Cell, b: &Cell) -> bool {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x == y || (x.is_nan() && y.is_nan()),
        _ => a == b,
    }
}

struct Parser<'a> {
    path: &'a Path,
}

impl Parser<'_> {
    fn key_error(&self, key: &str, expected: &str) -> BaselineError {
        BaselineError::Key { path: self.path.to_owned(), key: key.to_owned(), expected: expected.to_owned() }
    }

    fn only(&self, table: &toml::Table, prefix: &str, allowed: &[&str]) -> Result<(), BaselineError> {
        for k in table.keys() {
            if !allowed.contains(&k.as_str()) {
                return Err(BaselineError::UnknownKey {
                    path: self.path.to_owned(),
                    key: format!("{prefix}{k}"),
                    suggestion: closest(k, allowed.iter().copied()).map(|a| format!("{prefix}{a}")),
                    expected: allowed.iter().map(|a| format!("`{a}`")).collect::<Vec<_>>().join(", "),
                });
            }
        }
        Ok(())
    }

    fn number(&self, v: Option<&toml::Value>, key: &str) -> Result<Option<f64>, BaselineError> {
        match v {
            None => Ok(None),
            Some(toml::Value::Float(x)) => Ok(Some(*x)),
            Some(toml::Value::Integer(i)) => Ok(Some(*i as f64)),
            Some(_) => Err(self.key_error(key, "a number")),
        }
    }

    fn tolerance(&self, v: Option<&toml::Value>, key: &str) -> Result<Option<f64>, BaselineError> {
        match self.number(v, key)? {
            Some(x) if !(x >= 0.0 && x.is_finite()) => Err(self.key_error(key, "a finite number ≥ 0")),
            other => Ok(other),
        }
    }

    fn count(&self, v: Option<&toml::Value>, key: &str) -> Result<Option<usize>, BaselineError> {
        match v {
            None => Ok(None),
            Some(toml::Value::Integer(i)) if *i >= 0 => Ok(Some(*i as usize)),
            Some(_) => Err(self.key_error(key, "a non-negative integer")),
        }
    }

    fn table<'v>(&self, v: &'v toml::Value, key: &str) -> Result<&'v toml::Table, BaselineError> {
        v.as_table().ok_or_else(|| self.key_error(key, "a table"))
    }
}

impl Baseline {
    /// Reads and validates a baseline file.
    pub fn load(path: &Path) -> Result<Self, BaselineError> {
        let text =
            std::fs::read_to_string(path).map_err(|source| BaselineError::Read { path: path.to_owned(), source })?;
        Self::parse(path, &text)
    }

    /// Parses and validates baseline text; `path` is for messages.
    pub fn parse(path: &Path, text: &str) -> Result<Self, BaselineError> {
        let root: toml::Table = toml::from_str(text).map_err(|e| BaselineError::Syntax {
            path: path.to_owned(),
            line: wmr_scenario::sweep::spec::error_line(text, &e).unwrap_or(1),
            message: wmr_scenario::sweep::spec::error_message(&e),
        })?;
        let p = Parser { path };
        p.only(&root, "", &["spec", "spec_hash", "runs", "group_by", "defaults", "group"])?;
        let spec = match root.get("spec") {
            None => None,
            Some(toml::Value::String(s)) => Some(s.clone()),
            Some(_) => return Err(p.key_error("spec", "a string")),
        };
        let spec_hash = match root.get("spec_hash") {
            Some(toml::Value::String(s)) if s.len() == 64 && s.chars().all(|c| c.is_ascii_hexdigit()) => {
                s.to_lowercase()
            }
            _ => return Err(p.key_error("spec_hash", "the SHA-256 of the sweep file, 64 hex digits")),
        };
        let runs = p.count(root.get("runs"), "runs")?.ok_or_else(|| p.key_error("runs", "a non-negative integer"))?;
        let group_by: Vec<String> = match root.get("group_by") {
            None => Vec::new(),
            Some(toml::Value::Array(items)) => items
                .iter()
                .map(|v| v.as_str().map(str::to_owned))
                .collect::<Option<_>>()
                .ok_or_else(|| p.key_error("group_by", "a list of column names"))?,
            Some(_) => return Err(p.key_error("group_by", "a list of column names")),
        };
        let mut defaults = Tolerance { rtol: DEFAULT_RTOL, atol: DEFAULT_ATOL };
        if let Some(d) = root.get("defaults") {
            let d = p.table(d, "defaults")?;
            p.only(d, "defaults.", &["rtol", "atol"])?;
            defaults.rtol = p.tolerance(d.get("rtol"), "defaults.rtol")?.unwrap_or(DEFAULT_RTOL);
            defaults.atol = p.tolerance(d.get("atol"), "defaults.atol")?.unwrap_or(DEFAULT_ATOL);
        }
        let mut groups = Vec::new();
        let empty = Vec::new();
        let items = match root.get("group") {
            None => &empty,
            Some(toml::Value::Array(a)) => a,
            Some(_) => return Err(p.key_error("group", "an array of tables ([[group]])")),
        };
        for (g, item) in items.iter().enumerate() {
            let at = format!("group[{g}]");
            let t = p.table(item, &at)?;
            p.only(t, &format!("{at}."), &["key", "max_diverged", "max_failed", "metrics"])?;
            let key_table = match t.get("key") {
                Some(v) => p.table(v, &format!("{at}.key"))?,
                None if group_by.is_empty() => &toml::Table::new(),
                None => return Err(p.key_error(&format!("{at}.key"), "a table of the group_by columns' values")),
            };
            let mut key = Vec::new();
            for c in &group_by {
                let k = format!("{at}.key.{c}");
                key.push(match key_table.get(c) {
                    Some(toml::Value::String(s)) => Cell::Text(s.clone()),
                    Some(toml::Value::Float(x)) => Cell::Float(*x),
                    Some(toml::Value::Integer(i)) if *i >= 0 => Cell::UInt(*i as u64),
                    Some(toml::Value::Integer(i)) => Cell::Float(*i as f64),
                    Some(toml::Value::Boolean(b)) => Cell::Bool(*b),
                    Some(_) => return Err(p.key_error(&k, "a string, number or boolean")),
                    None => return Err(p.key_error(&k, "a value (every group_by column is part of the key)")),
                });
            }
            let names: Vec<&str> = group_by.iter().map(String::as_str).collect();
            p.only(key_table, &format!("{at}.key."), &names)?;
            let max_diverged = p.count(t.get("max_diverged"), &format!("{at}.max_diverged"))?.unwrap_or(0);
            let max_failed = p.count(t.get("max_failed"), &format!("{at}.max_failed"))?.unwrap_or(0);
            let mut metrics = IndexMap::new();
            if let Some(m) = t.get("metrics") {
                for (name, v) in p.table(m, &format!("{at}.metrics"))? {
                    let mk = format!("{at}.metrics.{name}");
                    let Some(dir) = query::direction(name) else {
                        let near = did_you_mean(query::closest_metric(name));
                        return Err(
                            p.key_error(&mk, &format!("a metric name; metrics: {}{near}", query::metric_list()))
                        );
                    };
                    let e = p.table(v, &mk)?;
                    p.only(e, &format!("{mk}."), &["best", "direction", "rtol", "atol", "no_value"])?;
                    let direction = match e.get("direction") {
                        None => dir,
                        Some(toml::Value::String(s)) => match Direction::parse(s) {
                            // The metric's own direction: the other would read a worse value
                            // as an improvement.
                            Some(d) if d == dir => d,
                            Some(_) => {
                                return Err(p.key_error(
                                    &format!("{mk}.direction"),
                                    &format!("\"{}\" ({name} is {}-is-better)", dir.name(), dir.name()),
                                ));
                            }
                            None => return Err(p.key_error(&format!("{mk}.direction"), "\"lower\" or \"higher\"")),
                        },
                        Some(_) => return Err(p.key_error(&format!("{mk}.direction"), "\"lower\" or \"higher\"")),
                    };
                    let no_value = match e.get("no_value") {
                        None => false,
                        Some(toml::Value::Boolean(b)) => *b,
                        Some(_) => return Err(p.key_error(&format!("{mk}.no_value"), "true or false")),
                    };
                    let best = p.number(e.get("best"), &format!("{mk}.best"))?;
                    if best.is_some_and(|b| !b.is_finite()) {
                        // nan compares false with everything and ±inf is beaten by or beats
                        // every value: a check against either could never fail.
                        return Err(p.key_error(&format!("{mk}.best"), "a finite number"));
                    }
                    if best.is_some() == no_value {
                        return Err(p.key_error(
                            &format!("{mk}.best"),
                            "a number, or `no_value = true` without `best` when no run of the group has one",
                        ));
                    }
                    metrics.insert(
                        name.clone(),
                        MetricBaseline {
                            best,
                            direction,
                            rtol: p.tolerance(e.get("rtol"), &format!("{mk}.rtol"))?,
                            atol: p.tolerance(e.get("atol"), &format!("{mk}.atol"))?,
                        },
                    );
                }
            }
            groups.push(GroupBaseline { key, max_diverged, max_failed, metrics });
        }
        Ok(Baseline { spec, spec_hash, runs, group_by, defaults, groups })
    }

    /// The tolerance of `metric` in `group`.
    pub fn tolerance(&self, metric: &MetricBaseline) -> Tolerance {
        Tolerance { rtol: metric.rtol.unwrap_or(self.defaults.rtol), atol: metric.atol.unwrap_or(self.defaults.atol) }
    }

    /// The group with this key.
    pub fn group(&self, key: &[Cell]) -> Option<&GroupBaseline> {
        self.groups.iter().find(|g| g.key.len() == key.len() && g.key.iter().zip(key).all(|(a, b)| same_cell(a, b)))
    }

    /// A baseline of `table` grouped by `group_by` with every metric, keeping the
    /// tolerances and allowances of `previous` where it has them.
    pub fn from_results(
        table: &ResultsTable,
        group_by: &[String],
        previous: Option<&Baseline>,
    ) -> Result<Self, BaselineError> {
        if let Some((rows, runs)) = table.interrupted() {
            return Err(BaselineError::Interrupted { table: table.display_name(), rows, runs });
        }
        query::check_columns(table, group_by, "group_by")
            .map_err(|source| BaselineError::Query { path: table.file.clone(), source })?;
        // A group key must be written back as it reads: TOML has no null, so a column
        // with empty cells cannot key a group.
        for c in group_by {
            let empty =
                table.column(c).map_or(0, |col| (0..table.len()).filter(|&i| col.cell(i) == Cell::Null).count());
            if empty > 0 {
                return Err(BaselineError::EmptyGroupKey {
                    path: table.file.clone(),
                    column: c.clone(),
                    empty,
                    rows: table.len(),
                });
            }
        }
        let stats = group_stats(table, group_by);
        let groups = stats
            .into_iter()
            .map(|s| {
                let old = previous.and_then(|p| p.group(&s.key));
                let metrics = s
                    .best
                    .iter()
                    .map(|(name, best)| {
                        let old_metric = old.and_then(|g| g.metrics.get(name));
                        let m = MetricBaseline {
                            best: *best,
                            direction: query::direction(name).unwrap_or(Direction::Lower),
                            rtol: old_metric.and_then(|m| m.rtol),
                            atol: match old_metric {
                                Some(m) => m.atol,
                                None => initial_atol(name),
                            },
                        };
                        (name.clone(), m)
                    })
                    .collect();
                GroupBaseline {
                    key: s.key,
                    max_diverged: s.diverged.max(old.map_or(0, |g| g.max_diverged)),
                    max_failed: s.failed.max(old.map_or(0, |g| g.max_failed)),
                    metrics,
                }
            })
            .collect();
        Ok(Baseline {
            spec: Some(table.manifest.spec_file.clone()).filter(|s| !s.is_empty()),
            spec_hash: table.manifest.spec_hash.clone(),
            runs: table.len(),
            group_by: group_by.to_vec(),
            defaults: previous.map_or(Tolerance { rtol: DEFAULT_RTOL, atol: DEFAULT_ATOL }, |p| p.defaults),
            groups,
        })
    }

    /// The baseline as TOML, in the documented layout.
    pub fn to_toml(&self) -> String {
        let mut out = String::new();
        let _ = writeln!(out, "# wmr baseline: the best value of every metric per group of a results table.");
        let _ = writeln!(out, "# `wmr check RESULTS --baseline FILE` compares; `--update` rewrites this file");
        let _ = writeln!(out, "# (keeping the tolerances). Format: docs/baseline.md.");
        if let Some(s) = &self.spec {
            let _ = writeln!(out, "spec = {}", toml::Value::String(s.clone()));
        }
        let _ = writeln!(out, "spec_hash = \"{}\"", self.spec_hash);
        let _ = writeln!(out, "runs = {}", self.runs);
        let cols: Vec<String> = self.group_by.iter().map(|c| toml::Value::String(c.clone()).to_string()).collect();
        let _ = writeln!(out, "group_by = [{}]", cols.join(", "));
        let _ = writeln!(
            out,
            "\n[defaults]\nrtol = {}\natol = {}",
            float_toml(self.defaults.rtol),
            float_toml(self.defaults.atol)
        );
        for g in &self.groups {
            let key: Vec<String> =
                self.group_by.iter().zip(&g.key).map(|(c, v)| format!("{} = {}", key_toml(c), cell_toml(v))).collect();
            let _ = writeln!(out, "\n[[group]]\nkey = {{ {} }}", key.join(", "));
            let _ = writeln!(out, "max_diverged = {}\nmax_failed = {}", g.max_diverged, g.max_failed);
            let _ = writeln!(out, "[group.metrics]");
            for (name, m) in &g.metrics {
                let mut parts = Vec::new();
                match m.best {
                    Some(b) => parts.push(format!("best = {}", float_toml(b))),
                    None => parts.push("no_value = true".into()),
                }
                parts.push(format!("direction = \"{}\"", m.direction.name()));
                if let Some(r) = m.rtol {
                    parts.push(format!("rtol = {}", float_toml(r)));
                }
                if let Some(a) = m.atol {
                    parts.push(format!("atol = {}", float_toml(a)));
                }
                let _ = writeln!(out, "{} = {{ {} }}", key_toml(name), parts.join(", "));
            }
        }
        out
    }
}

/// Per group: status counts and the best value of every metric column.
struct GroupStats {
    key: Vec<Cell>,
    diverged: usize,
    failed: usize,
    best: Vec<(String, Option<f64>)>,
}

fn best_of(table: &ResultsTable, rows: &[usize], metric: &str, direction: Direction) -> Option<f64> {
    let values = table.float(metric)?;
    rows.iter()
        .filter(|&&i| table.status(i) == "ok")
        .filter_map(|&i| values[i])
        .filter(|v| !v.is_nan())
        .reduce(|a, b| if direction.better(b, a) { b } else { a })
}

fn group_stats(table: &ResultsTable, group_by: &[String]) -> Vec<GroupStats> {
    query::group_rows(table, group_by, 0..table.len())
        .into_iter()
        .map(|(key, rows)| {
            let count = |s: &str| rows.iter().filter(|&&i| table.status(i) == s).count();
            let best = METRICS
                .iter()
                .filter(|m| table.float(m.name).is_some())
                .map(|m| {
                    let dir = query::direction(m.name).unwrap_or(Direction::Lower);
                    (m.name.to_owned(), best_of(table, &rows, m.name, dir))
                })
                .collect();
            // A run that hit a limit did not complete either: it counts as failed.
            GroupStats { key, diverged: count("diverged"), failed: count("failed") + count("timeout"), best }
        })
        .collect()
}

/// True when `table` was made from the sweep file `baseline` was made from.
pub fn same_spec(table: &ResultsTable, baseline: &Baseline) -> bool {
    table.manifest.spec_hash.clone() == baseline.spec_hash
}

/// Compares `table` with `baseline` (see the module documentation). `baseline_path` is
/// for messages; a table of another spec is refused unless `allow_other_spec`.
pub fn check(
    table: &ResultsTable,
    baseline: &Baseline,
    baseline_path: &Path,
    allow_other_spec: bool,
) -> Result<CheckReport, BaselineError> {
    if !allow_other_spec && !same_spec(table, baseline) {
        return Err(BaselineError::OtherSpec {
            table: table.display_name(),
            table_hash: table.manifest.spec_hash.clone(),
            baseline: baseline_path.to_owned(),
            baseline_hash: baseline.spec_hash.clone(),
        });
    }
    query::check_columns(table, &baseline.group_by, "group_by")
        .map_err(|source| BaselineError::Query { path: baseline_path.to_owned(), source })?;
    let mut report = CheckReport { groups: baseline.groups.len(), ..CheckReport::default() };
    let regression = |group: &str, what: &str, baseline: String, result: String| Finding {
        kind: FindingKind::Regression,
        group: group.to_owned(),
        what: what.to_owned(),
        baseline,
        result,
        change: None,
        allowed: None,
    };
    if table.len() != baseline.runs {
        report.findings.push(regression("", "runs", baseline.runs.to_string(), table.len().to_string()));
    }
    let groups = query::group_rows(table, &baseline.group_by, 0..table.len());
    for g in &baseline.groups {
        let name = describe_key(&baseline.group_by, &g.key);
        let Some((_, rows)) = groups
            .iter()
            .find(|(key, _)| key.len() == g.key.len() && key.iter().zip(&g.key).all(|(a, b)| same_cell(a, b)))
        else {
            report.findings.push(regression(&name, "group", "present".into(), "missing".into()));
            continue;
        };
        let count = |s: &str| rows.iter().filter(|&&i| table.status(i) == s).count();
        // A timed-out run did not complete: it counts with the failed ones (max_failed).
        let (diverged, failed) = (count("diverged"), count("failed") + count("timeout"));
        if diverged > g.max_diverged {
            report.findings.push(regression(&name, "diverged", format!("≤ {}", g.max_diverged), diverged.to_string()));
        }
        if failed > g.max_failed {
            report.findings.push(regression(&name, "failed", format!("≤ {}", g.max_failed), failed.to_string()));
        }
        for (metric, m) in &g.metrics {
            report.metrics += 1;
            let got = if table.float(metric).is_some() { best_of(table, rows, metric, m.direction) } else { None };
            let shown = |v: Option<f64>| v.map_or_else(|| "no value".to_owned(), format_number);
            let finding = |kind, change, allowed| Finding {
                kind,
                group: name.clone(),
                what: metric.clone(),
                baseline: shown(m.best),
                result: if table.float(metric).is_some() { shown(got) } else { "no column".into() },
                change,
                allowed,
            };
            match (m.best, got) {
                (None, None) => {}
                (None, Some(_)) => report.findings.push(finding(FindingKind::Improvement, None, None)),
                (Some(_), None) => report.findings.push(finding(FindingKind::Regression, None, None)),
                (Some(b), Some(v)) => {
                    let allowed = baseline.tolerance(m).allowed(b);
                    let worse = match m.direction {
                        Direction::Lower => v - b,
                        Direction::Higher => b - v,
                    };
                    let change = (b != 0.0).then(|| (v - b) / b.abs());
                    if worse > allowed {
                        report.findings.push(finding(FindingKind::Regression, change, Some(allowed)));
                    } else if -worse > allowed {
                        report.findings.push(finding(FindingKind::Improvement, change, Some(allowed)));
                    }
                }
            }
        }
    }
    for (key, _) in &groups {
        if baseline.group(key).is_none() {
            report.findings.push(Finding {
                kind: FindingKind::New,
                group: describe_key(&baseline.group_by, key),
                what: "group".into(),
                baseline: "missing".into(),
                result: "present".into(),
                change: None,
                allowed: None,
            });
        }
    }
    Ok(report)
}

/// Writes `text` to `path` through a temporary file in the same folder and a rename,
/// so that the file is either the old one or the new one.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), BaselineError> {
    let write_err = |source| BaselineError::Write { path: path.to_owned(), source };
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent).map_err(write_err)?;
    }
    // The store's one atomic write: a failed write (a full disk) leaves no temporary.
    wmr_store::atomic::write_bytes(path, text.as_bytes()).map_err(|e| write_err(e.source))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HASH: &str = "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";

    fn parse(text: &str) -> Result<Baseline, String> {
        Baseline::parse(Path::new("b.toml"), text).map_err(|e| e.to_string())
    }

    #[test]
    fn a_baseline_round_trips_through_toml() {
        let text = format!(
            "spec = \"sweeps/x.toml\"\nspec_hash = \"{HASH}\"\nruns = 4\ngroup_by = [\"preset\", \"surface_alpha\"]\n\
             [defaults]\nrtol = 1e-5\n\
             [[group]]\nkey = {{ preset = \"ismc\", surface_alpha = 0.5 }}\nmax_diverged = 1\n\
             [group.metrics]\nise_x = {{ best = 0.25, direction = \"lower\", rtol = 1e-3 }}\n\
             recovery_time = {{ no_value = true, direction = \"lower\", atol = 0.002 }}\n"
        );
        let b = parse(&text).unwrap();
        assert_eq!(b.defaults, Tolerance { rtol: 1e-5, atol: DEFAULT_ATOL });
        assert_eq!(b.groups[0].key, [Cell::Text("ismc".into()), Cell::Float(0.5)]);
        assert_eq!(b.groups[0].max_diverged, 1);
        assert_eq!(b.groups[0].metrics["ise_x"].rtol, Some(1e-3));
        assert_eq!(b.tolerance(&b.groups[0].metrics["ise_x"]), Tolerance { rtol: 1e-3, atol: DEFAULT_ATOL });
        assert_eq!(b.groups[0].metrics["recovery_time"].best, None);
        assert_eq!(parse(&b.to_toml()).unwrap(), b);
    }

    #[test]
    fn mistakes_name_the_key() {
        let head = format!("spec_hash = \"{HASH}\"\nruns = 4\ngroup_by = [\"preset\"]\n");
        let cases = [
            (
                "[[group]]\nkey = { preset = \"ismc\" }\n[group.metrics]\nise_x = { best = 1, rtol = \"x\" }\n",
                "b.toml: key `group[0].metrics.ise_x.rtol`: expected a number",
            ),
            (
                "[[group]]\nkey = { preset = \"ismc\" }\n[group.metrics]\nise_z = { best = 1 }\n",
                "b.toml: key `group[0].metrics.ise_z`: expected a metric name; metrics: ise_x, ",
            ),
            ("[[group]]\nkey = { trajectory = \"circle\" }\n", "b.toml: key `group[0].key.preset`: expected a value"),
            (
                "[[group]]\nkey = { preset = \"ismc\" }\nmax_diverged = -1\n",
                "b.toml: key `group[0].max_diverged`: expected a non-negative integer",
            ),
            (
                "[[group]]\nkey = { preset = \"ismc\" }\n[group.metrics]\nise_x = { direction = \"lower\" }\n",
                "b.toml: key `group[0].metrics.ise_x.best`: expected a number, or `no_value = true`",
            ),
            ("[defaults]\nrtol = -1\n", "b.toml: key `defaults.rtol`: expected a finite number ≥ 0"),
            ("colour = 1\n", "b.toml: unknown key `colour`; expected one of `spec`, "),
            (
                "[defaults]\nrtl = 0.1\n",
                "b.toml: unknown key `defaults.rtl`; expected one of `rtol`, `atol`; did you mean `defaults.rtol`?",
            ),
            (
                "[[group]]\nkey = { preset = \"ismc\" }\n[group.metrics]\nise_x_pots = { best = 1 }\n",
                "b.toml: key `group[0].metrics.ise_x_pots`: expected a metric name; metrics: ise_x, ",
            ),
        ];
        for (tail, want) in cases {
            let err = parse(&format!("{head}{tail}")).unwrap_err();
            assert!(err.starts_with(want), "{err}\nwanted {want}");
        }
        let pots = "[[group]]\nkey = { preset = \"ismc\" }\n[group.metrics]\nise_x_pots = { best = 1 }\n";
        let err = parse(&format!("{head}{pots}")).unwrap_err();
        assert!(err.ends_with("fault_est_rms; did you mean `ise_x_post`?"), "{err}");
        let err = parse("runs = 4\n").unwrap_err();
        assert!(err.starts_with("b.toml: key `spec_hash`: expected the SHA-256"), "{err}");
        let err = parse("runs = \n").unwrap_err();
        assert!(err.starts_with("b.toml:1: "), "{err}");
        assert!(!err.contains('\n'), "{err}");
    }
}
