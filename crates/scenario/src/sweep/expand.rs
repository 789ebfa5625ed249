//! Resolution of a [`SpecFile`] into a [`Sweep`]: axis generators become value lists,
//! random designs become unit-cube points, the run count is checked against the cap
//! before anything is allocated, and every expanded scenario is validated.

// A spec error is built at most once per invocation, before any simulation; a plain
// struct with its context fields reads better than a boxed one.
#![allow(clippy::result_large_err)]

use std::fmt;
use std::path::{Path, PathBuf};

use rayon::prelude::*;
use toml::Spanned;

use super::design::{DesignKind, Distribution, as_written, linspace, logspace, stepped_range, unit_points};
use super::sensitivity_design::{Design, MAX_SALTELLI_FACTORS, Method, Role};
use super::spec::{BlockSpec, Entries, RandomSpec, SensitivitySpec, SpecFile, error_message};
use wmr_model::Named;

use crate::params::{Kind, ParamRef, ParamValue};
use crate::scenario::{Scenario, ScenarioError};

/// The longest sweep name (the default output folder's name).
pub const MAX_NAME: usize = 100;

/// Checks the `name` of a sweep or search file, which becomes its default output folder
/// `results/<name>/`: letters, digits, `-` and `_` only (so it can neither escape
/// `results/` nor be empty), at most [`MAX_NAME`] characters. The error says what is
/// expected.
pub fn check_name(name: &str) -> Result<(), String> {
    if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_') {
        return Err("`name` is the output folder: letters, digits, `-` and `_` only".to_owned());
    }
    if name.len() > MAX_NAME {
        return Err(format!("`name` is the output folder: at most {MAX_NAME} characters, not {}", name.len()));
    }
    Ok(())
}

/// The default cap on the number of runs of one sweep.
pub const DEFAULT_MAX_RUNS: usize = 10_000_000;

/// Generator keys that mark a table as an axis rather than a nested key.
const GENERATORS: [&str; 4] = ["linspace", "logspace", "range", "values"];
/// Distribution keys of random axes.
const DISTRIBUTIONS: [&str; 4] = ["uniform", "log-uniform", "int-uniform", "choice"];

/// An error in a sweep file, located as precisely as possible.
#[derive(Debug, Clone, PartialEq)]
pub struct SpecError {
    /// The sweep file.
    pub file: PathBuf,
    /// 1-based line, when known.
    pub line: Option<usize>,
    /// 1-based column, for syntax errors.
    pub column: Option<usize>,
    /// The block's name, when the error is inside one.
    pub block: Option<String>,
    /// The axis (parameter path), when the error concerns one.
    pub axis: Option<String>,
    /// The offending value, when there is one.
    pub value: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for SpecError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some(line) = self.line {
            write!(f, ":{line}")?;
            if let Some(column) = self.column {
                write!(f, ":{column}")?;
            }
        }
        write!(f, ":")?;
        let mut context = Vec::new();
        if let Some(b) = &self.block {
            context.push(format!("block `{b}`"));
        }
        if let Some(a) = &self.axis {
            context.push(format!("axis `{a}`"));
        }
        if let Some(v) = &self.value {
            context.push(format!("value {v}"));
        }
        if !context.is_empty() {
            write!(f, " {}:", context.join(", "))?;
        }
        write!(f, " {}", self.message)
    }
}

impl std::error::Error for SpecError {}

/// One column of a grid axis: a parameter and its values.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisColumn {
    /// The parameter, for example `surface.alpha`.
    pub path: ParamRef,
    /// The values, in order.
    pub values: Vec<ParamValue>,
    /// Line of the axis in the sweep file.
    pub line: usize,
}

/// A grid axis: one column, or several linked columns of equal length (a `zip` group).
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The linked columns.
    pub columns: Vec<AxisColumn>,
}

impl Axis {
    /// Number of values.
    pub fn len(&self) -> usize {
        self.columns[0].values.len()
    }

    /// Always false: empty axes are rejected.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A sampled parameter of a random design.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomAxis {
    /// The parameter.
    pub path: ParamRef,
    /// Its distribution over the unit coordinate.
    pub distribution: Distribution,
    /// The options of a `choice` distribution.
    pub choices: Vec<ParamValue>,
    /// Line of the axis in the sweep file.
    pub line: usize,
}

/// A seeded random design.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomBlock {
    /// How points are drawn.
    pub design: DesignKind,
    /// Points per replicate.
    pub samples: usize,
    /// Seed of the first replicate.
    pub seed: u64,
    /// Number of replicates.
    pub replicates: usize,
    /// Sampled parameters.
    pub axes: Vec<RandomAxis>,
    /// Unit-cube points per replicate, row-major (`samples × axes`).
    points: Vec<Vec<f64>>,
}

/// A sensitivity design: its factors and its unit-cube rows.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityBlock {
    /// The design (method, sizes, rows and roles).
    pub design: Design,
    /// The factors, in the file's order (factor `k` of a role `ABk` is `axes[k − 1]`).
    pub axes: Vec<RandomAxis>,
}

/// How a block's runs are generated.
#[derive(Debug, Clone, PartialEq)]
pub enum BlockKind {
    /// Grid axes only (an empty grid is one run).
    Grid,
    /// A random design, crossed with the grid axes when there are any.
    Random(RandomBlock),
    /// A sensitivity design, crossed with the grid axes when there are any.
    Sensitivity(SensitivityBlock),
}

impl BlockKind {
    /// The sampled axes of a random or sensitivity design (none for a grid).
    pub fn sampled_axes(&self) -> &[RandomAxis] {
        match self {
            BlockKind::Grid => &[],
            BlockKind::Random(r) => &r.axes,
            BlockKind::Sensitivity(s) => &s.axes,
        }
    }
}

/// One block of a sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    /// Name, recorded in the `block` column.
    pub name: String,
    /// Line of the block header.
    pub line: usize,
    /// Values fixed in this block, with their lines.
    pub set: Vec<(ParamRef, ParamValue, usize)>,
    /// Grid axes, first varying slowest.
    pub axes: Vec<Axis>,
    /// Grid only, or a random design too.
    pub kind: BlockKind,
    /// Number of runs.
    pub runs: usize,
    /// The defaults with `[base]` and the block's `set` applied, before the axes.
    scenario: Scenario,
}

/// The resolved parameters of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Point {
    /// Global run index.
    pub index: usize,
    /// Block index.
    pub block: usize,
    /// Replicate of a random design (0 otherwise).
    pub replicate: u32,
    /// The role and base sample (or trajectory) of a row of a sensitivity design.
    pub design: Option<(Role, u32)>,
    /// Grid and random overrides, applied on top of the block's fixed values.
    pub overrides: Vec<(ParamRef, ParamValue)>,
}

/// A validated sweep: blocks of runs with stable indices `0..len()`.
#[derive(Debug, Clone, PartialEq)]
pub struct Sweep {
    /// Name of the sweep.
    pub name: String,
    /// Description from the file.
    pub description: String,
    /// The file it came from.
    pub path: PathBuf,
    /// The file's text, for the manifest.
    pub text: String,
    /// The blocks.
    pub blocks: Vec<Block>,
    /// `[base]` values with their lines.
    pub base: Vec<(ParamRef, ParamValue, usize)>,
    /// Values set from the command line (`--set`), applied under every block.
    pub overrides: Vec<(ParamRef, ParamValue)>,
    starts: Vec<usize>,
    total: usize,
}

/// Error context while resolving one part of the file.
struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
    block: Option<String>,
}

impl Ctx<'_> {
    fn line(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())].bytes().filter(|&b| b == b'\n').count() + 1
    }

    fn err(
        &self,
        offset: Option<usize>,
        axis: Option<&str>,
        value: Option<String>,
        message: impl Into<String>,
    ) -> SpecError {
        SpecError {
            file: self.file.to_owned(),
            line: offset.map(|o| self.line(o)),
            column: None,
            block: self.block.clone(),
            axis: axis.map(str::to_owned),
            value,
            message: message.into(),
        }
    }
}

/// Flattens nested tables of dotted keys into `(path, value, offset)` entries; tables
/// made only of `stop_keys` are leaves (axis generators or distributions).
fn flatten(entries: &Entries, stop_keys: &[&str]) -> Vec<(String, toml::Value, usize)> {
    fn walk(prefix: &str, v: &toml::Value, offset: usize, stop: &[&str], out: &mut Vec<(String, toml::Value, usize)>) {
        match v {
            toml::Value::Table(t) if !t.is_empty() && !t.keys().all(|k| stop.contains(&k.as_str())) => {
                for (k, child) in t {
                    walk(&format!("{prefix}.{k}"), child, offset, stop, out);
                }
            }
            leaf => out.push((prefix.to_owned(), leaf.clone(), offset)),
        }
    }
    let mut out = Vec::new();
    for (k, v) in entries {
        walk(k, v.get_ref(), v.span().start, stop_keys, &mut out);
    }
    out
}

fn show(v: &toml::Value) -> String {
    v.to_string()
}

fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Float(f) => Some(*f),
        toml::Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

fn numbers<const N: usize>(v: &toml::Value) -> Option<[f64; N]> {
    let a = v.as_array()?;
    if a.len() != N {
        return None;
    }
    let mut out = [0.0; N];
    for (o, x) in out.iter_mut().zip(a) {
        *o = number(x)?;
    }
    Some(out)
}

/// Resolves `path` to a scenario parameter.
fn resolve_path(ctx: &Ctx, path: &str, offset: usize) -> Result<ParamRef, SpecError> {
    ParamRef::parse(path).map_err(|e| ctx.err(Some(offset), Some(path), None, e.to_string()))
}

/// One value written for `param`, typed.
fn typed(ctx: &Ctx, param: &ParamRef, v: &toml::Value, offset: usize) -> Result<ParamValue, SpecError> {
    param.value_from_toml(v).map_err(|e| ctx.err(Some(offset), Some(&param.path()), Some(show(v)), e))
}

/// True for a parameter that takes numbers (a generator or a numeric distribution).
fn numeric(param: &ParamRef) -> bool {
    param.element().is_some() || matches!(param.parameter().kind, Kind::Real | Kind::OptionalReal | Kind::Vector(_))
}

/// The number of values an axis spec will produce, computed without generating them.
fn axis_len(ctx: &Ctx, path: &str, v: &toml::Value, offset: usize) -> Result<usize, SpecError> {
    let err = |msg: String| ctx.err(Some(offset), Some(path), Some(show(v)), msg);
    match v {
        toml::Value::Array(a) if a.is_empty() => Err(err("an axis needs at least one value".into())),
        toml::Value::Array(a) => Ok(a.len()),
        toml::Value::Table(t) if t.len() == 1 => {
            let (kind, args) = t.iter().next().expect("one entry");
            match kind.as_str() {
                "values" => axis_len(ctx, path, args, offset),
                "linspace" | "logspace" => {
                    let [_, _, count] =
                        numbers::<3>(args).ok_or_else(|| err(format!("`{kind}` takes [start, stop, count]")))?;
                    if count.fract() != 0.0 || count < 2.0 {
                        return Err(err(format!("`{kind}` count must be an integer ≥ 2, got {count}")));
                    }
                    Ok(count as usize)
                }
                "range" => {
                    let [start, stop, step] =
                        numbers::<3>(args).ok_or_else(|| err("`range` takes [start, stop, step]".into()))?;
                    if !(step.is_finite() && step != 0.0 && start.is_finite() && stop.is_finite()) {
                        return Err(err("`range` needs finite start and stop and a non-zero step".into()));
                    }
                    let n = ((stop - start) / step + 1e-9).floor() + 1.0;
                    if n < 1.0 {
                        return Err(err(format!("`range` step {step} does not lead from {start} to {stop}")));
                    }
                    Ok(if n > usize::MAX as f64 { usize::MAX } else { n as usize })
                }
                other => Err(err(format!(
                    "unknown axis generator `{other}` (expected a list or one of: {})",
                    GENERATORS.join(", ")
                ))),
            }
        }
        _ => {
            Err(err("an axis is a list of values or a table `{ linspace | logspace | range | values = [...] }`".into()))
        }
    }
}

/// The values of an axis spec whose length was checked by [`axis_len`].
fn axis_values(ctx: &Ctx, param: &ParamRef, v: &toml::Value, offset: usize) -> Result<Vec<ParamValue>, SpecError> {
    let path = param.path();
    let err = |msg: String| ctx.err(Some(offset), Some(&path), Some(show(v)), msg);
    let floats = |xs: Vec<f64>| xs.into_iter().map(|x| ParamValue::Real(as_written(x))).collect();
    match v {
        toml::Value::Array(a) => a.iter().map(|x| typed(ctx, param, x, offset)).collect(),
        toml::Value::Table(t) => {
            let (kind, args) = t.iter().next().expect("checked by axis_len");
            let [a, b, c] = numbers::<3>(args).unwrap_or_default();
            if kind != "values" && !numeric(param) {
                return Err(err(format!("`{kind}` generates numbers; `{path}` takes {}", describe(param))));
            }
            match kind.as_str() {
                "values" => axis_values(ctx, param, args, offset),
                "linspace" => linspace(a, b, c as usize).map(floats).map_err(|e| err(e.to_string())),
                "logspace" => logspace(a, b, c as usize).map(floats).map_err(|e| err(e.to_string())),
                _ => stepped_range(a, b, c, usize::MAX).map(floats).map_err(|e| err(e.to_string())),
            }
        }
        _ => unreachable!("checked by axis_len"),
    }
}

/// What a parameter takes, in words.
fn describe(param: &ParamRef) -> String {
    match &param.parameter().kind {
        Kind::Switch => "true or false".into(),
        Kind::Choice(options) => format!("one of {}", options.join(", ")),
        _ => "numbers".into(),
    }
}

fn random_axis(ctx: &Ctx, param: ParamRef, v: &toml::Value, offset: usize) -> Result<RandomAxis, SpecError> {
    let path = param.path();
    let err = |msg: String| ctx.err(Some(offset), Some(&path), Some(show(v)), msg);
    let expected = || {
        err(format!(
            "a random axis is a table with one of: {} (for example {{ uniform = [1, 20] }})",
            DISTRIBUTIONS.join(", ")
        ))
    };
    let t = v.as_table().filter(|t| t.len() == 1).ok_or_else(expected)?;
    let (kind, args) = t.iter().next().expect("one entry");
    let pair = || numbers::<2>(args).ok_or_else(|| err(format!("`{kind}` takes [low, high]")));
    let (distribution, choices) = match kind.as_str() {
        "uniform" => {
            let [low, high] = pair()?;
            (Distribution::Uniform { low, high }, vec![])
        }
        "log-uniform" => {
            let [low, high] = pair()?;
            (Distribution::LogUniform { low, high }, vec![])
        }
        "int-uniform" => {
            let [low, high] = pair()?;
            if low.fract() != 0.0 || high.fract() != 0.0 {
                return Err(err("`int-uniform` takes integer bounds".into()));
            }
            (Distribution::IntUniform { low: low as i64, high: high as i64 }, vec![])
        }
        "choice" => {
            let options = args
                .as_array()
                .ok_or_else(|| err("`choice` takes a list of options".into()))?
                .iter()
                .map(|o| typed(ctx, &param, o, offset))
                .collect::<Result<Vec<_>, _>>()?;
            (Distribution::Choice { count: options.len() }, options)
        }
        _ => return Err(expected()),
    };
    if !matches!(distribution, Distribution::Choice { .. }) && !numeric(&param) {
        return Err(err(format!("`{kind}` draws numbers; `{path}` takes {}", describe(&param))));
    }
    distribution.validate().map_err(|e| err(e.to_string()))?;
    Ok(RandomAxis { path: param, distribution, choices, line: ctx.line(offset) })
}

impl RandomAxis {
    fn value(&self, u: f64) -> ParamValue {
        let x = self.distribution.map_unit(u);
        match self.distribution {
            Distribution::Choice { .. } => self.choices[x as usize].clone(),
            _ => ParamValue::Real(x),
        }
    }
}

fn nonnegative(ctx: &Ctx, what: &str, v: &Spanned<i64>) -> Result<u64, SpecError> {
    u64::try_from(*v.get_ref()).map_err(|_| {
        ctx.err(Some(v.span().start), None, Some(v.get_ref().to_string()), format!("`{what}` must be ≥ 0"))
    })
}

/// Resolved fixed values `(parameter, value, line)` of a `[base]` or `set` table.
fn fixed(ctx: &Ctx, entries: &Entries) -> Result<Vec<(ParamRef, ParamValue, usize)>, SpecError> {
    flatten(entries, &[])
        .into_iter()
        .map(|(path, v, offset)| {
            let param = resolve_path(ctx, &path, offset)?;
            Ok((param, typed(ctx, &param, &v, offset)?, ctx.line(offset)))
        })
        .collect()
}

fn apply_fixed(scenario: &mut Scenario, values: &[(ParamRef, ParamValue, usize)]) {
    for (param, value, _) in values {
        param.apply(scenario, value);
    }
}

/// True if two paths set overlapping values (equal, or a vector and one of its elements).
fn overlap(a: &str, b: &str) -> bool {
    match (ParamRef::parse(a), ParamRef::parse(b)) {
        (Ok(a), Ok(b)) => a.overlaps(&b),
        _ => a == b,
    }
}

/// Refuses a block that sets the same parameter in two places (two axes, or an axis and
/// `set`), where one would silently override the other.
fn check_distinct(ctx: &Ctx, p: &Parts) -> Result<(), SpecError> {
    let mut seen: Vec<(String, usize, &str)> = Vec::new();
    let mut random = p.random.map(|r| flatten(&r.axes, &DISTRIBUTIONS)).unwrap_or_default();
    random.extend(p.sensitivity.map(|r| flatten(&r.axes, &DISTRIBUTIONS)).unwrap_or_default());
    let entries = flatten(p.set, &[])
        .into_iter()
        .map(|e| (e, "set"))
        .chain(flatten(p.grid, &GENERATORS).into_iter().map(|e| (e, "grid")))
        .chain(p.zip.iter().flat_map(|g| flatten(g, &GENERATORS)).map(|e| (e, "zip")))
        .chain(random.into_iter().map(|e| (e, "random")));
    for ((path, _, offset), table) in entries {
        if let Some((other, line, other_table)) = seen.iter().find(|(q, _, _)| overlap(q, &path)) {
            return Err(ctx.err(
                Some(offset),
                Some(&path),
                None,
                format!("`{path}` is also set by `{other}` in `{other_table}` (line {line}); set each parameter in one place"),
            ));
        }
        seen.push((path, ctx.line(offset), table));
    }
    Ok(())
}

struct Parts<'a> {
    name: Option<String>,
    offset: usize,
    set: &'a Entries,
    grid: &'a Entries,
    zip: &'a [Entries],
    random: Option<&'a RandomSpec>,
    sensitivity: Option<&'a SensitivitySpec>,
}

/// The method, the size parameter (N or r) and the number of runs of a sensitivity
/// design, checked without generating it.
fn sensitivity_size(ctx: &Ctx, s: &SensitivitySpec) -> Result<(Method, usize, usize), SpecError> {
    let at = |v: &Spanned<i64>| Some(v.span().start);
    let method = Method::from_name(s.method.get_ref()).ok_or_else(|| {
        ctx.err(
            Some(s.method.span().start),
            None,
            Some(format!("{:?}", s.method.get_ref())),
            format!("sensitivity `method` is one of: {}", Method::names().join(", ")),
        )
    })?;
    let axes = flatten(&s.axes, &DISTRIBUTIONS).len();
    if axes == 0 {
        return Err(ctx.err(
            Some(s.method.span().start),
            None,
            None,
            "a sensitivity design needs at least one axis in its `axes` table",
        ));
    }
    let misplaced = |key: &str, offset: usize, method: &str, takes: &str| {
        ctx.err(Some(offset), None, None, format!("`{key}` does not apply to method `{method}`, which takes {takes}"))
    };
    let size = match method {
        Method::Saltelli => {
            if let Some(t) = s.trajectories.as_ref().or(s.levels.as_ref()) {
                let key = if s.trajectories.is_some() { "trajectories" } else { "levels" };
                return Err(misplaced(key, t.span().start, "saltelli", "samples, second_order, seed"));
            }
            let n = s.samples.as_ref().ok_or_else(|| {
                ctx.err(Some(s.method.span().start), None, None, "method `saltelli` needs `samples`, a power of two")
            })?;
            let v = *n.get_ref();
            if v < 1 || (v as u64) & (v as u64 - 1) != 0 || v > 1 << 16 {
                return Err(ctx.err(
                    at(n),
                    None,
                    Some(v.to_string()),
                    "`samples` of a saltelli design is a power of two from 1 to 65536",
                ));
            }
            if axes > MAX_SALTELLI_FACTORS {
                return Err(ctx.err(
                    Some(s.method.span().start),
                    None,
                    None,
                    format!("a saltelli design takes at most {MAX_SALTELLI_FACTORS} axes, got {axes}"),
                ));
            }
            let second = s.second_order.as_ref().is_some_and(|b| *b.get_ref());
            let per = if second { 2 * axes + 2 } else { axes + 2 };
            (v as usize, per)
        }
        Method::Morris => {
            if let Some(n) = &s.samples {
                return Err(misplaced("samples", n.span().start, "morris", "trajectories, levels, seed"));
            }
            if let Some(b) = &s.second_order {
                return Err(misplaced("second_order", b.span().start, "morris", "trajectories, levels, seed"));
            }
            let t = s.trajectories.as_ref().ok_or_else(|| {
                ctx.err(Some(s.method.span().start), None, None, "method `morris` needs `trajectories`, at least 1")
            })?;
            let v = *t.get_ref();
            if !(1..=1_000_000).contains(&v) {
                return Err(ctx.err(at(t), None, Some(v.to_string()), "`trajectories` is from 1 to 1000000"));
            }
            if let Some(l) = &s.levels {
                let p = *l.get_ref();
                if !(2..=1000).contains(&p) || p % 2 != 0 {
                    return Err(ctx.err(
                        at(l),
                        None,
                        Some(p.to_string()),
                        "`levels` of a morris design is an even number from 2 to 1000",
                    ));
                }
            }
            (v as usize, axes + 1)
        }
    };
    Ok((method, size.0, size.0.saturating_mul(size.1)))
}

/// Resolves and generates a sensitivity design.
fn sensitivity_block(ctx: &Ctx, s: &SensitivitySpec) -> Result<SensitivityBlock, SpecError> {
    let (method, size, _) = sensitivity_size(ctx, s)?;
    let seed = s.seed.as_ref().map_or(Ok(0), |v| nonnegative(ctx, "seed", v))?;
    let mut axes = Vec::new();
    for (path, v, offset) in flatten(&s.axes, &DISTRIBUTIONS) {
        let param = resolve_path(ctx, &path, offset)?;
        let axis = random_axis(ctx, param, &v, offset)?;
        if !matches!(axis.distribution, Distribution::Uniform { .. } | Distribution::LogUniform { .. }) {
            return Err(ctx.err(
                Some(offset),
                Some(&path),
                Some(show(&v)),
                "a sensitivity axis is `uniform` or `log-uniform` (a continuous factor)",
            ));
        }
        axes.push(axis);
    }
    let design = match method {
        Method::Saltelli => {
            Design::saltelli(size, axes.len(), s.second_order.as_ref().is_some_and(|b| *b.get_ref()), seed)
        }
        Method::Morris => {
            let levels = s.levels.as_ref().map_or(4, |l| *l.get_ref() as usize);
            Design::morris(size, axes.len(), levels, seed)
        }
    }
    .map_err(|e| ctx.err(Some(s.method.span().start), None, None, e.to_string()))?;
    Ok(SensitivityBlock { design, axes })
}

impl Sweep {
    /// Reads, resolves and validates the sweep file at `path`.
    pub fn load(path: &Path, max_runs: usize) -> Result<Self, SpecError> {
        let text = std::fs::read_to_string(path).map_err(|e| SpecError {
            file: path.to_owned(),
            line: None,
            column: None,
            block: None,
            axis: None,
            value: None,
            message: format!("cannot read the sweep file: {e}"),
        })?;
        Self::parse(path, &text, max_runs)
    }

    /// Resolves and validates sweep text; `path` is used in messages only.
    pub fn parse(path: &Path, text: &str, max_runs: usize) -> Result<Self, SpecError> {
        let mut ctx = Ctx { file: path, text, block: None };
        let file: SpecFile = toml::from_str(text).map_err(|e| {
            let offset = e.span().map(|s| s.start);
            let column = offset.map(|o| {
                let o = o.min(text.len());
                text[..o].chars().rev().take_while(|&c| c != '\n').count() + 1
            });
            SpecError { column, ..ctx.err(offset, None, None, error_message(&e)) }
        })?;
        let name = file.name.get_ref().clone();
        if let Err(message) = check_name(&name) {
            let value = (name.len() <= MAX_NAME).then(|| format!("{name:?}"));
            return Err(ctx.err(Some(file.name.span().start), None, value, message));
        }
        let base = fixed(&ctx, &file.base)?;
        let mut base_scenario = Scenario::default();
        apply_fixed(&mut base_scenario, &base);

        let top_level = !file.set.is_empty()
            || !file.grid.is_empty()
            || !file.zip.is_empty()
            || file.random.is_some()
            || file.sensitivity.is_some();
        if top_level && !file.blocks.is_empty() {
            return Err(ctx.err(
                None,
                None,
                None,
                "use either top-level `set`/`grid`/`zip`/`random`/`sensitivity` (one block) or `[[block]]` tables, not both",
            ));
        }
        let parts: Vec<Parts> = if file.blocks.is_empty() {
            vec![Parts {
                name: Some("main".into()),
                offset: 0,
                set: &file.set,
                grid: &file.grid,
                zip: &file.zip,
                random: file.random.as_ref(),
                sensitivity: file.sensitivity.as_ref(),
            }]
        } else {
            file.blocks
                .iter()
                .map(|b| {
                    let spec: &BlockSpec = b.get_ref();
                    Parts {
                        name: spec.name.clone(),
                        offset: b.span().start,
                        set: &spec.set,
                        grid: &spec.grid,
                        zip: &spec.zip,
                        random: spec.random.as_ref(),
                        sensitivity: spec.sensitivity.as_ref(),
                    }
                })
                .collect()
        };

        // First pass: sizes only, so an oversized sweep is refused before allocation.
        let mut total: usize = 0;
        let mut sizes = Vec::with_capacity(parts.len());
        for (i, p) in parts.iter().enumerate() {
            ctx.block = Some(p.name.clone().unwrap_or_else(|| format!("block-{i}")));
            check_distinct(&ctx, p)?;
            let mut runs: usize = 1;
            for (path, v, offset) in flatten(p.grid, &GENERATORS) {
                resolve_path(&ctx, &path, offset)?;
                runs = runs.saturating_mul(axis_len(&ctx, &path, &v, offset)?);
            }
            for group in p.zip {
                let mut len = None;
                for (path, v, offset) in flatten(group, &GENERATORS) {
                    resolve_path(&ctx, &path, offset)?;
                    let n = axis_len(&ctx, &path, &v, offset)?;
                    match len {
                        None => len = Some(n),
                        Some(m) if m != n => {
                            return Err(ctx.err(
                                Some(offset),
                                Some(&path),
                                Some(show(&v)),
                                format!(
                                    "the axes of a `zip` group need equal lengths: this one has {n}, the first has {m}"
                                ),
                            ));
                        }
                        Some(_) => {}
                    }
                }
                runs = runs.saturating_mul(len.unwrap_or(1));
            }
            if let Some(r) = p.random {
                let samples = nonnegative(&ctx, "samples", &r.samples)?;
                let replicates = r.replicates.as_ref().map_or(Ok(1), |v| nonnegative(&ctx, "replicates", v))?;
                if samples == 0 || replicates == 0 {
                    return Err(ctx.err(
                        Some(r.samples.span().start),
                        None,
                        None,
                        "`samples` and `replicates` must be at least 1",
                    ));
                }
                runs = runs.saturating_mul(usize::try_from(samples.saturating_mul(replicates)).unwrap_or(usize::MAX));
            }
            if let Some(s) = p.sensitivity {
                if p.random.is_some() {
                    return Err(ctx.err(
                        Some(s.method.span().start),
                        None,
                        None,
                        "a block has either a `random` or a `sensitivity` design, not both",
                    ));
                }
                runs = runs.saturating_mul(sensitivity_size(&ctx, s)?.2);
            }
            sizes.push(runs);
            total = total.saturating_add(runs);
        }
        ctx.block = None;
        if total > max_runs {
            return Err(ctx.err(
                None,
                None,
                None,
                format!(
                    "the sweep expands to {} runs, above the cap of {max_runs}; raise it with --max-runs if that is intended",
                    if total == usize::MAX { "more than 1.8e19".to_string() } else { total.to_string() }
                ),
            ));
        }

        // Second pass: generate values and designs.
        let mut blocks = Vec::with_capacity(parts.len());
        for (i, (p, runs)) in parts.iter().zip(sizes).enumerate() {
            let name = p.name.clone().unwrap_or_else(|| format!("block-{i}"));
            ctx.block = Some(name.clone());
            let set = fixed(&ctx, p.set)?;
            let mut scenario = base_scenario;
            apply_fixed(&mut scenario, &set);
            let mut axes = Vec::new();
            for (path, v, offset) in flatten(p.grid, &GENERATORS) {
                let path = resolve_path(&ctx, &path, offset)?;
                let values = axis_values(&ctx, &path, &v, offset)?;
                axes.push(Axis { columns: vec![AxisColumn { path, values, line: ctx.line(offset) }] });
            }
            for group in p.zip {
                let columns = flatten(group, &GENERATORS)
                    .into_iter()
                    .map(|(path, v, offset)| {
                        let path = resolve_path(&ctx, &path, offset)?;
                        let values = axis_values(&ctx, &path, &v, offset)?;
                        Ok(AxisColumn { path, values, line: ctx.line(offset) })
                    })
                    .collect::<Result<Vec<_>, SpecError>>()?;
                if !columns.is_empty() {
                    axes.push(Axis { columns });
                }
            }
            let kind = match p.random {
                None => BlockKind::Grid,
                Some(r) => BlockKind::Random(Self::random_block(&ctx, r, max_runs)?),
            };
            let kind = match p.sensitivity {
                None => kind,
                Some(s) => BlockKind::Sensitivity(sensitivity_block(&ctx, s)?),
            };
            blocks.push(Block { name, line: ctx.line(p.offset), set, axes, kind, runs, scenario });
        }
        ctx.block = None;
        let mut starts = Vec::with_capacity(blocks.len());
        let mut acc = 0;
        for b in &blocks {
            starts.push(acc);
            acc += b.runs;
        }
        let sweep = Sweep {
            name,
            description: file.description.clone(),
            path: path.to_owned(),
            text: text.to_owned(),
            blocks,
            base,
            overrides: Vec::new(),
            starts,
            total,
        };
        sweep.validate_all()?;
        Ok(sweep)
    }

    fn random_block(ctx: &Ctx, r: &RandomSpec, max_runs: usize) -> Result<RandomBlock, SpecError> {
        let design = DesignKind::from_name(r.design.get_ref()).ok_or_else(|| {
            ctx.err(
                Some(r.design.span().start),
                None,
                Some(format!("{:?}", r.design.get_ref())),
                format!("`design` is one of: {}", DesignKind::names().join(", ")),
            )
        })?;
        let samples = nonnegative(ctx, "samples", &r.samples)? as usize;
        let replicates = r.replicates.as_ref().map_or(Ok(1), |v| nonnegative(ctx, "replicates", v))? as usize;
        let seed = r.seed.as_ref().map_or(Ok(0), |v| nonnegative(ctx, "seed", v))?;
        let mut axes = Vec::new();
        for (path, v, offset) in flatten(&r.axes, &DISTRIBUTIONS) {
            let param = resolve_path(ctx, &path, offset)?;
            axes.push(random_axis(ctx, param, &v, offset)?);
        }
        if axes.is_empty() {
            return Err(ctx.err(Some(r.samples.span().start), None, None, "a random design needs at least one axis"));
        }
        let points = (0..replicates as u64)
            .map(|k| {
                unit_points(design, samples, axes.len(), seed.wrapping_add(k), max_runs.saturating_mul(axes.len()))
                    .map_err(|e| ctx.err(Some(r.design.span().start), None, None, e.to_string()))
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(RandomBlock { design, samples, seed, replicates, axes, points })
    }

    /// The sweep with `overrides` (from `--set`) applied under every block: after
    /// `[base]` and each block's `set`, before the axes. A parameter that a block varies
    /// cannot be overridden (the axis would silently win); every scenario is validated
    /// again.
    pub fn with_overrides(mut self, overrides: Vec<(ParamRef, ParamValue)>) -> Result<Self, SpecError> {
        if overrides.is_empty() {
            return Ok(self);
        }
        let err = |block: &Block, axis: String, line: usize, message: String| SpecError {
            file: self.path.clone(),
            line: Some(line),
            column: None,
            block: Some(block.name.clone()),
            axis: Some(axis),
            value: None,
            message,
        };
        for block in &self.blocks {
            let axes = block.axes.iter().flat_map(|a| a.columns.iter().map(|c| (c.path, c.line)));
            let random = block.kind.sampled_axes().iter().map(|a| (a.path, a.line));
            for (axis, line) in axes.chain(random) {
                if let Some((p, _)) = overrides.iter().find(|(p, _)| p.overlaps(&axis)) {
                    return Err(err(
                        block,
                        axis.path(),
                        line,
                        format!("--set {} overrides a parameter this block varies; drop it or edit the axis", p.path()),
                    ));
                }
            }
        }
        for block in &mut self.blocks {
            for (p, v) in &overrides {
                p.apply(&mut block.scenario, v);
            }
        }
        self.overrides = overrides;
        self.validate_all()?;
        Ok(self)
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.total
    }

    /// True for a sweep without runs (never produced by [`Sweep::parse`]).
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Index of the first run of block `b`.
    pub fn block_start(&self, b: usize) -> usize {
        self.starts[b]
    }

    /// The parameters of run `index` (`index < len()`).
    pub fn point(&self, index: usize) -> Point {
        let b = self.starts.partition_point(|&s| s <= index) - 1;
        let block = &self.blocks[b];
        let mut j = index - self.starts[b];
        let mut overrides = Vec::new();
        let mut replicate = 0;
        let mut design = None;
        let mut sensitivity = None;
        let random = match &block.kind {
            BlockKind::Random(r) => {
                let sample = j % r.samples;
                j /= r.samples;
                replicate = j % r.replicates;
                j /= r.replicates;
                Some((r, sample))
            }
            BlockKind::Sensitivity(s) => {
                let row = j % s.design.len();
                j /= s.design.len();
                let (role, sample) = s.design.role(row);
                design = Some((role, sample as u32));
                sensitivity = Some((s, row));
                None
            }
            BlockKind::Grid => None,
        };
        let mut picks = vec![0; block.axes.len()];
        for (k, axis) in block.axes.iter().enumerate().rev() {
            picks[k] = j % axis.len();
            j /= axis.len();
        }
        for (axis, &pick) in block.axes.iter().zip(&picks) {
            for c in &axis.columns {
                overrides.push((c.path, c.values[pick].clone()));
            }
        }
        if let Some((r, sample)) = random {
            let dims = r.axes.len();
            let u = &r.points[replicate][sample * dims..(sample + 1) * dims];
            for (axis, &ui) in r.axes.iter().zip(u) {
                overrides.push((axis.path, axis.value(ui)));
            }
        }
        if let Some((s, row)) = sensitivity {
            for (axis, ui) in s.axes.iter().zip(s.design.unit_row(row)) {
                overrides.push((axis.path, axis.value(ui)));
            }
        }
        Point { index, block: b, replicate: replicate as u32, design, overrides }
    }

    /// The resolved scenario of run `index`.
    pub fn scenario(&self, index: usize) -> Result<Scenario, ScenarioError> {
        self.scenario_at(&self.point(index))
    }

    /// The resolved scenario of a point from [`Sweep::point`].
    pub fn scenario_at(&self, point: &Point) -> Result<Scenario, ScenarioError> {
        self.blocks[point.block].scenario.with(&point.overrides)
    }

    /// Every parameter that varies within or between blocks (grid, zip, random and
    /// block `set` keys), in order of first appearance.
    pub fn varied(&self) -> Vec<ParamRef> {
        let mut out: Vec<ParamRef> = Vec::new();
        let mut add = |p: &ParamRef| {
            if !out.contains(p) {
                out.push(*p);
            }
        };
        for b in &self.blocks {
            b.set.iter().for_each(|(p, _, _)| add(p));
            b.axes.iter().flat_map(|a| &a.columns).for_each(|c| add(&c.path));
            b.kind.sampled_axes().iter().for_each(|a| add(&a.path));
        }
        out
    }

    /// Builds every scenario (in parallel) and reports the first invalid one, naming
    /// the axis and value responsible where one is.
    fn validate_all(&self) -> Result<(), SpecError> {
        let first_bad = (0..self.total).into_par_iter().find_first(|&i| self.scenario(i).is_err());
        let Some(index) = first_bad else { return Ok(()) };
        let err = self.scenario(index).expect_err("found above");
        let point = self.point(index);
        let block = &self.blocks[point.block];
        let offending: Vec<String> = match &err {
            ScenarioError::OutOfRange(list) => list.iter().map(|v| v.path.clone()).collect(),
            ScenarioError::UnknownKey { path, .. }
            | ScenarioError::BadPath { path, .. }
            | ScenarioError::WrongType { path, .. } => vec![path.clone()],
            ScenarioError::NotAnOverride(_) => vec![],
        };
        let matches = |axis_path: &str| {
            offending.iter().any(|p| {
                p == axis_path
                    || p.strip_prefix(axis_path).is_some_and(|rest| rest.starts_with('['))
                    || axis_path.strip_prefix(p.as_str()).is_some_and(|rest| rest.starts_with('['))
            })
        };
        let mut located = SpecError {
            file: self.path.clone(),
            line: Some(block.line),
            column: None,
            block: Some(block.name.clone()),
            axis: None,
            value: None,
            message: format!("run {index}: {err}"),
        };
        let lines = block
            .axes
            .iter()
            .flat_map(|a| a.columns.iter().map(|c| (c.path, c.line)))
            .chain(block.kind.sampled_axes().iter().map(|a| (a.path, a.line)))
            .chain(block.set.iter().map(|(p, _, l)| (*p, *l)))
            .chain(self.base.iter().map(|(p, _, l)| (*p, *l)))
            .chain(self.overrides.iter().map(|(p, _)| (*p, 0)));
        for (param, line) in lines {
            let path = param.path();
            if matches(&path) {
                if line == 0 {
                    located.line = None;
                    located.message = format!("--set {path}: {}", located.message);
                    break;
                }
                located.axis = Some(path);
                located.line = Some(line);
                located.value = point
                    .overrides
                    .iter()
                    .find(|(p, _)| *p == param)
                    .map(|(_, v)| v.to_string())
                    .or_else(|| block.set.iter().find(|(p, _, _)| *p == param).map(|(_, v, _)| v.to_string()))
                    .or_else(|| self.base.iter().find(|(p, _, _)| *p == param).map(|(_, v, _)| v.to_string()));
                break;
            }
        }
        Err(located)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn choice(name: &str) -> ParamValue {
        ParamValue::Choice(name.to_owned())
    }

    fn r(x: f64) -> ParamValue {
        ParamValue::Real(x)
    }

    fn parse(text: &str) -> Result<Sweep, SpecError> {
        Sweep::parse(Path::new("test.toml"), text, DEFAULT_MAX_RUNS)
    }

    fn values(sweep: &Sweep, path: &str) -> Vec<ParamValue> {
        let path = ParamRef::parse(path).unwrap();
        (0..sweep.len())
            .map(|i| {
                sweep
                    .point(i)
                    .overrides
                    .into_iter()
                    .find(|(p, _)| *p == path)
                    .map(|(_, v)| v)
                    .unwrap_or(ParamValue::Absent)
            })
            .collect()
    }

    fn err(text: &str) -> String {
        parse(text).expect_err("must be rejected").to_string()
    }

    #[test]
    fn grid_is_a_cartesian_product_with_the_first_axis_slowest() {
        let s = parse(
            r#"name = "g"
[grid]
preset = ["ismc", "fosmc-sta"]
"surface.alpha" = [0.2, 0.4, 0.6]
"#,
        )
        .unwrap();
        assert_eq!(s.len(), 6);
        assert_eq!(values(&s, "preset"), ["ismc", "ismc", "ismc", "fosmc-sta", "fosmc-sta", "fosmc-sta"].map(choice));
        assert_eq!(values(&s, "surface.alpha"), [0.2, 0.4, 0.6, 0.2, 0.4, 0.6].map(r));
        // The integral preset fixes α at 0; the fractional one keeps it.
        assert_eq!(s.scenario(1).unwrap().surface.alpha, 0.0);
        assert_eq!(s.scenario(4).unwrap().surface.alpha, 0.4);
    }

    #[test]
    fn zip_groups_vary_together_and_blocks_concatenate() {
        let s = parse(
            r#"name = "z"
[base]
fault.onset = 5

[[block]]
name = "a"
[block.grid]
trajectory = ["circle", "eight"]
[[block.zip]]
"reaching.k1" = [5, 10, 20]
"reaching.k2" = [[10, 11], [20, 21], [40, 41]]

[[block]]
[block.set]
preset = "ismc"
"#,
        )
        .unwrap();
        assert_eq!(s.len(), 7);
        assert_eq!(s.blocks[0].runs, 6);
        assert_eq!(s.blocks[1].name, "block-1");
        assert_eq!(s.block_start(1), 6);
        let sc = s.scenario(4).unwrap();
        assert_eq!(
            (sc.trajectory, sc.reaching.k1, sc.reaching.k2),
            (wmr_model::Trajectory::Eight, [10.0; 2], [20.0, 21.0])
        );
        assert_eq!(sc.fault.onset, 5.0);
        let last = s.scenario(6).unwrap();
        assert_eq!((last.preset, last.fault.onset), (wmr_controller::Preset::ISMC, 5.0));
        assert_eq!(
            s.varied().iter().map(ParamRef::path).collect::<Vec<_>>(),
            ["trajectory", "reaching.k1", "reaching.k2", "preset"]
        );
    }

    #[test]
    fn generators_give_exact_endpoints() {
        let s = parse(
            r#"name = "gen"
[grid]
"surface.alpha" = { linspace = [0.05, 0.95, 19] }
"fault.onset" = { logspace = [1, 100, 3] }
"surface.epsilon" = { range = [0.5, 1.0, 0.25] }
"kinematic.k1" = { values = [3, 4] }
"#,
        )
        .unwrap();
        assert_eq!(s.len(), 19 * 3 * 3 * 2);
        let alpha = &s.blocks[0].axes[0].columns[0].values;
        assert_eq!((alpha[0].as_f64(), alpha[18].as_f64()), (Some(0.05), Some(0.95)));
        assert!((alpha[9].as_f64().unwrap() - 0.5).abs() < 1e-15);
        let onset: Vec<f64> = s.blocks[0].axes[1].columns[0].values.iter().map(|v| v.as_f64().unwrap()).collect();
        assert_eq!(onset[0], 1.0);
        assert!((onset[1] - 10.0).abs() < 1e-12);
        assert_eq!(onset[2], 100.0);
        assert_eq!(s.blocks[0].axes[2].columns[0].values, [r(0.5), r(0.75), r(1.0)]);
    }

    #[test]
    fn latin_hypercube_has_one_sample_per_stratum_on_every_axis() {
        let s = parse(
            r#"name = "lhs"
[random]
design = "lhs"
samples = 40
seed = 3
[random.axes]
"surface.lambda" = { uniform = [1, 21] }
"fault.onset" = { uniform = [0, 20] }
"#,
        )
        .unwrap();
        assert_eq!(s.len(), 40);
        for (path, low) in [("surface.lambda", 1.0), ("fault.onset", 0.0)] {
            let mut strata: Vec<usize> =
                values(&s, path).iter().map(|v| ((v.as_f64().unwrap() - low) / 0.5) as usize).collect();
            strata.sort_unstable();
            assert_eq!(strata, (0..40).collect::<Vec<_>>(), "{path}");
        }
    }

    #[test]
    fn random_designs_are_reproducible_from_the_seed() {
        let text = |design: &str, seed: u64| {
            format!(
                "name = \"r\"\n[random]\ndesign = \"{design}\"\nsamples = 16\nseed = {seed}\nreplicates = 2\n[random.axes]\n\"reaching.k1\" = {{ log-uniform = [1, 100] }}\npreset = {{ choice = [\"ismc\", \"fosmc-sta\"] }}\n"
            )
        };
        for design in ["random", "lhs", "sobol"] {
            let a = parse(&text(design, 7)).unwrap();
            let b = parse(&text(design, 7)).unwrap();
            let c = parse(&text(design, 8)).unwrap();
            assert_eq!(a.len(), 32);
            assert_eq!(values(&a, "reaching.k1"), values(&b, "reaching.k1"), "{design}");
            assert_ne!(values(&a, "reaching.k1"), values(&c, "reaching.k1"), "{design}");
            // The two replicates are independent draws.
            let k = values(&a, "reaching.k1");
            assert_ne!(k[..16], k[16..], "{design}");
            assert_eq!((a.point(0).replicate, a.point(16).replicate), (0, 1));
            for v in &k {
                let x = v.as_f64().unwrap();
                assert!((1.0..=100.0).contains(&x), "{design}: {x}");
            }
            let presets = values(&a, "preset");
            assert!(presets.contains(&choice("ismc")) && presets.contains(&choice("fosmc-sta")), "{design}");
        }
        // Sobol with 16 points: one per sixteenth of the unit interval in log space.
        let s = parse(&text("sobol", 1)).unwrap();
        let mut strata: Vec<usize> = values(&s, "reaching.k1")[..16]
            .iter()
            .map(|v| (v.as_f64().unwrap().ln() / 100f64.ln() * 16.0) as usize)
            .collect();
        strata.sort_unstable();
        assert_eq!(strata, (0..16).collect::<Vec<_>>());
    }

    #[test]
    fn random_designs_cross_with_grid_axes() {
        let s = parse(
            "name = \"x\"\n[grid]\ntrajectory = [\"circle\", \"eight\", \"lemniscate\"]\n[random]\ndesign = \"lhs\"\nsamples = 5\n[random.axes]\n\"surface.alpha\" = { uniform = [0.1, 0.9] }\n",
        )
        .unwrap();
        assert_eq!(s.len(), 15);
        let alpha = values(&s, "surface.alpha");
        assert_eq!(alpha[..5], alpha[5..10], "the same design under each trajectory");
        assert_eq!(values(&s, "trajectory")[5], choice("eight"));
    }

    #[test]
    fn spec_errors_name_the_file_line_block_axis_and_value() {
        assert_eq!(
            err("name = \"x\"\n[grid]\n\"surface.alpha\" = [0.1, 0.2\n"),
            "test.toml:3:28: unclosed array, expected `]`"
        );
        assert_eq!(
            err("name = \"x\"\n[grid]\n\"surface.alfa\" = [0.1]\n"),
            "test.toml:3: block `main`, axis `surface.alfa`: unknown key `surface.alfa`; did you mean `surface.alpha`? (expected one of: alpha, epsilon, lambda, method, memory)"
        );
        assert_eq!(
            err("name = \"x\"\ngird = 1\n"),
            "test.toml:2:1: unknown field `gird`, expected one of `name`, `description`, `base`, `block`, `set`, `grid`, `zip`, `random`, `sensitivity`; did you mean `grid`?"
        );
        assert_eq!(
            err("name = \"x\"\n[grid]\n\"surface.alpha\" = []\n"),
            "test.toml:3: block `main`, axis `surface.alpha`, value []: an axis needs at least one value"
        );
        assert_eq!(
            err("name = \"x\"\n[[block]]\nname = \"frac\"\n[block.grid]\n\"surface.alpha\" = [0.5, \"high\"]\n"),
            "test.toml:5: block `frac`, axis `surface.alpha`, value \"high\": expected a number, got \"high\""
        );
        assert_eq!(
            err(
                "name = \"x\"\n[[block]]\nname = \"frac\"\n[block.grid]\n\"surface.alpha\" = { linspace = [0.5, 1.0, 3] }\n"
            ),
            "test.toml:5: block `frac`, axis `surface.alpha`, value 1.0: run 2: surface.alpha = 1.0: expected a fractional order α with 0 ≤ α < 1"
        );
        assert_eq!(
            err("name = \"x\"\n[base]\n\"fault.loss\" = [0.5, 1.5]\n"),
            "test.toml:3: block `main`, axis `fault.loss`, value [0.5, 1.5]: run 0: fault.loss[1] = 1.5: expected a loss of effectiveness in [0, 1)"
        );
        assert_eq!(
            err("name = \"x\"\n[[zip]]\n\"reaching.k1\" = [1, 2]\n\"reaching.k2\" = [1, 2, 3]\n"),
            "test.toml:4: block `main`, axis `reaching.k2`, value [1, 2, 3]: the axes of a `zip` group need equal lengths: this one has 3, the first has 2"
        );
        assert_eq!(
            err(&format!("name = \"{}\"\n", "x".repeat(300))),
            "test.toml:1: `name` is the output folder: at most 100 characters, not 300"
        );
        assert_eq!(
            err("name = \"a b\"\n"),
            "test.toml:1: value \"a b\": `name` is the output folder: letters, digits, `-` and `_` only"
        );
        assert_eq!(
            err("name = \"x\"\n[grid]\n\"surface.alpha\" = 0.5\n"),
            "test.toml:3: block `main`, axis `surface.alpha`, value 0.5: an axis is a list of values or a table `{ linspace | logspace | range | values = [...] }`"
        );
        assert_eq!(
            err(
                "name = \"x\"\n[random]\ndesign = \"grid\"\nsamples = 3\n[random.axes]\n\"surface.alpha\" = { uniform = [0.1, 0.2] }\n"
            ),
            "test.toml:3: block `main`, value \"grid\": `design` is one of: random, lhs, sobol"
        );
    }

    #[test]
    fn a_parameter_set_in_two_places_is_refused() {
        assert_eq!(
            err("name = \"x\"\n[grid]\n\"surface.alpha\" = [0.1]\n[[zip]]\n\"surface.alpha\" = [0.2]\n"),
            "test.toml:5: block `main`, axis `surface.alpha`: `surface.alpha` is also set by `surface.alpha` in `grid` (line 3); set each parameter in one place"
        );
        assert_eq!(
            err("name = \"x\"\n[set]\n\"reaching.k1\" = 3\n[grid]\n\"reaching.k1[0]\" = [1, 2]\n"),
            "test.toml:5: block `main`, axis `reaching.k1[0]`: `reaching.k1[0]` is also set by `reaching.k1` in `set` (line 3); set each parameter in one place"
        );
        // Two different elements of one vector are distinct parameters.
        let s = parse("name = \"x\"\n[grid]\n\"reaching.k1[0]\" = [1, 2]\n\"reaching.k1[1]\" = [3, 4]\n").unwrap();
        assert_eq!(s.scenario(1).unwrap().reaching.k1, [1.0, 4.0]);
        // A block may override `[base]`.
        assert_eq!(
            parse("name = \"x\"\n[base]\n\"fault.onset\" = 3\n[grid]\n\"fault.onset\" = [5]\n")
                .unwrap()
                .scenario(0)
                .unwrap()
                .fault
                .onset,
            5.0
        );
    }

    const SALTELLI: &str = "name = \"s\"\n[grid]\ntrajectory = [\"circle\", \"eight\"]\n[sensitivity]\nmethod = \"saltelli\"\nsamples = 16\nsecond_order = SECOND\nseed = 2\n[sensitivity.axes]\n\"surface.alpha\" = { uniform = [0.2, 0.8] }\n\"surface.lambda\" = { log-uniform = [2, 20] }\n\"fault.loss\" = { uniform = [0.2, 0.8] }\n";

    #[test]
    fn saltelli_designs_expand_into_rows_with_roles() {
        for (second, per) in [("false", 5), ("true", 8)] {
            let s = parse(&SALTELLI.replace("SECOND", second)).unwrap();
            assert_eq!(s.len(), 2 * 16 * per, "crossed with the two trajectories");
            let BlockKind::Sensitivity(block) = &s.blocks[0].kind else { panic!("a sensitivity block") };
            assert_eq!(block.design.len(), 16 * per);
            // The design varies fastest: the same rows under each trajectory.
            assert_eq!(values(&s, "surface.alpha")[..16 * per], values(&s, "surface.alpha")[16 * per..]);
            assert_eq!(s.point(0).design, Some((Role::A, 0)));
            assert_eq!(s.point(1).design, Some((Role::AB(1), 0)));
            assert_eq!(s.point(per - 1).design, Some((Role::B, 0)));
            assert_eq!(s.point(per + 3).design, Some((Role::AB(3), 1)));
            if per == 8 {
                assert_eq!(s.point(6).design, Some((Role::BA(3), 0)));
            }
            // AB2 of sample 4 is A with λ from B.
            let (a, ab, b) =
                (s.scenario(4 * per).unwrap(), s.scenario(4 * per + 2).unwrap(), s.scenario(5 * per - 1).unwrap());
            assert_eq!(
                (ab.surface.alpha, ab.surface.lambda, ab.fault.loss),
                (a.surface.alpha, b.surface.lambda, a.fault.loss)
            );
            // λ is log-uniform on [2, 20]: ln(λ/2)/ln 10 is a Sobol' coordinate.
            let sobol = super::super::design::unit_points(DesignKind::Sobol, 16, 6, 2, usize::MAX).unwrap();
            let u = (b.surface.lambda[0] / 2.0).ln() / 10f64.ln();
            assert!((u - sobol[4 * 6 + 3 + 1]).abs() < 1e-12);
            assert!((a.surface.alpha - (0.2 + 0.6 * sobol[4 * 6])).abs() < 1e-12);
        }
        assert_eq!(
            parse(&SALTELLI.replace("SECOND", "false")).unwrap().scenario(0).unwrap().trajectory,
            wmr_model::Trajectory::Circle
        );
    }

    #[test]
    fn morris_designs_expand_into_trajectories() {
        let s = parse("name = \"m\"\n[[block]]\nname = \"mo\"\n[block.sensitivity]\nmethod = \"morris\"\ntrajectories = 6\nlevels = 4\n[block.sensitivity.axes]\n\"surface.alpha\" = { uniform = [0.2, 0.8] }\n\"fault.onset\" = { uniform = [1, 4] }\n").unwrap();
        assert_eq!(s.len(), 18);
        for t in 0..6 {
            assert_eq!(s.point(3 * t).design, Some((Role::Step(0), t as u32)));
            for k in 1..3 {
                let (p, q) = (s.scenario(3 * t + k - 1).unwrap(), s.scenario(3 * t + k).unwrap());
                let da = (q.surface.alpha - p.surface.alpha).abs();
                let dt = (q.fault.onset - p.fault.onset).abs();
                // Δ = 4 / 6 of each range, one factor at a time.
                assert!((da < 1e-12) != (dt < 1e-12), "exactly one factor changes");
                assert!(da < 1e-12 || (da - 0.4).abs() < 1e-12);
                assert!(dt < 1e-12 || (dt - 2.0).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn sensitivity_design_errors_name_the_line_key_and_expectation() {
        let text = |method: &str, rest: &str, axes: &str| {
            format!("name = \"x\"\n[sensitivity]\nmethod = \"{method}\"\n{rest}\n[sensitivity.axes]\n{axes}")
        };
        let alpha = "\"surface.alpha\" = { uniform = [0.2, 0.8] }\n";
        assert_eq!(
            err(&text("saltelli", "samples = 48", alpha)),
            "test.toml:4: block `main`, value 48: `samples` of a saltelli design is a power of two from 1 to 65536"
        );
        assert_eq!(
            err(&text("sobol", "samples = 64", alpha)),
            "test.toml:3: block `main`, value \"sobol\": sensitivity `method` is one of: saltelli, morris"
        );
        assert_eq!(
            err(&text("saltelli", "samples = 64", "")),
            "test.toml:3: block `main`: a sensitivity design needs at least one axis in its `axes` table"
        );
        assert_eq!(
            err(&text("saltelli", "", alpha)),
            "test.toml:3: block `main`: method `saltelli` needs `samples`, a power of two"
        );
        assert_eq!(
            err(&text("saltelli", "samples = 64\ntrajectories = 3", alpha)),
            "test.toml:5: block `main`: `trajectories` does not apply to method `saltelli`, which takes samples, second_order, seed"
        );
        assert_eq!(
            err(&text("morris", "trajectories = 4\nlevels = 5", alpha)),
            "test.toml:5: block `main`, value 5: `levels` of a morris design is an even number from 2 to 1000"
        );
        assert_eq!(
            err(&text("morris", "samples = 4", alpha)),
            "test.toml:4: block `main`: `samples` does not apply to method `morris`, which takes trajectories, levels, seed"
        );
        assert_eq!(
            err(&text("morris", "trajectories = 4", "preset = { choice = [\"ismc\", \"fosmc-sta\"] }\n")),
            "test.toml:6: block `main`, axis `preset`, value { choice = [\"ismc\", \"fosmc-sta\"] }: a sensitivity axis is `uniform` or `log-uniform` (a continuous factor)"
        );
        assert_eq!(
            err(&format!("{}[grid]\n\"surface.alpha\" = [0.3]\n", text("morris", "trajectories = 4", alpha))),
            "test.toml:6: block `main`, axis `surface.alpha`: `surface.alpha` is also set by `surface.alpha` in `grid` (line 8); set each parameter in one place"
        );
        assert_eq!(
            err(&format!(
                "{}[random]\ndesign = \"lhs\"\nsamples = 3\n[random.axes]\n\"fault.onset\" = {{ uniform = [1, 2] }}\n",
                text("morris", "trajectories = 4", alpha)
            )),
            "test.toml:3: block `main`: a block has either a `random` or a `sensitivity` design, not both"
        );
    }

    #[test]
    fn oversized_sweeps_are_refused_before_expansion() {
        let text = "name = \"big\"\n[grid]\n\"surface.alpha\" = { linspace = [0.1, 0.9, 100000] }\n\"surface.epsilon\" = { linspace = [0.1, 2.0, 100000] }\n\"kinematic.k1\" = { linspace = [1, 2, 100000] }\n";
        // 1e15 runs: refused instantly, without generating 3e5 values or validating anything.
        let e = Sweep::parse(Path::new("big.toml"), text, DEFAULT_MAX_RUNS).unwrap_err().to_string();
        assert_eq!(
            e,
            "big.toml: the sweep expands to 1000000000000000 runs, above the cap of 10000000; raise it with --max-runs if that is intended"
        );
        let small = "name = \"s\"\n[grid]\n\"surface.alpha\" = [0.1, 0.2, 0.3]\n";
        assert!(
            Sweep::parse(Path::new("s.toml"), small, 2).unwrap_err().to_string().contains("3 runs, above the cap of 2")
        );
        assert_eq!(Sweep::parse(Path::new("s.toml"), small, 3).unwrap().len(), 3);
    }
}
