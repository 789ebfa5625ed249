//! `wmr worst`: for each controller, the admissible fault (or any bounded parameters) that
//! makes a metric worst — a global search in a box, from several seeds.
//!
//! # Method
//!
//! The bounded parameters span a box; the search works in its unit cube (coordinate `u`
//! maps to `low + u (high − low)`, so every evaluated scenario is admissible). Each
//! controller is searched `seeds` times independently, with the seeds `seed`,
//! `seed + 1`, …, each search of `budget` evaluations in three stages:
//!
//! 1. the box's `2^d` corners (when they take at most an eighth of the budget; see
//!    [`corners`]), since worst cases sit on bounds — at the largest loss and bias;
//! 2. a [`wmr_optim::GlobalSearch`] started from the worst corner, over
//!    [`GLOBAL_SHARE`] of the budget with the corners: CMA-ES with IPOP restarts, then a
//!    compass polish (see that crate). Its cube reaches [`FACE_MARGIN`] past every face
//!    and is clamped onto the box, so its samples land on the faces with a positive
//!    probability (CMA-ES's reflected samples never reach a face exactly);
//! 3. local sampling for the rest: batches of [`LOCAL_BATCH`] points around the worst
//!    point told before the batch, each coordinate moved by a normal step of a scale drawn
//!    per point log-uniformly in [`LOCAL_SCALES`] and clamped into the cube.
//!
//! The third stage is owed to the landscape. The post-fault ISE of these sliding-mode
//! controllers is rough at every scale down to 1e-8 of the box: around ISMC+ERA's worst
//! found at 114, 200 points at a standard deviation of 1e-8 ranged up to 181, at 1e-6 up to
//! 120 (others, such as ISMC+STA's worst on the face ρ = 0.9, are smooth below 1e-5). So
//! the worst is first a matter of the right region, then of many samples near its worst
//! points at every scale; a polish that halves its step reaches its tolerance and gives
//! up that budget. Measured on `sweeps/worst.toml` against an independent
//! differential-evolution search (docs/worst.md).
//!
//! A run's value is its metric, made worse the way the metric's direction says (the
//! maximum of a lower-is-better metric). A run that diverges, or completes without a
//! value of the metric (a recovery that never comes), is the worst possible: it ranks
//! above every finite value. A run that fails or times out is a failed evaluation, which
//! the optimiser ranks below everything (it is a fault of the tool, not of the
//! controller).
//!
//! # What the answer is
//!
//! The worst case found is a **lower bound** on the true worst case: nothing proves that
//! the box holds no worse point. [`WorstResult`] gives, per controller, the worst found
//! over all seeds and each seed's own worst, so the spread across seeds shows how far the
//! searches agree; the evaluation at which each seed first reached its worst tells
//! whether the budget was enough.
//!
//! # Run indices and resume
//!
//! The searches are stepped together: each step asks every unfinished search (in the
//! order controller, then seed) for its next points, and run indices are handed out in
//! that order, `0, 1, 2, …`. Each search is a deterministic function of the values it was
//! told, so the whole sequence of steps is a function of the outcomes: a resumed search
//! asks for the same points under the same indices and takes the finished ones from the
//! journal (`search::batch`). A row's `block` is its controller, `generation` its seed
//! number, `evaluation` its number within that seed's search, `design_role` the stage
//! (`corner`, `global-R` for CMA-ES run R, `polish`, `local`).

use std::path::Path;

use indexmap::IndexMap;
use wmr_controller::Preset;
use wmr_model::{METRICS, Named, closest, did_you_mean};
use wmr_optim::{Ask, GlobalSearch, Phase, SearchConfig, Told};
use wmr_scenario::params::{Kind, ParamRef, ParamValue};
use wmr_scenario::scenario::{Scenario, ScenarioError, parse_overrides};
use wmr_scenario::simulation::Status;
use wmr_scenario::sweep::check_name;
use wmr_scenario::sweep::spec::{error_line, error_message};
use wmr_store::manifest::{BoundRecord, WorstRecord};

use crate::analysis::query::{Direction, direction, not_a_metric};
use crate::search::batch::{Asked, Outcome};

/// The default box: every fault parameter over a range the model admits.
pub const DEFAULT_BOUNDS: [(&str, f64, f64); 5] = [
    ("fault.loss", 0.0, 0.9),
    ("fault.bias", 0.0, 4.0),
    ("fault.frequency", 0.05, 2.0),
    ("fault.onset", 2.0, 20.0),
    ("fault.ramp", 0.0, 4.0),
];
/// Evaluations per controller and seed, by default.
pub const DEFAULT_BUDGET: usize = 1200;
/// Independent searches per controller, by default.
pub const DEFAULT_SEEDS: usize = 4;
/// The most evaluations of one search.
pub const MAX_BUDGET: usize = 100_000;
/// The most seeds per controller.
pub const MAX_SEEDS: usize = 64;
/// The most runs of a whole worst-case search.
pub const MAX_RUNS: u64 = 10_000_000;

/// Why a worst-case search cannot start: one line naming the file, key or flag and what
/// was expected.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct WorstError(pub String);

macro_rules! refuse {
    ($($arg:tt)*) => { return Err(WorstError(format!($($arg)*))) };
}

/// A bounded parameter of the search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bound {
    /// The parameter (a vector parameter written whole moves all its elements together).
    pub path: ParamRef,
    /// Lower bound.
    pub low: f64,
    /// Upper bound.
    pub high: f64,
}

/// What to search, as resolved from the file and the flags.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstQuery {
    /// The metric made worst.
    pub metric: String,
    /// Its direction (the worst value is the maximum of a lower-is-better metric).
    pub direction: Direction,
    /// The box.
    pub bounds: Vec<Bound>,
    /// Evaluations of each search (per controller and seed).
    pub budget: usize,
    /// Independent searches per controller.
    pub seeds: usize,
    /// The seed of the first search; the others take the next ones.
    pub seed: u64,
}

/// The flags of `wmr worst` that override its file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct WorstFlags {
    /// `--metric`.
    pub metric: Option<String>,
    /// `--preset` (empty: the file's, or the four paper controllers).
    pub presets: Vec<String>,
    /// `--bound PATH=LOW:HIGH` (empty: the file's, or [`DEFAULT_BOUNDS`]).
    pub bounds: Vec<String>,
    /// `--budget`.
    pub budget: Option<usize>,
    /// `--seeds`.
    pub seeds: Option<usize>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--set PATH=VALUE`, after the file's `[base]`.
    pub set: Vec<String>,
}

/// The `[worst]` section of a worst-case file.
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    metric: Option<String>,
    presets: Option<Vec<String>>,
    budget: Option<i64>,
    seeds: Option<i64>,
    seed: Option<i64>,
    #[serde(default)]
    bounds: IndexMap<String, toml::Value>,
}

/// A worst-case file: a name, scenario values in `[base]`, and `[worst]`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    /// Read again by [`base_of`], which also serves `wmr run --from`.
    #[serde(default, rename = "base")]
    _base: toml::Table,
    #[serde(default)]
    worst: Section,
}

/// A validated worst-case search: the file, the query and the controllers.
#[derive(Debug, Clone)]
pub struct WorstSpec {
    /// Its name (the default output folder `results/<name>`).
    pub name: String,
    /// Its description.
    pub description: String,
    /// The file's text (empty without a file).
    pub text: String,
    /// The scenario every run starts from: `[base]`, then `--set`.
    pub base: Scenario,
    /// What to search.
    pub query: WorstQuery,
    /// The controllers, in order.
    pub presets: Vec<Preset>,
}

/// The scenario of `[base]` in a worst-case file's `text`, with the `--set` values
/// `overrides` applied: what every run starts from (also for `wmr run --from`).
pub fn base_of(text: &str, overrides: &[String]) -> Result<Scenario, WorstError> {
    let table: toml::Table = if text.is_empty() {
        toml::Table::new()
    } else {
        toml::from_str(text).map_err(|e| WorstError(format!("its file: {}", error_message(&e))))?
    };
    let base = table.get("base").and_then(toml::Value::as_table).cloned().unwrap_or_default();
    let base_text = toml::to_string(&base).map_err(|e| WorstError(e.to_string()))?;
    let base = Scenario::from_toml(&base_text).map_err(|e| WorstError(format!("[base]: {}", error_message(&e))))?;
    let overrides = parse_overrides(overrides).map_err(|e| WorstError(format!("--set: {e}")))?;
    base.with(&overrides).map_err(|e| WorstError(format!("--set: {e}")))
}

/// A whole number for `what` in `1..=max`.
fn count(what: &str, v: i64, max: usize) -> Result<usize, WorstError> {
    match usize::try_from(v) {
        Ok(n) if (1..=max).contains(&n) => Ok(n),
        _ => refuse!("{what} = {v}: expected a whole number from 1 to {max}"),
    }
}

impl WorstSpec {
    /// Reads the file at `path` (if any) and applies `flags`.
    pub fn load(path: Option<&Path>, flags: &WorstFlags) -> Result<WorstSpec, WorstError> {
        let text = match path {
            None => String::new(),
            Some(p) => {
                let kind =
                    std::fs::metadata(p).map_err(|e| WorstError(format!("{}: cannot read: {e}", p.display())))?;
                if !kind.is_file() {
                    refuse!("{}: not a regular file; expected a worst-case file (TOML)", p.display());
                }
                std::fs::read_to_string(p).map_err(|e| WorstError(format!("{}: cannot read: {e}", p.display())))?
            }
        };
        Self::parse(path, &text, flags)
    }

    /// Parses a worst-case file's `text` (`path` for messages; `None` for a search given by
    /// flags alone) and applies `flags`.
    pub fn parse(path: Option<&Path>, text: &str, flags: &WorstFlags) -> Result<WorstSpec, WorstError> {
        let origin = path.map_or("the worst-case search".to_owned(), |p| p.display().to_string());
        let file: Option<File> = match path {
            None => None,
            Some(_) => Some(toml::from_str(text).map_err(|e| {
                let line = error_line(text, &e).map_or(String::new(), |l| format!(":{l}"));
                WorstError(format!("{origin}{line}: {}", error_message(&e)))
            })?),
        };
        let section = file.as_ref().map(|f| &f.worst);
        let name = file.as_ref().map_or("worst".to_owned(), |f| f.name.clone());
        if let Err(message) = check_name(&name) {
            refuse!("{origin}: name = {name:?}: {message}");
        }

        let metric = flags
            .metric
            .clone()
            .or_else(|| section.and_then(|s| s.metric.clone()))
            .unwrap_or_else(|| "ise_x_post".into());
        let Some(direction) = direction(&metric) else {
            refuse!("{origin}: metric `{metric}`: not a metric{}", not_a_metric(&metric));
        };

        let names: Vec<String> = if !flags.presets.is_empty() {
            flags.presets.clone()
        } else {
            section.and_then(|s| s.presets.clone()).unwrap_or_else(|| {
                ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"].iter().map(|s| s.to_string()).collect()
            })
        };
        if names.is_empty() {
            refuse!("{origin}: presets = []: expected at least one controller");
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

        let mut bounds = Vec::new();
        if !flags.bounds.is_empty() {
            for b in &flags.bounds {
                bounds.push(parse_bound_flag(b)?);
            }
        } else if let Some(s) = section.filter(|s| !s.bounds.is_empty()) {
            for (path, v) in &s.bounds {
                let pair = v.as_array().filter(|a| a.len() == 2).and_then(|a| {
                    let n = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                    Some((n(&a[0])?, n(&a[1])?))
                });
                let Some((low, high)) = pair else {
                    refuse!("{origin}: [worst.bounds] `{path}`: expected [low, high], got {v}");
                };
                bounds.push(bound(&format!("{origin}: [worst.bounds]"), path, low, high)?);
            }
        } else {
            for (path, low, high) in DEFAULT_BOUNDS {
                bounds.push(bound("default bound", path, low, high)?);
            }
        }
        for (i, a) in bounds.iter().enumerate() {
            if let Some(b) = bounds[..i].iter().find(|b| b.path.overlaps(&a.path)) {
                refuse!("{origin}: bounds `{}` and `{}` overlap: bound a parameter once", b.path.path(), a.path.path());
            }
        }

        let budget = match flags.budget {
            Some(b) => count("--budget", i64::try_from(b).unwrap_or(i64::MAX), MAX_BUDGET)?,
            None => section
                .and_then(|s| s.budget)
                .map(|b| count("[worst] budget", b, MAX_BUDGET))
                .transpose()?
                .unwrap_or(DEFAULT_BUDGET),
        };
        let seeds = match flags.seeds {
            Some(s) => count("--seeds", i64::try_from(s).unwrap_or(i64::MAX), MAX_SEEDS)?,
            None => section
                .and_then(|s| s.seeds)
                .map(|s| count("[worst] seeds", s, MAX_SEEDS))
                .transpose()?
                .unwrap_or(DEFAULT_SEEDS),
        };
        let seed = match flags.seed {
            Some(s) => s,
            None => match section.and_then(|s| s.seed) {
                Some(s) => u64::try_from(s)
                    .map_err(|_| WorstError(format!("{origin}: [worst] seed = {s}: expected a whole number ≥ 0")))?,
                None => 0,
            },
        };
        let runs = (presets.len() as u64).saturating_mul(seeds as u64).saturating_mul(budget as u64);
        if runs > MAX_RUNS {
            refuse!(
                "{origin}: {} controllers × {seeds} seeds × budget {budget} = {runs} runs, more than {MAX_RUNS}",
                presets.len()
            );
        }

        let base = base_of(if file.is_some() { text } else { "" }, &flags.set)
            .map_err(|e| WorstError(format!("{origin}: {e}")))?;
        let query = WorstQuery { metric: metric.clone(), direction, bounds, budget, seeds, seed };
        let spec = WorstSpec {
            name,
            description: file.as_ref().map(|f| f.description.clone()).unwrap_or_default(),
            text: if file.is_some() { text.to_owned() } else { String::new() },
            base,
            query,
            presets,
        };
        spec.check_box(&origin)?;
        Ok(spec)
    }

    /// Refuses a box some corner of which a controller cannot run, and a metric the runs
    /// cannot have (a post-fault metric without a fault, or with an onset past the end).
    fn check_box(&self, origin: &str) -> Result<(), WorstError> {
        let q = &self.query;
        for &preset in &self.presets {
            for corner in [0.0, 1.0] {
                let u = vec![corner; q.bounds.len()];
                if let Err(e) = self.scenario(preset, &u) {
                    let which = if corner == 0.0 { "lower" } else { "upper" };
                    refuse!("{origin}: the box's {which} corner is not a valid scenario for {preset}: {e}");
                }
            }
        }
        let optional = METRICS.iter().find(|m| m.name == q.metric).is_some_and(|m| m.optional);
        if optional {
            let onset = q.bounds.iter().find(|b| b.path.path() == "fault.onset");
            let latest = onset.map_or(self.base.fault.onset, |b| b.high);
            let enabled = q.bounds.iter().any(|b| b.path.path() == "fault.enabled") || self.base.fault.enabled;
            if !enabled {
                refuse!(
                    "{origin}: metric `{}` is measured after the fault onset, but the base scenario has no fault",
                    q.metric
                );
            }
            if latest >= self.base.solver.duration {
                refuse!(
                    "{origin}: metric `{}` is measured after the fault onset, but the onset reaches {latest} s, not before the end of the {} s run",
                    q.metric,
                    self.base.solver.duration
                );
            }
        }
        Ok(())
    }

    /// The scenario of controller `preset` at unit point `u` of the box.
    pub fn scenario(&self, preset: Preset, u: &[f64]) -> Result<Scenario, ScenarioError> {
        let mut overrides: Vec<(ParamRef, ParamValue)> =
            parse_overrides(&[format!("preset={}", preset.name())]).expect("preset names parse");
        overrides.extend(
            self.query
                .bounds
                .iter()
                .zip(u)
                .map(|(b, &ui)| (b.path, ParamValue::Real(b.low + ui.clamp(0.0, 1.0) * (b.high - b.low)))),
        );
        self.base.with(&overrides)
    }

    /// Runs of the whole search at most: controllers × seeds × budget.
    pub fn runs(&self) -> u64 {
        (self.presets.len() * self.query.seeds * self.query.budget) as u64
    }

    /// The manifest's record of the search.
    pub fn record(&self) -> WorstRecord {
        let q = &self.query;
        let config =
            SearchConfig::new(q.bounds.len(), global_budget(q.budget, corners(q.bounds.len(), q.budget)), q.seed);
        WorstRecord {
            metric: q.metric.clone(),
            presets: self.presets.iter().map(|p| p.name().into_owned()).collect(),
            bounds: q.bounds.iter().map(|b| BoundRecord { path: b.path.path(), low: b.low, high: b.high }).collect(),
            budget: q.budget,
            seeds: q.seeds,
            seed: q.seed,
            method: [
                (
                    "optimiser".to_owned(),
                    "CMA-ES with IPOP restarts, then a compass polish (wmr-optim), then local sampling around the worst found".to_owned(),
                ),
                ("global_share".to_owned(), GLOBAL_SHARE.to_string()),
                ("global_fraction".to_owned(), config.global_fraction.to_string()),
                ("local_batch".to_owned(), LOCAL_BATCH.to_string()),
                ("local_scales".to_owned(), format!("{}..{}", LOCAL_SCALES.0, LOCAL_SCALES.1)),
            ]
            .into_iter()
            .collect(),
        }
    }
}

/// The budget of a seed's [`GlobalSearch`] for a seed budget of `budget`: its
/// [`GLOBAL_SHARE`], at least one evaluation.
pub fn global_budget(budget: usize, corners: usize) -> usize {
    ((budget as f64 * GLOBAL_SHARE).round() as usize).saturating_sub(corners).clamp(1, budget - corners)
}

fn bound(origin: &str, path: &str, low: f64, high: f64) -> Result<Bound, WorstError> {
    let param = ParamRef::parse(path).map_err(|e| WorstError(format!("{origin} `{path}`: {e}")))?;
    let numeric = match param.parameter().kind {
        Kind::Real | Kind::OptionalReal => true,
        Kind::Vector(_) => true,
        Kind::Switch | Kind::Choice(_) => false,
    };
    if !numeric {
        refuse!("{origin} `{path}`: a bound needs a numeric parameter; `{path}` is not a number");
    }
    if !(low.is_finite() && high.is_finite() && low < high) {
        refuse!("{origin} `{path}`: expected finite bounds with low < high, got [{low}, {high}]");
    }
    Ok(Bound { path: param, low, high })
}

fn parse_bound_flag(text: &str) -> Result<Bound, WorstError> {
    let bad = || WorstError(format!("--bound {text}: expected PATH=LOW:HIGH, e.g. fault.loss=0:0.9"));
    let (path, range) = text.split_once('=').ok_or_else(bad)?;
    let (low, high) = range.split_once(':').ok_or_else(bad)?;
    let low: f64 = low.trim().parse().map_err(|_| bad())?;
    let high: f64 = high.trim().parse().map_err(|_| bad())?;
    bound("--bound", path.trim(), low, high)
}

/// How the optimiser sees a run: the metric made worst is minimised, so its value is
/// negated for a lower-is-better metric; a divergence or a missing value is the worst
/// possible (the most negative finite objective); a failed run is a failed evaluation.
pub fn told_of(outcome: &Outcome, direction: Direction) -> Told {
    match outcome.status {
        Status::Diverged => Told::feasible(-f64::MAX),
        Status::Ok => match outcome.values.first().copied().flatten() {
            Some(v) => Told::feasible(match direction {
                Direction::Lower => -v,
                Direction::Higher => v,
            }),
            None => Told::feasible(-f64::MAX),
        },
        Status::Failed | Status::Timeout => Told::FAILED,
    }
}

/// The value a run has in the worst-case ranking: its metric, or `+∞` (worse than any
/// value) for a run that diverged or has no value; `None` for a failed run.
pub fn worst_value(status: Status, value: Option<f64>) -> Option<f64> {
    match status {
        Status::Diverged => Some(f64::INFINITY),
        Status::Ok => Some(value.unwrap_or(f64::INFINITY)),
        Status::Failed | Status::Timeout => None,
    }
}

/// One evaluation as the result reports it.
#[derive(Debug, Clone, PartialEq)]
pub struct Found {
    /// Its run index.
    pub index: u64,
    /// Its number within its search.
    pub evaluation: usize,
    /// The scenario.
    pub scenario: Scenario,
    /// The run's status.
    pub status: Status,
    /// The metric's value, `+∞` for a divergence or a missing value.
    pub value: f64,
    /// When the run diverged, the time in s.
    pub diverged_at: Option<f64>,
}

/// One seed's search of one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedResult {
    /// The seed.
    pub seed: u64,
    /// Its worst case found (`None` when every evaluation failed).
    pub worst: Option<Found>,
    /// Evaluations it used.
    pub evaluations: usize,
}

/// The answer for one controller.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerResult {
    /// The controller.
    pub preset: Preset,
    /// Its worst case found over every seed.
    pub worst: Option<Found>,
    /// Each seed's search.
    pub seeds: Vec<SeedResult>,
}

impl ControllerResult {
    /// The smallest and largest of the seeds' worst values (finite or `+∞`).
    pub fn spread(&self) -> Option<(f64, f64)> {
        let values: Vec<f64> = self.seeds.iter().filter_map(|s| s.worst.as_ref().map(|f| f.value)).collect();
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        (!values.is_empty()).then_some((lo, hi))
    }
}

/// What the search found.
#[derive(Debug, Clone, PartialEq)]
pub struct WorstResult {
    /// One entry per controller, in the spec's order.
    pub controllers: Vec<ControllerResult>,
}

/// The share of a seed's budget given to its [`GlobalSearch`] (CMA-ES with restarts, then
/// a compass polish); the rest goes to the local sampling around the worst point found
/// (see the module documentation).
pub const GLOBAL_SHARE: f64 = 0.4;
/// Points per batch of the local sampling.
pub const LOCAL_BATCH: usize = 10;
/// The smallest and largest standard deviation of a local sample, in the unit cube; each
/// point draws its own, log-uniformly between the two.
pub const LOCAL_SCALES: (f64, f64) = (1e-9, 0.1);

/// How far the global search's cube reaches past each face of the box, as a share of the
/// box's width: its points are mapped onto the box with this margin and clamped, so that
/// the faces, and the corners, where worst cases sit, are sampled with a positive
/// probability instead of never.
pub const FACE_MARGIN: f64 = 0.1;

/// A point of the global search's cube as a point of the box's unit cube (see
/// [`FACE_MARGIN`]).
fn onto_box(u: &[f64]) -> Vec<f64> {
    u.iter().map(|&x| (-FACE_MARGIN + x * (1.0 + 2.0 * FACE_MARGIN)).clamp(0.0, 1.0)).collect()
}

/// SplitMix64, the generator of the local samples (specified here so that a search's
/// points never change with a dependency's version).
struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A number in `(0, 1)`.
    fn next_f64(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64)
    }

    /// A standard normal number (Box–Muller, one of the pair).
    fn normal(&mut self) -> f64 {
        let (a, b) = (self.next_f64(), self.next_f64());
        (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
    }
}

/// The points of local batch `batch` of the search seeded `seed`, around `centre`: each
/// coordinate moved by a normal step of the point's own scale and clamped into the cube
/// (so that the faces, where worst cases often sit, are sampled too).
fn local_batch(seed: u64, batch: usize, centre: &[f64], size: usize) -> Vec<Vec<f64>> {
    let mut rng = SplitMix64(seed ^ (batch as u64 + 1).wrapping_mul(0xD1B5_4A32_D192_ED03));
    rng.0 = rng.next_u64();
    let (lo, hi) = (LOCAL_SCALES.0.ln(), LOCAL_SCALES.1.ln());
    (0..size)
        .map(|_| {
            let scale = (lo + (hi - lo) * rng.next_f64()).exp();
            centre.iter().map(|&c| (c + scale * rng.normal()).clamp(0.0, 1.0)).collect()
        })
        .collect()
}

/// One search of one controller and seed, and what it was told.
struct SeedSearch {
    preset: usize,
    seed_number: usize,
    seed: u64,
    /// The global search's settings; the search itself starts after the corners, from the
    /// worst of them.
    config: SearchConfig,
    search: Option<GlobalSearch>,
    /// The box's corners evaluated first (none when they would take too much of the
    /// budget).
    corners: usize,
    /// The evaluations the global search used, once it is over: the local sampling's
    /// first evaluation.
    local_from: Option<usize>,
    told: Vec<Told>,
    points: Vec<Vec<f64>>,
    found: Vec<Option<Found>>,
    done: bool,
}

/// The worst of `told` (the optimiser's order, earliest on ties); `told` is not empty.
fn best_of(told: &[Told]) -> usize {
    let mut best = 0;
    for k in 1..told.len() {
        if told[k].is_better_than(&told[best]) {
            best = k;
        }
    }
    best
}

/// The corners evaluated first in a box of `dim` parameters: all `2^dim` of them when
/// they take at most an eighth of a seed's `budget`, else none.
pub fn corners(dim: usize, budget: usize) -> usize {
    if dim < 16 && (1usize << dim) * 8 <= budget { 1 << dim } else { 0 }
}

impl SeedSearch {
    /// Hands out `points`, evaluations `first…` of this search (number `j`), as runs.
    #[allow(clippy::too_many_arguments)]
    fn push(
        &self,
        asked: &mut Vec<Asked>,
        pending: &mut Vec<(usize, Vec<Vec<f64>>)>,
        j: usize,
        next_index: &mut u64,
        spec: &WorstSpec,
        first: usize,
        points: Vec<Vec<f64>>,
        role: &str,
    ) {
        let preset = spec.presets[self.preset];
        for (k, u) in points.iter().enumerate() {
            asked.push(Asked {
                index: *next_index,
                scenario: spec.scenario(preset, u),
                block: preset.name().into_owned(),
                generation: Some(self.seed_number as u32),
                evaluation: Some((first + k) as u32),
                sample: None,
                role: Some(role.to_owned()),
            });
            *next_index += 1;
        }
        pending.push((j, points));
    }

    /// The points of the current local batch not yet told (all of them but after an
    /// interruption in its middle), or `None` when the budget is spent.
    fn local_points(&self, first: usize, budget: usize) -> Option<(usize, Vec<Vec<f64>>)> {
        let n = self.told.len();
        if n >= budget {
            return None;
        }
        let batch = (n - first) / LOCAL_BATCH;
        let start = first + batch * LOCAL_BATCH;
        let size = LOCAL_BATCH.min(budget - start);
        let best = best_of(&self.told[..start]);
        let points = local_batch(self.seed, batch, &self.points[best], size);
        Some((n, points[n - start..].to_vec()))
    }
}

/// The searches of every controller and seed, stepped together so that each step's
/// points of all of them run in parallel.
pub struct WorstSearch<'a> {
    spec: &'a WorstSpec,
    searches: Vec<SeedSearch>,
    /// The run index of the next point asked.
    next_index: u64,
    /// The points asked last, per search: (search, unit points).
    pending: Vec<(usize, Vec<Vec<f64>>)>,
}

impl<'a> WorstSearch<'a> {
    /// The searches of `spec`, none started.
    pub fn new(spec: &'a WorstSpec) -> Result<Self, WorstError> {
        let q = &spec.query;
        let mut searches = Vec::new();
        for p in 0..spec.presets.len() {
            for s in 0..q.seeds {
                let seed = q.seed.wrapping_add(s as u64);
                let corners = corners(q.bounds.len(), q.budget);
                let config = SearchConfig::new(q.bounds.len(), global_budget(q.budget, corners), seed);
                config.validate().map_err(|e| WorstError(format!("the optimiser: {e}")))?;
                searches.push(SeedSearch {
                    preset: p,
                    seed_number: s,
                    seed,
                    config,
                    search: None,
                    corners,
                    local_from: None,
                    told: Vec::new(),
                    points: Vec::new(),
                    found: Vec::new(),
                    done: false,
                });
            }
        }
        Ok(Self { spec, searches, next_index: 0, pending: Vec::new() })
    }

    /// The next step: the points every unfinished search asks for, as runs; `None` when
    /// every search is done.
    pub fn ask(&mut self) -> Result<Option<Vec<Asked>>, WorstError> {
        let mut asked = Vec::new();
        self.pending.clear();
        let budget = self.spec.query.budget;
        for (j, s) in self.searches.iter_mut().enumerate() {
            if s.done {
                continue;
            }
            let dim = s.config.dim;
            let nc = s.corners;
            if s.told.len() < nc {
                // The corners, in binary order, all in one batch.
                let n = s.told.len();
                let points: Vec<Vec<f64>> =
                    (n..nc).map(|c| (0..dim).map(|i| ((c >> i) & 1) as f64).collect()).collect();
                s.push(&mut asked, &mut self.pending, j, &mut self.next_index, self.spec, n, points, "corner");
                continue;
            }
            if s.search.is_none() && s.local_from.is_none() {
                let mut config = s.config.clone();
                if nc > 0 {
                    let best = best_of(&s.told[..nc]);
                    // The worst corner as a point of the global search's cube.
                    config.start =
                        Some(s.points[best].iter().map(|&x| (x + FACE_MARGIN) / (1.0 + 2.0 * FACE_MARGIN)).collect());
                }
                s.search = Some(GlobalSearch::new(config).map_err(|e| WorstError(format!("the optimiser: {e}")))?);
            }
            let (first, points, role) = match (s.local_from, &s.search) {
                (None, Some(search)) => {
                    match search.ask(&s.told[nc..]).map_err(|e| WorstError(format!("the optimiser: {e}")))? {
                        Ask::Evaluate(batch) => {
                            let role = match batch.phase {
                                Phase::Global { run } => format!("global-{run}"),
                                Phase::Polish => "polish".to_owned(),
                            };
                            (nc + batch.first, batch.points.iter().map(|u| onto_box(u)).collect(), role)
                        }
                        Ask::Done(summary) => {
                            s.local_from = Some(nc + summary.evaluations);
                            match s.local_points(nc + summary.evaluations, budget) {
                                Some((first, points)) => (first, points, "local".to_owned()),
                                None => {
                                    s.done = true;
                                    continue;
                                }
                            }
                        }
                    }
                }
                (None, None) => unreachable!("the global search starts after the corners"),
                (Some(from), _) => match s.local_points(from, budget) {
                    Some((first, points)) => (first, points, "local".to_owned()),
                    None => {
                        s.done = true;
                        continue;
                    }
                },
            };
            s.push(&mut asked, &mut self.pending, j, &mut self.next_index, self.spec, first, points, &role);
        }
        Ok(if asked.is_empty() { None } else { Some(asked) })
    }

    /// Tells the searches the outcomes of the runs of the last [`ask`](Self::ask), in its
    /// order.
    pub fn tell(&mut self, asked: &[Asked], outcomes: &[Outcome]) {
        let direction = self.spec.query.direction;
        let mut k = 0;
        for (j, points) in &self.pending {
            let s = &mut self.searches[*j];
            for u in points {
                let (a, o) = (&asked[k], &outcomes[k]);
                s.told.push(told_of(o, direction));
                s.points.push(u.clone());
                s.found.push(match (&a.scenario, worst_value(o.status, o.values.first().copied().flatten())) {
                    (Ok(scenario), Some(value)) => Some(Found {
                        index: a.index,
                        evaluation: a.evaluation.unwrap_or(0) as usize,
                        scenario: *scenario,
                        status: o.status,
                        value,
                        diverged_at: o.diverged_at,
                    }),
                    _ => None,
                });
                k += 1;
            }
        }
        self.pending.clear();
    }

    /// Evaluations handed out so far.
    pub fn evaluations(&self) -> usize {
        self.searches.iter().map(|s| s.told.len()).sum()
    }

    /// Run indices handed out so far: the table's rows are `0..handed_out()`.
    pub fn handed_out(&self) -> u64 {
        self.next_index
    }

    /// What the searches found so far.
    pub fn result(&self) -> WorstResult {
        let q = &self.spec.query;
        let better = |a: &Found, b: &Found| a.value > b.value || (a.value == b.value && a.index < b.index);
        let controllers = self
            .spec
            .presets
            .iter()
            .enumerate()
            .map(|(p, &preset)| {
                let seeds: Vec<SeedResult> = self
                    .searches
                    .iter()
                    .filter(|s| s.preset == p)
                    .map(|s| SeedResult {
                        seed: q.seed.wrapping_add(s.seed_number as u64),
                        worst: s
                            .found
                            .iter()
                            .flatten()
                            .fold(None, |w: Option<&Found>, f| match w {
                                Some(w) if !better(f, w) => Some(w),
                                _ => Some(f),
                            })
                            .cloned(),
                        evaluations: s.told.len(),
                    })
                    .collect();
                let worst = seeds.iter().filter_map(|s| s.worst.as_ref()).fold(None, |w: Option<&Found>, f| match w {
                    Some(w) if !better(f, w) => Some(w),
                    _ => Some(f),
                });
                ControllerResult { preset, worst: worst.cloned(), seeds }
            })
            .collect();
        WorstResult { controllers }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn flags(items: &[&str]) -> WorstFlags {
        WorstFlags { bounds: items.iter().map(|s| s.to_string()).collect(), ..WorstFlags::default() }
    }

    fn refused(text: &str, flags: &WorstFlags) -> String {
        WorstSpec::parse(Some(Path::new("w.toml")), text, flags).unwrap_err().0
    }

    #[test]
    fn bad_files_and_flags_are_refused_in_one_line() {
        let ok = "name = \"w\"\n[base]\nsolver.duration = 4.0\n";
        assert_eq!(
            refused(ok, &flags(&["trajectory=0:1"])),
            "--bound `trajectory`: a bound needs a numeric parameter; `trajectory` is not a number"
        );
        assert!(refused(ok, &flags(&["fault.loss=1.5:3"])).contains("corner is not a valid scenario"));
        assert!(refused(ok, &flags(&["fault.loss=0.5:0.1"])).contains("low < high"));
        assert!(refused(ok, &flags(&["fault.loss=0:0.5", "fault.loss[0]=0:0.2"])).contains("overlap"));
        assert!(refused("name = \"../x\"\n", &WorstFlags::default()).contains("letters, digits"));
        assert!(refused("name = \"\"\n", &WorstFlags::default()).contains("letters, digits"));
        assert!(refused("name = \"/tmp/x\"\n", &WorstFlags::default()).contains("letters, digits"));
        assert!(refused("name = \"w\"\n[worst]\npresets = []\n", &WorstFlags::default()).contains("at least one"));
        assert!(
            refused("name = \"w\"\n[worst]\nbudget = 100000000000\n", &WorstFlags::default()).contains("from 1 to")
        );
        assert!(refused("name = \"w\"\n[worst]\nseeds = 0\n", &WorstFlags::default()).contains("from 1 to"));
        assert!(refused("name = \"w\"\n[worst]\nrestarts = 4\n", &WorstFlags::default()).contains("unknown field"));
        let no_fault = "name = \"w\"\n[base]\nfault.enabled = false\n";
        assert!(refused(no_fault, &WorstFlags::default()).contains("has no fault"));
        let late = "name = \"w\"\n[base]\nsolver.duration = 10.0\n";
        assert!(refused(late, &WorstFlags::default()).contains("not before the end"));
        let big = WorstFlags { budget: Some(100_000), seeds: Some(64), ..flags(&["fault.loss=0:0.9"]) };
        assert!(refused(ok, &big).contains("more than"));
        let metric = WorstFlags { metric: Some("ise_z".into()), ..flags(&["fault.loss=0:0.9"]) };
        let all = wmr_model::METRICS.iter().map(|m| m.name).collect::<Vec<_>>().join(", ");
        assert_eq!(
            refused(ok, &metric),
            format!("w.toml: metric `ise_z`: not a metric; did you mean `ise_x`? (expected one of: {all})")
        );
        let presets = WorstFlags { presets: vec!["fosmc_sta".into()], ..flags(&["fault.loss=0:0.9"]) };
        assert_eq!(
            refused(ok, &presets),
            "w.toml: preset `fosmc_sta`: expected one of ismc, ismc-era, ismc-sta, fosmc, fosmc-era, fosmc-sta; \
             did you mean `fosmc-sta`?"
        );
    }

    #[test]
    fn the_search_finds_at_least_the_maximum_of_a_dense_grid() {
        // ISMC on a 2 s run, one bounded parameter: the loss of effectiveness ρ. The
        // post-fault ISE grows with ρ almost to the bound and peaks just inside it
        // (0.018990 near ρ = 0.898 against 0.018872 at 0.9, and 0.018822 at 0.895), so a
        // search that only tried the corner, and the dense grid of step 0.005 itself,
        // miss the peak. The search must do at least as well as the grid.
        let text = "name = \"w\"\n[base]\npreset = \"ismc\"\nsolver.duration = 2.0\nfault.onset = 0.5\n";
        let f = WorstFlags {
            presets: vec!["ismc".into()],
            budget: Some(60),
            seeds: Some(2),
            ..flags(&["fault.loss=0:0.9"])
        };
        let spec = WorstSpec::parse(Some(Path::new("w.toml")), text, &f).unwrap();
        let mut w = wmr_scenario::simulation::Workspace::default();
        let k = METRICS.iter().position(|m| m.name == "ise_x_post").unwrap();
        let mut value = |s: &Scenario| {
            let r = wmr_scenario::simulation::simulate(s, &mut w);
            (r.status, r.metrics.as_ref().and_then(|m| m.values()[k]))
        };
        let grid: Vec<f64> =
            (0..=180).map(|i| value(&spec.scenario(Preset::ISMC, &[i as f64 / 180.0]).unwrap()).1.unwrap()).collect();
        let grid_max = grid.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mut search = WorstSearch::new(&spec).unwrap();
        let mut steps = 0;
        while let Some(asked) = search.ask().unwrap() {
            let outcomes: Vec<Outcome> = asked
                .iter()
                .map(|a| {
                    let (status, v) = value(a.scenario.as_ref().unwrap());
                    Outcome { status, values: vec![v], diverged_at: None }
                })
                .collect();
            search.tell(&asked, &outcomes);
            steps += 1;
        }
        assert!(steps > 1 && search.evaluations() <= 120 && search.handed_out() == search.evaluations() as u64);
        let result = search.result();
        let worst = result.controllers[0].worst.as_ref().unwrap();
        assert!(worst.value >= grid_max, "{} < the grid's {grid_max}", worst.value);
        let (lo, hi) = result.controllers[0].spread().unwrap();
        assert!(lo <= hi && hi == worst.value && lo >= 0.999 * grid_max, "{lo} {hi}");
        // Divergence is the worst possible; a failed run is a failed evaluation.
        let o = |status, v| Outcome { status, values: vec![v], diverged_at: None };
        assert_eq!(told_of(&o(Status::Diverged, None), Direction::Lower), Told::feasible(-f64::MAX));
        assert_eq!(told_of(&o(Status::Ok, Some(2.0)), Direction::Lower), Told::feasible(-2.0));
        assert!(told_of(&o(Status::Failed, None), Direction::Lower).failed());
        assert_eq!(worst_value(Status::Diverged, None), Some(f64::INFINITY));
        assert_eq!(worst_value(Status::Timeout, Some(1.0)), None);
    }
}
