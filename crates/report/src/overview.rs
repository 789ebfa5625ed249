//! The report's overview section: what the table is, how its runs ended, and the verdict of
//! the paper table (which controller is best on each metric, and by how much).

use super::*;

/// Best value of `metric` per (trajectory, preset) among `ok` rows.
pub(crate) fn best_by_group(ctx: &Ctx<'_>, metric: &str) -> HashMap<(String, String), f64> {
    let mut out: HashMap<(String, String), f64> = HashMap::new();
    let dir = query::direction(metric).unwrap_or(Direction::Lower);
    let Some(values) = ctx.table.float(metric) else { return out };
    for (i, value) in values.iter().enumerate() {
        let Some(v) = value.filter(|v| !v.is_nan()) else { continue };
        if !ctx.ok(i) {
            continue;
        }
        let key = (ctx.table.text_at("trajectory", i).to_owned(), ctx.table.text_at("preset", i).to_owned());
        let e = out.entry(key).or_insert(v);
        if dir.better(v, *e) {
            *e = v;
        }
    }
    out
}

/// Who wins the columns of a paper table on one reference.
pub(crate) struct Verdict {
    trajectory: String,
    /// Columns won per preset, most first.
    wins: Vec<(String, usize)>,
    /// Columns with a winner.
    columns: usize,
    /// Per column: the winner and how far below the runner-up it is (a fraction).
    margins: Vec<(String, f64)>,
}

/// Per trajectory: the columns each preset's chosen run (the paper table's, see
/// [`chosen_runs`]) wins, the number of columns, and how far below the runner-up the
/// winner of each column is (fraction of the runner-up).
pub(crate) fn verdicts(ctx: &Ctx<'_>, metrics: &[&str]) -> Vec<Verdict> {
    // The values of the runs the paper table shows, one real run per group.
    let chosen = chosen_runs(ctx, metrics);
    let bests: Vec<HashMap<(String, String), f64>> = metrics
        .iter()
        .map(|m| {
            let column = ctx.table.float(m);
            chosen.iter().filter_map(|(k, &i)| Some((k.clone(), column?[i]?))).collect()
        })
        .collect();
    let mut out = Vec::new();
    for t in &ctx.trajectories {
        let mut wins: HashMap<String, usize> = HashMap::new();
        let mut margins = Vec::new();
        let mut columns = 0;
        for (m, best) in metrics.iter().zip(&bests) {
            let dir = query::direction(m).unwrap_or(Direction::Lower);
            let mut ranked: Vec<(&String, f64)> =
                ctx.presets.iter().filter_map(|p| best.get(&(t.clone(), p.clone())).map(|v| (p, *v))).collect();
            ranked.sort_by(|a, b| dir.compare(a.1, b.1));
            if let Some((p, v)) = ranked.first() {
                *wins.entry((*p).clone()).or_default() += 1;
                columns += 1;
                if let Some((_, r)) = ranked.get(1).filter(|(_, r)| *r != 0.0) {
                    margins.push(((*p).clone(), (r - v).abs() / r.abs()));
                }
            }
        }
        let mut wins: Vec<(String, usize)> = wins.into_iter().collect();
        wins.sort_by(|a, b| b.1.cmp(&a.1).then(preset_rank(&a.0).cmp(&preset_rank(&b.0))));
        out.push(Verdict { trajectory: t.clone(), wins, columns, margins });
    }
    out
}

pub(crate) fn percent(x: f64) -> String {
    let p = 100.0 * x;
    if p < 10.0 { format!("{p:.1} %") } else { format!("{p:.0} %") }
}

pub(crate) fn verdict_text(ctx: &Ctx<'_>, metrics: &[&str]) -> String {
    if ctx.presets.len() < 2 {
        return String::new();
    }
    let parts: Vec<String> = verdicts(ctx, metrics)
        .into_iter()
        .filter(|v| !v.wins.is_empty())
        .map(|Verdict { trajectory: t, wins, columns: n, margins }| {
            let winner = &wins[0].0;
            let own: Vec<f64> = margins.iter().filter(|(p, _)| p == winner).map(|(_, m)| *m).collect();
            let by = if own.is_empty() {
                String::new()
            } else {
                let lo = own.iter().copied().fold(f64::INFINITY, f64::min);
                let hi = own.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                let range =
                    if percent(lo) == percent(hi) { percent(lo) } else { format!("{}–{}", percent(lo), percent(hi)) };
                format!(", {range} better than the runner-up there")
            };
            format!(
                "on the {t}, <strong>{}</strong> is best in {} of {n} columns{by}",
                escape(&preset_label(winner)),
                wins[0].1
            )
        })
        .collect();
    parts.join("; ")
}

/// What the actuators, the controller and the sensors may do in the table's runs, and
/// the fault — from the scenario of its first row, with the swept columns named — and the
/// largest peak torque any completed run applied.
pub(crate) fn world(ctx: &Ctx<'_>) -> Option<String> {
    let t = ctx.table;
    let origin = replay::origin_of(t).ok()?;
    let s = replay::scenario_of(t, &origin, 0).ok()?;
    let swept = |column: &str| t.parameter_columns().iter().any(|c| c.starts_with(column));
    let list = |v: &[f64]| v.iter().map(|x| format_number(*x)).collect::<Vec<_>>().join(", ");
    let peak = t
        .float("tau_peak")
        .and_then(|c| (0..t.len()).filter(|&i| t.status(i) == "ok").filter_map(|i| c[i]).reduce(f64::max));
    let mut parts = Vec::new();
    let torque = match (swept("plant_torque_limit"), s.plant.torque_limit) {
        (true, _) => "a torque limit that the table sweeps".to_owned(),
        (false, Some(l)) => format!("torque limited to ±{} N·m per wheel", format_number(l)),
        (false, None) => "<strong>unlimited torque</strong>".to_owned(),
    };
    parts.push(match peak {
        Some(p) => format!("{torque} (the largest peak a completed run applied: {} N·m)", format_number(p)),
        None => torque,
    });
    if let Some(r) = s.plant.torque_rate_limit {
        parts.push(format!("torque rate limited to {} N·m/s", format_number(r)));
    }
    if s.plant.viscous_friction != 0.0
        || s.plant.coulomb_friction != 0.0
        || swept("plant_viscous")
        || swept("plant_coulomb")
    {
        parts.push("wheel friction".to_owned());
    }
    let period = s.control.period_for(s.solver.step);
    parts.push(if swept("control_period") {
        format!("a control period that the table sweeps (integration step {} s)", format_number(s.solver.step))
    } else if period == s.solver.step {
        format!("control at every integration step (h = {} s)", format_number(s.solver.step))
    } else {
        format!(
            "control every {} s on an integration step of {} s",
            format_number(period),
            format_number(s.solver.step)
        )
    });
    if swept("control_delay") {
        parts.push("an input delay that the table sweeps".to_owned());
    } else if s.control.delay > 0.0 {
        parts.push(format!("an input delay of {} control periods", format_number(s.control.delay)));
    }
    let noisy = s.noise.pose.iter().chain(&s.noise.velocity).chain(&s.noise.velocity_quantum).any(|v| *v != 0.0);
    parts.push(if noisy || swept("noise_") { "noisy measurement".to_owned() } else { "exact measurement".to_owned() });
    let fault = if s.fault.enabled {
        format!(
            "the fault: effectiveness loss [{}] and bias [{}] from T_f = {} s{}",
            list(&s.fault.loss),
            list(&s.fault.bias),
            format_number(s.fault.onset),
            if swept("fault_") { " (the table sweeps some of these)" } else { "" }
        )
    } else {
        "no fault".to_owned()
    };
    Some(format!("The world of these runs: {}; {fault}.", parts.join(", ")))
}

/// The paper's claims for FOSMC+STA, each with the column that measures it.
const CLAIMS: [(&str, &[&str]); 7] = [
    ("smaller tracking error (ISE, IAE, ITAE of x and y)", &PAPER_METRICS),
    ("smaller tracking error after the fault", &PAPER_METRICS_POST),
    ("faster initial convergence", &["convergence_time"]),
    ("faster recovery after the fault", &["recovery_time"]),
    ("smaller peak error after the fault (overshoot)", &["pos_err_max_post"]),
    ("smaller steady-state error", &["pos_err_final"]),
    ("less chattering", &["chatter_right", "chatter_left"]),
];

/// Whether each of the paper's claims holds in this table, per reference: FOSMC+STA's
/// run of the comparison table against the best of the integral controllers' runs of
/// that table on the claim's columns (a claim holds when FOSMC+STA is better on every
/// one). `None` without FOSMC+STA or without an integral controller.
pub(crate) fn claims(ctx: &Ctx<'_>) -> Option<String> {
    let fosmc = Preset::FOSMC_STA.name().into_owned();
    let integral: Vec<&String> = ctx
        .presets
        .iter()
        .filter(|p| Preset::from_name(p).is_some_and(|q| q.surface == wmr_controller::SurfaceKind::Integral))
        .collect();
    if !ctx.presets.contains(&fosmc) || integral.is_empty() {
        return None;
    }
    let chosen = chosen_runs(ctx, &PAPER_METRICS);
    let value = |m: &str, i: usize| ctx.table.float(m).and_then(|c| c[i]);
    let mut s =
        String::from("<table class=\"results claims\"><tr><th>the paper's claim for FOSMC+STA</th><th>columns</th>");
    for t in &ctx.trajectories {
        let _ = write!(s, "<th>{}</th>", escape(t));
    }
    s.push_str("</tr>\n");
    for (claim, columns) in CLAIMS {
        let _ = write!(s, "<tr><td>{}</td><td><code>{}</code></td>", escape(claim), escape(&columns.join(", ")));
        for t in &ctx.trajectories {
            let Some(&f) = chosen.get(&(t.clone(), fosmc.clone())) else {
                s.push_str("<td>—</td>");
                continue;
            };
            let mut verdicts = Vec::new();
            for m in columns {
                let dir = query::direction(m).unwrap_or(Direction::Lower);
                let rival = integral
                    .iter()
                    .filter_map(|p| {
                        chosen.get(&(t.clone(), (*p).clone())).and_then(|&i| Some(((*p).clone(), value(m, i)?)))
                    })
                    .reduce(|a, b| if dir.better(b.1, a.1) { b } else { a });
                verdicts.push(match (value(m, f), rival) {
                    (Some(v), Some((_, r))) => Some((dir.better(v, r), v, r)),
                    _ => None,
                });
            }
            let cell = if verdicts.iter().any(Option::is_none) {
                "<td>no value</td>".to_owned()
            } else {
                let all: Vec<(bool, f64, f64)> = verdicts.into_iter().flatten().collect();
                let held = all.iter().filter(|v| v.0).count();
                let detail = if all.len() == 1 {
                    format!(" ({} vs {})", format_number(all[0].1), format_number(all[0].2))
                } else {
                    format!(" ({held} of {})", all.len())
                };
                let (class, word) = match held {
                    h if h == all.len() => ("holds", "holds"),
                    0 => ("fails", "fails"),
                    _ => ("partly", "partly"),
                };
                format!("<td class=\"{class}\">{word}{}</td>", escape(&detail))
            };
            s.push_str(&cell);
        }
        s.push_str("</tr>\n");
    }
    s.push_str("</table>\n");
    let mut blocks: Vec<&str> = (0..ctx.table.len()).map(|i| ctx.table.text_at("block", i)).collect();
    blocks.sort_unstable();
    blocks.dedup();
    if blocks.len() > 1 {
        let _ = writeln!(
            s,
            "<p class=\"note\"><strong>This table has {} blocks ({}), pooled here and in the comparison tables:</strong> the runs compared may come from different blocks, which may be different worlds; sweep one block alone to judge the claims in it.</p>",
            blocks.len(),
            escape(&blocks.join(", "))
        );
    }
    s.push_str("<p class=\"note\">Each cell compares FOSMC+STA's run of the comparison table below with the best of the integral controllers' runs there, column by column (FOSMC+STA vs the best integral value in brackets). A claim holds on a reference when FOSMC+STA is better on every column.</p>\n");
    Some(s)
}

pub(crate) fn overview(ctx: &Ctx<'_>) -> String {
    let t = ctx.table;
    let m = &t.manifest;
    let count = |s: &str| (0..t.len()).filter(|&i| t.status(i) == s).count();
    let mut s = section_open("overview");
    let description = m.description.as_str();
    if !description.is_empty() {
        let _ = writeln!(s, "<p class=\"lead\">{}</p>", escape(description.trim()));
    }
    let searched = worst::is_worst(t);
    let source = match (searched, m.spec_file.is_empty()) {
        (true, true) => "of a worst-case search (<code>wmr worst</code>) from the command line".to_owned(),
        (true, false) => {
            format!("of a worst-case search (<code>wmr worst</code>) from <code>{}</code>", escape(&m.spec_file))
        }
        (false, _) => format!("from <code>{}</code>", escape(&m.spec_file)),
    };
    let _ = writeln!(
        s,
        "<p>{} runs {source}: <strong>{}</strong> ok, <strong>{}</strong> diverged, <strong>{}</strong> failed. Controllers: {}. References: {}.</p>",
        t.len(),
        count("ok"),
        count("diverged"),
        count("failed"),
        ctx.presets.iter().map(|p| escape(&preset_label(p))).collect::<Vec<_>>().join(", "),
        ctx.trajectories.iter().map(|p| escape(p)).collect::<Vec<_>>().join(", ")
    );
    if let Some(line) = world(ctx) {
        let _ = writeln!(s, "<p>{line}</p>");
    }
    if t.manifest.explore().is_none()
        && let Some(line) = super::boundary::divergence_phases(t, false)
    {
        let _ = writeln!(s, "<p>{}</p>", escape(&line));
    }
    if let Some((rows, runs)) = t.interrupted() {
        let _ = writeln!(
            s,
            "<p class=\"note\"><strong>Interrupted sweep:</strong> {rows} of {runs} runs; best values may change when it is resumed.</p>"
        );
    }
    // The best runs of a search for the worst case are the mildest faults it tried: no verdict.
    let verdict = if searched { String::new() } else { verdict_text(ctx, &PAPER_METRICS) };
    if !verdict.is_empty() {
        let _ = writeln!(
            s,
            "<p class=\"lead\">One run of each controller (the best on the sum of its ranks), ISE/IAE/ITAE of x and y: {verdict}.</p>"
        );
    }
    if ctx.presets.len() == 1 && !searched {
        let _ = writeln!(
            s,
            "<p class=\"lead\">One controller only ({}): the tables below give its best runs; the figures show how its parameters matter.</p>",
            escape(&preset_label(&ctx.presets[0]))
        );
    }
    let post = if searched { String::new() } else { verdict_text(ctx, &PAPER_METRICS_POST) };
    if !post.is_empty() {
        let _ = writeln!(s, "<p class=\"lead\">After the fault: {post}.</p>");
    }
    if !searched && let Some(table) = claims(ctx) {
        s.push_str(&table);
    }
    if !m.parameter_columns.is_empty() {
        let _ = write!(
            s,
            "<table class=\"results\"><tr><th>{} column</th><th>parameter</th><th>unit</th><th>values</th></tr>",
            if searched { "bounded" } else { "swept" }
        );
        for (c, path) in &m.parameter_columns {
            let values = match t.column(c) {
                Some(Column::Float(v)) => {
                    let u = sorted(v.iter().flatten().copied().collect());
                    let mut d = u.clone();
                    d.dedup();
                    if d.is_empty() {
                        "—".to_owned()
                    } else {
                        format!("{} values, {} … {}", d.len(), format_number(d[0]), format_number(d[d.len() - 1]))
                    }
                }
                Some(col) => {
                    let mut d: Vec<String> = (0..t.len()).map(|i| col.cell(i).to_string()).collect();
                    d.sort();
                    d.dedup();
                    d.join(", ")
                }
                None => "—".to_owned(),
            };
            let _ = write!(
                s,
                "<tr><td><code>{}</code></td><td><code>{}</code></td><td>{}</td><td>{}</td></tr>",
                escape(c),
                escape(path),
                escape(&parameter_unit(path)),
                escape(&values)
            );
        }
        s.push_str("</table>\n");
    }
    if !m.spec_text.is_empty() {
        let _ = writeln!(
            s,
            "<details><summary>{} file <code>{}</code></summary><pre>{}</pre></details>",
            if searched { "Spec" } else { "Sweep" },
            escape(&m.spec_file),
            escape(&m.spec_text)
        );
    }
    s.push_str("</section>\n");
    s
}
