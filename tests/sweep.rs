//! End-to-end checks of the sweep engine through the library: determinism across thread
//! counts, and the Parquet round trip (schema, row count, values equal to single runs).

mod support;

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use arrow_array::cast::AsArray;
use arrow_array::types::{Float64Type, UInt64Type};
use arrow_array::{Array, RecordBatch};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use wmr_model::METRICS;
use wmr_runner::run::execute::{ExecuteOptions, execute};
use wmr_runner::run::rows::{ResultRow, param_columns, write_table};
use wmr_scenario::simulation::{Status, Workspace, simulate};
use wmr_scenario::sweep::{DEFAULT_MAX_RUNS, Sweep};

const SPEC: &str = r#"
name = "e2e"
[base]
solver.duration = 4.0
fault.onset = 1.5

[[block]]
name = "grid"
[block.grid]
preset = ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"]
trajectory = ["circle", "eight"]
"surface.alpha" = [0.4, 0.6]

[[block]]
name = "lhs"
[block.random]
design = "lhs"
samples = 9
seed = 11
[block.random.axes]
"reaching.k1" = { uniform = [5, 15] }
"fault.bias[1]" = { uniform = [0, 3] }

[[block]]
name = "unstable"
[block.set]
"kinematic.k1" = 400.0
"reaching.k" = 0.001
"solver.divergence_bound" = 0.6
preset = "ismc"
"#;

fn sweep() -> Sweep {
    Sweep::parse(Path::new("e2e.toml"), SPEC, DEFAULT_MAX_RUNS).unwrap()
}

fn run_rows(sweep: &Sweep, threads: usize) -> Vec<ResultRow> {
    let columns = param_columns(&sweep.varied());
    let mut rows = Vec::new();
    let options = ExecuteOptions { threads, ..ExecuteOptions::default() };
    let summary = execute(sweep, &columns, &mut rows, options, &AtomicBool::new(false), &mut ()).unwrap();
    assert_eq!((summary.written, summary.total, summary.interrupted), (sweep.len(), sweep.len(), false));
    rows
}

#[test]
fn one_and_two_threads_give_identical_rows() {
    let sweep = sweep();
    assert_eq!(sweep.len(), 16 + 9 + 1);
    let strip = |rows: Vec<ResultRow>| -> Vec<ResultRow> {
        rows.into_iter()
            .map(|mut r| {
                r.record.wall_time = 0.0;
                r
            })
            .collect()
    };
    let one = strip(run_rows(&sweep, 1));
    let two = strip(run_rows(&sweep, 2));
    assert_eq!(one, two);
    assert!(one.iter().enumerate().all(|(i, r)| r.index == i as u64));
    // The integral presets share their scenario across α (α is fixed at 0 for them).
    assert_eq!(one[0].run_id, one[1].run_id);
    assert_ne!(one[12].run_id, one[13].run_id, "fosmc-sta differs across α");
    // The deliberately unstable block is a row with a status, not a crash.
    let last = one.last().unwrap();
    assert_eq!(last.record.status, Status::Diverged, "{:?}", last.record.message);
    assert!(last.record.message.as_deref().unwrap().contains("exceeds the bound 0.6 m"));
    assert!(last.record.metrics.is_none() && last.record.end_time < 4.0);
    assert!(one[..25].iter().all(|r| r.record.status == Status::Ok));
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The table, the file's key-value metadata and the Arrow schema's metadata.
fn read_table(path: &Path) -> (RecordBatch, HashMap<String, String>, HashMap<String, String>) {
    let builder = ParquetRecordBatchReaderBuilder::try_new(File::open(path).unwrap()).unwrap();
    let kv: HashMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema = builder.schema().clone();
    let schema_metadata: HashMap<String, String> = schema.metadata().clone().into_iter().collect();
    let batches: Vec<RecordBatch> = builder.build().unwrap().map(Result::unwrap).collect();
    (arrow_select_concat(&schema, &batches), kv, schema_metadata)
}

/// Concatenates batches column by column (the table is small).
fn arrow_select_concat(schema: &arrow_schema::SchemaRef, batches: &[RecordBatch]) -> RecordBatch {
    if batches.len() == 1 {
        return batches[0].clone();
    }
    let columns = (0..schema.fields().len())
        .map(|c| {
            let parts: Vec<&dyn Array> = batches.iter().map(|b| b.column(c).as_ref()).collect();
            arrow_select::concat::concat(&parts).unwrap()
        })
        .collect();
    RecordBatch::try_new(schema.clone(), columns).unwrap()
}

#[test]
fn parquet_round_trip_matches_single_runs() {
    let sweep = sweep();
    let columns = param_columns(&sweep.varied());
    let names: Vec<&str> = columns.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "surface_alpha",
            "reaching_k1_v",
            "reaching_k1_omega",
            "fault_bias_left",
            "kinematic_k1",
            "reaching_k_v",
            "reaching_k_omega",
            "solver_divergence_bound"
        ]
    );
    let dir = temp_dir("roundtrip");
    let path = dir.join("runs.parquet");
    let mut meta = HashMap::new();
    meta.insert("wmr.sweep".to_owned(), "{\"name\":\"e2e\"}".to_owned());
    meta.insert("wmr.manifest".to_owned(), "{}".to_owned());
    let options = ExecuteOptions { threads: 2, ..ExecuteOptions::default() };
    let mut rows: Vec<ResultRow> = Vec::new();
    execute(&sweep, &columns, &mut rows, options, &AtomicBool::new(false), &mut ()).unwrap();
    write_table(&path, &columns, &rows, meta).unwrap();
    let names: Vec<String> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert_eq!(names, ["runs.parquet"], "written atomically: no temporary file is left");

    let (table, kv, schema_metadata) = read_table(&path);
    assert_eq!(table.num_rows(), sweep.len());
    assert_eq!(kv.get("wmr.manifest").map(String::as_str), Some("{}"));
    assert_eq!(schema_metadata.get("wmr.sweep").map(String::as_str), Some("{\"name\":\"e2e\"}"));
    let schema = table.schema();
    let field_names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(&field_names[..6], ["index", "run_id", "block", "replicate", "preset", "trajectory"]);
    assert_eq!(field_names.len(), 6 + columns.len() + METRICS.len() + 6 + 4);
    assert_eq!(&field_names[field_names.len() - 4..], ["design_role", "design_sample", "generation", "evaluation"]);
    assert!(matches!(schema.field_with_name("preset").unwrap().data_type(), arrow_schema::DataType::Dictionary(_, _)));

    let index = table.column_by_name("index").unwrap().as_primitive::<UInt64Type>();
    let col = |name: &str| table.column_by_name(name).unwrap().as_primitive::<Float64Type>().clone();
    for i in [0usize, 7, 13, 20, 24] {
        assert_eq!(index.value(i), i as u64);
        let record = simulate(&sweep.scenario(i).unwrap(), &mut Workspace::default());
        let expected = record.metrics.unwrap().values();
        for (m, want) in METRICS.iter().zip(expected) {
            let got = col(m.name);
            match want {
                Some(w) => assert_eq!(got.value(i), w, "row {i} {}", m.name),
                None => assert!(got.is_null(i), "row {i} {}", m.name),
            }
        }
    }
    let alpha = col("surface_alpha");
    assert_eq!((alpha.value(0), alpha.value(13)), (0.0, 0.6));
    assert_eq!(
        (col("kinematic_k1").value(0), col("kinematic_k1").value(25)),
        (5.0, 400.0),
        "every row shows the value it ran with"
    );
    let status = table.column_by_name("status").unwrap();
    let status = support::dictionary_strings(status.as_ref());
    assert_eq!(status[25], "diverged");
    assert_eq!(status[0], "ok");
    assert!(col("ise_x").is_null(25));
    // When and in which phase: the row that diverged says so, the others are null.
    let record = simulate(&sweep.scenario(25).unwrap(), &mut Workspace::default());
    let at = record.divergence.unwrap().at;
    assert_eq!(col("diverged_at").value(25), at);
    assert!(col("diverged_at").is_null(0));
    let phase = table.column_by_name("divergence_phase").unwrap().as_dictionary::<arrow_array::types::Int32Type>();
    let names = phase.values().as_string::<i32>();
    let want = if at < sweep.scenario(25).unwrap().fault.onset { "start-up" } else { "post-fault" };
    assert_eq!(names.value(phase.keys().value(25) as usize), want);
    assert!(phase.is_null(0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A divergence is dated and put in its phase: FOSMC+STA at a large α and ε leaves its
/// bounds in the initial transient, and just inside the start-up boundary (α = 0.888,
/// ε = 0.934, found by `sweeps/stability.toml`) it survives the start and is pushed over
/// by the fault at 10 s.
#[test]
fn a_divergence_is_dated_and_put_in_its_phase() {
    use wmr_scenario::simulation::Phase;
    let run = |alpha: f64, epsilon: f64| {
        let mut s =
            wmr_scenario::scenario::Scenario { preset: wmr_controller::Preset::FOSMC_STA, ..Default::default() };
        s.surface.alpha = alpha;
        s.surface.epsilon = epsilon;
        simulate(&s.resolve().unwrap(), &mut Workspace::default())
    };
    let early = run(0.98, 2.0);
    assert_eq!(early.status, Status::Diverged);
    let d = early.divergence.unwrap();
    assert_eq!(d.phase, Phase::StartUp);
    assert!(d.at > 0.0 && d.at < 1.0, "{d:?}");
    assert!(early.message.unwrap().contains(&format!("t = {} s", d.at)));
    let late = run(0.888125, 0.933594);
    assert_eq!(late.status, Status::Diverged);
    let d = late.divergence.unwrap();
    assert_eq!(d.phase, Phase::PostFault);
    assert!(d.at >= 10.0 && d.at < 10.1, "{d:?}");
    assert_eq!(run(0.5, 0.5).divergence, None);
}

#[test]
fn the_column_reference_lists_every_column() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/columns.md")).unwrap();
    for m in METRICS {
        let row = format!("| `{}` | {} | {} |", m.name, m.unit, m.description);
        assert!(doc.contains(&row), "docs/columns.md lacks the row {row}");
    }
    let model = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/model.md")).unwrap();
    for m in METRICS {
        let defined = [format!("\n{} ", m.name), format!("  {} ", m.name)].iter().any(|d| model.contains(d.as_str()));
        assert!(defined, "docs/model.md §8 does not define {}", m.name);
    }
    for name in
        ["index", "run_id", "block", "replicate", "preset", "trajectory", "status", "message", "end_time", "wall_time"]
    {
        assert!(doc.contains(&format!("| `{name}` |")), "docs/columns.md lacks {name}");
    }
    for name in wmr_scenario::simulation::TRACE_COLUMNS {
        assert!(doc.contains(name), "docs/columns.md lacks the trace column {name}");
    }
}
