//! One simulation: `wmr run` (metrics, JSON, trace) and `wmr plot` (the paper's figure
//! set as SVG), of a scenario from flags and files or of a row of a results table.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use serde_json::{Map, Value, json};
use wmr_model::METRICS;
use wmr_runner::run::rows::write_trace;
use wmr_scenario::scenario::{Scenario, parse_overrides};
use wmr_scenario::simulation::{Status, Trace, Workspace, simulate_with_probe};
use wmr_scenario::sweep::spec::{error_line, error_message};

use crate::args::{PlotArgs, RunArgs};

fn scenario_from(args: &RunArgs) -> Result<Scenario> {
    let base = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
            Scenario::from_toml(&text).map_err(|e| {
                let line = error_line(&text, &e).map_or(String::new(), |l| format!(":{l}"));
                anyhow::anyhow!("{}{line}: {}", path.display(), error_message(&e))
            })?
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

/// `scenario` with its initial pose moved by perturbation `k` (0-based): coordinate
/// `k mod 3`, up for even `k / 3` and down for odd, by `k / 6 + 1` units in the last
/// place at the coordinate's scale (`ε · max(|x|, 1)`: a zero coordinate moves by one
/// ulp of 1, not by a subnormal).
pub fn perturbed(scenario: &Scenario, k: usize) -> Scenario {
    let mut s = *scenario;
    let j = k % 3;
    let sign = if (k / 3).is_multiple_of(2) { 1.0 } else { -1.0 };
    let x = s.initial.pose[j];
    s.initial.pose[j] = x + sign * (k / 6 + 1) as f64 * f64::EPSILON * x.abs().max(1.0);
    s
}

/// Per metric: the largest minus the smallest value over `base` and its perturbed runs,
/// relative to `|base|` (`None` where the base value is undefined or zero).
fn spreads(base: &[Option<f64>], runs: &[Vec<Option<f64>>]) -> Vec<Option<f64>> {
    base.iter()
        .enumerate()
        .map(|(i, b)| {
            let b = (*b)?;
            let values: Vec<f64> = runs.iter().filter_map(|r| r[i]).chain([b]).collect();
            let (lo, hi) = values.iter().fold((b, b), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            (b != 0.0).then(|| (hi - lo) / b.abs())
        })
        .collect()
}

fn number(v: Option<f64>) -> Value {
    v.and_then(serde_json::Number::from_f64).map_or(Value::Null, Value::Number)
}

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let scenario = if args.from.is_some() {
        crate::commands::tables::scenario_from_results(&args)?
    } else {
        scenario_from(&args)?
    };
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
    let spread: Option<Vec<Option<f64>>> = (args.spread > 0).then(|| {
        use rayon::prelude::*;
        let runs: Vec<Vec<Option<f64>>> = (0..args.spread as usize)
            .into_par_iter()
            .map_init(Workspace::default, |w, k| {
                let r = wmr_scenario::simulation::simulate(&perturbed(&scenario, k), w);
                r.metrics.map_or(vec![None; METRICS.len()], |m| m.values().to_vec())
            })
            .collect();
        spreads(&values.map_or(vec![None; METRICS.len()], |v| v.to_vec()), &runs)
    });
    if args.json {
        let mut obj = Map::new();
        obj.insert("run_id".into(), json!(scenario.run_id()));
        obj.insert("preset".into(), json!(scenario.preset.to_string()));
        obj.insert("trajectory".into(), json!(scenario.trajectory.to_string()));
        obj.insert("status".into(), json!(record.status.as_str()));
        obj.insert("message".into(), json!(record.message));
        obj.insert("end_time".into(), number(Some(record.end_time)));
        obj.insert("diverged_at".into(), number(record.divergence.map(|d| d.at)));
        obj.insert("divergence_phase".into(), json!(record.divergence.map(|d| d.phase.as_str())));
        obj.insert("wall_time".into(), number(Some(record.wall_time)));
        for (i, m) in METRICS.iter().enumerate() {
            obj.insert(m.name.into(), number(values.and_then(|v| v[i])));
        }
        if let Some(spread) = &spread {
            obj.insert("spread_runs".into(), json!(args.spread));
            let s: Map<String, Value> =
                METRICS.iter().zip(spread).map(|(m, v)| (m.name.to_owned(), number(*v))).collect();
            obj.insert("spread".into(), Value::Object(s));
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
        if let Some(d) = record.divergence {
            writeln!(out, "  phase: {} (fault onset {} s)", d.phase.as_str(), scenario.fault.onset)?;
        }
        if let Some(v) = values {
            match &spread {
                None => writeln!(out, "\n{:<18} {:>14}  unit", "metric", "value")?,
                Some(_) => writeln!(
                    out,
                    "\n{:<18} {:>14}  {:>12}  unit   (spread over {} runs with the initial pose moved by ulps)",
                    "metric", "value", "spread", args.spread
                )?,
            }
            for (i, (m, x)) in METRICS.iter().zip(v).enumerate() {
                let shown = x.map_or("—".to_owned(), |x| format!("{x:.6e}"));
                match &spread {
                    None => writeln!(out, "{:<18} {:>14}  {}", m.name, shown, m.unit)?,
                    Some(s) => {
                        let r = s[i].map_or("—".to_owned(), |r| format!("{r:.1e}"));
                        writeln!(out, "{:<18} {:>14}  {:>12}  {}", m.name, shown, r, m.unit)?
                    }
                }
            }
        }
        print!("{out}");
    }
    Ok(if record.status == Status::Failed { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

pub fn plot(args: PlotArgs) -> Result<ExitCode> {
    let scenario = if args.run.from.is_some() {
        crate::commands::tables::scenario_from_results(&args.run)?
    } else {
        scenario_from(&args.run)?
    };
    let mut trace = Trace::new(wmr_report::trace_stride(&scenario));
    let record = simulate_with_probe(&scenario, &mut Workspace::default(), &mut trace);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    for (name, svg, caption) in wmr_report::figure_set(&scenario, &trace) {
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
