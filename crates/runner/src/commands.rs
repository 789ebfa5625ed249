//! The subcommands: each turns parsed arguments into library calls and prints.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use wmr_model::METRICS;
use wmr_runner::cost::CostModel;
use wmr_runner::output::write_trace;
use wmr_runner::params::{ParamValue, parameters};
use wmr_runner::scenario::{Scenario, parse_overrides};
use wmr_runner::simulation::{Status, Trace, Workspace, simulate_with_probe};
use wmr_runner::sweep::design::Distribution;
use wmr_runner::sweep::sensitivity::Method;
use wmr_runner::sweep::{BlockKind, Sweep};

use crate::cli::{Cli, Command, PlanArgs, PlotArgs, RunArgs};
use crate::progress::human;

/// Runs the chosen subcommand.
pub fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Command::Run(args) => run(args),
        Command::Sweep(args) => crate::sweep_command::sweep(args),
        Command::Plan(args) => plan(args),
        Command::Params => params(),
        Command::Plot(args) => plot(args),
        Command::Best(args) => crate::analysis::best(args),
        Command::Check(args) => crate::analysis::check(args),
        Command::Compare(args) => crate::analysis::compare(args),
        Command::Report(args) => crate::analysis::report(args),
        Command::Merge(args) => crate::merge_command::merge(args),
        Command::Sensitivity(args) => crate::answers::sensitivity(args),
        Command::Worst(args) => crate::worst_command::worst(args),
        Command::Explore(args) => crate::explore_command::explore(args),
        Command::Boundary(args) => crate::answers::boundary(args),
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
    let scenario =
        if args.from.is_some() { crate::analysis::scenario_from_results(&args)? } else { scenario_from(&args)? };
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

fn brief(values: &[ParamValue]) -> String {
    let show: Vec<String> = values.iter().map(|v| v.to_string()).collect();
    if show.len() <= 8 {
        show.join(", ")
    } else {
        format!("{}, …, {}", show[..3].join(", "), show[show.len() - 2..].join(", "))
    }
}

fn plan(args: PlanArgs) -> Result<ExitCode> {
    let overrides = parse_overrides(&args.set).map_err(|e| anyhow::anyhow!("{e}"))?;
    let sweep = Sweep::load(&args.spec, args.max_runs)?.with_overrides(overrides)?;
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
    for (path, value) in &sweep.overrides {
        writeln!(out, "  --set {} = {value}", path.path())?;
    }
    for (b, block) in sweep.blocks.iter().enumerate() {
        let mut factors: Vec<String> = block.axes.iter().map(|a| a.len().to_string()).collect();
        if let BlockKind::Random(r) = &block.kind {
            factors.push(format!("{} samples × {} replicate(s)", r.samples, r.replicates));
        }
        if let BlockKind::Sensitivity(s) = &block.kind {
            factors.push(format!("{} {} design rows", s.design.len(), s.design.method));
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
        }
        if let BlockKind::Sensitivity(s) = &block.kind {
            let d = &s.design;
            match d.method {
                Method::Saltelli => writeln!(
                    out,
                    "  sensitivity saltelli, N = {}, {} rows per sample{}, seed {}",
                    d.samples,
                    d.rows_per_sample(),
                    if d.second_order { " (with S2)" } else { "" },
                    d.seed
                )?,
                Method::Morris => writeln!(
                    out,
                    "  sensitivity morris, {} trajectories, {} levels, Δ = {}, seed {}",
                    d.samples,
                    d.levels,
                    d.delta(),
                    d.seed
                )?,
            }
        }
        {
            for a in block.kind.sampled_axes() {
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

fn plot(args: PlotArgs) -> Result<ExitCode> {
    let scenario = if args.run.from.is_some() {
        crate::analysis::scenario_from_results(&args.run)?
    } else {
        scenario_from(&args.run)?
    };
    // About 3000 points per curve, whatever the run's length.
    let every = (scenario.solver.steps() / 3000).max(1);
    let mut trace = Trace::new(every);
    let record = simulate_with_probe(&scenario, &mut Workspace::default(), &mut trace);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    for (name, svg, caption) in wmr_runner::report::figure_set(&scenario, &trace) {
        let path = args.out.join(format!("{name}.svg"));
        if path.exists() && !args.run.force {
            bail!("{}: the file exists; pass --force to replace it", path.display());
        }
        std::fs::write(&path, svg).with_context(|| format!("cannot write {}", path.display()))?;
        println!("{}  {caption}", path.display());
    }
    eprintln!(
        "wmr: {} on {}: {} ({} s simulated)",
        scenario.preset.label(),
        scenario.trajectory,
        record.status.as_str(),
        record.end_time
    );
    Ok(if record.status == Status::Failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

fn params() -> Result<ExitCode> {
    print!("{}", describe_params());
    Ok(ExitCode::SUCCESS)
}

/// Every parameter with its default, unit and meaning, as `wmr params` prints it.
pub fn describe_params() -> String {
    let mut out = format!("{:<25} {:<15} {:<21} meaning\n", "path", "default", "unit");
    for p in parameters() {
        let default = p.default_value().to_string();
        out += &format!("{:<25} {default:<15} {:<21} {}\n", p.path, p.unit, p.doc);
    }
    out
}
