//! The subcommands: each turns parsed arguments into library calls and prints.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use wmr_model::METRICS;
use wmr_runner::execute::{ExecuteOptions, Progress, execute};
use wmr_runner::manifest::Provenance;
use wmr_runner::output::{ResultsWriter, param_columns, write_trace};
use wmr_runner::plan::CostModel;
use wmr_runner::scenario::{self, Scenario, parse_cli_value};
use wmr_runner::simulation::{Status, Trace, Workspace, simulate_with_probe};
use wmr_runner::sweep::design::{DesignKind, Distribution};
use wmr_runner::sweep::{BlockKind, Sweep};

use crate::cli::{Cli, Command, PlanArgs, RunArgs, SweepArgs};

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Sweep(args) => sweep(args),
        Command::Plan(args) => plan(args),
        Command::Params => params(),
        Command::Best(args) => crate::analysis::best(args),
        Command::Check(args) => crate::analysis::check(args),
        Command::Compare(args) => crate::analysis::compare(args),
        Command::Report(args) => crate::analysis::report(args),
    }
}

fn scenario_from(args: &RunArgs) -> Result<Scenario> {
    let base = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            let s = Scenario::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?;
            Some(s.to_tree())
        }
        None => None,
    };
    let mut overrides = Vec::new();
    if let Some(p) = &args.preset {
        overrides.push(("preset".to_owned(), Value::String(p.clone())));
    }
    if let Some(t) = &args.trajectory {
        overrides.push(("trajectory".to_owned(), Value::String(t.clone())));
    }
    for item in &args.set {
        let Some((path, value)) = item.split_once('=') else {
            bail!("--set {item:?}: expected PATH=VALUE, for example --set surface.alpha=0.6");
        };
        overrides.push((path.trim().to_owned(), parse_cli_value(value)));
    }
    let scenario = scenario::build(base.as_ref(), &overrides).map_err(|e| {
        let origin = args.config.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default();
        anyhow::anyhow!("{origin}{e}")
    })?;
    let set_order = overrides.iter().any(|(p, _)| p == "surface.alpha" || p == "surface.epsilon");
    if set_order && scenario.preset.surface() == wmr_controller::SurfaceKind::Integral {
        eprintln!("wmr: note: {} uses the integral surface, which fixes α = 0 and ε = 1", scenario.preset.name());
    }
    Ok(scenario)
}

fn number(v: Option<f64>) -> Value {
    v.and_then(serde_json::Number::from_f64).map_or(Value::Null, Value::Number)
}

fn run(args: RunArgs) -> Result<ExitCode> {
    let scenario =
        if args.from.is_some() { crate::analysis::scenario_from_results(&args)? } else { scenario_from(&args)? };
    let every = usize::try_from(args.trace_every).unwrap_or(usize::MAX);
    let mut trace = Trace::new(if args.trace.is_some() { every } else { usize::MAX });
    let record = simulate_with_probe(&scenario, &mut Workspace::default(), &mut trace);
    if let Some(path) = &args.trace {
        let mut meta = HashMap::new();
        meta.insert("wmr.scenario".to_owned(), scenario.canonical());
        meta.insert("wmr.trace_every".to_owned(), every.to_string());
        write_trace(path, &trace, meta).with_context(|| format!("cannot write the trace {}", path.display()))?;
    }
    let values = record.metrics.map(|m| m.values());
    if args.json {
        let mut obj = Map::new();
        obj.insert("run_id".into(), json!(scenario.run_id()));
        obj.insert("preset".into(), json!(scenario.preset.name()));
        obj.insert("trajectory".into(), json!(scenario.trajectory.name()));
        obj.insert("status".into(), json!(record.status.name()));
        obj.insert("message".into(), json!(record.message));
        obj.insert("end_time".into(), number(Some(record.end_time)));
        obj.insert("wall_time".into(), number(Some(record.wall_time)));
        for (i, m) in METRICS.iter().enumerate() {
            obj.insert(m.name.into(), number(values.and_then(|v| v[i])));
        }
        println!("{}", Value::Object(obj));
    } else {
        let mut out = String::new();
        let fault =
            if scenario.fault.enabled { format!("fault at {} s", scenario.fault.onset) } else { "no fault".into() };
        writeln!(
            out,
            "{} on {}, {fault}: {} ({} s simulated in {:.3} s, run {})",
            scenario.preset.label(),
            scenario.trajectory.name(),
            record.status.name(),
            record.end_time,
            record.wall_time,
            scenario.run_id()
        )?;
        if let Some(msg) = &record.message {
            writeln!(out, "  {msg}")?;
        }
        if let Some(v) = values {
            writeln!(out, "\n{:<18} {:>14}  unit", "metric", "value")?;
            for (m, x) in METRICS.iter().zip(v) {
                let shown = x.map_or("—".to_owned(), |x| format!("{x:.6e}"));
                writeln!(out, "{:<18} {:>14}  {}", m.name, shown, m.unit)?;
            }
        }
        print!("{out}");
    }
    Ok(if record.status == Status::Failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn out_dir(sweep: &Sweep, out: &Option<PathBuf>) -> PathBuf {
    out.clone().unwrap_or_else(|| Path::new("results").join(&sweep.name))
}

fn write_atomically(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("json.partial");
    std::fs::write(&tmp, text).with_context(|| format!("cannot write {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("cannot write {}", path.display()))?;
    Ok(())
}

fn sweep(args: SweepArgs) -> Result<ExitCode> {
    let sweep = Sweep::load(&args.spec, args.max_runs)?;
    let dir = out_dir(&sweep, &args.out);
    let table = dir.join("runs.parquet");
    if table.exists() && !args.force {
        bail!(
            "{} already holds a results table; pass --force to replace it, or --out DIR to write elsewhere",
            dir.display()
        );
    }
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let threads = args.threads.unwrap_or(0);
    let resolved_threads = if threads == 0 { rayon::current_num_threads() } else { threads };
    let provenance = Provenance::new(&sweep, resolved_threads);
    let columns = param_columns(&sweep.varied_paths());
    let mut meta = HashMap::new();
    meta.insert("wmr.sweep".to_owned(), serde_json::to_string(&provenance)?);
    let mut writer = ResultsWriter::create(&table, columns.clone(), meta)
        .with_context(|| format!("cannot create {}", table.display()))?;

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("cannot install the interrupt handler")?;
    }
    if !args.quiet {
        eprintln!(
            "wmr: sweep `{}`: {} runs on {} threads -> {}",
            sweep.name,
            sweep.len(),
            resolved_threads,
            table.display()
        );
    }
    let progress = if args.quiet { Progress::Quiet } else { Progress::Auto };
    let summary = execute(&sweep, &columns, &mut writer, ExecuteOptions { threads, progress }, &stop)?;
    let manifest = provenance.finish(
        &summary,
        "runs.parquet",
        columns
            .iter()
            .map(|c| (c.name.clone(), c.path.clone() + &c.index.map_or(String::new(), |i| format!("[{i}]"))))
            .collect(),
    );
    let manifest_text = serde_json::to_string_pretty(&manifest)?;
    writer
        .finish(&[("wmr.manifest".to_owned(), serde_json::to_string(&manifest)?)])
        .with_context(|| format!("cannot finish {}", table.display()))?;
    write_atomically(&dir.join("manifest.json"), &(manifest_text + "\n"))?;
    if !args.quiet {
        eprintln!(
            "wmr: {} rows ({} ok, {} diverged, {} failed) in {:.1} s -> {}",
            summary.written,
            summary.counts[0],
            summary.counts[1],
            summary.counts[2],
            summary.elapsed,
            table.display()
        );
    }
    if summary.interrupted && stop.load(Ordering::Relaxed) {
        eprintln!("wmr: interrupted; the {} finished runs are in {}", summary.written, table.display());
        return Ok(ExitCode::from(130));
    }
    Ok(if summary.counts[2] > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn brief(values: &[Value]) -> String {
    let show: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    if show.len() <= 8 {
        show.join(", ")
    } else {
        format!("{}, …, {}", show[..3].join(", "), show[show.len() - 2..].join(", "))
    }
}

fn plan(args: PlanArgs) -> Result<ExitCode> {
    let sweep = Sweep::load(&args.spec, args.max_runs)?;
    let mut out = String::new();
    writeln!(
        out,
        "sweep `{}` ({}): {} runs in {} block(s)",
        sweep.name,
        sweep.path.display(),
        sweep.len(),
        sweep.blocks.len()
    )?;
    if !sweep.description.is_empty() {
        writeln!(out, "  {}", sweep.description.trim())?;
    }
    for (path, value, line) in &sweep.base {
        writeln!(out, "  base {path} = {value}  (line {line})")?;
    }
    for (b, block) in sweep.blocks.iter().enumerate() {
        let mut factors: Vec<String> = block.axes.iter().map(|a| a.len().to_string()).collect();
        if let BlockKind::Random(r) = &block.kind {
            factors.push(format!("{} samples × {} replicate(s)", r.samples, r.replicates));
        }
        writeln!(
            out,
            "\nblock `{}` (line {}): {} runs from index {}{}",
            block.name,
            block.line,
            block.runs,
            sweep.block_start(b),
            if factors.is_empty() { String::new() } else { format!(" = {}", factors.join(" × ")) }
        )?;
        for (path, value, _) in &block.set {
            writeln!(out, "  set  {path} = {value}")?;
        }
        for axis in &block.axes {
            let linked = if axis.columns.len() > 1 { " (zip)" } else { "" };
            for c in &axis.columns {
                writeln!(out, "  axis {:<22} {} values{linked}: {}", c.path, c.values.len(), brief(&c.values))?;
            }
        }
        if let BlockKind::Random(r) = &block.kind {
            let design = match r.design {
                DesignKind::Random => "random",
                DesignKind::LatinHypercube => "lhs",
                DesignKind::Sobol => "sobol",
            };
            writeln!(out, "  design {design}, seed {}", r.seed)?;
            for a in &r.axes {
                let shown = match &a.distribution {
                    Distribution::Uniform { low, high } => format!("uniform [{low}, {high}]"),
                    Distribution::LogUniform { low, high } => format!("log-uniform [{low}, {high}]"),
                    Distribution::IntUniform { low, high } => format!("int-uniform [{low}, {high}]"),
                    Distribution::Choice { .. } => format!("choice of {}", brief(&a.choices)),
                };
                writeln!(out, "  axis {:<22} {shown}", a.path)?;
            }
        }
    }
    writeln!(out, "\nfirst scenarios:")?;
    for i in 0..args.show.min(sweep.len()) {
        let p = sweep.point(i);
        let s: Vec<String> = p.overrides.iter().map(|(k, v)| format!("{k}={v}")).collect();
        writeln!(out, "  #{i} [{}] {}", sweep.blocks[p.block].name, s.join(" "))?;
    }
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let seconds = CostModel::calibrate().estimate(&sweep, threads);
    writeln!(
        out,
        "\nestimated time: {} on {threads} thread(s) (rough, from probe runs on this machine)",
        human(seconds)
    )?;
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn human(seconds: f64) -> String {
    if seconds < 90.0 {
        format!("{seconds:.0} s")
    } else if seconds < 5400.0 {
        format!("{:.1} min", seconds / 60.0)
    } else {
        format!("{:.1} h", seconds / 3600.0)
    }
}

fn params() -> Result<ExitCode> {
    let mut out = String::new();
    writeln!(out, "{:<25} {:<15} {:<11} meaning", "path", "default", "unit")?;
    for ((path, default), (_, unit, meaning)) in Scenario::leaf_paths().into_iter().zip(scenario::PARAMETERS) {
        writeln!(out, "{path:<25} {:<15} {unit:<11} {meaning}", default.to_string())?;
    }
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}
