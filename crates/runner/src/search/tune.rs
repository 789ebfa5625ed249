//! `wmr tune`: every controller gets the same tuning budget — a search over its own gains
//! within bounds, minimising an objective over a set of conditions, under constraints —
//! so that controllers are compared at their best, not at hand-picked gains; and, with
//! two objectives, each controller's Pareto front.
//!
//! # The problem
//!
//! A *gain set* is a point of a box over the gains of one controller: by default its
//! surface gain λ, and for a fractional surface its order α and power ε, with the gains
//! of its reaching law (K for the constant law, K and Q for the exponential one, K1 and
//! K2 for super-twisting) and, when asked, the kinematic gains k1, k2, k3. Positive gains
//! are searched on a logarithmic scale (they span decades), α and ε on a linear one.
//! Vector gains are written whole (the v and ω channels move together) unless a bound
//! names one element.
//!
//! A gain set is *evaluated* by running it under every condition of the file (for
//! example each reference trajectory, or each fault), one row per condition. Its
//! objective is the objective metric combined over the conditions — their mean, or
//! their worst (robust tuning) — and it is feasible when every run completed (`status ==
//! ok`) and every constraint (`chatter_right <= 5`, `tau_peak <= 10`, …) holds in every
//! condition.
//!
//! # The method
//!
//! Each controller is tuned `seeds` times independently by a [`wmr_optim::GlobalSearch`]
//! (CMA-ES with IPOP restarts, then a compass polish) of `budget` gain sets, with the
//! seeds `seed`, `seed + 1`, …; every controller gets the same budget and the same seeds.
//! Constraints follow **Deb's feasibility rules**: a feasible gain set beats an
//! infeasible one, two feasible ones compare by objective, two infeasible ones by their
//! total violation — the number of conditions whose run did not complete (each counting
//! 1,000) plus each constraint's relative excess `max(0, g − limit) / |limit|` summed
//! over the conditions. So a diverging gain set is steered away from without an
//! arbitrary penalty weight.
//!
//! With two objectives (`pareto = ["iae_x_post", "chatter_right"]` or `--pareto A,B`),
//! each controller's front is found by a [`wmr_optim::FrontSearch`]: an ε-constraint
//! sequence of `points` such searches sharing the budget, both objectives combined over
//! the conditions the same way, the constraints as above. The front is the
//! non-dominated set of every feasible gain set evaluated, which the analysis of the table
//! (`analysis::pareto`) recomputes from the rows.
//!
//! # Rows and resume
//!
//! As in `wmr worst`, the searches of all controllers and seeds are stepped together and
//! run indices handed out in ask order (one per condition of each gain set), so the
//! whole search is a function of its outcomes and resumes from the journal exactly. A
//! row's `block` is its controller, `generation` its seed number, `evaluation` the gain
//! set's number within that seed's search, `design_sample` its condition, and
//! `design_role` the phase (`global-R`, `polish`, or for a front `front-K/global-R`).

use std::path::Path;

use indexmap::IndexMap;
use wmr_controller::{Preset, ReachingKind, SurfaceKind};
use wmr_model::{METRICS, Named, closest, did_you_mean};
use wmr_optim::{Ask, FrontConfig, FrontSearch, GlobalSearch, Phase, SearchConfig, Told, Told2};
use wmr_scenario::params::{Kind, ParamRef, ParamValue};
use wmr_scenario::scenario::{Scenario, ScenarioError, parse_overrides};
use wmr_scenario::simulation::Status;
use wmr_scenario::sweep::check_name;
use wmr_scenario::sweep::spec::{error_line, error_message};
use wmr_store::manifest::{GainRecord, TuneRecord};

use crate::analysis::query::{Direction, direction, not_a_metric};
use crate::search::batch::{Asked, Outcome};

/// Gain sets per controller and seed, by default.
pub const DEFAULT_BUDGET: usize = 400;
/// Independent searches per controller, by default.
pub const DEFAULT_SEEDS: usize = 2;
/// Points aimed at on a front, by default.
pub const DEFAULT_POINTS: usize = 8;
/// The most gain sets of one search.
pub const MAX_BUDGET: usize = 100_000;
/// The most seeds per controller.
pub const MAX_SEEDS: usize = 64;
/// The most conditions.
pub const MAX_CONDITIONS: usize = 1_000;
/// The most runs of a whole tuning.
pub const MAX_RUNS: u64 = 10_000_000;
/// The violation a run that did not complete adds to its gain set.
pub const NOT_OK: f64 = 1_000.0;

/// Why a tuning cannot start: one line naming the file, key or flag and what was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct TuneError(pub String);

macro_rules! refuse {
    ($($arg:tt)*) => { return Err(TuneError(format!($($arg)*))) };
}

/// How a gain set's values over the conditions are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aggregate {
    /// Their mean.
    Mean,
    /// Their worst, by the metric's direction (robust tuning).
    Worst,
}

impl Aggregate {
    /// `mean` or `worst`.
    pub fn name(self) -> &'static str {
        match self {
            Aggregate::Mean => "mean",
            Aggregate::Worst => "worst",
        }
    }

    /// The combination of `values` (all present) for a metric of `direction`.
    pub fn combine(self, values: &[f64], direction: Direction) -> f64 {
        match self {
            Aggregate::Mean => values.iter().sum::<f64>() / values.len().max(1) as f64,
            Aggregate::Worst => match direction {
                Direction::Lower => values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                Direction::Higher => values.iter().copied().fold(f64::INFINITY, f64::min),
            },
        }
    }
}

/// An objective: a metric and its direction.
#[derive(Debug, Clone, PartialEq)]
pub struct Objective {
    /// The metric.
    pub metric: String,
    /// Its direction.
    pub direction: Direction,
}

impl Objective {
    fn parse(origin: &str, metric: &str) -> Result<Objective, TuneError> {
        match direction(metric) {
            Some(direction) => Ok(Objective { metric: metric.to_owned(), direction }),
            None => refuse!("{origin}: `{metric}`: not a metric{}", not_a_metric(metric)),
        }
    }

    /// The value to minimise for a combined value `v`.
    pub fn minimised(&self, v: f64) -> f64 {
        match self.direction {
            Direction::Lower => v,
            Direction::Higher => -v,
        }
    }
}

/// A constraint every condition's run must meet: `metric <= limit` or `metric >= limit`.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// The metric.
    pub metric: String,
    /// True for `<=`, false for `>=`.
    pub at_most: bool,
    /// The limit.
    pub limit: f64,
}

impl Constraint {
    /// Parses `metric <= limit`, `metric >= limit` (also `<`/`>`, read as the same), or
    /// `status == ok` (always required; accepted and ignored).
    pub fn parse(origin: &str, text: &str) -> Result<Option<Constraint>, TuneError> {
        let t = text.trim();
        if t.replace(' ', "") == "status==ok" {
            return Ok(None);
        }
        for (op, at_most) in [("<=", true), (">=", false), ("<", true), (">", false)] {
            if let Some((m, l)) = t.split_once(op) {
                if l.trim_start().starts_with(['<', '>', '=']) {
                    break;
                }
                let metric = m.trim();
                if direction(metric).is_none() {
                    refuse!("{origin}: constraint `{t}`: `{metric}` is not a metric{}", not_a_metric(metric));
                }
                let limit: f64 = match l.trim().parse() {
                    Ok(v) if f64::is_finite(v) => v,
                    _ => refuse!("{origin}: constraint `{t}`: expected a finite number after `{op}`"),
                };
                return Ok(Some(Constraint { metric: metric.to_owned(), at_most, limit }));
            }
        }
        refuse!("{origin}: constraint `{t}`: expected METRIC <= LIMIT, METRIC >= LIMIT or status == ok")
    }

    /// Its relative excess at value `v` (`None`: no value, an excess of 1).
    pub fn excess(&self, v: Option<f64>) -> f64 {
        let Some(v) = v else { return 1.0 };
        let over = if self.at_most { v - self.limit } else { self.limit - v };
        over.max(0.0) / self.limit.abs().max(1e-12)
    }

    /// As written.
    pub fn describe(&self) -> String {
        format!("{} {} {}", self.metric, if self.at_most { "<=" } else { ">=" }, self.limit)
    }
}

/// One condition every gain set is run under.
#[derive(Debug, Clone, PartialEq)]
pub struct Condition {
    /// Its overrides, as written (`trajectory=eight`), for the manifest and messages.
    pub text: Vec<String>,
    /// The same, typed.
    pub overrides: Vec<(ParamRef, ParamValue)>,
}

/// A gain of one controller and its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gain {
    /// The parameter.
    pub path: ParamRef,
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
    /// Searched on a logarithmic scale.
    pub log: bool,
}

impl Gain {
    /// The gain's value at unit coordinate `u`.
    pub fn at(&self, u: f64) -> f64 {
        let u = u.clamp(0.0, 1.0);
        if self.log {
            (self.low.ln() + u * (self.high.ln() - self.low.ln())).exp().clamp(self.low, self.high)
        } else {
            self.low + u * (self.high - self.low)
        }
    }
}

/// The default gains of `preset`, with their bounds (see the module documentation).
pub fn default_gains(preset: Preset, kinematic: bool) -> Vec<(&'static str, f64, f64, bool)> {
    let mut gains = vec![("surface.lambda", 0.5, 50.0, true)];
    if preset.surface == SurfaceKind::Fractional {
        gains.push(("surface.alpha", 0.05, 0.95, false));
        gains.push(("surface.epsilon", 0.5, 1.5, false));
    }
    match preset.reaching {
        ReachingKind::Constant => gains.push(("reaching.k", 0.5, 50.0, true)),
        ReachingKind::Exponential => {
            gains.push(("reaching.k", 0.5, 50.0, true));
            gains.push(("reaching.q", 0.5, 100.0, true));
        }
        ReachingKind::SuperTwisting => {
            gains.push(("reaching.k1", 0.5, 50.0, true));
            gains.push(("reaching.k2", 0.5, 100.0, true));
        }
    }
    if kinematic {
        gains.extend([
            ("kinematic.k1", 0.5, 30.0, true),
            ("kinematic.k2", 0.5, 30.0, true),
            ("kinematic.k3", 0.5, 30.0, true),
        ]);
    }
    gains
}

/// The flags of `wmr tune` that override its file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TuneFlags {
    /// `--preset` (empty: the file's).
    pub presets: Vec<String>,
    /// `--budget`.
    pub budget: Option<usize>,
    /// `--seeds`.
    pub seeds: Option<usize>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--pareto A,B`.
    pub pareto: Option<String>,
    /// `--points`.
    pub points: Option<usize>,
    /// `--set PATH=VALUE`, after the file's `[base]`.
    pub set: Vec<String>,
}

#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    presets: Option<Vec<String>>,
    objective: Option<String>,
    aggregate: Option<String>,
    #[serde(default)]
    constraints: Vec<String>,
    budget: Option<i64>,
    seeds: Option<i64>,
    seed: Option<i64>,
    #[serde(default)]
    kinematic: bool,
    pareto: Option<Vec<String>>,
    points: Option<i64>,
    #[serde(default, rename = "condition")]
    conditions: Vec<toml::Table>,
    #[serde(default)]
    bounds: IndexMap<String, toml::Value>,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    /// Read again by [`crate::search::worst::base_of`].
    #[serde(default, rename = "base")]
    _base: toml::Table,
    tune: Option<Section>,
}

/// A validated tuning problem.
#[derive(Debug, Clone)]
pub struct TuneSpec {
    /// Its name (the default output folder `results/<name>`).
    pub name: String,
    /// Its description.
    pub description: String,
    /// The file's text.
    pub text: String,
    /// What every run starts from: `[base]`, then `--set`.
    pub base: Scenario,
    /// The controllers, in order.
    pub presets: Vec<Preset>,
    /// The gains of each controller, in the order of `presets`.
    pub gains: Vec<Vec<Gain>>,
    /// The conditions.
    pub conditions: Vec<Condition>,
    /// The objective (the first of a Pareto pair).
    pub objective: Objective,
    /// The second objective of a Pareto front.
    pub second: Option<Objective>,
    /// How values over the conditions combine.
    pub aggregate: Aggregate,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// Gain sets per search.
    pub budget: usize,
    /// Searches per controller.
    pub seeds: usize,
    /// The first seed.
    pub seed: u64,
    /// Points aimed at on a front.
    pub points: usize,
}

fn count(what: &str, v: i64, max: usize) -> Result<usize, TuneError> {
    match usize::try_from(v) {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => refuse!("{what} = {v}: expected a whole number from 1 to {max}"),
    }
}

/// Flattens a TOML table into `PATH=VALUE` overrides (nested tables as dotted paths).
fn overrides_of(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let path = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
        match v {
            toml::Value::Table(t) => overrides_of(t, &path, out),
            toml::Value::String(s) => out.push(format!("{path}={s}")),
            other => out.push(format!("{path}={other}")),
        }
    }
}

impl TuneSpec {
    /// Reads the file at `path` and applies `flags`.
    pub fn load(path: &Path, flags: &TuneFlags) -> Result<TuneSpec, TuneError> {
        let kind = std::fs::metadata(path).map_err(|e| TuneError(format!("{}: cannot read: {e}", path.display())))?;
        if !kind.is_file() {
            refuse!("{}: not a regular file; expected a tuning file (TOML)", path.display());
        }
        let text =
            std::fs::read_to_string(path).map_err(|e| TuneError(format!("{}: cannot read: {e}", path.display())))?;
        Self::parse(path, &text, flags)
    }

    /// Parses a tuning file's `text` (`path` for messages) and applies `flags`.
    pub fn parse(path: &Path, text: &str, flags: &TuneFlags) -> Result<TuneSpec, TuneError> {
        let origin = path.display().to_string();
        let file: File = toml::from_str(text).map_err(|e| {
            let line = error_line(text, &e).map_or(String::new(), |l| format!(":{l}"));
            TuneError(format!("{origin}{line}: {}", error_message(&e)))
        })?;
        if let Err(message) = check_name(&file.name) {
            refuse!("{origin}: name = {:?}: {message}", file.name);
        }
        let Some(s) = &file.tune else {
            refuse!(
                "{origin}: no [tune] table; expected one (presets, objective, constraints, budget, …; see docs/tune.md)"
            );
        };

        let names: Vec<String> = if !flags.presets.is_empty() {
            flags.presets.clone()
        } else {
            s.presets.clone().unwrap_or_else(|| vec!["ismc-era".into(), "ismc-sta".into(), "fosmc-sta".into()])
        };
        if names.is_empty() {
            refuse!("{origin}: [tune] presets = []: expected at least one controller");
        }
        let mut presets = Vec::new();
        for n in &names {
            let Some(p) = Preset::from_name(n) else {
                let names = Preset::names();
                let near = did_you_mean(closest(n, names.iter().map(String::as_str)));
                refuse!("{origin}: preset `{n}`: expected one of {}{near}", names.join(", "));
            };
            if presets.contains(&p) {
                refuse!("{origin}: preset `{n}` is listed twice");
            }
            presets.push(p);
        }

        let (objective, second) = match flags.pareto.clone().or_else(|| s.pareto.as_ref().map(|p| p.join(","))) {
            Some(pair) => {
                let parts: Vec<&str> = pair.split(',').map(str::trim).collect();
                let [a, b] = parts.as_slice() else {
                    refuse!("{origin}: pareto `{pair}`: expected two metrics, METRIC_A,METRIC_B");
                };
                if a == b {
                    refuse!("{origin}: pareto `{pair}`: expected two different metrics");
                }
                (Objective::parse(&origin, a)?, Some(Objective::parse(&origin, b)?))
            }
            None => (Objective::parse(&origin, s.objective.as_deref().unwrap_or("iae_x_post"))?, None),
        };
        let aggregate = match s.aggregate.as_deref().unwrap_or("mean") {
            "mean" => Aggregate::Mean,
            "worst" => Aggregate::Worst,
            other => refuse!("{origin}: [tune] aggregate = {other:?}: expected \"mean\" or \"worst\""),
        };
        let mut constraints = Vec::new();
        for c in &s.constraints {
            if let Some(c) = Constraint::parse(&format!("{origin}: [tune] constraints"), c)? {
                constraints.push(c);
            }
        }

        let mut conditions = Vec::new();
        for (k, table) in s.conditions.iter().enumerate() {
            let mut text = Vec::new();
            overrides_of(table, "", &mut text);
            let overrides = parse_overrides(&text)
                .map_err(|e| TuneError(format!("{origin}: [[tune.condition]] {}: {e}", k + 1)))?;
            if overrides.iter().any(|(p, _)| p.path() == "preset") {
                refuse!("{origin}: [[tune.condition]] {}: a condition may not set the preset", k + 1);
            }
            conditions.push(Condition { text, overrides });
        }
        if conditions.is_empty() {
            conditions.push(Condition { text: Vec::new(), overrides: Vec::new() });
        }
        if conditions.len() > MAX_CONDITIONS {
            refuse!("{origin}: {} conditions, more than {MAX_CONDITIONS}", conditions.len());
        }

        let budget = match flags.budget {
            Some(b) => count("--budget", i64::try_from(b).unwrap_or(i64::MAX), MAX_BUDGET)?,
            None => s
                .budget
                .map(|b| count(&format!("{origin}: [tune] budget"), b, MAX_BUDGET))
                .transpose()?
                .unwrap_or(DEFAULT_BUDGET),
        };
        let seeds = match flags.seeds {
            Some(v) => count("--seeds", i64::try_from(v).unwrap_or(i64::MAX), MAX_SEEDS)?,
            None => s
                .seeds
                .map(|v| count(&format!("{origin}: [tune] seeds"), v, MAX_SEEDS))
                .transpose()?
                .unwrap_or(DEFAULT_SEEDS),
        };
        let seed = match flags.seed {
            Some(v) => v,
            None => match s.seed {
                Some(v) => u64::try_from(v)
                    .map_err(|_| TuneError(format!("{origin}: [tune] seed = {v}: expected a whole number ≥ 0")))?,
                None => 0,
            },
        };
        let points = match flags.points {
            Some(v) => count("--points", i64::try_from(v).unwrap_or(i64::MAX), budget)?,
            None => s
                .points
                .map(|v| count(&format!("{origin}: [tune] points"), v, budget))
                .transpose()?
                .unwrap_or(DEFAULT_POINTS),
        };
        if second.is_none() && (flags.points.is_some() || s.points.is_some()) {
            refuse!("{origin}: points: a number of front points needs a Pareto pair (pareto = [A, B] or --pareto A,B)");
        }
        if second.is_some() && points < 2 {
            refuse!("{origin}: a Pareto front needs at least 2 points, not {points}");
        }
        if second.is_some() && budget < points {
            refuse!("{origin}: budget {budget} is less than the {points} front points it is shared by");
        }
        let runs = (presets.len() as u64)
            .saturating_mul(seeds as u64)
            .saturating_mul(budget as u64)
            .saturating_mul(conditions.len() as u64);
        if runs > MAX_RUNS {
            refuse!(
                "{origin}: {} controllers × {seeds} seeds × budget {budget} × {} conditions = {runs} runs, more than {MAX_RUNS}",
                presets.len(),
                conditions.len()
            );
        }

        // Bounds: the defaults of each controller, replaced where the file names a path.
        let mut custom: Vec<(ParamRef, f64, f64, Option<bool>)> = Vec::new();
        for (p, v) in &s.bounds {
            let param = ParamRef::parse(p).map_err(|e| TuneError(format!("{origin}: [tune.bounds] `{p}`: {e}")))?;
            if !matches!(param.parameter().kind, Kind::Real | Kind::OptionalReal | Kind::Vector(_)) {
                refuse!("{origin}: [tune.bounds] `{p}`: a bound needs a numeric parameter");
            }
            let number = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
            let (low, high, log) = match v {
                toml::Value::Array(a) if a.len() == 2 => match (number(&a[0]), number(&a[1])) {
                    (Some(l), Some(h)) => (l, h, None),
                    _ => refuse!("{origin}: [tune.bounds] `{p}`: expected [low, high], got {v}"),
                },
                toml::Value::Table(t) => {
                    if let Some(k) = t.keys().find(|k| !["low", "high", "log"].contains(&k.as_str())) {
                        refuse!("{origin}: [tune.bounds] `{p}`: unknown key `{k}` (expected low, high and log)");
                    }
                    if let Some(v) = t.get("log").filter(|v| v.as_bool().is_none()) {
                        refuse!("{origin}: [tune.bounds] `{p}`: log = {v}: expected true or false");
                    }
                    let (Some(l), Some(h)) = (t.get("low").and_then(number), t.get("high").and_then(number)) else {
                        refuse!("{origin}: [tune.bounds] `{p}`: expected {{ low = …, high = …, log = true|false }}");
                    };
                    (l, h, t.get("log").and_then(toml::Value::as_bool))
                }
                _ => refuse!("{origin}: [tune.bounds] `{p}`: expected [low, high] or {{ low, high, log }}"),
            };
            if !(low.is_finite() && high.is_finite() && low < high) {
                refuse!("{origin}: [tune.bounds] `{p}`: expected finite bounds with low < high, got [{low}, {high}]");
            }
            if log == Some(true) && low <= 0.0 {
                refuse!("{origin}: [tune.bounds] `{p}`: a logarithmic scale needs a positive lower bound, got {low}");
            }
            custom.push((param, low, high, log));
        }
        let mut gains = Vec::new();
        for &preset in &presets {
            let mut g: Vec<Gain> = Vec::new();
            for (path, low, high, log) in default_gains(preset, s.kinematic) {
                let param = ParamRef::parse(path).expect("the default gains are parameters");
                // A bound on the whole path or on one of its elements replaces the default.
                if custom.iter().any(|(c, ..)| c.overlaps(&param)) {
                    continue;
                }
                g.push(Gain { path: param, low, high, log });
            }
            for &(param, low, high, log) in &custom {
                let applies = default_gains(preset, true)
                    .iter()
                    .any(|(p, ..)| ParamRef::parse(p).is_ok_and(|d| d.overlaps(&param)))
                    || !param.path().starts_with("surface.") && !param.path().starts_with("reaching.");
                if applies {
                    g.push(Gain { path: param, low, high, log: log.unwrap_or(low > 0.0 && high / low >= 10.0) });
                }
            }
            for (i, a) in g.iter().enumerate() {
                if let Some(b) = g[..i].iter().find(|b| b.path.overlaps(&a.path)) {
                    refuse!("{origin}: gains `{}` and `{}` of {preset} overlap", b.path.path(), a.path.path());
                }
            }
            gains.push(g);
        }

        let base =
            crate::search::worst::base_of(text, &flags.set).map_err(|e| TuneError(format!("{origin}: {}", e.0)))?;
        let spec = TuneSpec {
            name: file.name.clone(),
            description: file.description.clone(),
            text: text.to_owned(),
            base,
            presets,
            gains,
            conditions,
            objective,
            second,
            aggregate,
            constraints,
            budget,
            seeds,
            seed,
            points,
        };
        spec.check(&origin)?;
        Ok(spec)
    }

    /// Refuses a box some corner of which a controller cannot run under some condition.
    fn check(&self, origin: &str) -> Result<(), TuneError> {
        for (p, &preset) in self.presets.iter().enumerate() {
            // The corners, and the centre: a bound on a parameter that takes only whole
            // numbers (a delay, a seed) passes at its corners and fails between them.
            for corner in [0.0, 1.0, 0.5] {
                let u = vec![corner; self.gains[p].len()];
                for c in 0..self.conditions.len() {
                    if let Err(e) = self.scenario(p, &u, c) {
                        let which = match corner {
                            0.0 => "lower corner",
                            1.0 => "upper corner",
                            _ => "centre",
                        };
                        refuse!(
                            "{origin}: the gains' {which} is not a valid scenario for {preset} under condition {}: {e}",
                            c + 1
                        );
                    }
                }
            }
        }
        Ok(())
    }

    /// The scenario of controller number `p` with the gains at unit point `u` under
    /// condition `c`.
    pub fn scenario(&self, p: usize, u: &[f64], c: usize) -> Result<Scenario, ScenarioError> {
        let mut overrides = self.conditions[c].overrides.clone();
        overrides.extend(parse_overrides(&[format!("preset={}", self.presets[p].name())]).expect("preset names parse"));
        overrides.extend(self.gains[p].iter().zip(u).map(|(g, &ui)| (g.path, ParamValue::Real(g.at(ui)))));
        self.base.with(&overrides)
    }

    /// Runs of the whole tuning at most.
    pub fn runs(&self) -> u64 {
        (self.presets.len() * self.seeds * self.budget * self.conditions.len()) as u64
    }

    /// The metrics every run's outcome must carry: the objectives, then the constraints'.
    pub fn metrics(&self) -> Vec<String> {
        let mut m = vec![self.objective.metric.clone()];
        if let Some(s) = &self.second {
            m.push(s.metric.clone());
        }
        for c in &self.constraints {
            if !m.contains(&c.metric) {
                m.push(c.metric.clone());
            }
        }
        m
    }

    /// Every parameter a row of this tuning may vary: the gains of every controller.
    pub fn parameters(&self) -> Vec<ParamRef> {
        let mut out: Vec<ParamRef> = Vec::new();
        for g in self.gains.iter().flatten() {
            if !out.contains(&g.path) {
                out.push(g.path);
            }
        }
        out
    }

    /// The manifest's record of the problem.
    pub fn record(&self) -> TuneRecord {
        TuneRecord {
            presets: self.presets.iter().map(|p| p.name().into_owned()).collect(),
            objective: self.objective.metric.clone(),
            aggregate: self.aggregate.name().to_owned(),
            constraints: self.constraints.iter().map(Constraint::describe).collect(),
            conditions: self
                .conditions
                .iter()
                .map(|c| if c.text.is_empty() { "base".to_owned() } else { c.text.join(" ") })
                .collect(),
            pareto: self.second.as_ref().map(|s| [self.objective.metric.clone(), s.metric.clone()]),
            points: if self.second.is_some() { self.points } else { 0 },
            budget: self.budget,
            seeds: self.seeds,
            seed: self.seed,
            gains: self
                .presets
                .iter()
                .zip(&self.gains)
                .flat_map(|(p, gs)| {
                    gs.iter().map(move |g| GainRecord {
                        preset: p.name().into_owned(),
                        path: g.path.path(),
                        low: g.low,
                        high: g.high,
                        log: g.log,
                    })
                })
                .collect(),
        }
    }

    /// What a gain set's outcomes under every condition (in condition order) amount to,
    /// for the optimiser: its combined objectives and its total violation.
    pub fn judge(&self, outcomes: &[&Outcome]) -> Judged {
        let metrics = self.metrics();
        let position = |m: &str| metrics.iter().position(|x| x == m).expect("a metric of the problem");
        let mut violation = 0.0;
        let mut all_ok = true;
        for o in outcomes {
            if o.status != Status::Ok {
                violation += NOT_OK;
                all_ok = false;
                continue;
            }
            for c in &self.constraints {
                violation += c.excess(o.values[position(&c.metric)]);
            }
        }
        let combined = |objective: &Objective, k: usize| -> Option<f64> {
            if !all_ok {
                return None;
            }
            let values: Option<Vec<f64>> = outcomes.iter().map(|o| o.values[k]).collect();
            values.map(|v| self.aggregate.combine(&v, objective.direction))
        };
        let first = combined(&self.objective, 0);
        let second = self.second.as_ref().and_then(|s| combined(s, 1));
        Judged { first, second, violation, all_ok }
    }
}

/// A gain set's outcomes, judged.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Judged {
    /// The first objective combined over the conditions (`None` unless every run
    /// completed with a value).
    pub first: Option<f64>,
    /// The second objective, for a front.
    pub second: Option<f64>,
    /// The total violation (0: feasible).
    pub violation: f64,
    /// Whether every condition's run completed.
    pub all_ok: bool,
}

impl Judged {
    /// The optimiser's view, for a single objective.
    fn told(&self, spec: &TuneSpec) -> Told {
        match self.first {
            Some(v) => Told::new(spec.objective.minimised(v), self.violation),
            // Runs that did not complete: infeasible by their count, ranked by it.
            None if !self.all_ok => Told::new(0.0, self.violation),
            None => Told::FAILED,
        }
    }

    /// The optimiser's view, for a front.
    fn told2(&self, spec: &TuneSpec) -> Told2 {
        let second = spec.second.as_ref().expect("a front has two objectives");
        match (self.first, self.second) {
            (Some(a), Some(b)) => Told2::new(spec.objective.minimised(a), second.minimised(b), self.violation),
            _ if !self.all_ok => Told2::new(0.0, 0.0, self.violation),
            _ => Told2::new(f64::NAN, f64::NAN, f64::INFINITY),
        }
    }
}

/// One search (a controller and a seed): a single-objective search or a front.
enum Searcher {
    Single(GlobalSearch, Vec<Told>),
    Front(FrontSearch, Vec<Told2>),
}

impl Searcher {
    fn told_len(&self) -> usize {
        match self {
            Searcher::Single(_, t) => t.len(),
            Searcher::Front(_, t) => t.len(),
        }
    }
}

/// A gain set evaluated, as the result reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluated {
    /// Its number within its search.
    pub evaluation: usize,
    /// The first run index of its rows (one per condition).
    pub first_index: u64,
    /// The gains, as values.
    pub gains: Vec<f64>,
    /// How it was judged.
    pub judged: Judged,
}

/// One seed's search of one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedTuning {
    /// The seed.
    pub seed: u64,
    /// The best feasible gain set found (Deb's order: least violation first, then the
    /// objective), `None` when nothing was evaluated.
    pub best: Option<Evaluated>,
    /// Gain sets it evaluated.
    pub evaluations: usize,
    /// Every gain set it evaluated (for fronts).
    pub all: Vec<Evaluated>,
}

/// The answer for one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerTuning {
    /// The controller.
    pub preset: Preset,
    /// The gains searched.
    pub gains: Vec<Gain>,
    /// The best over all seeds.
    pub best: Option<Evaluated>,
    /// Each seed's search.
    pub seeds: Vec<SeedTuning>,
}

/// What the tuning found.
#[derive(Debug, Clone, PartialEq)]
pub struct TuneResult {
    /// One entry per controller, in the spec's order.
    pub controllers: Vec<ControllerTuning>,
}

struct SeedState {
    preset: usize,
    seed_number: usize,
    searcher: Searcher,
    done: bool,
    evaluated: Vec<Evaluated>,
}

/// The searches of every controller and seed, stepped together (see the module
/// documentation).
pub struct TuneSearch<'a> {
    spec: &'a TuneSpec,
    states: Vec<SeedState>,
    next_index: u64,
    /// The gain sets asked last: (state, points).
    pending: Vec<(usize, Vec<Vec<f64>>, usize)>,
}

/// Deb's order on judged gain sets: `a` is better than `b`.
fn better(a: &Judged, b: &Judged, spec: &TuneSpec) -> bool {
    let (fa, fb) = (a.violation <= 0.0 && a.first.is_some(), b.violation <= 0.0 && b.first.is_some());
    match (fa, fb) {
        (true, false) => true,
        (false, true) => false,
        (true, true) => {
            spec.objective.minimised(a.first.unwrap_or(0.0)) < spec.objective.minimised(b.first.unwrap_or(0.0))
        }
        (false, false) => a.violation < b.violation,
    }
}

impl<'a> TuneSearch<'a> {
    /// The searches of `spec`, none started.
    pub fn new(spec: &'a TuneSpec) -> Result<Self, TuneError> {
        let mut states = Vec::new();
        for (p, gains) in spec.gains.iter().enumerate() {
            for s in 0..spec.seeds {
                let seed = spec.seed.wrapping_add(s as u64);
                if spec.second.is_none() {
                    let config = SearchConfig::new(gains.len(), spec.budget, seed);
                    let search = GlobalSearch::new(config).map_err(|e| TuneError(format!("the optimiser: {e}")))?;
                    states.push(SeedState {
                        preset: p,
                        seed_number: s,
                        searcher: Searcher::Single(search, Vec::new()),
                        done: false,
                        evaluated: Vec::new(),
                    });
                } else {
                    let front = FrontConfig::new(gains.len(), spec.budget, seed, spec.points);
                    let search = FrontSearch::new(front).map_err(|e| TuneError(format!("the optimiser: {e}")))?;
                    states.push(SeedState {
                        preset: p,
                        seed_number: s,
                        searcher: Searcher::Front(search, Vec::new()),
                        done: false,
                        evaluated: Vec::new(),
                    });
                }
            }
        }
        Ok(Self { spec, states, next_index: 0, pending: Vec::new() })
    }

    /// The next step: every condition's run of the gain sets every unfinished search asks
    /// for; `None` when every search is done.
    pub fn ask(&mut self) -> Result<Option<Vec<Asked>>, TuneError> {
        let spec = self.spec;
        let mut asked = Vec::new();
        self.pending.clear();
        for (j, st) in self.states.iter_mut().enumerate() {
            if st.done {
                continue;
            }
            let batch = match &st.searcher {
                Searcher::Single(search, told) => match search.ask(told) {
                    Ok(Ask::Evaluate(b)) => Some((b, None)),
                    Ok(Ask::Done(_)) => None,
                    Err(e) => refuse!("the optimiser: {e}"),
                },
                Searcher::Front(search, told) => match search.ask(told) {
                    Ok(Ask::Evaluate(b)) => {
                        let k = b.search;
                        Some((b, Some(k)))
                    }
                    Ok(Ask::Done(_)) => None,
                    Err(e) => refuse!("the optimiser: {e}"),
                },
            };
            let Some((batch, front)) = batch else {
                st.done = true;
                continue;
            };
            let phase = match batch.phase {
                Phase::Global { run } => format!("global-{run}"),
                Phase::Polish => "polish".to_owned(),
            };
            let role = match front {
                Some(k) => format!("front-{k}/{phase}"),
                None => phase,
            };
            let preset = spec.presets[st.preset];
            for (k, u) in batch.points.iter().enumerate() {
                let evaluation = batch.first + k;
                for c in 0..spec.conditions.len() {
                    asked.push(Asked {
                        index: self.next_index,
                        scenario: spec.scenario(st.preset, u, c),
                        block: preset.name().into_owned(),
                        generation: Some(st.seed_number as u32),
                        evaluation: Some(evaluation as u32),
                        sample: Some(c as u32),
                        role: Some(role.clone()),
                    });
                    self.next_index += 1;
                }
            }
            self.pending.push((j, batch.points, batch.first));
        }
        Ok(if asked.is_empty() { None } else { Some(asked) })
    }

    /// Tells the searches the outcomes of the runs of the last [`ask`](Self::ask).
    pub fn tell(&mut self, asked: &[Asked], outcomes: &[Outcome]) {
        let spec = self.spec;
        let c = spec.conditions.len();
        let mut k = 0;
        for (j, points, first) in std::mem::take(&mut self.pending) {
            let st = &mut self.states[j];
            for (e, u) in points.iter().enumerate() {
                let runs: Vec<&Outcome> = outcomes[k..k + c].iter().collect();
                let judged = spec.judge(&runs);
                match &mut st.searcher {
                    Searcher::Single(_, told) => told.push(judged.told(spec)),
                    Searcher::Front(_, told) => told.push(judged.told2(spec)),
                }
                st.evaluated.push(Evaluated {
                    evaluation: first + e,
                    first_index: asked[k].index,
                    gains: spec.gains[st.preset].iter().zip(u).map(|(g, &x)| g.at(x)).collect(),
                    judged,
                });
                k += c;
            }
        }
    }

    /// Run indices handed out so far: the table's rows are `0..handed_out()`.
    pub fn handed_out(&self) -> u64 {
        self.next_index
    }

    /// Gain sets evaluated so far.
    pub fn evaluations(&self) -> usize {
        self.states.iter().map(|s| s.searcher.told_len()).sum()
    }

    /// What the searches found so far.
    pub fn result(&self) -> TuneResult {
        let spec = self.spec;
        let controllers = spec
            .presets
            .iter()
            .enumerate()
            .map(|(p, &preset)| {
                let seeds: Vec<SeedTuning> = self
                    .states
                    .iter()
                    .filter(|s| s.preset == p)
                    .map(|s| SeedTuning {
                        seed: spec.seed.wrapping_add(s.seed_number as u64),
                        best: s
                            .evaluated
                            .iter()
                            .fold(None, |b: Option<&Evaluated>, e| match b {
                                Some(b) if !better(&e.judged, &b.judged, spec) => Some(b),
                                _ => Some(e),
                            })
                            .cloned(),
                        evaluations: s.evaluated.len(),
                        all: s.evaluated.clone(),
                    })
                    .collect();
                let best = seeds
                    .iter()
                    .filter_map(|s| s.best.as_ref())
                    .fold(None, |b: Option<&Evaluated>, e| match b {
                        Some(b) if !better(&e.judged, &b.judged, spec) => Some(b),
                        _ => Some(e),
                    })
                    .cloned();
                ControllerTuning { preset, gains: spec.gains[p].clone(), best, seeds }
            })
            .collect();
        TuneResult { controllers }
    }
}

/// A metric's position in [`METRICS`], for the problem's metric names.
pub fn metric_positions(names: &[String]) -> Vec<usize> {
    names.iter().map(|m| METRICS.iter().position(|d| d.name == m).expect("checked metric names")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(text: &str, flags: &TuneFlags) -> String {
        TuneSpec::parse(Path::new("t.toml"), text, flags).unwrap_err().0
    }

    #[test]
    fn bad_files_are_refused_in_one_line() {
        let f = TuneFlags::default();
        assert!(refused("name = \"../t\"\n", &f).contains("letters, digits"));
        assert!(refused("name = \"t\"\n[tune]\npresets = []\n", &f).contains("at least one"));
        assert!(
            refused("name = \"t\"\n[tune]\nobjective = \"ise_z\"\n", &f)
                .contains("`ise_z`: not a metric; did you mean `ise_x`? (expected one of: ise_x, ")
        );
        assert!(
            refused("name = \"t\"\n[tune]\nconstraints = [\"chatter_rigth <= 5\"]\n", &f)
                .contains("`chatter_rigth` is not a metric; did you mean `chatter_right`? (expected one of: ")
        );
        assert!(refused("name = \"t\"\n[tune]\naggregate = \"median\"\n", &f).contains("\"mean\" or \"worst\""));
        assert!(
            refused("name = \"t\"\n[tune]\nconstraints = [\"chatter_right <> 5\"]\n", &f).contains("expected METRIC")
        );
        assert!(refused("name = \"t\"\n[tune]\nconstraints = [\"chatter_right <= nan\"]\n", &f).contains("finite"));
        assert!(refused("name = \"t\"\n[tune]\nbudget = 0\n", &f).contains("from 1 to"));
        assert!(refused("name = \"t\"\n[tune]\npareto = [\"ise_x\"]\n", &f).contains("two metrics"));
        assert!(refused("name = \"t\"\n[tune]\npareto = [\"ise_x\", \"ise_x\"]\n", &f).contains("different"));
        assert!(
            refused("name = \"t\"\n[[tune.condition]]\npreset = \"ismc\"\n", &f).contains("may not set the preset")
        );
        assert!(refused("name = \"t\"\n[tune.bounds]\n\"surface.alpha\" = [0.5, 0.1]\n", &f).contains("low < high"));
        assert!(refused("name = \"t\"\n[tune.bounds]\ntrajectory = [0, 1]\n", &f).contains("numeric"));
        assert!(refused("name = \"t\"\n[tune.bounds]\n\"surface.alpha\" = [0.5, 1.5]\n", &f).contains("corner"));
        let big = TuneFlags { budget: Some(100_000), seeds: Some(64), ..TuneFlags::default() };
        assert!(refused("name = \"t\"\n[[tune.condition]]\ntrajectory = \"circle\"\n[[tune.condition]]\ntrajectory = \"eight\"\n", &big).contains("more than"));
    }

    #[test]
    fn gains_follow_the_preset_and_the_bounds_replace_the_defaults() {
        let text = "name = \"t\"\n[tune]\npresets = [\"ismc-era\", \"fosmc-sta\"]\n[tune.bounds]\n\"reaching.k1\" = [2, 20]\n\"surface.alpha\" = { low = 0.3, high = 0.7 }\n";
        let spec = TuneSpec::parse(Path::new("t.toml"), text, &TuneFlags::default()).unwrap();
        let paths = |p: usize| spec.gains[p].iter().map(|g| g.path.path()).collect::<Vec<_>>();
        assert_eq!(paths(0), ["surface.lambda", "reaching.k", "reaching.q"]);
        assert_eq!(paths(1), ["surface.lambda", "surface.epsilon", "reaching.k2", "reaching.k1", "surface.alpha"]);
        // A bound spanning a decade or more is searched on a logarithmic scale unless the
        // file says otherwise; a narrower one on a linear scale.
        let k1 = spec.gains[1].iter().find(|g| g.path.path() == "reaching.k1").unwrap();
        assert!(k1.log && (k1.at(0.5) - 40f64.sqrt()).abs() < 1e-12, "{k1:?}");
        let alpha = spec.gains[1].iter().find(|g| g.path.path() == "surface.alpha").unwrap();
        assert!(!alpha.log && (alpha.at(0.25) - 0.4).abs() < 1e-12, "{alpha:?}");
        let lambda = spec.gains[0][0];
        assert!(lambda.log && (lambda.at(0.5) - 5.0).abs() < 1e-9, "the geometric middle of [0.5, 50]");
        // One condition by default; a condition with its own overrides.
        assert_eq!(spec.conditions.len(), 1);
    }

    #[test]
    fn judging_combines_conditions_and_counts_violations() {
        let text = "name = \"t\"\n[tune]\nobjective = \"iae_x\"\naggregate = \"worst\"\nconstraints = [\"chatter_right <= 5\", \"status == ok\"]\n[[tune.condition]]\ntrajectory = \"circle\"\n[[tune.condition]]\ntrajectory = \"eight\"\n";
        let spec = TuneSpec::parse(Path::new("t.toml"), text, &TuneFlags::default()).unwrap();
        assert_eq!(spec.metrics(), ["iae_x", "chatter_right"]);
        let o = |status, a: f64, c: f64| Outcome { status, values: vec![Some(a), Some(c)], diverged_at: None };
        let (a, b) = (o(Status::Ok, 1.0, 4.0), o(Status::Ok, 3.0, 6.0));
        let j = spec.judge(&[&a, &b]);
        assert_eq!((j.first, j.violation), (Some(3.0), 0.2), "the worst of 1 and 3; (6 − 5)/5 over");
        let d = o(Status::Diverged, 0.0, 0.0);
        let j = spec.judge(&[&a, &d]);
        assert_eq!((j.first, j.violation, j.all_ok), (None, NOT_OK, false));
        assert!(better(&spec.judge(&[&a, &a]), &spec.judge(&[&a, &b]), &spec));
        assert!(better(&spec.judge(&[&a, &b]), &spec.judge(&[&a, &d]), &spec), "feasible or less violated first");
    }
}
