//! Parallel execution of a sweep: runs are simulated on a rayon pool, taken in index
//! order by the workers, and handed, in index order, to one [`RowSink`]. The parallel
//! part is pure; only the calling thread writes. Progress goes to stderr as a bar on a
//! terminal, as periodic log lines otherwise, or nowhere.

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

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

/// How progress is reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// A bar when stderr is a terminal, log lines every few seconds otherwise.
    Auto,
    /// Log lines every `interval`.
    Log(Duration),
    /// Nothing.
    Quiet,
}

/// Options of [`execute`].
#[derive(Debug, Clone, Copy)]
pub struct ExecuteOptions {
    /// Worker threads; 0 for one per core.
    pub threads: usize,
    /// Progress reporting.
    pub progress: Progress,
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

/// The row of run `index` and the run's relative cost.
fn run_one(sweep: &Sweep, columns: &[ParamColumn], index: usize, workspace: &mut Workspace) -> (ResultRow, f64) {
    let point = sweep.point(index);
    let block = sweep.blocks[point.block].name.clone();
    let scenario = sweep.scenario_at(&point);
    let cost = scenario.as_ref().map_or(0.0, |s| s.relative_cost());
    let row = match scenario {
        Ok(scenario) => {
            let record = simulate(&scenario, workspace);
            let tree = scenario.to_tree();
            ResultRow {
                index: index as u64,
                run_id: scenario.run_id(),
                block,
                replicate: point.replicate,
                preset: scenario.preset.name().to_owned(),
                trajectory: scenario.trajectory.name().to_owned(),
                params: columns.iter().map(|c| c.extract(&tree)).collect(),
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
            params: columns.iter().map(|c| c.extract(&serde_json::Value::Null)).collect(),
            record: RunRecord::failed(e.to_string()),
        },
    };
    (row, cost)
}

/// Progress of a sweep, for the bar's message and the log lines.
struct Tally {
    total: usize,
    done: usize,
    diverged: usize,
    failed: usize,
    /// Total and finished work, in the units of `Scenario::relative_cost`.
    work: (f64, f64),
}

/// Rate, time left and failures, as shown after the bar or in a log line. Time left is
/// the elapsed time scaled by the work left (a fractional run weighs far more than an
/// integral one), not by the runs left.
fn status(t: &Tally, elapsed: f64) -> String {
    let rate = t.done as f64 / elapsed.max(1e-9);
    let (total_work, done_work) = t.work;
    let eta = if done_work > 0.0 { elapsed * (total_work - done_work).max(0.0) / done_work } else { f64::NAN };
    let (diverged, failed) = (t.diverged, t.failed);
    format!(
        "{rate:.1} runs/s, ETA {}, {diverged} diverged, {failed} failed",
        if eta.is_finite() { format!("{eta:.0} s") } else { "?".into() }
    )
}

fn line(t: &Tally, elapsed: f64) -> String {
    format!(
        "wmr: {}/{} runs ({:.0}%), {}",
        t.done,
        t.total,
        100.0 * t.done as f64 / t.total.max(1) as f64,
        status(t, elapsed)
    )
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
) -> anyhow::Result<Summary> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(options.threads).build()?;
    let threads = pool.current_num_threads();
    let total = sweep.len();
    let start = Instant::now();
    let log_every = match options.progress {
        Progress::Auto if std::io::stderr().is_terminal() => None,
        Progress::Auto => Some(Duration::from_secs(10)),
        Progress::Log(d) => Some(d),
        Progress::Quiet => Some(Duration::MAX),
    };
    let bar = match log_every {
        None => {
            let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs  {msg}")
                    .expect("valid template"),
            );
            bar.set_message("starting");
            bar.enable_steady_tick(Duration::from_millis(200));
            bar
        }
        Some(_) => ProgressBar::hidden(),
    };

    let next = AtomicUsize::new(0);
    let written = AtomicUsize::new(0);
    let abort = AtomicBool::new(false);
    let halted = || stop.load(Ordering::Relaxed) || abort.load(Ordering::Relaxed);
    let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, ResultRow, f64)>(4 * threads.max(1));
    let mut counts = [0usize; 3];
    let mut done = 0usize;
    let mut done_work = 0.0;
    let tally = |done: usize, counts: &[usize; 3], done_work: f64| Tally {
        total,
        done,
        diverged: counts[1],
        failed: counts[2],
        work: (sweep.work(), done_work),
    };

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
                            let (row, cost) = run_one(sweep, columns, i, &mut workspace);
                            if tx.send((i, row, cost)).is_err() {
                                return;
                            }
                        }
                    });
                }
            });
            drop(tx);
        });

        let mut pending = BTreeMap::new();
        let mut last_log = Instant::now();
        let mut last_message = Instant::now();
        let mut outcome = Ok(());
        loop {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok((i, row, cost)) => {
                    counts[Status::ALL.iter().position(|s| *s == row.record.status).expect("known status")] += 1;
                    done += 1;
                    done_work += cost;
                    bar.inc(1);
                    if last_message.elapsed() >= Duration::from_millis(250) {
                        last_message = Instant::now();
                        bar.set_message(status(&tally(done, &counts, done_work), start.elapsed().as_secs_f64()));
                    }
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
            if let Some(every) = log_every
                && last_log.elapsed() >= every
            {
                last_log = Instant::now();
                eprintln!("{}", line(&tally(done, &counts, done_work), start.elapsed().as_secs_f64()));
            }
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
    bar.finish_and_clear();
    result?;
    let summary = Summary {
        total,
        written: done,
        counts,
        interrupted: done < total,
        elapsed: start.elapsed().as_secs_f64(),
        threads,
    };
    if options.progress != Progress::Quiet {
        eprintln!("{}", line(&tally(done, &counts, done_work), summary.elapsed));
    }
    Ok(summary)
}
