//! The sweep file as written: serde types that mirror the TOML one to one, keeping the
//! source position of every axis so that errors can name the line. `expand`
//! turns these into a validated [`super::Sweep`].

use indexmap::IndexMap;
use serde::Deserialize;
use toml::Spanned;

/// The line (from 1) of `text` where a TOML error starts, if the error has a position.
pub fn error_line(text: &str, error: &toml::de::Error) -> Option<usize> {
    error.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
}

/// A TOML error's message, on one line, with the name an unknown key or variant is
/// close to: ``unknown field `gird`, expected one of `name`, …, `grid`, …; did you mean
/// `grid`?`` ([`wmr_model::closest`]).
pub fn error_message(error: &toml::de::Error) -> String {
    let message = error.message().trim().replace('\n', " ");
    let near = mistyped(&message);
    format!("{message}{}", wmr_model::did_you_mean(near))
}

/// The name close to the unknown one in serde's ``unknown field `x`, expected one of `a`,
/// `b`, …`` (or `variant`; `` `a` or `b` ``; `` `a` ``), unless the message already
/// suggests one.
fn mistyped(message: &str) -> Option<&str> {
    if message.contains("did you mean") {
        return None;
    }
    let rest =
        ["unknown field `", "unknown variant `"].iter().find_map(|p| Some(&message[message.find(p)? + p.len()..]))?;
    let (unknown, rest) = rest.split_once('`')?;
    let (_, expected) = rest.split_once("expected ")?;
    wmr_model::closest(unknown, expected.split('`').skip(1).step_by(2))
}

/// A table of dotted keys to values, in document order, each with its position.
pub type Entries = IndexMap<String, Spanned<toml::Value>>;

/// The whole sweep file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecFile {
    /// Name of the sweep; also the default output folder `results/<name>/`.
    pub name: Spanned<String>,
    /// Free text, copied into the manifest.
    #[serde(default)]
    pub description: String,
    /// Scenario values shared by every run (any scenario key).
    #[serde(default)]
    pub base: Entries,
    /// Blocks whose runs are concatenated.
    #[serde(default, rename = "block")]
    pub blocks: Vec<Spanned<BlockSpec>>,
    /// Fixed values of a single implicit block (when the file has no `[[block]]`).
    #[serde(default)]
    pub set: Entries,
    /// Grid axes of a single implicit block.
    #[serde(default)]
    pub grid: Entries,
    /// Linked axes of a single implicit block.
    #[serde(default)]
    pub zip: Vec<Entries>,
    /// Random design of a single implicit block.
    pub random: Option<RandomSpec>,
    /// Sensitivity design of a single implicit block.
    pub sensitivity: Option<SensitivitySpec>,
}

/// One block of runs: fixed values plus either grid/zip axes or a random design.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    /// Name of the block, recorded in the `block` column. Default `block-<i>`.
    pub name: Option<String>,
    /// Values fixed in this block.
    #[serde(default)]
    pub set: Entries,
    /// Axes crossed with each other (first key varies slowest).
    #[serde(default)]
    pub grid: Entries,
    /// Groups of linked axes; the lists of one group have equal length and vary together.
    #[serde(default)]
    pub zip: Vec<Entries>,
    /// A random design instead of (or crossed with) the grid.
    pub random: Option<RandomSpec>,
    /// A sensitivity design instead of (or crossed with) the grid.
    pub sensitivity: Option<SensitivitySpec>,
}

/// A seeded random design.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomSpec {
    /// `random` (independent uniform), `lhs` (Latin hypercube) or `sobol` (scrambled Sobol').
    pub design: Spanned<String>,
    /// Points per replicate.
    pub samples: Spanned<i64>,
    /// Seed of the design (default 0); equal seeds give equal points.
    pub seed: Option<Spanned<i64>>,
    /// Independent draws of the design with seeds `seed, seed + 1, …`. Default 1.
    pub replicates: Option<Spanned<i64>>,
    /// Distribution of each sampled parameter.
    pub axes: Entries,
}

/// A sensitivity design (Saltelli or Morris).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensitivitySpec {
    /// `saltelli` or `morris`.
    pub method: Spanned<String>,
    /// Saltelli: the base sample size N, a power of two.
    pub samples: Option<Spanned<i64>>,
    /// Saltelli: also the rows for second-order indices (default false).
    pub second_order: Option<Spanned<bool>>,
    /// Morris: the number of trajectories.
    pub trajectories: Option<Spanned<i64>>,
    /// Morris: the number of grid levels, even (default 4).
    pub levels: Option<Spanned<i64>>,
    /// Seed of the design (default 0).
    pub seed: Option<Spanned<i64>>,
    /// The factors: `uniform` or `log-uniform` distributions.
    #[serde(default)]
    pub axes: Entries,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::Scenario;

    fn message<T: serde::de::DeserializeOwned + std::fmt::Debug>(text: &str) -> String {
        error_message(&toml::from_str::<T>(text).expect_err("must be refused"))
    }

    #[test]
    fn an_unknown_key_is_answered_with_the_one_it_is_close_to() {
        assert_eq!(
            message::<SpecFile>("name = \"x\"\ngird = 1\n"),
            "unknown field `gird`, expected one of `name`, `description`, `base`, `block`, `set`, `grid`, `zip`, \
             `random`, `sensitivity`; did you mean `grid`?"
        );
        assert_eq!(
            message::<Scenario>("[surface]\naplha = 0.5\n"),
            "unknown field `aplha`, expected one of `alpha`, `epsilon`, `lambda`, `method`, `memory`; did you mean \
             `alpha`?"
        );
        // Nothing close (two edits in four letters is not): serde's message as it is.
        for key in ["gain", "alfa"] {
            assert_eq!(
                message::<Scenario>(&format!("[surface]\n{key} = 0.5\n")),
                format!("unknown field `{key}`, expected one of `alpha`, `epsilon`, `lambda`, `method`, `memory`")
            );
        }
        // A name that already carries its suggestion gets no second one.
        let m = message::<Scenario>("preset = \"fosmc_sta\"\n");
        assert!(m.ends_with("`fosmc-sta`; did you mean `fosmc-sta`?"), "{m}");
        assert_eq!(m.matches("did you mean").count(), 1, "{m}");
    }
}
