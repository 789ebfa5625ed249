//! `wmr report`: one self-contained HTML page about a results table — inline SVG, no
//! scripts, no fonts or anything else fetched.
//!
//! Sections (their element ids are [`SECTIONS`]):
//!
//! - `overview`: the sweep, its outcome and the verdict of the paper table;
//! - `boundary` (only for a table written by `wmr explore`, [`boundary::SECTION`]): the
//!   map of the two sides of the searched boundary with every evaluated point, and the
//!   runs per generation against a dense grid of the same resolution;
//! - `worst-case` (only for a table written by `wmr worst`, [`worst::SECTION`]): each
//!   controller's worst case, the bounds it reaches, and the worst value found against
//!   the evaluations spent. Such a table has no paper tables (the best runs of a search
//!   for the worst are the mildest faults it happened to try) and no re-simulated runs
//!   (its spec is not a sweep file);
//! - `fronts` (only for a table written by `wmr tune`, [`fronts::SECTION`]): each
//!   controller's Pareto front in the tuning's two metrics, the region it dominates, the
//!   hypervolumes and a generated reading of who is best where;
//! - `paper-table`, `paper-table-post`: per controller and reference one real run (the
//!   least sum of ranks on ISE, IAE and ITAE of x and y) with its parameters, errors,
//!   convergence or recovery time, effort, peak torque and chattering; the columns'
//!   separate optima as a labelled second table; the error against chattering and peak
//!   torque with each controller's non-dominated runs — over the whole run and over the
//!   post-fault window;
//! - `parameters`: each chosen metric against each swept numeric parameter, per
//!   controller: the median over the other axes with its inter-quartile band;
//! - `heatmaps`: the chosen metrics over each pair of swept numeric parameters, per
//!   controller and reference (median per cell, viridis, diverged runs hatched; cells of
//!   a fractional controller better than the best integral controller on that reference
//!   marked; axes in the paper's symbols);
//! - `sensitivity` (only for a table with a sensitivity design, [`sensitivity::SECTION`]):
//!   S1 and ST with their 95 % intervals per factor, or Morris μ*, for the first metric;
//! - `fault-response`: the best run of each controller on each reference re-simulated
//!   around the fault onset: position error and wheel torque;
//! - `runs`: the paper's figure set for chosen runs, re-simulated from the scenario:
//!   path against reference, x and y errors, v and ω tracking errors, both wheel
//!   torques, fault against its estimate in both channels, fault onset marked.
//!
//! Axes carry units: those of the metrics from [`wmr_model::METRICS`], those of the
//! parameters from [`wmr_scenario::params::parameters`]. Colours come from viridis, which
//! stays readable in grey.

pub mod boundary;
pub mod chart;
pub mod colormap;
pub mod fronts;
pub mod heatmap;
mod overview;
mod pairs;
mod paper;
mod parameters;
mod runs;
pub mod sensitivity;
pub mod worst;

use std::collections::HashMap;
use std::fmt::Write as _;

use thiserror::Error;
use wmr_controller::Preset;
use wmr_model::METRICS;

use self::chart::{Band, Chart, Line, legend_item};
use self::colormap::{categorical, hex, viridis};
use self::heatmap::{HeatCell, Heatmap};
use wmr_model::Named;
use wmr_runner::analysis::query::{self, Direction, QueryError};
use wmr_runner::analysis::replay::{self, ReplayError};

use wmr_scenario::params::parameters as parameter_table;
use wmr_scenario::scenario::Scenario;
use wmr_scenario::simulation::{RunRecord, TRACE_COLUMNS, Trace, Workspace, simulate_with_probe};
use wmr_store::table::{Column, ResultsTable, format_number};

use self::overview::*;
use self::pairs::*;
use self::paper::*;
use self::parameters::*;
pub use self::runs::figure_set;
use self::runs::*;

/// Element ids and headings of the report's sections, in page order.
pub const SECTIONS: [(&str, &str); 7] = [
    ("overview", "Overview"),
    ("paper-table", "Controllers compared: whole run"),
    ("paper-table-post", "Controllers compared: after the fault"),
    ("parameters", "Metrics against each swept parameter"),
    ("heatmaps", "Metric over pairs of parameters"),
    ("fault-response", "What the fault does to each controller"),
    ("runs", "Chosen runs, re-simulated"),
];

/// Metrics of the paper table, whole run.
pub const PAPER_METRICS: [&str; 6] = ["ise_x", "iae_x", "itae_x", "ise_y", "iae_y", "itae_y"];
/// Metrics of the paper table, post-fault window.
pub const PAPER_METRICS_POST: [&str; 6] =
    ["ise_x_post", "iae_x_post", "itae_x_post", "ise_y_post", "iae_y_post", "itae_y_post"];

/// What to put in a report.
#[derive(Debug, Clone, PartialEq)]
pub struct ReportOptions {
    /// Metrics of the parameter plots; the first also colours the heatmaps and
    /// chooses the `best`/`worst` runs.
    pub metrics: Vec<String>,
    /// Runs to re-simulate: `best`, `worst` (by the first metric), run ids, or `#N`
    /// for the run with index N.
    pub runs: Vec<String>,
    /// At most this many heatmaps.
    pub max_heatmaps: usize,
}

impl Default for ReportOptions {
    fn default() -> Self {
        Self {
            metrics: vec!["ise_x".into(), "ise_x_post".into(), "chatter_right".into()],
            runs: vec!["best".into(), "worst".into()],
            max_heatmaps: 24,
        }
    }
}

/// A finished report.
#[derive(Debug, Clone)]
pub struct Report {
    /// The HTML document.
    pub html: String,
    /// Things the reader of the command's output should know (runs that could not be
    /// re-simulated, heatmaps left out).
    pub notes: Vec<String>,
    /// Simulations run to draw it.
    pub simulations: usize,
}

/// Why a report cannot be made.
#[derive(Debug, Error, PartialEq)]
pub enum ReportError {
    /// An unknown metric.
    #[error("--metric: {0}")]
    Query(#[from] QueryError),
    /// A `--runs` entry that is none of the accepted forms.
    #[error("--runs `{token}`: expected best, worst, a run id or #INDEX of a run of {table}")]
    UnknownRun {
        /// The entry.
        token: String,
        /// The table.
        table: String,
    },
}

/// Escapes text for HTML and SVG.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The display name of a preset (`FOSMC+STA`), or the name itself.
pub fn preset_label(name: &str) -> String {
    Preset::from_name(name).map_or_else(|| name.to_owned(), Preset::label)
}

fn preset_rank(name: &str) -> usize {
    Preset::all().iter().position(|p| p.name() == name).unwrap_or(usize::MAX)
}

/// The unit of a metric.
pub fn metric_unit(name: &str) -> &'static str {
    METRICS.iter().find(|m| m.name == name).map_or("", |m| m.unit)
}

/// The unit of a parameter column, from its scenario path (`surface.lambda[0]`).
pub fn parameter_unit(path: &str) -> String {
    let (base, index) = match path.split_once('[') {
        Some((b, rest)) => (b, rest.trim_end_matches(']').parse::<usize>().ok()),
        None => (path, None),
    };
    let Some(unit) = parameter_table().iter().find(|p| p.path == base).map(|p| p.unit) else { return String::new() };
    let parts: Vec<&str> = unit.split(", ").collect();
    match index {
        Some(i) if parts.len() > 1 => parts.get(i).copied().unwrap_or("").to_owned(),
        _ => (*unit).to_owned(),
    }
}

fn with_unit(name: &str, unit: &str) -> String {
    if unit.is_empty() { name.to_owned() } else { format!("{name} ({unit})") }
}

/// The symbol of the paper for a parameter path, when it has one (`surface.alpha` → α,
/// `surface.lambda[0]` → λ_v), for axis labels.
fn symbol(path: &str) -> Option<String> {
    let (base, index) = match path.split_once('[') {
        Some((b, i)) => (b, i.trim_end_matches(']').parse::<usize>().ok()),
        None => (path, None),
    };
    let name = match base {
        "surface.alpha" => "α",
        "surface.epsilon" => "ε",
        "surface.lambda" => "λ",
        "reaching.k" => "K",
        "reaching.k1" => "K1",
        "reaching.k2" => "K2",
        "reaching.q" => "Q",
        "fault.onset" => "T_f",
        "fault.loss" => "ρ",
        "fault.bias" => "b",
        "observer.gain" => "l",
        _ => return None,
    };
    Some(match index {
        Some(0) => format!("{name}_v"),
        Some(1) => format!("{name}_ω"),
        Some(i) => format!("{name}[{i}]"),
        None => name.to_owned(),
    })
}

/// An axis label: the symbol with its unit and the column name (`λ_v (1/s^(1−α)) —
/// surface_lambda_v`), or the column name with its unit.
fn axis_label(column: &str, path: &str) -> String {
    let unit = parameter_unit(path);
    match symbol(path) {
        Some(sym) => format!("{} — {column}", with_unit(&sym, &unit)),
        None => with_unit(column, &unit),
    }
}

/// The `q`-quantile of sorted values, linearly interpolated.
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let x = q * (sorted.len() - 1) as f64;
    let i = x.floor() as usize;
    let j = (i + 1).min(sorted.len() - 1);
    sorted[i] + (x - i as f64) * (sorted[j] - sorted[i])
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

/// Four significant digits, for tables.
fn short(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format_number(x);
    }
    let a = x.abs();
    if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).clamp(0, 8) as usize;
        format!("{x:.digits$}")
    } else {
        format!("{x:.3e}")
    }
}

/// Three significant digits, for bin labels.
fn short3(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format_number(x);
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    format_number(format!("{x:.digits$}").parse().unwrap_or(x))
}

/// Values of a swept parameter on an axis: exact when few, otherwise equal-width bins.
#[derive(Debug, Clone)]
struct Axis {
    centers: Vec<f64>,
    labels: Vec<String>,
    edges: Option<Vec<f64>>,
    exact: Vec<f64>,
}

impl Axis {
    const MAX_EXACT: usize = 12;
    const BINS: usize = 8;

    fn of(values: impl Iterator<Item = f64>) -> Option<Axis> {
        let mut u: Vec<f64> = values.filter(|v| v.is_finite()).collect();
        u.sort_by(f64::total_cmp);
        u.dedup();
        if u.len() < 2 {
            return None;
        }
        // A grid stays exact even with one value beside it: the α = 0 that integral presets
        // resolve to, when they share a table with a fractional α axis.
        let grid = Self::is_grid(&u) || Self::is_grid(&u[1..]) || Self::is_grid(&u[..u.len() - 1]);
        if u.len() <= Self::MAX_EXACT || u.len() <= 41 && grid {
            // A value within 1e-9 of the axis' span of zero is zero (a linspace's
            // rounding), so no tick reads −5.55112e-17.
            let span = u[u.len() - 1] - u[0];
            let labels = u.iter().map(|&v| format_number(if v.abs() < 1e-9 * span { 0.0 } else { v })).collect();
            return Some(Axis { centers: u.clone(), labels, edges: None, exact: u });
        }
        let (lo, hi) = (u[0], u[u.len() - 1]);
        let w = (hi - lo) / Self::BINS as f64;
        let edges: Vec<f64> = (0..=Self::BINS).map(|k| lo + w * k as f64).collect();
        let centers: Vec<f64> = (0..Self::BINS).map(|k| lo + w * (k as f64 + 0.5)).collect();
        let labels = centers.iter().map(|&c| short3(c)).collect();
        Some(Axis { centers, labels, edges: Some(edges), exact: Vec::new() })
    }

    /// Evenly spaced values (a linspace axis) stay exact up to 40 values.
    fn is_grid(u: &[f64]) -> bool {
        if u.len() < 2 {
            return false;
        }
        let step = (u[u.len() - 1] - u[0]) / (u.len() - 1) as f64;
        u.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step.abs().max(1.0))
    }

    fn position(&self, v: f64) -> Option<usize> {
        match &self.edges {
            None => self.exact.iter().position(|&e| e == v),
            Some(edges) => {
                if !v.is_finite() {
                    return None;
                }
                let n = edges.len() - 1;
                Some(edges[1..].iter().position(|&e| v <= e).unwrap_or(n - 1))
            }
        }
    }

    fn len(&self) -> usize {
        self.centers.len()
    }
}

struct Ctx<'t> {
    table: &'t ResultsTable,
    presets: Vec<String>,
    colours: HashMap<String, (u8, u8, u8)>,
    trajectories: Vec<String>,
    notes: Vec<String>,
    simulations: usize,
    sweep: Option<Result<replay::Origin, ReplayError>>,
}

impl Ctx<'_> {
    fn ok(&self, i: usize) -> bool {
        self.table.status(i) == "ok"
    }

    fn colour(&self, preset: &str) -> (u8, u8, u8) {
        self.colours.get(preset).copied().unwrap_or((0, 0, 0))
    }

    fn legend(&self) -> String {
        let items: Vec<String> =
            self.presets.iter().map(|p| legend_item(self.colour(p), &preset_label(p), false)).collect();
        format!("<p class=\"legend\">{}</p>", items.join(" "))
    }

    /// Re-simulates row `row` for a chart, keeping every step (see [`trace_stride`]).
    fn simulate(&mut self, row: usize) -> Result<(Scenario, Trace, RunRecord), ReplayError> {
        if self.sweep.is_none() {
            self.sweep = Some(replay::origin_of(self.table));
        }
        let sweep = match self.sweep.as_ref().expect("set above") {
            Ok(s) => s,
            Err(e) => return Err(e.clone()),
        };
        let scenario = replay::scenario_of(self.table, sweep, row)?;
        let mut trace = Trace::new(trace_stride(&scenario));
        let record = simulate_with_probe(&scenario, &mut Workspace::default(), &mut trace);
        self.simulations += 1;
        Ok((scenario, trace, record))
    }
}

/// Largest number of steps a chart's trace keeps (27 columns: 216 MB at this size).
pub const TRACE_STEPS: usize = 1_000_000;

/// The stride at which a chart records `scenario`'s steps: every step up to
/// [`TRACE_STEPS`], so that the charts' min/max envelope sees every oscillation; beyond
/// that (runs of more than a million steps), one step in `stride`.
pub fn trace_stride(scenario: &Scenario) -> usize {
    scenario.solver.steps().div_ceil(TRACE_STEPS).max(1)
}

fn column(trace: &Trace, name: &str) -> Vec<f64> {
    TRACE_COLUMNS.iter().position(|c| *c == name).map(|i| trace.columns[i].clone()).unwrap_or_default()
}

/// Builds the report of `table`.
pub fn build(table: &ResultsTable, options: &ReportOptions) -> Result<Report, ReportError> {
    let mut metrics = Vec::new();
    for m in &options.metrics {
        metrics.push((m.clone(), query::metric_direction(table, m)?));
    }
    if metrics.is_empty() {
        metrics.push(("ise_x".to_owned(), query::metric_direction(table, "ise_x")?));
    }
    let mut presets: Vec<String> = Vec::new();
    let mut trajectories: Vec<String> = Vec::new();
    for i in 0..table.len() {
        let p = table.text_at("preset", i);
        if !presets.iter().any(|q| q == p) {
            presets.push(p.to_owned());
        }
        let t = table.text_at("trajectory", i);
        if !trajectories.iter().any(|q| q == t) {
            trajectories.push(t.to_owned());
        }
    }
    presets.sort_by_key(|p| preset_rank(p));
    let colours = presets.iter().cloned().zip(categorical(presets.len())).collect();
    let mut ctx = Ctx { table, presets, colours, trajectories, notes: Vec::new(), simulations: 0, sweep: None };
    let chosen = choose_runs(&ctx, &options.runs, &metrics[0])?;

    // Sections in page order, with their (id, heading) for the navigation bar.
    let mut sections: Vec<((&str, &str), String)> = Vec::new();
    let section = |id: &str| *SECTIONS.iter().find(|(i, _)| *i == id).expect("a section of SECTIONS");
    sections.push((section("overview"), overview(&ctx)));
    let searched = worst::section(table, &|p| ctx.colour(p));
    let is_worst = searched.is_some();
    if let Some(html) = boundary::section(table) {
        sections.push((boundary::SECTION, html));
    }
    if let Some(html) = fronts::section(table, &|p| ctx.colour(p)) {
        sections.push((fronts::SECTION, html));
    }
    if let Some(html) = searched {
        sections.push((worst::SECTION, html));
    } else {
        sections.push((
            section("paper-table"),
            paper_table(&ctx, "paper-table", &PAPER_METRICS, "over the whole run [0, T]"),
        ));
        sections.push((
            section("paper-table-post"),
            paper_table(&ctx, "paper-table-post", &PAPER_METRICS_POST, "over the post-fault window [T_f, T]"),
        ));
    }
    sections.push((section("parameters"), parameters(&ctx, &metrics)));
    sections.push((section("heatmaps"), heatmaps(&mut ctx, &metrics, options.max_heatmaps)));
    if let Some(html) = sensitivity::section(table, &metrics[0].0) {
        sections.push((sensitivity::SECTION, html));
    }
    if !is_worst {
        sections.push((section("fault-response"), fault_response(&mut ctx)));
        sections.push((section("runs"), runs_section(&mut ctx, &chosen)));
    }

    let name = &table.manifest.name;
    let nav: Vec<String> =
        sections.iter().map(|((id, title), _)| format!("<a href=\"#{id}\">{}</a>", escape(title))).collect();
    let body: String = sections.iter().map(|(_, html)| html.as_str()).collect();
    let html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<title>wmr report: {}</title>\n<style>{CSS}</style>\n</head>\n<body>\n<header><h1>wmr report: <code>{}</code></h1><nav>{}</nav></header>\n<main>\n{body}</main>\n<footer>Made by {} from {}; every figure is inline SVG, nothing is fetched.</footer>\n</body>\n</html>\n",
        escape(name),
        escape(name),
        nav.join(" · "),
        escape(&table.manifest.tool),
        escape(&table.display_name()),
    );
    Ok(Report { html, notes: ctx.notes, simulations: ctx.simulations })
}

const CSS: &str = "
body { font-family: system-ui, 'Segoe UI', Helvetica, Arial, sans-serif; color: #1a1a1a; margin: 0; background: #fafafa; }
header { background: #222; color: #fff; padding: 12px 24px; position: sticky; top: 0; z-index: 1; }
header h1 { font-size: 20px; margin: 0 0 4px 0; }
header nav a { color: #cde; font-size: 13px; text-decoration: none; }
main { max-width: 1360px; margin: 0 auto; padding: 8px 24px 32px; }
section { background: #fff; border: 1px solid #ddd; border-radius: 6px; margin: 18px 0; padding: 4px 18px 14px; }
h2 { font-size: 18px; border-bottom: 2px solid #eee; padding-bottom: 4px; }
h3 { font-size: 15px; margin: 14px 0 6px; }
p.lead { font-size: 15px; }
p.note { color: #555; font-size: 13px; }
table.results { border-collapse: collapse; margin: 6px 0 14px; font-size: 13px; font-variant-numeric: tabular-nums; }
table.results th, table.results td { border-bottom: 1px solid #e4e4e4; padding: 3px 10px; text-align: right; }
table.results th:first-child, table.results td:first-child { text-align: left; }
table.results td.best { font-weight: 700; background: #e3f1e0; }
table.results td.best::after { content: ' \u{25BC}'; font-size: 9px; color: #2a7a2a; }
table.results td.winner { font-weight: 700; }
table.results td.at-bound { background: #fdf1e0; }
table.worst td { white-space: nowrap; }
div.wide { overflow-x: auto; }
table.claims td.holds { color: #1e6b1e; font-weight: 700; }
table.claims td.fails { color: #a01515; font-weight: 700; }
table.claims td.partly { color: #8a4b00; font-weight: 700; }
table.chosen td.params { white-space: nowrap; text-align: left; font-size: 12px; }
.bound { font-size: 10px; color: #8a4b00; background: #fbe1bd; border-radius: 3px; padding: 0 4px; margin-left: 2px; white-space: nowrap; }
.charts { display: flex; flex-wrap: wrap; gap: 10px; }
.charts figure { margin: 0; border: 1px solid #eee; }
.charts figure figcaption { font-size: 12px; color: #555; padding: 2px 6px 4px; max-width: 420px; box-sizing: border-box; }
.legend { font-size: 13px; }
.key { margin-right: 16px; white-space: nowrap; }
.swatch { display: inline-block; width: 22px; margin-right: 5px; vertical-align: middle; }
.hatch { display: inline-block; width: 18px; height: 12px; vertical-align: middle; margin-right: 5px; border: 1px solid #999; }
.hatch.all { background: repeating-linear-gradient(45deg, #b00020 0 2px, #d0d0d0 2px 6px); }
.hatch.some { background: repeating-linear-gradient(45deg, #b00020 0 1px, #3b8c8c 1px 6px); }
.hatch.none { background: #fff; }
pre { background: #f4f4f4; padding: 8px; font-size: 12px; overflow-x: auto; }
footer { color: #777; font-size: 12px; text-align: center; padding: 12px; }
code { font-size: 90%; }
";

fn section_open(id: &str) -> String {
    let title = SECTIONS.iter().find(|(i, _)| *i == id).map_or(id, |(_, t)| *t);
    format!("<section id=\"{id}\">\n<h2>{}</h2>\n", escape(title))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_interpolate() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(quantile(&v, 0.5), 2.5);
        assert_eq!(quantile(&v, 0.0), 1.0);
        assert_eq!(quantile(&v, 1.0), 4.0);
        assert_eq!(quantile(&[7.0], 0.25), 7.0);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn units_come_from_the_parameter_table() {
        assert_eq!(parameter_unit("surface.lambda[0]"), "1/s^(1−α)");
        assert_eq!(parameter_unit("reaching.k2[1]"), "rad/s³");
        assert_eq!(parameter_unit("initial.pose[2]"), "rad");
        assert_eq!(parameter_unit("plant.mass"), "kg");
        assert_eq!(parameter_unit("surface.alpha"), "");
        assert_eq!(with_unit("fault_onset", &parameter_unit("fault.onset")), "fault_onset (s)");
        assert_eq!(metric_unit("ise_x"), "m²·s");
    }

    #[test]
    fn axes_are_exact_or_binned() {
        let a = Axis::of([0.5, 0.2, 0.5, 0.9].into_iter()).unwrap();
        assert_eq!(a.centers, [0.2, 0.5, 0.9]);
        assert_eq!(a.position(0.9), Some(2));
        assert_eq!(a.position(0.3), None);
        let lin: Vec<f64> = (0..37).map(|k| 0.05 + 0.025 * f64::from(k)).collect();
        assert_eq!(Axis::of(lin.iter().copied()).unwrap().len(), 37, "a linspace axis stays exact");
        let with_zero = std::iter::once(0.0).chain(lin.iter().copied());
        assert_eq!(Axis::of(with_zero).unwrap().len(), 38, "and so with the α = 0 of integral presets");
        let random: Vec<f64> = (0..50).map(|k| f64::from(k * k)).collect();
        let b = Axis::of(random.iter().copied()).unwrap();
        assert_eq!(b.len(), Axis::BINS);
        assert_eq!(b.position(0.0), Some(0));
        assert_eq!(b.position(2401.0), Some(Axis::BINS - 1));
        assert!(Axis::of([1.0, 1.0].into_iter()).is_none());
    }

    #[test]
    fn axes_are_labelled_in_the_paper_s_symbols() {
        assert_eq!(axis_label("surface_alpha", "surface.alpha"), "α — surface_alpha");
        assert_eq!(axis_label("surface_lambda_v", "surface.lambda[0]"), "λ_v (1/s^(1−α)) — surface_lambda_v");
        assert_eq!(axis_label("plant_mass", "plant.mass"), "plant_mass (kg)");
        let ticks = Axis::of((0..5).map(|k| -0.5 + 0.25 * f64::from(k)).chain([0.1 - 0.1])).unwrap();
        assert!(ticks.labels.contains(&"0".to_owned()), "{:?}", ticks.labels);
        let linspace = Axis::of((0..=4).map(|k| 0.1 * f64::from(k) - 0.2)).unwrap();
        assert!(linspace.labels.iter().all(|l| !l.contains("e-17")), "{:?}", linspace.labels);
    }

    #[test]
    fn html_is_escaped() {
        assert_eq!(escape("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
        assert_eq!(preset_label("fosmc-sta"), "FOSMC+STA");
        assert_eq!(preset_label("other"), "other");
    }
}
