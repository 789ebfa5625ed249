//! The output folder of a search (`wmr explore`, `wmr worst`), with the guarantees of
//! `wmr sweep`: one writer per folder (an OS lock), every finished run durable in the
//! journal within `--durable-every` seconds, `runs.parquet` written from the journal only
//! at the end (a previous complete table untouched until then), Ctrl-C and SIGTERM
//! stopping within milliseconds, and an exact `--resume`.
//!
//! A search decides its runs as it goes, but deterministically from the outcomes of the
//! runs before (see `wmr_runner::explore` and `wmr_runner::worst::search_with`). So a
//! resumed search replays itself: [`SearchFolder::known`] holds the run id and outcome of
//! every run in the journal by run index, the search takes a finished run's outcome from
//! there when the run id matches the scenario it stands for, and simulates the rest.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, anyhow, bail};
use arrow_array::Array;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_schema::SchemaRef;
use serde_json::{Map, Value};
use wmr_model::Named;
use wmr_runner::explore::Outcome;
use wmr_runner::journal::{Journal, JournalIdentity, schema_hash};
use wmr_runner::lock::FolderLock;
use wmr_runner::manifest::{MANIFEST_KEY, STATUS_KEY, build_id, spec_hash};
use wmr_runner::simulation::Status;

use crate::sweep_command::{install_stop, open_mode, table_manifest, table_status};

/// The results table's name in an output folder.
pub const TABLE: &str = "runs.parquet";

/// The run id and outcome of every finished run, by run index.
pub type Known = HashMap<u64, (String, Outcome)>;

/// What a search asks of its folder.
pub struct Request<'a> {
    /// The output folder (it exists).
    pub dir: &'a Path,
    /// What the search is called in messages (`search`).
    pub what: &'a str,
    /// The search file's text.
    pub spec_text: &'a str,
    /// Everything besides the file that changes the search (flags, `--set`), as the
    /// manifest and the journal record it.
    pub flags: Value,
    /// The most runs (the journal's index range).
    pub runs: u64,
    /// The table's schema.
    pub schema: SchemaRef,
    /// The metric whose values the search reads back, if any.
    pub metric: Option<&'a str>,
    /// `--resume`.
    pub resume: bool,
    /// `--force`.
    pub force: bool,
    /// `--quiet`.
    pub quiet: bool,
    /// The command that continues the search.
    pub resume_command: String,
}

/// An open search folder.
pub struct SearchFolder {
    _lock: FolderLock,
    /// Set by Ctrl-C or SIGTERM.
    pub stop: Arc<AtomicBool>,
    /// The journal.
    pub journal: Journal,
    /// The runs already in the journal.
    pub known: Known,
    schema: SchemaRef,
    table: PathBuf,
    complete_table: bool,
    resume_command: String,
}

/// The outcome of opening a folder.
pub enum Opened {
    /// `--resume` of a complete table of the same search: nothing to do.
    Complete,
    /// The folder is locked and the journal open.
    Open(Box<SearchFolder>),
}

/// The outcomes of the runs in the journal.
fn read_known(journal: &Journal, schema: &SchemaRef, metric: Option<&str>) -> Result<Known> {
    let mut known = Known::new();
    journal.read(schema, |batch| {
        let (Some(index), Some(ids), Some(statuses)) =
            (batch.column_by_name("index"), batch.column_by_name("run_id"), batch.column_by_name("status"))
        else {
            return Ok(());
        };
        let index = index.as_primitive::<UInt64Type>();
        let (Some(ids), Some(statuses)) =
            (wmr_runner::table::text_values(ids), wmr_runner::table::text_values(statuses))
        else {
            return Ok(());
        };
        let values = metric.and_then(|m| batch.column_by_name(m)).map(|c| c.as_primitive::<Float64Type>().clone());
        for i in 0..batch.num_rows() {
            let status = statuses[i].as_deref().and_then(Status::from_name).unwrap_or(Status::Failed);
            let value = values.as_ref().filter(|v| v.is_valid(i)).map(|v| v.value(i)).filter(|v| v.is_finite());
            let value = if status == Status::Ok { value } else { None };
            known.insert(index.value(i), (ids[i].clone().unwrap_or_default(), Outcome { status, value }));
        }
        Ok(())
    })?;
    Ok(known)
}

impl SearchFolder {
    /// Locks the folder, installs the signal handlers, decides between a fresh start
    /// and a resume as `wmr sweep` does, and opens the journal.
    pub fn open(request: Request<'_>) -> Result<Opened> {
        let Request { dir, what, spec_text, flags, runs, schema, metric, resume, force, quiet, resume_command } =
            request;
        let lock = FolderLock::acquire(dir)?;
        let stop = install_stop()?;
        let table = dir.join(TABLE);
        let journal_exists = Journal::exists(dir);
        let complete_table = table.exists() && table_status(&table)? == "complete";
        if resume && !journal_exists && complete_table {
            let manifest = table_manifest(&table)?;
            if manifest["spec_hash"].as_str() != Some(spec_hash(spec_text).as_str()) || manifest["flags"] != flags {
                bail!(
                    "{} is complete but holds another {what} (another file or flags); pass --force without --resume to replace it",
                    table.display()
                );
            }
            if !quiet {
                eprintln!("wmr: {} is complete; nothing to resume", table.display());
            }
            return Ok(Opened::Complete);
        }
        let mode = open_mode(dir, what, resume, force, (journal_exists, complete_table), &resume_command)?;
        let mut extra = Map::new();
        extra.insert("flags".into(), flags);
        let identity = JournalIdentity {
            spec_hash: spec_hash(spec_text),
            build: build_id(),
            runs,
            schema_hash: schema_hash(&schema),
            extra,
        };
        let journal = Journal::open(dir, identity, mode).map_err(|e| match e {
            wmr_runner::journal::JournalError::Mismatch { .. } => {
                anyhow!("{e}; pass --force to resume anyway, or resume with the build, file and flags that started it")
            }
            e => e.into(),
        })?;
        let recovery = journal.recover()?;
        for (path, reason) in &recovery.discarded {
            eprintln!("wmr: discarded a damaged journal part {} ({reason}); its runs are recomputed", path.display());
        }
        for change in journal.overridden() {
            eprintln!("wmr: resuming despite a change: {change}");
        }
        let known = if recovery.done_count() > 0 { read_known(&journal, &schema, metric)? } else { Known::new() };
        Ok(Opened::Open(Box::new(Self {
            _lock: lock,
            stop,
            journal,
            known,
            schema,
            table,
            complete_table,
            resume_command,
        })))
    }

    /// Rows in the journal of run indices below `runs` per status, in the order of
    /// [`Status::ALL`] (timeouts only when there are some), and their total.
    pub fn counts(&self, runs: u64) -> Result<(Vec<(String, u64)>, u64)> {
        let recovery = self.journal.recover()?;
        let runs = runs.min(recovery.runs());
        let counts = Status::ALL
            .iter()
            .map(|s| {
                (s.as_str().to_owned(), (0..runs).filter(|&i| recovery.status(i) == Some(s.as_str())).count() as u64)
            })
            .filter(|(s, c)| *c > 0 || s != Status::Timeout.as_str())
            .collect();
        Ok((counts, (0..runs).filter(|&i| recovery.is_done(i)).count() as u64))
    }

    /// Writes `runs.parquet` (with `manifest` in its metadata; the rows of run indices
    /// below `runs`) and `manifest.json` from the journal. A complete search then
    /// removes the journal; an interrupted one keeps it, writes its table marked
    /// interrupted only when no complete table is there to protect, prints how to
    /// continue, and returns exit code 130.
    pub fn finish(self, manifest: &Value, interrupted: bool, runs: u64) -> Result<Option<ExitCode>> {
        let text = serde_json::to_string(manifest)?;
        let status = if interrupted { "interrupted" } else { "complete" };
        let metadata = vec![(MANIFEST_KEY.to_owned(), text), (STATUS_KEY.to_owned(), status.to_owned())];
        let write = |journal: &Journal| -> Result<()> {
            journal.finalize_below(&self.table, self.schema.clone(), metadata.clone(), runs)?;
            let path = self.table.with_file_name("manifest.json");
            let tmp = self.table.with_file_name(".manifest.json.tmp");
            let written = std::fs::write(&tmp, serde_json::to_string_pretty(manifest)? + "\n")
                .and_then(|_| std::fs::File::open(&tmp)?.sync_all())
                .and_then(|_| std::fs::rename(&tmp, &path));
            if let Err(e) = written {
                let _ = std::fs::remove_file(&tmp);
                return Err(e).with_context(|| format!("cannot write {}", path.display()));
            }
            Ok(())
        };
        if interrupted {
            if !self.complete_table {
                write(&self.journal)?;
            }
            let kept = if self.complete_table {
                format!("the previous complete table {} is untouched", self.table.display())
            } else {
                format!("{} holds them, marked interrupted", self.table.display())
            };
            let recovery = self.journal.recover()?;
            let rows = (0..runs.min(recovery.runs())).filter(|&i| recovery.is_done(i)).count();
            eprintln!(
                "wmr: interrupted after {rows} runs, all durable in {}; {kept}\nwmr: continue with: {}",
                self.journal.dir().display(),
                self.resume_command
            );
            return Ok(Some(ExitCode::from(130)));
        }
        write(&self.journal)?;
        self.journal.remove()?;
        Ok(None)
    }
}
