//! The provenance of a results table: what was run, by which build, where, when and
//! with what outcome. Written as `manifest.json` beside the table and embedded in the
//! Parquet metadata.

use std::time::{SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::execute::Summary;
use crate::shard::Shard;
use crate::sweep::Sweep;

/// Parquet key-value metadata key of the manifest (JSON).
pub const MANIFEST_KEY: &str = "wmr.manifest";
/// Parquet key-value metadata key of the provenance (JSON).
pub const SWEEP_KEY: &str = "wmr.sweep";
/// Parquet key-value metadata key of a table's state: `complete` or `interrupted`.
pub const STATUS_KEY: &str = "wmr.status";

/// The commit the binary was built from, when it was built from a git checkout.
pub const GIT_COMMIT: Option<&str> = option_env!("WMR_GIT_COMMIT");

/// Facts known before the first run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// Sweep name.
    pub name: String,
    /// Sweep description.
    pub description: String,
    /// Path of the sweep file as given.
    pub spec_file: String,
    /// Full text of the sweep file.
    pub spec_text: String,
    /// SHA-256 of the sweep file's text.
    pub spec_hash: String,
    /// Values set on the command line (`--set PATH=VALUE`), applied under every block.
    pub overrides: Vec<String>,
    /// Program name and version.
    pub tool: String,
    /// The build: version and git commit (a journal refuses to resume under another).
    pub build: String,
    /// Git commit of the build, if known.
    pub git_commit: Option<String>,
    /// Host name.
    pub host: String,
    /// Worker threads.
    pub threads: usize,
    /// Number of runs (of the shard, for a shard's table).
    pub runs: usize,
    /// Start time, RFC 3339 UTC.
    pub started: String,
    /// The shard this table is of, for a sweep split with `--shard`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<ShardInfo>,
}

/// Which part of a split sweep a shard's table holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ShardInfo {
    /// The shard, `I/N`.
    #[serde(flatten)]
    pub shard: Shard,
    /// Its first run index.
    pub first: u64,
    /// One past its last run index.
    pub end: u64,
    /// Runs of the whole sweep.
    pub sweep_runs: u64,
}

/// How a merged table was made (see [`crate::merge`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MergeInfo {
    /// Number of shards of the split.
    pub shards: usize,
    /// The shard tables merged, relative to the output folder, in index order.
    pub parts: Vec<String>,
}

/// The complete manifest, written when the sweep ends.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Facts known at the start.
    #[serde(flatten)]
    pub provenance: Provenance,
    /// End time, RFC 3339 UTC.
    pub finished: String,
    /// Wall time in s.
    pub elapsed_s: f64,
    /// Rows written.
    pub rows: usize,
    /// Rows per status.
    pub status_counts: StatusCounts,
    /// True if the sweep was stopped before all runs were done.
    pub interrupted: bool,
    /// `complete`, or `interrupted` for a table that lacks some runs (also in the Parquet
    /// metadata key `wmr.status`).
    pub status: String,
    /// True if this execution continued an interrupted sweep (`--resume`).
    pub resumed: bool,
    /// The results table, relative to the manifest.
    pub table: String,
    /// Parameter columns of the table and the scenario paths they come from.
    pub parameter_columns: Vec<(String, String)>,
    /// For a table merged from shards: the shards it came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub merged: Option<MergeInfo>,
    /// For a table merged with `--allow-missing`: the runs it lacks, as index ranges
    /// `[first, end)`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub missing_runs: Vec<[u64; 2]>,
}

/// Rows per status.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct StatusCounts {
    /// Completed runs.
    pub ok: usize,
    /// Diverged runs.
    pub diverged: usize,
    /// Failed runs.
    pub failed: usize,
    /// Runs stopped by their time limit or step budget.
    #[serde(default)]
    pub timeout: usize,
}

impl Provenance {
    /// The provenance of `sweep` about to run on `threads` threads.
    pub fn new(sweep: &Sweep, threads: usize) -> Self {
        Self {
            name: sweep.name.clone(),
            description: sweep.description.clone(),
            spec_file: sweep.path.display().to_string(),
            spec_text: sweep.text.clone(),
            spec_hash: spec_hash(&sweep.text),
            overrides: sweep.overrides.iter().map(|(p, v)| format!("{}={v}", p.path())).collect(),
            tool: format!("wmr {}", env!("CARGO_PKG_VERSION")),
            build: build_id(),
            git_commit: GIT_COMMIT.filter(|c| !c.is_empty()).map(str::to_owned),
            host: host_name(),
            threads,
            runs: sweep.len(),
            started: now_rfc3339(),
            shard: None,
        }
    }

    /// The manifest once the sweep has ended.
    pub fn finish(self, summary: &Summary, table: &str, parameter_columns: Vec<(String, String)>) -> Manifest {
        Manifest {
            provenance: self,
            finished: now_rfc3339(),
            elapsed_s: summary.elapsed,
            rows: summary.written,
            status_counts: StatusCounts {
                ok: summary.counts[0],
                diverged: summary.counts[1],
                failed: summary.counts[2],
                timeout: summary.counts[3],
            },
            interrupted: summary.interrupted,
            status: if summary.interrupted { "interrupted" } else { "complete" }.to_owned(),
            resumed: false,
            table: table.to_owned(),
            parameter_columns,
            merged: None,
            missing_runs: Vec::new(),
        }
    }
}

/// SHA-256 of a sweep file's text, in hex.
pub fn spec_hash(text: &str) -> String {
    use sha2::Digest;
    sha2::Sha256::digest(text.as_bytes()).iter().map(|b| format!("{b:02x}")).collect()
}

/// The build of this program: version and git commit.
pub fn build_id() -> String {
    format!("wmr {} ({})", env!("CARGO_PKG_VERSION"), GIT_COMMIT.filter(|c| !c.is_empty()).unwrap_or("unknown commit"))
}

/// The machine's host name, or `unknown`.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// The current time as RFC 3339 UTC with second precision.
pub fn now_rfc3339() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    rfc3339(secs)
}

/// Seconds since the Unix epoch as RFC 3339 UTC (civil-from-days, H. Hinnant).
pub fn rfc3339(secs: u64) -> String {
    let days = (secs / 86_400) as i64;
    let rem = secs % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_known_instants() {
        assert_eq!(rfc3339(0), "1970-01-01T00:00:00Z");
        assert_eq!(rfc3339(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(rfc3339(1_797_208_496), "2026-12-14T00:34:56Z");
    }
}
