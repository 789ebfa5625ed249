//! The binary's glue for `sensitivity` (reads a results table through the library and
//! prints the indices as a table or JSON), `worst` (reads its spec file, runs the search
//! in a [`SearchFolder`] — journaled, resumable — and prints the worst cases) and
//! `boundary` (reads an explore table back and prints or compares its boundary).

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Result, anyhow, bail};
use serde_json::{Value, json};
use wmr_model::Named;
use wmr_runner::execute::RowSink;
use wmr_runner::output::JournalSink;
use wmr_runner::output::{ResultRow, param_columns};
use wmr_runner::params::ParamRef;
use wmr_runner::scenario::{Scenario, parse_overrides};
use wmr_runner::sensitivity::{self, FactorValues, OnMissing, SensitivityQuery, SensitivityResult};
use wmr_runner::table::{ResultsTable, format_number};
use wmr_runner::worst::{Bound, WorstQuery, score, search_with};

use crate::search_folder::{Opened, Request, SearchFolder};

use crate::cli::{OnMissingArg, SensitivityArgs, SensitivityFormat, WorstArgs};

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
            if g.method == wmr_runner::sweep::sensitivity::Method::Morris { "trajectory" } else { "base" }
        );
        let _ = writeln!(out, "{}\n", missing_line(g, result.on_missing));
        let width = g.factors.iter().map(|f| f.name.len()).max().unwrap_or(6).max(6);
        match g.method {
            wmr_runner::sweep::sensitivity::Method::Saltelli => {
                let _ = writeln!(out, "{:<width$}  {:>8}  {:>8}  {:>8}  {:>8}", "factor", "S1", "±", "ST", "±");
            }
            wmr_runner::sweep::sensitivity::Method::Morris => {
                let _ =
                    writeln!(out, "{:<width$}  {:>10}  {:>10}  {:>10}  {:>10}", "factor", "mu*", "±", "mu", "sigma");
            }
        }
        for f in &g.factors {
            match f.values {
                FactorValues::Sobol { s1, s1_conf, st, st_conf } => {
                    let _ = writeln!(
                        out,
                        "{:<width$}  {:>8}  {:>8}  {:>8}  {:>8}",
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

/// The `[worst]` section of a worst-case spec file (flags override it).
#[derive(Debug, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct WorstSection {
    metric: Option<String>,
    presets: Option<Vec<String>>,
    budget: Option<usize>,
    restarts: Option<usize>,
    seed: Option<u64>,
    #[serde(default)]
    bounds: indexmap::IndexMap<String, toml::Value>,
}

/// A worst-case spec file: a name, scenario values in `[base]`, and `[worst]`.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct WorstFile {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    base: toml::Table,
    #[serde(default)]
    worst: WorstSection,
}

/// The default box: every fault parameter over a range the model admits.
const DEFAULT_BOUNDS: [(&str, f64, f64); 5] = [
    ("fault.loss", 0.0, 0.9),
    ("fault.bias", 0.0, 4.0),
    ("fault.frequency", 0.05, 2.0),
    ("fault.onset", 2.0, 20.0),
    ("fault.ramp", 0.0, 4.0),
];

fn bound(origin: &str, path: &str, low: f64, high: f64) -> Result<Bound> {
    let param = ParamRef::parse(path).map_err(|e| anyhow!("{origin} `{path}`: {e}"))?;
    if !(low.is_finite() && high.is_finite() && low < high) {
        bail!("{origin} `{path}`: expected finite bounds with low < high, got [{low}, {high}]");
    }
    Ok(Bound { path: param, low, high })
}

fn parse_bound_flag(text: &str) -> Result<Bound> {
    let bad = || anyhow!("--bound {text}: expected PATH=LOW:HIGH, e.g. fault.loss=0:0.9");
    let (path, range) = text.split_once('=').ok_or_else(bad)?;
    let (low, high) = range.split_once(':').ok_or_else(bad)?;
    let low: f64 = low.trim().parse().map_err(|_| bad())?;
    let high: f64 = high.trim().parse().map_err(|_| bad())?;
    bound("--bound", path.trim(), low, high)
}

/// A parameter's value, four significant digits (a vector of equal elements as one).
fn shown(v: &wmr_runner::params::ParamValue) -> String {
    use wmr_runner::params::ParamValue;
    let four = |x: f64| format_number(format!("{x:.4e}").parse().unwrap_or(x));
    match v {
        ParamValue::Real(x) => four(*x),
        ParamValue::Vector(xs) if xs.windows(2).all(|p| p[0] == p[1]) && !xs.is_empty() => four(xs[0]),
        ParamValue::Vector(xs) => format!("[{}]", xs.iter().map(|&x| four(x)).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

/// `wmr worst`.
pub fn worst(args: WorstArgs) -> Result<ExitCode> {
    let (file, text) = match &args.spec {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| anyhow!("{}: cannot read: {e}", path.display()))?;
            let file: WorstFile = toml::from_str(&text).map_err(|e| {
                let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
                anyhow!(
                    "{}:{}: {}",
                    path.display(),
                    line.map_or(String::new(), |l| l.to_string()),
                    e.message().trim_end()
                )
            })?;
            (Some(file), text)
        }
        None => (None, String::new()),
    };
    let origin = args.spec.as_ref().map_or("--spec".to_owned(), |p| p.display().to_string());
    let section = file.as_ref().map(|f| &f.worst);
    let metric =
        args.metric.clone().or_else(|| section.and_then(|s| s.metric.clone())).unwrap_or_else(|| "ise_x_post".into());
    if wmr_runner::query::direction(&metric).is_none() {
        bail!("--metric {metric}: not a metric (expected one of: {})", wmr_runner::query::metric_list());
    }
    let presets: Vec<String> = if !args.presets.is_empty() {
        args.presets.clone()
    } else {
        section
            .and_then(|s| s.presets.clone())
            .unwrap_or_else(|| vec!["ismc".into(), "ismc-era".into(), "ismc-sta".into(), "fosmc-sta".into()])
    };
    let mut bounds = Vec::new();
    if !args.bounds.is_empty() {
        for b in &args.bounds {
            bounds.push(parse_bound_flag(b)?);
        }
    } else if let Some(s) = section.filter(|s| !s.bounds.is_empty()) {
        for (path, v) in &s.bounds {
            let pair = v.as_array().filter(|a| a.len() == 2).and_then(|a| {
                let n = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                Some((n(&a[0])?, n(&a[1])?))
            });
            let (low, high) =
                pair.ok_or_else(|| anyhow!("{origin}: [worst.bounds] `{path}`: expected [low, high], got {v}"))?;
            bounds.push(bound(&format!("{origin}: [worst.bounds]"), path, low, high)?);
        }
    } else {
        for (path, low, high) in DEFAULT_BOUNDS {
            bounds.push(bound("default bound", path, low, high)?);
        }
    }
    let budget = args.budget.or_else(|| section.and_then(|s| s.budget)).unwrap_or(100);
    let restarts = args.restarts.or_else(|| section.and_then(|s| s.restarts)).unwrap_or(4);
    let seed = args.seed.or_else(|| section.and_then(|s| s.seed)).unwrap_or(0);
    if budget == 0 || restarts == 0 {
        bail!("--budget and --restarts: expected at least 1, got {budget} and {restarts}");
    }
    let base_text = file.as_ref().map(|f| toml::to_string(&f.base)).transpose()?.unwrap_or_default();
    let base = Scenario::from_toml(&base_text).map_err(|e| anyhow!("{origin}: [base]: {}", e.message().trim_end()))?;
    let overrides = parse_overrides(&args.set).map_err(|e| anyhow!("{e}"))?;
    let base = base.with(&overrides).map_err(|e| anyhow!("--set: {e}"))?;
    let name = file.as_ref().map_or("worst".to_owned(), |f| f.name.clone());
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from("results").join(&name));
    let query = WorstQuery { metric: metric.clone(), bounds: bounds.clone(), budget, restarts, seed };
    let mut scenarios = Vec::new();
    for p in &presets {
        let preset = parse_overrides(&[format!("preset={p}")]).map_err(|e| anyhow!("--preset {p}: {e}"))?;
        scenarios.push(base.with(&preset).map_err(|e| anyhow!("--preset {p}: {e}"))?);
    }
    if let Some(threads) = args.threads {
        if !(1..=crate::sweep_command::MAX_THREADS).contains(&threads) {
            bail!(
                "--threads {threads}: expected 1 to {} worker threads (default: one per core)",
                crate::sweep_command::MAX_THREADS
            );
        }
        rayon::ThreadPoolBuilder::new().num_threads(threads).build_global().ok();
    }
    let search = WorstSearch {
        args: &args,
        name,
        text,
        description: file.map(|f| f.description).unwrap_or_default(),
        query,
        presets,
        scenarios,
    };
    let created = crate::sweep_command::create_folder(&out)?;
    let result = worst_in_folder(&search, &out);
    if result.is_err()
        && let Some(top) = created
    {
        crate::sweep_command::remove_if_unused(&out, &top);
    }
    result
}

/// A validated `wmr worst`: the file, the query and one base scenario per controller.
struct WorstSearch<'a> {
    args: &'a WorstArgs,
    name: String,
    text: String,
    description: String,
    query: WorstQuery,
    presets: Vec<String>,
    scenarios: Vec<Scenario>,
}

/// The command that continues a worst-case search.
fn worst_resume_command(args: &WorstArgs, out: &std::path::Path) -> String {
    let mut cmd = String::from("wmr worst");
    if let Some(spec) = &args.spec {
        cmd += &format!(" {}", spec.display());
    }
    cmd += &format!(" --out {} --resume", out.display());
    if let Some(m) = &args.metric {
        cmd += &format!(" --metric {m}");
    }
    if !args.presets.is_empty() {
        cmd += &format!(" --preset {}", args.presets.join(","));
    }
    for b in &args.bounds {
        cmd += &format!(" --bound {b}");
    }
    for (flag, v) in [("--budget", args.budget), ("--restarts", args.restarts)] {
        if let Some(v) = v {
            cmd += &format!(" {flag} {v}");
        }
    }
    if let Some(seed) = args.seed {
        cmd += &format!(" --seed {seed}");
    }
    for s in &args.set {
        cmd += &format!(" --set {s}");
    }
    cmd
}

/// One evaluation as the summary needs it: controller, slot, scenario, status, value.
type Seen = (usize, wmr_runner::worst::Slot, Scenario, wmr_runner::simulation::Status, f64);

fn worst_in_folder(search: &WorstSearch<'_>, out: &std::path::Path) -> Result<ExitCode> {
    use std::sync::Mutex;
    use std::sync::atomic::Ordering;
    let args = search.args;
    let query = &search.query;
    let params: Vec<ParamRef> = query.bounds.iter().map(|b| b.path).collect();
    let columns = param_columns(&params);
    let schema = std::sync::Arc::new(wmr_runner::output::results_schema(&columns, HashMap::new()));
    let flags = json!({
        "metric": query.metric,
        "presets": search.presets,
        "bounds": query.bounds.iter().map(|b| json!([b.path.path(), b.low, b.high])).collect::<Vec<_>>(),
        "budget": query.budget,
        "restarts": query.restarts,
        "seed": query.seed,
        "set": args.set,
    });
    let folder = match SearchFolder::open(Request {
        dir: out,
        what: "worst-case search",
        spec_text: &search.text,
        flags: flags.clone(),
        runs: (search.presets.len() * query.budget) as u64,
        schema: schema.clone(),
        metric: Some(&query.metric),
        resume: args.resume,
        force: args.force,
        quiet: args.quiet,
        resume_command: worst_resume_command(args, out),
    })? {
        Opened::Complete => return Ok(ExitCode::SUCCESS),
        Opened::Open(folder) => *folder,
    };
    let already = folder.known.len();
    let durable = wmr_runner::journal::WriterOptions {
        max_delay: std::time::Duration::from_secs_f64(args.durable_every),
        ..Default::default()
    };
    let sink =
        Mutex::new(JournalSink::new(folder.journal.writer(schema.clone(), durable)?, schema.clone(), columns.clone()));
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let seen: Mutex<Vec<Seen>> = Mutex::new(Vec::new());
    let records: Mutex<HashMap<String, wmr_runner::simulation::RunRecord>> = Mutex::new(HashMap::new());
    let stop = &folder.stop;
    let limits = wmr_runner::simulation::Limits { stop: Some(stop), timeout: None, max_steps: None };
    let started = std::time::Instant::now();
    let metric_position = wmr_model::METRICS.iter().position(|m| m.name == query.metric);
    for (p, base) in search.scenarios.iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let evaluate = |slot: wmr_runner::worst::Slot,
                        scenario: &Scenario,
                        workspace: &mut wmr_runner::simulation::Workspace| {
            if stop.load(Ordering::Relaxed) {
                return None;
            }
            let id = scenario.run_id();
            if let Some((known, o)) = folder.known.get(&slot.index)
                && *known == id
            {
                let v = score(o.status, o.value);
                seen.lock().expect("no panic holds the lock").push((p, slot, *scenario, o.status, v));
                return Some(v);
            }
            // A point met again (Nelder–Mead often lands on the same face of the box) is
            // copied: simulation is deterministic, so the row is the same either way.
            let cached = records.lock().expect("no panic holds the lock").get(&id).cloned();
            let record = match cached {
                Some(record) => record,
                None => {
                    let record =
                        wmr_runner::simulation::simulate_within(scenario, workspace, &mut wmr_model::NoProbe, limits)?;
                    records.lock().expect("no panic holds the lock").insert(id.clone(), record.clone());
                    record
                }
            };
            let value = metric_position.and_then(|k| record.metrics.as_ref().and_then(|m| m.values()[k]));
            let v = score(record.status, value);
            seen.lock().expect("no panic holds the lock").push((p, slot, *scenario, record.status, v));
            let row = ResultRow {
                index: slot.index,
                run_id: id,
                block: search.presets[p].clone(),
                replicate: 0,
                preset: scenario.preset.name().into_owned(),
                trajectory: scenario.trajectory.name().into_owned(),
                params: columns.iter().map(|c| c.extract(scenario)).collect(),
                record,
                design_role: None,
                design_sample: None,
                generation: Some(slot.restart),
                evaluation: Some(slot.evaluation),
            };
            let mut sink = sink.lock().expect("no panic holds the lock");
            if let Err(e) = RowSink::push(&mut *sink, row).and_then(|_| RowSink::tick(&mut *sink)) {
                failure.lock().expect("no panic holds the lock").get_or_insert(e);
                stop.store(true, Ordering::Relaxed);
                return None;
            }
            Some(v)
        };
        search_with(base, query, (p * query.budget) as u64, &evaluate);
    }
    sink.into_inner().expect("no panic holds the lock").flush()?;
    if let Some(e) = failure.into_inner().expect("no panic holds the lock") {
        return Err(e);
    }
    let interrupted = stop.load(Ordering::Relaxed);
    let capacity = (search.presets.len() * query.budget) as u64;
    let (counts, rows) = folder.counts(capacity)?;
    let manifest = json!({
        "name": search.name,
        "kind": "worst",
        "spec_file": args.spec.as_ref().map(|p| p.display().to_string()).unwrap_or_default(),
        "spec_text": search.text,
        "spec_hash": wmr_runner::manifest::spec_hash(&search.text),
        "description": search.description,
        "flags": flags,
        "metric": query.metric,
        "bounds": query.bounds.iter().map(|b| json!([b.path.path(), b.low, b.high])).collect::<Vec<_>>(),
        "budget": query.budget,
        "restarts": query.restarts,
        "seed": query.seed,
        "set": args.set,
        "runs": rows,
        "rows": rows,
        "status_counts": counts.iter().cloned().collect::<BTreeMap<String, u64>>(),
        "interrupted": interrupted,
        "tool": format!("wmr {}", env!("CARGO_PKG_VERSION")),
        "build": wmr_runner::manifest::build_id(),
        "elapsed_s": started.elapsed().as_secs_f64(),
        "parameter_columns": columns.iter().map(|c| json!([c.name, c.param.path()])).collect::<Vec<_>>(),
    });
    if let Some(code) = folder.finish(&manifest, interrupted, capacity)? {
        return Ok(code);
    }

    // The worst case per controller.
    let mut seen = seen.into_inner().expect("no panic holds the lock");
    seen.sort_by_key(|(p, slot, ..)| (*p, slot.restart, slot.evaluation));
    let mut header = vec!["preset".to_owned(), query.metric.clone(), "status".to_owned()];
    header.extend(query.bounds.iter().map(|b| b.path.path()));
    header.push("runs".into());
    let lines: Vec<Vec<String>> = search
        .presets
        .iter()
        .enumerate()
        .filter_map(|(p, name)| {
            let mine: Vec<&Seen> = seen.iter().filter(|e| e.0 == p).collect();
            let w = mine[wmr_runner::worst::worst_position(mine.iter().map(|e| e.4))?];
            let mut line = vec![name.clone(), if w.4.is_finite() { format_number(w.4) } else { "∞".into() }];
            line.push(w.3.as_str().to_owned());
            line.extend(query.bounds.iter().map(|b| shown(&b.path.read(&w.2))));
            line.push(mine.len().to_string());
            Some(line)
        })
        .collect();
    let distinct = records.into_inner().map_or(0, |r| r.len());
    let resumed = if already > 0 { format!(" ({already} from the journal)") } else { String::new() };
    println!(
        "worst case of {} per controller: Nelder–Mead, {} restart(s), budget {} runs each; {rows} runs{resumed}, {distinct} distinct scenarios simulated, in {:.1} s -> {}\n",
        query.metric,
        query.restarts,
        query.budget,
        started.elapsed().as_secs_f64(),
        out.join(crate::search_folder::TABLE).display()
    );
    let widths: Vec<usize> = (0..header.len())
        .map(|k| lines.iter().map(|r| r[k].chars().count()).chain([header[k].chars().count()]).max().unwrap_or(0))
        .collect();
    for line in std::iter::once(&header).chain(&lines) {
        let cells: Vec<String> = line.iter().zip(&widths).map(|(c, w)| format!("{c:<w$}")).collect();
        println!("{}", cells.join("  ").trim_end());
    }
    let failed: u64 = counts.iter().filter(|(s, _)| s == "failed" || s == "timeout").map(|(_, c)| c).sum();
    Ok(if failed > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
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
    explored: &wmr_runner::explore::read::Explored,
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
pub fn boundary(args: crate::cli::BoundaryArgs) -> Result<ExitCode> {
    use crate::cli::BoundaryFormat;
    use wmr_runner::explore::read::read;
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
            let agreement = wmr_runner::explore::compare(&explored.map, &other.map)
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
