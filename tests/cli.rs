//! The `wmr` binary driven as a user would: single runs, sweeps, dry runs, plots and bad
//! input (interruptions are in `reliability.rs`).

mod support;

use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use parquet::file::reader::{FileReader, SerializedFileReader};
use serde_json::Value;
use support::{stderr, stdout};
use wmr_model::METRICS;

fn wmr(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_wmr")).args(args).output().expect("the binary runs")
}

fn temp_dir(name: &str) -> PathBuf {
    support::scratch("cli", name)
}

/// A case of the golden file and the file's relative tolerance.
fn golden(case: &str) -> (Value, f64) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/paper_cases.json")).unwrap();
    let file = serde_json::from_str::<Value>(&text).unwrap();
    (file["cases"][case].clone(), file["rtol"].as_f64().unwrap())
}

fn rows(path: &Path) -> i64 {
    SerializedFileReader::new(File::open(path).unwrap()).unwrap().metadata().file_metadata().num_rows()
}

#[test]
fn run_json_prints_the_default_paper_case() {
    let out = wmr(&["run", "--preset", "fosmc-sta", "--trajectory", "circle", "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["status"], "ok");
    assert_eq!(json["preset"], "fosmc-sta");
    assert_eq!(json["end_time"], 30.0);
    let (want, rtol) = golden("circle/fosmc-sta");
    for m in METRICS {
        let (got, expected) = (json[m.name].as_f64().unwrap(), want[m.name].as_f64().unwrap());
        assert!((got - expected).abs() <= rtol * expected.abs(), "{}: {got} vs golden {expected}", m.name);
    }
}

#[test]
fn run_table_applies_overrides_and_writes_a_trace() {
    let dir = temp_dir("trace");
    let trace = dir.join("trace.parquet");
    let out = wmr(&[
        "run",
        "--preset",
        "fosmc-sta",
        "--trajectory",
        "eight",
        "--set",
        "surface.alpha=0.6",
        "--set",
        "fault.onset=5",
        "--set",
        "solver.duration=6",
        "--trace",
        trace.to_str().unwrap(),
        "--trace-every",
        "10",
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.starts_with("FOSMC+STA on eight, fault at 5 s: ok (6 s simulated"), "{text}");
    assert!(text.contains("\nise_x ") && text.contains("recovery_time"), "{text}");
    assert_eq!(rows(&trace), 600);
    let reader = SerializedFileReader::new(File::open(&trace).unwrap()).unwrap();
    let schema = reader.metadata().file_metadata().schema_descr();
    let names: Vec<&str> = schema.columns().iter().map(|c| c.name()).collect();
    assert_eq!(&names[..4], ["t", "x", "y", "theta"]);
    assert!(names.contains(&"phi_hat_omega") && names.contains(&"tau_f_left"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_config_file_and_bad_input() {
    let dir = temp_dir("config");
    let good = dir.join("good.toml");
    std::fs::write(&good, "preset = \"ismc-era\"\ntrajectory = \"lemniscate\"\n[solver]\nduration = 3.0\n").unwrap();
    let out = wmr(&["run", "--config", good.to_str().unwrap(), "--json", "--set", "fault.enabled=false"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(
        (json["preset"].as_str(), json["trajectory"].as_str(), json["end_time"].as_f64()),
        (Some("ismc-era"), Some("lemniscate"), Some(3.0))
    );
    assert!(json["ise_x_post"].is_null(), "no post-fault window without a fault");

    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "preset = \"ismc\"\n[surface]\nalpha = 0.5\ngamma = 2\n").unwrap();
    let out = wmr(&["run", "--config", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "wmr: {}:4: unknown field `gamma`, expected one of `alpha`, `epsilon`, `lambda`, `method`, `memory`\n",
            bad.display()
        )
    );
    std::fs::write(&bad, "preset = \"ismc\"\n[surface]\naplha = 0.5\n").unwrap();
    let out = wmr(&["run", "--config", bad.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(
        stderr(&out),
        format!(
            "wmr: {}:3: unknown field `aplha`, expected one of `alpha`, `epsilon`, `lambda`, `method`, `memory`; did \
             you mean `alpha`?\n",
            bad.display()
        )
    );

    for (args, message) in [
        (
            vec!["run", "--set", "surface.alpha=1.5"],
            "surface.alpha = 1.5: expected a fractional order α with 0 ≤ α < 1",
        ),
        (
            vec!["run", "--set", "observer.gain=5000"],
            "observer.gain[0] = 5000.0: expected a gain below 2 / step = 2000",
        ),
        (vec!["run", "--set", "fault.loss=[0.5,1]"], "fault.loss[1] = 1.0: expected a loss of effectiveness in [0, 1)"),
        (
            vec!["run", "--set", "solver.step=0.5", "--set", "solver.duration=0.2"],
            "solver.duration = 0.2: expected a duration in s longer than the step (0.5)",
        ),
        (
            vec!["run", "--set", "surface.gain=2"],
            "unknown key `surface.gain` (expected one of: alpha, epsilon, lambda, method, memory)",
        ),
        (
            vec!["run", "--trajectory", "square"],
            "invalid value 'square' for '--trajectory <TRAJECTORY>'\n  [possible values: circle, eight, lemniscate]",
        ),
        (vec!["run", "--set", "surface.alpha"], "--set \"surface.alpha\": expected PATH=VALUE"),
    ] {
        let out = wmr(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(stderr(&out).contains(message), "{args:?}: {}", stderr(&out));
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mistyped_name_is_refused_on_one_line_with_the_name_it_is_close_to() {
    let tables = "preset, trajectory, plant, initial, reference, kinematic, surface, reaching, observer, fault, \
                  solver, control, nominal, noise";
    for (args, message) in [
        (
            vec!["run", "--set", "surfce.alpha=0.5"],
            format!("unknown key `surfce.alpha`; did you mean `surface.alpha`? (expected one of: {tables})"),
        ),
        (
            vec!["run", "--set", "surface.alfa=0.5"],
            "unknown key `surface.alfa`; did you mean `surface.alpha`? (expected one of: alpha, epsilon, lambda, \
             method, memory)"
                .to_owned(),
        ),
        (
            vec!["run", "--set", "onset=5"],
            format!("unknown key `onset`; did you mean `fault.onset`? (expected one of: {tables})"),
        ),
        (
            vec!["run", "--set", "trajectory=eigth"],
            "`trajectory`: unknown variant `eigth`, expected one of `circle`, `eight`, `lemniscate`; did you mean \
             `eight`?"
                .to_owned(),
        ),
        // Nothing close: no suggestion.
        (vec!["run", "--set", "colour=2"], format!("unknown key `colour` (expected one of: {tables})")),
    ] {
        let out = wmr(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert_eq!(stderr(&out), format!("wmr: {message}\n"), "{args:?}");
        assert!(stdout(&out).is_empty(), "{args:?}");
    }
}

const SPEC: &str = r#"# a small sweep for the command-line tests
name = "cli"
[base]
solver.duration = 3.0
fault.onset = 1.0
[grid]
preset = ["ismc-sta", "fosmc-sta"]
"surface.alpha" = [0.3, 0.7]
"fault.loss[0]" = [0.1, 0.4]
"#;

#[test]
fn sweep_writes_table_and_manifest_and_protects_existing_results() {
    let dir = temp_dir("sweep");
    let spec = dir.join("cli.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out_dir = dir.join("out");
    let args = ["sweep", spec.to_str().unwrap(), "--out", out_dir.to_str().unwrap(), "--threads", "2"];
    let out = wmr(&args);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(stderr(&out).contains("8 rows (8 ok, 0 diverged, 0 failed)"), "{}", stderr(&out));
    assert_eq!(rows(&out_dir.join("runs.parquet")), 8);
    let manifest: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["name"], "cli");
    assert_eq!(manifest["runs"], 8);
    assert_eq!(manifest["status_counts"]["ok"], 8);
    assert_eq!(manifest["threads"], 2);
    assert_eq!((manifest["kind"].as_str(), manifest["status"].as_str()), (Some("sweep"), Some("complete")));
    assert_eq!(manifest["spec_text"], SPEC);
    assert!(manifest["started"].as_str().unwrap().ends_with('Z'));

    // Run 5 is fosmc-sta, α = 0.3, ρ1 = 0.4: the table holds what `run` prints.
    let single = wmr(&[
        "run",
        "--json",
        "--preset",
        "fosmc-sta",
        "--set",
        "surface.alpha=0.3",
        "--set",
        "fault.loss[0]=0.4",
        "--set",
        "solver.duration=3",
        "--set",
        "fault.onset=1",
    ]);
    let single: Value = serde_json::from_str(&stdout(&single)).unwrap();
    let table = {
        use parquet::record::RowAccessor;
        let reader = SerializedFileReader::new(File::open(out_dir.join("runs.parquet")).unwrap()).unwrap();
        let row = reader.get_row_iter(None).unwrap().nth(5).unwrap().unwrap();
        let names: Vec<String> = row.get_column_iter().map(|(n, _)| n.clone()).collect();
        let at = |name: &str| names.iter().position(|n| n == name).unwrap();
        (
            row.get_double(at("ise_x")).unwrap(),
            row.get_double(at("itae_y")).unwrap(),
            row.get_string(at("run_id")).unwrap().clone(),
        )
    };
    assert_eq!(table.0, single["ise_x"].as_f64().unwrap());
    assert_eq!(table.1, single["itae_y"].as_f64().unwrap());
    assert_eq!(table.2, single["run_id"].as_str().unwrap());

    // A second sweep into the same folder is refused and leaves the table alone.
    let before = std::fs::read(out_dir.join("runs.parquet")).unwrap();
    let again = wmr(&args);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("already holds a results table; pass --force"), "{}", stderr(&again));
    assert_eq!(std::fs::read(out_dir.join("runs.parquet")).unwrap(), before);
    let forced = wmr(&[&args[..], &["--force", "--quiet"]].concat());
    assert!(forced.status.success() && stderr(&forced).is_empty(), "{}", stderr(&forced));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_sweeps_fail_before_writing_anything() {
    let dir = temp_dir("badsweep");
    for (text, message) in [
        (
            "name = \"b\"\n[grid]\n\"surface.alpha\" = [0.5, 1.2]\n",
            "bad.toml:3: block `main`, axis `surface.alpha`, value 1.2: run 1: surface.alpha = 1.2",
        ),
        ("name = \"b\"\n[grid\n", "bad.toml:2:"),
        (
            "name = \"b\"\n[grid]\n\"surface.alpha\" = { linspace = [0, 0.9, 5000] }\n\"surface.epsilon\" = { linspace = [0.1, 2, 5000] }\n",
            "25000000 runs, above the cap of 10000000",
        ),
    ] {
        let spec = dir.join("bad.toml");
        std::fs::write(&spec, text).unwrap();
        let out_dir = dir.join("out");
        let out = wmr(&["sweep", spec.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
        assert_eq!(out.status.code(), Some(2), "{text}");
        assert!(stderr(&out).contains(message), "{text}: {}", stderr(&out));
        assert!(!out_dir.exists(), "nothing is written for a bad sweep");
    }
    let out = wmr(&["sweep", dir.join("missing.toml").to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("missing.toml: cannot read the sweep file"), "{}", stderr(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn plan_describes_the_sweep_without_running_it() {
    let dir = temp_dir("plan");
    let spec = dir.join("cli.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = wmr(&["plan", spec.to_str().unwrap(), "--show", "2"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let text = stdout(&out);
    assert!(text.contains("sweep `cli`") && text.contains(": 8 runs in 1 block(s)"), "{text}");
    assert!(text.contains("8 runs from index 0 = 2 × 2 × 2"), "{text}");
    assert!(text.contains("#1 [main] preset=\"ismc-sta\" surface.alpha=0.3 fault.loss[0]=0.4"), "{text}");
    assert!(!text.contains("#2 "), "{text}");
    assert!(text.contains("estimated time:"), "{text}");
    assert!(!Path::new("results/cli").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_says_when_an_integral_preset_ignores_the_fractional_order() {
    let out =
        wmr(&["run", "--json", "--preset", "ismc-sta", "--set", "surface.alpha=0.6", "--set", "solver.duration=1"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("note: ismc-sta uses the integral surface, which fixes α = 0 and ε = 1"),
        "{}",
        stderr(&out)
    );
    let out =
        wmr(&["run", "--json", "--preset", "fosmc-sta", "--set", "surface.alpha=0.6", "--set", "solver.duration=1"]);
    assert!(stderr(&out).is_empty(), "{}", stderr(&out));
}

#[test]
fn params_lists_every_path_with_default_unit_and_meaning() {
    let out = wmr(&["params"]);
    assert!(out.status.success());
    let text = stdout(&out);
    // A header, then one line per parameter of the table.
    let paths = wmr_scenario::params::parameters();
    assert_eq!(text.lines().count(), 1 + paths.len());
    for p in paths {
        assert!(text.lines().any(|l| l.starts_with(&format!("{} ", p.path))), "{} listed", p.path);
    }
    for path in ["control.period", "control.delay", "nominal.mass", "noise.pose", "noise.seed", "plant.torque_limit"] {
        assert!(paths.iter().any(|p| p.path == path), "{path} is a scenario parameter");
    }
    let alpha = text.lines().find(|l| l.starts_with("surface.alpha ")).unwrap();
    assert!(alpha.contains(" 0.5 ") && alpha.contains("fractional order α"), "{alpha}");
    let onset = text.lines().find(|l| l.starts_with("fault.onset ")).unwrap();
    assert!(onset.contains(" 10.0 ") && onset.contains(" s ") && onset.contains("fault onset T_f"), "{onset}");
}

#[test]
fn plot_writes_the_figure_set_as_svg_and_keeps_existing_files() {
    let dir = temp_dir("plot");
    let out = dir.join("figures");
    let args = ["plot", "--preset", "ismc-sta", "--set", "solver.duration=12", "--out", out.to_str().unwrap()];
    let o = wmr(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["path", "errors", "velocity-errors", "torques", "fault-v", "fault-omega"] {
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(svg.starts_with("<svg") && svg.contains("</svg>"), "{name}");
        assert!(svg.contains("t (s)") || name == "path", "{name}: a time axis with its unit");
    }
    assert!(std::fs::read_to_string(out.join("errors.svg")).unwrap().contains("fault"), "the onset is marked");
    let again = wmr(&args);
    assert_eq!(again.status.code(), Some(2));
    assert!(stderr(&again).contains("the file exists; pass --force"), "{}", stderr(&again));
    assert!(wmr(&[&args[..], &["--force"]].concat()).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_spread_measures_what_an_ulp_of_the_initial_pose_does() {
    let base = ["run", "--preset", "fosmc-sta", "--set", "surface.alpha=0.7", "--set", "surface.epsilon=0.6", "--json"];
    let out = wmr(&[&base[..], &["--spread", "1"]].concat());
    assert!(out.status.success(), "{}", stderr(&out));
    let json: Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(json["spread_runs"], 1);
    // The one perturbation is x(0) moved up by ε (the default x(0) = 0.5 is below 1).
    let moved = format!("initial.pose[0]={}", 0.5 + f64::EPSILON);
    let other = wmr(&[&base[..3], &base[3..7], &["--set", &moved, "--json"]].concat());
    let other: Value = serde_json::from_str(&stdout(&other)).unwrap();
    let mut nonzero = 0;
    for m in METRICS {
        let (Some(a), Some(b)) = (json[m.name].as_f64(), other[m.name].as_f64()) else { continue };
        if a == 0.0 {
            continue;
        }
        let spread = json["spread"][m.name].as_f64().unwrap();
        assert!((spread - (a - b).abs() / a.abs()).abs() <= 1e-9 * spread.max(1e-300), "{}: {spread}", m.name);
        nonzero += usize::from(spread > 0.0);
    }
    // Rounding reaches the integrals of a chattering run, though far below any tolerance.
    assert!(nonzero >= 10, "{nonzero} metrics moved");
    assert!(json["spread"]["ise_x"].as_f64().unwrap() < 1e-4);
}
