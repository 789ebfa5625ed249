//! The Parquet boundary: one schema function for results tables, [`RowSink`] (where
//! finished rows go), a writer that turns ordered rows into record batches and row
//! groups as they arrive (memory stays bounded whatever the sweep's size), the journal
//! sink, and the trace writer of `wmr run --trace`.
//!
//! Files are written under a `.partial` name and renamed into place when closed, so a
//! reader never sees a half-written table.

use std::collections::HashMap;
use std::fs::File;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow_array::types::Int32Type;
use arrow_array::{
    ArrayRef, BooleanArray, DictionaryArray, Float64Array, RecordBatch, StringArray, UInt32Array, UInt64Array,
};
use arrow_schema::{DataType, Field, Schema, SchemaRef};
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;
use wmr_model::METRICS;

use crate::journal::JournalWriter;
use crate::params::{Kind, ParamRef, ParamValue};
use crate::scenario::Scenario;
use crate::simulation::{RunRecord, TRACE_COLUMNS, Trace};

/// Rows per record batch handed to the Parquet writer.
const BATCH_ROWS: usize = 4096;
/// Rows per Parquet row group.
const ROW_GROUP_ROWS: usize = 16_384;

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
    fields.push(Field::new("wall_time", DataType::Float64, false));
    fields.push(Field::new("design_role", dictionary(), true));
    fields.push(Field::new("design_sample", DataType::UInt32, true));
    fields.push(Field::new("generation", DataType::UInt32, true));
    fields.push(Field::new("evaluation", DataType::UInt32, true));
    Schema::new_with_metadata(fields, metadata)
}

fn properties(metadata: &HashMap<String, String>) -> WriterProperties {
    let kv = metadata.iter().map(|(k, v)| KeyValue::new(k.clone(), v.clone())).collect();
    WriterProperties::builder()
        .set_compression(Compression::ZSTD(ZstdLevel::try_new(3).expect("valid zstd level")))
        .set_max_row_group_row_count(Some(ROW_GROUP_ROWS))
        .set_key_value_metadata(Some(kv))
        .build()
}

fn partial_path(path: &Path) -> PathBuf {
    let mut name = path.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    path.with_file_name(name)
}

/// Streams result rows into a Parquet file.
pub struct ResultsWriter {
    writer: ArrowWriter<File>,
    schema: SchemaRef,
    columns: Vec<ParamColumn>,
    pending: Vec<ResultRow>,
    path: PathBuf,
    partial: PathBuf,
    rows: u64,
}

impl ResultsWriter {
    /// Creates `path` (as `path.partial` until [`finish`](Self::finish)) with the
    /// given parameter columns; `metadata` goes into the Arrow schema and the file.
    pub fn create(
        path: &Path,
        columns: Vec<ParamColumn>,
        metadata: HashMap<String, String>,
    ) -> Result<Self, parquet::errors::ParquetError> {
        let partial = partial_path(path);
        let file = File::create(&partial)?;
        let props = properties(&metadata);
        let schema = Arc::new(results_schema(&columns, metadata));
        let writer = ArrowWriter::try_new(file, schema.clone(), Some(props))?;
        Ok(Self { writer, schema, columns, pending: Vec::new(), path: path.to_owned(), partial, rows: 0 })
    }

    /// Adds one row; rows are written in the order given.
    pub fn push(&mut self, row: ResultRow) -> Result<(), parquet::errors::ParquetError> {
        self.pending.push(row);
        if self.pending.len() >= BATCH_ROWS {
            self.flush_batch()?;
        }
        Ok(())
    }

    fn flush_batch(&mut self) -> Result<(), parquet::errors::ParquetError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let batch = rows_to_batch(&self.schema, &self.columns, &self.pending)?;
        self.writer.write(&batch)?;
        self.rows += self.pending.len() as u64;
        self.pending.clear();
        Ok(())
    }

    /// Writes the remaining rows, adds `metadata` to the file's key-value metadata,
    /// closes the file and moves it into place. Returns the number of rows.
    pub fn finish(mut self, metadata: &[(String, String)]) -> Result<u64, parquet::errors::ParquetError> {
        self.flush_batch()?;
        for (k, v) in metadata {
            self.writer.append_key_value_metadata(KeyValue::new(k.clone(), v.clone()));
        }
        self.writer.close()?;
        std::fs::rename(&self.partial, &self.path)?;
        Ok(self.rows)
    }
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
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()>;
    /// Called about ten times a second: a durable sink flushes what has waited long
    /// enough.
    fn tick(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

impl RowSink for ResultsWriter {
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()> {
        ResultsWriter::push(self, row).map_err(Into::into)
    }
}

impl RowSink for Vec<ResultRow> {
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()> {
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

    fn hand_over(&mut self) -> anyhow::Result<()> {
        if !self.pending.is_empty() {
            let batch = rows_to_batch(&self.schema, &self.columns, &self.pending)?;
            self.pending.clear();
            self.writer.push(batch)?;
        }
        Ok(())
    }

    /// Makes every row pushed so far durable.
    pub fn flush(&mut self) -> anyhow::Result<()> {
        self.hand_over()?;
        self.writer.flush()?;
        Ok(())
    }
}

impl RowSink for JournalSink {
    fn push(&mut self, row: ResultRow) -> anyhow::Result<()> {
        self.pending.push(row);
        if self.pending.len() >= BATCH_ROWS {
            self.hand_over()?;
        }
        Ok(())
    }

    fn tick(&mut self) -> anyhow::Result<()> {
        self.hand_over()?;
        self.writer.tick()?;
        Ok(())
    }
}

/// Writes a trace (one row per kept step, all `Float64`) to `path`.
pub fn write_trace(
    path: &Path,
    trace: &Trace,
    metadata: HashMap<String, String>,
) -> Result<(), parquet::errors::ParquetError> {
    let fields: Vec<Field> = TRACE_COLUMNS.iter().map(|n| Field::new(*n, DataType::Float64, false)).collect();
    let props = properties(&metadata);
    let schema = Arc::new(Schema::new_with_metadata(fields, metadata));
    let arrays: Vec<ArrayRef> =
        trace.columns.iter().map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef).collect();
    let partial = partial_path(path);
    let written = (|| {
        let mut writer = ArrowWriter::try_new(File::create(&partial)?, schema.clone(), Some(props))?;
        writer.write(&RecordBatch::try_new(schema, arrays)?)?;
        writer.close()?;
        std::fs::rename(&partial, path)?;
        Ok(())
    })();
    if written.is_err() {
        let _ = std::fs::remove_file(&partial);
    }
    written
}
