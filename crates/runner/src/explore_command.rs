//! `wmr explore`: an adaptive boundary search ([`wmr_runner::explore`]) into an output
//! folder with the guarantees of `wmr sweep` — one writer per folder, every finished
//! run durable in the journal within two seconds, an exact `--resume` (the generations
//! are replayed from the journal's outcomes and only missing runs are simulated), and
//! `runs.parquet` written from the journal only at the end.

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use arrow_array::Array;
use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use serde_json::{Map, Value, json};
use wmr_model::Named;
use wmr_runner::execute::{ExecuteOptions, RowSink, Runs, execute_runs};
use wmr_runner::explore::file::{ExploreSpec, Overrides};
use wmr_runner::explore::{Boundary, Explorer, GenerationRuns, Outcome, Stop};
use wmr_runner::journal::{Journal, JournalIdentity, OpenMode, WriterOptions, schema_hash};
use wmr_runner::lock::FolderLock;
use wmr_runner::manifest::{MANIFEST_KEY, STATUS_KEY, build_id, spec_hash};
use wmr_runner::output::{JournalSink, ResultRow, param_columns, results_schema};
use wmr_runner::scenario::parse_overrides;
use wmr_runner::simulation::Status;

use crate::cli::ExploreArgs;
use crate::sweep_command::{MAX_THREADS, create_folder, remove_if_unused, table_manifest, table_status};

/// The results table's name in an output folder.
const TABLE: &str = "runs.parquet";

/// The run id and outcome of every finished run, by run index.
type Known = HashMap<u64, (String, Outcome)>;

/// Runs `wmr explore`.
pub fn explore(args: ExploreArgs) -> Result<ExitCode> {
    let overrides = Overrides {
        initial: args.initial,
        levels: args.levels,
        budget: args.budget,
        halo: if args.halo {
            Some(true)
        } else if args.no_halo {
            Some(false)
        } else {
            None
        },
        set: parse_overrides(&args.set).map_err(|e| anyhow!("--set: {e}"))?,
    };
    let spec = ExploreSpec::load(&args.spec, &overrides).map_err(|e| anyhow!(e))?;
    let threads = match args.threads {
        Some(n) if (1..=MAX_THREADS).contains(&n) => n,
        Some(n) => bail!("--threads {n}: expected 1 to {MAX_THREADS} worker threads (default: one per core)"),
        None => rayon::current_num_threads().min(MAX_THREADS),
    };
    let out = args.out.clone().unwrap_or_else(|| Path::new("results").join(&spec.name));
    let created = create_folder(&out)?;
    let result = in_folder(&args, &spec, &out, threads);
    if result.is_err()
        && let Some(top) = created
    {
        remove_if_unused(&out, &top);
    }
    result
}

/// The flags that change the search, as recorded in the manifest and the journal.
fn recorded_flags(args: &ExploreArgs) -> Value {
    json!({
        "initial": args.initial,
        "levels": args.levels,
        "budget": args.budget,
        "halo": if args.halo { Some(true) } else if args.no_halo { Some(false) } else { None },
        "set": args.set,
    })
}

/// The command that continues this search.
fn resume_command(args: &ExploreArgs, out: &Path) -> String {
    let mut cmd = format!("wmr explore {} --out {} --resume", args.spec.display(), out.display());
    for (flag, v) in
        [("--initial", args.initial.map(|v| v.to_string())), ("--levels", args.levels.map(|v| v.to_string()))]
            .into_iter()
            .chain([("--budget", args.budget.map(|v| v.to_string()))])
    {
        if let Some(v) = v {
            cmd += &format!(" {flag} {v}");
        }
    }
    if args.halo {
        cmd += " --halo";
    }
    if args.no_halo {
        cmd += " --no-halo";
    }
    for s in &args.set {
        cmd += &format!(" --set {s}");
    }
    cmd
}

/// Rows into the journal, keeping each one's outcome for the refinement.
struct Recording<'a> {
    sink: &'a mut JournalSink,
    boundary: &'a Boundary,
    known: &'a mut Known,
}

impl RowSink for Recording<'_> {
    fn push(&mut self, row: ResultRow) -> Result<()> {
        self.known.insert(row.index, (row.run_id.clone(), Outcome::of(&row.record, self.boundary)));
        self.sink.push(row)
    }

    fn tick(&mut self) -> Result<()> {
        self.sink.tick()
    }
}

/// The outcomes of the runs in the journal.
fn read_known(journal: &Journal, schema: &arrow_schema::SchemaRef, boundary: &Boundary) -> Result<Known> {
    let mut known = Known::new();
    let metric = boundary.metric().map(str::to_owned);
    journal.read(schema, |batch| {
        let index = batch.column_by_name("index").expect("journal rows have an index").as_primitive::<UInt64Type>();
        let ids = wmr_runner::table::text_values(batch.column_by_name("run_id").expect("rows have a run id"));
        let statuses = wmr_runner::table::text_values(batch.column_by_name("status").expect("rows have a status"));
        let values =
            metric.as_ref().and_then(|m| batch.column_by_name(m)).map(|c| c.as_primitive::<Float64Type>().clone());
        let (Some(ids), Some(statuses)) = (ids, statuses) else { return Ok(()) };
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

fn in_folder(args: &ExploreArgs, spec: &ExploreSpec, dir: &Path, threads: usize) -> Result<ExitCode> {
    let _lock = FolderLock::acquire(dir)?;
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&stop)))
            .context("cannot install the interrupt handler")?;
    }
    let search = &spec.search;
    let table = dir.join(TABLE);
    let journal_exists = Journal::exists(dir);
    let complete_table = table.exists() && table_status(&table)? == "complete";
    let flags = recorded_flags(args);
    if args.resume && !journal_exists && complete_table {
        let manifest = table_manifest(&table)?;
        if manifest["spec_hash"].as_str() != Some(spec_hash(&spec.text).as_str()) || manifest["flags"] != flags {
            bail!(
                "{} is complete but holds another search (another file or flags); pass --force without --resume to replace it",
                table.display()
            );
        }
        if !args.quiet {
            eprintln!("wmr: {} is complete; nothing to resume", table.display());
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mode = if args.resume {
        OpenMode::Resume { force: args.force }
    } else if journal_exists && !args.force {
        bail!(
            "{} holds an interrupted search; continue it with `{}`, or pass --force to start over",
            dir.display(),
            resume_command(args, dir)
        );
    } else if complete_table && !args.force {
        bail!(
            "{} already holds a results table; pass --force to replace it (the old table stays until the new search completes), or --out DIR to write elsewhere",
            dir.display()
        );
    } else {
        OpenMode::Fresh
    };

    let paths: Vec<_> = search.lattice.axes.iter().map(|a| a.path).collect();
    let columns = param_columns(&paths);
    let schema = Arc::new(results_schema(&columns, HashMap::new()));
    let per_point = search.boundary.runs_per_point() as u64;
    let capacity = (search.budget as u64).min(search.lattice.node_count().saturating_mul(per_point));
    let mut extra = Map::new();
    extra.insert("flags".into(), flags.clone());
    let identity = JournalIdentity {
        spec_hash: spec_hash(&spec.text),
        build: build_id(),
        runs: capacity,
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
    let mut known =
        if recovery.done_count() > 0 { read_known(&journal, &schema, &search.boundary)? } else { Known::new() };
    let already = known.len();

    let lattice = &search.lattice;
    if !args.quiet {
        let steps: Vec<String> = lattice
            .axes
            .iter()
            .map(|a| {
                if a.log {
                    format!("{} ×{:.4}", a.path.path(), (a.high / a.low).powf(1.0 / (lattice.n - 1) as f64))
                } else {
                    format!(
                        "{} {}",
                        a.path.path(),
                        wmr_runner::table::format_number((a.high - a.low) / (lattice.n - 1) as f64)
                    )
                }
            })
            .collect();
        let resumed = if already > 0 { format!(", {already} runs already done") } else { String::new() };
        eprintln!(
            "wmr: explore `{}`: {}; {} to {} nodes per axis (steps: {}), budget {} runs, on {threads} threads -> {}{resumed}",
            spec.name,
            search.boundary.describe(),
            lattice.initial,
            lattice.n,
            steps.join(", "),
            search.budget,
            table.display()
        );
    }

    let durable = WriterOptions { max_delay: Duration::from_secs_f64(args.durable_every), ..WriterOptions::default() };
    let writer = journal.writer(schema.clone(), durable)?;
    let mut sink = JournalSink::new(writer, schema.clone(), columns.clone());
    let started = Instant::now();
    let mut explorer = Explorer::new(search.clone()).map_err(|e| anyhow!("{}: [explore] {e}", args.spec.display()))?;
    let mut generations: Vec<Value> = Vec::new();
    let mut interrupted = false;
    let mut simulated = 0usize;
    while let Some(generation) = explorer.next_generation() {
        let runs = GenerationRuns { search, base: &spec.base, generation: &generation, columns: &columns };
        let ids: Vec<String> =
            (0..runs.len()).map(|p| runs.scenario(p).map(|s| s.run_id()).unwrap_or_default()).collect();
        let index = |p: usize| (generation.first_run + p) as u64;
        let todo = |p: usize| known.get(&index(p)).is_none_or(|(id, _)| *id != ids[p]);
        let todo_count = (0..runs.len()).filter(|&p| todo(p)).count();
        let t0 = Instant::now();
        if todo_count > 0 {
            let marks: Vec<bool> = (0..runs.len()).map(todo).collect();
            let todo = |p: usize| marks[p];
            let options = ExecuteOptions {
                threads,
                timeout: args.run_timeout.map(Duration::from_secs_f64),
                max_steps: args.max_steps,
                todo: Some(&todo),
            };
            let mut recording = Recording { sink: &mut sink, boundary: &search.boundary, known: &mut known };
            let summary = execute_runs(&runs, &mut recording, options, &stop, &mut ())?;
            simulated += summary.written;
            if summary.interrupted || stop.load(Ordering::Relaxed) {
                interrupted = true;
                break;
            }
        }
        let r = search.boundary.runs_per_point();
        let mut inside = 0usize;
        for (k, &node) in generation.nodes.iter().enumerate() {
            let outcomes: Vec<Outcome> = (0..r)
                .map(|j| known.get(&index(k * r + j)).map(|(_, o)| *o).expect("every run of the generation is known"))
                .collect();
            let label = search.boundary.label(&outcomes);
            inside += usize::from(label);
            explorer.record(node, label);
        }
        if !args.quiet {
            eprintln!(
                "wmr: generation {}: {} points ({} runs, {} new), {} cells refined, {} {} / {} {}, {:.1} s",
                generation.number,
                generation.nodes.len(),
                runs.len(),
                todo_count,
                generation.refined,
                inside,
                search.boundary.sides().0,
                generation.nodes.len() - inside,
                search.boundary.sides().1,
                t0.elapsed().as_secs_f64()
            );
        }
        generations.push(json!({
            "generation": generation.number,
            "points": generation.nodes.len(),
            "runs": runs.len(),
            "refined": generation.refined,
            "first_run": generation.first_run,
        }));
    }
    sink.flush()?;

    // Only the runs handed out belong to the table: a forced resume of another search
    // may have left rows of indices beyond them in the journal.
    let after = journal.recover()?;
    let handed_out = explorer.runs() as u64;
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for s in Status::ALL {
        let c = (0..handed_out).filter(|&i| after.status(i) == Some(s.as_str())).count() as u64;
        if c > 0 || s != Status::Timeout {
            counts.insert(s.as_str().to_owned(), c);
        }
    }
    let rows = (0..handed_out).filter(|&i| after.is_done(i)).count() as u64;
    let stop_reason = explorer.stopped();
    let dense = lattice.node_count() * per_point;
    let manifest = json!({
        "name": spec.name,
        "kind": "explore",
        "spec_file": args.spec.display().to_string(),
        "spec_text": spec.text,
        "spec_hash": spec_hash(&spec.text),
        "description": spec.description,
        "flags": flags,
        "set": args.set,
        "runs": rows,
        "rows": rows,
        "status_counts": counts,
        "interrupted": interrupted,
        "tool": format!("wmr {}", env!("CARGO_PKG_VERSION")),
        "build": build_id(),
        "threads": threads,
        "elapsed_s": started.elapsed().as_secs_f64(),
        "parameter_columns": columns.iter().map(|c| json!([c.name, c.param.path()])).collect::<Vec<_>>(),
        "explore": {
            "boundary": search.boundary.describe(),
            "axes": lattice.axes.iter().map(|a| json!({"path": a.path.path(), "low": a.low, "high": a.high, "log": a.log})).collect::<Vec<_>>(),
            "initial": lattice.initial,
            "levels": lattice.levels,
            "nodes_per_axis": lattice.n,
            "halo": search.halo,
            "budget": search.budget,
            "generations": generations,
            "stop": stop_reason.map(|s| s.name()),
            "dense_runs": dense,
        },
    });
    let text = serde_json::to_string(&manifest)?;
    let status = if interrupted { "interrupted" } else { "complete" };
    let metadata = vec![(MANIFEST_KEY.to_owned(), text), (STATUS_KEY.to_owned(), status.to_owned())];
    let journal_dir = journal.dir().to_owned();
    let write = |journal: &Journal| -> Result<()> {
        journal.finalize_below(&table, schema.clone(), metadata.clone(), handed_out)?;
        let path = dir.join("manifest.json");
        let tmp = dir.join(".manifest.json.tmp");
        std::fs::write(&tmp, serde_json::to_string_pretty(&manifest)? + "\n")
            .and_then(|_| std::fs::rename(&tmp, &path))
            .with_context(|| format!("cannot write {}", path.display()))
    };
    if interrupted {
        if !complete_table {
            write(&journal)?;
        }
        let kept = if complete_table {
            format!("the previous complete table {} is untouched", table.display())
        } else {
            format!("{} holds them, marked interrupted", table.display())
        };
        eprintln!(
            "wmr: interrupted after {rows} runs, all durable in {}; {kept}\nwmr: continue with: {}",
            journal_dir.display(),
            resume_command(args, dir)
        );
        return Ok(ExitCode::from(130));
    }
    write(&journal)?;
    journal.remove()?;
    // A metric that no ok run has (a post-fault metric without a fault) puts every point
    // outside.
    let no_value = counts.get("ok").is_some_and(|&ok| ok > 0)
        && !(0..handed_out).any(|i| known.get(&i).is_some_and(|(_, o)| o.value.is_some()));
    if !args.quiet {
        let counts: Vec<String> = counts.iter().map(|(k, v)| format!("{v} {k}")).collect();
        eprintln!(
            "wmr: {rows} runs ({}; {simulated} simulated now) in {} generations, {:.1} s -> {}",
            counts.join(", "),
            explorer.generations(),
            started.elapsed().as_secs_f64(),
            dir.display()
        );
        let why = stop_reason.map_or(String::new(), |s| s.describe());
        eprintln!(
            "wmr: stopped because {why}; a dense grid of the same resolution needs {dense} runs ({:.1}× as many)",
            dense as f64 / rows.max(1) as f64
        );
        if let Some(metric) = search.boundary.metric().filter(|_| no_value) {
            eprintln!(
                "wmr: no run has a value of {metric} (e.g. a post-fault metric without a fault): every point is outside"
            );
        } else if matches!(stop_reason, Some(Stop::NoBoundary)) && explorer.generations() == 1 {
            eprintln!("wmr: every point of the initial grid is on one side: widen the axes or refine the initial grid");
        }
    }
    let failed = counts.get("failed").copied().unwrap_or(0) + counts.get("timeout").copied().unwrap_or(0);
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
