//! The integration-step check: re-runs rows of a table at half the integration step with
//! the control period held fixed, and marks the runs whose status or metrics change
//! beyond a tolerance as integration-sensitive — a numerical artefact, not the dynamics.
//!
//! Holding `h_c` fixed is what makes the comparison mean something: the controller then
//! computes at the same instants from the same law, and only the plant's integration
//! between them is refined (docs/model.md §10.1). Every diverged row is checked (a
//! divergence is the answer most likely to be an artefact), and `sample` completed rows
//! evenly spaced through the table, so the check costs a bounded number of runs whatever
//! the table's size.

use rayon::prelude::*;

use wmr_model::METRICS;
use wmr_scenario::scenario::Scenario;
use wmr_scenario::simulation::{RunRecord, Status, Workspace, simulate};
use wmr_store::table::ResultsTable;

use super::compare::relative_difference;
use super::replay::{self, ReplayError};

/// What to check and how strictly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCheckOptions {
    /// Completed rows to check besides every diverged one.
    pub sample: usize,
    /// A metric is sensitive when it moves by more than `rtol` relative (time metrics:
    /// plus one integration step, their resolution).
    pub rtol: f64,
}

impl Default for StepCheckOptions {
    fn default() -> Self {
        Self { sample: 32, rtol: 1e-3 }
    }
}

/// One checked row.
#[derive(Debug, Clone, PartialEq)]
pub struct Checked {
    /// Row position in the table.
    pub row: usize,
    /// Its run index.
    pub index: u64,
    /// Its run id.
    pub run_id: String,
    /// The integration step of the row, s.
    pub step: f64,
    /// Its status in the table.
    pub status: String,
    /// The status at half the step.
    pub status_half_step: Status,
    /// When it diverged, in the table and at half the step.
    pub diverged_at: (Option<f64>, Option<f64>),
    /// The metric that moved most, relative to its tolerance, and its relative change
    /// (`∞` when it is defined at one step and not at the other).
    pub largest_change: Option<(&'static str, f64)>,
    /// Every metric beyond its tolerance, with its relative change.
    pub beyond: Vec<(&'static str, f64)>,
    /// The status or the divergence phase changed, or a metric moved beyond its
    /// tolerance. (A run that diverges at both steps is not sensitive however its
    /// divergence time moves: the blow-up is the dynamics, its last milliseconds are not.)
    pub sensitive: bool,
}

/// The rows of `table` the check re-runs: every diverged row, then `sample` completed
/// rows at evenly spaced positions among the completed ones.
pub fn rows_to_check(table: &ResultsTable, sample: usize) -> Vec<usize> {
    let mut rows: Vec<usize> = (0..table.len()).filter(|&i| table.status(i) == "diverged").collect();
    let ok: Vec<usize> = (0..table.len()).filter(|&i| table.status(i) == "ok").collect();
    let take = sample.min(ok.len());
    rows.extend((0..take).map(|k| ok[k * ok.len() / take]));
    rows
}

/// `scenario` at half its integration step with its control period held fixed.
pub fn at_half_step(scenario: &Scenario) -> Scenario {
    let mut s = *scenario;
    s.control.period = Some(scenario.control.period_for(scenario.solver.step));
    s.solver.step = scenario.solver.step / 2.0;
    s
}

fn relative(a: f64, b: f64) -> f64 {
    relative_difference(Some(a), Some(b)).unwrap_or(0.0)
}

/// Compares a row with its run at half the step.
fn compare(table: &ResultsTable, row: usize, step: f64, half: &RunRecord, rtol: f64) -> Checked {
    let status = table.status(row).to_owned();
    let diverged_at = (table.float("diverged_at").and_then(|c| c[row]), half.divergence.map(|d| d.at));
    let mut largest: Option<(&'static str, f64, f64)> = None;
    let mut beyond = Vec::new();
    if let Some(values) = half.metrics.map(|m| m.values()) {
        for (m, h) in METRICS.iter().zip(values) {
            let Some(column) = table.float(m.name) else { continue };
            let resolution = if m.unit == "s" { step } else { 0.0 };
            let (change, over) = match (column[row], h) {
                (Some(a), Some(b)) => {
                    let r = relative(a, b);
                    (r, (a - b).abs() > rtol * a.abs().max(b.abs()) + resolution)
                }
                (None, None) => continue,
                _ => (f64::INFINITY, true),
            };
            if over {
                beyond.push((m.name, change));
            }
            // Rank by the change over its tolerance, so a time metric's one-step jitter does
            // not hide an error integral that moved.
            let score = change / rtol.max(f64::MIN_POSITIVE);
            if largest.is_none_or(|(_, _, s)| score > s) {
                largest = Some((m.name, change, score));
            }
        }
    }
    let status_changed = status != half.status.as_str();
    let phase = table.text_at("divergence_phase", row);
    let phase_changed = half.divergence.is_some_and(|d| !phase.is_empty() && d.phase.as_str() != phase);
    Checked {
        row,
        index: table.index(row),
        run_id: table.run_id(row).to_owned(),
        step,
        status,
        status_half_step: half.status,
        diverged_at,
        largest_change: largest.map(|(m, c, _)| (m, c)),
        sensitive: status_changed || phase_changed || !beyond.is_empty(),
        beyond,
    }
}

/// Re-runs the rows of [`rows_to_check`] at half the step (in parallel on the current
/// rayon pool) and compares; in row order.
pub fn check_step(table: &ResultsTable, options: StepCheckOptions) -> Result<Vec<Checked>, ReplayError> {
    let origin = replay::origin_of(table)?;
    let rows = rows_to_check(table, options.sample);
    let scenarios: Vec<(usize, Scenario)> =
        rows.iter().map(|&row| Ok((row, replay::scenario_of(table, &origin, row)?))).collect::<Result<_, _>>()?;
    let mut checked: Vec<Checked> = scenarios
        .par_iter()
        .map_init(Workspace::default, |workspace, (row, scenario)| {
            let half = match at_half_step(scenario).resolve() {
                Ok(s) => simulate(&s, workspace),
                Err(e) => RunRecord::failed(e.to_string()),
            };
            compare(table, *row, scenario.solver.step, &half, options.rtol)
        })
        .collect();
    checked.sort_by_key(|c| c.row);
    Ok(checked)
}

/// The check as CSV: one line per checked row.
pub fn to_csv(checked: &[Checked]) -> String {
    let number = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v}"));
    let mut out = String::from(
        "index,run_id,step,status,status_half_step,diverged_at,diverged_at_half_step,largest_change_metric,largest_change,integration_sensitive\n",
    );
    for c in checked {
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            c.index,
            c.run_id,
            c.step,
            c.status,
            c.status_half_step.as_str(),
            number(c.diverged_at.0),
            number(c.diverged_at.1),
            c.largest_change.map_or("", |(m, _)| m),
            number(c.largest_change.map(|(_, v)| v)),
            c.sensitive
        ));
    }
    out
}

/// Per metric: the checked runs in which it moved beyond its tolerance and its largest
/// relative change among them, in the order of the metrics table; metrics that never
/// moved beyond it are left out.
pub fn by_metric(checked: &[Checked]) -> Vec<(&'static str, usize, f64)> {
    METRICS
        .iter()
        .filter_map(|m| {
            let changes: Vec<f64> =
                checked.iter().flat_map(|c| c.beyond.iter()).filter(|(n, _)| *n == m.name).map(|(_, v)| *v).collect();
            (!changes.is_empty()).then(|| (m.name, changes.len(), changes.iter().copied().fold(0.0, f64::max)))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_step_keeps_the_control_period() {
        let s = Scenario::default();
        let h = at_half_step(&s);
        assert_eq!(h.solver.step, s.solver.step / 2.0);
        assert_eq!(h.control.period, Some(s.solver.step));
        assert_eq!(h.control.steps_per_period(h.solver.step), 2);
        let mut sampled = Scenario::default();
        sampled.control.period = Some(0.005);
        assert_eq!(at_half_step(&sampled).control.period, Some(0.005));
        assert!(at_half_step(&sampled).resolve().is_ok());
    }

    #[test]
    fn relative_changes() {
        assert_eq!(relative(0.0, 0.0), 0.0);
        assert!((relative(1.0, 1.001) - 0.001 / 1.001).abs() < 1e-15);
    }
}
