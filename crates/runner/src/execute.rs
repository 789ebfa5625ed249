//! Parallel execution of a sweep: runs are simulated on a rayon pool in chunks of
//! consecutive indices and handed, in index order, to one [`RowSink`]. The parallel
//! part is pure; only the calling thread writes. Progress goes to stderr as a bar on a
//! terminal, as periodic log lines otherwise, or nowhere.

use std::io::IsTerminal;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;

use crate::output::{ParamColumn, ResultRow};
use crate::simulation::{simulate, RunRecord, Status, Workspace};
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

/// Runs per chunk: rows are written after each chunk, in order.
const CHUNK: usize = 512;

/// The row of run `index`.
pub fn run_one(sweep: &Sweep, columns: &[ParamColumn], index: usize, workspace: &mut Workspace) -> ResultRow {
    let point = sweep.point(index);
    let block = sweep.blocks[point.block].name.clone();
    match sweep.scenario(index) {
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
    }
}

struct Counters {
    done: AtomicUsize,
    diverged: AtomicUsize,
    failed: AtomicUsize,
}

fn line(total: usize, done: usize, diverged: usize, failed: usize, elapsed: f64) -> String {
    let rate = done as f64 / elapsed.max(1e-9);
    let eta = if done > 0 { (total - done) as f64 / rate } else { f64::NAN };
    format!(
        "wmr: {done}/{total} runs ({:.0}%), {rate:.1} runs/s, ETA {}, {diverged} diverged, {failed} failed",
        100.0 * done as f64 / total.max(1) as f64,
        if eta.is_finite() { format!("{eta:.0} s") } else { "?".into() }
    )
}

/// Runs every scenario of `sweep` (indices `0..len()`), handing rows to `sink` in
/// index order. Stops starting new runs once `stop` is set; the runs already finished
/// are still written.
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
    let counters = Counters { done: AtomicUsize::new(0), diverged: AtomicUsize::new(0), failed: AtomicUsize::new(0) };
    let terminal = std::io::stderr().is_terminal();
    let mode = match options.progress {
        Progress::Auto if terminal => None,
        Progress::Auto => Some(Duration::from_secs(10)),
        other => match other {
            Progress::Log(d) => Some(d),
            _ => Some(Duration::MAX),
        },
    };
    let bar = if mode.is_none() {
        let bar = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
        bar.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {wide_bar} {pos}/{len} runs  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("valid template"),
        );
        bar.set_message("0 diverged, 0 failed");
        bar.enable_steady_tick(Duration::from_millis(200));
        bar
    } else {
        ProgressBar::hidden()
    };
    let finished = AtomicBool::new(false);
    let mut counts = [0usize; 3];
    let mut written = 0;

    let result: anyhow::Result<()> = std::thread::scope(|scope| {
        if let Some(interval) = mode.filter(|d| *d != Duration::MAX) {
            let (counters, finished) = (&counters, &finished);
            scope.spawn(move || {
                let mut last = Instant::now();
                while !finished.load(Ordering::Relaxed) {
                    std::thread::sleep(Duration::from_millis(50).min(interval));
                    if last.elapsed() >= interval {
                        last = Instant::now();
                        eprintln!(
                            "{}",
                            line(
                                total,
                                counters.done.load(Ordering::Relaxed),
                                counters.diverged.load(Ordering::Relaxed),
                                counters.failed.load(Ordering::Relaxed),
                                start.elapsed().as_secs_f64()
                            )
                        );
                    }
                }
            });
        }
        let outcome = (|| {
            for chunk_start in (0..total).step_by(CHUNK) {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let chunk_end = (chunk_start + CHUNK).min(total);
                let rows: Vec<Option<ResultRow>> = pool.install(|| {
                    (chunk_start..chunk_end)
                        .into_par_iter()
                        .map_init(Workspace::default, |ws, i| {
                            if stop.load(Ordering::Relaxed) {
                                return None;
                            }
                            let row = run_one(sweep, columns, i, ws);
                            match row.record.status {
                                Status::Diverged => counters.diverged.fetch_add(1, Ordering::Relaxed),
                                Status::Failed => counters.failed.fetch_add(1, Ordering::Relaxed),
                                Status::Ok => 0,
                            };
                            counters.done.fetch_add(1, Ordering::Relaxed);
                            bar.inc(1);
                            Some(row)
                        })
                        .collect()
                });
                for row in rows.into_iter().flatten() {
                    counts[Status::ALL.iter().position(|s| *s == row.record.status).expect("known")] += 1;
                    written += 1;
                    sink.push(row)?;
                }
                bar.set_message(format!("{} diverged, {} failed", counts[1], counts[2]));
            }
            Ok(())
        })();
        finished.store(true, Ordering::Relaxed);
        outcome
    });
    bar.finish_and_clear();
    result?;
    let summary = Summary {
        total,
        written,
        counts,
        interrupted: written < total,
        elapsed: start.elapsed().as_secs_f64(),
        threads,
    };
    if options.progress != Progress::Quiet {
        eprintln!("{}", line(total, written, counts[1], counts[2], summary.elapsed));
    }
    Ok(summary)
}
