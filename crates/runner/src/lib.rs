//! The experiment runner: scenarios, sweep specifications, parallel execution and
//! Parquet output, behind the `wmr` command line.
//!
//! The flow of a sweep is `spec.toml` → [`sweep::Sweep`] (validated, lazily indexed
//! scenarios) → [`execute`] (rayon, one [`simulation::simulate`] per run) → rows in
//! index order ([`output::ResultRow`]) → [`output::ResultsWriter`] →
//! `runs.parquet`.
//!
//! ```
//! use std::path::Path;
//! use wmr_runner::simulation::{simulate, Status, Workspace};
//! use wmr_runner::sweep::{Sweep, DEFAULT_MAX_RUNS};
//!
//! let text = r#"
//!     name = "example"
//!     [base]
//!     solver.duration = 2.0
//!     [grid]
//!     preset = ["ismc-sta", "fosmc-sta"]
//!     "surface.alpha" = [0.4, 0.6]
//! "#;
//! let sweep = Sweep::parse(Path::new("example.toml"), text, DEFAULT_MAX_RUNS).unwrap();
//! assert_eq!(sweep.len(), 4);
//! let scenario = sweep.scenario(3).unwrap();
//! assert_eq!(scenario.surface.alpha, 0.6);
//! let record = simulate(&scenario, &mut Workspace::default());
//! assert_eq!(record.status, Status::Ok);
//! assert!(record.metrics.unwrap().ise_x > 0.0);
//! ```

pub mod baseline;
pub mod compare;
pub mod cost;
pub mod execute;
pub mod explore;
pub mod journal;
pub mod lock;
pub mod manifest;
pub mod merge;
pub mod output;
pub mod params;
pub mod query;
pub mod replay;
pub mod report;
pub mod scenario;
pub mod sensitivity;
pub mod shard;
pub mod simulation;
pub mod sweep;
pub mod table;
pub mod worst;
