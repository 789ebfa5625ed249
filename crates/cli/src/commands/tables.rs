//! The analysis subcommands (`best`, …): each reads results tables through the
//! library and prints.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::{Result, bail};
use serde_json::{Map, Value, json};
use wmr_report::ReportOptions;
use wmr_runner::analysis::baseline::{self, Baseline, CheckReport, FindingKind};
use wmr_runner::analysis::compare::{self, Join, RunRef};
use wmr_runner::analysis::query::{self, BestQuery, Filter};
use wmr_runner::analysis::replay;
use wmr_runner::analysis::replicates::{self, ReplicateQuery, Summaries};
use wmr_runner::analysis::step_check::{self, StepCheckOptions};
use wmr_scenario::scenario::{Scenario, parse_overrides};
use wmr_store::table::{Cell, ResultsTable, format_number};

use crate::args::{
    BestArgs, CheckArgs, CompareArgs, Format, JoinArg, ReportArgs, RunArgs, StepCheckArgs, StepCheckFlags,
};

fn warn_if_interrupted(table: &ResultsTable, what: &str) {
    if let Some((rows, runs)) = table.interrupted() {
        eprintln!(
            "warning: {} is an interrupted sweep ({rows} of {runs} runs); resume it before trusting its {what}",
            table.display_name()
        );
    }
}

/// Left-aligned text, right-aligned numbers, two spaces between columns.
fn aligned(header: &[String], rows: &[Vec<String>], numeric: &[bool]) -> String {
    let mut width: Vec<usize> = header.iter().map(|h| h.chars().count()).collect();
    for r in rows {
        for (w, c) in width.iter_mut().zip(r) {
            *w = (*w).max(c.chars().count());
        }
    }
    let mut out = String::new();
    for line in std::iter::once(header).chain(rows.iter().map(Vec::as_slice)) {
        let cells: Vec<String> = line
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let pad = width[k] - c.chars().count();
                if numeric[k] { format!("{}{c}", " ".repeat(pad)) } else { format!("{c}{}", " ".repeat(pad)) }
            })
            .collect();
        let _ = writeln!(out, "{}", cells.join("  ").trim_end());
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) { format!("\"{}\"", s.replace('"', "\"\"")) } else { s.to_owned() }
}

fn csv_cell(c: &Cell) -> String {
    match c {
        Cell::Null => String::new(),
        Cell::Float(x) => format!("{x:?}"),
        other => csv_field(&other.to_string()),
    }
}

/// `wmr best`.
pub fn best(args: BestArgs) -> Result<ExitCode> {
    let table = ResultsTable::open(&args.results)?;
    let filters = args.filters.iter().map(|f| f.parse::<Filter>()).collect::<Result<Vec<_>, _>>()?;
    if !args.over.is_empty() {
        let query =
            ReplicateQuery { metric: args.metric, over: args.over, k: args.k, group_by: args.group_by, filters };
        let summaries = replicates::summarise(&table, &query)?;
        warn_if_interrupted(&table, "summaries");
        print_summaries(&table, &summaries, args.format)?;
        return Ok(ExitCode::SUCCESS);
    }
    let query = BestQuery { metric: args.metric, k: args.k, group_by: args.group_by, filters };
    let result = query::best(&table, &query)?;
    warn_if_interrupted(&table, "best values");
    let shown = query::shown_columns(&table, &result.group_by);
    let ex = result.excluded;
    let footer = format!(
        "excluded: {} diverged, {} failed or timed out, {} without a value",
        ex.diverged, ex.failed, ex.without_value
    );
    let ranked = result.groups.iter().flat_map(|g| &g.rows);
    match args.format {
        Format::Text => {
            let mut header = vec!["rank".to_owned(), result.metric.clone()];
            header.extend(shown.iter().cloned());
            let mut numeric = vec![true, true];
            numeric.extend(
                shown.iter().map(|c| table.column(c).is_some_and(|c| c.kind() != wmr_store::table::ColumnKind::Text)),
            );
            let rows: Vec<Vec<String>> = ranked
                .map(|r| {
                    let mut line = vec![r.rank.to_string(), format_number(r.value)];
                    line.extend(
                        shown.iter().map(|c| table.column(c).map_or(String::new(), |col| col.cell(r.row).to_string())),
                    );
                    line
                })
                .collect();
            let groups = if result.group_by.is_empty() {
                String::new()
            } else {
                format!(" per {} ({} groups)", result.group_by.join(", "), result.groups.len())
            };
            let mut conditions: Vec<String> = query.filters.iter().map(ToString::to_string).collect();
            if !query.filters.iter().any(|f| f.column == "status") {
                conditions.push("status=ok".into());
            }
            let mut out = format!(
                "{}: best {} by {} ({} is better){groups}, where {}\n\n",
                table.display_name(),
                query.k,
                result.metric,
                result.direction.name(),
                conditions.join(", ")
            );
            if rows.is_empty() {
                out.push_str("no run has a value\n");
            } else {
                out.push_str(&aligned(&header, &rows, &numeric));
            }
            let _ = writeln!(out, "\n{footer}");
            print!("{out}");
        }
        Format::Json => {
            let rows: Vec<Value> = ranked
                .map(|r| {
                    let mut obj = Map::new();
                    obj.insert("rank".into(), json!(r.rank));
                    obj.insert(result.metric.clone(), Cell::Float(r.value).to_json());
                    for c in &shown {
                        obj.insert(c.clone(), table.column(c).map_or(Value::Null, |col| col.cell(r.row).to_json()));
                    }
                    Value::Object(obj)
                })
                .collect();
            let out = json!({
                "table": table.display_name(),
                "metric": result.metric,
                "direction": result.direction.name(),
                "group_by": result.group_by,
                "rows": rows,
                "excluded": { "diverged": ex.diverged, "failed": ex.failed, "without_value": ex.without_value },
            });
            println!("{}", serde_json::to_string_pretty(&out)?);
        }
        Format::Csv => {
            let mut out = String::new();
            let mut header = vec!["rank".to_owned(), result.metric.clone()];
            header.extend(shown.iter().cloned());
            let _ = writeln!(out, "{}", header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(","));
            for r in ranked {
                let mut line = vec![r.rank.to_string(), format!("{:?}", r.value)];
                line.extend(
                    shown.iter().map(|c| table.column(c).map_or(String::new(), |col| csv_cell(&col.cell(r.row)))),
                );
                let _ = writeln!(out, "{}", line.join(","));
            }
            print!("{out}");
            eprintln!("{footer}");
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `wmr best --over`: one line per configuration.
fn print_summaries(table: &ResultsTable, s: &Summaries, format: Format) -> Result<()> {
    let cell = |c: &Cell| match c {
        Cell::Float(x) => format_number(*x),
        other => other.to_string(),
    };
    let opt = |v: Option<f64>| v.map_or(String::new(), format_number);
    let pct = |v: f64| format!("{:.1}%", 100.0 * v);
    // In text, a group shows the key columns that vary within it (or the preset): a
    // constant column says nothing there. JSON and CSV carry every key column.
    let varying = |g: &replicates::SummaryGroup| -> Vec<usize> {
        let shown: Vec<usize> = (0..s.key_columns.len())
            .filter(|&k| g.configurations.iter().any(|c| c.key[k] != g.configurations[0].key[k]))
            .collect();
        if shown.is_empty() { s.key_columns.iter().position(|c| c == "preset").into_iter().collect() } else { shown }
    };
    match format {
        Format::Text => {
            let mut out = format!(
                "{}: configurations by the mean of {} ({} is better) over {}, 95% intervals (Student's t for the mean of the completed runs, Wilson for the share completed)\n",
                table.display_name(),
                s.metric,
                s.direction.name(),
                s.over.join(", ")
            );
            for g in &s.groups {
                let shown = varying(g);
                let mut header =
                    vec!["rank".to_owned(), format!("mean {}", s.metric), "95% interval".into(), "sd".into()];
                header.extend(["n".to_owned(), "completed".into(), "95% interval".into(), "diverged".into()]);
                header.extend(shown.iter().map(|&k| s.key_columns[k].clone()));
                let mut numeric = vec![true, true, false, true, true, true, false, true];
                numeric.extend(shown.iter().map(|_| false));
                let rows: Vec<Vec<String>> = g
                    .configurations
                    .iter()
                    .enumerate()
                    .map(|(r, c)| {
                        let mut line = vec![
                            (r + 1).to_string(),
                            opt(c.mean),
                            c.mean_interval.map_or(String::new(), |(lo, hi)| {
                                format!("[{}, {}]", format_number(lo), format_number(hi))
                            }),
                            opt(c.std_dev),
                            c.runs.to_string(),
                            pct(c.completed_share()),
                            format!("[{}, {}]", pct(c.completed_interval.0), pct(c.completed_interval.1)),
                            c.diverged.to_string(),
                        ];
                        line.extend(shown.iter().map(|&k| cell(&c.key[k])));
                        line
                    })
                    .collect();
                if !g.key.is_empty() {
                    let key: Vec<String> = g.key.iter().map(cell).collect();
                    let _ = write!(
                        out,
                        "\n{} ({} of {} configurations)\n",
                        key.join(", "),
                        g.configurations.len(),
                        g.total
                    );
                } else {
                    out.push('\n');
                }
                out.push_str(&aligned(&header, &rows, &numeric));
            }
            print!("{out}");
        }
        Format::Json | Format::Csv => {
            let mut records = Vec::new();
            for g in &s.groups {
                for (r, c) in g.configurations.iter().enumerate() {
                    let mut obj = Map::new();
                    obj.insert("rank".into(), json!(r + 1));
                    for (name, v) in s.key_columns.iter().zip(&c.key) {
                        obj.insert(name.clone(), v.to_json());
                    }
                    obj.insert("mean".into(), json!(c.mean));
                    obj.insert("mean_low".into(), json!(c.mean_interval.map(|i| i.0)));
                    obj.insert("mean_high".into(), json!(c.mean_interval.map(|i| i.1)));
                    obj.insert("std_dev".into(), json!(c.std_dev));
                    obj.insert("runs".into(), json!(c.runs));
                    obj.insert("samples".into(), json!(c.samples));
                    obj.insert("completed".into(), json!(c.completed));
                    obj.insert("completed_low".into(), json!(c.completed_interval.0));
                    obj.insert("completed_high".into(), json!(c.completed_interval.1));
                    obj.insert("diverged".into(), json!(c.diverged));
                    obj.insert("group".into(), json!(g.key.iter().map(Cell::to_json).collect::<Vec<_>>()));
                    records.push(Value::Object(obj));
                }
            }
            if format == Format::Json {
                let out = json!({
                    "table": table.display_name(),
                    "metric": s.metric,
                    "direction": s.direction.name(),
                    "over": s.over,
                    "confidence": replicates::CONFIDENCE,
                    "configurations": records,
                });
                println!("{}", serde_json::to_string_pretty(&out)?);
            } else {
                let mut header: Vec<String> = vec!["rank".into()];
                header.extend(s.key_columns.iter().cloned());
                header.extend(
                    [
                        "mean",
                        "mean_low",
                        "mean_high",
                        "std_dev",
                        "runs",
                        "samples",
                        "completed",
                        "completed_low",
                        "completed_high",
                        "diverged",
                    ]
                    .map(String::from),
                );
                println!("{}", header.iter().map(|h| csv_field(h)).collect::<Vec<_>>().join(","));
                for r in &records {
                    let line: Vec<String> = header
                        .iter()
                        .map(|h| match &r[h.as_str()] {
                            Value::Null => String::new(),
                            Value::String(t) => csv_field(t),
                            v => v.to_string(),
                        })
                        .collect();
                    println!("{}", line.join(","));
                }
            }
        }
    }
    Ok(())
}

fn print_findings(report: &CheckReport) -> String {
    let header: Vec<String> =
        ["", "group", "metric", "baseline", "result", "change", "allowed"].iter().map(|s| s.to_string()).collect();
    let rows: Vec<Vec<String>> = report
        .findings
        .iter()
        .map(|f| {
            vec![
                f.kind.name().to_owned(),
                if f.group.is_empty() { "(table)".to_owned() } else { f.group.clone() },
                f.what.clone(),
                f.baseline.clone(),
                f.result.clone(),
                f.change.map_or(String::new(), |c| format!("{:+.3}%", 100.0 * c)),
                f.allowed.map_or(String::new(), format_number),
            ]
        })
        .collect();
    if rows.is_empty() {
        String::new()
    } else {
        aligned(&header, &rows, &[false, false, false, true, true, true, true])
    }
}

/// `wmr check`.
pub fn check(args: CheckArgs) -> Result<ExitCode> {
    let table = ResultsTable::open(&args.results)?;
    warn_if_interrupted(&table, "best values");
    if args.update {
        let previous = if args.baseline.exists() { Some(Baseline::load(&args.baseline)?) } else { None };
        let group_by = if !args.group_by.is_empty() {
            args.group_by.clone()
        } else if let Some(p) = &previous {
            p.group_by.clone()
        } else {
            baseline::DEFAULT_GROUP_BY.iter().map(|s| s.to_string()).collect()
        };
        let fresh = Baseline::from_results(&table, &group_by, previous.as_ref())?;
        let mut out = String::new();
        if let Some(p) = &previous {
            if baseline::same_spec(&table, p) && p.group_by == group_by {
                let report = baseline::check(&table, p, &args.baseline, true)?;
                let _ = write!(out, "{}", print_findings(&report));
                let _ = writeln!(
                    out,
                    "{} regression(s) and {} improvement(s) against the old baseline",
                    report.count(FindingKind::Regression),
                    report.count(FindingKind::Improvement)
                );
            } else {
                let _ = writeln!(out, "the old baseline was made from another sweep spec or grouping; replacing it");
            }
        }
        baseline::write_atomically(&args.baseline, &fresh.to_toml())?;
        let metrics = fresh.groups.iter().map(|g| g.metrics.len()).sum::<usize>();
        let _ = writeln!(
            out,
            "wrote {}: {} groups by {}, {metrics} metric values, from {} ({} runs)",
            args.baseline.display(),
            fresh.groups.len(),
            group_by.join(", "),
            table.display_name(),
            fresh.runs
        );
        print!("{out}");
        return Ok(ExitCode::SUCCESS);
    }
    let base = Baseline::load(&args.baseline)?;
    let report = baseline::check(&table, &base, &args.baseline, args.allow_other_spec)?;
    let mut out = format!(
        "{} against {}: {} groups, {} metric values\n",
        table.display_name(),
        args.baseline.display(),
        report.groups,
        report.metrics
    );
    if !baseline::same_spec(&table, &base) {
        out.push_str("note: the results come from another sweep spec than the baseline (--allow-other-spec)\n");
    }
    let findings = print_findings(&report);
    if !findings.is_empty() {
        out.push('\n');
        out.push_str(&findings);
        out.push('\n');
    }
    let (regressions, improvements, new) =
        (report.count(FindingKind::Regression), report.count(FindingKind::Improvement), report.count(FindingKind::New));
    let extra = if new > 0 { format!(", {new} group(s) not in the baseline") } else { String::new() };
    if report.passed() {
        let hint = if improvements + new > 0 { " (--update records them)" } else { "" };
        let _ = writeln!(out, "check passed: 0 regressions, {improvements} improvement(s){extra}{hint}");
    } else {
        let _ = writeln!(out, "check failed: {regressions} regression(s), {improvements} improvement(s){extra}");
    }
    print!("{out}");
    Ok(if report.passed() { ExitCode::SUCCESS } else { ExitCode::from(1) })
}

fn run_ref(r: &RunRef) -> String {
    format!("#{} {} ({}, {})", r.index, r.run_id, r.preset, r.trajectory)
}

fn run_json(r: &RunRef) -> Value {
    json!({ "index": r.index, "run_id": r.run_id, "preset": r.preset, "trajectory": r.trajectory })
}

/// How many runs of a list are printed.
const SHOWN_RUNS: usize = 5;

fn some_runs(runs: &[String]) -> String {
    let more = runs.len().saturating_sub(SHOWN_RUNS);
    let mut s = runs.iter().take(SHOWN_RUNS).cloned().collect::<Vec<_>>().join("; ");
    if more > 0 {
        let _ = write!(s, "; and {more} more");
    }
    s
}

/// `wmr compare`.
pub fn compare(args: CompareArgs) -> Result<ExitCode> {
    let a = ResultsTable::open(&args.a)?;
    let b = ResultsTable::open(&args.b)?;
    let join = match args.join {
        JoinArg::Both => Join::RunIdAndIndex,
        JoinArg::RunId => Join::RunId,
        JoinArg::Index => Join::Index,
    };
    if !(args.rtol >= 0.0 && args.rtol.is_finite()) {
        bail!("--rtol {}: expected a finite number ≥ 0", args.rtol);
    }
    let c = compare::compare(&a, &b, join, args.allow_other_spec)?;
    // Metrics that only one table has are differences too (a table of another version).
    let one_sided: Vec<String> = wmr_model::METRICS
        .iter()
        .filter(|m| a.float(m.name).is_some() != b.float(m.name).is_some())
        .map(|m| m.name.to_owned())
        .collect();
    let beyond: Vec<&compare::MetricDiff> =
        c.metrics.iter().filter(|m| m.differing > 0 && m.max_rel > args.rtol).collect();
    let differ = !beyond.is_empty()
        || !c.status_changes.is_empty()
        || !c.only_a.is_empty()
        || !c.only_b.is_empty()
        || !one_sided.is_empty();
    let verdict = if differ {
        format!("different (beyond rtol {})", args.rtol)
    } else {
        format!("the same (within rtol {})", args.rtol)
    };
    match args.format {
        Format::Json => {
            let metrics: Vec<Value> = c
                .metrics
                .iter()
                .map(|m| {
                    json!({
                        "metric": m.metric,
                        "max_rel": Cell::Float(m.max_rel).to_json(),
                        "differing": m.differing,
                        "at": m.at.as_ref().map(run_json),
                        "a": m.values.and_then(|v| v.0),
                        "b": m.values.and_then(|v| v.1),
                    })
                })
                .collect();
            let out = json!({
                "a": a.display_name(),
                "b": b.display_name(),
                "join": c.join.describe(),
                "same_spec": c.same_spec,
                "matched": c.matched,
                "differing_runs": c.differing_runs,
                "metrics": metrics,
                "status_changes": c.status_changes.iter().map(|s| json!({"run": run_json(&s.run), "a": s.a, "b": s.b})).collect::<Vec<_>>(),
                "only_a": c.only_a.iter().map(run_json).collect::<Vec<_>>(),
                "only_b": c.only_b.iter().map(run_json).collect::<Vec<_>>(),
                "metrics_in_one_table": one_sided,
                "rtol": args.rtol,
                "different": differ,
            });
            println!("{}", serde_json::to_string_pretty(&out)?);
        }
        Format::Csv => {
            println!("metric,max_rel,differing,a,b,at_index,at_run_id");
            for m in &c.metrics {
                let v = |x: Option<f64>| x.map_or(String::new(), |x| format!("{x:?}"));
                println!(
                    "{},{:?},{},{},{},{},{}",
                    m.metric,
                    m.max_rel,
                    m.differing,
                    v(m.values.and_then(|v| v.0)),
                    v(m.values.and_then(|v| v.1)),
                    m.at.as_ref().map_or(String::new(), |r| r.index.to_string()),
                    m.at.as_ref().map_or(String::new(), |r| r.run_id.clone()),
                );
            }
            eprintln!("{verdict}");
        }
        Format::Text => {
            let mut out = String::new();
            let _ =
                writeln!(out, "A: {} ({} rows)\nB: {} ({} rows)", a.display_name(), a.len(), b.display_name(), b.len());
            if !c.same_spec {
                let _ = writeln!(out, "note: the tables come from different sweep specs (--allow-other-spec)");
            }
            let _ = writeln!(
                out,
                "joined on {}: {} runs in both, {} only in A, {} only in B",
                c.join.describe(),
                c.matched,
                c.only_a.len(),
                c.only_b.len()
            );
            let list = |runs: &[RunRef]| some_runs(&runs.iter().map(run_ref).collect::<Vec<_>>());
            if !c.only_a.is_empty() {
                let _ = writeln!(out, "  only in A: {}", list(&c.only_a));
            }
            if !c.only_b.is_empty() {
                let _ = writeln!(out, "  only in B: {}", list(&c.only_b));
            }
            let _ = writeln!(out, "status changed: {}", c.status_changes.len());
            if !c.status_changes.is_empty() {
                let shown: Vec<String> =
                    c.status_changes.iter().map(|s| format!("{}: {} -> {}", run_ref(&s.run), s.a, s.b)).collect();
                let _ = writeln!(out, "  {}", some_runs(&shown));
            }
            let _ = writeln!(
                out,
                "runs with a metric differing: {} of {}",
                c.differing_runs,
                c.matched - c.status_changes.len()
            );
            let differing: Vec<_> = c.metrics.iter().filter(|m| m.differing > 0).collect();
            if !differing.is_empty() {
                let header: Vec<String> = ["metric", "max rel diff", "runs differing", "A", "B", "at run"]
                    .iter()
                    .map(|s| s.to_string())
                    .collect();
                let shown = |v: Option<f64>| v.map_or("—".to_owned(), format_number);
                let rows: Vec<Vec<String>> = differing
                    .iter()
                    .map(|m| {
                        vec![
                            m.metric.clone(),
                            format!("{:.3e}", m.max_rel),
                            m.differing.to_string(),
                            shown(m.values.and_then(|v| v.0)),
                            shown(m.values.and_then(|v| v.1)),
                            m.at.as_ref().map(run_ref).unwrap_or_default(),
                        ]
                    })
                    .collect();
                out.push('\n');
                out.push_str(&aligned(&header, &rows, &[false, true, true, true, true, false]));
            }
            let same: Vec<&str> = c.metrics.iter().filter(|m| m.differing == 0).map(|m| m.metric.as_str()).collect();
            if !same.is_empty() {
                let _ = writeln!(out, "\nidentical in every matched run: {}", same.join(", "));
            }
            if !one_sided.is_empty() {
                let _ = writeln!(out, "in one table only: {}", one_sided.join(", "));
            }
            let _ = writeln!(out, "\n{verdict}");
            print!("{out}");
        }
    }
    Ok(if differ { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// `wmr report`.
pub fn report(args: ReportArgs) -> Result<ExitCode> {
    let table = ResultsTable::open(&args.results)?;
    warn_if_interrupted(&table, "report");
    let defaults = ReportOptions::default();
    let options = ReportOptions {
        metrics: if args.metrics.is_empty() { defaults.metrics.clone() } else { args.metrics.clone() },
        runs: args.runs.clone(),
        ..defaults
    };
    let out = args.out.clone().unwrap_or_else(|| {
        let dir = if args.results.is_dir() {
            args.results.clone()
        } else {
            table.file.parent().map(Into::into).unwrap_or_default()
        };
        dir.join("report.html")
    });
    // Never replace a file that is not a report of ours (a table, a notebook) unasked.
    if !args.force && out.exists() {
        let ours = std::fs::read(&out)
            .map(|b| b.starts_with(b"<!DOCTYPE html>") && b.windows(12).take(4096).any(|w| w == b"wmr report: "))
            .unwrap_or(false);
        if !ours {
            bail!(
                "--out {}: the file exists and is not a report written by wmr; pass --force to replace it",
                out.display()
            );
        }
    }
    let started = std::time::Instant::now();
    let made = wmr_report::build(&table, &options)?;
    baseline::write_atomically(&out, &made.html)?;
    for note in &made.notes {
        eprintln!("wmr: note: {note}");
    }
    println!(
        "wrote {} ({} kB, {} re-simulated runs, {:.1} s)",
        out.display(),
        made.html.len().div_ceil(1024),
        made.simulations,
        started.elapsed().as_secs_f64()
    );
    Ok(ExitCode::SUCCESS)
}

/// The scenario of `wmr run --from RESULTS --run-id ID | --index N`, with `--set`
/// applied on top.
pub fn scenario_from_results(args: &RunArgs) -> Result<Scenario> {
    let path = args.from.as_ref().expect("called with --from");
    let table = ResultsTable::open(path)?;
    let row = match (&args.run_id, args.index) {
        (Some(id), _) => replay::row_of_run_id(&table, id)?,
        (None, Some(n)) => replay::row_of_index(&table, n)?,
        (None, None) => bail!("--from {}: expected --run-id ID or --index N to choose the run", path.display()),
    };
    let origin = replay::origin_of(&table)?;
    let rebuilt = replay::scenario_of(&table, &origin, row)?;
    eprintln!(
        "wmr: run #{} ({}) of {}, rebuilt from the file in its manifest",
        table.index(row),
        table.run_id(row),
        table.display_name()
    );
    if args.set.is_empty() {
        return Ok(rebuilt);
    }
    let overrides = parse_overrides(&args.set)?;
    Ok(rebuilt.with(&overrides)?)
}

/// Runs `wmr step-check`.
pub fn step_check(args: StepCheckArgs) -> Result<ExitCode> {
    let threads = super::threads(args.threads, false)?;
    let out = match &args.out {
        Some(p) => p.clone(),
        None if args.results.is_dir() => args.results.join("step-check.csv"),
        None => args.results.with_extension("step-check.csv"),
    };
    let sensitive = step_check_of(&args.results, &args.check, threads, &out, false)?;
    Ok(if sensitive > 0 { ExitCode::from(1) } else { ExitCode::SUCCESS })
}

/// The integration-step check of the table at `results` into the CSV `out`, with its
/// summary printed (rows too unless `brief`); returns the number of sensitive runs.
pub fn step_check_of(
    results: &std::path::Path,
    flags: &StepCheckFlags,
    threads: usize,
    out: &std::path::Path,
    brief: bool,
) -> Result<usize> {
    if !(flags.rtol > 0.0 && flags.rtol.is_finite()) {
        bail!("--step-rtol {}: expected a finite number > 0", flags.rtol);
    }
    if out.extension().is_none_or(|e| e != "csv") {
        bail!("--out {}: expected a .csv file", out.display());
    }
    let table = ResultsTable::open(results)?;
    let options = StepCheckOptions { sample: flags.sample, rtol: flags.rtol };
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build()?;
    let checked = pool.install(|| step_check::check_step(&table, options))?;
    wmr_store::atomic::write_bytes(out, step_check::to_csv(&checked).as_bytes())?;
    let diverged = checked.iter().filter(|c| c.status == "diverged").count();
    let sensitive: Vec<&step_check::Checked> = checked.iter().filter(|c| c.sensitive).collect();
    let flipped = sensitive.iter().filter(|c| c.status != c.status_half_step.as_str()).count();
    let steps: Vec<f64> = checked.iter().map(|c| c.step).collect();
    let step = match steps.iter().copied().reduce(f64::max) {
        Some(hi) if steps.iter().all(|&h| h == hi) => format!("h/2 = {} s", format_number(hi / 2.0)),
        _ => "h/2".to_owned(),
    };
    println!(
        "{}: {diverged} diverged and {} completed runs again at {step} with the control period fixed (rtol {}): {} integration-sensitive ({flipped} changed status)",
        table.display_name(),
        checked.len() - diverged,
        flags.rtol,
        sensitive.len()
    );
    let metrics = step_check::by_metric(&checked);
    if !metrics.is_empty() {
        let stable: Vec<&str> =
            wmr_model::METRICS.iter().map(|m| m.name).filter(|n| !metrics.iter().any(|(m, _, _)| m == n)).collect();
        println!("\n{:<18} {:>6}  largest relative change", "metric", "runs");
        for (m, runs, largest) in &metrics {
            println!("{m:<18} {runs:>6}  {}", format_number(*largest));
        }
        println!("within rtol in every run: {}", if stable.is_empty() { "none".to_owned() } else { stable.join(", ") });
    }
    if !brief && !sensitive.is_empty() {
        println!(
            "\n{:>7}  {:<16}  {:<9}  {:<9}  {:>11}  {:>11}  largest change",
            "index", "run_id", "status", "at h/2", "diverged_at", "at h/2"
        );
        let at = |v: Option<f64>| v.map_or("—".to_owned(), format_number);
        for c in sensitive.iter().take(40) {
            let change = c.largest_change.map_or(String::new(), |(m, v)| format!("{m} {}", format_number(v)));
            println!(
                "{:>7}  {:<16}  {:<9}  {:<9}  {:>11}  {:>11}  {change}",
                c.index,
                c.run_id,
                c.status,
                c.status_half_step.as_str(),
                at(c.diverged_at.0),
                at(c.diverged_at.1)
            );
        }
        if sensitive.len() > 40 {
            println!("… and {} more", sensitive.len() - 40);
        }
    }
    println!("wrote {}", out.display());
    Ok(sensitive.len())
}
