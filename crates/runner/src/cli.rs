//! Command-line arguments, declared with clap's derive API; the doc comments are the
//! help text.

use std::path::PathBuf;

use clap::builder::PossibleValuesParser;
use clap::{Args, Parser, Subcommand};
use wmr_controller::Preset;
use wmr_model::{Named, Trajectory};

/// The names of a [`Named`] type as clap's possible values, from the type's one list.
fn names<T: Named>() -> PossibleValuesParser {
    PossibleValuesParser::new(T::names().into_iter().map(clap::builder::PossibleValue::new))
}

/// Batch experiments on fault-tolerant trajectory tracking of a differential-drive robot:
/// single runs, parameter sweeps on all cores, results as Parquet tables.
#[derive(Debug, Parser)]
#[command(name = "wmr", version, about, max_term_width = 100)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Simulate one scenario and print its metrics.
    Run(RunArgs),
    /// Expand a sweep file and run every scenario in parallel into a Parquet table.
    Sweep(SweepArgs),
    /// Show what a sweep file expands to and how long it will take, without running it.
    Plan(PlanArgs),
    /// List every scenario parameter with its default value.
    Params,
    /// Combine the shards of a split sweep (`wmr sweep --shard`) into one table.
    Merge(MergeArgs),
}

/// Arguments of `wmr run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// Controller preset (a surface with a reaching law).
    #[arg(long, value_parser = names::<Preset>())]
    pub preset: Option<String>,
    /// Reference trajectory.
    #[arg(long, value_parser = names::<Trajectory>())]
    pub trajectory: Option<String>,
    /// Scenario TOML file; keys it leaves out take their defaults.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Override one parameter, e.g. `--set surface.alpha=0.6 --set reaching.k1=[12,12]`
    /// (applied after --config, --preset and --trajectory; see `wmr params`).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Print one JSON object (metric names as keys, plus status) instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Write the time series of the run to this Parquet file.
    #[arg(long, value_name = "FILE")]
    pub trace: Option<PathBuf>,
    /// Replace an existing trace file.
    #[arg(long)]
    pub force: bool,
    /// Keep every K-th step in the trace.
    #[arg(long, value_name = "K", default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    pub trace_every: u64,
}

/// Arguments of `wmr sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML), e.g. sweeps/alpha.toml.
    pub spec: PathBuf,
    /// Output folder [default: results/NAME, NAME from the sweep file].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Worker threads [default: SLURM_CPUS_PER_TASK inside Slurm, else one per core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Run only shard I of N (1-based) into DIR/shards/I-of-N/: contiguous index ranges
    /// balanced by estimated cost; `wmr merge DIR` combines the shards. Inside a Slurm
    /// array job it defaults to the task's share, read from SLURM_ARRAY_TASK_ID,
    /// SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_STEP
    /// (I = (ID − MIN) / STEP + 1, N = COUNT, so --array=0-3 and --array=1-4 both work);
    /// WMR_SHARDS=N and WMR_SHARD_BASE=B (the array index of shard 1) override the count
    /// and the minimum for an array that reruns only some shards.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
    /// Start over in a folder that holds a table or an interrupted sweep (the old table
    /// stays until the new sweep completes); with --resume, resume despite a changed
    /// sweep file or build; with --shard, split a folder anew that holds another split.
    #[arg(long)]
    pub force: bool,
    /// Continue the interrupted sweep in the output folder: nothing that finished is
    /// computed again.
    #[arg(long)]
    pub resume: bool,
    /// Re-run the rows of these statuses (failed, diverged, timeout), of an interrupted
    /// sweep or of a complete table.
    #[arg(long, value_name = "STATUS,…", value_delimiter = ',')]
    pub retry: Vec<String>,
    /// Set a parameter under every block, e.g. `--set solver.duration=5` (not one the
    /// sweep varies; recorded in the manifest).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Wall-clock limit of one run in seconds: a longer run becomes a `timeout` row.
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    pub run_timeout: Option<f64>,
    /// Step budget of one run: a run of more steps becomes a `timeout` row unsimulated.
    #[arg(long, value_name = "STEPS")]
    pub max_steps: Option<usize>,
    /// Make finished rows durable (fsynced in the journal) at least this often, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0, value_parser = positive_seconds)]
    pub durable_every: f64,
    /// Refuse a sweep whose estimated time is longer than this many hours.
    #[arg(long, value_name = "HOURS", default_value_t = 24.0)]
    pub max_hours: f64,
    /// Refuse sweeps with more runs than this.
    #[arg(long, value_name = "N", default_value_t = wmr_runner::sweep::DEFAULT_MAX_RUNS)]
    pub max_runs: usize,
}

/// A positive, finite number of seconds.
fn positive_seconds(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("expected a positive number of seconds, got {text}")),
    }
}

/// Arguments of `wmr plan`.
#[derive(Debug, Args)]
pub struct PlanArgs {
    /// The sweep file (TOML).
    pub spec: PathBuf,
    /// How many of the first scenarios to show.
    #[arg(long, value_name = "N", default_value_t = 5)]
    pub show: usize,
    /// Worker threads the time estimate assumes [default: one per core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Set a parameter under every block, as `wmr sweep --set` does.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Refuse sweeps with more runs than this.
    #[arg(long, value_name = "N", default_value_t = wmr_runner::sweep::DEFAULT_MAX_RUNS)]
    pub max_runs: usize,
}

/// Arguments of `wmr merge`.
#[derive(Debug, Args)]
pub struct MergeArgs {
    /// The output folder of the split sweep (the --out of `wmr sweep --shard`), holding
    /// shards/; the merged runs.parquet and manifest.json are written there.
    pub dir: PathBuf,
    /// Only report each shard's state, the missing runs and the shards to rerun, without
    /// writing; exit 0 when every shard is complete, 1 when some runs are missing.
    #[arg(long)]
    pub check: bool,
    /// Write the table even when runs are missing: it is marked interrupted and the
    /// manifest lists the missing runs.
    #[arg(long)]
    pub allow_missing: bool,
    /// Replace a DIR/runs.parquet (or DIR/.journal) of an unsplit sweep.
    #[arg(long)]
    pub force: bool,
    /// Print nothing but errors.
    #[arg(long, short)]
    pub quiet: bool,
}
