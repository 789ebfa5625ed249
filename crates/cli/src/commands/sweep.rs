//! `wmr sweep`: a sweep into an output folder that is never left corrupt and never loses
//! a finished run (the folder routine, [`wmr_runner::run::folder`]).
//!
//! With `--shard I/N` (or inside a Slurm array job) the sweep runs one shard of a split
//! ([`wmr_runner::cluster::shard`]) in its own folder `OUT/shards/I-of-N/`, with
//! everything above per shard; `wmr merge OUT` combines the shards.

use std::collections::HashMap;
use std::ops::Range;
use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::time::Duration;

use anyhow::{Result, anyhow, bail};
use wmr_runner::cluster::shard::{self, Shard, ShardPlan};
use wmr_runner::run::execute::{ExecuteOptions, execute};
use wmr_runner::run::folder::{self, Finished, Request};
use wmr_runner::run::rows::{param_columns, results_schema};
use wmr_scenario::cost::CostModel;
use wmr_scenario::scenario::parse_overrides;
use wmr_scenario::sweep::Sweep;
use wmr_store::journal::{JournalIdentity, schema_hash};
use wmr_store::manifest::{Kind, Manifest, RunLimits, ShardInfo};
use wmr_store::provenance::{build_id, spec_hash};

use super::{exit_code, install_stop, print_event, start_of, threads};
use crate::args::SweepArgs;
use crate::progress::{Reporter, human};

/// Runs `wmr sweep`.
pub fn sweep(args: SweepArgs) -> Result<ExitCode> {
    let explicit = args.shard.as_deref().map(Shard::parse).transpose()?;
    let from_slurm = shard::from_environment(|name| std::env::var(name).ok())?;
    let chosen = shard::resolve(explicit, from_slurm)?;
    let threads = threads(args.exec.threads, true)?;
    let start = start_of(&args.folder)?;
    let overrides = parse_overrides(&args.set).map_err(|e| anyhow!("{e}"))?;
    let sweep = super::load_sweep(&args.spec, args.max_runs)?.with_overrides(overrides)?;
    let top = args.folder.out.clone().unwrap_or_else(|| Path::new("results").join(&sweep.name));
    let quiet = args.folder.quiet;

    // The split, checked against one already in the folder (nothing is written yet).
    let split = match chosen {
        None => None,
        Some(shard) => {
            let plan = ShardPlan::new(&sweep, shard.count)?;
            if top.exists() && !top.is_dir() {
                bail!("--out {}: not a folder", top.display());
            }
            let stored = ShardPlan::read(&top)?;
            if let Some(stored) = &stored
                && !args.folder.force
            {
                let differences = plan.differences(stored);
                if !differences.is_empty() {
                    bail!(
                        "{}: {}; use another --out, or pass --force to split this folder anew",
                        ShardPlan::path_in(&top).display(),
                        differences.join("; ")
                    );
                }
            }
            let write_plan = stored.is_none() || args.folder.force;
            Some((shard, plan, write_plan))
        }
    };
    let dir = split.as_ref().map_or(top.clone(), |(shard, _, _)| shard.dir_in(&top));
    let range: Range<u64> = split.as_ref().map_or(0..sweep.len() as u64, |(shard, plan, _)| plan.range(*shard));
    let runs = range.end - range.start;

    let columns = param_columns(&sweep.varied());
    let schema = Arc::new(results_schema(&columns, HashMap::new()));
    let shard_info = split.as_ref().map(|(shard, _, _)| ShardInfo {
        index: shard.index,
        count: shard.count,
        first: range.start,
        end: range.end,
        sweep_runs: sweep.len() as u64,
    });
    let overrides: Vec<String> = sweep.overrides.iter().map(|(p, v)| format!("{}={v}", p.path())).collect();
    let identity = JournalIdentity {
        spec_hash: spec_hash(&sweep.text),
        build: build_id(),
        runs: sweep.len() as u64,
        schema_hash: schema_hash(&schema),
        overrides: overrides.clone(),
        shard: shard_info,
        limits: None,
        settings: None,
    };
    let plan = folder::prepare(Request {
        dir: &dir,
        command: "wmr sweep",
        what: "sweep",
        identity,
        schema: schema.clone(),
        start,
        force: args.folder.force,
        resume_command: resume_command(&args, &top, split.as_ref().map(|s| s.0)),
    })?;
    let mut events = |e| print_event(e, quiet);
    if plan.is_complete() {
        plan.complete(&mut events);
        return Ok(ExitCode::SUCCESS);
    }

    // The estimate of what is left to do, before anything is changed.
    let todo_count = (range.start..range.end).filter(|&i| plan.todo(i)).count();
    let model = CostModel::calibrate();
    let work = range_seconds(&model, &sweep, &range) * todo_count as f64 / runs.max(1) as f64;
    let wall = work / threads as f64;
    if wall > args.max_hours * 3600.0 {
        bail!(
            "the sweep is estimated at {} on {threads} thread(s), above --max-hours {}; raise --max-hours to run it (`wmr plan` shows the estimate)",
            human(wall),
            args.max_hours
        );
    }
    if let Some((_, split_plan, true)) = &split {
        split_plan.write(&top)?;
    }
    let stop = install_stop()?;
    let mut folder = plan.start(&mut events)?;
    if folder.must_verify() {
        let expected = |i: u64| {
            (range.contains(&i) && (i as usize) < sweep.len())
                .then(|| sweep.scenario(i as usize).ok().map(|s| s.run_id()))
                .flatten()
        };
        folder.mark_stale(&expected, &mut events)?;
    }
    let todo_count = (range.start..range.end).filter(|&i| folder.todo(i)).count();
    let work = range_seconds(&model, &sweep, &range) * todo_count as f64 / runs.max(1) as f64;
    let wall = work / threads as f64;
    if !quiet {
        let done = runs as usize - todo_count;
        let resumed = if done > 0 { format!(", {done} already done") } else { String::new() };
        let part = split.as_ref().map_or(String::new(), |(shard, _, _)| {
            format!(" shard {shard} (runs {}-{} of {})", range.start, range.end - 1, sweep.len())
        });
        eprintln!(
            "wmr: sweep `{}`{part}: {todo_count} runs{resumed} on {threads} threads -> {} (estimated {})",
            sweep.name,
            folder.table_path().display(),
            human(wall)
        );
    }

    let mut sink = folder.sink(columns.clone(), Duration::from_secs_f64(args.folder.durable_every))?;
    let mut reporter = Reporter::new(&sweep, model, work, quiet);
    let todo = |i: usize| range.contains(&(i as u64)) && folder.todo(i as u64);
    let options = ExecuteOptions {
        threads,
        timeout: args.exec.run_timeout.map(Duration::from_secs_f64),
        max_steps: args.exec.max_steps.map(|n| usize::try_from(n).unwrap_or(usize::MAX)),
        todo: Some(&todo),
    };
    let summary = execute(&sweep, &columns, &mut sink, options, &stop, &mut reporter)?;
    sink.flush()?;
    drop(sink);

    let mut manifest = Manifest::begin(
        Kind::Sweep,
        &sweep.name,
        &sweep.description,
        &sweep.path.display().to_string(),
        &sweep.text,
        overrides,
        runs,
    );
    manifest.threads = threads;
    manifest.limits = RunLimits { run_timeout: args.exec.run_timeout, max_steps: args.exec.max_steps };
    manifest.parameter_columns = columns.iter().map(|c| (c.name.clone(), c.param.path())).collect();
    manifest.shard = shard_info;
    manifest.elapsed_s = summary.elapsed;
    let dir_shown = folder.dir().display().to_string();
    let finished = folder.finish(manifest, range.clone(), summary.interrupted, &mut events)?;
    let manifest = match &finished {
        Finished::Complete(m) | Finished::Interrupted(m) => m,
    };
    if !quiet {
        eprintln!(
            "wmr: {} rows ({}) in {:.1} s -> {dir_shown}",
            manifest.rows,
            manifest.status_counts.describe(),
            summary.elapsed
        );
    }
    if args.check_step {
        match (&finished, &split) {
            (Finished::Complete(_), None) => {
                let out = dir.join("step-check.csv");
                super::tables::step_check_of(&dir, &args.step, threads, &out, quiet)?;
            }
            (Finished::Complete(_), Some(_)) => {
                eprintln!("wmr: --check-step: a shard is checked after the merge: wmr step-check {}", top.display())
            }
            (Finished::Interrupted(_), _) => eprintln!("wmr: --check-step: not run on an interrupted sweep"),
        }
    }
    Ok(exit_code(&finished))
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
