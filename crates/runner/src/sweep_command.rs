//! `wmr sweep`: a sweep into an output folder that is never left corrupt and never loses
//! a finished run.
//!
//! The folder is locked for the whole sweep (one writer per folder; the kernel releases
//! the lock when the process dies). Finished rows go to the folder's journal
//! (`.journal/`), durable within two seconds; `runs.parquet` is written from the journal
//! only at the end, so a previous table stays untouched until the new sweep has
//! completed. An interrupted sweep (Ctrl-C, SIGTERM, `kill -9`, a lost machine)
//! continues with `--resume`, which recomputes nothing that finished; `--retry` re-runs
//! the rows of the given statuses.
//!
//! With `--shard I/N` (or inside a Slurm array job) the sweep runs one shard of a split
//! (see [`wmr_runner::shard`]) in its own folder `OUT/shards/I-of-N/`, with everything
//! above per shard; `wmr merge OUT` combines the shards.

use std::collections::HashMap;
use std::fs::File;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use parquet::file::reader::{FileReader, SerializedFileReader};
use serde_json::{Map, Value, json};
use wmr_model::Named;
use wmr_runner::cost::CostModel;
use wmr_runner::execute::{ExecuteOptions, Summary, execute};
use wmr_runner::journal::{Journal, JournalIdentity, OpenMode, Recovery, WriterOptions, schema_hash};
use wmr_runner::lock::FolderLock;
use wmr_runner::manifest::{MANIFEST_KEY, Manifest, Provenance, SWEEP_KEY, ShardInfo, build_id, spec_hash};
use wmr_runner::output::{JournalSink, param_columns, results_schema};
use wmr_runner::scenario::parse_overrides;
use wmr_runner::shard::{self, Shard, ShardPlan};
use wmr_runner::simulation::Status;
use wmr_runner::sweep::Sweep;

use crate::cli::SweepArgs;
use crate::progress::{Reporter, human};

/// The most worker threads a sweep may ask for.
pub const MAX_THREADS: usize = 1024;
/// The results table's name in an output folder.
const TABLE: &str = "runs.parquet";
/// Parquet metadata key of a table's state: `complete` or `interrupted`.
pub const STATUS_KEY: &str = wmr_runner::manifest::STATUS_KEY;
/// The CPUs Slurm gives each task (`--cpus-per-task`), the default of `--threads`.
pub const CPUS_VAR: &str = "SLURM_CPUS_PER_TASK";

/// One shard of a split sweep being run.
struct ShardRun {
    shard: Shard,
    range: Range<u64>,
    /// The output folder holding `shards/`.
    top: PathBuf,
}

/// The worker threads: `--threads`, else `SLURM_CPUS_PER_TASK` inside Slurm, else one
/// per core.
fn threads(args: &SweepArgs) -> Result<usize> {
    match args.threads {
        Some(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        Some(n) => bail!("--threads {n}: expected 1 to {MAX_THREADS} worker threads (default: one per core)"),
        None => match std::env::var(CPUS_VAR) {
            Ok(text) => match text.trim().parse::<usize>() {
                Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
                _ => bail!("{CPUS_VAR}={text}: expected 1 to {MAX_THREADS} CPUs per task (or pass --threads)"),
            },
            Err(_) => Ok(rayon::current_num_threads().min(MAX_THREADS)),
        },
    }
}

/// Runs `wmr sweep`.
pub fn sweep(args: SweepArgs) -> Result<ExitCode> {
    let explicit = args.shard.as_deref().map(Shard::parse).transpose()?;
    let from_slurm = shard::from_environment(|name| std::env::var(name).ok())?;
    let chosen = shard::resolve(explicit, from_slurm)?;
    let threads = threads(&args)?;
    let retry = args
        .retry
        .iter()
        .map(|s| Status::from_name(s).filter(|s| *s != Status::Ok))
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| anyhow::anyhow!("--retry: expected statuses among failed, diverged, timeout"))?;
    let overrides = parse_overrides(&args.set).map_err(|e| anyhow::anyhow!("{e}"))?;
    let sweep = Sweep::load(&args.spec, args.max_runs)?.with_overrides(overrides)?;
    let top = args.out.clone().unwrap_or_else(|| Path::new("results").join(&sweep.name));
    let (dir, run) = match chosen {
        None => (top.clone(), None),
        Some(shard) => {
            let plan = ShardPlan::new(&sweep, shard.count)?;
            let range = plan.range(shard);
            if top.exists() && !top.is_dir() {
                bail!("--out {}: not a folder", top.display());
            }
            match ShardPlan::read(&top)? {
                Some(stored) if !args.force => {
                    let differences = plan.differences(&stored);
                    if !differences.is_empty() {
                        bail!(
                            "{}: {}; use another --out, or pass --force to split this folder anew",
                            ShardPlan::path_in(&top).display(),
                            differences.join("; ")
                        );
                    }
                }
                _ => plan.write(&top)?,
            }
            (shard.dir_in(&top), Some(ShardRun { shard, range, top }))
        }
    };
    let created = create_folder(&dir)?;
    let result = in_folder(&args, &sweep, &dir, threads, &retry, run.as_ref());
    if result.is_err()
        && let Some(top) = created
    {
        // Leave no trace of a folder this sweep created for nothing.
        remove_if_unused(&dir, &top);
    }
    result
}

/// Creates `dir` and its missing parents; returns the topmost folder it created.
pub(crate) fn create_folder(dir: &Path) -> Result<Option<PathBuf>> {
    let mut top = None;
    let mut probe = Some(dir);
    while let Some(p) = probe {
        if p.as_os_str().is_empty() || p.exists() {
            break;
        }
        top = Some(p.to_owned());
        probe = p.parent();
    }
    if dir.exists() && !dir.is_dir() {
        bail!("--out {}: not a folder", dir.display());
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create the output folder {}", dir.display()))?;
    Ok(top)
}

/// Removes `dir` up to `top` if it holds nothing but the lock file.
pub(crate) fn remove_if_unused(dir: &Path, top: &Path) {
    let only_lock = std::fs::read_dir(dir)
        .map(|entries| entries.flatten().all(|e| e.file_name() == wmr_runner::lock::LOCK_FILE))
        .unwrap_or(false);
    if only_lock {
        let _ = std::fs::remove_file(dir.join(wmr_runner::lock::LOCK_FILE));
        let mut p = Some(dir);
        while let Some(d) = p {
            if std::fs::remove_dir(d).is_err() || d == top {
                break;
            }
            p = d.parent();
        }
    }
}

/// The state a results table declares (`complete` when it predates the key).
pub fn table_status(path: &Path) -> Result<String> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let reader = SerializedFileReader::new(file).with_context(|| format!("cannot read {}", path.display()))?;
    let status = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == STATUS_KEY).and_then(|k| k.value.clone()));
    Ok(status.unwrap_or_else(|| "complete".into()))
}

/// The manifest embedded in a table (`null` when it has none).
pub(crate) fn table_manifest(path: &Path) -> Result<Value> {
    let file = File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let reader = SerializedFileReader::new(file).with_context(|| format!("cannot read {}", path.display()))?;
    let text = reader
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == MANIFEST_KEY).and_then(|k| k.value.clone()));
    Ok(text.and_then(|t| serde_json::from_str(&t).ok()).unwrap_or(Value::Null))
}

/// The command that continues this sweep (of the output folder `top`).
fn resume_command(args: &SweepArgs, top: &Path, shard: Option<Shard>) -> String {
    let mut cmd = format!("wmr sweep {} --out {}", args.spec.display(), top.display());
    if let Some(shard) = shard {
        cmd += &format!(" --shard {shard}");
    }
    cmd += " --resume";
    for s in &args.set {
        cmd += &format!(" --set {s}");
    }
    cmd
}

/// A stop flag that Ctrl-C and SIGTERM set; a second signal exits at once (exit 130),
/// and what is durable stays intact.
pub(crate) fn install_stop() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&stop)))
            .context("cannot install the interrupt handler")?;
    }
    Ok(stop)
}

/// How to open the journal of the output folder `dir` of a `what` (`sweep`, `search`),
/// given whether it holds a journal and a complete table: resume when asked, else refuse
/// to overwrite either without `--force` (naming `resume_command`), else start fresh.
pub(crate) fn open_mode(
    dir: &Path,
    what: &str,
    resume: bool,
    force: bool,
    (journal_exists, complete_table): (bool, bool),
    resume_command: &str,
) -> Result<OpenMode> {
    if resume {
        Ok(OpenMode::Resume { force })
    } else if journal_exists && !force {
        bail!(
            "{} holds an interrupted {what}; continue it with `{resume_command}`, or pass --force to start over",
            dir.display()
        );
    } else if complete_table && !force {
        bail!(
            "{} already holds a results table; pass --force to replace it (the old table stays until the new {what} completes), or --out DIR to write elsewhere",
            dir.display()
        );
    } else {
        Ok(OpenMode::Fresh)
    }
}

fn in_folder(
    args: &SweepArgs,
    sweep: &Sweep,
    dir: &Path,
    threads: usize,
    retry: &[Status],
    shard: Option<&ShardRun>,
) -> Result<ExitCode> {
    let top = shard.map_or(dir, |s| s.top.as_path());
    let range = shard.map_or(0..sweep.len() as u64, |s| s.range.clone());
    let runs = (range.end - range.start) as usize;
    let _lock = FolderLock::acquire(dir)?;
    let stop = install_stop()?;

    let table = dir.join(TABLE);
    let journal_exists = Journal::exists(dir);
    let complete_table = table.exists() && table_status(&table)? == "complete";
    let resuming = args.resume || !retry.is_empty();
    if args.resume && retry.is_empty() && !journal_exists && complete_table {
        let manifest = table_manifest(&table)?;
        let overrides: Vec<String> = sweep.overrides.iter().map(|(p, v)| format!("{}={v}", p.path())).collect();
        if manifest["spec_hash"].as_str() != Some(spec_hash(&sweep.text).as_str())
            || manifest["overrides"] != json!(overrides)
        {
            bail!(
                "{} is complete but holds the results of another sweep file or --set values; pass --force without --resume to replace it",
                table.display()
            );
        }
        if !args.quiet {
            eprintln!("wmr: {} is complete; nothing to resume", table.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    if resuming && !journal_exists && !complete_table && !args.quiet {
        eprintln!("wmr: nothing to resume in {}; starting the sweep", dir.display());
    }
    let mode = open_mode(
        dir,
        "sweep",
        resuming,
        args.force,
        (journal_exists, complete_table),
        &resume_command(args, top, shard.map(|s| s.shard)),
    )?;

    let columns = param_columns(&sweep.varied());
    let mut provenance = Provenance::new(sweep, threads);
    let schema = Arc::new(results_schema(&columns, HashMap::new()));
    let mut extra = Map::new();
    extra.insert("set".into(), json!(provenance.overrides));
    if let Some(s) = shard {
        extra.insert("shard".into(), json!(s.shard.to_string()));
        extra.insert("shard_runs".into(), json!([s.range.start, s.range.end]));
        provenance.runs = runs;
        provenance.shard =
            Some(ShardInfo { shard: s.shard, first: s.range.start, end: s.range.end, sweep_runs: sweep.len() as u64 });
    }
    let identity = JournalIdentity {
        spec_hash: spec_hash(&sweep.text),
        build: build_id(),
        runs: sweep.len() as u64,
        schema_hash: schema_hash(&schema),
        extra,
    };
    let journal = if resuming && !journal_exists && complete_table {
        // `--retry` on a complete table: the table becomes the journal's first part.
        let journal = Journal::open(dir, identity, OpenMode::Fresh)?;
        import_table(&journal, &table, schema.clone(), sweep, args.force)?;
        journal
    } else {
        Journal::open(dir, identity, mode).map_err(|e| match e {
            wmr_runner::journal::JournalError::Mismatch { .. } => {
                anyhow::anyhow!("{e}; pass --force to resume anyway, or resume with the build and file that started it")
            }
            e => e.into(),
        })?
    };
    let recovery = journal.recover()?;
    for (path, reason) in &recovery.discarded {
        eprintln!("wmr: discarded a damaged journal part {} ({reason}); its runs are recomputed", path.display());
    }
    for change in journal.overridden() {
        eprintln!("wmr: resuming despite a change: {change}");
    }
    let retry_names: Vec<&str> = retry.iter().map(|s| s.as_str()).collect();
    let todo = |i: usize| {
        let i = i as u64;
        range.contains(&i) && (!recovery.is_done(i) || recovery.status(i).is_some_and(|s| retry_names.contains(&s)))
    };
    let todo_count = (range.start as usize..range.end as usize).filter(|&i| todo(i)).count();

    let model = CostModel::calibrate();
    let work = range_seconds(&model, sweep, &range) * todo_count as f64 / runs.max(1) as f64;
    let wall = work / threads as f64;
    if wall > args.max_hours * 3600.0 {
        bail!(
            "the sweep is estimated at {} on {threads} thread(s), above --max-hours {}; raise --max-hours to run it (`wmr plan` shows the estimate)",
            human(wall),
            args.max_hours
        );
    }
    if !args.quiet {
        let done = runs - todo_count;
        let resumed = if done > 0 { format!(", {done} already done") } else { String::new() };
        let part = shard.map_or(String::new(), |s| {
            format!(" shard {} (runs {}-{} of {})", s.shard, s.range.start, s.range.end - 1, sweep.len())
        });
        eprintln!(
            "wmr: sweep `{}`{part}: {todo_count} runs{resumed} on {threads} threads -> {} (estimated {})",
            sweep.name,
            table.display(),
            human(wall)
        );
    }

    let durable = WriterOptions { max_delay: Duration::from_secs_f64(args.durable_every), ..WriterOptions::default() };
    let writer = journal.writer(schema.clone(), durable)?;
    let mut sink = JournalSink::new(writer, schema.clone(), columns.clone());
    let mut reporter = Reporter::new(sweep, model, work, args.quiet);
    let options = ExecuteOptions {
        threads,
        timeout: args.run_timeout.map(Duration::from_secs_f64),
        max_steps: args.max_steps,
        todo: Some(&todo),
    };
    let summary = execute(sweep, &columns, &mut sink, options, &stop, &mut reporter)?;
    sink.flush()?;

    let after = journal.recover()?;
    let done = (range.start..range.end).filter(|&i| after.is_done(i)).count() as u64;
    let complete = done == runs as u64;
    let whole = whole_table(&after, &summary, !complete, runs);
    let mut manifest =
        provenance.finish(&whole, TABLE, columns.iter().map(|c| (c.name.clone(), c.param.path())).collect());
    manifest.resumed = journal.resumed();
    let journal_dir = journal.dir().to_owned();
    let interrupted_table = if complete {
        write_table(&journal, &table, &schema, &manifest)?;
        journal.remove()?;
        false
    } else if !complete_table {
        // Nothing complete to protect: the finished runs are readable now, marked as such.
        write_table(&journal, &table, &schema, &manifest)?;
        true
    } else {
        false
    };
    if !args.quiet {
        let counts: Vec<String> = Status::ALL
            .iter()
            .filter(|s| **s != Status::Timeout || whole.counts[s.position()] > 0)
            .map(|s| format!("{} {}", whole.counts[s.position()], s.as_str()))
            .collect();
        eprintln!(
            "wmr: {} rows ({}) in {:.1} s -> {}",
            whole.written,
            counts.join(", "),
            summary.elapsed,
            dir.display()
        );
    }
    if !complete {
        let kept = if interrupted_table {
            format!("{} holds them, marked interrupted", table.display())
        } else if complete_table {
            format!("the previous complete table {} is untouched", table.display())
        } else {
            String::new()
        };
        eprintln!(
            "wmr: interrupted after {done} of {runs} runs, all durable in {}; {kept}\nwmr: continue with: {}",
            journal_dir.display(),
            resume_command(args, top, shard.map(|s| s.shard))
        );
        return Ok(ExitCode::from(130));
    }
    let failed = whole.counts[Status::Failed.position()] + whole.counts[Status::Timeout.position()];
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// Estimated single-thread seconds of the runs `range` of `sweep`, from at most 10,000
/// evenly spaced ones.
fn range_seconds(model: &CostModel, sweep: &Sweep, range: &Range<u64>) -> f64 {
    let total = (range.end - range.start) as usize;
    let sampled = total.min(10_000);
    let seconds: f64 = (0..sampled)
        .map(|k| range.start as usize + k * total / sampled)
        .filter_map(|i| sweep.scenario(i).ok())
        .map(|s| model.run_seconds(&s))
        .sum();
    seconds * total as f64 / sampled.max(1) as f64
}

/// The counts of the whole table (runs of earlier executions included) of `runs` runs.
fn whole_table(recovery: &Recovery, summary: &Summary, interrupted: bool, runs: usize) -> Summary {
    let mut counts = [0usize; 4];
    for status in Status::ALL {
        counts[status.position()] = recovery.count(status.as_str()) as usize;
    }
    Summary { total: runs, written: recovery.done_count() as usize, counts, interrupted, ..*summary }
}

/// Writes `runs.parquet` from the journal and `manifest.json` beside it.
fn write_table(journal: &Journal, table: &Path, schema: &arrow_schema::SchemaRef, manifest: &Manifest) -> Result<()> {
    let text = serde_json::to_string(manifest)?;
    let metadata = vec![
        (MANIFEST_KEY.to_owned(), text),
        (SWEEP_KEY.to_owned(), serde_json::to_string(&manifest.provenance)?),
        (STATUS_KEY.to_owned(), manifest.status.clone()),
    ];
    journal.finalize(table, schema.clone(), metadata)?;
    let path = table.with_file_name("manifest.json");
    let tmp = table.with_file_name(".manifest.json.tmp");
    let written = std::fs::write(&tmp, serde_json::to_string_pretty(manifest)? + "\n")
        .and_then(|_| File::open(&tmp)?.sync_all())
        .and_then(|_| std::fs::rename(&tmp, &path));
    if let Err(e) = written {
        let _ = std::fs::remove_file(&tmp);
        return Err(e).with_context(|| format!("cannot write {}", path.display()));
    }
    Ok(())
}

/// Copies a complete results table into a fresh journal, so that `--retry` can re-run
/// some of its rows; refuses a table of another sweep file or build unless `force`.
fn import_table(
    journal: &Journal,
    table: &Path,
    schema: arrow_schema::SchemaRef,
    sweep: &Sweep,
    force: bool,
) -> Result<()> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let file = File::open(table).with_context(|| format!("cannot open {}", table.display()))?;
    let builder =
        ParquetRecordBatchReaderBuilder::try_new(file).with_context(|| format!("cannot read {}", table.display()))?;
    let manifest: Value = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .and_then(|kv| kv.iter().find(|k| k.key == "wmr.manifest").and_then(|k| k.value.clone()))
        .and_then(|text| serde_json::from_str(&text).ok())
        .unwrap_or(Value::Null);
    let mut changes = Vec::new();
    if manifest["spec_text"].as_str() != Some(sweep.text.as_str()) {
        changes.push("the sweep file changed since the table was made".to_owned());
    }
    if manifest["build"].as_str() != Some(build_id().as_str()) {
        changes.push(format!("another build made it ({})", manifest["build"].as_str().unwrap_or("unknown")));
    }
    if !changes.is_empty() && !force {
        bail!("cannot retry rows of {}: {}; pass --force to retry anyway", table.display(), changes.join("; "));
    }
    let mut writer = journal.writer(schema.clone(), WriterOptions::default())?;
    for batch in builder.build().with_context(|| format!("cannot read {}", table.display()))? {
        let batch = batch.with_context(|| format!("cannot read {}", table.display()))?;
        let batch = arrow_array::RecordBatch::try_new(schema.clone(), batch.columns().to_vec())
            .with_context(|| format!("{} does not have the columns of this sweep", table.display()))?;
        writer.push(batch)?;
    }
    writer.flush()?;
    Ok(())
}
