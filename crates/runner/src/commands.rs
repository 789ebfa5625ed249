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
use wmr_runner::cost::CostModel;
use wmr_runner::execute::{ExecuteOptions, execute};
use wmr_runner::manifest::Provenance;
use wmr_runner::output::{ResultsWriter, param_columns, write_trace};
use wmr_runner::params::{ParamValue, parameters};
use wmr_runner::scenario::{Scenario, parse_overrides};
use wmr_runner::simulation::{Status, Trace, Workspace, simulate_with_probe};
use wmr_runner::sweep::design::Distribution;
use wmr_runner::sweep::{BlockKind, Sweep};

use crate::cli::{Cli, Command, PlanArgs, RunArgs, SweepArgs};
use crate::progress::{Reporter, human};

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Sweep(args) => sweep(args),
        Command::Plan(args) => plan(args),
        Command::Params => params(),
    }
}

fn scenario_from(args: &RunArgs) -> Result<Scenario> {
    let base = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            Scenario::from_toml(&text).map_err(|e| anyhow::anyhow!("{}: {}", path.display(), e))?
        }
        None => Scenario::default(),
    };
    let mut items = Vec::new();
    if let Some(p) = &args.preset {
        items.push(format!("preset={p}"));
    }
    if let Some(t) = &args.trajectory {
        items.push(format!("trajectory={t}"));
    }
    items.extend(args.set.iter().cloned());
    let origin = args.config.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default();
    let overrides = parse_overrides(&items).map_err(|e| anyhow::anyhow!("{e}"))?;
    let scenario = base.with(&overrides).map_err(|e| anyhow::anyhow!("{origin}{e}"))?;
    let set_order = overrides.iter().any(|(p, _)| matches!(p.path().as_str(), "surface.alpha" | "surface.epsilon"));
    if set_order && scenario.preset.surface == wmr_controller::SurfaceKind::Integral {
        eprintln!("wmr: note: {} uses the integral surface, which fixes α = 0 and ε = 1", scenario.preset);
    }
    Ok(scenario)
}

fn number(v: Option<f64>) -> Value {
    v.and_then(serde_json::Number::from_f64).map_or(Value::Null, Value::Number)
}

fn run(args: RunArgs) -> Result<ExitCode> {
    let scenario = scenario_from(&args)?;
    if let Some(path) = &args.trace {
        if path.is_dir() {
            bail!("--trace {}: is a folder; give the name of the file to write", path.display());
        }
        if path.exists() && !args.force {
            bail!("--trace {}: the file exists; pass --force to replace it", path.display());
        }
    }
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
        obj.insert("preset".into(), json!(scenario.preset.to_string()));
        obj.insert("trajectory".into(), json!(scenario.trajectory.to_string()));
        obj.insert("status".into(), json!(record.status.as_str()));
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
            scenario.trajectory,
            record.status.as_str(),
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
    let columns = param_columns(&sweep.varied());
    let mut meta = HashMap::new();
    meta.insert("wmr.sweep".to_owned(), serde_json::to_string(&provenance)?);
    let mut writer = ResultsWriter::create(&table, columns.clone(), meta)
        .with_context(|| format!("cannot create {}", table.display()))?;

    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop)).context("cannot install the interrupt handler")?;
    }
    let model = CostModel::calibrate();
    let work = model.sweep_seconds(&sweep);
    if !args.quiet {
        eprintln!(
            "wmr: sweep `{}`: {} runs on {} threads -> {} (estimated {})",
            sweep.name,
            sweep.len(),
            resolved_threads,
            table.display(),
            human(work / resolved_threads as f64)
        );
    }
    let mut reporter = Reporter::new(&sweep, model, work, args.quiet);
    let summary = execute(
        &sweep,
        &columns,
        &mut writer,
        ExecuteOptions { threads, ..ExecuteOptions::default() },
        &stop,
        &mut reporter,
    )?;
    let manifest =
        provenance.finish(&summary, "runs.parquet", columns.iter().map(|c| (c.name.clone(), c.param.path())).collect());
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

fn brief(values: &[ParamValue]) -> String {
    let show: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    if show.len() <= 8 {
        show.join(", ")
    } else {
        format!("{}, …, {}", show[..3].join(", "), show[show.len() - 2..].join(", "))
    }
}

fn plan(args: PlanArgs) -> Result<ExitCode> {
    let sweep = Sweep::load(&args.spec, args.max_runs)?;
    let threads = args.threads.unwrap_or_else(rayon::current_num_threads);
    let seconds = CostModel::calibrate().sweep_seconds(&sweep) / threads.max(1) as f64;
    print!("{}", describe_plan(&sweep, args.show)?);
    println!("\nestimated time: {} on {threads} thread(s) (rough, from probe runs on this machine)", human(seconds));
    Ok(ExitCode::SUCCESS)
}

/// What a sweep expands to, as `wmr plan` prints it (without the machine-dependent
/// time estimate).
pub fn describe_plan(sweep: &Sweep, show: usize) -> Result<String> {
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
        writeln!(out, "  base {} = {value}  (line {line})", path.path())?;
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
            writeln!(out, "  set  {} = {value}", path.path())?;
        }
        for axis in &block.axes {
            let linked = if axis.columns.len() > 1 { " (zip)" } else { "" };
            for c in &axis.columns {
                writeln!(out, "  axis {:<22} {} values{linked}: {}", c.path.path(), c.values.len(), brief(&c.values))?;
            }
        }
        if let BlockKind::Random(r) = &block.kind {
            writeln!(out, "  design {}, seed {}", r.design, r.seed)?;
            for a in &r.axes {
                let shown = match &a.distribution {
                    Distribution::Uniform { low, high } => format!("uniform [{low}, {high}]"),
                    Distribution::LogUniform { low, high } => format!("log-uniform [{low}, {high}]"),
                    Distribution::IntUniform { low, high } => format!("int-uniform [{low}, {high}]"),
                    Distribution::Choice { .. } => format!("choice of {}", brief(&a.choices)),
                };
                writeln!(out, "  axis {:<22} {shown}", a.path.path())?;
            }
        }
    }
    writeln!(out, "\nfirst scenarios:")?;
    for i in 0..show.min(sweep.len()) {
        let p = sweep.point(i);
        let s: Vec<String> = p.overrides.iter().map(|(k, v)| format!("{}={v}", k.path())).collect();
        writeln!(out, "  #{i} [{}] {}", sweep.blocks[p.block].name, s.join(" "))?;
    }
    Ok(out)
}

fn params() -> Result<ExitCode> {
    print!("{}", describe_params());
    Ok(ExitCode::SUCCESS)
}

/// Every parameter with its default, unit and meaning, as `wmr params` prints it.
pub fn describe_params() -> String {
    let mut out = format!("{:<25} {:<15} {:<11} meaning\n", "path", "default", "unit");
    for p in parameters() {
        let default = p.default_value().to_string();
        out += &format!("{:<25} {default:<15} {:<11} {}\n", p.path, p.unit, p.doc);
    }
    out
}
