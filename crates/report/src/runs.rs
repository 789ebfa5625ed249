//! The sections of re-simulated runs: the fault response of each controller's best run
//! on each reference, and the paper's figure set for chosen runs.

use super::*;

/// The yardstick of a fractional controller's heatmap cell on reference `trajectory`:
/// the integral controller with the best median of `metric` over its `ok` runs there, and
/// that median; `None` for an integral-surface preset.
pub(crate) fn rival(
    ctx: &Ctx<'_>,
    preset: &str,
    trajectory: &str,
    metric: &str,
    direction: Direction,
) -> Option<(String, f64)> {
    let fractional = |name: &str| Preset::from_name(name).map(|p| p.surface == wmr_controller::SurfaceKind::Fractional);
    if fractional(preset) != Some(true) {
        return None;
    }
    let values = ctx.table.float(metric)?;
    ctx.presets
        .iter()
        .filter(|p| fractional(p) == Some(false))
        .filter_map(|p| {
            let v: Vec<f64> = (0..ctx.table.len())
                .filter(|&i| ctx.ok(i) && ctx.table.text_at("preset", i) == p.as_str())
                .filter(|&i| ctx.table.text_at("trajectory", i) == trajectory)
                .filter_map(|i| values[i].filter(|x| !x.is_nan()))
                .collect();
            (!v.is_empty()).then(|| (p.clone(), quantile(&sorted(v), 0.5)))
        })
        .reduce(|a, b| if direction.better(b.1, a.1) { b } else { a })
}

/// The best `ok` row by `metric` among `rows`.
pub(crate) fn best_row(ctx: &Ctx<'_>, rows: impl Iterator<Item = usize>, metric: &str, worst: bool) -> Option<usize> {
    let v = ctx.table.float(metric)?;
    let dir = query::direction(metric).unwrap_or(Direction::Lower);
    rows.filter(|&i| ctx.ok(i))
        .filter_map(|i| v[i].filter(|x| !x.is_nan()).map(|x| (i, x)))
        .reduce(|a, b| if dir.better(b.1, a.1) != worst && b.1 != a.1 { b } else { a })
        .map(|(i, _)| i)
}

pub(crate) fn choose_runs(
    ctx: &Ctx<'_>,
    tokens: &[String],
    metric: &(String, Direction),
) -> Result<Vec<(String, usize)>, ReportError> {
    let mut out = Vec::new();
    for token in tokens {
        let t = token.trim();
        let row = match t {
            "best" | "worst" => match best_row(ctx, 0..ctx.table.len(), &metric.0, t == "worst") {
                Some(r) => r,
                None => continue,
            },
            _ => {
                let by_index = t.strip_prefix('#').and_then(|n| n.parse::<u64>().ok());
                let found = match by_index {
                    Some(n) => replay::row_of_index(ctx.table, n).ok(),
                    None => replay::row_of_run_id(ctx.table, t).ok(),
                };
                found.ok_or_else(|| ReportError::UnknownRun { token: t.to_owned(), table: ctx.table.display_name() })?
            }
        };
        let why = match t {
            "best" => format!("best by {}", metric.0),
            "worst" => format!("worst completed run by {}", metric.0),
            _ => format!("run {t}"),
        };
        if !out.iter().any(|(_, r)| *r == row) {
            out.push((why, row));
        }
    }
    Ok(out)
}

pub(crate) fn fault_marker(s: &Scenario) -> Vec<(f64, String)> {
    if s.fault.enabled && s.fault.onset < s.solver.duration {
        vec![(s.fault.onset, "fault".into())]
    } else {
        Vec::new()
    }
}

pub(crate) fn fault_response(ctx: &mut Ctx<'_>) -> String {
    let mut s = section_open("fault-response");
    let metric = if ctx.table.float("ise_x_post").is_some() { "ise_x_post" } else { "ise_x" };
    let _ = writeln!(
        s,
        "<p>For each reference, the best run of each controller by <code>{metric}</code>, re-simulated: the position \
         error √(e_x² + e_y²) and the right-wheel torque τ1 from 1 s before to 5 s after the fault onset (dashed red line).</p>{}",
        ctx.legend()
    );
    let trajectories = ctx.trajectories.clone();
    let presets = ctx.presets.clone();
    for t in &trajectories {
        let mut err = Chart {
            title: format!("position error, {t}"),
            x_label: "t (s)".into(),
            y_label: "‖e‖ (m)".into(),
            size: (620, 300),
            ..Chart::default()
        };
        let mut torque = Chart {
            title: format!("right-wheel torque τ1, {t}"),
            x_label: "t (s)".into(),
            y_label: "τ1 (N·m)".into(),
            size: (620, 300),
            ..Chart::default()
        };
        let mut chosen_rows: Vec<(String, usize)> = Vec::new();
        for p in &presets {
            let rows = (0..ctx.table.len())
                .filter(|&i| ctx.table.text_at("trajectory", i) == t && ctx.table.text_at("preset", i) == p);
            let Some(row) = best_row(ctx, rows, metric, false) else { continue };
            let (scenario, trace, _) = match ctx.simulate(row) {
                Ok(x) => x,
                Err(e) => {
                    let note = format!("cannot re-simulate run {}: {e}", ctx.table.index(row));
                    let _ = writeln!(s, "<p class=\"note\">{}</p>", escape(&note));
                    ctx.notes.push(note);
                    continue;
                }
            };
            let tf = if scenario.fault.enabled { scenario.fault.onset } else { 0.0 };
            let (t0, t1) = ((tf - 1.0).max(0.0), (tf + 5.0).min(scenario.solver.duration));
            let time = column(&trace, "t");
            let ex = column(&trace, "e_x");
            let ey = column(&trace, "e_y");
            let tau = column(&trace, "tau_right");
            let keep: Vec<usize> = (0..time.len()).filter(|&k| time[k] >= t0 && time[k] <= t1).collect();
            err.lines.push(Line::new(keep.iter().map(|&k| (time[k], ex[k].hypot(ey[k]))).collect(), ctx.colour(p)));
            torque
                .lines
                .push(Line { width: 1, ..Line::new(keep.iter().map(|&k| (time[k], tau[k])).collect(), ctx.colour(p)) });
            if err.markers.is_empty() {
                err.markers = fault_marker(&scenario);
                torque.markers = fault_marker(&scenario);
            }
            chosen_rows.push((p.clone(), row));
        }
        let columns = ["pos_err_max_post", "recovery_time", "ise_x_post", "fault_est_rms", "chatter_right"];
        let best: Vec<Option<f64>> = columns
            .iter()
            .map(|m| {
                let v = ctx.table.float(m)?;
                chosen_rows.iter().filter_map(|(_, r)| v[*r]).reduce(f64::min)
            })
            .collect();
        let mut table_rows = String::new();
        for (p, row) in &chosen_rows {
            let _ = write!(
                table_rows,
                "<tr><td><span class=\"swatch\" style=\"border-top: 3px solid {}\"></span>{}</td>",
                hex(ctx.colour(p)),
                escape(&preset_label(p))
            );
            for (m, b) in columns.iter().zip(&best) {
                let v = ctx.table.float(m).and_then(|v| v[*row]);
                let class = if chosen_rows.len() > 1 && v.is_some() && v == *b { " class=\"best\"" } else { "" };
                let _ = write!(table_rows, "<td{class}>{}</td>", v.map_or("—".to_owned(), short));
            }
            let _ = write!(
                table_rows,
                "<td><code>#{} {}</code></td></tr>",
                ctx.table.index(*row),
                escape(ctx.table.run_id(*row))
            );
        }
        let _ = writeln!(s, "<h3>{}</h3>", escape(t));
        if !table_rows.is_empty() {
            let _ = writeln!(
                s,
                "<table class=\"results\"><tr><th>controller</th><th>peak error after fault (m)</th><th>recovery (s)</th><th>ise_x_post (m²·s)</th><th>fault estimate rms</th><th>chatter τ1 (N·m/s)</th><th>run</th></tr>{table_rows}</table>"
            );
            let _ = writeln!(
                s,
                "<div class=\"charts\"><figure>{}</figure><figure>{}</figure></div>",
                chart::render(&err),
                chart::render(&torque)
            );
        }
    }
    s.push_str("</section>\n");
    s
}

pub(crate) fn runs_section(ctx: &mut Ctx<'_>, chosen: &[(String, usize)]) -> String {
    let mut s = section_open("runs");
    let _ = writeln!(
        s,
        "<p>Each chosen run re-simulated from its scenario (the sweep file in the manifest; the rebuilt run id is \
         checked against the table). Solid: the robot or the true fault; dashed: the reference or the estimate.</p>"
    );
    if chosen.is_empty() {
        s.push_str("<p class=\"note\">No run chosen (no completed run has a value of the metric).</p>\n");
    }
    for (why, row) in chosen {
        let row = *row;
        let t = ctx.table;
        let mut desc: Vec<String> =
            vec![preset_label(t.text_at("preset", row)), t.text_at("trajectory", row).to_owned()];
        for c in t.parameter_columns() {
            if let Some(col) = t.column(c) {
                desc.push(format!("{c} = {}", col.cell(row)));
            }
        }
        let _ = writeln!(
            s,
            "<h3 id=\"run-{}\">Run #{} <code>{}</code> — {}</h3><p class=\"note\">{}; status {}</p>",
            t.index(row),
            t.index(row),
            escape(t.run_id(row)),
            escape(why),
            escape(&desc.join(", ")),
            escape(t.status(row))
        );
        let (scenario, trace, record) = match ctx.simulate(row) {
            Ok(x) => x,
            Err(e) => {
                let note = format!("cannot re-simulate run {}: {e}", t.index(row));
                let _ = writeln!(s, "<p class=\"note\">{}</p>", escape(&note));
                ctx.notes.push(note);
                continue;
            }
        };
        if record.status.as_str() != ctx.table.status(row) {
            let note = format!(
                "run {} re-simulates as {} but is {} in the table",
                t.index(row),
                record.status.as_str(),
                t.status(row)
            );
            let _ = writeln!(s, "<p class=\"note\">{}</p>", escape(&note));
            ctx.notes.push(note);
        }
        let figures = figure_set(&scenario, &trace);
        s.push_str("<div class=\"charts\">");
        for (_, svg, caption) in figures {
            let _ = write!(s, "<figure>{svg}<figcaption>{}</figcaption></figure>", escape(&caption));
        }
        s.push_str("</div>\n");
    }
    s.push_str("</section>\n");
    s
}

/// The paper's figure set of one simulation, as SVG charts: the XY path against the
/// reference, the x and y errors, the v and ω tracking errors, both wheel torques, and
/// the fault against its estimate on each channel, over time with the fault onset marked.
/// Each entry is a file-friendly name, the SVG and a caption.
pub fn figure_set(scenario: &Scenario, trace: &Trace) -> Vec<(&'static str, String, String)> {
    let dark = viridis(0.0);
    let mid = viridis(0.62);
    let time = column(trace, "t");
    let series = |name: &str| -> Vec<(f64, f64)> { time.iter().copied().zip(column(trace, name)).collect() };
    let marker = fault_marker(scenario);
    let panel = |title: &str, y_label: &str, lines: Vec<Line>| {
        chart::render(&Chart {
            title: title.into(),
            x_label: "t (s)".into(),
            y_label: y_label.into(),
            lines,
            markers: marker.clone(),
            size: (420, 280),
            ..Chart::default()
        })
    };
    let dashed = |points, colour| Line { dashed: true, ..Line::new(points, colour) };
    let xy = chart::render(&Chart {
        title: "path (solid) and reference (dashed)".into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        lines: vec![
            dashed(column(trace, "x_r").into_iter().zip(column(trace, "y_r")).collect(), mid),
            Line::new(column(trace, "x").into_iter().zip(column(trace, "y")).collect(), dark),
        ],
        equal_axes: true,
        size: (420, 280),
        ..Chart::default()
    });
    [
        ("path", xy, "XY path against the reference".to_owned()),
        (
            "errors",
            panel("position errors", "error (m)", vec![Line::new(series("e_x"), dark), Line::new(series("e_y"), mid)]),
            "e_x = x_r − x (dark), e_y = y_r − y (green)".to_owned(),
        ),
        (
            "velocity-errors",
            panel(
                "velocity tracking errors",
                "error (m/s, rad/s)",
                vec![Line::new(series("e_v"), dark), Line::new(series("e_omega"), mid)],
            ),
            "e_v = v_c − v in m/s (dark), e_ω = ω_c − ω in rad/s (green)".to_owned(),
        ),
        (
            "torques",
            panel(
                "wheel torques",
                "torque (N·m)",
                vec![
                    Line { width: 1, ..Line::new(series("tau_right"), dark) },
                    Line { width: 1, ..Line::new(series("tau_left"), mid) },
                ],
            ),
            "applied torque τ1 right (dark), τ2 left (green)".to_owned(),
        ),
        (
            "fault-v",
            panel(
                "fault, v channel",
                "φ_v (m/s²)",
                vec![Line::new(series("phi_v"), dark), dashed(series("phi_hat_v"), mid)],
            ),
            "fault φ_v (solid) and its estimate φ̂_v (dashed)".to_owned(),
        ),
        (
            "fault-omega",
            panel(
                "fault, ω channel",
                "φ_ω (rad/s²)",
                vec![Line::new(series("phi_omega"), dark), dashed(series("phi_hat_omega"), mid)],
            ),
            "fault φ_ω (solid) and its estimate φ̂_ω (dashed)".to_owned(),
        ),
    ]
    .into()
}
