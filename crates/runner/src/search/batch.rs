//! The runs a search asks for in one step, evaluated the way every search evaluates
//! them: a run whose row is already in the journal (same index, same run id) is replayed
//! from it; a scenario met before in this process is copied; the rest are simulated in
//! parallel and their rows go to the folder's sink. Because a search's next step depends
//! only on these outcomes, a resumed search walks through its finished steps without
//! simulating anything and picks up where it was stopped.

use std::collections::HashMap;
use std::sync::Mutex;
use std::sync::atomic::AtomicBool;

use wmr_model::{METRICS, Named, NoProbe};
use wmr_scenario::scenario::{Scenario, ScenarioError};
use wmr_scenario::simulation::{Limits, RunRecord, Status, Workspace, simulate_within};

use crate::run::execute::{ExecuteError, ExecuteOptions, Runs, execute_runs};
use crate::run::folder::KnownRun;
use crate::run::rows::{ParamColumn, ResultRow, RowSink, RowsError};

/// One run a search asks for, with the tags its row carries.
#[derive(Debug, Clone)]
pub struct Asked {
    /// Its run index: fixed by the search's own numbering, so that a resumed search asks
    /// for the same runs under the same indices.
    pub index: u64,
    /// Its scenario (an error for a point the parameters refuse: a `failed` row).
    pub scenario: Result<Scenario, ScenarioError>,
    /// The row's `block` (the controller, for a search per controller).
    pub block: String,
    /// The row's `generation`.
    pub generation: Option<u32>,
    /// The row's `evaluation`.
    pub evaluation: Option<u32>,
    /// The row's `design_sample`.
    pub sample: Option<u32>,
    /// The row's `design_role`.
    pub role: Option<String>,
}

/// What a search learns from one run: its status and the values of the metrics it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct Outcome {
    /// The run's status.
    pub status: Status,
    /// The values of the search's metrics, in order; `None` when the run has none (not
    /// `ok`, or a metric without a value such as a post-fault metric without a fault).
    pub values: Vec<Option<f64>>,
    /// When the run diverged, the time in s.
    pub diverged_at: Option<f64>,
}

/// Evaluates the steps of one search (see the [module documentation](self)).
pub struct Evaluator<'a> {
    known: HashMap<u64, KnownRun>,
    metrics: Vec<usize>,
    columns: &'a [ParamColumn],
    options: ExecuteOptions<'a>,
    stop: &'a AtomicBool,
    cache: Mutex<HashMap<String, RunRecord>>,
    /// Runs simulated by this process.
    pub simulated: usize,
    /// Runs replayed from the journal.
    pub replayed: usize,
}

impl<'a> Evaluator<'a> {
    /// An evaluator reading the metrics `metrics` (names of [`METRICS`]), replaying from
    /// `known` (the folder's journal), writing rows with the parameter `columns`.
    pub fn new(
        known: HashMap<u64, KnownRun>,
        metrics: &[&str],
        columns: &'a [ParamColumn],
        options: ExecuteOptions<'a>,
        stop: &'a AtomicBool,
    ) -> Self {
        let metrics = metrics
            .iter()
            .map(|m| METRICS.iter().position(|d| d.name == *m).expect("the search checked its metric names"))
            .collect();
        Self { known, metrics, columns, options, stop, cache: Mutex::new(HashMap::new()), simulated: 0, replayed: 0 }
    }

    /// Distinct scenarios simulated so far.
    pub fn distinct(&self) -> usize {
        self.cache.lock().map_or(0, |c| c.len())
    }

    fn outcome_of(&self, record: &RunRecord) -> Outcome {
        let values = self
            .metrics
            .iter()
            .map(|&k| {
                record
                    .metrics
                    .as_ref()
                    .and_then(|m| m.values()[k])
                    .filter(|v| v.is_finite() && record.status == Status::Ok)
            })
            .collect();
        let diverged_at = (record.status == Status::Diverged).then_some(record.end_time);
        Outcome { status: record.status, values, diverged_at }
    }

    /// The outcomes of `asked`, in order; `None` when the search was interrupted before
    /// every run finished (the finished ones are in the sink, the rest run on resume).
    pub fn evaluate(&mut self, asked: &[Asked], sink: &mut dyn RowSink) -> Result<Option<Vec<Outcome>>, ExecuteError> {
        let mut outcomes: Vec<Option<Outcome>> = vec![None; asked.len()];
        let mut todo = Vec::new();
        for (k, a) in asked.iter().enumerate() {
            let id = a.scenario.as_ref().map(Scenario::run_id).unwrap_or_default();
            match self.known.get(&a.index) {
                Some(known) if known.run_id == id => {
                    let status = Status::from_name(&known.status).unwrap_or(Status::Failed);
                    let mut values = known.values.clone();
                    values.resize(self.metrics.len(), None);
                    outcomes[k] = Some(Outcome { status, values, diverged_at: None });
                    self.replayed += 1;
                }
                _ => todo.push(k),
            }
        }
        if !todo.is_empty() {
            let runs = AskedRuns { asked, todo: &todo, columns: self.columns, cache: &self.cache };
            let indices = todo.iter().map(|&k| asked[k].index).collect();
            let mut recording = Recording { sink, indices, rows: Vec::with_capacity(todo.len()) };
            let summary = execute_runs(&runs, &mut recording, self.options, self.stop, &mut ())?;
            self.simulated += summary.written;
            if summary.interrupted {
                return Ok(None);
            }
            for (position, record) in recording.rows {
                let k = todo[position];
                outcomes[k] = Some(self.outcome_of(&record));
                self.known.insert(
                    asked[k].index,
                    KnownRun {
                        run_id: asked[k].scenario.as_ref().map(Scenario::run_id).unwrap_or_default(),
                        status: record.status.name().into_owned(),
                        phase: record.divergence.map(|d| d.phase),
                        values: outcomes[k].as_ref().map(|o| o.values.clone()).unwrap_or_default(),
                    },
                );
            }
        }
        Ok(outcomes.into_iter().collect())
    }
}

/// The runs of one step not in the journal, as the executor sees them.
struct AskedRuns<'a> {
    asked: &'a [Asked],
    todo: &'a [usize],
    columns: &'a [ParamColumn],
    cache: &'a Mutex<HashMap<String, RunRecord>>,
}

impl Runs for AskedRuns<'_> {
    fn len(&self) -> usize {
        self.todo.len()
    }

    fn run(&self, position: usize, workspace: &mut Workspace, limits: Limits<'_>) -> Option<ResultRow> {
        let a = &self.asked[self.todo[position]];
        let (run_id, preset, trajectory, params, record) = match &a.scenario {
            Ok(s) => {
                let id = s.run_id();
                let cached = self.cache.lock().ok().and_then(|c| c.get(&id).cloned());
                let record = match cached {
                    Some(record) => record,
                    None => {
                        let record = simulate_within(s, workspace, &mut NoProbe, limits)?;
                        if let Ok(mut c) = self.cache.lock() {
                            c.insert(id.clone(), record.clone());
                        }
                        record
                    }
                };
                let params = self.columns.iter().map(|c| c.extract(s)).collect();
                (id, s.preset.name().into_owned(), s.trajectory.name().into_owned(), params, record)
            }
            Err(e) => (
                String::new(),
                String::new(),
                String::new(),
                self.columns.iter().map(ParamColumn::null).collect(),
                RunRecord::failed(e.to_string()),
            ),
        };
        Some(ResultRow {
            // The position within the step travels in the index until the row is
            // recorded (see `Recording`); the executor orders rows by it.
            index: position as u64,
            run_id,
            block: a.block.clone(),
            replicate: 0,
            design_role: a.role.clone(),
            design_sample: a.sample,
            generation: a.generation,
            evaluation: a.evaluation,
            preset,
            trajectory,
            params,
            record,
        })
    }
}

/// Rows of one step into the folder's sink with their run index, keeping each record for
/// the search.
struct Recording<'a> {
    sink: &'a mut dyn RowSink,
    /// The run index of each position of the step.
    indices: Vec<u64>,
    rows: Vec<(usize, RunRecord)>,
}

impl RowSink for Recording<'_> {
    fn push(&mut self, mut row: ResultRow) -> Result<(), RowsError> {
        let position = row.index as usize;
        self.rows.push((position, row.record.clone()));
        row.index = self.indices[position];
        self.sink.push(row)
    }

    fn tick(&mut self) -> Result<(), RowsError> {
        self.sink.tick()
    }
}
