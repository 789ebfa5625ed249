//! The section of each chosen metric against each swept numeric parameter, per
//! controller: the median over the other axes with its inter-quartile band.

use super::*;

pub(crate) fn parameter_path(ctx: &Ctx<'_>, column: &str) -> String {
    ctx.table.manifest.parameter_columns.iter().find(|(c, _)| c == column).map_or_else(String::new, |(_, p)| p.clone())
}

/// True when two columns determine each other row by row (a zip, or the elements of a
/// vector set together): plotting both would show the same picture twice.
pub(crate) fn linked(a: &[Option<f64>], b: &[Option<f64>]) -> bool {
    let mut ab: HashMap<u64, u64> = HashMap::new();
    let mut ba: HashMap<u64, u64> = HashMap::new();
    a.iter().zip(b).all(|(x, y)| match (x, y) {
        (None, None) => true,
        (Some(x), Some(y)) => {
            *ab.entry(x.to_bits()).or_insert(y.to_bits()) == y.to_bits()
                && *ba.entry(y.to_bits()).or_insert(x.to_bits()) == x.to_bits()
        }
        _ => false,
    })
}

/// A swept numeric column with at least two values, and the columns that move with it.
pub(crate) struct Param<'a> {
    pub(crate) name: &'a str,
    pub(crate) values: &'a [Option<f64>],
    pub(crate) axis: Axis,
    pub(crate) followers: Vec<&'a str>,
}

/// Numeric swept columns with at least two values, one of each linked set.
pub(crate) fn numeric_parameters<'a>(ctx: &'a Ctx<'_>) -> Vec<Param<'a>> {
    let mut out: Vec<Param<'a>> = Vec::new();
    for c in ctx.table.parameter_columns() {
        let Some(v) = ctx.table.float(c) else { continue };
        let Some(axis) = Axis::of(v.iter().flatten().copied()) else { continue };
        let discrete = axis.edges.is_none() && axis.len() <= Axis::MAX_EXACT;
        // Few values: one-to-one means linked (a zip); many values (a random design):
        // only an identical column is (a scalar set on both elements of a vector).
        let same = |p: &Param<'_>| {
            if discrete && p.axis.edges.is_none() { linked(p.values, v) } else { p.values == v }
        };
        if let Some(p) = out.iter_mut().find(|p| same(p)) {
            p.followers.push(c);
            continue;
        }
        out.push(Param { name: c, values: v, axis, followers: Vec::new() });
    }
    out
}

/// What the runs of a worst-case table are, for the sections that summarise them.
pub(crate) const SEARCH_NOTE: &str = "<p class=\"note\">The runs of a worst-case table are the search's evaluations, dense \
     where it went and sparse elsewhere, not a design: the medians describe the faults it tried, not the box.</p>\n";

pub(crate) fn log_worthy(values: &[f64]) -> bool {
    let pos: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = pos.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    !pos.is_empty() && lo > 0.0 && hi / lo > 20.0
}

pub(crate) fn parameters(ctx: &Ctx<'_>, metrics: &[(String, Direction)]) -> String {
    let mut s = section_open("parameters");
    let params = numeric_parameters(ctx);
    if params.is_empty() {
        s.push_str("<p class=\"note\">The sweep varies no numeric parameter.</p>\n</section>\n");
        return s;
    }
    let _ = writeln!(
        s,
        "<p>For each swept parameter: the median of each metric over all other axes (line) and its inter-quartile \
         range (band), per controller, over the runs that completed. Parameters with many distinct values (random \
         designs) are grouped into {} equal-width bins.</p>{}",
        Axis::BINS,
        ctx.legend()
    );
    if worst::is_worst(ctx.table) {
        s.push_str(SEARCH_NOTE);
    }
    for Param { name, values, axis, followers } in &params {
        let path = parameter_path(ctx, name);
        let unit = parameter_unit(&path);
        let with = if followers.is_empty() {
            String::new()
        } else {
            format!(" <span class=\"note\">(moves together with {})</span>", escape(&followers.join(", ")))
        };
        let _ = writeln!(
            s,
            "<h3><code>{}</code> — <code>{}</code>{}{with}</h3>",
            escape(name),
            escape(&path),
            if unit.is_empty() { String::new() } else { format!(" ({})", escape(&unit)) }
        );
        s.push_str("<div class=\"charts\">");
        for (metric, _) in metrics {
            let Some(mv) = ctx.table.float(metric) else { continue };
            let mut chart = Chart {
                title: format!("{metric} vs {name}"),
                x_label: axis_label(name, &path),
                y_label: with_unit(metric, metric_unit(metric)),
                size: (420, 290),
                ..Chart::default()
            };
            let mut all = Vec::new();
            let mut diverged = 0;
            let mut references: Vec<String> = Vec::new();
            for p in &ctx.presets {
                let mut buckets: Vec<Vec<f64>> = vec![Vec::new(); axis.len()];
                for i in 0..ctx.table.len() {
                    if ctx.table.text_at("preset", i) != p {
                        continue;
                    }
                    let Some(k) = values[i].and_then(|x| axis.position(x)) else { continue };
                    if ctx.table.status(i) == "diverged" {
                        diverged += 1;
                    }
                    if let (true, Some(v)) = (ctx.ok(i), mv[i].filter(|v| !v.is_nan())) {
                        buckets[k].push(v);
                    }
                }
                let mut line = Vec::new();
                let mut band = Vec::new();
                for (k, b) in buckets.into_iter().enumerate() {
                    if b.is_empty() {
                        continue;
                    }
                    let b = sorted(b);
                    let (q1, q2, q3) = (quantile(&b, 0.25), quantile(&b, 0.5), quantile(&b, 0.75));
                    all.extend([q1, q2, q3]);
                    line.push((axis.centers[k], q2));
                    band.push((axis.centers[k], q1, q3));
                }
                if line.is_empty() {
                    continue;
                }
                if line.len() == 1 && axis.len() > 1 {
                    // A controller this parameter does not move (an integral controller on
                    // a fractional axis): its median as a reference line across the axis,
                    // not a point at the one value it resolves to.
                    let (first, last) = (axis.centers[0], axis.centers[axis.len() - 1]);
                    let level = line[0].1;
                    chart.lines.push(Line {
                        dashed: true,
                        width: 1,
                        ..Line::new(vec![(first, level), (last, level)], ctx.colour(p))
                    });
                    references.push(preset_label(p));
                    continue;
                }
                chart.bands.push(Band { points: band, colour: ctx.colour(p) });
                chart.lines.push(Line { markers: true, ..Line::new(line, ctx.colour(p)) });
            }
            chart.log_y = log_worthy(&all);
            let mut caption = if diverged > 0 {
                format!("{diverged} diverged runs have no value and are not drawn; see the heatmaps")
            } else {
                String::new()
            };
            if !references.is_empty() {
                if !caption.is_empty() {
                    caption.push_str("; ");
                }
                caption.push_str(&format!(
                    "dashed: the median of {}, for which the table does not vary {name}",
                    references.join(", ")
                ));
            }
            let _ =
                write!(s, "<figure>{}<figcaption>{}</figcaption></figure>", chart::render(&chart), escape(&caption));
        }
        s.push_str("</div>\n");
    }
    s.push_str("</section>\n");
    s
}
