//! `wmr sensitivity` end to end: sweeps with Saltelli and Morris designs run through the
//! binary, the indices read back as JSON and checked against the library's estimators
//! on the table's own rows, the rules for diverged runs, and the shipped sensitivity sweeps
//! against the sizes the docs give.

mod support;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;
use wmr_runner::analysis::sensitivity::sobol_indices;
use wmr_scenario::sweep::sensitivity_design::Method;
use wmr_scenario::sweep::{BlockKind, DEFAULT_MAX_RUNS, Sweep};
use wmr_store::table::{ResultsTable, format_number};

fn wmr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr")).args(args).output().expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    support::scratch("answers", name)
}

fn sweep(dir: &Path, text: &str) -> PathBuf {
    let spec = dir.join("spec.toml");
    std::fs::write(&spec, text).unwrap();
    let out = dir.join("out");
    let o = wmr(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet", "--threads", "2"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

const SALTELLI: &str = r#"name = "sens"
[base]
preset = "fosmc-sta"
solver.duration = 1.0
fault.onset = 0.3
[sensitivity]
method = "saltelli"
samples = 8
seed = 4
[sensitivity.axes]
"surface.alpha" = { uniform = [0.2, 0.7] }
"fault.loss" = { uniform = [0.2, 0.8] }
BOUND
"#;

#[test]
fn saltelli_indices_are_the_estimators_on_the_tables_rows() {
    let dir = temp_dir("saltelli");
    let out = sweep(&dir, &SALTELLI.replace("BOUND", ""));
    let o =
        wmr(&["sensitivity", out.to_str().unwrap(), "--format", "json", "--metric", "iae_x_post", "--bootstrap", "50"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: Value = serde_json::from_slice(&o.stdout).unwrap();
    let group = &json["groups"][0];
    assert_eq!((group["method"].as_str(), group["samples"].as_u64()), (Some("saltelli"), Some(8)));
    let table = ResultsTable::open(&out).unwrap();
    assert_eq!(table.len(), 8 * 4);
    let roles: Vec<&str> = (0..4).map(|i| table.text_at("design_role", i)).collect();
    assert_eq!(roles, ["A", "AB1", "AB2", "B"]);
    let y: Vec<f64> = table.float("iae_x_post").unwrap().iter().map(|v| v.unwrap()).collect();
    let expected = sobol_indices(&y, 2, false);
    for (k, name) in ["surface.alpha", "fault.loss"].iter().enumerate() {
        let f = &group["factors"][k];
        assert_eq!(f["name"].as_str(), Some(*name));
        // JSON keeps every digit; serde_json's parser may round the last one.
        assert!((f["S1"].as_f64().unwrap() - expected.s1[k]).abs() < 1e-12);
        assert!((f["ST"].as_f64().unwrap() - expected.st[k]).abs() < 1e-12);
        assert!(f["S1_conf"].as_f64().unwrap() > 0.0);
    }
    let text = wmr(&["sensitivity", out.to_str().unwrap(), "--metric", "iae_x_post", "--bootstrap", "50"]);
    let text = String::from_utf8_lossy(&text.stdout).into_owned();
    assert!(text.contains("every design row has a value") && text.contains("surface.alpha"), "{text}");
    // An index of at least 0.05 with a wider interval is flagged, with the N it would need.
    let mut ratio: f64 = 0.0;
    for (k, name) in ["surface.alpha", "fault.loss"].iter().enumerate() {
        let f = &group["factors"][k];
        let line = text.lines().find(|l| l.starts_with(name)).unwrap();
        let wide = |i: &str| {
            let (v, c) = (f[i].as_f64().unwrap().abs(), f[format!("{i}_conf")].as_f64().unwrap());
            (v >= 0.05 && c > v).then(|| c / v)
        };
        for i in ["S1", "ST"] {
            assert_eq!(
                wide(i).is_some(),
                line.contains(&format!("{i} interval wider")) || line.contains("intervals wider")
            );
            ratio = ratio.max(wide(i).unwrap_or(0.0));
        }
    }
    if ratio > 0.0 {
        let needed = ((8.0 * ratio * ratio).ceil() as usize).next_power_of_two();
        assert!(text.contains(&format!("about N = {needed} base samples")), "{text}");
    } else {
        assert!(!text.contains("warning: an interval"), "{text}");
    }
    // Not a metric, no design: one-line errors, exit 2.
    let bad = wmr(&["sensitivity", out.to_str().unwrap(), "--metric", "ise"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).starts_with("wmr: --metric ise: not a metric"));
}

#[test]
fn the_report_shows_the_indices_of_a_sensitivity_design_only() {
    let dir = temp_dir("report");
    let out = sweep(&dir, &SALTELLI.replace("BOUND", ""));
    let page = dir.join("report.html");
    let o = wmr(&["report", out.to_str().unwrap(), "--out", page.to_str().unwrap(), "--runs", "best"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<section id=\"sensitivity\">") && html.contains("<a href=\"#sensitivity\">"));
    let section = &html[html.find("<section id=\"sensitivity\">").unwrap()..];
    let section = &section[..section.find("</section>").unwrap()];
    assert!(
        section.contains("surface.alpha") && section.contains("fault.loss") && section.contains("<svg"),
        "{section}"
    );
    // A table without a design has no such section.
    let grid = sweep(
        &temp_dir("report-grid"),
        "name = \"g\"\n[base]\nsolver.duration = 0.5\n[grid]\npreset = [\"ismc\", \"ismc-sta\"]\n",
    );
    let page = dir.join("grid.html");
    assert!(wmr(&["report", grid.to_str().unwrap(), "--out", page.to_str().unwrap()]).status.success());
    assert!(!std::fs::read_to_string(&page).unwrap().contains("id=\"sensitivity\""));
}

#[test]
fn diverged_rows_are_refused_unless_a_rule_is_chosen() {
    let dir = temp_dir("missing");
    // A divergence bound below the initial error makes some runs diverge at once.
    let out = sweep(&dir, &SALTELLI.replace("BOUND", "\"solver.divergence_bound\" = { uniform = [0.2, 5.0] }"));
    let table = ResultsTable::open(&out).unwrap();
    let diverged = (0..table.len()).filter(|&i| table.status(i) == "diverged").count();
    assert!(diverged > 0 && diverged < table.len(), "{diverged} of {}", table.len());
    let path = out.to_str().unwrap();
    let refused = wmr(&["sensitivity", path]);
    assert_eq!(refused.status.code(), Some(2));
    let message = String::from_utf8_lossy(&refused.stderr).into_owned();
    assert_eq!(
        message.trim_end(),
        format!(
            "wmr: block `main`: {diverged} design row(s) have no ise_x_post ({diverged} diverged); choose --on-missing drop-sample or worst"
        )
    );
    let worst = wmr(&["sensitivity", path, "--on-missing", "worst", "--format", "json"]);
    assert!(worst.status.success());
    let json: Value = serde_json::from_slice(&worst.stdout).unwrap();
    assert_eq!(json["on_missing"], "worst");
    assert_eq!(json["groups"][0]["missing"]["diverged"].as_u64(), Some(diverged as u64));
    assert_eq!(json["groups"][0]["used"].as_u64(), Some(8));
    let dropped = wmr(&["sensitivity", path, "--on-missing", "drop-sample"]);
    let text = String::from_utf8_lossy(&dropped.stdout).into_owned();
    if dropped.status.success() {
        assert!(text.contains("rule drop-sample") && text.contains("of 8 samples used"), "{text}");
    } else {
        assert!(String::from_utf8_lossy(&dropped.stderr).contains("after drop-sample"));
    }
}

#[test]
fn morris_measures_are_salibs_on_the_tables_rows() {
    let dir = temp_dir("morris");
    let text = r#"name = "mo"
[base]
preset = "fosmc-sta"
solver.duration = 1.0
fault.onset = 0.3
[sensitivity]
method = "morris"
trajectories = 12
levels = 4
seed = 2
[sensitivity.axes]
"surface.alpha" = { uniform = [0.2, 0.7] }
"surface.lambda" = { log-uniform = [2, 10] }
"fault.loss" = { uniform = [0.2, 0.8] }
"#;
    let out = sweep(&dir, text);
    let o = wmr(&["sensitivity", out.to_str().unwrap(), "--format", "json", "--metric", "iae_x_post"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let json: Value = serde_json::from_slice(&o.stdout).unwrap();
    let group = &json["groups"][0];
    assert_eq!((group["method"].as_str(), group["samples"].as_u64()), (Some("morris"), Some(12)));
    // The elementary effects as SALib's morris.analyze takes them from X and Y: the
    // trajectories are consecutive runs of d + 1 rows, the factor a step moves is the
    // parameter column that changes, and EE = (f at the higher value − f at the lower) / Δ
    // with Δ = p / (2 (p − 1)) of the unit interval, whatever the factor's units.
    let table = ResultsTable::open(&out).unwrap();
    let (r, d) = (12, 3);
    assert_eq!(table.len(), r * (d + 1));
    let columns = ["surface_alpha", "surface_lambda_v", "fault_loss_right"];
    let x: Vec<&[Option<f64>]> = columns.iter().map(|c| table.float(c).unwrap()).collect();
    let y = table.float("iae_x_post").unwrap();
    let delta = 4.0 / (2.0 * 3.0);
    let mut ee = vec![Vec::new(); d];
    for t in 0..r {
        assert_eq!(table.text_at("design_role", t * (d + 1)), "step0");
        for k in 1..=d {
            let (prev, next) = (t * (d + 1) + k - 1, t * (d + 1) + k);
            assert_eq!(table.text_at("design_role", next), format!("step{k}"));
            assert_eq!(table.uint("design_sample").unwrap()[next], Some(t as u64));
            let moved: Vec<usize> = (0..d).filter(|&f| x[f][next] != x[f][prev]).collect();
            assert_eq!(moved.len(), 1, "trajectory {t}, step {k}");
            let f = moved[0];
            let (high, low) = if x[f][next] > x[f][prev] { (next, prev) } else { (prev, next) };
            ee[f].push((y[high].unwrap() - y[low].unwrap()) / delta);
        }
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    for (k, name) in ["surface.alpha", "surface.lambda", "fault.loss"].iter().enumerate() {
        let f = &group["factors"][k];
        assert_eq!(f["name"].as_str(), Some(*name));
        assert_eq!(ee[k].len(), r, "{name} moves once per trajectory");
        let mu = mean(&ee[k]);
        let mu_star = mean(&ee[k].iter().map(|e| e.abs()).collect::<Vec<_>>());
        let sigma = (ee[k].iter().map(|e| (e - mu).powi(2)).sum::<f64>() / (r - 1) as f64).sqrt();
        for (key, expected) in [("mu", mu), ("mu_star", mu_star), ("sigma", sigma)] {
            let got = f[key].as_f64().unwrap();
            assert!(
                (got - expected).abs() <= 1e-12 * expected.abs().max(1e-3),
                "{name} {key}: {got} against {expected}"
            );
        }
        assert!(f["mu_star_conf"].as_f64().unwrap() > 0.0, "{f}");
    }
    // The loss of effectiveness raises the post-fault error wherever it moves.
    assert!(group["factors"][2]["mu"].as_f64().unwrap() > 0.0);
}

#[test]
fn the_shipped_sensitivity_sweeps_have_the_documented_designs_and_sizes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let spec_doc = std::fs::read_to_string(root.join("docs/sweep-spec.md")).unwrap();
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    for (file, method, size) in
        [("sensitivity.toml", Method::Saltelli, "N = 1024"), ("screening.toml", Method::Morris, "r = 200")]
    {
        let sweep = Sweep::load(&root.join("sweeps").join(file), DEFAULT_MAX_RUNS).unwrap();
        let [block] = &sweep.blocks[..] else { panic!("{file}: one block") };
        let BlockKind::Sensitivity(s) = &block.kind else { panic!("{file}: a sensitivity design") };
        assert_eq!(s.design.method, method, "{file}");
        let runs = sweep.len();
        assert_eq!(runs, s.design.len(), "{file}: no grid axes");
        let row = format!("| `sweeps/{file}` | {runs} |");
        assert!(spec_doc.contains(&row), "docs/sweep-spec.md should list `{row}`");
        assert!(
            readme.contains(&format!("sweeps/{file}")) && readme.contains(&format!("{size}: {runs} runs")),
            "README.md should give {file} as {size}: {runs} runs"
        );
        assert!(sweep.description.contains(size), "{file}: {}", sweep.description);
    }
}

/// The largest post-fault ISE of x over a dense grid of the loss of effectiveness,
/// per controller, from a sweep through the real binary: the independent answer a
/// worst-case search must at least reach.
fn dense_grid_worst(dir: &Path, presets: &[&str]) -> Vec<f64> {
    let spec = dir.join("grid.toml");
    std::fs::write(
        &spec,
        format!(
            "name = \"grid\"\n[base]\nsolver.duration = 2.0\nfault.onset = 0.5\n[grid]\npreset = {presets:?}\n\"fault.loss\" = {{ linspace = [0.0, 0.9, 181] }}\n"
        ),
    )
    .unwrap();
    let out = dir.join("grid");
    let o = wmr(&["sweep", spec.to_str().unwrap(), "--out", out.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let table = ResultsTable::open(&out).unwrap();
    let ise = table.float("ise_x_post").unwrap();
    presets
        .iter()
        .map(|p| {
            (0..table.len())
                .filter(|&i| table.text_at("preset", i) == *p)
                .map(|i| ise[i].unwrap())
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect()
}

#[test]
fn worst_finds_at_least_the_dense_grids_worst_and_keeps_every_evaluation() {
    let dir = temp_dir("worst");
    let out = dir.join("w");
    let args = [
        "worst",
        "--preset",
        "ismc,ismc-sta",
        "--bound",
        "fault.loss=0:0.9",
        "--set",
        "solver.duration=2",
        "--set",
        "fault.onset=0.5",
        "--budget",
        "40",
        "--seeds",
        "2",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = wmr(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("lower bound on the true worst case"), "{text}");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("ismc")).collect();
    assert_eq!(lines.len(), 2, "{text}");
    let grid = dense_grid_worst(&dir, &["ismc", "ismc-sta"]);
    for (l, g) in lines.iter().zip(&grid) {
        let cells: Vec<&str> = l.split_whitespace().collect();
        let found: f64 = cells[1].parse().unwrap();
        assert_eq!(cells[2], "ok", "{l}");
        // Printed to five significant digits: at least the grid's worst, to that precision.
        assert!(found >= g * (1.0 - 1e-4), "the search's worst {found} is below the dense grid's {g}: {l}");
    }
    let table = ResultsTable::open(&out).unwrap();
    assert!(table.len() <= 2 * 2 * 40 && table.len() > 40, "{}", table.len());
    let generation = table.uint("generation").unwrap();
    let evaluation = table.uint("evaluation").unwrap();
    assert_eq!((generation[0], evaluation[0]), (Some(0), Some(0)));
    assert!(generation.contains(&Some(1)), "two seeds per controller");
    assert!(table.text("design_role").unwrap().iter().any(|r| r.as_deref() == Some("polish")));
    assert_eq!(table.text_at("block", 0), "ismc");
    assert!(table.float("fault_loss_right").unwrap().iter().all(|v| v.is_some_and(|x| (0.0..=0.9).contains(&x))));
    // Any evaluation re-simulates from the table (base, --set, bounded columns, preset).
    let last = (table.len() - 1).to_string();
    let again = wmr(&["run", "--from", out.to_str().unwrap(), "--index", &last, "--json"]);
    assert!(again.status.success(), "{}", String::from_utf8_lossy(&again.stderr));
    let rerun: serde_json::Value = serde_json::from_slice(&again.stdout).unwrap();
    let ise = table.float("ise_x_post").unwrap()[table.len() - 1].unwrap();
    assert_eq!(rerun["ise_x_post"].as_f64(), Some(ise), "{rerun}");
    // A second search into the same folder needs --force; bad bounds are one line, exit 2.
    let again = wmr(&args);
    assert_eq!(again.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&again.stderr).contains("already holds a results table; pass --force"));
    let bad = wmr(&["worst", "--bound", "fault.loss=0.9:0.1"]);
    assert_eq!(bad.status.code(), Some(2));
    assert_eq!(
        String::from_utf8_lossy(&bad.stderr).trim_end(),
        "wmr: --bound `fault.loss`: expected finite bounds with low < high, got [0.9, 0.1]"
    );
}

#[test]
fn the_shipped_worst_spec_parses() {
    let dir = temp_dir("worst-spec");
    let spec = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../sweeps/worst.toml");
    let out = dir.join("w");
    let o = wmr(&[
        "worst",
        spec.to_str().unwrap(),
        "--budget",
        "6",
        "--seeds",
        "1",
        "--set",
        "solver.duration=8",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(ResultsTable::open(&out).unwrap().len(), 4 * 6);
    // A run shorter than the latest onset would have no post-fault window: refused.
    let short = wmr(&[
        "worst",
        spec.to_str().unwrap(),
        "--set",
        "solver.duration=4",
        "--out",
        dir.join("short").to_str().unwrap(),
    ]);
    assert_eq!(short.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&short.stderr).contains("not before the end of the 4 s run"));
    assert!(!dir.join("short").exists(), "nothing is left behind");
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "name = \"b\"\n[worst]\nbudjet = 3\n").unwrap();
    let o = wmr(&["worst", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("bad.toml:3: unknown field `budjet`, expected one of "), "{err}");
    assert!(err.ends_with("; did you mean `budget`?\n") && err.lines().count() == 1, "{err}");
}

/// The text of `html` from the first `start` to the next `end` after it.
fn between<'h>(html: &'h str, start: &str, end: &str) -> &'h str {
    let from = html.find(start).unwrap_or_else(|| panic!("no `{start}` in the page"));
    let rest = &html[from..];
    &rest[..rest.find(end).unwrap_or_else(|| panic!("no `{end}` after `{start}`"))]
}

#[test]
fn the_report_of_a_worst_table_shows_each_controllers_worst_case() {
    let dir = temp_dir("worst-report");
    let out = dir.join("w");
    let o = wmr(&[
        "worst",
        "--preset",
        "ismc,ismc-sta",
        "--bound",
        "fault.loss=0:0.9",
        "--set",
        "solver.duration=2",
        "--set",
        "fault.onset=0.5",
        "--budget",
        "30",
        "--seeds",
        "2",
        "--seed",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = dir.join("report.html");
    let o = wmr(&["report", out.to_str().unwrap(), "--out", page.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.contains("<a href=\"#worst-case\">"));
    // No paper tables (the best runs of a search for the worst) and nothing re-simulated.
    for id in ["paper-table", "paper-table-post", "fault-response", "runs"] {
        assert!(!html.contains(&format!("<section id=\"{id}\"")), "section {id} in a worst-case report");
    }
    let section = between(&html, "<section id=\"worst-case\">", "</section>");
    assert!(section.contains("<th>fault.loss [0, 0.9]</th>") && section.contains("<svg"), "{section}");
    assert!(section.contains("a lower bound on the true worst case"), "{section}");

    let table = ResultsTable::open(&out).unwrap();
    let ise = table.float("ise_x_post").unwrap();
    let loss = table.float("fault_loss_right").unwrap();
    let seed = table.uint("generation").unwrap();
    let mut worst_values = Vec::new();
    for controller in ["ismc", "ismc-sta"] {
        let rows: Vec<usize> = (0..table.len()).filter(|&i| table.text_at("block", i) == controller).collect();
        assert!(rows.iter().all(|&i| table.status(i) == "ok"), "every run of this case completes");
        let worst = rows.iter().copied().reduce(|a, b| if ise[b].unwrap() > ise[a].unwrap() { b } else { a }).unwrap();
        let row = between(section, &format!("<tr data-controller=\"{controller}\">"), "</tr>");
        let value = between(row, "<td class=\"worst-value", "</td>");
        let value = &value[value.find('>').unwrap() + 1..];
        assert_eq!(value, format_number(ise[worst].unwrap()), "{row}");
        // The loss is marked as at its bound exactly when it is.
        let at_bound = loss[worst] == Some(0.9);
        assert_eq!(row.contains("data-bound=\"upper\""), at_bound, "{row}");
        // The seeds' spread: each seed's own worst.
        let per_seed: Vec<f64> = [0, 1]
            .iter()
            .map(|&s| {
                rows.iter().filter(|&&i| seed[i] == Some(s)).map(|&i| ise[i].unwrap()).fold(f64::NEG_INFINITY, f64::max)
            })
            .collect();
        let (lo, hi) = (per_seed[0].min(per_seed[1]), per_seed[0].max(per_seed[1]));
        let spread = between(row, "<td class=\"spread\">", "</td>");
        assert_eq!(
            spread.trim_start_matches("<td class=\"spread\">"),
            format!("{} … {}", format_number(lo), format_number(hi)),
            "{row}"
        );
        worst_values.push((controller, ise[worst].unwrap(), lo, row.contains("worst-value best")));
    }
    // The smaller worst is marked most robust exactly when the other's mildest seed is
    // worse still (a resolved ranking), and the reading says so.
    let (most, least) = if worst_values[0].1 < worst_values[1].1 {
        (worst_values[0], worst_values[1])
    } else {
        (worst_values[1], worst_values[0])
    };
    let resolved = least.2 > most.1;
    assert!(resolved, "ISMC and ISMC+STA differ far more than their seeds: {worst_values:?}");
    assert!(most.3 && !least.3, "{worst_values:?}");
    let label = |p: &str| if p == "ismc" { "ISMC" } else { "ISMC+STA" };
    let reading = between(section, "<p class=\"lead\">", "</p>");
    assert!(
        reading.contains(&format!("<strong>{}</strong> is the most robust controller", label(most.0)))
            && reading.contains(&format!("the least robust, <strong>{}</strong>", label(least.0))),
        "{reading}"
    );
}

#[test]
fn a_worst_case_search_is_journaled_and_resumes_exactly() {
    use std::process::Stdio;
    let dir = temp_dir("worst-resume");
    let args = |out: &Path, extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "worst",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../sweeps/worst.toml"),
            "--budget",
            "80",
            "--threads",
            "2",
            "--durable-every",
            "0.05",
            "--out",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let reference = dir.join("reference");
    let o = Command::new(env!("CARGO_BIN_EXE_wmr")).args(args(&reference, &[])).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8_lossy(&o.stdout).into_owned();

    // kill -9 once a journal part is durable: the runs so far survive, the resume
    // recomputes nothing that finished and ends with the uninterrupted table.
    let killed = dir.join("killed");
    let mut child = Command::new(env!("CARGO_BIN_EXE_wmr"))
        .args(args(&killed, &[]))
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while support::journal_parts(&killed) == 0 {
        assert!(child.try_wait().unwrap().is_none(), "the search ended before a journal part was written");
        assert!(start.elapsed().as_secs() < 60);
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_wmr")).args(args(&killed, &[])).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("holds an interrupted worst-case search"));
    let o = Command::new(env!("CARGO_BIN_EXE_wmr")).args(args(&killed, &["--resume"])).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let resumed = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(String::from_utf8_lossy(&o.stderr).contains("runs already done"), "{}", String::from_utf8_lossy(&o.stderr));
    support::assert_same_rows(&reference.join("runs.parquet"), &killed.join("runs.parquet"));
    // The same worst cases are printed (the header line differs by its timing and by how
    // many runs were new).
    let table = |s: &str| s.lines().skip(1).map(str::to_owned).collect::<Vec<_>>();
    assert_eq!(table(&summary), table(&resumed));
    let _ = std::fs::remove_dir_all(&dir);
}
