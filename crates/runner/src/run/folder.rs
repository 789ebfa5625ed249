//! The one durable output folder of every command that writes a results table (`wmr
//! sweep`, a shard of it, `wmr explore`, `wmr worst`, `wmr tune`).
//!
//! The folder is locked for the whole command (one writer per folder; the kernel
//! releases the lock when the process dies). Finished rows go to the folder's journal
//! (`.journal/`), durable within `--durable-every` seconds; `runs.parquet` and
//! `manifest.json` are written from the journal only at the end, together (both are
//! prepared under temporary names before either is moved into place), so a previous
//! table stays untouched until the new one is complete.
//!
//! It happens in two steps, so that **every refusal is decided before anything is
//! created or removed**:
//!
//! 1. [`prepare`] locks the folder (creating it if needed), reads what it holds — the
//!    journal's identity and which runs are done, the table's manifest — *without
//!    changing anything*, and decides: start fresh, continue the journal, import a
//!    complete table for a retry, or nothing to do. Everything that can refuse (a busy
//!    folder, an interrupted run without `--resume`, a complete table without
//!    `--force`, a resume or retry of another file, `--set`, shard, settings or build)
//!    refuses here. The caller may still refuse after it (a sweep's time estimate
//!    needs to know which runs are done): dropping the [`Plan`] changes nothing and
//!    removes a folder it created.
//! 2. [`Plan::start`] acts: it removes an old journal and creates a new one, or imports
//!    the table, or continues (recovering damaged parts), and returns the open
//!    [`Folder`]. [`Folder::finish`] writes the table and the manifest.
//!
//! A forced resume or retry across a change of file, `--set`, settings or build keeps
//! only the rows that are still right: [`Folder::mark_stale`] compares each row's run id
//! with the scenario its index stands for now, and the rows that differ are run again.
//!
//! The library prints nothing: what the user should hear comes out as [`FolderEvent`]s.

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Duration;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use arrow_schema::SchemaRef;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use wmr_scenario::simulation::Phase;
use wmr_store::atomic::AtomicError;
use wmr_store::format::{MANIFEST_KEY, STATUS_KEY, TABLE_FILE};
use wmr_store::journal::{Journal, JournalError, JournalIdentity, OpenMode, Recovery, WriterOptions};
use wmr_store::lock::{FolderLock, LOCK_FILE, LockError};
use wmr_store::manifest::{Manifest, StatusCounts, TableStatus};
use wmr_store::provenance::now_rfc3339;
use wmr_store::table::text_values;

use crate::run::rows::{JournalSink, ParamColumn, RowsError};

/// How a command wants to start.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Start {
    /// A new run of the command (refused where a table or an interrupted run would be
    /// replaced, unless forced).
    Fresh,
    /// `--resume`: continue the interrupted run; nothing that finished is run again.
    Resume,
    /// `--retry STATUS,…`: continue, and run again the rows of these statuses, of an
    /// interrupted run or of a complete table.
    Retry(Vec<String>),
}

/// What a command asks of its output folder.
#[derive(Debug, Clone)]
pub struct Request<'a> {
    /// The output folder (created when missing).
    pub dir: &'a Path,
    /// The command, as the lock file records it (`wmr sweep`).
    pub command: &'a str,
    /// What the command makes, in messages (`sweep`, `boundary search`).
    pub what: &'a str,
    /// Everything the rows depend on.
    pub identity: JournalIdentity,
    /// The table's columns.
    pub schema: SchemaRef,
    /// How to start.
    pub start: Start,
    /// `--force`: start over in a folder that holds a table or an interrupted run; with
    /// `--resume` or `--retry`, continue despite a changed file, `--set`, settings or
    /// build (the rows that changed are run again).
    pub force: bool,
    /// The command that continues this run, shown when it is interrupted or refused.
    pub resume_command: String,
}

/// Something the user should hear about the folder.
#[derive(Debug, Clone, PartialEq)]
pub enum FolderEvent {
    /// `--resume` or `--retry` found nothing to continue; the command starts afresh.
    NothingToResume {
        /// The folder.
        dir: PathBuf,
    },
    /// `--resume` of a complete table of the same run: nothing to do.
    AlreadyComplete {
        /// The table.
        table: PathBuf,
    },
    /// A damaged journal part was discarded; its runs are run again.
    Discarded {
        /// The part.
        path: PathBuf,
        /// Why it was unusable.
        reason: String,
    },
    /// A forced resume or retry continues despite a change.
    ResumingDespite {
        /// The change, in words.
        change: String,
    },
    /// Rows of the journal whose scenario changed are run again.
    Stale {
        /// How many.
        rows: u64,
    },
    /// The command stopped before doing every run.
    Interrupted {
        /// Rows durable in the journal (of the command's runs).
        rows: u64,
        /// The command's runs.
        runs: u64,
        /// The journal folder.
        journal: PathBuf,
        /// The table: written marked interrupted, or a previous complete one untouched.
        table: PathBuf,
        /// True when a previous complete table was left untouched.
        kept_previous: bool,
        /// The command that continues.
        resume_command: String,
    },
}

/// Why a folder cannot be used, in one line naming it and what to do.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// The path exists and is not a folder.
    #[error("--out {}: not a folder", path.display())]
    NotAFolder {
        /// The path.
        path: PathBuf,
    },
    /// The folder could not be created.
    #[error("cannot create the output folder {}: {source}", path.display())]
    Create {
        /// The folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// Another process holds the folder.
    #[error(transparent)]
    Busy(#[from] LockError),
    /// The folder holds an interrupted run and neither `--resume` nor `--force` was given.
    #[error("{} holds an interrupted {what}; continue it with `{resume_command}`, or pass --force to start over", dir.display())]
    HoldsInterrupted {
        /// The folder.
        dir: PathBuf,
        /// What it holds.
        what: String,
        /// The command that continues it.
        resume_command: String,
    },
    /// The folder holds a complete table and `--force` was not given.
    #[error("{} already holds a results table; pass --force to replace it (the old table stays until the new {what} completes), or --out DIR to write elsewhere", dir.display())]
    HoldsTable {
        /// The folder.
        dir: PathBuf,
        /// What would replace it.
        what: String,
    },
    /// A resume or retry of something else.
    #[error("cannot {verb} {}: {}; pass --force to {verb} anyway (the rows that changed are run again), or use another --out", path.display(), changes.join("; "))]
    Changed {
        /// `resume` or `retry`.
        verb: &'static str,
        /// The journal or table.
        path: PathBuf,
        /// What changed, one sentence each.
        changes: Vec<String>,
    },
    /// `--resume` of a complete table made by something else.
    #[error("{} is complete but holds the results of another {what} ({}); pass --force without --resume to replace it", table.display(), changes.join("; "))]
    OtherComplete {
        /// The table.
        table: PathBuf,
        /// What would resume it.
        what: String,
        /// What differs.
        changes: Vec<String>,
    },
    /// A table's columns do not fit the command's.
    #[error("{}: {message}", path.display())]
    Table {
        /// The table.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The journal failed.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// A write failed.
    #[error(transparent)]
    Write(#[from] AtomicError),
    /// Rows could not be written.
    #[error(transparent)]
    Rows(#[from] RowsError),
}

/// What [`prepare`] decided.
#[derive(Debug, Clone, PartialEq)]
enum Decision {
    /// Nothing to do: `--resume` of a complete table of the same run.
    Complete,
    /// A new journal (an old one, if any, is removed when the plan starts).
    Fresh,
    /// Continue the journal; the changes were forced.
    Continue { forced: Vec<String> },
    /// `--retry` on a complete table: the table becomes the new journal's first part.
    Import { forced: Vec<String> },
}

/// A locked folder and the decision taken, before anything was changed; see the
/// [module documentation](self).
pub struct Plan {
    lock: Option<FolderLock>,
    dir: PathBuf,
    created: Option<PathBuf>,
    request_what: String,
    identity: JournalIdentity,
    schema: SchemaRef,
    resume_command: String,
    retry: Vec<String>,
    decision: Decision,
    complete_table: bool,
    done: Option<Recovery>,
    asked_to_continue: bool,
    started: bool,
}

/// Creates `dir` and its missing parents; returns the topmost folder it created.
fn create_folder(dir: &Path) -> Result<Option<PathBuf>, FolderError> {
    if dir.exists() && !dir.is_dir() {
        return Err(FolderError::NotAFolder { path: dir.to_owned() });
    }
    let mut top = None;
    let mut probe = Some(dir);
    while let Some(p) = probe {
        if p.as_os_str().is_empty() || p.exists() {
            break;
        }
        if p.symlink_metadata().is_ok() {
            // A dangling link: creating through it would write elsewhere.
            return Err(FolderError::NotAFolder { path: p.to_owned() });
        }
        top = Some(p.to_owned());
        probe = p.parent();
    }
    std::fs::create_dir_all(dir).map_err(|source| FolderError::Create { path: dir.to_owned(), source })?;
    Ok(top)
}

/// Removes `dir` up to `top` if it holds nothing but the lock file.
fn remove_if_unused(dir: &Path, top: &Path) {
    let only_lock =
        std::fs::read_dir(dir).map(|entries| entries.flatten().all(|e| e.file_name() == LOCK_FILE)).unwrap_or(false);
    if only_lock {
        let _ = std::fs::remove_file(dir.join(LOCK_FILE));
        let mut p = Some(dir);
        while let Some(d) = p {
            if std::fs::remove_dir(d).is_err() || d == top {
                break;
            }
            p = d.parent();
        }
    }
}

/// The manifest of the table `path` and whether it is complete (`None` without a
/// readable manifest).
fn table_manifest(path: &Path) -> Result<(Option<Manifest>, bool), FolderError> {
    let bad = |message: String| FolderError::Table { path: path.to_owned(), message };
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot read: {e}")))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| bad(format!("cannot read: {e}")))?;
    let kv = builder.metadata().file_metadata().key_value_metadata().cloned().unwrap_or_default();
    let lookup = |key: &str| kv.iter().find(|k| k.key == key).and_then(|k| k.value.clone());
    let manifest = lookup(MANIFEST_KEY).and_then(|t| Manifest::parse(&t).ok());
    let complete = lookup(STATUS_KEY).is_none_or(|s| s == TableStatus::Complete.as_str());
    Ok((manifest, complete))
}

/// What differs between the identity a table or journal was made under and ours,
/// leaving out what `ignore_limits` says may change.
fn changes(stored: &JournalIdentity, ours: &JournalIdentity, ignore_limits: bool) -> Vec<String> {
    let mut stored = stored.clone();
    if ignore_limits {
        stored.limits = ours.limits;
    }
    ours.changes_since(&stored)
}

/// Locks `request.dir` (creating it when missing), reads what it holds without changing
/// anything, and decides how the command starts, refusing here whatever must be refused.
pub fn prepare(request: Request<'_>) -> Result<Plan, FolderError> {
    let Request { dir, command, what, identity, schema, start, force, resume_command } = request;
    let created = create_folder(dir)?;
    let mut plan = Plan {
        lock: None,
        dir: dir.to_owned(),
        created,
        request_what: what.to_owned(),
        identity,
        schema,
        resume_command,
        retry: match &start {
            Start::Retry(statuses) => statuses.clone(),
            _ => Vec::new(),
        },
        decision: Decision::Fresh,
        complete_table: false,
        done: None,
        asked_to_continue: !matches!(start, Start::Fresh),
        started: false,
    };
    plan.lock = Some(FolderLock::acquire(dir, command)?);

    let table = dir.join(TABLE_FILE);
    let (table_manifest, complete_table) = if table.is_file() { table_manifest(&table)? } else { (None, false) };
    plan.complete_table = complete_table;
    let journal = Journal::peek(dir, plan.identity.runs)?;
    let verb = if matches!(start, Start::Retry(_)) { "retry" } else { "resume" };
    // A retry may change the run limits: that is what it is for.
    let ignore_limits = matches!(start, Start::Retry(_));
    plan.decision = match (&start, journal) {
        (Start::Fresh, Some(_)) if !force => {
            return Err(FolderError::HoldsInterrupted {
                dir: dir.to_owned(),
                what: what.to_owned(),
                resume_command: plan.resume_command.clone(),
            });
        }
        (Start::Fresh, None) if table.is_file() && !force => {
            return Err(FolderError::HoldsTable { dir: dir.to_owned(), what: what.to_owned() });
        }
        (Start::Fresh, _) => Decision::Fresh,
        (_, Some((stored, recovery))) => {
            let changes = match stored {
                Ok(stored) => changes(&stored, &plan.identity, ignore_limits),
                Err(e) => vec![format!("the journal's identity is unreadable ({e})")],
            };
            if !changes.is_empty() && !force {
                return Err(FolderError::Changed { verb, path: Journal::dir_in(dir), changes });
            }
            plan.done = Some(recovery);
            Decision::Continue { forced: changes }
        }
        (Start::Resume, None) if complete_table => {
            let differences = match table_manifest.as_ref().and_then(|m| m.identity.as_ref()) {
                Some(stored) => {
                    let mut d = changes(stored, &plan.identity, false);
                    // A complete table is complete whichever build made it.
                    d.retain(|c| !c.starts_with("another build"));
                    d
                }
                None => vec!["its manifest does not say what it was made from".to_owned()],
            };
            if !differences.is_empty() {
                return Err(FolderError::OtherComplete { table, what: what.to_owned(), changes: differences });
            }
            Decision::Complete
        }
        (Start::Retry(_), None) if complete_table => {
            let changes = match table_manifest.as_ref().and_then(|m| m.identity.as_ref()) {
                Some(stored) => changes(stored, &plan.identity, true),
                None => vec!["its manifest does not say what it was made from".to_owned()],
            };
            if !changes.is_empty() && !force {
                return Err(FolderError::Changed { verb, path: table, changes });
            }
            Decision::Import { forced: changes }
        }
        (_, None) => Decision::Fresh,
    };
    Ok(plan)
}

impl Plan {
    /// True when there is nothing to do (`--resume` of a complete table of the same run).
    pub fn is_complete(&self) -> bool {
        self.decision == Decision::Complete
    }

    /// Ends a plan that has nothing to do ([`is_complete`](Self::is_complete)), telling
    /// `events` so.
    pub fn complete(mut self, events: &mut dyn FnMut(FolderEvent)) {
        self.started = true;
        events(FolderEvent::AlreadyComplete { table: self.dir.join(TABLE_FILE) });
    }

    /// True when the command continues an earlier run (a journal or a complete table).
    pub fn continues(&self) -> bool {
        matches!(self.decision, Decision::Continue { .. } | Decision::Import { .. })
    }

    /// Whether run `index` still has to be done, as far as [`prepare`] can tell: not in
    /// the journal, or of a status to retry (every run of an imported table that is of
    /// such a status; every run when starting fresh).
    pub fn todo(&self, index: u64) -> bool {
        match (&self.decision, &self.done) {
            (Decision::Complete, _) => false,
            (Decision::Continue { .. }, Some(done)) => {
                !done.is_done(index) || done.status(index).is_some_and(|s| self.retry.iter().any(|r| r == s))
            }
            _ => true,
        }
    }

    /// Acts on the decision (see the [module documentation](self)) and opens the folder.
    /// `events` hears what the user should know.
    pub fn start(mut self, events: &mut dyn FnMut(FolderEvent)) -> Result<Folder, FolderError> {
        self.started = true;
        let dir = self.dir.clone();
        let table = dir.join(TABLE_FILE);
        let (journal, forced) = match std::mem::replace(&mut self.decision, Decision::Fresh) {
            Decision::Complete => {
                return Err(FolderError::Table {
                    path: table,
                    message: "is complete; nothing to start (see Plan::is_complete)".into(),
                });
            }
            Decision::Fresh => {
                if self.asked_to_continue {
                    events(FolderEvent::NothingToResume { dir: dir.clone() });
                }
                (Journal::open(&dir, self.identity.clone(), OpenMode::Fresh)?, Vec::new())
            }
            Decision::Continue { forced } => {
                (Journal::open(&dir, self.identity.clone(), OpenMode::Resume { force: true })?, forced)
            }
            Decision::Import { forced } => {
                let journal = Journal::open(&dir, self.identity.clone(), OpenMode::Fresh)?;
                import_table(&journal, &table, &self.schema)?;
                (journal, forced)
            }
        };
        let recovery = journal.recover()?;
        for (path, reason) in &recovery.discarded {
            events(FolderEvent::Discarded { path: path.clone(), reason: reason.clone() });
        }
        for change in &forced {
            events(FolderEvent::ResumingDespite { change: change.clone() });
        }
        Ok(Folder {
            _lock: self.lock.take().expect("locked in prepare"),
            dir,
            created: self.created.take(),
            journal,
            recovery,
            stale: HashMap::new(),
            verify: !forced.is_empty(),
            retry: std::mem::take(&mut self.retry),
            schema: self.schema.clone(),
            identity: self.identity.clone(),
            complete_table: self.complete_table,
            resume_command: std::mem::take(&mut self.resume_command),
            what: std::mem::take(&mut self.request_what),
            started: std::time::Instant::now(),
            started_at: now_rfc3339(),
        })
    }
}

impl Drop for Plan {
    fn drop(&mut self) {
        if !self.started
            && let Some(top) = &self.created
        {
            // Leave no trace of a folder made for a command that was refused.
            drop(self.lock.take());
            remove_if_unused(&self.dir, top);
        }
    }
}

/// Copies a complete results table into the (fresh) journal, so that `--retry` can
/// run some of its rows again.
fn import_table(journal: &Journal, table: &Path, schema: &SchemaRef) -> Result<(), FolderError> {
    let bad = |message: String| FolderError::Table { path: table.to_owned(), message };
    let file = std::fs::File::open(table).map_err(|e| bad(format!("cannot read: {e}")))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(file)
        .and_then(|b| b.with_batch_size(4096).build())
        .map_err(|e| bad(format!("cannot read: {e}")))?;
    let mut writer = journal.writer(schema.clone(), WriterOptions::default())?;
    for batch in reader {
        let batch = batch.map_err(|e| bad(format!("cannot read: {e}")))?;
        let batch = RecordBatch::try_new(schema.clone(), batch.columns().to_vec()).map_err(|_| {
            bad("does not have the columns of this run; pass --force without --retry to start over".into())
        })?;
        writer.push(batch)?;
    }
    writer.flush()?;
    Ok(())
}

/// A finished run as a resumed search reads it back: its run id and outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownRun {
    /// The run id of the row.
    pub run_id: String,
    /// Its status name.
    pub status: String,
    /// The phase it diverged in, if it did.
    pub phase: Option<Phase>,
    /// The values of the metrics asked for, in order, each when finite and the run is
    /// `ok`.
    pub values: Vec<Option<f64>>,
}

/// An open output folder: locked, its journal open and recovered.
pub struct Folder {
    _lock: FolderLock,
    dir: PathBuf,
    created: Option<PathBuf>,
    journal: Journal,
    recovery: Recovery,
    /// Rows known to be stale (their run id is not the scenario's any more), by index.
    stale: HashMap<u64, ()>,
    verify: bool,
    retry: Vec<String>,
    schema: SchemaRef,
    identity: JournalIdentity,
    complete_table: bool,
    resume_command: String,
    what: String,
    started: std::time::Instant,
    started_at: String,
}

/// How [`Folder::finish`] ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Finished {
    /// Every run is done; the table and the manifest are written and the journal removed.
    Complete(Box<Manifest>),
    /// Some runs are missing; the journal is kept (see [`FolderEvent::Interrupted`]).
    Interrupted(Box<Manifest>),
}

impl Folder {
    /// The output folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The results table's path.
    pub fn table_path(&self) -> PathBuf {
        self.dir.join(TABLE_FILE)
    }

    /// The journal.
    pub fn journal(&self) -> &Journal {
        &self.journal
    }

    /// True when this command continues an earlier one.
    pub fn resumed(&self) -> bool {
        self.journal.resumed() || self.recovery.done_count() > 0
    }

    /// True when the journal's identity differed and was forced: rows must be checked
    /// against their scenarios ([`mark_stale`](Self::mark_stale)) before they are trusted.
    pub fn must_verify(&self) -> bool {
        self.verify
    }

    /// Whether run `index` has to be done: not in the journal, of a status to retry, or
    /// stale.
    pub fn todo(&self, index: u64) -> bool {
        !self.recovery.is_done(index)
            || self.recovery.status(index).is_some_and(|s| self.retry.iter().any(|r| r == s))
            || self.stale.contains_key(&index)
    }

    /// Rows durable in the journal.
    pub fn done_count(&self) -> u64 {
        self.recovery.done_count()
    }

    /// Compares the run id of every row in the journal with `expected(index)` (the run id
    /// of the scenario the index stands for now; `None` for an index outside the run)
    /// and marks the rows that differ as to be done again. For a forced resume across a
    /// change. Returns how many were stale.
    pub fn mark_stale(
        &mut self,
        expected: &(dyn Fn(u64) -> Option<String> + Sync),
        events: &mut dyn FnMut(FolderEvent),
    ) -> Result<u64, FolderError> {
        let mut stale = Vec::new();
        self.journal.read(&self.schema, |batch| {
            let (Some(index), Some(ids)) = (batch.column_by_name("index"), batch.column_by_name("run_id")) else {
                return Ok(());
            };
            let index = index.as_primitive::<UInt64Type>();
            let Some(ids) = text_values(ids) else { return Ok(()) };
            for (i, id) in index.values().iter().zip(ids) {
                if expected(*i).as_deref() != id.as_deref() {
                    stale.push(*i);
                }
            }
            Ok(())
        })?;
        let count = stale.len() as u64;
        self.stale.extend(stale.into_iter().map(|i| (i, ())));
        if count > 0 {
            events(FolderEvent::Stale { rows: count });
        }
        Ok(count)
    }

    /// Every run in the journal (retried statuses and stale rows left out), by index,
    /// with the values of `metrics` — what a search replays itself from.
    pub fn known(&self, metrics: &[&str]) -> Result<HashMap<u64, KnownRun>, FolderError> {
        let mut known = HashMap::new();
        if self.recovery.done_count() == 0 {
            return Ok(known);
        }
        self.journal.read(&self.schema, |batch| {
            let (Some(index), Some(ids), Some(statuses)) =
                (batch.column_by_name("index"), batch.column_by_name("run_id"), batch.column_by_name("status"))
            else {
                return Ok(());
            };
            let index = index.as_primitive::<UInt64Type>();
            let (Some(ids), Some(statuses)) = (text_values(ids), text_values(statuses)) else { return Ok(()) };
            let phases = batch.column_by_name("divergence_phase").and_then(text_values).unwrap_or_default();
            let columns: Vec<Option<&arrow_array::Float64Array>> = metrics
                .iter()
                .map(|m| batch.column_by_name(m).and_then(|c| c.as_primitive_opt::<Float64Type>()))
                .collect();
            for i in 0..batch.num_rows() {
                let status = statuses[i].clone().unwrap_or_default();
                if self.retry.contains(&status) || self.stale.contains_key(&index.value(i)) {
                    continue;
                }
                let values = columns
                    .iter()
                    .map(|c| {
                        c.filter(|v| v.is_valid(i) && status == "ok").map(|v| v.value(i)).filter(|v| v.is_finite())
                    })
                    .collect();
                let phase = phases.get(i).and_then(|p| p.as_deref().and_then(Phase::from_name));
                known.insert(
                    index.value(i),
                    KnownRun { run_id: ids[i].clone().unwrap_or_default(), status, phase, values },
                );
            }
            Ok(())
        })?;
        Ok(known)
    }

    /// A sink that makes pushed rows durable within `durable_every`.
    pub fn sink(&self, columns: Vec<ParamColumn>, durable_every: Duration) -> Result<JournalSink, FolderError> {
        let options = WriterOptions { max_delay: durable_every, ..WriterOptions::default() };
        let writer = self.journal.writer(self.schema.clone(), options)?;
        Ok(JournalSink::new(writer, self.schema.clone(), columns))
    }

    /// Rows in the journal per status among the run indices `range`.
    pub fn counts(&self, range: &Range<u64>) -> Result<StatusCounts, FolderError> {
        let recovery = self.journal.recover()?;
        let mut counts = StatusCounts::default();
        for i in range.start..range.end.min(recovery.runs()) {
            if let Some(s) = recovery.status(i) {
                counts.add(s, 1);
            }
        }
        Ok(counts)
    }

    /// Ends the command: the rows of the run indices in `range` become the table, with
    /// `manifest` (whose outcome fields — rows, counts, status, times, identity — are
    /// filled in here). Complete when every index of `range` has a row and the command
    /// was not `stopped`: the table and the manifest are written together and the
    /// journal removed. Otherwise the journal stays; the table is written marked
    /// interrupted only when no complete table is there to protect, and `events` hears
    /// how to continue.
    pub fn finish(
        self,
        mut manifest: Manifest,
        range: Range<u64>,
        stopped: bool,
        events: &mut dyn FnMut(FolderEvent),
    ) -> Result<Finished, FolderError> {
        let counts = self.counts(&range)?;
        let rows = counts.total();
        let complete = !stopped && rows == range.end - range.start;
        manifest.rows = rows;
        manifest.status_counts = counts;
        manifest.status = if complete { TableStatus::Complete } else { TableStatus::Interrupted };
        manifest.resumed = self.resumed();
        if manifest.started.is_empty() {
            manifest.started = self.started_at.clone();
        }
        manifest.finished = now_rfc3339();
        if manifest.elapsed_s == 0.0 {
            manifest.elapsed_s = self.started.elapsed().as_secs_f64();
        }
        manifest.identity = Some(self.identity.clone());
        let table = self.table_path();
        let write = |journal: &Journal| -> Result<(), FolderError> {
            let (_, prepared_table) =
                journal.prepare_table(&table, self.schema.clone(), manifest.table_metadata(), range.end)?;
            let prepared_manifest = manifest.prepare_file(&self.dir)?;
            prepared_table.commit()?;
            prepared_manifest.commit()?;
            Ok(())
        };
        if complete {
            write(&self.journal)?;
            self.journal.remove()?;
            return Ok(Finished::Complete(Box::new(manifest)));
        }
        let kept_previous = self.complete_table;
        if !kept_previous {
            // Nothing complete to protect: the finished runs are readable now, marked as such.
            write(&self.journal)?;
        }
        events(FolderEvent::Interrupted {
            rows,
            runs: range.end - range.start,
            journal: self.journal.dir().to_owned(),
            table,
            kept_previous,
            resume_command: self.resume_command.clone(),
        });
        Ok(Finished::Interrupted(Box::new(manifest)))
    }

    /// What the folder's command makes, in messages.
    pub fn what(&self) -> &str {
        &self.what
    }

    /// Removes the folder if the command created it and it holds nothing but its lock
    /// (after a failure before any row).
    pub fn abandon(self) {
        let Folder { _lock, dir, created, journal, .. } = self;
        if let Some(top) = created
            && journal.parts() == 0
        {
            let _ = journal.remove();
            drop(_lock);
            remove_if_unused(&dir, &top);
        }
    }
}
