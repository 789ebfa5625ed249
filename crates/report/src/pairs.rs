//! The heatmap section: the first chosen metric over each pair of swept numeric
//! parameters, per controller (median per cell, viridis, diverged runs hatched).

use super::*;

pub(crate) fn heatmaps(ctx: &mut Ctx<'_>, metrics: &[(String, Direction)], max: usize) -> String {
    let mut s = section_open("heatmaps");
    let params = numeric_parameters(ctx);
    let names: Vec<String> = metrics.iter().map(|(m, _)| format!("<code>{}</code>", escape(m))).collect();
    let mut intro = String::new();
    let _ = writeln!(
        intro,
        "<p>The median of {} over the other axes, per controller and reference, for each pair of swept numeric \
         parameters (viridis: dark is low; the best cell is outlined; values above the colour bar's top are drawn in its top colour). \
         <span class=\"hatch all\"></span>every run of the cell diverged \
         <span class=\"hatch some\"></span>some runs diverged (hatching over the colour of the others) \
         <span class=\"hatch none\"></span>no run.</p>",
        names.join(", ")
    );
    let mut drawn = 0;
    let mut skipped = 0;
    let mut html = String::new();
    for a in 0..params.len() {
        for b in a + 1..params.len() {
            for p in &ctx.presets {
                for t in &ctx.trajectories {
                    for (metric, direction) in metrics {
                        let Some(mv) = ctx.table.float(metric) else { continue };
                        let (an, av, ax) = (params[a].name, params[a].values, &params[a].axis);
                        let (bn, bv, bx) = (params[b].name, params[b].values, &params[b].axis);
                        let rows: Vec<usize> = (0..ctx.table.len())
                            .filter(|&i| ctx.table.text_at("preset", i) == p && ctx.table.text_at("trajectory", i) == t)
                            .filter(|&i| av[i].is_some() && bv[i].is_some())
                            .collect();
                        let pairs: Vec<(Option<usize>, Option<usize>)> = rows
                            .iter()
                            .map(|&i| (ax.position(av[i].unwrap_or(f64::NAN)), bx.position(bv[i].unwrap_or(f64::NAN))))
                            .collect();
                        let mut xs: Vec<usize> = pairs.iter().filter_map(|p| p.0).collect();
                        let mut ys: Vec<usize> = pairs.iter().filter_map(|p| p.1).collect();
                        let mut both: Vec<(usize, usize)> = pairs.iter().filter_map(|&(x, y)| Some((x?, y?))).collect();
                        xs.sort_unstable();
                        xs.dedup();
                        ys.sort_unstable();
                        ys.dedup();
                        both.sort_unstable();
                        both.dedup();
                        if xs.len() < 2 || ys.len() < 2 {
                            continue;
                        }
                        if ax.edges.is_none() && bx.edges.is_none() && both.len() == xs.len() && both.len() == ys.len()
                        {
                            continue; // linked for this controller: a line, not a map
                        }
                        if drawn >= max {
                            skipped += 1;
                            continue;
                        }
                        let mut values: Vec<Vec<Vec<f64>>> = vec![vec![Vec::new(); ax.len()]; bx.len()];
                        let mut cells = vec![vec![HeatCell::default(); ax.len()]; bx.len()];
                        for (&i, &(x, y)) in rows.iter().zip(&pairs) {
                            let (Some(x), Some(y)) = (x, y) else { continue };
                            cells[y][x].runs += 1;
                            if ctx.table.status(i) == "diverged" {
                                cells[y][x].diverged += 1;
                            }
                            if let (true, Some(v)) = (ctx.ok(i), mv[i].filter(|v| !v.is_nan())) {
                                values[y][x].push(v);
                            }
                        }
                        for (y, row) in values.into_iter().enumerate() {
                            for (x, v) in row.into_iter().enumerate() {
                                if !v.is_empty() {
                                    cells[y][x].value = Some(quantile(&sorted(v), 0.5));
                                }
                            }
                        }
                        let rival = rival(ctx, p, t, metric, *direction);
                        let (pa, pb) = (parameter_path(ctx, an), parameter_path(ctx, bn));
                        let map = Heatmap {
                            title: format!("{} — {metric}, {t}", preset_label(p)),
                            x_ticks: ax.labels.clone(),
                            y_ticks: bx.labels.clone(),
                            x_label: axis_label(an, &pa),
                            y_label: axis_label(bn, &pb),
                            value_label: with_unit(metric, metric_unit(metric)),
                            cells,
                            lower_is_better: *direction == Direction::Lower,
                            reference: rival.as_ref().map(|r| r.1),
                        };
                        let div: usize = map.cells.iter().flatten().map(|c| c.diverged).sum();
                        let runs: usize = map.cells.iter().flatten().map(|c| c.runs).sum();
                        let _ = write!(
                        html,
                        "<figure>{}<figcaption>{} runs, {} diverged{}</figcaption></figure>",
                        heatmap::render(&map, drawn),
                        runs,
                        div,
                        rival.map_or_else(String::new, |(name, v)| format!(
                            "; • better than {}'s median over its runs on the {t} ({}), the best integral controller there",
                            escape(&preset_label(&name)),
                            format_number(v)
                        )),
                    );
                        drawn += 1;
                    }
                }
            }
        }
    }
    if drawn == 0 {
        s.push_str("<p class=\"note\">No two swept numeric parameters vary independently for one controller.</p>\n");
    } else {
        s.push_str(&intro);
        if worst::is_worst(ctx.table) {
            s.push_str(SEARCH_NOTE);
        }
        let _ = writeln!(s, "<div class=\"charts\">{html}</div>");
    }
    if skipped > 0 {
        let note = format!("{skipped} more heatmaps left out (at most {max})");
        let _ = writeln!(s, "<p class=\"note\">{}.</p>", escape(&note));
        ctx.notes.push(note);
    }
    s.push_str("</section>\n");
    s
}
