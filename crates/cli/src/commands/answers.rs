//! The binary's glue for the analysis commands that answer questions: `sensitivity`
//! (reads a results table through the library and prints the indices as a table or
//! JSON) and `boundary` (reads an explore table back and prints or compares its
//! boundary).

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::{Result, anyhow};
use serde_json::{Value, json};
use wmr_runner::analysis::sensitivity::{self, FactorValues, OnMissing, SensitivityQuery, SensitivityResult};
use wmr_store::table::{ResultsTable, format_number};

use crate::args::{OnMissingArg, SensitivityArgs, SensitivityFormat};

fn num(x: f64) -> Value {
    serde_json::Number::from_f64(x).map_or(Value::Null, Value::Number)
}

fn fixed(x: f64) -> String {
    if x.is_nan() { "-".into() } else { format!("{x:.4}") }
}

fn missing_line(g: &sensitivity::GroupResult, rule: OnMissing) -> String {
    let count: usize = g.missing.values().sum();
    if count == 0 {
        return "every design row has a value".into();
    }
    let detail = g.missing.iter().map(|(k, v)| format!("{v} {k}")).collect::<Vec<_>>().join(", ");
    match rule {
        OnMissing::DropSample => format!(
            "{count} row(s) without a value ({detail}): rule drop-sample, {} of {} samples used",
            g.used, g.samples
        ),
        _ => format!("{count} row(s) without a value ({detail}): rule {}, given the group's worst value", rule.name()),
    }
}

/// Indices below this are "not influential" whatever their interval: only larger ones are
/// flagged when their 95 % interval is wider than they are.
const WIDE_FLOOR: f64 = 0.05;

/// For a Sobol' group with an index of at least [`WIDE_FLOOR`] whose interval is wider
/// than it: the largest ratio interval / index, and the base samples (the next power of
/// two) that would bring every such ratio below 1, since the half-width falls as 1/√N.
fn needed_samples(g: &wmr_runner::analysis::sensitivity::GroupResult) -> Option<(f64, usize)> {
    let ratio = g
        .factors
        .iter()
        .flat_map(|f| match f.values {
            FactorValues::Sobol { s1, s1_conf, st, st_conf } => vec![(s1, s1_conf), (st, st_conf)],
            FactorValues::Morris(_) => Vec::new(),
        })
        .filter(|(v, c)| v.abs() >= WIDE_FLOOR && c.is_finite() && *c > v.abs())
        .map(|(v, c)| c / v.abs())
        .fold(None, |m: Option<f64>, r| Some(m.map_or(r, |m| m.max(r))))?;
    let needed = (g.used as f64 * ratio * ratio).ceil() as usize;
    Some((ratio, needed.next_power_of_two()))
}

fn text(result: &SensitivityResult, table: &ResultsTable) -> String {
    let mut out = String::new();
    for g in &result.groups {
        let group = g.group.iter().map(|(k, v)| format!(", {k}={v}")).collect::<String>();
        let _ = writeln!(
            out,
            "{}: {} of {}, block `{}`{group}, {} {} samples",
            table.display_name(),
            g.method,
            result.metric,
            g.block,
            g.used,
            if g.method == wmr_scenario::sweep::sensitivity_design::Method::Morris { "trajectory" } else { "base" }
        );
        let _ = writeln!(out, "{}\n", missing_line(g, result.on_missing));
        let width = g.factors.iter().map(|f| f.name.len()).max().unwrap_or(6).max(6);
        match g.method {
            wmr_scenario::sweep::sensitivity_design::Method::Saltelli => {
                let _ = writeln!(out, "{:<width$}  {:>8}  {:>8}  {:>8}  {:>8}", "factor", "S1", "±", "ST", "±");
            }
            wmr_scenario::sweep::sensitivity_design::Method::Morris => {
                let _ =
                    writeln!(out, "{:<width$}  {:>10}  {:>10}  {:>10}  {:>10}", "factor", "mu*", "±", "mu", "sigma");
            }
        }
        for f in &g.factors {
            match f.values {
                FactorValues::Sobol { s1, s1_conf, st, st_conf } => {
                    let wide = |v: f64, c: f64| v.abs() >= WIDE_FLOOR && c > v.abs();
                    let flag = match (wide(s1, s1_conf), wide(st, st_conf)) {
                        (false, false) => "",
                        (true, false) => "  ← S1 interval wider than S1",
                        (false, true) => "  ← ST interval wider than ST",
                        (true, true) => "  ← intervals wider than the indices",
                    };
                    let _ = writeln!(
                        out,
                        "{:<width$}  {:>8}  {:>8}  {:>8}  {:>8}{flag}",
                        f.name,
                        fixed(s1),
                        fixed(s1_conf),
                        fixed(st),
                        fixed(st_conf)
                    );
                }
                FactorValues::Morris(m) => {
                    let e = |x: f64| if x.is_nan() { "-".into() } else { format!("{x:.4e}") };
                    let _ = writeln!(
                        out,
                        "{:<width$}  {:>10}  {:>10}  {:>10}  {:>10}",
                        f.name,
                        e(m.mu_star),
                        e(m.mu_star_conf),
                        e(m.mu),
                        e(m.sigma)
                    );
                }
            }
        }
        if let Some((ratio, needed)) = needed_samples(g) {
            let _ = writeln!(
                out,
                "\nwarning: an interval is up to {ratio:.1}× as wide as its index (indices ≥ {WIDE_FLOOR}); intervals shrink as 1/√N, so about N = {needed} base samples would make every such interval narrower than its index (now N = {})",
                g.used
            );
        }
        if !g.s2.is_empty() {
            let _ = writeln!(out, "\nsecond order:");
            for &(j, k, v, c) in &g.s2 {
                let _ = writeln!(out, "  {} × {}: {} ± {}", g.factors[j].name, g.factors[k].name, fixed(v), fixed(c));
            }
        }
        out.push('\n');
    }
    out
}

fn json_of(result: &SensitivityResult) -> Value {
    let groups: Vec<Value> = result
        .groups
        .iter()
        .map(|g| {
            let factors: Vec<Value> = g
                .factors
                .iter()
                .map(|f| match f.values {
                    FactorValues::Sobol { s1, s1_conf, st, st_conf } => json!({
                        "name": f.name, "S1": num(s1), "S1_conf": num(s1_conf), "ST": num(st), "ST_conf": num(st_conf),
                    }),
                    FactorValues::Morris(m) => json!({
                        "name": f.name, "mu_star": num(m.mu_star), "mu_star_conf": num(m.mu_star_conf),
                        "mu": num(m.mu), "sigma": num(m.sigma),
                    }),
                })
                .collect();
            let s2: Vec<Value> = g
                .s2
                .iter()
                .map(|&(j, k, v, c)| json!({"a": g.factors[j].name, "b": g.factors[k].name, "S2": num(v), "S2_conf": num(c)}))
                .collect();
            json!({
                "block": g.block,
                "group": g.group.iter().map(|(k, v)| (k.clone(), Value::String(v.clone()))).collect::<serde_json::Map<_, _>>(),
                "method": g.method.to_string(),
                "samples": g.samples,
                "used": g.used,
                "missing": g.missing,
                "factors": factors,
                "second_order": s2,
            })
        })
        .collect();
    json!({ "metric": result.metric, "on_missing": result.on_missing.name(), "groups": groups })
}

/// `wmr sensitivity`.
pub fn sensitivity(args: SensitivityArgs) -> Result<ExitCode> {
    let table = ResultsTable::open(&args.results)?;
    let on_missing = match args.on_missing {
        OnMissingArg::Refuse => OnMissing::Refuse,
        OnMissingArg::DropSample => OnMissing::DropSample,
        OnMissingArg::Worst => OnMissing::Worst,
    };
    let query = SensitivityQuery {
        metric: args.metric,
        group_by: args.group_by,
        bootstrap: args.bootstrap,
        seed: args.seed,
        on_missing,
    };
    let result = sensitivity::analyze(&table, &query)?;
    if let Some((rows, runs)) = table.interrupted() {
        eprintln!(
            "warning: {} is an interrupted sweep ({rows} of {runs} runs); resume it before trusting its indices",
            table.display_name()
        );
    }
    match args.format {
        SensitivityFormat::Table => print!("{}", text(&result, &table)),
        SensitivityFormat::Json => println!("{}", serde_json::to_string_pretty(&json_of(&result))?),
    }
    Ok(ExitCode::SUCCESS)
}

/// The crossings on one line of the lattice: the other axes' values, then each
/// crossing's two values of the last axis and the side below.
type CrossingLine = (Vec<f64>, Vec<(f64, f64, String)>);

/// One crossing: the other axes' values, the two values of the axis the boundary
/// passes between, and the side below.
type Crossing = (Vec<f64>, f64, f64, String);

/// The crossings of an explore map along axis `last`, as printable records: the
/// other axes' values, the two values of axis `last` the boundary passes between,
/// and the side below.
fn crossing_records(
    explored: &wmr_runner::search::explore::read::Explored,
    grid: &[Option<bool>],
    last: usize,
) -> Vec<Crossing> {
    let lattice = &explored.map.lattice;
    let (inside, outside) = explored.spec.search.boundary.sides();
    let mut records: Vec<Crossing> = explored
        .map
        .crossings_in(grid, last)
        .into_iter()
        .map(|(c, i, label)| {
            let others = (0..lattice.dims()).filter(|&k| k != last).map(|k| lattice.value(k, c[k])).collect();
            let below = if label { inside.clone() } else { outside.clone() };
            (others, lattice.value(last, i), lattice.value(last, i + 1), below)
        })
        .collect();
    records.sort_by(|a, b| {
        a.0.iter().zip(&b.0).map(|(x, y)| x.total_cmp(y)).find(|o| o.is_ne()).unwrap_or(a.1.total_cmp(&b.1))
    });
    records
}

/// `wmr boundary`.
pub fn boundary(args: crate::args::BoundaryArgs) -> Result<ExitCode> {
    use crate::args::BoundaryFormat;
    use wmr_runner::search::explore::read::read;
    let table = ResultsTable::open(&args.results)?;
    let explored = read(&table).map_err(|e| anyhow!(e))?;
    let search = &explored.spec.search;
    let lattice = &explored.map.lattice;
    let dense = lattice.node_count() * search.boundary.runs_per_point() as u64;
    let grid = explored.map.labels_on(lattice.n);
    let inside = grid.iter().filter(|l| **l == Some(true)).count();
    let outside = grid.iter().filter(|l| **l == Some(false)).count();
    let against = match &args.against {
        None => None,
        Some(path) => {
            let other = ResultsTable::open(path)?;
            let other = read(&other).map_err(|e| anyhow!(e))?;
            let agreement = wmr_runner::search::explore::compare(&explored.map, &other.map)
                .map_err(|e| anyhow!("{} against {}: {e}", table.display_name(), path.display()))?;
            Some((path.display().to_string(), other.runs, agreement))
        }
    };
    let per_axis: Vec<Vec<Crossing>> = (0..lattice.dims()).map(|k| crossing_records(&explored, &grid, k)).collect();
    let axes: Vec<String> = lattice
        .axes
        .iter()
        .map(|a| {
            format!(
                "{} [{}, {}]{}",
                a.path.path(),
                format_number(a.low),
                format_number(a.high),
                if a.log { " log" } else { "" }
            )
        })
        .collect();
    let names: Vec<String> = lattice.axes.iter().map(|a| a.path.path()).collect();
    let (inside_name, outside_name) = search.boundary.sides();
    match args.format {
        BoundaryFormat::Csv => {
            println!("axis,at,low,high,below");
            for (k, crossings) in per_axis.iter().enumerate() {
                for (others, lo, hi, below) in crossings {
                    let at: Vec<String> = names
                        .iter()
                        .enumerate()
                        .filter(|&(j, _)| j != k)
                        .zip(others)
                        .map(|((_, n), v)| format!("{n}={}", format_number(*v)))
                        .collect();
                    println!(
                        "{},\"{}\",{},{},\"{below}\"",
                        names[k],
                        at.join(" "),
                        format_number(*lo),
                        format_number(*hi)
                    );
                }
            }
        }
        BoundaryFormat::Json => {
            let value = json!({
                "results": table.display_name(),
                "boundary": search.boundary.describe(),
                "sides": [inside_name, outside_name],
                "axes": names,
                "nodes_per_axis": lattice.n,
                "runs": explored.runs,
                "dense_runs": dense,
                "stop": explored.stop,
                "generations": explored.generations.iter().map(|(g, p, r)| json!({"generation": g, "points": p, "runs": r})).collect::<Vec<_>>(),
                "inside_fraction": inside as f64 / grid.len().max(1) as f64,
                "outside_fraction": outside as f64 / grid.len().max(1) as f64,
                "crossings": per_axis.iter().enumerate().flat_map(|(k, list)| {
                    let axis = names[k].clone();
                    list.iter().map(move |(o, lo, hi, below)| json!({"axis": axis, "at": o, "low": num(*lo), "high": num(*hi), "below": below}))
                }).collect::<Vec<_>>(),
                "against": against.as_ref().map(|(p, runs, a)| json!({
                    "results": p, "runs": runs, "nodes": a.nodes, "differing": a.differing,
                    "hausdorff_steps": num(a.hausdorff_steps), "steps_per_axis": a.steps_per_axis,
                })),
            });
            println!("{}", serde_json::to_string_pretty(&value)?);
        }
        BoundaryFormat::Text => {
            println!("{}: {}, over {}", table.display_name(), search.boundary.describe(), axes.join(" × "));
            println!(
                "  {} runs in {} generations (stopped: {}); {} nodes per axis; a dense grid of this resolution needs {dense} runs ({:.1}× as many)",
                explored.runs,
                explored.generations.len(),
                explored.stop.as_deref().unwrap_or("interrupted"),
                lattice.n,
                dense as f64 / explored.runs.max(1) as f64
            );
            println!(
                "  {inside_name}: {:.1} % of the box; {outside_name}: {:.1} %",
                100.0 * inside as f64 / grid.len().max(1) as f64,
                100.0 * outside as f64 / grid.len().max(1) as f64
            );
            if let Some((path, runs, a)) = &against {
                println!(
                    "  against {path} ({runs} runs): {} of {} nodes labelled differently ({:.3} %), boundaries at most {} lattice steps apart ({} of each axis range)",
                    a.differing,
                    a.nodes,
                    100.0 * a.differing as f64 / a.nodes.max(1) as f64,
                    a.hausdorff_steps,
                    format_number(a.hausdorff_steps / a.steps_per_axis as f64)
                );
            }
            if per_axis.iter().all(Vec::is_empty) {
                println!("\nno crossing: the box is on one side");
            }
            for (k, crossings) in per_axis.iter().enumerate().filter(|(_, c)| !c.is_empty()) {
                let axis = &names[k];
                let others: Vec<&String> = names.iter().enumerate().filter(|&(j, _)| j != k).map(|(_, n)| n).collect();
                if others.is_empty() {
                    println!("\ncrossings of {axis}:");
                    for (_, lo, hi, below) in crossings {
                        println!("  between {} and {} ({below} below)", format_number(*lo), format_number(*hi));
                    }
                    continue;
                }
                let mut lines: Vec<CrossingLine> = Vec::new();
                for (at, lo, hi, below) in crossings {
                    match lines.last_mut() {
                        Some((o, list)) if o == at => list.push((*lo, *hi, below.clone())),
                        _ => lines.push((at.clone(), vec![(*lo, *hi, below.clone())])),
                    }
                }
                let shown = args.lines.max(1).min(lines.len());
                println!(
                    "\ncrossings along {axis} ({shown} of the {} lines that cross; --format csv for all):",
                    lines.len()
                );
                for j in 0..shown {
                    let (at, list) = &lines[j * (lines.len() - 1) / (shown - 1).max(1)];
                    let at: Vec<String> =
                        others.iter().zip(at).map(|(n, v)| format!("{n} = {}", format_number(*v))).collect();
                    let spans: Vec<String> = list
                        .iter()
                        .map(|(lo, hi, below)| {
                            format!("{axis} {}…{} ({below} below)", format_number(*lo), format_number(*hi))
                        })
                        .collect();
                    println!("  {}: {}", at.join(", "), spans.join("; "));
                }
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}
