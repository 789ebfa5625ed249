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
#[command(name = "wmr", version, max_term_width = 100)]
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
    /// Simulate one scenario (the flags of `run`) and write the paper's figure set as SVG.
    Plot(PlotArgs),
    /// Show the best runs of a results table by a metric, optionally per group.
    Best(BestArgs),
    /// Compare the best values of a results table with a baseline file; exit 1 on a
    /// regression.
    Check(CheckArgs),
    /// Compare two results tables of the same sweep run by run (e.g. two builds).
    Compare(CompareArgs),
    /// Write a self-contained HTML report of a results table (tables, parameter plots,
    /// heatmaps, re-simulated runs).
    Report(ReportArgs),
    /// Combine the shards of a split sweep (`wmr sweep --shard`) into one table.
    Merge(MergeArgs),
    /// Sobol' indices (S1, ST, S2) or Morris measures (μ*, μ, σ) of a metric from a
    /// table whose sweep file has a sensitivity design.
    Sensitivity(SensitivityArgs),
    /// The admissible fault that maximises a metric for each controller (Nelder–Mead
    /// with restarts within bounds), every evaluation written to a results table.
    Worst(WorstArgs),
    /// Find where a boundary lies in one to three parameters (a status change, a metric
    /// threshold, one controller's advantage over another) by adaptive refinement, every
    /// run written to a results table; resumable like a sweep.
    Explore(ExploreArgs),
    /// Show the boundary an explore table found (crossings per axis line), or compare it
    /// with another explore table of the same box (e.g. a dense grid).
    Boundary(BoundaryArgs),
    /// Tune every controller's gains with the same budget (CMA-ES with restarts, Deb's
    /// rules for constraints) over a set of conditions, or find each controller's Pareto
    /// front in two metrics; every evaluation written to a results table.
    Tune(TuneArgs),
    /// Print the Pareto fronts of a tuning table per controller, with their
    /// hypervolumes against a common reference point and who is best where.
    Pareto(ParetoArgs),
    /// Re-run a table's diverged runs and a sample of the others at half the integration
    /// step, the control period held fixed, and mark those whose status or metrics
    /// change as integration-sensitive (numerical artefacts); exit 1 if any is.
    StepCheck(StepCheckArgs),
}

/// How the integration-step check samples and compares (`wmr step-check`, `wmr sweep
/// --check-step`).
#[derive(Debug, Clone, Args)]
pub struct StepCheckFlags {
    /// Completed runs re-run besides every diverged one, evenly spaced through the table.
    #[arg(long = "step-sample", value_name = "N", default_value_t = 32)]
    pub sample: usize,
    /// Relative change of a metric beyond which a run is integration-sensitive (time
    /// metrics: plus one integration step, their resolution).
    #[arg(long = "step-rtol", value_name = "X", default_value_t = 1e-3)]
    pub rtol: f64,
}

/// Arguments of `wmr step-check`.
#[derive(Debug, Args)]
pub struct StepCheckArgs {
    /// A results folder (results/NAME) or its runs.parquet.
    pub results: PathBuf,
    /// Sampling and tolerance.
    #[command(flatten)]
    pub check: StepCheckFlags,
    /// Worker threads [default: one per core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// The CSV to write, one line per re-run row [default: step-check.csv beside the table].
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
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
    /// Re-simulate a run of this results table (folder or runs.parquet), chosen with
    /// --run-id or --index; --set still applies on top.
    #[arg(long, value_name = "RESULTS", conflicts_with_all = ["preset", "trajectory", "config"])]
    pub from: Option<PathBuf>,
    /// The run id of the row to re-simulate (with --from).
    #[arg(long, value_name = "ID", requires = "from", conflicts_with = "index")]
    pub run_id: Option<String>,
    /// The run index of the row to re-simulate (with --from).
    #[arg(long, value_name = "N", requires = "from")]
    pub index: Option<u64>,
    /// Also run K copies with the initial pose moved by a few units in the last place
    /// (one coordinate at a time, up and down) and print each metric's relative spread:
    /// how much of a value is rounding, the floor under any regression tolerance.
    #[arg(long, value_name = "K", default_value_t = 0, value_parser = clap::value_parser!(u64).range(0..=10_000))]
    pub spread: u64,
}

/// Arguments of `wmr plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// The scenario, as for `wmr run`.
    #[command(flatten)]
    pub run: RunArgs,
    /// Folder for the SVG files (path.svg, errors.svg, velocity-errors.svg, torques.svg,
    /// fault-v.svg, fault-omega.svg).
    #[arg(long, value_name = "DIR", default_value = "plots")]
    pub out: PathBuf,
}

/// The output folder of a command that writes a results table, and how to start in it.
#[derive(Debug, Args)]
pub struct FolderArgs {
    /// Output folder [default: results/NAME, NAME from the file].
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Start over in a folder that holds a table or an interrupted run (the old table
    /// stays until the new one is complete); with --resume or --retry, continue despite a
    /// changed file, --set values or build (the rows whose scenario changed are run
    /// again).
    #[arg(long)]
    pub force: bool,
    /// Continue the interrupted run in the output folder: nothing that finished is
    /// computed again.
    #[arg(long)]
    pub resume: bool,
    /// Run again the rows of these statuses (failed, diverged, timeout), of an
    /// interrupted run or of a complete table; the run limits may differ.
    #[arg(long, value_name = "STATUS,…", value_delimiter = ',')]
    pub retry: Vec<String>,
    /// Print nothing but errors (and a search's answer).
    #[arg(long, short)]
    pub quiet: bool,
    /// Make finished rows durable (fsynced in the journal) at least this often, in seconds.
    #[arg(long, value_name = "SECONDS", default_value_t = 2.0, value_parser = positive_seconds)]
    pub durable_every: f64,
}

/// How runs are executed: worker threads and the limits of one run.
#[derive(Debug, Args)]
pub struct ExecArgs {
    /// Worker threads, 1 to 1024 [default: SLURM_CPUS_PER_TASK inside Slurm, else one per
    /// core].
    #[arg(long, value_name = "N")]
    pub threads: Option<usize>,
    /// Wall-clock limit of one run in seconds: a longer run becomes a `timeout` row.
    #[arg(long, value_name = "SECONDS", value_parser = positive_seconds)]
    pub run_timeout: Option<f64>,
    /// Step budget of one run: a run of more steps becomes a `timeout` row unsimulated.
    #[arg(long, value_name = "STEPS")]
    pub max_steps: Option<u64>,
}

/// Arguments of `wmr sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file (TOML), e.g. sweeps/alpha.toml.
    pub spec: PathBuf,
    /// The output folder and how to start in it.
    #[command(flatten)]
    pub folder: FolderArgs,
    /// Threads and run limits.
    #[command(flatten)]
    pub exec: ExecArgs,
    /// Run only shard I of N (1-based) into DIR/shards/I-of-N/: contiguous index ranges
    /// balanced by estimated cost; `wmr merge DIR` combines the shards. Inside a Slurm
    /// array job it defaults to the task's share, read from SLURM_ARRAY_TASK_ID,
    /// SLURM_ARRAY_TASK_MIN, SLURM_ARRAY_TASK_COUNT and SLURM_ARRAY_TASK_STEP
    /// (I = (ID − MIN) / STEP + 1, N = COUNT, so --array=0-3 and --array=1-4 both work);
    /// WMR_SHARDS=N and WMR_SHARD_BASE=B (the array index of shard 1) override the count
    /// and the minimum for an array that reruns only some shards. With --force, a folder
    /// that holds another split is split anew.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Set a parameter under every block, e.g. `--set solver.duration=5` (not one the
    /// sweep varies; recorded in the manifest).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// Refuse a sweep whose estimated time is longer than this many hours.
    #[arg(long, value_name = "HOURS", default_value_t = 24.0, value_parser = positive_hours)]
    pub max_hours: f64,
    /// Refuse sweeps with more runs than this.
    #[arg(long, value_name = "N", default_value_t = wmr_scenario::sweep::DEFAULT_MAX_RUNS)]
    pub max_runs: usize,
    /// When the sweep is complete, run `wmr step-check` on its table: its diverged runs and
    /// a sample of the others again at half the integration step (step-check.csv).
    #[arg(long)]
    pub check_step: bool,
    /// Sampling and tolerance of --check-step.
    #[command(flatten)]
    pub step: StepCheckFlags,
}

/// A positive number of hours (infinity allowed: no limit).
fn positive_hours(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if x > 0.0 => Ok(x),
        _ => Err(format!("expected a positive number of hours, got {text}")),
    }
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
    #[arg(long, value_name = "N", default_value_t = wmr_scenario::sweep::DEFAULT_MAX_RUNS)]
    pub max_runs: usize,
}

/// Output formats of the analysis commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// An aligned table for people.
    Text,
    /// JSON.
    Json,
    /// Comma-separated values with a header row.
    Csv,
}

/// Arguments of `wmr best`.
#[derive(Debug, Args)]
pub struct BestArgs {
    /// A results folder (results/NAME) or its runs.parquet.
    pub results: PathBuf,
    /// The metric to rank by (lower or higher is better, as the metric says).
    #[arg(long, default_value = "ise_x_post")]
    pub metric: String,
    /// Runs shown per group.
    #[arg(short, default_value_t = 5)]
    pub k: usize,
    /// Columns to group by, comma-separated (e.g. preset,trajectory or surface_alpha);
    /// the best runs are shown per group.
    #[arg(long, value_name = "COLS", value_delimiter = ',')]
    pub group_by: Vec<String>,
    /// Keep only rows where COL=V, COL!=V, COL<X, COL<=X, COL>X or COL>=X (repeatable;
    /// all must hold). Only `status=ok` rows are ranked unless a filter names `status`.
    #[arg(long = "where", value_name = "EXPR")]
    pub filters: Vec<String>,
    /// Pool the rows that differ only in these columns (e.g. noise_seed or replicate) as
    /// Monte Carlo samples of one configuration, and rank the configurations by the
    /// metric's mean, each with its 95% interval and its share of completed runs (Wilson
    /// 95% interval); every status is counted.
    #[arg(long, value_name = "COLS", value_delimiter = ',')]
    pub over: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Arguments of `wmr check`.
#[derive(Debug, Args)]
pub struct CheckArgs {
    /// A results folder (results/NAME) or its runs.parquet.
    pub results: PathBuf,
    /// The baseline file (TOML; format in docs/baseline.md).
    #[arg(long, value_name = "FILE")]
    pub baseline: PathBuf,
    /// Write the baseline from the results instead of checking (keeps the tolerances
    /// already in the file).
    #[arg(long)]
    pub update: bool,
    /// Columns to group by when --update creates a new baseline [default: the file's,
    /// or preset,trajectory].
    #[arg(long, value_name = "COLS", value_delimiter = ',', requires = "update")]
    pub group_by: Vec<String>,
    /// Check a table made from a different sweep file than the baseline.
    #[arg(long)]
    pub allow_other_spec: bool,
}

/// How `wmr compare` matches runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum JoinArg {
    /// Same run id and index.
    Both,
    /// Same run id.
    RunId,
    /// Same index (for builds whose run ids differ).
    Index,
}

/// Arguments of `wmr compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// The first results folder or runs.parquet.
    pub a: PathBuf,
    /// The second results folder or runs.parquet.
    pub b: PathBuf,
    /// How runs are matched.
    #[arg(long, value_enum, default_value_t = JoinArg::Both)]
    pub join: JoinArg,
    /// Compare tables made from different sweep files.
    #[arg(long)]
    pub allow_other_spec: bool,
    /// Relative difference of a metric below which two runs count as the same (the exit
    /// code is 0 when every matched run is the same, 1 when any differs, a status
    /// changed or a run is in one table only, as with diff) [default: 0, bit for bit].
    #[arg(long, value_name = "X", default_value_t = 0.0)]
    pub rtol: f64,
    /// Output format (text, json, or csv: one line per metric).
    #[arg(long, value_enum, default_value_t = Format::Text)]
    pub format: Format,
}

/// Arguments of `wmr report`.
#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A results folder (results/NAME) or its runs.parquet.
    pub results: PathBuf,
    /// The HTML file to write [default: report.html in the results folder].
    #[arg(long, value_name = "FILE.html")]
    pub out: Option<PathBuf>,
    /// Metrics of the parameter plots, comma-separated or repeated; the first colours
    /// the heatmaps and picks the best and worst runs [default: ise_x,ise_x_post,chatter_right].
    #[arg(long = "metric", value_name = "M", value_delimiter = ',')]
    pub metrics: Vec<String>,
    /// Replace the file at --out even when it is not a report written by wmr.
    #[arg(long)]
    pub force: bool,
    /// Runs to re-simulate and plot: best, worst, run ids or #INDEX, comma-separated.
    #[arg(long, value_name = "RUNS", value_delimiter = ',', default_value = "best,worst")]
    pub runs: Vec<String>,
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

/// What `wmr sensitivity` does with design rows that have no value of the metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OnMissingArg {
    /// Refuse, saying how many rows lack a value and why.
    Refuse,
    /// Drop every base sample (or trajectory) with a row lacking a value.
    DropSample,
    /// Give those rows the worst value of the metric in their group.
    Worst,
}

/// Output formats of `wmr sensitivity`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SensitivityFormat {
    /// An aligned table for people.
    Table,
    /// JSON.
    Json,
}

/// Arguments of `wmr sensitivity`.
#[derive(Debug, Args)]
pub struct SensitivityArgs {
    /// A results folder (results/NAME) or its runs.parquet.
    pub results: PathBuf,
    /// The metric whose sensitivity is computed.
    #[arg(long, default_value = "ise_x_post")]
    pub metric: String,
    /// Columns that separate designs crossed with grid axes, comma-separated (e.g. preset).
    #[arg(long, value_name = "COLS", value_delimiter = ',')]
    pub group_by: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SensitivityFormat::Table)]
    pub format: SensitivityFormat,
    /// Bootstrap resamples of the base samples for the 95 % half-widths (0: none).
    #[arg(long, value_name = "N", default_value_t = 1000)]
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    #[arg(long, value_name = "S", default_value_t = 0)]
    pub seed: u64,
    /// Rule for rows without a value (diverged, failed, timeout, null metric).
    #[arg(long, value_enum, default_value_t = OnMissingArg::Refuse)]
    pub on_missing: OnMissingArg,
}

/// Arguments of `wmr worst`.
#[derive(Debug, Args)]
pub struct WorstArgs {
    /// A worst-case file: `name`, scenario values in `[base]`, and a `[worst]` table
    /// (metric, presets, budget, seeds, seed, `[worst.bounds]`); flags override it.
    pub spec: Option<PathBuf>,
    /// The metric made worst [default: ise_x_post].
    #[arg(long)]
    pub metric: Option<String>,
    /// Controllers, comma-separated [default: ismc,ismc-era,ismc-sta,fosmc-sta].
    #[arg(long = "preset", value_name = "PRESETS", value_delimiter = ',', value_parser = names::<Preset>())]
    pub presets: Vec<String>,
    /// A bounded parameter, PATH=LOW:HIGH (repeatable; replaces the file's bounds)
    /// [default: the fault's loss, bias, frequency, onset and ramp].
    #[arg(long = "bound", value_name = "PATH=LOW:HIGH")]
    pub bounds: Vec<String>,
    /// Simulations of each search, per controller and seed [default: 1200].
    #[arg(long, value_name = "N")]
    pub budget: Option<usize>,
    /// Independent searches per controller, with the seeds SEED, SEED+1, … [default: 4].
    #[arg(long, value_name = "K")]
    pub seeds: Option<usize>,
    /// The first seed [default: 0].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Set a scenario parameter (repeatable), after the file's `[base]`.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// The output folder [default: results/NAME with NAME from the file, or
    /// results/worst] and how to start in it.
    #[command(flatten)]
    pub folder: FolderArgs,
    /// Threads and run limits.
    #[command(flatten)]
    pub exec: ExecArgs,
}

/// Arguments of `wmr explore`.
#[derive(Debug, Args)]
pub struct ExploreArgs {
    /// An explore file: `name`, scenario values in `[base]`, and an `[explore]` table
    /// (boundary, initial, levels, budget, halo, `[explore.axes]`); see docs/explore.md.
    pub spec: PathBuf,
    /// Nodes per axis of the initial grid (overrides the file) [default: 9].
    #[arg(long, value_name = "N")]
    pub initial: Option<usize>,
    /// Refinement levels (overrides the file); `--levels 0` evaluates the initial grid
    /// only, a dense grid [default: 4].
    #[arg(long, value_name = "L")]
    pub levels: Option<u32>,
    /// The most runs (overrides the file) [default: 100000].
    #[arg(long, value_name = "N")]
    pub budget: Option<usize>,
    /// Also refine the cells touching a crossed cell (overrides the file).
    #[arg(long, conflicts_with = "no_halo")]
    pub halo: bool,
    /// Refine only the crossed cells (overrides the file).
    #[arg(long)]
    pub no_halo: bool,
    /// Set a scenario parameter (repeatable), after the file's `[base]`.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// The output folder and how to start in it.
    #[command(flatten)]
    pub folder: FolderArgs,
    /// Threads and run limits.
    #[command(flatten)]
    pub exec: ExecArgs,
}

/// Arguments of `wmr tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// A tuning file: `name`, scenario values in `[base]`, and a `[tune]` table
    /// (presets, objective, aggregate, constraints, budget, seeds, `[[tune.condition]]`,
    /// `[tune.bounds]`); see docs/tune.md.
    pub spec: PathBuf,
    /// Controllers, comma-separated (overrides the file).
    #[arg(long = "preset", value_name = "PRESETS", value_delimiter = ',', value_parser = names::<Preset>())]
    pub presets: Vec<String>,
    /// Gain sets of each search, per controller and seed [default: 400].
    #[arg(long, value_name = "N")]
    pub budget: Option<usize>,
    /// Independent searches per controller, with the seeds SEED, SEED+1, … [default: 2].
    #[arg(long, value_name = "K")]
    pub seeds: Option<usize>,
    /// The first seed [default: 0].
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// Find each controller's Pareto front in these two metrics instead of minimising the
    /// objective, e.g. `--pareto iae_x_post,chatter_right`.
    #[arg(long, value_name = "METRIC_A,METRIC_B")]
    pub pareto: Option<String>,
    /// Points aimed at on each front (ε-constraint searches sharing the budget) [default: 8].
    #[arg(long, value_name = "K")]
    pub points: Option<usize>,
    /// Set a scenario parameter (repeatable), after the file's `[base]`.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    pub set: Vec<String>,
    /// The output folder and how to start in it.
    #[command(flatten)]
    pub folder: FolderArgs,
    /// Threads and run limits.
    #[command(flatten)]
    pub exec: ExecArgs,
}

/// Arguments of `wmr pareto`.
#[derive(Debug, Args)]
pub struct ParetoArgs {
    /// A results folder (or runs.parquet) written by `wmr tune`.
    pub results: PathBuf,
    /// The two metrics [default: the tuning's Pareto pair, or its objective and
    /// chatter_right].
    #[arg(long, value_name = "METRIC_A,METRIC_B")]
    pub metrics: Option<String>,
    /// The hypervolumes' reference point, A,B in the metrics' units [default: the worst
    /// of every front in each metric, plus a tenth of the range].
    #[arg(long, value_name = "A,B")]
    pub reference: Option<String>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = BoundaryFormat::Text)]
    pub format: BoundaryFormat,
}

/// Arguments of `wmr boundary`.
#[derive(Debug, Args)]
pub struct BoundaryArgs {
    /// A results folder (or runs.parquet) written by `wmr explore`.
    pub results: PathBuf,
    /// Another explore table of the same axes and ranges (nested lattices): how far the
    /// two boundaries are apart.
    #[arg(long, value_name = "RESULTS")]
    pub against: Option<PathBuf>,
    /// Crossings printed per axis at most (evenly spaced lines; all with --format csv).
    #[arg(long, value_name = "N", default_value_t = 17)]
    pub lines: usize,
    /// Output format.
    #[arg(long, value_enum, default_value_t = BoundaryFormat::Text)]
    pub format: BoundaryFormat,
}

/// Output formats of `wmr boundary` and `wmr pareto`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum BoundaryFormat {
    /// A summary for people (boundary: the crossings along each axis line; pareto: up to
    /// eight points per front and the reading).
    Text,
    /// Everything as JSON (every crossing; every front point with its gains).
    Json,
    /// One line per crossing or front point.
    Csv,
}
