//! The analysis commands on hand-made tables and on real sweeps: reading a table back,
//! `best`, and (through the binary) their output and errors.

mod support;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use support::{stderr, stdout};
use wmr_model::Metrics;
use wmr_runner::analysis::query::{BestQuery, Excluded, Filter, QueryError, best};
use wmr_runner::run::rows::{ParamColumn, ParamKind, ResultRow, write_table};
use wmr_scenario::simulation::{Divergence, Phase, RunRecord, Status};
use wmr_store::manifest::{Kind, Manifest, TableStatus};
use wmr_store::table::{Cell, Completeness, ResultsTable, TableError};

fn wmr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr")).args(args).output().expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    support::scratch("analysis", name)
}

/// One hand-made row: preset, trajectory, α, status and `ise_x_post` (the other
/// metrics follow from it).
struct Made {
    preset: &'static str,
    trajectory: &'static str,
    alpha: f64,
    status: Status,
    value: Option<f64>,
}

const fn made(preset: &'static str, trajectory: &'static str, alpha: f64, status: Status, value: Option<f64>) -> Made {
    Made { preset, trajectory, alpha, status, value }
}

fn metrics(v: f64) -> Metrics {
    Metrics { ise_x: 10.0 * v, ise_x_post: Some(v), recovery_time: None, pos_err_final: v.sqrt(), ..Metrics::default() }
}

/// Writes a results table of `rows` into `dir/runs.parquet` with a manifest whose spec
/// text is `spec`; `status` goes into the `wmr.status` metadata if given.
fn write_made(dir: &Path, spec: &str, rows: &[Made], runs: usize, status: Option<&str>) -> PathBuf {
    let columns = vec![ParamColumn {
        name: "surface_alpha".into(),
        param: wmr_scenario::params::ParamRef::parse("surface.alpha").unwrap(),
        kind: ParamKind::Float,
    }];
    let path = dir.join("runs.parquet");
    let rows_made: Vec<ResultRow> = rows
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let ok = r.status == Status::Ok;
            ResultRow {
                index: i as u64,
                run_id: format!("{:016x}", 0xabc0 + i),
                block: "main".into(),
                replicate: 0,
                design_role: None,
                design_sample: None,
                generation: None,
                evaluation: None,
                preset: r.preset.into(),
                trajectory: r.trajectory.into(),
                params: vec![wmr_runner::run::rows::Cell::Float(Some(r.alpha))],
                record: RunRecord {
                    status: r.status,
                    message: (!ok).then(|| "diverged at t = 1 s: position error".to_owned()),
                    end_time: if ok { 8.0 } else { 1.0 },
                    divergence: (!ok).then_some(Divergence { at: 1.0, phase: Phase::StartUp }),
                    metrics: if ok { r.value.map(metrics).or(Some(Metrics::default())) } else { None },
                    wall_time: 0.01,
                },
            }
        })
        .collect();
    let mut manifest = Manifest::begin(Kind::Sweep, "made", "", "sweeps/made.toml", spec, Vec::new(), runs as u64);
    manifest.rows = rows.len() as u64;
    for r in rows {
        manifest.status_counts.add(r.status.as_str(), 1);
    }
    manifest.status = if rows.len() < runs { TableStatus::Interrupted } else { TableStatus::Complete };
    manifest.parameter_columns = vec![("surface_alpha".into(), "surface.alpha".into())];
    let mut meta = HashMap::from([("wmr.manifest".to_owned(), manifest.to_json())]);
    if let Some(s) = status {
        meta.insert("wmr.status".to_owned(), s.to_owned());
    }
    write_table(&path, &columns, &rows_made, meta).unwrap();
    path
}

use Status::{Diverged, Failed, Ok as Done};

/// Ties (rows 1 and 2), a NaN (row 4), diverged and failed rows without values, and a
/// null post-fault value (row 7).
const ROWS: [Made; 10] = [
    made("ismc", "circle", 0.0, Done, Some(3.0)),
    made("fosmc-sta", "circle", 0.3, Done, Some(1.0)),
    made("fosmc-sta", "circle", 0.5, Done, Some(1.0)),
    made("fosmc-sta", "circle", 0.7, Done, Some(0.5)),
    made("fosmc-sta", "circle", 0.9, Done, Some(f64::NAN)),
    made("fosmc-sta", "circle", 0.95, Diverged, None),
    made("ismc", "eight", 0.0, Done, Some(2.0)),
    made("ismc", "eight", 0.0, Done, None),
    made("fosmc-sta", "eight", 0.5, Done, Some(0.25)),
    made("fosmc-sta", "eight", 0.95, Failed, None),
];

fn query(metric: &str, k: usize, group_by: &[&str], filters: &[&str]) -> BestQuery {
    BestQuery {
        metric: metric.into(),
        k,
        group_by: group_by.iter().map(|s| s.to_string()).collect(),
        filters: filters.iter().map(|f| f.parse::<Filter>().unwrap()).collect(),
    }
}

fn made_table(name: &str) -> (PathBuf, ResultsTable) {
    let dir = temp_dir(name);
    write_made(&dir, "name = \"made\"\n", &ROWS, ROWS.len(), None);
    let table = ResultsTable::open(&dir).unwrap();
    (dir, table)
}

#[test]
fn a_table_reads_back_with_types_and_manifest() {
    let (dir, table) = made_table("read");
    assert_eq!(table.len(), 10);
    assert_eq!(table.completeness, Completeness::Complete);
    assert_eq!(table.manifest.parameter_columns, [("surface_alpha".to_owned(), "surface.alpha".to_owned())]);
    assert_eq!(table.parameter_columns(), ["surface_alpha"]);
    assert_eq!(table.uint("index").unwrap()[9], Some(9));
    assert_eq!(table.text("preset").unwrap()[1].as_deref(), Some("fosmc-sta"));
    assert_eq!(table.status(5), "diverged");
    assert_eq!(table.float("ise_x_post").unwrap()[5], None);
    assert!(table.float("ise_x_post").unwrap()[4].unwrap().is_nan());
    assert_eq!(table.column("replicate").unwrap().cell(0), Cell::UInt(0));
    // The file itself opens too.
    assert_eq!(ResultsTable::open(&dir.join("runs.parquet")).unwrap().len(), 10);
}

#[test]
fn tables_that_are_not_results_are_refused() {
    let dir = temp_dir("notresults");
    let err = ResultsTable::open(&dir).unwrap_err();
    assert!(matches!(err, TableError::NoTable { .. }));
    assert_eq!(err.to_string(), format!("{}: no runs.parquet in this folder", dir.display()));
    assert!(matches!(ResultsTable::open(&dir.join("nope")), Err(TableError::NotFound { .. })));
    let junk = dir.join("junk.parquet");
    std::fs::write(&junk, "not parquet").unwrap();
    let err = ResultsTable::open(&junk).unwrap_err().to_string();
    assert!(err.starts_with(&format!("{}: not a Parquet file", junk.display())), "{err}");

    // A trace is Parquet, but not a results table.
    let trace = dir.join("trace.parquet");
    let out = wmr(&["run", "--set", "solver.duration=0.1", "--trace", trace.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = ResultsTable::open(&trace).unwrap_err().to_string();
    assert_eq!(
        err,
        format!(
            "{}: not a wmr results table (missing columns: index, run_id, block, preset, trajectory, status)",
            trace.display()
        )
    );
}

#[test]
fn interruption_comes_from_the_status_metadata() {
    let dir = temp_dir("interrupted");
    write_made(&dir, "x", &ROWS[..4], 10, Some("interrupted"));
    let table = ResultsTable::open(&dir).unwrap();
    assert_eq!(table.completeness, Completeness::Interrupted { rows: 4, runs: 10 });
    write_made(&dir, "x", &ROWS[..4], 4, Some("complete"));
    assert_eq!(ResultsTable::open(&dir).unwrap().completeness, Completeness::Complete);
    write_made(&dir, "x", &ROWS[..4], 4, None);
    assert_eq!(ResultsTable::open(&dir).unwrap().completeness, Completeness::Complete);
    write_made(&dir, "x", &ROWS[..4], 4, Some("half"));
    let err = ResultsTable::open(&dir).unwrap_err().to_string();
    assert!(err.ends_with("metadata `wmr.status` = \"half\": expected `complete` or `interrupted`"), "{err}");

    write_made(&dir, "x", &ROWS[..4], 10, Some("interrupted"));
    let out = wmr(&["best", dir.to_str().unwrap()]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains(&format!(
            "warning: {} is an interrupted sweep (4 of 10 runs); resume it before trusting its best values",
            dir.display()
        )),
        "{}",
        stderr(&out)
    );
}

#[test]
fn best_ranks_ties_by_index_and_never_ranks_nan_or_nulls() {
    let (_dir, table) = made_table("best");
    let result = best(&table, &query("ise_x_post", 10, &[], &[])).unwrap();
    assert_eq!(result.groups.len(), 1);
    let order: Vec<u64> = result.groups[0].rows.iter().map(|r| r.index).collect();
    assert_eq!(order, [8, 3, 1, 2, 6, 0], "ties (1, 2) by index; NaN (4) and null (7) never ranked");
    let ranks: Vec<usize> = result.groups[0].rows.iter().map(|r| r.rank).collect();
    assert_eq!(ranks, [1, 2, 3, 4, 5, 6]);
    assert_eq!(result.excluded, Excluded { diverged: 1, failed: 1, without_value: 2 });

    let top2 = best(&table, &query("ise_x_post", 2, &[], &[])).unwrap();
    assert_eq!(top2.groups[0].rows.iter().map(|r| r.index).collect::<Vec<_>>(), [8, 3]);
    assert_eq!(top2.groups[0].candidates, 6);
}

#[test]
fn best_groups_and_filters() {
    let (_dir, table) = made_table("group");
    let result = best(&table, &query("ise_x_post", 1, &["preset", "trajectory"], &[])).unwrap();
    let got: Vec<(Vec<Cell>, u64)> = result.groups.iter().map(|g| (g.key.clone(), g.rows[0].index)).collect();
    let key = |p: &str, t: &str| vec![Cell::Text(p.into()), Cell::Text(t.into())];
    assert_eq!(
        got,
        [
            (key("ismc", "circle"), 0),
            (key("fosmc-sta", "circle"), 3),
            (key("ismc", "eight"), 6),
            (key("fosmc-sta", "eight"), 8)
        ]
    );
    // Grouping by a swept parameter.
    let by_alpha = best(&table, &query("ise_x_post", 5, &["surface_alpha"], &[])).unwrap();
    let keys: Vec<Cell> = by_alpha.groups.iter().map(|g| g.key[0].clone()).collect();
    assert_eq!(keys, [Cell::Float(0.0), Cell::Float(0.3), Cell::Float(0.5), Cell::Float(0.7)]);
    assert_eq!(by_alpha.groups[2].rows.iter().map(|r| r.index).collect::<Vec<_>>(), [8, 2]);

    let filtered =
        best(&table, &query("ise_x_post", 10, &[], &["surface_alpha>=0.5", "trajectory=circle", "preset!=ismc"]))
            .unwrap();
    assert_eq!(filtered.groups[0].rows.iter().map(|r| r.index).collect::<Vec<_>>(), [3, 2]);
    assert_eq!(filtered.excluded, Excluded { diverged: 1, failed: 0, without_value: 1 });
    let lt = best(&table, &query("ise_x_post", 10, &[], &["surface_alpha<0.5", "surface_alpha<=0.3"])).unwrap();
    assert_eq!(lt.groups[0].rows.iter().map(|r| r.index).collect::<Vec<_>>(), [1, 6, 0]);
    let gt = best(&table, &query("ise_x_post", 10, &[], &["surface_alpha>0.5"])).unwrap();
    assert_eq!(gt.groups[0].rows.iter().map(|r| r.index).collect::<Vec<_>>(), [3]);

    // An explicit status filter replaces the default: diverged rows have no value.
    let diverged = best(&table, &query("ise_x_post", 10, &[], &["status=diverged"])).unwrap();
    assert!(diverged.groups.is_empty());
    assert_eq!(diverged.excluded, Excluded { diverged: 0, failed: 0, without_value: 1 });
    let any = best(&table, &query("ise_x", 10, &[], &["status!=failed"])).unwrap();
    assert_eq!(any.groups[0].rows.len(), 7, "ise_x exists for every ok row, NaN for row 4");
    assert_eq!(any.excluded.without_value, 2);
}

#[test]
fn best_refuses_unknown_names_and_mistyped_filters() {
    let (_dir, table) = made_table("errors");
    let err = best(&table, &query("ise_z", 1, &[], &[])).unwrap_err();
    assert!(matches!(err, QueryError::UnknownMetric { .. }));
    assert!(
        err.to_string().starts_with("unknown metric `ise_z`; did you mean `ise_x`? metrics: ise_x, iae_x, itae_x, "),
        "{err}"
    );
    let err = best(&table, &query("speed", 1, &[], &[])).unwrap_err().to_string();
    assert!(err.starts_with("unknown metric `speed`; metrics: ise_x, "), "no suggestion for a far name: {err}");
    let err = best(&table, &query("ise_x", 1, &[], &["alpha=0.5"])).unwrap_err().to_string();
    assert!(
        err.starts_with(
            "--where \"alpha=0.5\": unknown column `alpha`; did you mean `surface_alpha`? columns: index, run_id, block,"
        ),
        "{err}"
    );
    let err = best(&table, &query("ise_x", 1, &["trajectroy"], &[])).unwrap_err().to_string();
    assert!(err.starts_with("--group-by: unknown column `trajectroy`; did you mean `trajectory`? columns: "), "{err}");
    let err = best(&table, &query("ise_x", 1, &[], &["preset<ismc"])).unwrap_err().to_string();
    assert_eq!(err, "--where \"preset<ismc\": column `preset` holds text; expected = or !=");
    let err = best(&table, &query("ise_x", 1, &[], &["surface_alpha=high"])).unwrap_err().to_string();
    assert_eq!(
        err,
        "--where \"surface_alpha=high\": column `surface_alpha` holds numbers; expected a number after the operator"
    );
    assert_eq!(best(&table, &query("ise_x", 0, &[], &[])).unwrap_err(), QueryError::ZeroK);
}

#[test]
fn best_prints_text_json_and_csv() {
    let (dir, _table) = made_table("bestcli");
    let d = dir.to_str().unwrap();
    let out = wmr(&["best", d, "-k", "2", "--group-by", "trajectory"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    let lines: Vec<&str> = text.lines().collect();
    assert!(lines[0].contains("best 2 by ise_x_post (lower is better) per trajectory (2 groups), where status=ok"));
    let header: Vec<&str> = lines[2].split_whitespace().collect();
    assert_eq!(header, ["rank", "ise_x_post", "trajectory", "surface_alpha", "preset", "index", "run_id"]);
    let first: Vec<&str> = lines[3].split_whitespace().collect();
    assert_eq!(first, ["1", "0.5", "circle", "0.7", "fosmc-sta", "3", "000000000000abc3"]);
    assert_eq!(lines.len(), 3 + 4 + 2, "{text}");
    assert_eq!(*lines.last().unwrap(), "excluded: 1 diverged, 1 failed or timed out, 2 without a value");

    let out = wmr(&["best", d, "--format", "json", "--metric", "pos_err_final", "-k", "1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["direction"], "lower");
    assert_eq!(json["rows"][0]["index"], 7);
    assert_eq!(json["rows"][0]["pos_err_final"], 0.0);
    assert_eq!(json["excluded"]["without_value"], 1, "row 7 has pos_err_final = 0, only the NaN row lacks one");

    let out = wmr(&["best", d, "--format", "csv", "-k", "3", "--where", "preset=fosmc-sta"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        stdout(&out),
        "rank,ise_x_post,surface_alpha,preset,trajectory,index,run_id\n\
         1,0.25,0.5,fosmc-sta,eight,8,000000000000abc8\n\
         2,0.5,0.7,fosmc-sta,circle,3,000000000000abc3\n\
         3,1.0,0.3,fosmc-sta,circle,1,000000000000abc1\n"
    );

    let out = wmr(&["best", d, "--metric", "ise_z"]);
    assert_eq!(out.status.code(), Some(2));
    let message = format!(
        "wmr: unknown metric `ise_z`; did you mean `ise_x`? metrics: {}\n",
        wmr_model::METRICS.iter().map(|m| m.name).collect::<Vec<_>>().join(", ")
    );
    assert_eq!(stderr(&out), message, "one line, with the suggestion");
    assert!(stdout(&out).is_empty());
    let out = wmr(&["best", d, "--where", "surface_alpha~1"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--where \"surface_alpha~1\": expected COLUMN=VALUE"), "{}", stderr(&out));
}

/// Writes a table of `rows` (spec text `spec`) into a fresh folder `name`.
fn table_dir(name: &str, spec: &str, rows: &[Made]) -> PathBuf {
    let dir = temp_dir(name);
    write_made(&dir, spec, rows, rows.len(), None);
    dir
}

fn with_value(index: usize, value: Option<f64>, status: Status) -> Vec<Made> {
    let mut rows: Vec<Made> = ROWS.iter().map(|r| made(r.preset, r.trajectory, r.alpha, r.status, r.value)).collect();
    rows[index].value = value;
    rows[index].status = status;
    rows
}

#[test]
fn check_passes_on_its_own_update_and_fails_on_a_worse_result() {
    let base_dir = table_dir("check-base", "name = \"made\"\n", &ROWS);
    let file = base_dir.join("baseline.toml");
    let (b, f) = (base_dir.to_str().unwrap(), file.to_str().unwrap());
    let out = wmr(&["check", b, "--baseline", f, "--update"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let values = format!("4 groups by preset, trajectory, {} metric values", 4 * wmr_model::METRICS.len());
    assert!(stdout(&out).contains(&values), "{}", stdout(&out));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("key = { preset = \"fosmc-sta\", trajectory = \"circle\" }\nmax_diverged = 1\n"), "{text}");
    assert!(text.contains("ise_x_post = { best = 0.5, direction = \"lower\" }"), "{text}");
    assert!(text.contains("ise_y_post = { no_value = true, direction = \"lower\" }"), "{text}");

    let out = wmr(&["check", b, "--baseline", f]);
    assert_eq!(out.status.code(), Some(0), "{}{}", stdout(&out), stderr(&out));
    assert!(stdout(&out).ends_with("check passed: 0 regressions, 0 improvement(s)\n"), "{}", stdout(&out));

    // Row 3 holds the best ise_x_post of fosmc-sta on the circle: make it worse.
    let worse = table_dir("check-worse", "name = \"made\"\n", &with_value(3, Some(0.6), Done));
    let out = wmr(&["check", worse.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(1), "{}{}", stdout(&out), stderr(&out));
    let text = stdout(&out);
    let line = text.lines().find(|l| l.contains("ise_x_post")).unwrap_or_else(|| panic!("{text}"));
    let cells: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(
        cells,
        ["regression", "preset=fosmc-sta,", "trajectory=circle", "ise_x_post", "0.5", "0.6", "+20.000%", "5.00001e-7"]
    );
    assert!(text.ends_with("check failed: 3 regression(s), 0 improvement(s)\n"), "{text}");

    // Better beyond tolerance is an improvement, not a failure.
    let better = table_dir("check-better", "name = \"made\"\n", &with_value(3, Some(0.4), Done));
    let out = wmr(&["check", better.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    assert!(stdout(&out).contains("improvement  preset=fosmc-sta, trajectory=circle  ise_x_post"), "{}", stdout(&out));
    assert!(stdout(&out).contains("check passed: 0 regressions, 3 improvement(s) (--update records them)"));

    // Within tolerance: a change in the last digits passes.
    let close = table_dir("check-close", "name = \"made\"\n", &with_value(3, Some(0.5 * (1.0 + 1e-9)), Done));
    let out = wmr(&["check", close.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    assert!(stdout(&out).contains("0 improvement(s)"), "{}", stdout(&out));

    // Loosened tolerances in the file survive --update and let the worse result pass.
    let loose = text_replace(
        &file,
        "ise_x_post = { best = 0.5, direction = \"lower\" }",
        "ise_x_post = { best = 0.5, direction = \"lower\", rtol = 0.5 }",
    );
    std::fs::write(&file, loose).unwrap();
    let out = wmr(&["check", b, "--baseline", f, "--update"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("ise_x_post = { best = 0.5, direction = \"lower\", rtol = 0.5 }"), "{text}");
    let out = wmr(&["check", worse.to_str().unwrap(), "--baseline", f]);
    assert!(stdout(&out).ends_with("check failed: 2 regression(s), 0 improvement(s)\n"), "{}", stdout(&out));
}

fn text_replace(path: &Path, from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.contains(from), "{text}");
    text.replace(from, to)
}

#[test]
fn check_fails_on_missing_groups_more_divergence_and_refuses_another_spec() {
    let base_dir = table_dir("check2-base", "name = \"made\"\n", &ROWS);
    let file = base_dir.join("baseline.toml");
    let f = file.to_str().unwrap();
    assert!(wmr(&["check", base_dir.to_str().unwrap(), "--baseline", f, "--update"]).status.success());
    let before = std::fs::read_to_string(&file).unwrap();

    // Without the fosmc-sta runs on the eight: the group is missing and the count differs.
    let fewer: Vec<Made> = with_value(0, Some(3.0), Done).into_iter().take(8).collect();
    let dir = table_dir("check2-missing", "name = \"made\"\n", &fewer);
    let out = wmr(&["check", dir.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(1));
    let text = stdout(&out);
    let table_line: Vec<&str> = text.lines().find(|l| l.contains("(table)")).unwrap().split_whitespace().collect();
    assert_eq!(table_line, ["regression", "(table)", "runs", "10", "8"]);
    let group_line: Vec<&str> =
        text.lines().find(|l| l.contains("trajectory=eight  group")).unwrap().split_whitespace().collect();
    assert_eq!(group_line, ["regression", "preset=fosmc-sta,", "trajectory=eight", "group", "present", "missing"]);

    // One more diverged run in a group than the baseline allows.
    let dir = table_dir("check2-diverged", "name = \"made\"\n", &with_value(6, None, Diverged));
    let out = wmr(&["check", dir.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(1));
    let text = stdout(&out);
    let line: Vec<&str> = text.lines().find(|l| l.contains(" diverged ")).unwrap().split_whitespace().collect();
    assert_eq!(line, ["regression", "preset=ismc,", "trajectory=eight", "diverged", "≤", "0", "1"]);
    let line: Vec<&str> = text.lines().find(|l| l.contains(" ise_x_post ")).unwrap().split_whitespace().collect();
    assert_eq!(line, ["regression", "preset=ismc,", "trajectory=eight", "ise_x_post", "2", "no", "value"]);

    // Another spec is refused (exit 2, nothing written), unless allowed.
    let other = table_dir("check2-other", "name = \"other\"\n", &ROWS);
    let out = wmr(&["check", other.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.starts_with(&format!("wmr: {}: made from another sweep spec than {f} (spec sha256 ", other.display())),
        "{err}"
    );
    assert!(err.trim_end().ends_with("; pass --allow-other-spec to check anyway"), "{err}");
    assert!(stdout(&out).is_empty());
    let out = wmr(&["check", other.to_str().unwrap(), "--baseline", f, "--allow-other-spec"]);
    assert_eq!(out.status.code(), Some(0), "{}", stdout(&out));
    assert!(stdout(&out).contains("note: the results come from another sweep spec"), "{}", stdout(&out));

    // A baseline from an interrupted sweep is refused and the file left alone.
    let dir = temp_dir("check2-interrupted");
    write_made(&dir, "name = \"made\"\n", &ROWS[..4], 10, Some("interrupted"));
    let out = wmr(&["check", dir.to_str().unwrap(), "--baseline", f, "--update"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("an interrupted sweep (4 of 10 runs); resume it before making a baseline"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_to_string(&file).unwrap(), before);

    // A broken baseline names the key.
    std::fs::write(&file, before.replacen("rtol = 1e-6", "rtol = \"tight\"", 1)).unwrap();
    let out = wmr(&["check", base_dir.to_str().unwrap(), "--baseline", f]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out), format!("wmr: {f}: key `defaults.rtol`: expected a number\n"));
}

#[test]
fn compare_finds_a_planted_difference() {
    use wmr_runner::analysis::compare::{CompareError, Join, compare};
    let a_dir = table_dir("cmp-a", "name = \"made\"\n", &ROWS);
    // Row 3 changes by 1e-9 relative, row 8 by 10 %, row 0 diverges, and B has an extra run.
    let mut rows = with_value(3, Some(0.5 * (1.0 + 1e-9)), Done);
    rows[8].value = Some(0.275);
    rows[0].status = Diverged;
    rows.push(made("ismc", "circle", 0.0, Done, Some(1.0)));
    let b_dir = table_dir("cmp-b", "name = \"made\"\n", &rows);
    let (a, b) = (ResultsTable::open(&a_dir).unwrap(), ResultsTable::open(&b_dir).unwrap());
    let c = compare(&a, &b, Join::RunIdAndIndex, false).unwrap();
    assert_eq!(c.matched, 10);
    assert_eq!((c.only_a.len(), c.only_b.len()), (0, 1));
    assert_eq!(c.only_b[0].index, 10);
    assert_eq!(c.status_changes.len(), 1);
    assert_eq!(
        (c.status_changes[0].run.index, c.status_changes[0].a.as_str(), c.status_changes[0].b.as_str()),
        (0, "ok", "diverged")
    );
    assert_eq!(c.differing_runs, 2);
    let ise = c.metrics.iter().find(|m| m.metric == "ise_x_post").unwrap();
    assert_eq!(ise.differing, 2);
    assert_eq!(ise.at.as_ref().unwrap().index, 8);
    assert!((ise.max_rel - 0.025 / 0.275).abs() < 1e-12, "{}", ise.max_rel);
    assert_eq!(ise.values, Some((Some(0.25), Some(0.275))));
    let effort = c.metrics.iter().find(|m| m.metric == "effort").unwrap();
    assert_eq!((effort.differing, effort.max_rel), (0, 0.0));

    // Joined on the index alone, every run of A has a partner.
    assert_eq!(compare(&a, &b, Join::Index, false).unwrap().matched, 10);

    let out = wmr(&["compare", a_dir.to_str().unwrap(), b_dir.to_str().unwrap()]);
    // The tables differ: exit 1, as diff does.
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("joined on run_id and index: 10 runs in both, 0 only in A, 1 only in B"), "{text}");
    assert!(text.trim_end().ends_with("different (beyond rtol 0)"), "{text}");
    assert!(text.contains("status changed: 1\n  #0 000000000000abc0 (ismc, circle): ok -> diverged\n"), "{text}");
    assert!(text.contains("runs with a metric differing: 2 of 9"), "{text}");
    let line: Vec<&str> = text.lines().find(|l| l.starts_with("ise_x_post ")).unwrap().split_whitespace().collect();
    assert_eq!(
        line,
        ["ise_x_post", "9.091e-2", "2", "0.25", "0.275", "#8", "000000000000abc8", "(fosmc-sta,", "eight)"]
    );

    // Tables of different specs are refused unless allowed.
    let other = table_dir("cmp-other", "name = \"other\"\n", &ROWS);
    let o = ResultsTable::open(&other).unwrap();
    assert!(matches!(compare(&a, &o, Join::RunIdAndIndex, false), Err(CompareError::OtherSpec { .. })));
    let c = compare(&a, &o, Join::Index, true).unwrap();
    assert!(!c.same_spec && c.differing_runs == 0 && c.matched == 10);
    let out = wmr(&["compare", a_dir.to_str().unwrap(), other.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("come from different sweep specs (spec sha256 "), "{}", stderr(&out));
    let out = wmr(&["compare", a_dir.to_str().unwrap(), b_dir.to_str().unwrap(), "--format", "json"]);
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["only_b"][0]["index"], 10);
    assert_eq!(json["status_changes"][0]["b"], "diverged");
}

fn smoke_results(name: &str) -> PathBuf {
    let dir = temp_dir(name);
    let spec = concat!(env!("CARGO_MANIFEST_DIR"), "/../../sweeps/smoke.toml");
    let out = wmr(&["sweep", spec, "--out", dir.to_str().unwrap(), "--threads", "2", "--quiet"]);
    assert!(out.status.success(), "{}", stderr(&out));
    dir
}

/// Checks the report's table of runs against `table`: each row is the run of its
/// controller and reference whose ranks on the six errors sum to the least (recomputed
/// here by counting, pair by pair), and every value it shows is that run's own.
fn chosen_runs_are_real_runs(table: &ResultsTable, section: &str) {
    const ERRORS: [&str; 6] = ["ise_x", "iae_x", "itae_x", "ise_y", "iae_y", "itae_y"];
    const SHOWN: [&str; 11] = [
        "ise_x",
        "iae_x",
        "itae_x",
        "ise_y",
        "iae_y",
        "itae_y",
        "convergence_time",
        "effort",
        "tau_peak",
        "chatter_right",
        "chatter_left",
    ];
    let chosen_part = &section[..section.find("<details>").unwrap()];
    let mut rows_seen = 0;
    for row in chosen_part.split("<tr>").filter(|r| r.contains("class=\"run\">#")) {
        let index: usize = row.split("class=\"run\">#").nth(1).unwrap().split('<').next().unwrap().parse().unwrap();
        let i = (0..table.len()).find(|&i| table.index(i) == index as u64).unwrap();
        let (preset, trajectory) = (table.text_at("preset", i), table.text_at("trajectory", i));
        let group: Vec<usize> = (0..table.len())
            .filter(|&j| table.status(j) == "ok" && table.text_at("preset", j) == preset)
            .filter(|&j| table.text_at("trajectory", j) == trajectory)
            .collect();
        let value = |m: &str, j: usize| table.float(m).unwrap()[j].unwrap();
        let rank_sum = |j: usize| -> usize {
            ERRORS.iter().map(|m| 1 + group.iter().filter(|&&k| value(m, k) < value(m, j)).count()).sum()
        };
        let best = group.iter().copied().min_by_key(|&j| (rank_sum(j), j)).unwrap();
        assert_eq!(i, best, "{preset} on {trajectory}: the run with the least sum of ranks");
        let titles: Vec<f64> =
            row.split("title=\"").skip(1).map(|t| t.split('"').next().unwrap().parse().unwrap()).collect();
        assert_eq!(titles.len(), SHOWN.len(), "{row}");
        for (m, shown) in SHOWN.iter().zip(titles) {
            assert_eq!(shown, value(m, i), "{preset} on {trajectory}: {m} of run #{index}");
        }
        rows_seen += 1;
    }
    assert_eq!(rows_seen, 4 * 3, "every controller on every reference");
}

#[test]
fn report_of_the_smoke_sweep_has_every_section() {
    let dir = smoke_results("report");
    let html_path = dir.join("page.html");
    let out = wmr(&["report", dir.to_str().unwrap(), "--out", html_path.to_str().unwrap(), "--runs", "best,worst,#3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stdout(&out).starts_with(&format!("wrote {}", html_path.display())), "{}", stdout(&out));
    let html = std::fs::read_to_string(&html_path).unwrap();
    for (id, title) in wmr_report::SECTIONS {
        assert!(html.contains(&format!("<section id=\"{id}\">\n<h2>{}</h2>", title)), "section {id}");
    }
    // Every claim of the paper has a line, with a verdict per reference.
    let claims = &html[html.find("<table class=\"results claims\">").expect("the claims table")..];
    let claims = &claims[..claims.find("</table>").unwrap()];
    assert_eq!(claims.matches("<tr>").count(), 1 + 7, "a header and seven claims");
    for claim in ["faster initial convergence", "less chattering", "smaller steady-state error"] {
        assert!(claims.contains(claim), "{claim}");
    }
    let verdicts = claims.matches("class=\"holds\"").count()
        + claims.matches("class=\"fails\"").count()
        + claims.matches("class=\"partly\"").count()
        + claims.matches("<td>no value</td>").count();
    assert_eq!(verdicts, 7 * 3, "a verdict per claim and reference");
    // The world is stated: the smoke sweep's robot has no torque limit.
    assert!(html.contains("The world of these runs: <strong>unlimited torque</strong> (the largest peak"), "world");
    // Self-contained: no scripts, no external resources.
    for banned in ["<script", "src=\"http", "href=\"http", "@import", "url(http"] {
        assert!(!html.contains(banned), "{banned}");
    }
    // The paper tables: every controller on every reference, the best of each column marked.
    for label in ["ISMC", "ISMC+ERA", "ISMC+STA", "FOSMC+STA"] {
        assert!(html.contains(&format!("</span>{label}</td>")), "{label}");
    }
    let paper = &html[html.find("id=\"paper-table\"").unwrap()..html.find("id=\"paper-table-post\"").unwrap()];
    assert_eq!(paper.matches("<table class=\"results chosen\">").count(), 3, "one table of runs per reference");
    chosen_runs_are_real_runs(&ResultsTable::open(&dir).unwrap(), paper);
    let optima = &paper[paper.find("<details><summary>Each column's own best").expect("the optima table")..];
    assert_eq!(optima.matches("<table class=\"results optima\">").count(), 3);
    assert!(paper.matches("<svg").count() >= 6, "error against chattering and peak torque per reference");
    // Parameter plots with units on the axes, heatmaps, re-simulated runs.
    let params = &html[html.find("id=\"parameters\"").unwrap()..html.find("id=\"heatmaps\"").unwrap()];
    assert!(params.contains("λ_v (1/s^(1−α)) — surface_lambda_v"), "axis label in symbols with unit");
    assert!(
        params.contains(
            "dashed: the median of ISMC, ISMC+ERA, ISMC+STA, for which the table does not vary surface_alpha"
        )
    );
    assert!(params.matches("<svg").count() >= 9, "{}", params.matches("<svg").count());
    let maps = &html[html.find("id=\"heatmaps\"").unwrap()..html.find("id=\"fault-response\"").unwrap()];
    assert!(maps.contains("<pattern id=\"hatch-0\""), "diverged cells have a pattern");
    assert!(maps.contains("every run of the cell diverged"), "legend of the diverged region");
    // One heatmap per controller and reference: every title names its reference.
    let titled = maps.matches("— ise_x, ").count();
    let per_reference: usize =
        ["circle", "eight", "lemniscate"].iter().map(|t| maps.matches(&format!("— ise_x, {t}<")).count()).sum();
    assert!(titled > 0 && per_reference == titled, "{titled} heatmaps, {per_reference} with a reference");
    assert!(!maps.contains("e-17<"), "rounded ticks");
    let fault = &html[html.find("id=\"fault-response\"").unwrap()..html.find("id=\"runs\"").unwrap()];
    assert_eq!(fault.matches("<svg").count(), 6, "error and torque on each of three references");
    let runs = &html[html.find("id=\"runs\"").unwrap()..];
    assert_eq!(runs.matches("<h3 id=\"run-").count(), 3);
    assert!(runs.contains("<h3 id=\"run-3\">"));
    assert_eq!(runs.matches("<svg").count(), 3 * 6, "six figures per run");
    for caption in ["XY path against the reference", "wheel torques", "fault φ_v (solid) and its estimate"] {
        assert!(runs.contains(caption), "{caption}");
    }
    assert!(!html.contains("cannot re-simulate"), "every run rebuilds with the same run id");

    // Bad choices are refused and nothing is written.
    let bad = dir.join("bad.html");
    let out = wmr(&["report", dir.to_str().unwrap(), "--out", bad.to_str().unwrap(), "--runs", "nonesuch"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--runs `nonesuch`: expected best, worst, a run id or #INDEX"), "{}", stderr(&out));
    let out = wmr(&["report", dir.to_str().unwrap(), "--out", bad.to_str().unwrap(), "--metric", "ise_z"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).starts_with("wmr: --metric: unknown metric `ise_z`"), "{}", stderr(&out));
    assert!(!bad.exists());
}

#[test]
fn run_from_a_table_reproduces_the_row_and_refuses_another_scenario() {
    let dir = smoke_results("runfrom");
    let table = ResultsTable::open(&dir).unwrap();
    let d = dir.to_str().unwrap();
    for (args, row) in [(vec!["--index", "25"], 25), (vec!["--run-id", table.run_id(40)], 40)] {
        let mut cmd = vec!["run", "--from", d, "--json"];
        cmd.extend(args);
        let out = wmr(&cmd);
        assert!(out.status.success(), "{}", stderr(&out));
        assert!(stderr(&out).contains(&format!("wmr: run #{row} ({})", table.run_id(row))), "{}", stderr(&out));
        let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
        assert_eq!(json["run_id"], table.run_id(row));
        // The same simulation; JSON text parsed back may differ in the last bit.
        for m in wmr_model::METRICS {
            let (got, want) = (json[m.name].as_f64(), table.float(m.name).unwrap()[row]);
            assert_eq!(got.is_some(), want.is_some(), "{} of row {row}", m.name);
            if let (Some(g), Some(w)) = (got, want) {
                assert!((g - w).abs() <= 1e-15 * w.abs(), "{} of row {row}: {g} vs {w}", m.name);
            }
        }
    }
    // --set applies on top of the rebuilt scenario.
    let out = wmr(&["run", "--from", d, "--index", "25", "--set", "solver.duration=2", "--json"]);
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["end_time"], 2.0);
    assert_ne!(json["run_id"], table.run_id(25));

    let out = wmr(&["run", "--from", d, "--index", "480"]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out), format!("wmr: {d}: no run with index 480 (the table has 48 rows)\n"));
    let out = wmr(&["run", "--from", d, "--run-id", "feedfacefeedface"]);
    assert_eq!(stderr(&out), format!("wmr: {d}: no run with id `feedfacefeedface`\n"));
    let out = wmr(&["run", "--from", d]);
    assert_eq!(stderr(&out), format!("wmr: --from {d}: expected --run-id ID or --index N to choose the run\n"));

    // A table whose run ids do not match what this build makes of its spec is refused.
    let made_dir = temp_dir("runfrom-made");
    let spec =
        "name = \"made\"\n[base]\nsolver.duration = 0.5\n[grid]\n\"surface.alpha\" = { linspace = [0.1, 0.9, 10] }\n";
    write_made(&made_dir, spec, &ROWS, ROWS.len(), None);
    let out = wmr(&["run", "--from", made_dir.to_str().unwrap(), "--index", "2"]);
    assert_eq!(out.status.code(), Some(2));
    let err = stderr(&out);
    assert!(
        err.starts_with(&format!(
            "wmr: {}: run 2 was `000000000000abc2` when the table was made but rebuilds as `",
            made_dir.display()
        )),
        "{err}"
    );
    assert!(err.trim_end().ends_with("the scenarios differ, so it cannot be reproduced"), "{err}");
}

#[test]
fn monte_carlo_summaries_are_the_replicates_means_and_intervals() {
    // Two controllers under measurement noise, 12 noise seeds each.
    let dir = temp_dir("monte-carlo");
    let spec = dir.join("mc.toml");
    std::fs::write(
        &spec,
        r#"name = "mc"
[base]
solver.duration = 3.0
fault.onset = 1.0
noise.velocity = [0.02, 0.05]
[grid]
preset = ["ismc-sta", "fosmc-sta"]
"noise.seed" = { linspace = [0, 11, 12] }
"#,
    )
    .unwrap();
    let out = dir.join("out");
    let o = wmr(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = wmr(&["best", out.to_str().unwrap(), "--over", "noise_seed", "--metric", "iae_x_post", "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: Value = serde_json::from_slice(&o.stdout).unwrap();
    let configurations = json["configurations"].as_array().unwrap();
    assert_eq!(configurations.len(), 2, "{json}");

    // The same from the rows: mean, Student's t interval (t(0.975, 11) = 2.200985160082949)
    // and Wilson's interval (z = 1.959963984540054) of the share completed.
    let table = ResultsTable::open(&out).unwrap();
    let iae = table.float("iae_x_post").unwrap();
    let mut means = Vec::new();
    for preset in ["ismc-sta", "fosmc-sta"] {
        let rows: Vec<usize> = (0..table.len()).filter(|&i| table.text_at("preset", i) == preset).collect();
        assert_eq!(rows.len(), 12);
        let v: Vec<f64> = rows.iter().filter(|&&i| table.status(i) == "ok").map(|&i| iae[i].unwrap()).collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!(sd > 0.0, "{preset}: the seeds give different runs");
        let t = if v.len() == 12 { 2.200985160082949 } else { panic!("{preset}: {} of 12 completed", v.len()) };
        let half = t * sd / n.sqrt();
        let c = configurations.iter().find(|c| c["preset"] == preset).unwrap();
        let close = |a: &Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 1e-9 * b.abs();
        assert!(close(&c["mean"], mean), "{c}");
        assert!(close(&c["std_dev"], sd), "{c}");
        assert!(close(&c["mean_low"], mean - half) && close(&c["mean_high"], mean + half), "{c}");
        assert_eq!(c["runs"], 12);
        assert_eq!(c["completed"], 12);
        // 12 of 12: Wilson's lower end is n / (n + z²).
        let z2 = 1.959963984540054f64.powi(2);
        assert!(close(&c["completed_low"], 12.0 / (12.0 + z2)), "{c}");
        assert_eq!(c["completed_high"], 1.0);
        means.push((preset, mean));
    }
    // Ranked by the mean.
    means.sort_by(|a, b| a.1.total_cmp(&b.1));
    assert_eq!(configurations[0]["preset"], means[0].0);
    assert_eq!(configurations[0]["rank"], 1);

    // The text form names the intervals; a column both pooled and grouped is refused.
    let o = wmr(&["best", out.to_str().unwrap(), "--over", "noise_seed", "--metric", "iae_x_post"]);
    let text = stdout(&o);
    assert!(text.contains("95% intervals (Student's t for the mean of the completed runs, Wilson"), "{text}");
    let o = wmr(&["best", out.to_str().unwrap(), "--over", "noise_seed", "--group-by", "noise_seed"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("`noise_seed` is both pooled over (--over) and grouped by (--group-by)"),
        "{}",
        stderr(&o)
    );
    for (over, expected) in [("noise_seed,noise_seed", "`noise_seed` is named twice"), ("iae_x", "`iae_x` is a metric")]
    {
        let o = wmr(&["best", out.to_str().unwrap(), "--over", over]);
        assert_eq!(o.status.code(), Some(2), "{over}");
        assert!(stderr(&o).contains(expected), "{over}: {}", stderr(&o));
    }
    let o = wmr(&["pareto", out.to_str().unwrap(), "--metrics", "iae_x,iae_x"]);
    assert_eq!(o.status.code(), Some(2));
    let o = wmr(&["best", out.to_str().unwrap(), "--over", "nope"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--over: unknown column `nope`"), "{}", stderr(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn answers_that_cannot_fail_or_mislead_are_refused() {
    let dir = temp_dir("refusals");
    let spec = dir.join("s.toml");
    std::fs::write(
        &spec,
        "name = \"s\"\n[base]\nsolver.duration = 1.0\nfault.onset = 0.3\n[grid]\npreset = [\"ismc\", \"fosmc-sta\"]\ntrajectory = [\"circle\", \"eight\"]\n",
    )
    .unwrap();
    let sweep = |out: &Path, extra: &[&str]| {
        let mut a = vec!["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--force"];
        a.extend_from_slice(extra);
        let o = wmr(&a);
        assert!(o.status.code().is_some_and(|c| c <= 1), "{}", stderr(&o));
    };
    let a = dir.join("a");
    let b = dir.join("b");
    sweep(&a, &[]);
    sweep(&b, &["--set", "kinematic.k1=1.5"]);
    let (a_s, b_s) = (a.to_str().unwrap(), b.to_str().unwrap());

    // compare exits as diff does: 0 the same, 1 different; csv is one line per metric.
    assert_eq!(wmr(&["compare", a_s, a_s]).status.code(), Some(0));
    let o = wmr(&["compare", a_s, b_s, "--allow-other-spec", "--join", "index"]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    assert!(stdout(&o).contains("different (beyond rtol 0)"), "{}", stdout(&o));
    let o = wmr(&["compare", a_s, a_s, "--rtol", "-1"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let o = wmr(&["compare", a_s, a_s, "--format", "csv"]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(stdout(&o).lines().count(), 1 + wmr_model::METRICS.len(), "{}", stdout(&o));

    // report --out never replaces a file that is not a report of ours.
    let table = a.join("runs.parquet");
    let before = std::fs::read(&table).unwrap();
    let o = wmr(&["report", a_s, "--out", table.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("is not a report written by wmr; pass --force"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&table).unwrap(), before);
    let page = dir.join("page.html");
    assert!(wmr(&["report", a_s, "--out", page.to_str().unwrap()]).status.success());
    assert!(wmr(&["report", a_s, "--out", page.to_str().unwrap()]).status.success(), "its own report is replaced");

    // Filters: nan compares with nothing, `==` reads as `=`, a value no row has is named.
    let o = wmr(&["best", a_s, "--where", "kinematic_k1<nan"]);
    assert_eq!(o.status.code(), Some(2));
    let o = wmr(&["best", a_s, "--where", "preset==ismc", "--format", "json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(rows["rows"].as_array().unwrap().iter().all(|r| r["preset"] == "ismc"));
    assert!(!rows["rows"].as_array().unwrap().is_empty());
    let o = wmr(&["best", a_s, "--where", "preset=FOSMC+STA"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("its values: fosmc-sta, ismc"), "{}", stderr(&o));
    assert!(wmr(&["best", a_s, "--where", "status=timeout"]).status.success(), "a known status none has");

    // Baselines: a best of nan or ±inf, or the wrong direction, could never fail.
    let baseline = dir.join("b.toml");
    assert!(wmr(&["check", a_s, "--update", "--baseline", baseline.to_str().unwrap()]).status.success());
    let text = std::fs::read_to_string(&baseline).unwrap();
    let first = text.lines().find(|l| l.starts_with("ise_x = { best = ")).unwrap().to_owned();
    let value = first.split("best = ").nth(1).unwrap().split(',').next().unwrap().to_owned();
    for (bad, expected) in [
        (first.replace(&value, "nan"), "expected a finite number"),
        (first.replace(&value, "inf"), "expected a finite number"),
        (first.replace("\"lower\"", "\"higher\""), "expected \"lower\" (ise_x is lower-is-better)"),
    ] {
        let path = dir.join("bad.toml");
        std::fs::write(&path, text.replacen(&first, &bad, 1)).unwrap();
        let o = wmr(&["check", a_s, "--baseline", path.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(stderr(&o).contains(expected), "{bad}: {}", stderr(&o));
    }
    // A group key of empty cells cannot be written back: refused, nothing written.
    let role = dir.join("role.toml");
    let o = wmr(&["check", a_s, "--update", "--baseline", role.to_str().unwrap(), "--group-by", "design_role"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--group-by design_role: 4 of 4 rows have no value there"), "{}", stderr(&o));
    assert!(!role.exists());

    // Timed-out runs count as failed in check and in best's footer.
    let t = dir.join("t");
    sweep(&t, &["--max-steps", "10"]);
    let o = wmr(&["check", t.to_str().unwrap(), "--baseline", baseline.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stdout(&o));
    let o = wmr(&["best", t.to_str().unwrap(), "--where", "status=timeout", "--metric", "ise_x"]);
    assert!(o.status.success());
    let o = wmr(&["best", t.to_str().unwrap()]);
    assert!(stdout(&o).contains("4 failed or timed out"), "{}", stdout(&o));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn step_check_reruns_at_half_the_step_with_the_control_period_fixed() {
    let dir = smoke_results("step-check");
    let d = dir.to_str().unwrap();
    let table = ResultsTable::open(&dir).unwrap();
    let ok = (0..table.len()).filter(|&i| table.status(i) == "ok").count();
    let diverged = (0..table.len()).filter(|&i| table.status(i) == "diverged").count();
    let out = wmr(&["step-check", d, "--step-sample", "5", "--threads", "2"]);
    let text = stdout(&out);
    assert!(text.contains(&format!("{diverged} diverged and 5 completed runs again at h/2 = 5e-4 s")), "{text}");
    let csv = std::fs::read_to_string(dir.join("step-check.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + diverged + 5.min(ok));
    let sensitive = lines[1..].iter().filter(|l| l.ends_with(",true")).count();
    assert_eq!(out.status.code(), Some(if sensitive > 0 { 1 } else { 0 }), "exit 1 exactly when a run is sensitive");
    // Each reported change is what `wmr run` gives for the row at h/2 with h_c = h.
    for line in &lines[1..] {
        let f: Vec<&str> = line.split(',').collect();
        if f[3] != "ok" || f[7].is_empty() {
            continue;
        }
        let row = replay_row(&table, f[0].parse().unwrap());
        let run = wmr(&[
            "run",
            "--from",
            d,
            "--index",
            f[0],
            "--set",
            "solver.step=0.0005",
            "--set",
            "control.period=0.001",
            "--json",
        ]);
        let json: Value = serde_json::from_str(&stdout(&run)).unwrap();
        let (a, b) = (table.float(f[7]).unwrap()[row].unwrap(), json[f[7]].as_f64().unwrap());
        let change = (a - b).abs() / a.abs().max(b.abs());
        let reported: f64 = f[8].parse().unwrap();
        assert!((change - reported).abs() <= 1e-12 * reported.max(1e-300) + 1e-15, "{line}: {change}");
        assert_eq!(f[9] == "true", reported > 1e-3 || f[3] != f[4], "{line}");
    }
    // Bad input is refused before anything is written.
    let bad = wmr(&["step-check", d, "--step-rtol", "0"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(stderr(&bad).contains("--step-rtol 0: expected a finite number > 0"), "{}", stderr(&bad));
}

fn replay_row(table: &ResultsTable, index: u64) -> usize {
    (0..table.len()).find(|&i| table.index(i) == index).unwrap()
}
