//! The report's boundary section, for a table written by `wmr explore`: the map of the
//! two sides over the searched plane (a strip for one axis, slices for three), the
//! boundary drawn between neighbouring lattice nodes of different labels, every
//! evaluated point coloured by its generation, and the runs per generation against a
//! dense grid of the same resolution. Hand-written SVG, like the sensitivity bars.

use std::fmt::Write as _;

use super::colormap::{hex, viridis};
use super::{escape, parameter_unit};
use wmr_runner::search::explore::read::{Explored, read};
use wmr_runner::search::explore::{Boundary, BoundaryMap, MAX_AXES};
use wmr_store::table::{ResultsTable, format_number};

/// Element id and heading of the section.
pub const SECTION: (&str, &str) = ("boundary", "Where the boundary lies");

/// The most display cells per axis of a map (a finer lattice is sampled).
const MAX_CELLS: usize = 257;
/// The most points drawn on one map.
const MAX_POINTS: usize = 20_000;
/// Colours of the two sides.
const INSIDE: &str = "#dcefd6";
const OUTSIDE: &str = "#f5d0c8";
const UNKNOWN: &str = "#eeeeee";

/// Plot geometry: left margin, top margin, width, height.
const LEFT: f64 = 64.0;
const TOP: f64 = 12.0;
const WIDTH: f64 = 420.0;
const HEIGHT: f64 = 340.0;

fn axis_title(explored: &Explored, k: usize) -> String {
    let path = explored.map.lattice.axes[k].path.path();
    let unit = parameter_unit(&path);
    if unit.is_empty() { path } else { format!("{path} [{unit}]") }
}

/// Five tick values of axis `k` (its ends and three between, at lattice nodes).
fn ticks(explored: &Explored, k: usize) -> Vec<(f64, String)> {
    let n = explored.map.lattice.n;
    (0..5)
        .map(|t| {
            let i = (t * (n - 1) / 4) as u32;
            (f64::from(i) / (n - 1) as f64, format_number(explored.map.lattice.value(k, i)))
        })
        .collect()
}

/// A 2-D map of axes `x` and `y` (with the other axis, if any, at lattice coordinate
/// `z`) as an SVG element.
fn plane(explored: &Explored, x: usize, y: usize, z: Option<(usize, u32)>) -> String {
    let map: &BoundaryMap = &explored.map;
    let lattice = &map.lattice;
    let n = lattice.n;
    let m = n.min(MAX_CELLS);
    let to_lattice = |i: usize| i as f64 * (n - 1) as f64 / (m - 1) as f64;
    let mut grid = vec![None; m * m];
    for j in 0..m {
        for i in 0..m {
            let mut p = [0.0; MAX_AXES];
            p[x] = to_lattice(i);
            p[y] = to_lattice(j);
            if let Some((k, c)) = z {
                p[k] = f64::from(c);
            }
            grid[j * m + i] = map.label_at(&p[..lattice.dims()]);
        }
    }
    let (cw, ch) = (WIDTH / (m - 1) as f64, HEIGHT / (m - 1) as f64);
    // Node (i, j) is drawn as the cell centred on it, clipped to the plot.
    let px = |i: f64| LEFT + i * cw;
    let py = |j: f64| TOP + HEIGHT - j * ch;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\">\n<defs><clipPath id=\"plot-{x}{y}{}\"><rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{WIDTH}\" height=\"{HEIGHT}\"/></clipPath></defs>\n<g clip-path=\"url(#plot-{x}{y}{})\">\n<g shape-rendering=\"crispEdges\">\n",
        LEFT + WIDTH + 16.0,
        TOP + HEIGHT + 44.0,
        z.map_or(0, |(_, c)| c + 1),
        z.map_or(0, |(_, c)| c + 1),
    );
    let colour = |l: Option<bool>| match l {
        Some(true) => INSIDE,
        Some(false) => OUTSIDE,
        None => UNKNOWN,
    };
    for j in 0..m {
        let mut i = 0;
        while i < m {
            let l = grid[j * m + i];
            let mut e = i;
            while e + 1 < m && grid[j * m + e + 1] == l {
                e += 1;
            }
            let _ = writeln!(
                s,
                "<rect x=\"{:.2}\" y=\"{:.2}\" width=\"{:.2}\" height=\"{:.2}\" fill=\"{}\"/>",
                px(i as f64 - 0.5),
                py(j as f64 + 0.5),
                cw * (e - i + 1) as f64,
                ch,
                colour(l)
            );
            i = e + 1;
        }
    }
    s.push_str("</g>\n");
    // The boundary: the edge between two neighbouring cells of different labels.
    let mut path = String::new();
    for j in 0..m {
        for i in 0..m {
            let l = grid[j * m + i];
            if i + 1 < m && grid[j * m + i + 1] != l {
                let xe = px(i as f64 + 0.5);
                let _ = write!(path, "M{xe:.2},{:.2}V{:.2}", py(j as f64 + 0.5), py(j as f64 - 0.5));
            }
            if j + 1 < m && grid[(j + 1) * m + i] != l {
                let ye = py(j as f64 + 0.5);
                let _ = write!(path, "M{:.2},{ye:.2}H{:.2}", px(i as f64 - 0.5), px(i as f64 + 0.5));
            }
        }
    }
    // The evaluated points, coloured by generation.
    let last = explored.generations.len().saturating_sub(1).max(1) as f64;
    let mut points: Vec<(u64, u32)> = explored.generation.iter().map(|(&id, &g)| (id, g)).collect();
    points.sort_unstable();
    let on_slice: Vec<(u64, u32)> =
        points.into_iter().filter(|(id, _)| z.is_none_or(|(k, c)| lattice.coords(*id)[k] == c)).collect();
    let stride = on_slice.len().div_ceil(MAX_POINTS).max(1);
    let scale = (m - 1) as f64 / (n - 1) as f64;
    for (id, g) in on_slice.iter().step_by(stride) {
        let c = lattice.coords(*id);
        let _ = writeln!(
            s,
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"1.6\" fill=\"{}\" stroke=\"#333\" stroke-width=\"0.35\"/>",
            px(f64::from(c[x]) * scale),
            py(f64::from(c[y]) * scale),
            hex(viridis(f64::from(*g) / last))
        );
    }
    let _ = writeln!(s, "<path d=\"{path}\" stroke=\"#222\" stroke-width=\"1.6\" fill=\"none\"/>");
    s.push_str("</g>\n");
    let _ = writeln!(
        s,
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"none\" stroke=\"#555\"/>"
    );
    for (t, label) in ticks(explored, x) {
        let xt = LEFT + t * WIDTH;
        let _ = writeln!(
            s,
            "<line x1=\"{xt:.1}\" y1=\"{}\" x2=\"{xt:.1}\" y2=\"{}\" stroke=\"#555\"/><text x=\"{xt:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            TOP + HEIGHT,
            TOP + HEIGHT + 4.0,
            TOP + HEIGHT + 16.0,
            escape(&label)
        );
    }
    for (t, label) in ticks(explored, y) {
        let yt = TOP + HEIGHT - t * HEIGHT;
        let _ = writeln!(
            s,
            "<line x1=\"{}\" y1=\"{yt:.1}\" x2=\"{LEFT}\" y2=\"{yt:.1}\" stroke=\"#555\"/><text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{}</text>",
            LEFT - 4.0,
            LEFT - 6.0,
            yt + 4.0,
            escape(&label)
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\">{}</text>",
        LEFT + WIDTH / 2.0,
        TOP + HEIGHT + 34.0,
        escape(&axis_title(explored, x))
    );
    let _ = writeln!(
        s,
        "<text transform=\"translate(14,{}) rotate(-90)\" text-anchor=\"middle\" font-size=\"12\">{}</text>",
        TOP + HEIGHT / 2.0,
        escape(&axis_title(explored, y))
    );
    s.push_str("</svg>\n");
    s
}

/// A 1-D search: the line with its two sides, every point at the height of its
/// generation.
fn strip(explored: &Explored) -> String {
    let map = &explored.map;
    let n = map.lattice.n;
    let m = n.min(MAX_CELLS * 2);
    let generations = explored.generations.len().max(1);
    let row = 14.0;
    let height = 20.0 + row * generations as f64;
    let px = |t: f64| LEFT + t * WIDTH;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"11\" shape-rendering=\"crispEdges\">\n",
        LEFT + WIDTH + 16.0,
        TOP + height + 40.0
    );
    for i in 0..m {
        let t = i as f64 / (m - 1) as f64;
        let l = map.label_at(&[t * (n - 1) as f64]);
        let fill = match l {
            Some(true) => INSIDE,
            Some(false) => OUTSIDE,
            None => UNKNOWN,
        };
        let w = WIDTH / (m - 1) as f64;
        let _ = writeln!(
            s,
            "<rect x=\"{:.2}\" y=\"{TOP}\" width=\"{:.2}\" height=\"{height}\" fill=\"{fill}\"/>",
            px(t) - w / 2.0,
            w
        );
    }
    for (&id, &g) in &explored.generation {
        let t = f64::from(map.lattice.coords(id)[0]) / (n - 1) as f64;
        let _ = writeln!(
            s,
            "<circle cx=\"{:.2}\" cy=\"{:.2}\" r=\"2.5\" fill=\"{}\"/>",
            px(t),
            TOP + 10.0 + row * f64::from(g),
            hex(viridis(f64::from(g) / (generations - 1).max(1) as f64))
        );
    }
    for g in 0..generations {
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">gen {g}</text>",
            LEFT - 6.0,
            TOP + 14.0 + row * g as f64
        );
    }
    for (t, label) in ticks(explored, 0) {
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            px(t),
            TOP + height + 14.0,
            escape(&label)
        );
    }
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"12\">{}</text>",
        LEFT + WIDTH / 2.0,
        TOP + height + 32.0,
        escape(&axis_title(explored, 0))
    );
    s.push_str("</svg>\n");
    s
}

/// When the table's runs diverged: how many before the fault (start-up) and how many
/// after it, with the latest start-up divergence, so a status boundary is read as what
/// it is (`status_boundary`: a sentence on what that means for a status boundary).
/// `None` without diverged runs.
pub fn divergence_phases(table: &ResultsTable, status_boundary: bool) -> Option<String> {
    let at = table.float("diverged_at")?;
    let (mut start_up, mut post_fault, mut latest, mut first_post) = (0usize, 0usize, 0f64, f64::INFINITY);
    for (i, t) in at.iter().enumerate() {
        let Some(t) = *t else { continue };
        match table.text_at("divergence_phase", i) {
            "start-up" => {
                start_up += 1;
                latest = latest.max(t);
            }
            "post-fault" => {
                post_fault += 1;
                first_post = first_post.min(t);
            }
            _ => {}
        }
    }
    let total = start_up + post_fault;
    if total == 0 {
        return None;
    }
    let mut line = format!(
        "Of the {total} diverged runs, {start_up} diverged before the fault (start-up, the last at t = {} s) and {post_fault} after its onset",
        format_number(latest)
    );
    if post_fault > 0 {
        line.push_str(&format!(" (the first at t = {} s)", format_number(first_post)));
    }
    line.push('.');
    if status_boundary && start_up * 2 > total {
        line.push_str(" The status boundary is mostly one of start-up stability: it moves with the initial error and the integration step, and says little about the fault; an explore boundary of divergence = \"post-fault\" searches the fault's own.");
    }
    Some(line)
}

/// The section, or `None` for a table not written by `wmr explore`.
pub fn section(table: &ResultsTable) -> Option<String> {
    table.manifest.explore()?;
    let (id, title) = SECTION;
    let mut s = format!("<section id=\"{id}\">\n<h2>{}</h2>\n", escape(title));
    let explored = match read(table) {
        Ok(e) => e,
        Err(e) => {
            let _ = writeln!(s, "<p class=\"note\">{}</p>\n</section>", escape(&e));
            return Some(s);
        }
    };
    let search = &explored.spec.search;
    let lattice = &explored.map.lattice;
    let dense = lattice.node_count() * search.boundary.runs_per_point() as u64;
    let grid = explored.map.labels_on(lattice.n);
    let inside = grid.iter().filter(|l| **l == Some(true)).count() as f64 / grid.len().max(1) as f64;
    let outside = grid.iter().filter(|l| **l == Some(false)).count() as f64 / grid.len().max(1) as f64;
    let (inside_name, outside_name) = search.boundary.sides();
    let axes: Vec<String> = lattice.axes.iter().map(|a| format!("<code>{}</code>", escape(&a.path.path()))).collect();
    let _ = writeln!(
        s,
        "<p class=\"lead\">Boundary <b>{}</b> over {}: {} runs in {} generations reached {} nodes per axis (steps of 1/{} of each range), where a dense grid of the same resolution needs {dense} runs — <b>{:.1}× as many</b>. {} on {:.1} % of the box, {} on {:.1} %.{}</p>",
        escape(&search.boundary.describe()),
        axes.join(" × "),
        explored.runs,
        explored.generations.len(),
        lattice.n,
        lattice.n - 1,
        dense as f64 / explored.runs.max(1) as f64,
        escape(&inside_name),
        100.0 * inside,
        escape(&outside_name),
        100.0 * outside,
        match explored.stop.as_deref() {
            Some("resolution") => String::new(),
            Some("budget") => " The budget stopped the search before the finest level: the boundary is known to the last complete level.".into(),
            Some("no-boundary") => " No cell was crossed: the boundary is not inside the box at this resolution.".into(),
            _ => " The search was interrupted; resume it for the whole boundary.".into(),
        }
    );
    if let Some(line) = divergence_phases(table, search.boundary == Boundary::Status) {
        let _ = writeln!(s, "<p>{}</p>", escape(&line));
    }
    let _ = writeln!(
        s,
        "<p class=\"legend\"><span class=\"key\"><span class=\"swatch\" style=\"background:{INSIDE};height:12px\"></span>{}</span><span class=\"key\"><span class=\"swatch\" style=\"background:{OUTSIDE};height:12px\"></span>{}</span><span class=\"key\"><span class=\"swatch\" style=\"background:#222;height:2px\"></span>boundary</span><span class=\"key\">points: generation 0 <span class=\"swatch\" style=\"height:10px;background:linear-gradient(90deg,{},{},{})\"></span> {}</span></p>",
        escape(&inside_name),
        escape(&outside_name),
        hex(viridis(0.0)),
        hex(viridis(0.5)),
        hex(viridis(1.0)),
        explored.generations.len().saturating_sub(1)
    );
    s.push_str("<div class=\"charts\">\n");
    match lattice.dims() {
        1 => {
            let _ = writeln!(
                s,
                "<figure>{}<figcaption>The searched line; rows are generations.</figcaption></figure>",
                strip(&explored)
            );
        }
        2 => {
            let _ = writeln!(
                s,
                "<figure>{}<figcaption>{} (vertical) against {}; the boundary between neighbouring lattice nodes of different sides.</figcaption></figure>",
                plane(&explored, 0, 1, None),
                escape(&lattice.axes[1].path.path()),
                escape(&lattice.axes[0].path.path())
            );
        }
        _ => {
            let side0 = lattice.side(0);
            for t in 0..lattice.initial.min(5) {
                let c = (t * (lattice.initial - 1) / (lattice.initial.min(5) - 1).max(1)) as u32 * side0;
                let _ = writeln!(
                    s,
                    "<figure>{}<figcaption>slice {}</figcaption></figure>",
                    plane(&explored, 0, 1, Some((2, c))),
                    escape(&{
                        let unit = parameter_unit(&lattice.axes[2].path.path());
                        let value = format_number(lattice.value(2, c));
                        let unit = if unit.is_empty() { String::new() } else { format!(" {unit}") };
                        format!("{} = {value}{unit}", lattice.axes[2].path.path())
                    })
                );
            }
        }
    }
    s.push_str("</div>\n");
    s.push_str(
        "<table class=\"results\"><tr><th>generation</th><th>points</th><th>runs</th><th>runs so far</th></tr>\n",
    );
    let mut total = 0;
    for (g, points, runs) in &explored.generations {
        total += runs;
        let _ = writeln!(s, "<tr><td>{g}</td><td>{points}</td><td>{runs}</td><td>{total}</td></tr>");
    }
    let _ =
        writeln!(s, "<tr><td>dense grid</td><td>{}</td><td>{dense}</td><td></td></tr>\n</table>", lattice.node_count());
    s.push_str("<p class=\"note\">A point inside a cell that was not refined takes the side of the cell's corners when they agree, else of its nearest corner. <code>wmr boundary</code> prints the crossings, and <code>wmr boundary A --against B</code> measures how far two searches of the same box disagree.</p>\n</section>\n");
    Some(s)
}
