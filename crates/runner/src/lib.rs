//! The experiment runner: scenarios, sweep specifications, parallel execution and
//! Parquet output, behind the `wmr` command line.
//!
//! The flow of a sweep is `spec.toml` → [`sweep::Sweep`] (validated, lazily indexed
//! scenarios) → [`execute`] (rayon, one [`simulation::simulate`] per run) → ordered
//! chunks of [`simulation::RunRecord`]s → [`output::ResultsWriter`] → `runs.parquet`.

pub mod scenario;
pub mod sweep;
pub mod execute;
pub mod manifest;
pub mod output;
pub mod simulation;
pub mod plan;
