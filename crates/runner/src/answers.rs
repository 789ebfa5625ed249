//! The binary's glue for `sensitivity`: reads a results table through the library and
//! prints the indices as a table or JSON.

use std::fmt::Write as _;
use std::process::ExitCode;

use anyhow::Result;
use serde_json::{Value, json};
use wmr_runner::sensitivity::{self, FactorValues, OnMissing, SensitivityQuery, SensitivityResult};
use wmr_runner::table::ResultsTable;

use crate::cli::{OnMissingArg, SensitivityArgs, SensitivityFormat};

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
