//! `wmr explore`: an adaptive boundary search ([`wmr_runner::explore`]) into an output
//! folder with the guarantees of `wmr sweep` — one writer per folder, every finished
//! run durable in the journal within two seconds, an exact `--resume` (the generations
//! are replayed from the journal's outcomes and only missing runs are simulated), and
//! `runs.parquet` written from the journal only at the end.

use std::collections::HashMap;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow, bail};
use serde_json::{Value, json};
use wmr_runner::execute::{ExecuteOptions, RowSink, Runs, execute_runs};
use wmr_runner::explore::file::{ExploreSpec, Overrides};
use wmr_runner::explore::{Boundary, Explorer, GenerationRuns, Outcome, Stop};
use wmr_runner::journal::WriterOptions;
use wmr_runner::manifest::{build_id, spec_hash};
use wmr_runner::output::{JournalSink, ResultRow, param_columns, results_schema};
use wmr_runner::scenario::parse_overrides;

use crate::cli::ExploreArgs;
use crate::search_folder::{Known, Opened, Request, SearchFolder, TABLE};
use crate::sweep_command::{MAX_THREADS, create_folder, remove_if_unused};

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
    let numbers =
        [("--initial", args.initial), ("--levels", args.levels.map(|v| v as usize)), ("--budget", args.budget)];
    for (flag, v) in numbers {
        if let Some(v) = v {
            cmd += &format!(" {flag} {v}");
        }
    }
    for (flag, on) in [("--halo", args.halo), ("--no-halo", args.no_halo)] {
        if on {
            cmd += &format!(" {flag}");
        }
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

fn in_folder(args: &ExploreArgs, spec: &ExploreSpec, dir: &Path, threads: usize) -> Result<ExitCode> {
    let search = &spec.search;
    let flags = recorded_flags(args);
    let paths: Vec<_> = search.lattice.axes.iter().map(|a| a.path).collect();
    let columns = param_columns(&paths);
    let schema = Arc::new(results_schema(&columns, HashMap::new()));
    let per_point = search.boundary.runs_per_point() as u64;
    let capacity = (search.budget as u64).min(search.lattice.node_count().saturating_mul(per_point));
    let folder = match SearchFolder::open(Request {
        dir,
        what: "search",
        spec_text: &spec.text,
        flags: flags.clone(),
        runs: capacity,
        schema: schema.clone(),
        metric: search.boundary.metric(),
        resume: args.resume,
        force: args.force,
        quiet: args.quiet,
        resume_command: resume_command(args, dir),
    })? {
        Opened::Complete => return Ok(ExitCode::SUCCESS),
        Opened::Open(folder) => *folder,
    };
    let stop = Arc::clone(&folder.stop);
    let table = dir.join(TABLE);
    let mut known = folder.known.clone();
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
    let writer = folder.journal.writer(schema.clone(), durable)?;
    let mut sink = JournalSink::new(writer, schema.clone(), columns.clone());
    let started = Instant::now();
    let cache = std::sync::Mutex::new(HashMap::new());
    let mut explorer = Explorer::new(search.clone()).map_err(|e| anyhow!("{}: [explore] {e}", args.spec.display()))?;
    let mut generations: Vec<Value> = Vec::new();
    let mut interrupted = false;
    let mut simulated = 0usize;
    while let Some(generation) = explorer.next_generation() {
        let runs = GenerationRuns {
            search,
            base: &spec.base,
            generation: &generation,
            columns: &columns,
            cache: Some(&cache),
        };
        let index = |p: usize| (generation.first_run + p) as u64;
        // A run is done when the journal holds a row of its index made from its scenario.
        let marks: Vec<bool> = (0..runs.len())
            .map(|p| {
                known
                    .get(&index(p))
                    .is_none_or(|(id, _)| runs.scenario(p).map(|s| s.run_id()).unwrap_or_default() != *id)
            })
            .collect();
        let todo_count = marks.iter().filter(|&&m| m).count();
        let t0 = Instant::now();
        if todo_count > 0 {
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
    let handed_out = explorer.runs() as u64;
    let (counts, rows) = folder.counts(handed_out)?;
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
        "status_counts": counts.iter().map(|(s, c)| (s.clone(), json!(c))).collect::<serde_json::Map<_, _>>(),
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
    if let Some(code) = folder.finish(&manifest, interrupted, handed_out)? {
        return Ok(code);
    }
    // A metric that no ok run has (a post-fault metric without a fault) puts every point
    // outside.
    let ok = counts.iter().find(|(s, _)| s == "ok").map_or(0, |(_, c)| *c);
    let no_value = ok > 0 && !(0..handed_out).any(|i| known.get(&i).is_some_and(|(_, o)| o.value.is_some()));
    if !args.quiet {
        let counts: Vec<String> = counts.iter().map(|(k, v)| format!("{v} {k}")).collect();
        eprintln!(
            "wmr: {rows} runs ({}; {simulated} new, of {} distinct scenarios simulated) in {} generations, {:.1} s -> {}",
            counts.join(", "),
            cache.lock().map_or(0, |c| c.len()),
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
    let failed: u64 = counts.iter().filter(|(s, _)| s == "failed" || s == "timeout").map(|(_, c)| c).sum();
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}
