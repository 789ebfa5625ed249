//! Questions asked of a results table: the best runs by a metric, per group, among
//! the rows that pass some filters.
//!
//! A metric's [`Direction`] says whether lower or higher is better; every lookup goes
//! through [`direction`]. Rows whose metric is null or NaN are never ranked (they are
//! counted in [`Excluded`]); ties are broken by the run index. By default only rows with
//! `status = ok` are ranked; a filter on `status` replaces that default.
//!
//! ```no_run
//! use wmr_runner::analysis::query::{BestQuery, Filter, best};
//! use wmr_store::table::ResultsTable;
//!
//! let table = ResultsTable::open("results/alpha".as_ref()).unwrap();
//! let query = BestQuery {
//!     metric: "ise_x_post".into(),
//!     k: 3,
//!     group_by: vec!["trajectory".into()],
//!     filters: vec!["surface_epsilon>=0.8".parse::<Filter>().unwrap()],
//! };
//! let result = best(&table, &query).unwrap();
//! for group in &result.groups {
//!     println!("{:?}: best run {}", group.key, group.rows[0].index);
//! }
//! ```

use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

use thiserror::Error;
use wmr_controller::Preset;
use wmr_model::{METRICS, Named, Trajectory, closest, did_you_mean};

use wmr_store::table::{Cell, Column, ColumnKind, ResultsTable};

/// Whether lower or higher values of a metric are better.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Lower is better (errors, effort, chattering).
    Lower,
    /// Higher is better.
    Higher,
}

impl Direction {
    /// `lower` or `higher`.
    pub fn name(self) -> &'static str {
        match self {
            Direction::Lower => "lower",
            Direction::Higher => "higher",
        }
    }

    /// Parses `lower` or `higher`.
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "lower" => Some(Direction::Lower),
            "higher" => Some(Direction::Higher),
            _ => None,
        }
    }

    /// Orders `a` before `b` when `a` is better.
    pub fn compare(self, a: f64, b: f64) -> Ordering {
        match self {
            Direction::Lower => a.total_cmp(&b),
            Direction::Higher => b.total_cmp(&a),
        }
    }

    /// True when `a` is strictly better than `b`.
    pub fn better(self, a: f64, b: f64) -> bool {
        match self {
            Direction::Lower => a < b,
            Direction::Higher => a > b,
        }
    }
}

/// The direction of a metric column, `None` for a name that is not a metric.
pub fn direction(metric: &str) -> Option<Direction> {
    METRICS.iter().find(|m| m.name == metric).map(|m| match m.better {
        wmr_model::Better::Lower => Direction::Lower,
        wmr_model::Better::Higher => Direction::Higher,
    })
}

/// The names of every metric, comma-separated, for messages.
pub fn metric_list() -> String {
    METRICS.iter().map(|m| m.name).collect::<Vec<_>>().join(", ")
}

/// The metric `name` was probably meant to be, if one is close ([`wmr_model::closest`]).
pub fn closest_metric(name: &str) -> Option<&'static str> {
    closest(name, METRICS.iter().map(|m| m.name))
}

/// What a message says after refusing `name` as a metric: a suggestion if one is close,
/// then every metric: `` ; did you mean `ise_x`? (expected one of: ise_x, iae_x, …)``.
pub fn not_a_metric(name: &str) -> String {
    format!("{} (expected one of: {})", did_you_mean(closest_metric(name)), metric_list())
}

/// What follows a refused name: `` ; did you mean `x`? LABEL: LIST`` with a suggestion,
/// `; LABEL: LIST` without.
fn then_list(suggestion: &Option<String>, label: &str, list: &str) -> String {
    match suggestion {
        Some(s) => format!("{} {label}: {list}", did_you_mean(Some(s))),
        None => format!("; {label}: {list}"),
    }
}

/// A problem with a query.
#[derive(Debug, Error, PartialEq)]
pub enum QueryError {
    /// Not a metric.
    #[error("unknown metric `{name}`{}", then_list(.suggestion, "metrics", .available))]
    UnknownMetric {
        /// What was asked for.
        name: String,
        /// The metric it was probably meant to be, if one is close.
        suggestion: Option<String>,
        /// Every metric.
        available: String,
    },
    /// A metric column absent from the table.
    #[error("{table}: no column `{metric}` (made by another version of wmr?)")]
    MissingMetric {
        /// The table.
        table: String,
        /// The metric.
        metric: String,
    },
    /// A column the table does not have.
    #[error("{context}: unknown column `{name}`{}", then_list(.suggestion, "columns", .available))]
    UnknownColumn {
        /// Where it was named (`--where x=1`, `--group-by`).
        context: String,
        /// The name.
        name: String,
        /// The column it was probably meant to be, if one is close.
        suggestion: Option<String>,
        /// Every column of the table.
        available: String,
    },
    /// A filter that does not parse.
    #[error("--where {text:?}: expected COLUMN=VALUE, COLUMN!=VALUE, COLUMN<X, COLUMN<=X, COLUMN>X or COLUMN>=X")]
    BadFilter {
        /// The filter as written.
        text: String,
    },
    /// A filter value of the wrong type for its column.
    #[error("--where {text:?}: column `{column}` holds {kind}; {expected}")]
    FilterType {
        /// The filter as written.
        text: String,
        /// The column.
        column: String,
        /// What the column holds.
        kind: &'static str,
        /// What the filter should be.
        expected: &'static str,
    },
    /// `-k 0`.
    #[error("-k 0: expected at least one run per group")]
    ZeroK,
    /// A text value no row of the column has.
    #[error("--where {text:?}: no row has {column} = that value; its values: {values}")]
    UnknownValue {
        /// The filter as written.
        text: String,
        /// The column.
        column: String,
        /// The values the column has.
        values: String,
    },
    /// Two options that name the same column for different roles.
    #[error("{0}")]
    Conflict(String),
}

/// A comparison operator of a filter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Op {
    /// `=`
    Eq,
    /// `!=`
    Ne,
    /// `<`
    Lt,
    /// `<=`
    Le,
    /// `>`
    Gt,
    /// `>=`
    Ge,
}

impl Op {
    fn symbol(self) -> &'static str {
        match self {
            Op::Eq => "=",
            Op::Ne => "!=",
            Op::Lt => "<",
            Op::Le => "<=",
            Op::Gt => ">",
            Op::Ge => ">=",
        }
    }

    fn holds(self, ord: Ordering) -> bool {
        match self {
            Op::Eq => ord == Ordering::Equal,
            Op::Ne => ord != Ordering::Equal,
            Op::Lt => ord == Ordering::Less,
            Op::Le => ord != Ordering::Greater,
            Op::Gt => ord == Ordering::Greater,
            Op::Ge => ord != Ordering::Less,
        }
    }
}

/// A row filter `COLUMN OP VALUE`, as given to `--where`.
#[derive(Debug, Clone, PartialEq)]
pub struct Filter {
    /// The column.
    pub column: String,
    /// The operator.
    pub op: Op,
    /// The value as written.
    pub value: String,
}

impl fmt::Display for Filter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}{}{}", self.column, self.op.symbol(), self.value)
    }
}

impl FromStr for Filter {
    type Err = QueryError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || QueryError::BadFilter { text: text.to_owned() };
        let at = text.find(['=', '!', '<', '>']).ok_or_else(bad)?;
        let (column, rest) = text.split_at(at);
        // `==` is read as `=` (what a programmer types); nothing else doubles an operator.
        let (op, value) = [
            ("!=", Op::Ne),
            ("<=", Op::Le),
            (">=", Op::Ge),
            ("==", Op::Eq),
            ("=", Op::Eq),
            ("<", Op::Lt),
            (">", Op::Gt),
        ]
        .iter()
        .find_map(|(s, op)| rest.strip_prefix(s).map(|v| (*op, v)))
        .ok_or_else(bad)?;
        let column = column.trim();
        let value = value.trim();
        if column.is_empty() || value.is_empty() || value.starts_with(['=', '<', '>', '!']) {
            return Err(bad());
        }
        Ok(Filter { column: column.to_owned(), op, value: value.to_owned() })
    }
}

enum Target {
    Number(f64),
    Text(String),
    Bool(bool),
}

/// A filter checked against a table's columns, ready to test rows.
pub struct CompiledFilter<'t> {
    column: &'t Column,
    op: Op,
    target: Target,
}

impl CompiledFilter<'_> {
    /// True when row `i` passes; null cells pass only `!=`.
    pub fn passes(&self, i: usize) -> bool {
        let ord = match (&self.target, self.column) {
            (Target::Number(x), c) => match c.number(i) {
                Some(v) if !v.is_nan() => v.partial_cmp(x).unwrap_or(Ordering::Less),
                _ => return self.op == Op::Ne,
            },
            (Target::Text(s), Column::Text(v)) => match &v[i] {
                Some(v) => v.as_str().cmp(s.as_str()),
                None => return self.op == Op::Ne,
            },
            (Target::Bool(b), Column::Bool(v)) => match v[i] {
                Some(v) => v.cmp(b),
                None => return self.op == Op::Ne,
            },
            _ => return false,
        };
        self.op.holds(ord)
    }
}

fn columns_list(table: &ResultsTable) -> String {
    table.column_names().join(", ")
}

fn lookup<'t>(table: &'t ResultsTable, name: &str, context: &str) -> Result<&'t Column, QueryError> {
    table.column(name).ok_or_else(|| QueryError::UnknownColumn {
        context: context.to_owned(),
        name: name.to_owned(),
        suggestion: closest(name, table.column_names().iter().map(String::as_str)).map(str::to_owned),
        available: columns_list(table),
    })
}

impl Filter {
    /// Checks the column and the value's type against `table`.
    pub fn compile<'t>(&self, table: &'t ResultsTable) -> Result<CompiledFilter<'t>, QueryError> {
        let text = self.to_string();
        let column = lookup(table, &self.column, &format!("--where {text:?}"))?;
        let type_error =
            |kind, expected| QueryError::FilterType { text: text.clone(), column: self.column.clone(), kind, expected };
        let target = match column.kind() {
            ColumnKind::Number => match self.value.parse::<f64>() {
                // nan compares with nothing: `x<nan` would match every row or none.
                Ok(v) if !v.is_nan() => Target::Number(v),
                Ok(_) => return Err(type_error("numbers", "expected a number after the operator, not nan")),
                Err(_) => return Err(type_error("numbers", "expected a number after the operator")),
            },
            ColumnKind::Text => {
                if !matches!(self.op, Op::Eq | Op::Ne) {
                    return Err(type_error("text", "expected = or !="));
                }
                // A value no row has is a typo (or a label such as FOSMC+STA): say which exist.
                let mut values: Vec<String> = match column {
                    Column::Text(cells) => cells.iter().flatten().cloned().collect(),
                    _ => Vec::new(),
                };
                // The names of a closed set count as known even when no row has them (a
                // filter on `status=timeout` of a table without timeouts is a real question).
                let closed: Vec<String> = match self.column.as_str() {
                    "status" => ["ok", "diverged", "failed", "timeout"].map(String::from).to_vec(),
                    "preset" | "block" => Preset::names(),
                    "trajectory" => Trajectory::names(),
                    _ => Vec::new(),
                };
                values.sort_unstable();
                values.dedup();
                if !values.contains(&self.value) && !closed.contains(&self.value) {
                    let shown: Vec<&str> = values.iter().map(String::as_str).take(20).collect();
                    let more =
                        if values.len() > 20 { format!(", … ({} in all)", values.len()) } else { String::new() };
                    return Err(QueryError::UnknownValue {
                        text: text.clone(),
                        column: self.column.clone(),
                        values: format!("{}{more}", shown.join(", ")),
                    });
                }
                Target::Text(self.value.clone())
            }
            ColumnKind::Bool => {
                if !matches!(self.op, Op::Eq | Op::Ne) {
                    return Err(type_error("switches", "expected = or !="));
                }
                Target::Bool(match self.value.as_str() {
                    "true" => true,
                    "false" => false,
                    _ => return Err(type_error("switches", "expected true or false")),
                })
            }
        };
        Ok(CompiledFilter { column, op: self.op, target })
    }
}

/// Checks that every name is a column of `table` (for `--group-by`).
pub fn check_columns(table: &ResultsTable, names: &[String], context: &str) -> Result<(), QueryError> {
    names.iter().try_for_each(|n| lookup(table, n, context).map(|_| ()))
}

/// Checks that `metric` is a known metric and a column of `table`; returns its direction.
pub fn metric_direction(table: &ResultsTable, metric: &str) -> Result<Direction, QueryError> {
    let dir = direction(metric).ok_or_else(|| QueryError::UnknownMetric {
        name: metric.to_owned(),
        suggestion: closest_metric(metric).map(str::to_owned),
        available: metric_list(),
    })?;
    match table.column(metric) {
        Some(Column::Float(_)) => Ok(dir),
        _ => Err(QueryError::MissingMetric { table: table.display_name(), metric: metric.to_owned() }),
    }
}

/// `wmr best`: what to rank and how.
#[derive(Debug, Clone, PartialEq)]
pub struct BestQuery {
    /// The metric to rank by.
    pub metric: String,
    /// Runs kept per group.
    pub k: usize,
    /// Group columns (empty: one group).
    pub group_by: Vec<String>,
    /// Row filters, all of which must hold; a filter on `status` replaces the default
    /// `status = ok`.
    pub filters: Vec<Filter>,
}

/// Rows that passed the filters but were not ranked.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Excluded {
    /// Diverged rows left out by the status filter.
    pub diverged: usize,
    /// Failed or timed-out rows left out by the status filter.
    pub failed: usize,
    /// Rows that passed every filter but have no value (null or NaN) of the metric.
    pub without_value: usize,
}

/// One ranked run.
#[derive(Debug, Clone, PartialEq)]
pub struct Ranked {
    /// 1 for the best of its group.
    pub rank: usize,
    /// Row in the table.
    pub row: usize,
    /// Run index.
    pub index: u64,
    /// The metric's value.
    pub value: f64,
}

/// The best runs of one group.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Values of the group columns.
    pub key: Vec<Cell>,
    /// The best `k` runs, best first.
    pub rows: Vec<Ranked>,
    /// Rows of the group with a value (candidates for ranking).
    pub candidates: usize,
}

/// The answer of [`best`].
#[derive(Debug, Clone, PartialEq)]
pub struct BestResult {
    /// The metric.
    pub metric: String,
    /// Its direction.
    pub direction: Direction,
    /// The group columns.
    pub group_by: Vec<String>,
    /// Groups in order of their first row in the table.
    pub groups: Vec<Group>,
    /// Rows not ranked.
    pub excluded: Excluded,
}

/// Groups row numbers by the values of `columns`, groups in order of first appearance.
pub fn group_rows(
    table: &ResultsTable,
    columns: &[String],
    rows: impl IntoIterator<Item = usize>,
) -> Vec<(Vec<Cell>, Vec<usize>)> {
    let cols: Vec<&Column> = columns.iter().filter_map(|c| table.column(c)).collect();
    let mut out: Vec<(Vec<Cell>, Vec<usize>)> = Vec::new();
    let mut index: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for i in rows {
        let key: Vec<Cell> = cols.iter().map(|c| c.cell(i)).collect();
        let hash = format!("{key:?}");
        match index.get(&hash) {
            Some(&g) => out[g].1.push(i),
            None => {
                index.insert(hash, out.len());
                out.push((key, vec![i]));
            }
        }
    }
    out
}

/// The best `k` runs by `query.metric`, per group.
pub fn best(table: &ResultsTable, query: &BestQuery) -> Result<BestResult, QueryError> {
    if query.k == 0 {
        return Err(QueryError::ZeroK);
    }
    let direction = metric_direction(table, &query.metric)?;
    check_columns(table, &query.group_by, "--group-by")?;
    let filters: Vec<CompiledFilter> = query.filters.iter().map(|f| f.compile(table)).collect::<Result<_, _>>()?;
    let explicit_status = query.filters.iter().any(|f| f.column == "status");
    let values = table.float(&query.metric).expect("checked above");
    let mut excluded = Excluded::default();
    let mut kept = Vec::new();
    for (i, value) in values.iter().enumerate() {
        if !filters.iter().all(|f| f.passes(i)) {
            continue;
        }
        if !explicit_status {
            match table.status(i) {
                "ok" => {}
                "diverged" => {
                    excluded.diverged += 1;
                    continue;
                }
                // A timeout did not complete either; it is counted with the failed runs.
                _ => {
                    excluded.failed += 1;
                    continue;
                }
            }
        }
        match value {
            Some(v) if !v.is_nan() => kept.push(i),
            _ => excluded.without_value += 1,
        }
    }
    let groups = group_rows(table, &query.group_by, kept)
        .into_iter()
        .map(|(key, mut rows)| {
            let candidates = rows.len();
            rows.sort_by(|&a, &b| {
                direction
                    .compare(values[a].unwrap_or(f64::NAN), values[b].unwrap_or(f64::NAN))
                    .then(table.index(a).cmp(&table.index(b)))
            });
            let ranked = rows
                .into_iter()
                .take(query.k)
                .enumerate()
                .map(|(r, row)| Ranked {
                    rank: r + 1,
                    row,
                    index: table.index(row),
                    value: values[row].unwrap_or(f64::NAN),
                })
                .collect();
            Group { key, rows: ranked, candidates }
        })
        .collect();
    Ok(BestResult { metric: query.metric.clone(), direction, group_by: query.group_by.clone(), groups, excluded })
}

/// The columns shown beside each ranked run: the group columns, every swept parameter,
/// preset and trajectory (each once), then index and run id.
pub fn shown_columns(table: &ResultsTable, group_by: &[String]) -> Vec<String> {
    let mut out: Vec<String> = group_by.to_vec();
    let mut add = |c: &str| {
        if !out.iter().any(|o| o == c) && table.column(c).is_some() {
            out.push(c.to_owned());
        }
    };
    for c in table.parameter_columns() {
        add(c);
    }
    add("preset");
    add("trajectory");
    add("index");
    add("run_id");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filters_parse() {
        let f: Filter = "surface_alpha>=0.5".parse().unwrap();
        assert_eq!((f.column.as_str(), f.op, f.value.as_str()), ("surface_alpha", Op::Ge, "0.5"));
        let f: Filter = "preset != ismc".parse().unwrap();
        assert_eq!((f.column.as_str(), f.op, f.value.as_str()), ("preset", Op::Ne, "ismc"));
        assert_eq!("a<1".parse::<Filter>().unwrap().op, Op::Lt);
        assert_eq!("a>1".parse::<Filter>().unwrap().op, Op::Gt);
        assert_eq!("a<=1".parse::<Filter>().unwrap().op, Op::Le);
        assert_eq!("a=b".parse::<Filter>().unwrap().to_string(), "a=b");
        for bad in ["alpha", "=1", "a=", "a!1"] {
            assert!(matches!(bad.parse::<Filter>(), Err(QueryError::BadFilter { .. })), "{bad}");
        }
    }

    #[test]
    fn every_metric_has_a_direction() {
        for m in METRICS {
            assert_eq!(direction(m.name), Some(Direction::Lower));
        }
        assert_eq!(direction("status"), None);
        assert!(Direction::Higher.better(2.0, 1.0) && Direction::Lower.better(1.0, 2.0));
        assert_eq!(Direction::parse("higher"), Some(Direction::Higher));
    }
}
