//! The paper-style tables, as tables of real runs: per controller and reference one run,
//! chosen by a stated rule (the smallest sum of its ranks on the table's six errors among
//! that controller's runs on that reference), with its parameters, its errors and beside
//! them what it costs (effort, peak torque, chattering) and how fast it settles. The
//! columns' separate optima, which in general come from different runs, follow as a
//! second, labelled table; and per reference two scatters show every run's error against
//! its chattering and its peak torque, each controller's non-dominated runs joined.

use super::*;
use crate::chart::{Chart, Line, render};
use wmr_optim::pareto::non_dominated;
use wmr_store::table::Cell;

/// The columns shown beside the errors of a whole-run and of a post-fault table.
const COSTS: [&str; 5] = ["convergence_time", "effort", "tau_peak", "chatter_right", "chatter_left"];
const COSTS_POST: [&str; 5] = ["recovery_time", "pos_err_max_post", "tau_peak", "chatter_right", "chatter_left"];

/// Per (trajectory, preset): the `ok` run with every one of `metrics` whose ranks on
/// them among the group's such runs sum to the least (rank = 1 + the number of runs
/// strictly better; ties of the sum go to the lower row). Groups without such a run are
/// absent.
pub(crate) fn chosen_runs(ctx: &Ctx<'_>, metrics: &[&str]) -> HashMap<(String, String), usize> {
    let columns: Vec<(&[Option<f64>], Direction)> = metrics
        .iter()
        .filter_map(|m| Some((ctx.table.float(m)?, query::direction(m).unwrap_or(Direction::Lower))))
        .collect();
    if columns.len() != metrics.len() {
        return HashMap::new();
    }
    let mut groups: HashMap<(String, String), Vec<usize>> = HashMap::new();
    for i in 0..ctx.table.len() {
        let complete = columns.iter().all(|(c, _)| c[i].is_some_and(f64::is_finite));
        if ctx.ok(i) && complete {
            let key = (ctx.table.text_at("trajectory", i).to_owned(), ctx.table.text_at("preset", i).to_owned());
            groups.entry(key).or_default().push(i);
        }
    }
    groups
        .into_iter()
        .map(|(key, rows)| {
            let mut sums = vec![0usize; rows.len()];
            for (column, dir) in &columns {
                // Lower-is-better keys: a value's rank is 1 + the count of keys below it.
                let key = |i: usize| {
                    let v = column[i].expect("complete rows only");
                    if *dir == Direction::Lower { v } else { -v }
                };
                let mut sorted: Vec<f64> = rows.iter().map(|&i| key(i)).collect();
                sorted.sort_by(f64::total_cmp);
                for (k, &i) in rows.iter().enumerate() {
                    sums[k] += 1 + sorted.partition_point(|&s| s < key(i));
                }
            }
            let best = (0..rows.len()).min_by_key(|&k| (sums[k], rows[k])).expect("a group has a row");
            (key, rows[best])
        })
        .collect()
}

/// The swept parameters of row `i` that have a value, as `column = value` pairs.
fn parameters_of(ctx: &Ctx<'_>, i: usize) -> String {
    let pairs: Vec<String> = ctx
        .table
        .parameter_columns()
        .into_iter()
        .filter_map(|c| {
            let cell = ctx.table.column(c)?.cell(i);
            let text = cell.to_string();
            (!matches!(cell, Cell::Null)).then(|| format!("{c} = {text}"))
        })
        .collect();
    if pairs.is_empty() { "defaults".to_owned() } else { pairs.join("\n") }
}

/// A cell with the value shortened and, in its title, exactly.
fn cell(v: Option<f64>, best: bool) -> String {
    match v {
        Some(v) => format!("<td{} title=\"{v:e}\">{}</td>", if best { " class=\"best\"" } else { "" }, short(v)),
        None => "<td>—</td>".to_owned(),
    }
}

/// The best of `values` by `metric`'s direction.
fn best_of(metric: &str, values: impl Iterator<Item = f64>) -> Option<f64> {
    let dir = query::direction(metric).unwrap_or(Direction::Lower);
    values.reduce(|a, b| if dir.better(b, a) { b } else { a })
}

pub(crate) fn paper_table(ctx: &Ctx<'_>, id: &str, metrics: &[&str], window: &str) -> String {
    let costs: &[&str] = if id.ends_with("-post") { &COSTS_POST } else { &COSTS };
    let mut s = section_open(id);
    let _ = writeln!(
        s,
        "<p>One run of each controller on each reference, errors {window}: the run whose ranks on the six errors \
         among that controller's runs on that reference sum to the least — a run good on all six, not the best \
         on one. Beside the errors, what it costs and how fast it settles. The best value of each column is \
         marked ▼ (lower is better); the last column counts the error columns a controller wins.</p>"
    );
    let chosen = chosen_runs(ctx, metrics);
    let value = |m: &str, i: usize| ctx.table.float(m).and_then(|c| c[i]);
    let all: Vec<&str> = metrics.iter().chain(costs).copied().collect();
    for t in &ctx.trajectories {
        let rows: Vec<(&String, usize)> =
            ctx.presets.iter().filter_map(|p| chosen.get(&(t.clone(), p.clone())).map(|&i| (p, i))).collect();
        if rows.is_empty() {
            continue;
        }
        let _ = writeln!(s, "<h3>{}</h3>", escape(t));
        s.push_str("<div class=\"wide\"><table class=\"results chosen\"><tr><th>controller</th><th>run</th>");
        for m in &all {
            let _ = write!(s, "<th>{} ({})</th>", escape(m), escape(metric_unit(m)));
        }
        s.push_str("<th>error columns won</th><th>parameters</th></tr>\n");
        let winners: Vec<Option<f64>> =
            all.iter().map(|m| best_of(m, rows.iter().filter_map(|&(_, i)| value(m, i)))).collect();
        let won: Vec<usize> = rows
            .iter()
            .map(|&(_, i)| metrics.iter().zip(&winners).filter(|(m, w)| w.is_some() && value(m, i) == **w).count())
            .collect();
        let most = won.iter().copied().max().unwrap_or(0);
        for (&(p, i), won) in rows.iter().zip(won) {
            let cells: String =
                all.iter().zip(&winners).map(|(m, w)| cell(value(m, i), w.is_some() && value(m, i) == *w)).collect();
            let _ = writeln!(
                s,
                "<tr><td><span class=\"swatch\" style=\"border-top: 3px solid {}\"></span>{}</td><td class=\"run\">#{}</td>{cells}<td class=\"{}\">{won} / {}</td><td class=\"params\">{}</td></tr>",
                hex(ctx.colour(p)),
                escape(&preset_label(p)),
                ctx.table.index(i),
                if won == most && won > 0 { "winner" } else { "" },
                metrics.len(),
                escape(&parameters_of(ctx, i)).replace('\n', "<br>"),
            );
        }
        s.push_str("</table></div>\n");
    }
    s.push_str(&column_optima(ctx, metrics));
    s.push_str(&tradeoffs(ctx, metrics[0], &chosen));
    s.push_str("</section>\n");
    s
}

/// The second table: each column's own optimum over a controller's runs — cells of one
/// row in general from different runs, and labelled so.
fn column_optima(ctx: &Ctx<'_>, metrics: &[&str]) -> String {
    let mut s = String::from(
        "<details><summary>Each column's own best (cells of one row come from different runs)</summary>\n\
         <p class=\"note\">Per controller and reference, the best value of each column over all its runs — \
         an optimistic envelope that no single run need reach; the table above shows real runs.</p>\n",
    );
    let bests: Vec<HashMap<(String, String), f64>> = metrics.iter().map(|m| best_by_group(ctx, m)).collect();
    for t in &ctx.trajectories {
        let _ = write!(s, "<h4>{}</h4><table class=\"results optima\"><tr><th>controller</th>", escape(t));
        for m in metrics {
            let _ = write!(s, "<th>{} ({})</th>", escape(m), escape(metric_unit(m)));
        }
        s.push_str("</tr>\n");
        let winners: Vec<Option<f64>> = metrics
            .iter()
            .zip(&bests)
            .map(|(m, b)| best_of(m, ctx.presets.iter().filter_map(|p| b.get(&(t.clone(), p.clone())).copied())))
            .collect();
        for p in &ctx.presets {
            let cells: String = bests
                .iter()
                .zip(&winners)
                .map(|(b, w)| {
                    let v = b.get(&(t.clone(), p.clone())).copied();
                    cell(v, v.is_some() && v == *w)
                })
                .collect();
            let _ = writeln!(s, "<tr><td>{}</td>{cells}</tr>", escape(&preset_label(p)));
        }
        s.push_str("</table>\n");
    }
    s.push_str("</details>\n");
    s
}

/// Lightens `c` towards white by `f` (0: unchanged, 1: white).
fn lighten((r, g, b): (u8, u8, u8), f: f64) -> (u8, u8, u8) {
    let mix = |c: u8| (f64::from(c) + (255.0 - f64::from(c)) * f).round() as u8;
    (mix(r), mix(g), mix(b))
}

/// Per reference: `error` against chattering and against peak torque, every `ok` run a
/// light dot, each controller's non-dominated runs joined in its colour, its chosen run
/// (the table's) a black dot.
fn tradeoffs(ctx: &Ctx<'_>, error: &str, chosen: &HashMap<(String, String), usize>) -> String {
    let Some(e) = ctx.table.float(error) else { return String::new() };
    let mut s = format!(
        "<h3>The trade-off: {} against chattering and peak torque</h3>\n<p>Every completed run is a light dot; \
         each controller's non-dominated runs (no other run of it has both less error and less chattering, or \
         torque) are joined, and the run of the table above is the black dot. A controller whose line lies below and \
         left of another's is better at every level of cost.</p>\n{}",
        escape(error),
        ctx.legend()
    );
    let log = e.iter().flatten().all(|v| *v > 0.0);
    let spans_decades = |c: &[Option<f64>]| {
        let v: Vec<f64> = c.iter().flatten().copied().filter(|v| v.is_finite()).collect();
        let (lo, hi) = v.iter().fold((f64::INFINITY, 0f64), |(lo, hi), &x| (lo.min(x), hi.max(x)));
        lo > 0.0 && hi / lo > 100.0
    };
    for t in &ctx.trajectories {
        s.push_str("<div class=\"charts\">");
        for cost in ["chatter_right", "tau_peak"] {
            let Some(c) = ctx.table.float(cost) else { continue };
            let mut lines = Vec::new();
            let mut rings = Vec::new();
            for p in &ctx.presets {
                let rows: Vec<usize> = (0..ctx.table.len())
                    .filter(|&i| {
                        ctx.ok(i) && ctx.table.text_at("trajectory", i) == t && ctx.table.text_at("preset", i) == p
                    })
                    .filter(|&i| e[i].is_some_and(f64::is_finite) && c[i].is_some_and(f64::is_finite))
                    .collect();
                let points: Vec<(f64, f64)> = rows.iter().map(|&i| (c[i].unwrap(), e[i].unwrap())).collect();
                if points.is_empty() {
                    continue;
                }
                let colour = ctx.colour(p);
                lines.push(Line { width: 0, markers: true, ..Line::new(points.clone(), lighten(colour, 0.6)) });
                let pairs: Vec<[f64; 2]> = points.iter().map(|&(x, y)| [x, y]).collect();
                let front: Vec<(f64, f64)> = non_dominated(&pairs).into_iter().map(|k| points[k]).collect();
                lines.push(Line { width: 2, markers: true, ..Line::new(front, colour) });
                if let Some(&i) = chosen.get(&(t.clone(), p.clone()))
                    && let (Some(x), Some(y)) = (c[i], e[i])
                {
                    rings.push(Line { width: 0, markers: true, ..Line::new(vec![(x, y)], (0, 0, 0)) });
                }
            }
            if lines.is_empty() {
                continue;
            }
            lines.extend(rings);
            let svg = render(&Chart {
                title: format!("{t}: {error} against {cost}"),
                x_label: format!("{cost} ({})", metric_unit(cost)),
                y_label: format!("{error} ({})", metric_unit(error)),
                lines,
                log_y: log,
                log_x: spans_decades(c),
                size: (420, 300),
                ..Chart::default()
            });
            let _ = write!(
                s,
                "<figure>{svg}<figcaption>{}</figcaption></figure>",
                escape(&format!("{t}: each dot a run; lines join each controller's non-dominated runs"))
            );
        }
        s.push_str("</div>\n");
    }
    s
}

#[cfg(test)]
mod tests {
    use wmr_optim::pareto::non_dominated;

    #[test]
    fn the_front_keeps_exactly_the_points_nothing_beats_on_both() {
        let points = [[1.0, 5.0], [2.0, 3.0], [2.5, 4.0], [3.0, 1.0], [0.5, 9.0], [3.0, 2.0], [4.0, 1.0]];
        let front = non_dominated(&points);
        assert_eq!(front, [4, 0, 1, 3]);
        for (k, p) in points.iter().enumerate() {
            let dominated = points.iter().any(|q| q[0] <= p[0] && q[1] <= p[1] && q != p);
            assert_eq!(!dominated, front.contains(&k), "{p:?}");
        }
    }
}
