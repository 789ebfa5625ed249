//! The Arrow boundary of result rows: one schema function for results tables
//! ([`results_schema`]), the parameter columns of a sweep, [`ResultRow`] → record batch,
//! [`RowSink`] (where finished rows go) with the durable [`JournalSink`], and the
//! writers of a whole table of rows and of the trace of `wmr run --trace`.
//!
//! Files are written atomically ([`wmr_store::atomic`]) with the store's Parquet
//! settings ([`wmr_store::format::writer_properties`]), so a reader never sees a
//! half-written file.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow_array::types::Int32Type;
use arrow_array::{
    ArrayRef, BooleanArray, DictionaryArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{ArrowError, DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::errors::ParquetError;
use wmr_model::METRICS;
use wmr_scenario::params::{Kind, ParamRef, ParamValue};
use wmr_scenario::scenario::Scenario;
use wmr_scenario::simulation::{RunRecord, TRACE_COLUMNS, Trace};
use wmr_store::atomic::{AtomicError, write_with};
use wmr_store::format::writer_properties;
use wmr_store::journal::{JournalError, JournalWriter};

/// Rows per record batch handed to a writer.
const BATCH_ROWS: usize = 4096;

/// Why rows could not be written.
#[derive(Debug, thiserror::Error)]
pub enum RowsError {
    /// The rows do not fit the schema.
    #[error("cannot build a record batch: {0}")]
    Arrow(#[from] ArrowError),
    /// The journal refused them.
    #[error(transparent)]
    Journal(#[from] JournalError),
    /// A Parquet file could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Parquet {
        /// The file.
        path: std::path::PathBuf,
        /// What the Parquet writer said.
        message: String,
    },
    /// The operating system refused a write.
    #[error(transparent)]
    Io(#[from] AtomicError),
}

fn parquet_error(path: &Path) -> impl FnOnce(ParquetError) -> RowsError {
    let path = path.to_owned();
    move |e| RowsError::Parquet { path, message: e.to_string() }
}

/// The type of a parameter column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamKind {
    /// A number (`Float64`, null where unset).
    Float,
    /// A switch (`Boolean`).
    Bool,
    /// A name (dictionary-encoded `Utf8`).
    Text,
}

/// A column holding one swept parameter (one element, for vectors).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ParamColumn {
    /// Column name, for example `surface_alpha` or `reaching_k1_omega`.
    pub name: String,
    /// The parameter (with its element, for a vector).
    pub param: ParamRef,
    /// Column type.
    pub kind: ParamKind,
}

/// The columns for the given parameters: a vector gives one column per element, named by
/// the element names its parameter table declares; `preset` and `trajectory` are left
/// out (they are always present).
pub fn param_columns(params: &[ParamRef]) -> Vec<ParamColumn> {
    let mut out: Vec<ParamColumn> = Vec::new();
    for param in params {
        let p = param.parameter();
        if p.path == "preset" || p.path == "trajectory" {
            continue;
        }
        let base = p.path.replace('.', "_");
        let mut push = |name: String, param: ParamRef, kind: ParamKind| {
            if !out.iter().any(|c| c.name == name) {
                out.push(ParamColumn { name, param, kind });
            }
        };
        match &p.kind {
            Kind::Vector(len) => {
                let indices: Vec<usize> = match param.element() {
                    Some(i) => vec![i],
                    None => (0..*len).collect(),
                };
                for i in indices {
                    let element = ParamRef::parse(&format!("{}[{i}]", p.path)).expect("an element of a vector");
                    push(format!("{base}_{}", p.elements[i]), element, ParamKind::Float);
                }
            }
            Kind::Switch => push(base, *param, ParamKind::Bool),
            Kind::Choice(_) => push(base, *param, ParamKind::Text),
            Kind::Real | Kind::OptionalReal => push(base, *param, ParamKind::Float),
        }
    }
    out
}

/// A parameter value of one row.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// For [`ParamKind::Float`].
    Float(Option<f64>),
    /// For [`ParamKind::Bool`].
    Bool(Option<bool>),
    /// For [`ParamKind::Text`].
    Text(Option<String>),
}

impl ParamColumn {
    /// This column's value in a scenario.
    pub fn extract(&self, scenario: &Scenario) -> Cell {
        match (self.kind, self.param.read(scenario)) {
            (ParamKind::Float, ParamValue::Real(x)) => Cell::Float(Some(x)),
            (ParamKind::Float, _) => Cell::Float(None),
            (ParamKind::Bool, ParamValue::Switch(b)) => Cell::Bool(Some(b)),
            (ParamKind::Bool, _) => Cell::Bool(None),
            (ParamKind::Text, ParamValue::Choice(name)) => Cell::Text(Some(name)),
            (ParamKind::Text, _) => Cell::Text(None),
        }
    }

    /// The null value of this column (for a run whose scenario could not be built).
    pub fn null(&self) -> Cell {
        match self.kind {
            ParamKind::Float => Cell::Float(None),
            ParamKind::Bool => Cell::Bool(None),
            ParamKind::Text => Cell::Text(None),
        }
    }
}

/// One row of a results table.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultRow {
    /// Global run index.
    pub index: u64,
    /// Run id (hash of the resolved scenario).
    pub run_id: String,
    /// Block name.
    pub block: String,
    /// Replicate of a random design.
    pub replicate: u32,
    /// Role of the row in a sensitivity design (`A`, `B`, `AB3`, `BA3`, `step2`).
    pub design_role: Option<String>,
    /// Base sample (Saltelli) or trajectory (Morris) of a sensitivity design's row.
    pub design_sample: Option<u32>,
    /// The optimiser's generation (restart) of a `wmr worst` row.
    pub generation: Option<u32>,
    /// The evaluation number within its generation of a `wmr worst` row.
    pub evaluation: Option<u32>,
    /// Preset name.
    pub preset: String,
    /// Trajectory name.
    pub trajectory: String,
    /// Values of the parameter columns, in column order.
    pub params: Vec<Cell>,
    /// The run's outcome.
    pub record: RunRecord,
}

fn dictionary() -> DataType {
    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8))
}

/// The schema of a results table with the given parameter columns.
pub fn results_schema(columns: &[ParamColumn], metadata: HashMap<String, String>) -> Schema {
    let mut fields = vec![
        Field::new("index", DataType::UInt64, false),
        Field::new("run_id", DataType::Utf8, false),
        Field::new("block", dictionary(), false),
        Field::new("replicate", DataType::UInt32, false),
        Field::new("preset", dictionary(), false),
        Field::new("trajectory", dictionary(), false),
    ];
    for c in columns {
        let t = match c.kind {
            ParamKind::Float => DataType::Float64,
            ParamKind::Bool => DataType::Boolean,
            ParamKind::Text => dictionary(),
        };
        fields.push(Field::new(&c.name, t, true));
    }
    for m in METRICS {
        fields.push(Field::new(m.name, DataType::Float64, true));
    }
    fields.push(Field::new("status", dictionary(), false));
    fields.push(Field::new("message", DataType::Utf8, true));
    fields.push(Field::new("end_time", DataType::Float64, false));
    fields.push(Field::new("diverged_at", DataType::Float64, true));
    fields.push(Field::new("divergence_phase", dictionary(), true));
    fields.push(Field::new("wall_time", DataType::Float64, false));
    fields.push(Field::new("design_role", dictionary(), true));
    fields.push(Field::new("design_sample", DataType::UInt32, true));
    fields.push(Field::new("generation", DataType::UInt32, true));
    fields.push(Field::new("evaluation", DataType::UInt32, true));
    Schema::new_with_metadata(fields, metadata)
}

/// Writes `rows` (in the order given) as the results table `path` with the parameter
/// `columns` and `metadata` (in the Arrow schema and the Parquet key-value metadata),
/// atomically. Returns the number of rows.
pub fn write_table(
    path: &Path,
    columns: &[ParamColumn],
    rows: &[ResultRow],
    metadata: HashMap<String, String>,
) -> Result<u64, RowsError> {
    let kv: Vec<(String, String)> = metadata.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    let schema = Arc::new(results_schema(columns, metadata));
    write_with(path, |file| {
        let mut writer =
            ArrowWriter::try_new(file, schema.clone(), Some(writer_properties(&kv))).map_err(parquet_error(path))?;
        for chunk in rows.chunks(BATCH_ROWS) {
            writer.write(&rows_to_batch(&schema, columns, chunk)?).map_err(parquet_error(path))?;
        }
        writer.finish().map_err(parquet_error(path))?;
        Ok(rows.len() as u64)
    })
}

/// The record batch of `rows` in the results schema.
pub fn rows_to_batch(
    schema: &SchemaRef,
    columns: &[ParamColumn],
    rows: &[ResultRow],
) -> Result<RecordBatch, arrow_schema::ArrowError> {
    let dict = |f: &dyn Fn(&ResultRow) -> &str| -> ArrayRef {
        Arc::new(rows.iter().map(f).collect::<DictionaryArray<Int32Type>>())
    };
    let mut arrays: Vec<ArrayRef> = vec![
        Arc::new(UInt64Array::from_iter_values(rows.iter().map(|r| r.index))),
        Arc::new(StringArray::from_iter_values(rows.iter().map(|r| r.run_id.as_str()))),
        dict(&|r| &r.block),
        Arc::new(UInt32Array::from_iter_values(rows.iter().map(|r| r.replicate))),
        dict(&|r| &r.preset),
        dict(&|r| &r.trajectory),
    ];
    for (i, c) in columns.iter().enumerate() {
        let array: ArrayRef = match c.kind {
            ParamKind::Float => Arc::new(
                rows.iter()
                    .map(|r| match &r.params[i] {
                        Cell::Float(v) => *v,
                        _ => None,
                    })
                    .collect::<Float64Array>(),
            ),
            ParamKind::Bool => Arc::new(
                rows.iter()
                    .map(|r| match &r.params[i] {
                        Cell::Bool(v) => *v,
                        _ => None,
                    })
                    .collect::<BooleanArray>(),
            ),
            ParamKind::Text => Arc::new(
                rows.iter()
                    .map(|r| match &r.params[i] {
                        Cell::Text(v) => v.as_deref(),
                        _ => None,
                    })
                    .collect::<DictionaryArray<Int32Type>>(),
            ),
        };
        arrays.push(array);
    }
    for k in 0..METRICS.len() {
        arrays.push(Arc::new(
            rows.iter().map(|r| r.record.metrics.as_ref().and_then(|m| m.values()[k])).collect::<Float64Array>(),
        ));
    }
    arrays.push(dict(&|r| r.record.status.as_str()));
    arrays.push(Arc::new(rows.iter().map(|r| r.record.message.as_deref()).collect::<StringArray>()));
    arrays.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.record.end_time))));
    arrays.push(Arc::new(rows.iter().map(|r| r.record.divergence.map(|d| d.at)).collect::<Float64Array>()));
    arrays.push(Arc::new(
        rows.iter().map(|r| r.record.divergence.map(|d| d.phase.as_str())).collect::<DictionaryArray<Int32Type>>(),
    ));
    arrays.push(Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.record.wall_time))));
    arrays.push(Arc::new(rows.iter().map(|r| r.design_role.as_deref()).collect::<DictionaryArray<Int32Type>>()));
    arrays.push(Arc::new(rows.iter().map(|r| r.design_sample).collect::<UInt32Array>()));
    arrays.push(Arc::new(rows.iter().map(|r| r.generation).collect::<UInt32Array>()));
    arrays.push(Arc::new(rows.iter().map(|r| r.evaluation).collect::<UInt32Array>()));
    RecordBatch::try_new(schema.clone(), arrays)
}

/// Where finished rows go.
pub trait RowSink {
    /// Takes one row (in index order, except after an interruption).
    fn push(&mut self, row: ResultRow) -> Result<(), RowsError>;
    /// Called about ten times a second: a durable sink flushes what has waited long
    /// enough.
    fn tick(&mut self) -> Result<(), RowsError> {
        Ok(())
    }
}

impl RowSink for Vec<ResultRow> {
    fn push(&mut self, row: ResultRow) -> Result<(), RowsError> {
        Vec::push(self, row);
        Ok(())
    }
}

/// Rows into a durable journal: finished rows are gathered into a batch at each tick of
/// the executor (about ten times a second) and handed to the [`JournalWriter`], which
/// makes them durable within its delay (two seconds by default).
pub struct JournalSink {
    writer: JournalWriter,
    schema: SchemaRef,
    columns: Vec<ParamColumn>,
    pending: Vec<ResultRow>,
}

impl JournalSink {
    /// A sink writing rows with `columns` through `writer`, whose schema is `schema`.
    pub fn new(writer: JournalWriter, schema: SchemaRef, columns: Vec<ParamColumn>) -> Self {
        Self { writer, schema, columns, pending: Vec::new() }
    }

    fn hand_over(&mut self) -> Result<(), RowsError> {
        if !self.pending.is_empty() {
            let batch = rows_to_batch(&self.schema, &self.columns, &self.pending)?;
            self.pending.clear();
            self.writer.push(batch)?;
        }
        Ok(())
    }

    /// Makes every row pushed so far durable.
    pub fn flush(&mut self) -> Result<(), RowsError> {
        self.hand_over()?;
        self.writer.flush()?;
        Ok(())
    }
}

impl RowSink for JournalSink {
    fn push(&mut self, row: ResultRow) -> Result<(), RowsError> {
        self.pending.push(row);
        if self.pending.len() >= BATCH_ROWS {
            self.hand_over()?;
        }
        Ok(())
    }

    fn tick(&mut self) -> Result<(), RowsError> {
        self.hand_over()?;
        self.writer.tick()?;
        Ok(())
    }
}

/// Writes a trace (one row per kept step, all `Float64`) to `path`, atomically.
pub fn write_trace(path: &Path, trace: &Trace, metadata: HashMap<String, String>) -> Result<(), RowsError> {
    let kv: Vec<(String, String)> = metadata.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
    let fields: Vec<Field> = TRACE_COLUMNS.iter().map(|n| Field::new(*n, DataType::Float64, false)).collect();
    let schema = Arc::new(Schema::new_with_metadata(fields, metadata));
    let arrays: Vec<ArrayRef> =
        trace.columns.iter().map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef).collect();
    let batch = RecordBatch::try_new(schema.clone(), arrays)?;
    write_with(path, |file| {
        let mut writer =
            ArrowWriter::try_new(file, schema, Some(writer_properties(&kv))).map_err(parquet_error(path))?;
        writer.write(&batch).map_err(parquet_error(path))?;
        writer.finish().map_err(parquet_error(path))?;
        Ok(())
    })
}
