//! `wmr sensitivity`: Sobol' indices (Saltelli designs) and Morris elementary effects
//! (Morris designs) of one metric, from a results table whose sweep file has a
//! `sensitivity` design.
//!
//! The Sobol' estimators are those of SALib's `sobol.analyze` (SALib 1.4 and later), so
//! that the same outputs give the same indices to rounding:
//!
//! * the outputs `Y` of the whole design are first standardised, `(Y − mean) / std`
//!   (population standard deviation), as SALib does;
//! * first order, Saltelli et al. 2010: `S1_k = mean(f_B (f_ABk − f_A)) / V`;
//! * total, Jansen 1999: `ST_k = ½ mean((f_A − f_ABk)²) / V`;
//! * second order: `S2_jk = mean(f_BAj f_ABk − f_A f_B) / V − S1_j − S1_k`;
//! * `V` is the population variance of the `2N` values of `f_A` and `f_B` together;
//! * confidence: `conf = z · sd` of the index over bootstrap resamples of the `N` base
//!   samples (sample standard deviation, `z = Φ⁻¹(0.975)` for 95 %), reported with the
//!   interval `index ± conf`, as SALib's `S1_conf`/`ST_conf`.
//!
//! Morris (Morris 1991, Campolongo et al. 2007), as SALib's `morris.analyze` (SALib 1.6,
//! unscaled): per trajectory and factor the elementary effect
//! `EE = ±(f(x_k) − f(x_{k−1})) / Δ` (the sign of the factor's step, so `f` at the higher
//! point minus `f` at the lower; `Δ` of the unit coordinate, whatever the factor's units);
//! `μ` its mean, `μ*` the mean of `|EE|`, `σ` its sample standard deviation (`ddof = 1`),
//! `μ*_conf` the bootstrap `z · sd` of `μ*` over resamples of the factor's effects.

// Indices over factors and factor pairs read as the formulas do.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;
use std::path::Path;

use thiserror::Error;
use wmr_model::{closest, did_you_mean};

use crate::analysis::query::{Direction, direction, not_a_metric};
use wmr_scenario::sweep::design::SplitMix64;
use wmr_scenario::sweep::sensitivity_design::{Design, Method, Role};
use wmr_scenario::sweep::{BlockKind, DEFAULT_MAX_RUNS, Sweep};
use wmr_store::manifest::Kind;
use wmr_store::table::ResultsTable;

/// `Φ⁻¹(0.975)`: the half-width of a 95 % normal interval in standard deviations.
pub const Z95: f64 = 1.959_963_984_540_054;

/// First-order, total and second-order Sobol' indices of the factors of one design.
#[derive(Debug, Clone, PartialEq)]
pub struct SobolIndices {
    /// First-order index per factor.
    pub s1: Vec<f64>,
    /// Total index per factor.
    pub st: Vec<f64>,
    /// Second-order index `s2[j][k]` for `j < k` (NaN elsewhere), when designed.
    pub s2: Option<Vec<Vec<f64>>>,
}

/// The four matrices of a Saltelli design's outputs, by base sample.
struct Split {
    a: Vec<f64>,
    b: Vec<f64>,
    /// `ab[k][i]`
    ab: Vec<Vec<f64>>,
    ba: Vec<Vec<f64>>,
}

fn split(y: &[f64], d: usize, second_order: bool) -> Split {
    let per = if second_order { 2 * d + 2 } else { d + 2 };
    let n = y.len() / per;
    let col = |r: usize| (0..n).map(|i| y[i * per + r]).collect::<Vec<f64>>();
    Split {
        a: col(0),
        b: col(per - 1),
        ab: (0..d).map(|k| col(1 + k)).collect(),
        ba: if second_order { (0..d).map(|k| col(1 + d + k)).collect() } else { vec![] },
    }
}

fn mean(x: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0usize);
    for v in x {
        s += v;
        n += 1;
    }
    s / n as f64
}

/// Population variance.
fn var(x: &[f64]) -> f64 {
    let m = mean(x.iter().copied());
    mean(x.iter().map(|v| (v - m) * (v - m)))
}

/// Sample standard deviation (`ddof = 1`).
fn sample_sd(x: &[f64]) -> f64 {
    if x.len() < 2 {
        return f64::NAN;
    }
    let m = mean(x.iter().copied());
    (x.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / (x.len() - 1) as f64).sqrt()
}

/// Indices of the rows `idx` (base samples, with repetition) of a split design.
fn indices_of(s: &Split, idx: &[usize], d: usize, second_order: bool) -> SobolIndices {
    let a: Vec<f64> = idx.iter().map(|&i| s.a[i]).collect();
    let b: Vec<f64> = idx.iter().map(|&i| s.b[i]).collect();
    let v = var(&[a.as_slice(), b.as_slice()].concat());
    let first = |k: usize| mean(idx.iter().map(|&i| s.b[i] * (s.ab[k][i] - s.a[i]))) / v;
    let s1: Vec<f64> = (0..d).map(first).collect();
    let st = (0..d).map(|k| 0.5 * mean(idx.iter().map(|&i| (s.a[i] - s.ab[k][i]).powi(2))) / v).collect();
    let s2 = second_order.then(|| {
        let mut m = vec![vec![f64::NAN; d]; d];
        for j in 0..d {
            for k in j + 1..d {
                let vjk = mean(idx.iter().map(|&i| s.ba[j][i] * s.ab[k][i] - s.a[i] * s.b[i])) / v;
                m[j][k] = vjk - s1[j] - s1[k];
            }
        }
        m
    });
    SobolIndices { s1, st, s2 }
}

/// The outputs standardised as SALib does: `(y − mean) / std` over the whole design.
fn standardised(y: &[f64]) -> Vec<f64> {
    let m = mean(y.iter().copied());
    let sd = var(y).sqrt();
    y.iter().map(|v| (v - m) / sd).collect()
}

/// Sobol' indices from the outputs `y` of a Saltelli design over `d` factors, in the
/// design's row order (`N (d + 2)` values, or `N (2d + 2)` with `second_order`).
pub fn sobol_indices(y: &[f64], d: usize, second_order: bool) -> SobolIndices {
    let s = split(&standardised(y), d, second_order);
    let idx: Vec<usize> = (0..s.a.len()).collect();
    indices_of(&s, &idx, d, second_order)
}

/// The bootstrap half-widths (`z · sd`) of S1, ST and S2 over `resamples` resamples of the
/// base samples, seeded.
pub fn sobol_confidence(y: &[f64], d: usize, second_order: bool, resamples: usize, seed: u64) -> SobolIndices {
    let s = split(&standardised(y), d, second_order);
    let n = s.a.len();
    let mut rng = SplitMix64::new(seed);
    let draws: Vec<SobolIndices> = (0..resamples)
        .map(|_| {
            let idx: Vec<usize> = (0..n).map(|_| rng.below(n as u64) as usize).collect();
            indices_of(&s, &idx, d, second_order)
        })
        .collect();
    let conf = |f: &dyn Fn(&SobolIndices) -> f64| Z95 * sample_sd(&draws.iter().map(f).collect::<Vec<_>>());
    SobolIndices {
        s1: (0..d).map(|k| conf(&|x| x.s1[k])).collect(),
        st: (0..d).map(|k| conf(&|x| x.st[k])).collect(),
        s2: second_order.then(|| {
            (0..d)
                .map(|j| {
                    (0..d)
                        .map(|k| if k > j { conf(&|x| x.s2.as_ref().expect("designed")[j][k]) } else { f64::NAN })
                        .collect()
                })
                .collect()
        }),
    }
}

/// Morris measures of one factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MorrisMeasures {
    /// Mean of the absolute elementary effects.
    pub mu_star: f64,
    /// Mean of the elementary effects.
    pub mu: f64,
    /// Sample standard deviation of the elementary effects.
    pub sigma: f64,
    /// Bootstrap half-width (`z · sd`) of `μ*` over trajectories.
    pub mu_star_conf: f64,
}

/// The elementary effects `ee[factor][trajectory]` of a Morris design's outputs `y` (in
/// the design's row order), for the trajectories `kept`.
fn elementary_effects(design: &Design, y: &[f64], kept: &[usize]) -> Vec<Vec<f64>> {
    let per = design.rows_per_sample();
    let mut ee = vec![Vec::with_capacity(kept.len()); design.dims];
    for &t in kept {
        for k in 1..per {
            let j = t * per + k;
            let (f, sign) = design.step(j).expect("a step");
            ee[f].push(sign * (y[j] - y[j - 1]) / design.delta());
        }
    }
    ee
}

/// Morris measures per factor from the outputs of the trajectories `kept`.
pub fn morris_measures(design: &Design, y: &[f64], kept: &[usize], resamples: usize, seed: u64) -> Vec<MorrisMeasures> {
    let mut rng = SplitMix64::new(seed);
    elementary_effects(design, y, kept)
        .iter()
        .map(|e| {
            let abs: Vec<f64> = e.iter().map(|v| v.abs()).collect();
            let boot: Vec<f64> = (0..resamples)
                .map(|_| mean((0..abs.len()).map(|_| abs[rng.below(abs.len() as u64) as usize])))
                .collect();
            MorrisMeasures {
                mu_star: mean(abs.iter().copied()),
                mu: mean(e.iter().copied()),
                sigma: sample_sd(e),
                mu_star_conf: Z95 * sample_sd(&boot),
            }
        })
        .collect()
}

/// What to do with design rows that have no value of the metric (diverged, failed or
/// timed-out runs, or a null metric).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OnMissing {
    /// Refuse the analysis, saying how many rows lack a value.
    Refuse,
    /// Drop every base sample (or trajectory) with a missing row.
    DropSample,
    /// Give missing rows the worst value of the metric among the group's rows.
    Worst,
}

impl OnMissing {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            OnMissing::Refuse => "refuse",
            OnMissing::DropSample => "drop-sample",
            OnMissing::Worst => "worst",
        }
    }
}

/// What `wmr sensitivity` computes.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityQuery {
    /// The metric.
    pub metric: String,
    /// Columns that split a block's rows into separate designs (the grid axes).
    pub group_by: Vec<String>,
    /// Bootstrap resamples for the confidence half-widths (0: none).
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// The rule for rows without a value.
    pub on_missing: OnMissing,
}

/// The indices of one factor.
#[derive(Debug, Clone, PartialEq)]
pub struct FactorResult {
    /// The parameter path (`surface.alpha`).
    pub name: String,
    /// Saltelli: S1, its half-width, ST, its half-width; Morris: μ*, its half-width, μ, σ.
    pub values: FactorValues,
}

/// The numbers of one factor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FactorValues {
    /// Sobol' indices with bootstrap half-widths (NaN without bootstrap).
    Sobol {
        /// First order.
        s1: f64,
        /// Its half-width.
        s1_conf: f64,
        /// Total.
        st: f64,
        /// Its half-width.
        st_conf: f64,
    },
    /// Morris measures.
    Morris(MorrisMeasures),
}

/// The result for one design (a block, or one group of its rows).
#[derive(Debug, Clone, PartialEq)]
pub struct GroupResult {
    /// The block's name.
    pub block: String,
    /// The group's values of the `group_by` columns.
    pub group: Vec<(String, String)>,
    /// Saltelli or Morris.
    pub method: Method,
    /// Base samples (or trajectories) of the design.
    pub samples: usize,
    /// Base samples (or trajectories) used.
    pub used: usize,
    /// Rows without a value, by status (`diverged`, `failed`, `timeout`, or `ok` with a
    /// null metric).
    pub missing: BTreeMap<String, usize>,
    /// Per factor.
    pub factors: Vec<FactorResult>,
    /// Second-order indices `(j, k, S2, half-width)`, when designed.
    pub s2: Vec<(usize, usize, f64, f64)>,
}

/// The analysis of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct SensitivityResult {
    /// The metric.
    pub metric: String,
    /// The rule applied to rows without a value.
    pub on_missing: OnMissing,
    /// One entry per block and group.
    pub groups: Vec<GroupResult>,
}

/// Why a table cannot be analysed.
#[derive(Debug, Error, PartialEq)]
pub enum SensitivityError {
    /// Not a metric.
    #[error("--metric {name}: not a metric{hint}", name = .0, hint = not_a_metric(.0))]
    UnknownMetric(String),
    /// A group-by column the table lacks, and the column it was probably meant to be.
    #[error("--group-by {name}: no such column in the table{hint}", name = .0, hint = did_you_mean(.1.as_deref()))]
    UnknownColumn(String, Option<String>),
    /// The sweep file in the manifest does not parse.
    #[error("{table}: the sweep file in its manifest does not parse: {message}")]
    Spec {
        /// The table.
        table: String,
        /// The parser's message.
        message: String,
    },
    /// A table written by another command than `wmr sweep`.
    #[error("{table}: a table of `wmr {kind}`, not of a sweep; indices need a sweep file with a sensitivity design")]
    NotASweep {
        /// The table.
        table: String,
        /// The manifest's `kind`.
        kind: String,
    },
    /// No block has a sensitivity design.
    #[error("{0}: its sweep file has no sensitivity design (add a `[sensitivity]` table, see docs/sweep-spec.md)")]
    NoDesign(String),
    /// Rows without a value under `--on-missing refuse`.
    #[error(
        "block `{block}`{group}: {count} design row(s) have no {metric} ({detail}); choose --on-missing drop-sample or worst"
    )]
    Missing {
        /// The block.
        block: String,
        /// The group, as text.
        group: String,
        /// The metric.
        metric: String,
        /// Rows without a value.
        count: usize,
        /// Counts by status.
        detail: String,
    },
    /// A design row is absent or appears twice.
    #[error("block `{block}`{group}: {problem}")]
    Incomplete {
        /// The block.
        block: String,
        /// The group, as text.
        group: String,
        /// What is wrong.
        problem: String,
    },
}

fn group_text(group: &[(String, String)]) -> String {
    if group.is_empty() {
        String::new()
    } else {
        format!(" ({})", group.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", "))
    }
}

/// The design of each sensitivity block of the table's sweep file, re-expanded from the
/// manifest.
fn designs(table: &ResultsTable) -> Result<Vec<(String, wmr_scenario::sweep::SensitivityBlock)>, SensitivityError> {
    let m = &table.manifest;
    if m.kind != Kind::Sweep {
        return Err(SensitivityError::NotASweep { table: table.display_name(), kind: m.kind.name().to_owned() });
    }
    let path = if m.spec_file.is_empty() { format!("{}.toml", m.name) } else { m.spec_file.clone() };
    let sweep = Sweep::parse(Path::new(&path), &m.spec_text, DEFAULT_MAX_RUNS)
        .map_err(|e| SensitivityError::Spec { table: table.display_name(), message: e.to_string() })?;
    let out: Vec<_> = sweep
        .blocks
        .into_iter()
        .filter_map(|b| match b.kind {
            BlockKind::Sensitivity(s) => Some((b.name, s)),
            _ => None,
        })
        .collect();
    if out.is_empty() {
        return Err(SensitivityError::NoDesign(table.display_name()));
    }
    Ok(out)
}

/// True when the table's sweep file has a sensitivity design.
pub fn has_design(table: &ResultsTable) -> bool {
    designs(table).is_ok()
}

/// Computes the indices of `query.metric` for every sensitivity block (and group) of the
/// table.
pub fn analyze(table: &ResultsTable, query: &SensitivityQuery) -> Result<SensitivityResult, SensitivityError> {
    let better = direction(&query.metric).ok_or_else(|| SensitivityError::UnknownMetric(query.metric.clone()))?;
    let metric = table.float(&query.metric).ok_or_else(|| SensitivityError::UnknownMetric(query.metric.clone()))?;
    for c in &query.group_by {
        if table.column(c).is_none() {
            let near = closest(c, table.column_names().iter().map(String::as_str));
            return Err(SensitivityError::UnknownColumn(c.clone(), near.map(str::to_owned)));
        }
    }
    let roles = table.text("design_role");
    let samples = table.uint("design_sample");
    let mut groups = Vec::new();
    for (block, s) in designs(table)? {
        let design = &s.design;
        // Rows of this block, grouped.
        let mut by_group: BTreeMap<Vec<String>, Vec<usize>> = BTreeMap::new();
        for i in 0..table.len() {
            if table.text_at("block", i) == block {
                let key =
                    query.group_by.iter().map(|c| table.column(c).expect("checked").cell(i).to_string()).collect();
                by_group.entry(key).or_default().push(i);
            }
        }
        for (key, rows) in by_group {
            let group: Vec<(String, String)> = query.group_by.iter().cloned().zip(key).collect();
            let gtext = group_text(&group);
            let incomplete =
                |problem: String| SensitivityError::Incomplete { block: block.clone(), group: gtext.clone(), problem };
            let per = design.rows_per_sample();
            let mut slot: Vec<Option<usize>> = vec![None; design.len()];
            for &i in &rows {
                let role = roles.and_then(|r| r[i].as_deref()).and_then(Role::parse);
                let sample = samples.and_then(|s| s[i]).map(|s| s as usize);
                let (Some(role), Some(sample)) = (role, sample) else {
                    return Err(incomplete(format!("row {} has no design role", table.index(i))));
                };
                let offset = (0..per).find(|&r| design.role(r).0 == role);
                let Some(j) = offset.map(|r| sample * per + r).filter(|&j| j < design.len()) else {
                    return Err(incomplete(format!(
                        "row {}: role {role} sample {sample} is not in the design",
                        table.index(i)
                    )));
                };
                if let Some(other) = slot[j] {
                    return Err(incomplete(format!(
                        "design row {role} of sample {sample} appears twice (runs {} and {}); separate the grid points with --group-by",
                        table.index(other),
                        table.index(i)
                    )));
                }
                slot[j] = Some(i);
            }
            if let Some(j) = slot.iter().position(Option::is_none) {
                let (role, sample) = design.role(j);
                let absent = slot.iter().filter(|s| s.is_none()).count();
                return Err(incomplete(format!(
                    "{absent} design row(s) are not in the table, the first {role} of sample {sample} (an interrupted sweep? resume it)"
                )));
            }
            let slot: Vec<usize> = slot.into_iter().map(|s| s.expect("complete")).collect();
            let value = |i: usize| metric[i].filter(|v| v.is_finite() && table.status(i) == "ok");
            let mut missing: BTreeMap<String, usize> = BTreeMap::new();
            for &i in &slot {
                if value(i).is_none() {
                    *missing.entry(table.status(i).to_owned()).or_default() += 1;
                }
            }
            let count: usize = missing.values().sum();
            let worst = slot.iter().filter_map(|&i| value(i)).fold(None, |acc: Option<f64>, v| {
                Some(match (acc, better) {
                    (None, _) => v,
                    (Some(a), Direction::Lower) => a.max(v),
                    (Some(a), Direction::Higher) => a.min(v),
                })
            });
            let mut kept: Vec<usize> = (0..design.samples).collect();
            if count > 0 {
                match query.on_missing {
                    OnMissing::Refuse => {
                        return Err(SensitivityError::Missing {
                            block: block.clone(),
                            group: gtext.clone(),
                            metric: query.metric.clone(),
                            count,
                            detail: missing.iter().map(|(k, v)| format!("{v} {k}")).collect::<Vec<_>>().join(", "),
                        });
                    }
                    OnMissing::DropSample => {
                        kept.retain(|&t| (0..per).all(|r| value(slot[t * per + r]).is_some()));
                        if kept.len() < 2 {
                            return Err(incomplete(format!(
                                "only {} of {} samples have every row valued after drop-sample",
                                kept.len(),
                                design.samples
                            )));
                        }
                    }
                    OnMissing::Worst if worst.is_none() => {
                        return Err(incomplete(format!("no row has a value of {}", query.metric)));
                    }
                    OnMissing::Worst => {}
                }
            }
            let y_all: Vec<f64> = slot.iter().map(|&i| value(i).or(worst).unwrap_or(f64::NAN)).collect();
            let names: Vec<String> = s.axes.iter().map(|a| a.path.path()).collect();
            let seed = query.seed;
            let (factors, s2) = match design.method {
                Method::Saltelli => {
                    let y: Vec<f64> =
                        kept.iter().flat_map(|&t| y_all[t * per..(t + 1) * per].iter().copied()).collect();
                    let d = design.dims;
                    let idx = sobol_indices(&y, d, design.second_order);
                    let conf = (query.bootstrap > 0)
                        .then(|| sobol_confidence(&y, d, design.second_order, query.bootstrap, seed));
                    let c = |f: &dyn Fn(&SobolIndices) -> f64| conf.as_ref().map_or(f64::NAN, f);
                    let factors = (0..d)
                        .map(|k| FactorResult {
                            name: names[k].clone(),
                            values: FactorValues::Sobol {
                                s1: idx.s1[k],
                                s1_conf: c(&|x| x.s1[k]),
                                st: idx.st[k],
                                st_conf: c(&|x| x.st[k]),
                            },
                        })
                        .collect();
                    let mut s2 = Vec::new();
                    if let Some(m) = &idx.s2 {
                        for j in 0..d {
                            for k in j + 1..d {
                                s2.push((j, k, m[j][k], c(&|x| x.s2.as_ref().expect("designed")[j][k])));
                            }
                        }
                    }
                    (factors, s2)
                }
                Method::Morris => {
                    let m = morris_measures(design, &y_all, &kept, query.bootstrap, seed);
                    let factors = m
                        .into_iter()
                        .zip(&names)
                        .map(|(v, n)| FactorResult { name: n.clone(), values: FactorValues::Morris(v) })
                        .collect();
                    (factors, vec![])
                }
            };
            groups.push(GroupResult {
                block: block.clone(),
                group,
                method: design.method,
                samples: design.samples,
                used: kept.len(),
                missing,
                factors,
                s2,
            });
        }
    }
    Ok(SensitivityResult { metric: query.metric.clone(), on_missing: query.on_missing, groups })
}

#[cfg(test)]
mod tests {
    use super::*;
    use wmr_scenario::sweep::design::Distribution;

    fn ishigami(x: &[f64]) -> f64 {
        let (a, b) = (7.0, 0.1);
        x[0].sin() + a * x[1].sin().powi(2) + b * x[2].powi(4) * x[0].sin()
    }

    fn on_pi(u: &[f64]) -> Vec<f64> {
        let d = Distribution::Uniform { low: -std::f64::consts::PI, high: std::f64::consts::PI };
        u.iter().map(|&v| d.map_unit(v)).collect()
    }

    #[test]
    fn ishigami_indices_match_the_analytic_values() {
        let n = 1 << 14;
        let design = Design::saltelli(n, 3, true, 11).unwrap();
        let y: Vec<f64> = (0..design.len()).map(|j| ishigami(&on_pi(&design.unit_row(j)))).collect();
        let idx = sobol_indices(&y, 3, true);
        eprintln!("Ishigami, N = {n}: S1 {:?}, ST {:?}", idx.s1, idx.st);
        let (s1, st) = ([0.3139, 0.4424, 0.0], [0.5576, 0.4424, 0.2437]);
        for k in 0..3 {
            assert!((idx.s1[k] - s1[k]).abs() < 0.01, "S1[{k}] = {} against {}", idx.s1[k], s1[k]);
            assert!((idx.st[k] - st[k]).abs() < 0.01, "ST[{k}] = {} against {}", idx.st[k], st[k]);
        }
        // S2: only x1–x3 interact (S13 = ST1 − S1 = 0.2437), S12 = S23 = 0.
        let s2 = idx.s2.unwrap();
        assert!((s2[0][2] - 0.2437).abs() < 0.03, "S13 = {}", s2[0][2]);
        assert!(s2[0][1].abs() < 0.03 && s2[1][2].abs() < 0.03, "{s2:?}");
        // The bootstrap half-widths cover the analytic values at this size.
        let conf = sobol_confidence(&y, 3, true, 200, 3);
        for k in 0..3 {
            assert!(conf.s1[k] > 0.0 && conf.s1[k] < 0.05, "{:?}", conf.s1);
            assert!((idx.st[k] - st[k]).abs() < 2.0 * conf.st[k] + 0.005, "{:?}", conf.st);
        }
        // First order only: the same A, B and AB rows give the same S1 and ST.
        let first = Design::saltelli(n, 3, false, 11).unwrap();
        let y1: Vec<f64> = (0..first.len()).map(|j| ishigami(&on_pi(&first.unit_row(j)))).collect();
        let idx1 = sobol_indices(&y1, 3, false);
        for k in 0..3 {
            assert!((idx1.s1[k] - idx.s1[k]).abs() < 0.01 && (idx1.st[k] - idx.st[k]).abs() < 0.01);
        }
    }

    #[test]
    fn morris_measures_rank_a_linear_function_by_its_slopes() {
        let design = Design::morris(30, 3, 4, 5).unwrap();
        // f = 3 x0 − 2 x1 + 0 x2 + x0·x1: μ0 ≈ 3.5, μ1 ≈ −1.5, x2 inert.
        let y: Vec<f64> = (0..design.len())
            .map(|j| {
                let x = design.unit_row(j);
                3.0 * x[0] - 2.0 * x[1] + x[0] * x[1]
            })
            .collect();
        let kept: Vec<usize> = (0..30).collect();
        let m = morris_measures(&design, &y, &kept, 100, 1);
        assert!(m[0].mu > 3.0 && m[0].mu < 4.0 && m[0].mu_star == m[0].mu, "{m:?}");
        assert!(m[1].mu < -1.0 && m[1].mu > -2.0 && m[1].mu_star == -m[1].mu, "{m:?}");
        assert_eq!((m[2].mu, m[2].mu_star, m[2].sigma), (0.0, 0.0, 0.0));
        // A purely linear factor has σ = 0 in x0 only through the interaction term.
        assert!(m[0].sigma > 0.0);
    }
}
