//! The subcommands, one module per kind of work, and what they share: the output folder's
//! messages, worker threads, how a command starts (`--resume`, `--retry`), the stop flag
//! of Ctrl-C and SIGTERM, and exit codes.

use std::path::Path;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::{Context, Result, anyhow, bail};
use wmr_model::Named;
use wmr_runner::run::folder::{Finished, FolderEvent, Start};
use wmr_scenario::simulation::Status;
use wmr_scenario::sweep::Sweep;

use crate::args::{Cli, Command, ExecArgs, FolderArgs};

pub mod answers;
pub mod describe;
pub mod explore;
pub mod merge;
pub mod run;
pub mod sweep;
pub mod tables;
pub mod tune;
pub mod worst;

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run::run(args),
        Command::Sweep(args) => sweep::sweep(args),
        Command::Plan(args) => describe::plan(args),
        Command::Params => describe::params(),
        Command::Plot(args) => run::plot(args),
        Command::Best(args) => tables::best(args),
        Command::Check(args) => tables::check(args),
        Command::Compare(args) => tables::compare(args),
        Command::Report(args) => tables::report(args),
        Command::Merge(args) => merge::merge(args),
        Command::Sensitivity(args) => answers::sensitivity(args),
        Command::Worst(args) => worst::worst(args),
        Command::Explore(args) => explore::explore(args),
        Command::Boundary(args) => answers::boundary(args),
        Command::Tune(args) => tune::tune(args),
        Command::Pareto(args) => tune::pareto(args),
        Command::StepCheck(args) => tables::step_check(args),
    }
}

/// The most worker threads a command may ask for.
pub const MAX_THREADS: usize = 1024;
/// The CPUs Slurm gives each task (`--cpus-per-task`), the default of `--threads`.
pub const CPUS_VAR: &str = "SLURM_CPUS_PER_TASK";

/// The worker threads: `--threads`, else (with `slurm`) `SLURM_CPUS_PER_TASK` inside
/// Slurm, else one per core.
pub fn threads(flag: Option<usize>, slurm: bool) -> Result<usize> {
    match flag {
        Some(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
        Some(n) => bail!("--threads {n}: expected 1 to {MAX_THREADS} worker threads (default: one per core)"),
        None => match std::env::var(CPUS_VAR).ok().filter(|_| slurm) {
            Some(text) => match text.trim().parse::<usize>() {
                Ok(n) if (1..=MAX_THREADS).contains(&n) => Ok(n),
                _ => bail!("{CPUS_VAR}={text}: expected 1 to {MAX_THREADS} CPUs per task (or pass --threads)"),
            },
            None => Ok(rayon::current_num_threads().min(MAX_THREADS)),
        },
    }
}

/// How a command starts in its folder: `--resume`, `--retry STATUS,…` (statuses checked
/// here), or afresh.
pub fn start_of(args: &FolderArgs) -> Result<Start> {
    if args.retry.is_empty() {
        return Ok(if args.resume { Start::Resume } else { Start::Fresh });
    }
    let mut statuses = Vec::new();
    for s in &args.retry {
        match Status::from_name(s.trim()).filter(|s| *s != Status::Ok) {
            Some(status) => statuses.push(status.name().into_owned()),
            None => bail!("--retry {s}: expected statuses among failed, diverged, timeout"),
        }
    }
    Ok(Start::Retry(statuses))
}

/// Reads and expands the sweep file at `path`.
pub fn load_sweep(path: &Path, max_runs: usize) -> Result<Sweep> {
    let kind = std::fs::metadata(path).map_err(|e| anyhow!("{}: cannot read the sweep file: {e}", path.display()))?;
    if !kind.is_file() {
        bail!("{}: not a regular file; expected a sweep file (TOML)", path.display());
    }
    let text =
        std::fs::read_to_string(path).map_err(|e| anyhow!("{}: cannot read the sweep file: {e}", path.display()))?;
    Ok(Sweep::parse(path, &text, max_runs)?)
}

/// A stop flag that Ctrl-C and SIGTERM set; a second signal exits at once (exit 130),
/// and what is durable stays intact.
pub fn install_stop() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(signal, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(signal, Arc::clone(&stop)))
            .context("cannot install the interrupt handler")?;
    }
    Ok(stop)
}

/// Prints what the folder routine tells (on stderr; interruptions even when `quiet`).
pub fn print_event(event: FolderEvent, quiet: bool) {
    match event {
        FolderEvent::NothingToResume { dir } if !quiet => {
            eprintln!("wmr: nothing to resume in {}; starting afresh", dir.display());
        }
        FolderEvent::AlreadyComplete { table } if !quiet => {
            eprintln!("wmr: {} is complete; nothing to resume", table.display());
        }
        FolderEvent::Discarded { path, reason } => {
            eprintln!("wmr: discarded a damaged journal part {} ({reason}); its runs are recomputed", path.display());
        }
        FolderEvent::ResumingDespite { change } => eprintln!("wmr: resuming despite a change: {change}"),
        FolderEvent::Stale { rows } => {
            eprintln!("wmr: {rows} rows of the journal are of scenarios that changed; they are run again");
        }
        FolderEvent::Interrupted { rows, runs, journal, table, kept_previous, resume_command } => {
            let kept = if kept_previous {
                format!("the previous complete table {} is untouched", table.display())
            } else {
                format!("{} holds them, marked interrupted", table.display())
            };
            eprintln!(
                "wmr: interrupted after {rows} of {runs} runs, all durable in {}; {kept}\nwmr: continue with: {resume_command}",
                journal.display()
            );
        }
        _ => {}
    }
}

/// The exit code of a command that wrote a table: 130 when interrupted, 1 when some
/// runs failed or timed out (diverged runs are data), else 0.
pub fn exit_code(finished: &Finished) -> ExitCode {
    match finished {
        Finished::Interrupted(_) => ExitCode::from(130),
        Finished::Complete(m) if m.status_counts.unfinished() > 0 => ExitCode::from(1),
        Finished::Complete(_) => ExitCode::SUCCESS,
    }
}

/// The journal identity of a search (`explore`, `worst`, `tune`): its file, this build,
/// its run capacity, its columns, the `--set` values, the run limits (which change its
/// later runs) and its resolved settings.
pub fn search_identity(
    spec_text: &str,
    runs: u64,
    schema: &arrow_schema::Schema,
    set: &[String],
    exec: &ExecArgs,
    settings: &impl serde::Serialize,
) -> Result<wmr_store::journal::JournalIdentity> {
    use wmr_store::manifest::RunLimits;
    Ok(wmr_store::journal::JournalIdentity {
        spec_hash: wmr_store::provenance::spec_hash(spec_text),
        build: wmr_store::provenance::build_id(),
        runs,
        schema_hash: wmr_store::journal::schema_hash(schema),
        overrides: set.to_vec(),
        shard: None,
        limits: Some(RunLimits { run_timeout: exec.run_timeout, max_steps: exec.max_steps }),
        settings: Some(serde_json::to_string(settings)?),
    })
}
