//! Parallel execution of a sweep: runs are simulated on a rayon pool, taken in index
//! order by the workers, and handed, in index order, to one [`RowSink`]. The parallel
//! part is pure; only the calling thread writes. Progress is reported as events to a
//! [`Progress`] on the calling thread; how it looks is the binary's business.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use wmr_model::Named;

use crate::output::{ParamColumn, ResultRow};
use crate::simulation::{RunRecord, Status, Workspace, simulate};
use crate::sweep::Sweep;

/// Where finished rows go, in index order.
pub trait RowSink {
    /// Takes one row.
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()>;
}

impl RowSink for crate::output::ResultsWriter {
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()> {
        crate::output::ResultsWriter::push(self, row).map_err(Into::into)
    }
}

impl RowSink for Vec<ResultRow> {
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()> {
        Vec::push(self, row);
        Ok(())
    }
}

/// Receives the progress of a sweep as events, on the calling thread of [`execute`]; the
/// binary draws a bar or writes log lines from them, the library never prints.
pub trait Progress {
    /// The sweep starts: `total` runs on `threads` workers.
    fn started(&mut self, _total: usize, _threads: usize) {}
    /// Run `row.index` finished (rows arrive in the order runs finish, not by index).
    fn finished(&mut self, _row: &ResultRow) {}
    /// Called about ten times a second while runs are in flight.
    fn tick(&mut self) {}
    /// The sweep ended (completed or stopped).
    fn ended(&mut self, _summary: &Summary) {}
}

/// Progress that nobody watches.
impl Progress for () {}

/// Options of [`execute`].
#[derive(Debug, Clone, Copy)]
pub struct ExecuteOptions {
    /// Worker threads; 0 for one per core.
    pub threads: usize,
}

/// What a sweep execution did.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Runs in the sweep.
    pub total: usize,
    /// Rows written.
    pub written: usize,
    /// Rows per status, in the order of [`Status::ALL`].
    pub counts: [usize; 3],
    /// True if the run stopped early on request.
    pub interrupted: bool,
    /// Wall time in s.
    pub elapsed: f64,
    /// Worker threads used.
    pub threads: usize,
}

/// The row of run `index`.
pub fn run_one(sweep: &Sweep, columns: &[ParamColumn], index: usize, workspace: &mut Workspace) -> ResultRow {
    let point = sweep.point(index);
    let block = sweep.blocks[point.block].name.clone();
    match sweep.scenario_at(&point) {
        Ok(scenario) => {
            let record = simulate(&scenario, workspace);
            ResultRow {
                index: index as u64,
                run_id: scenario.run_id(),
                block,
                replicate: point.replicate,
                preset: scenario.preset.name().into_owned(),
                trajectory: scenario.trajectory.name().into_owned(),
                params: columns.iter().map(|c| c.extract(&scenario)).collect(),
                record,
            }
        }
        Err(e) => ResultRow {
            index: index as u64,
            run_id: String::new(),
            block,
            replicate: point.replicate,
            preset: String::new(),
            trajectory: String::new(),
            params: columns.iter().map(ParamColumn::null).collect(),
            record: RunRecord::failed(e.to_string()),
        },
    }
}

/// How far ahead of the writer a worker may start runs (bounds the reorder buffer).
const WINDOW: usize = 4096;

/// Runs every scenario of `sweep` (indices `0..len()`), handing rows to `sink` in
/// index order.
///
/// Workers take indices in increasing order from a shared counter, so the runs started
/// are always a prefix `0..k`. Once `stop` is set no new run starts, the runs in flight
/// finish, and every finished run is handed to the sink: an interrupted sweep leaves
/// exactly the rows `0..k`.
pub fn execute(
    sweep: &Sweep,
    columns: &[ParamColumn],
    sink: &mut dyn RowSink,
    options: ExecuteOptions,
    stop: &AtomicBool,
    progress: &mut dyn Progress,
) -> anyhow::Result<Summary> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(options.threads).build()?;
    let threads = pool.current_num_threads();
    let total = sweep.len();
    let start = Instant::now();
    progress.started(total, threads);

    let next = AtomicUsize::new(0);
    let written = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let halted = || stop.load(Ordering::Relaxed) || abort.load(Ordering::Relaxed);
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, ResultRow)>(4 * threads.max(1));
    let mut counts = [0usize; 3];
    let mut done = 0usize;

    let result: anyhow::Result<()> = std::thread::scope(|scope| {
        let (next, written, halted) = (&next, &written, &halted);
        scope.spawn(move || {
            pool.scope(|workers| {
                for _ in 0..threads {
                    let tx = tx.clone();
                    workers.spawn(move |_| {
                        let mut workspace = Workspace::default();
                        while !halted() {
                            let i = next.fetch_add(1, Ordering::Relaxed);
                            if i >= total {
                                break;
                            }
                            // Backpressure: stay within WINDOW of the writer. A run given up
                            // here lies above every run in flight, so the finished runs
                            // remain a prefix.
                            while i >= written.load(Ordering::Relaxed) + WINDOW {
                                if halted() {
                                    return;
                                }
                                std::thread::sleep(Duration::from_millis(1));
                            }
                            let row = run_one(sweep, columns, i, &mut workspace);
                            if tx.send((i, row)).is_err() {
                                return;
                            }
                        }
                    });
                }
            });
            drop(tx);
        });

        let mut pending = BTreeMap::new();
        let mut outcome = Ok(());
        loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok((i, row)) => {
                    counts[Status::ALL.iter().position(|s| *s == row.record.status).expect("known status")] += 1;
                    done += 1;
                    progress.finished(&row);
                    pending.insert(i, row);
                    let mut w = written.load(Ordering::Relaxed);
                    while let Some(row) = pending.remove(&w) {
                        if outcome.is_ok()
                            && let Err(e) = sink.push(row)
                        {
                            outcome = Err(e);
                            abort.store(true, Ordering::Relaxed);
                        }
                        w += 1;
                    }
                    written.store(w, Ordering::Relaxed);
                }
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
            }
            progress.tick();
        }
        // Not reached in practice (finished runs form a prefix); kept so no finished
        // run is ever dropped.
        for (_, row) in std::mem::take(&mut pending) {
            if outcome.is_ok() {
                outcome = sink.push(row);
            }
        }
        outcome
    });
    result?;
    let summary = Summary {
        total,
        written: done,
        counts,
        interrupted: done < total,
        elapsed: start.elapsed().as_secs_f64(),
        threads,
    };
    progress.ended(&summary);
    Ok(summary)
}
