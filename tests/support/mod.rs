//! Helpers shared by the integration tests (each test file is its own crate and takes
//! what it needs with `mod support;`).

#![allow(dead_code)]

use std::collections::HashMap;
use std::path::PathBuf;
use std::process::Output;

/// What a finished process printed on stdout.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// What a finished process printed on stderr.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// An empty scratch folder for one test, named by the test file's `area`, the test's
/// `name` and the process, so that parallel tests and test files never share one.
pub fn scratch(area: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("wmr-{area}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The columns of a table, by name.
pub type Columns = Vec<(String, std::sync::Arc<dyn arrow_array::Array>)>;

/// Every column of a Parquet table (row groups concatenated), the file's key-value
/// metadata and the Arrow schema's metadata.
pub fn read_columns(path: &std::path::Path) -> (Columns, HashMap<String, String>, HashMap<String, String>) {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let builder = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(path).unwrap()).unwrap();
    let kv: HashMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .into_iter()
        .flatten()
        .map(|kv| (kv.key.clone(), kv.value.clone().unwrap_or_default()))
        .collect();
    let schema = builder.schema().clone();
    let batches: Vec<arrow_array::RecordBatch> = builder.build().unwrap().map(Result::unwrap).collect();
    let columns = (0..schema.fields().len())
        .map(|c| {
            let parts: Vec<&dyn arrow_array::Array> = batches.iter().map(|b| b.column(c).as_ref()).collect();
            (schema.field(c).name().clone(), arrow_select::concat::concat(&parts).unwrap())
        })
        .collect();
    (columns, kv, schema.metadata().clone().into_iter().collect())
}

/// The values of a dictionary-encoded string column, decoded.
pub fn dictionary_strings(array: &dyn arrow_array::Array) -> Vec<String> {
    use arrow_array::cast::AsArray;
    let dict = array.as_dictionary::<arrow_array::types::Int32Type>();
    let values = dict.values().as_string::<i32>();
    dict.keys().iter().map(|k| values.value(k.unwrap() as usize).to_owned()).collect()
}

/// Journal parts on disk in an output folder (temporary files excluded).
pub fn journal_parts(out: &std::path::Path) -> usize {
    std::fs::read_dir(out.join(".journal"))
        .map(|d| {
            d.flatten()
                .filter(|e| {
                    let n = e.file_name().to_string_lossy().into_owned();
                    n.starts_with("part-") && n.ends_with(".parquet")
                })
                .count()
        })
        .unwrap_or(0)
}

/// Asserts that two tables hold the same rows with bit-identical values, apart from the
/// wall time of each run.
pub fn assert_same_rows(a: &std::path::Path, b: &std::path::Path) {
    let (left, _, _) = read_columns(a);
    let (right, _, _) = read_columns(b);
    let names = |t: &Columns| t.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(&left), names(&right));
    for ((name, x), (_, y)) in left.iter().zip(&right) {
        if name != "wall_time" {
            assert_eq!(x.to_data(), y.to_data(), "column {name} differs");
        }
    }
}
