//! The Pareto fronts of a tuning table (`wmr pareto`): each controller's non-dominated
//! gain sets in two metrics, their hypervolumes against one reference point common to
//! all controllers, and which controller is best at each level of the second metric.
//!
//! A gain set is one evaluation of `wmr tune`: the rows of one controller (`block`), seed
//! (`generation`) and evaluation (`evaluation`), one per condition (`design_sample`). Its
//! value of a metric is the combination the tuning used (mean or worst over the
//! conditions), and it is feasible when every condition's run completed and met the
//! tuning's constraints. The front of a controller is the non-dominated set of its
//! feasible gain sets, both metrics made "lower is better" by their directions.
//!
//! The hypervolume of a front is the area it dominates up to the reference point; the
//! common reference point is, in each metric, the worst value over the union of all the
//! fronts plus a tenth of the union's range (so that every front's extreme points count),
//! unless one is given.
//!
//! At a level `b` of the second metric, a controller attains the least first metric
//! among its front points whose second metric is at most `b`; [`Comparison`] gives, over
//! the union's range of the second metric, which controller attains the least and by how
//! much — "at equal chattering, which controller has the lower error".

use std::collections::BTreeMap;

use wmr_optim::pareto::{hypervolume, non_dominated};
use wmr_store::table::ResultsTable;

use wmr_scenario::params::ParamRef;

use crate::analysis::query::{Direction, direction, not_a_metric};
use crate::run::rows::param_columns;
use crate::search::tune::{Aggregate, Constraint};

/// Why the fronts of a table cannot be computed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ParetoError(pub String);

/// One gain set on a front.
#[derive(Debug, Clone, PartialEq)]
pub struct FrontPoint {
    /// The two metrics' combined values, as in the table (not negated).
    pub values: [f64; 2],
    /// The run index of its first row.
    pub index: u64,
    /// Its seed number and evaluation.
    pub seed: u64,
    /// Its evaluation number within its seed's search.
    pub evaluation: u64,
    /// The controller's own gains, as (parameter path, value).
    pub gains: Vec<(String, f64)>,
}

/// One controller's front.
#[derive(Debug, Clone, PartialEq)]
pub struct Front {
    /// The controller (`block`).
    pub preset: String,
    /// Its non-dominated feasible gain sets, in increasing first metric (for a
    /// lower-is-better first metric).
    pub points: Vec<FrontPoint>,
    /// Gain sets evaluated.
    pub evaluated: usize,
    /// Of which feasible.
    pub feasible: usize,
    /// Its hypervolume against [`Fronts::reference`].
    pub hypervolume: f64,
}

/// Which controller attains the least first metric over a range of the second.
#[derive(Debug, Clone, PartialEq)]
pub struct Stretch {
    /// The range of the second metric, `[from, to]`.
    pub from: f64,
    /// Its upper end.
    pub to: f64,
    /// The controller best there.
    pub preset: String,
}

/// What the fronts say about each other.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    /// The stretches of the second metric and who is best on each, in increasing order.
    pub stretches: Vec<Stretch>,
    /// At the middle level of the second metric (the median of the union's front
    /// points), each controller's attainable first metric (`None`: none of its front
    /// points is that low in the second metric).
    pub at_level: (f64, Vec<(String, Option<f64>)>),
}

/// The fronts of a table.
#[derive(Debug, Clone, PartialEq)]
pub struct Fronts {
    /// The two metrics.
    pub metrics: [String; 2],
    /// Their directions.
    pub directions: [Direction; 2],
    /// The reference point of the hypervolumes, in the table's values.
    pub reference: [f64; 2],
    /// One front per controller, in the tuning's order.
    pub fronts: Vec<Front>,
    /// How the fronts compare.
    pub comparison: Comparison,
}

fn signed(v: f64, d: Direction) -> f64 {
    match d {
        Direction::Lower => v,
        Direction::Higher => -v,
    }
}

/// The fronts of the tuning table `table` in `metrics` (default: the tuning's Pareto
/// pair, or its objective and `chatter_right`), with the hypervolume `reference` if
/// given (in the table's values).
pub fn fronts(
    table: &ResultsTable,
    metrics: Option<[String; 2]>,
    reference: Option<[f64; 2]>,
) -> Result<Fronts, ParetoError> {
    let name = table.display_name();
    let Some(record) = table.manifest.tune() else {
        return Err(ParetoError(format!(
            "{name}: not a table of `wmr tune` (it was made by {})",
            table.manifest.kind.command()
        )));
    };
    let metrics =
        metrics.or_else(|| record.pareto.clone()).unwrap_or([record.objective.clone(), "chatter_right".into()]);
    if metrics[0] == metrics[1] {
        return Err(ParetoError(format!("--metrics {0},{0}: expected two different metrics", metrics[0])));
    }
    let mut directions = [Direction::Lower; 2];
    let mut columns = Vec::new();
    for (k, m) in metrics.iter().enumerate() {
        directions[k] =
            direction(m).ok_or_else(|| ParetoError(format!("{name}: `{m}` is not a metric{}", not_a_metric(m))))?;
        columns.push(table.float(m).ok_or_else(|| ParetoError(format!("{name}: no column `{m}`")))?);
    }
    let aggregate = match record.aggregate.as_str() {
        "worst" => Aggregate::Worst,
        _ => Aggregate::Mean,
    };
    let mut constraints = Vec::new();
    for c in &record.constraints {
        if let Some(c) = Constraint::parse(&name, c).map_err(|e| ParetoError(e.0))? {
            let column = table.float(&c.metric).ok_or_else(|| {
                ParetoError(format!("{name}: no column `{}` for the constraint {}", c.metric, c.describe()))
            })?;
            constraints.push((c, column));
        }
    }
    let (Some(seed), Some(evaluation), Some(condition)) =
        (table.uint("generation"), table.uint("evaluation"), table.uint("design_sample"))
    else {
        return Err(ParetoError(format!("{name}: no generation, evaluation and design_sample columns")));
    };
    let conditions = record.conditions.len().max(1);
    // Each controller's own gains, as (path, column): the first column of the path (a
    // vector gain written whole moves its elements together).
    let own_gains: Vec<Vec<(String, String)>> = record
        .presets
        .iter()
        .map(|p| {
            record
                .gains
                .iter()
                .filter(|g| &g.preset == p)
                .filter_map(|g| {
                    let param = ParamRef::parse(&g.path).ok()?;
                    let column = param_columns(&[param]).into_iter().next()?.name;
                    Some((g.path.clone(), column))
                })
                .collect()
        })
        .collect();

    // Gain sets: rows by (controller, seed, evaluation), in table order.
    let mut sets: BTreeMap<(usize, u64, u64), Vec<usize>> = BTreeMap::new();
    for i in 0..table.len() {
        let block = table.text_at("block", i);
        let Some(p) = record.presets.iter().position(|p| p == block) else { continue };
        let (Some(s), Some(e)) = (seed[i], evaluation[i]) else { continue };
        sets.entry((p, s, e)).or_default().push(i);
    }
    let mut fronts: Vec<Front> = record
        .presets
        .iter()
        .map(|p| Front { preset: p.clone(), points: Vec::new(), evaluated: 0, feasible: 0, hypervolume: 0.0 })
        .collect();
    let mut candidates: Vec<Vec<FrontPoint>> = vec![Vec::new(); record.presets.len()];
    for ((p, s, e), rows) in &sets {
        fronts[*p].evaluated += 1;
        // A gain set missing a condition's row (an interrupted tuning) is not judged.
        let mut by_condition: Vec<Option<usize>> = vec![None; conditions];
        for &i in rows {
            if let Some(c) = condition[i].map(|c| c as usize).filter(|&c| c < conditions) {
                by_condition[c] = Some(i);
            }
        }
        let Some(rows): Option<Vec<usize>> = by_condition.into_iter().collect() else { continue };
        let ok = rows.iter().all(|&i| table.status(i) == "ok");
        let meets = constraints.iter().all(|(c, column)| rows.iter().all(|&i| c.excess(column[i]) <= 0.0));
        if !(ok && meets) {
            continue;
        }
        let mut values = [0.0; 2];
        let mut complete = true;
        for k in 0..2 {
            let v: Option<Vec<f64>> = rows.iter().map(|&i| columns[k][i].filter(|x| x.is_finite())).collect();
            match v {
                Some(v) => values[k] = aggregate.combine(&v, directions[k]),
                None => complete = false,
            }
        }
        if !complete {
            continue;
        }
        fronts[*p].feasible += 1;
        let first = rows[0];
        candidates[*p].push(FrontPoint {
            values,
            index: table.index(first),
            seed: *s,
            evaluation: *e,
            gains: own_gains[*p]
                .iter()
                .filter_map(|(path, c)| table.column(c)?.number(first).map(|v| (path.clone(), v)))
                .collect(),
        });
    }
    for (front, points) in fronts.iter_mut().zip(candidates) {
        let min: Vec<[f64; 2]> =
            points.iter().map(|q| [signed(q.values[0], directions[0]), signed(q.values[1], directions[1])]).collect();
        let mut keep: Vec<FrontPoint> = non_dominated(&min).into_iter().map(|k| points[k].clone()).collect();
        keep.sort_by(|a, b| {
            signed(a.values[0], directions[0])
                .total_cmp(&signed(b.values[0], directions[0]))
                .then(a.index.cmp(&b.index))
        });
        keep.dedup_by(|a, b| a.values == b.values);
        front.points = keep;
    }

    // The common reference point.
    let all: Vec<[f64; 2]> = fronts
        .iter()
        .flat_map(|f| f.points.iter().map(|q| [signed(q.values[0], directions[0]), signed(q.values[1], directions[1])]))
        .collect();
    let reference_min = match reference {
        Some(r) => [signed(r[0], directions[0]), signed(r[1], directions[1])],
        None => {
            let mut r = [0.0; 2];
            for (k, rk) in r.iter_mut().enumerate() {
                let worst = all.iter().map(|q| q[k]).fold(f64::NEG_INFINITY, f64::max);
                let best = all.iter().map(|q| q[k]).fold(f64::INFINITY, f64::min);
                *rk = if all.is_empty() { 0.0 } else { worst + 0.1 * (worst - best).max(worst.abs() * 1e-9) };
            }
            r
        }
    };
    for f in &mut fronts {
        let pts: Vec<[f64; 2]> =
            f.points.iter().map(|q| [signed(q.values[0], directions[0]), signed(q.values[1], directions[1])]).collect();
        f.hypervolume = hypervolume(&pts, reference_min);
    }
    let reference = [signed(reference_min[0], directions[0]), signed(reference_min[1], directions[1])];
    let comparison = compare_fronts(&fronts, directions);
    Ok(Fronts { metrics, directions, reference, fronts, comparison })
}

/// The least first metric `front` attains with its second metric at most `level` (in
/// minimised units).
fn attainable(front: &Front, level: f64, directions: [Direction; 2]) -> Option<f64> {
    front
        .points
        .iter()
        .filter(|q| signed(q.values[1], directions[1]) <= level)
        .map(|q| signed(q.values[0], directions[0]))
        .reduce(f64::min)
}

/// The levels of the second metric at which the comparison of fronts asks who is best.
pub const COMPARISON_LEVELS: usize = 40;

/// Who is best at [`COMPARISON_LEVELS`] evenly spaced levels of the second metric over
/// the union's range, merged into stretches: a resolution of 1/40 of the range, so that
/// the reading names the stretches that matter, not every crossing of two fronts a hair
/// apart.
fn compare_fronts(fronts: &[Front], directions: [Direction; 2]) -> Comparison {
    let mut levels: Vec<f64> =
        fronts.iter().flat_map(|f| f.points.iter().map(|q| signed(q.values[1], directions[1]))).collect();
    levels.sort_by(f64::total_cmp);
    levels.dedup();
    let shown = |v: f64| signed(v, directions[1]);
    let mut stretches: Vec<Stretch> = Vec::new();
    if let (Some(&low), Some(&high)) = (levels.first(), levels.last()) {
        let n = if high > low { COMPARISON_LEVELS } else { 1 };
        for k in 0..n {
            let level = if n == 1 { high } else { low + (high - low) * (k + 1) as f64 / n as f64 };
            let from = if k == 0 { low } else { low + (high - low) * k as f64 / n as f64 };
            let best = fronts
                .iter()
                .filter_map(|f| attainable(f, level, directions).map(|v| (f, v)))
                .min_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(f, _)| f.preset.clone());
            let Some(best) = best else { continue };
            match stretches.last_mut() {
                Some(s) if s.preset == best => s.to = shown(level),
                _ => stretches.push(Stretch { from: shown(from), to: shown(level), preset: best }),
            }
        }
    }
    let middle = levels.get(levels.len() / 2).copied().unwrap_or(0.0);
    let at = fronts
        .iter()
        .map(|f| (f.preset.clone(), attainable(f, middle, directions).map(|v| signed(v, directions[0]))))
        .collect();
    Comparison { stretches, at_level: (signed(middle, directions[1]), at) }
}

impl Fronts {
    /// The sentences that read the comparison: at the middle level of the second metric,
    /// which controller has the least first metric and by how much; and over which
    /// ranges of the second metric each controller is best.
    pub fn reading(&self, label: &dyn Fn(&str) -> String) -> String {
        let [a, b] = &self.metrics;
        let number = |v: f64| wmr_store::table::format_number(format!("{v:.4e}").parse().unwrap_or(v));
        let mut out = Vec::new();
        let (level, at) = &self.comparison.at_level;
        let mut reached: Vec<(&String, f64)> = at.iter().filter_map(|(p, v)| v.map(|v| (p, v))).collect();
        reached.sort_by(|x, y| signed(x.1, self.directions[0]).total_cmp(&signed(y.1, self.directions[0])));
        if let [first, second, ..] = reached.as_slice() {
            let ratio = if first.1 != 0.0 { second.1 / first.1 } else { f64::INFINITY };
            out.push(format!(
                "At equal {b} of at most {}, {} has the lowest {a} ({}), {:.2}× lower than {} ({}).",
                number(*level),
                label(first.0),
                number(first.1),
                ratio,
                label(second.0),
                number(second.1)
            ));
        } else if let [only] = reached.as_slice() {
            out.push(format!(
                "At {b} of at most {}, only {} has a front point ({a} {}).",
                number(*level),
                label(only.0),
                number(only.1)
            ));
        }
        let unreached: Vec<String> = at.iter().filter(|(_, v)| v.is_none()).map(|(p, _)| label(p)).collect();
        if !unreached.is_empty() {
            out.push(format!("{} reach(es) no {b} that low.", unreached.join(", ")));
        }
        if !self.comparison.stretches.is_empty() {
            let parts: Vec<String> = self
                .comparison
                .stretches
                .iter()
                .map(|s| format!("{} for {b} from {} to {}", label(&s.preset), number(s.from), number(s.to)))
                .collect();
            out.push(format!(
                "The lowest {a} at a given {b} (read at {COMPARISON_LEVELS} levels over the fronts' range) is reached by {}.",
                parts.join("; ")
            ));
        }
        out.join(" ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn front(name: &str, points: &[[f64; 2]]) -> Front {
        Front {
            preset: name.into(),
            points: points
                .iter()
                .enumerate()
                .map(|(k, &values)| FrontPoint {
                    values,
                    index: k as u64,
                    seed: 0,
                    evaluation: k as u64,
                    gains: vec![],
                })
                .collect(),
            evaluated: points.len(),
            feasible: points.len(),
            hypervolume: 0.0,
        }
    }

    #[test]
    fn the_comparison_names_who_is_best_at_each_level() {
        // A: low error only at high chattering; B: better at low chattering.
        let a = front("a", &[[1.0, 10.0], [2.0, 5.0]]);
        let b = front("b", &[[1.5, 8.0], [3.0, 1.0]]);
        let c = compare_fronts(&[a, b], [Direction::Lower, Direction::Lower]);
        let who: Vec<(&str, f64, f64)> = c.stretches.iter().map(|s| (s.preset.as_str(), s.from, s.to)).collect();
        // Truly: only b below 5, a (2 < 3) from 5, b (1.5 < 2) from 8, a (1) at 10; read
        // at 40 levels 1 + 0.225 k over [1, 10], each stretch from the level before its
        // first.
        let at = |k: f64| 1.0 + 0.225 * k;
        let expected =
            [("b", 1.0, at(17.0)), ("a", at(17.0), at(31.0)), ("b", at(31.0), at(39.0)), ("a", at(39.0), 10.0)];
        assert_eq!(who.len(), expected.len(), "{who:?}");
        for (w, e) in who.iter().zip(&expected) {
            assert!(w.0 == e.0 && (w.1 - e.1).abs() < 1e-12 && (w.2 - e.2).abs() < 1e-12, "{who:?}");
        }
        assert_eq!(c.at_level.0, 8.0);
        assert_eq!(c.at_level.1, vec![("a".to_owned(), Some(2.0)), ("b".to_owned(), Some(1.5))]);
    }
}
