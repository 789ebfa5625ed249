//! `wmr explore`: an adaptive boundary search ([`wmr_runner::search::explore`]) into an
//! output folder with the guarantees of `wmr sweep` (the folder routine,
//! [`wmr_runner::run::folder`]): one writer per folder, every finished run durable in the
//! journal within `--durable-every` seconds, an exact `--resume` (the generations are
//! replayed from the journal's outcomes and only missing runs are simulated), `--retry`
//! of timed-out or failed runs, and `runs.parquet` written from the journal only at the
//! end.

use std::collections::HashMap;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow};
use wmr_model::Named;
use wmr_runner::run::execute::{ExecuteOptions, RowSink, Runs, execute_runs};
use wmr_runner::run::folder::{self, Request};
use wmr_runner::run::rows::{JournalSink, ResultRow, RowsError, param_columns, results_schema};
use wmr_runner::search::explore::file::{ExploreSpec, Overrides};
use wmr_runner::search::explore::{Boundary, Explorer, GenerationRuns, Outcome, Stop};
use wmr_scenario::scenario::parse_overrides;
use wmr_scenario::simulation::Status;
use wmr_store::manifest::{ExploreAxis, ExploreFlags, ExploreGeneration, ExploreRecord, Kind, Manifest};

use super::{exit_code, install_stop, print_event, search_identity, start_of, threads};
use crate::args::ExploreArgs;

/// The outcome of every run handed out so far, by run index, with its run id.
type Known = HashMap<u64, (String, Outcome)>;

/// Runs `wmr explore`.
pub fn explore(args: ExploreArgs) -> Result<ExitCode> {
    let overrides = Overrides {
        initial: args.initial,
        levels: args.levels,
        budget: args.budget,
        halo: flags(&args).halo,
        set: parse_overrides(&args.set).map_err(|e| anyhow!("--set: {e}"))?,
    };
    let spec = ExploreSpec::load(&args.spec, &overrides).map_err(|e| anyhow!(e))?;
    let threads = threads(args.exec.threads, false)?;
    let start = start_of(&args.folder)?;
    let out = args.folder.out.clone().unwrap_or_else(|| Path::new("results").join(&spec.name));
    in_folder(&args, &spec, &out, threads, start)
}

/// The flags that change the search, as recorded in the manifest and the journal.
fn flags(args: &ExploreArgs) -> ExploreFlags {
    ExploreFlags {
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
    }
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
    if let Some(t) = args.exec.run_timeout {
        cmd += &format!(" --run-timeout {t}");
    }
    if let Some(n) = args.exec.max_steps {
        cmd += &format!(" --max-steps {n}");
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
    fn push(&mut self, row: ResultRow) -> Result<(), RowsError> {
        self.known.insert(row.index, (row.run_id.clone(), Outcome::of(&row.record, self.boundary)));
        self.sink.push(row)
    }

    fn tick(&mut self) -> Result<(), RowsError> {
        self.sink.tick()
    }
}

fn in_folder(
    args: &ExploreArgs,
    spec: &ExploreSpec,
    dir: &Path,
    threads: usize,
    start: folder::Start,
) -> Result<ExitCode> {
    let search = &spec.search;
    let quiet = args.folder.quiet;
    let paths: Vec<_> = search.lattice.axes.iter().map(|a| a.path).collect();
    let columns = param_columns(&paths);
    let schema = Arc::new(results_schema(&columns, HashMap::new()));
    let per_point = search.boundary.runs_per_point() as u64;
    let capacity = (search.budget as u64).min(search.lattice.node_count().saturating_mul(per_point));
    let flags = flags(args);
    let identity = search_identity(&spec.text, capacity, &schema, &args.set, &args.exec, &flags)?;
    let limits = identity.limits.unwrap_or_default();
    let plan = folder::prepare(Request {
        dir,
        command: "wmr explore",
        what: "boundary search",
        identity,
        schema: schema.clone(),
        start,
        force: args.folder.force,
        resume_command: resume_command(args, dir),
    })?;
    let mut events = |e| print_event(e, quiet);
    if plan.is_complete() {
        plan.complete(&mut events);
        return Ok(ExitCode::SUCCESS);
    }
    let stop = install_stop()?;
    let folder = plan.start(&mut events)?;
    let table = folder.table_path();
    let mut known: Known = folder
        .known(&search.boundary.metric().into_iter().collect::<Vec<_>>())?
        .into_iter()
        .map(|(i, k)| {
            let status = Status::from_name(&k.status).unwrap_or(Status::Failed);
            (i, (k.run_id, Outcome { status, phase: k.phase, value: k.values.first().copied().flatten() }))
        })
        .collect();
    let already = known.len();

    let lattice = &search.lattice;
    if !quiet {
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
                        wmr_store::table::format_number((a.high - a.low) / (lattice.n - 1) as f64)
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

    let mut sink = folder.sink(columns.clone(), Duration::from_secs_f64(args.folder.durable_every))?;
    let started = Instant::now();
    let cache = std::sync::Mutex::new(HashMap::new());
    let mut explorer = Explorer::new(search.clone()).map_err(|e| anyhow!("{}: [explore] {e}", args.spec.display()))?;
    let mut generations: Vec<ExploreGeneration> = Vec::new();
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
                timeout: args.exec.run_timeout.map(Duration::from_secs_f64),
                max_steps: args.exec.max_steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX)),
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
        if !quiet {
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
        generations.push(ExploreGeneration {
            generation: generation.number,
            points: generation.nodes.len(),
            runs: runs.len(),
            refined: generation.refined,
            first_run: generation.first_run as u64,
        });
    }
    sink.flush()?;
    drop(sink);

    // Only the runs handed out belong to the table: a forced resume of another search
    // may have left rows of indices beyond them in the journal.
    let handed_out = explorer.runs() as u64;
    let stop_reason = explorer.stopped();
    let dense = lattice.node_count() * per_point;
    let record = ExploreRecord {
        flags,
        boundary: search.boundary.describe(),
        axes: lattice
            .axes
            .iter()
            .map(|a| ExploreAxis { path: a.path.path(), low: a.low, high: a.high, log: a.log })
            .collect(),
        initial: lattice.initial,
        levels: lattice.levels,
        nodes_per_axis: lattice.n,
        halo: search.halo,
        budget: search.budget,
        generations,
        stop: stop_reason.map(|s| s.name().to_owned()),
        dense_runs: dense as usize,
    };
    let mut manifest = Manifest::begin(
        Kind::Explore(record),
        &spec.name,
        &spec.description,
        &args.spec.display().to_string(),
        &spec.text,
        args.set.clone(),
        handed_out,
    );
    manifest.threads = threads;
    manifest.limits = limits;
    manifest.parameter_columns = columns.iter().map(|c| (c.name.clone(), c.param.path())).collect();
    manifest.elapsed_s = started.elapsed().as_secs_f64();
    let finished = folder.finish(manifest, 0..handed_out, interrupted, &mut events)?;
    let (folder::Finished::Complete(manifest) | folder::Finished::Interrupted(manifest)) = &finished;
    if matches!(finished, folder::Finished::Interrupted(_)) {
        return Ok(exit_code(&finished));
    }
    let rows = manifest.rows;
    let counts = manifest.status_counts;
    // A metric that no ok run has (a post-fault metric without a fault) puts every point
    // outside.
    let no_value = counts.ok > 0 && !(0..handed_out).any(|i| known.get(&i).is_some_and(|(_, o)| o.value.is_some()));
    if !quiet {
        eprintln!(
            "wmr: {rows} runs ({}; {simulated} new, of {} distinct scenarios simulated) in {} generations, {:.1} s -> {}",
            counts.describe(),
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
    Ok(exit_code(&finished))
}
