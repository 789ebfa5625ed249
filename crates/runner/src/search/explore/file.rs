//! The explore file: a `name`, scenario values in `[base]` (as in a sweep file) and an
//! `[explore]` table with the boundary, the axes and the lattice; flags of
//! `wmr explore` override the lattice and the budget.
//!
//! ```toml
//! name = "stability"
//! [base]
//! preset = "fosmc-sta"
//! [explore]
//! boundary = "status"       # or { metric = "pos_err_max_post", below = 0.05 }
//!                           # or { metric = "ise_x_post", preset = "fosmc-sta", over = "ismc-sta" }
//! initial = 9               # nodes per axis of the initial grid
//! levels = 5                # refinements: (9 − 1) · 2⁵ + 1 = 257 nodes per axis at the finest
//! budget = 20000            # the most runs
//! halo = false              # also refine the cells touching a crossed cell
//! [explore.axes]            # one to three, in order
//! "surface.alpha" = [0.0, 0.98]
//! "surface.lambda" = { log = [1.0, 20.0] }
//! ```

use std::path::Path;

use indexmap::IndexMap;
use serde::Deserialize;
use wmr_controller::Preset;

use super::{Axis, Boundary, Lattice, Search};
use wmr_scenario::params::{Kind, ParamRef, ParamValue};
use wmr_scenario::scenario::Scenario;
use wmr_scenario::simulation::Phase;
use wmr_scenario::sweep::spec::{error_line, error_message};

/// Nodes per axis of the initial grid when the file does not say.
pub const DEFAULT_INITIAL: usize = 9;
/// Refinement levels when the file does not say.
pub const DEFAULT_LEVELS: u32 = 4;
/// The most runs when the file does not say.
pub const DEFAULT_BUDGET: usize = 100_000;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    base: toml::Table,
    explore: Section,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Section {
    boundary: toml::Value,
    initial: Option<i64>,
    levels: Option<i64>,
    budget: Option<i64>,
    halo: Option<bool>,
    #[serde(default)]
    axes: IndexMap<String, toml::Value>,
}

/// Values given on the command line, which win over the file's.
#[derive(Debug, Clone, Default)]
pub struct Overrides {
    /// `--initial`.
    pub initial: Option<usize>,
    /// `--levels`.
    pub levels: Option<u32>,
    /// `--budget`.
    pub budget: Option<usize>,
    /// `--halo` / `--no-halo`.
    pub halo: Option<bool>,
    /// `--set`, applied after `[base]`.
    pub set: Vec<(ParamRef, ParamValue)>,
}

/// A validated explore file.
#[derive(Debug, Clone)]
pub struct ExploreSpec {
    /// The name (the default output folder `results/<name>/`).
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file's text.
    pub text: String,
    /// The scenario every run starts from (`[base]`, then `--set`).
    pub base: Scenario,
    /// The search.
    pub search: Search,
}

fn number(v: &toml::Value) -> Option<f64> {
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn pair(v: &toml::Value) -> Option<(f64, f64)> {
    let a = v.as_array().filter(|a| a.len() == 2)?;
    Some((number(&a[0])?, number(&a[1])?))
}

fn boundary(v: &toml::Value) -> Result<Boundary, String> {
    const EXPECTED: &str = "expected \"status\", { divergence = \"start-up\" | \"post-fault\" }, { metric = M, below = X }, { metric = M, above = X } or { metric = M, preset = P, over = Q }";
    if v.as_str() == Some("status") {
        return Ok(Boundary::Status);
    }
    let table = v.as_table().ok_or_else(|| format!("boundary: {EXPECTED}, got {v}"))?;
    if let Some(phase) = table.get("divergence") {
        let phase = phase
            .as_str()
            .and_then(Phase::from_name)
            .filter(|_| table.len() == 1)
            .ok_or_else(|| format!("boundary: {EXPECTED}, got {v}"))?;
        return Ok(Boundary::Divergence { phase });
    }
    let metric = table
        .get("metric")
        .and_then(toml::Value::as_str)
        .ok_or_else(|| format!("boundary: {EXPECTED}, got {v}"))?
        .to_owned();
    if crate::analysis::query::direction(&metric).is_none() {
        return Err(format!(
            "boundary: metric `{metric}` is not a metric{}",
            crate::analysis::query::not_a_metric(&metric)
        ));
    }
    let preset = |key: &str| -> Result<Option<Preset>, String> {
        table
            .get(key)
            .map(|p| {
                p.as_str()
                    .and_then(|s| s.parse::<Preset>().ok())
                    .ok_or_else(|| format!("boundary: `{key}` = {p}: expected a preset name"))
            })
            .transpose()
    };
    let keys: Vec<&str> = table.keys().map(String::as_str).collect();
    match keys.iter().filter(|k| **k != "metric").copied().collect::<Vec<_>>()[..] {
        ["below"] | ["above"] => {
            let key = if table.contains_key("below") { "below" } else { "above" };
            let bound = table
                .get(key)
                .and_then(number)
                .filter(|b| b.is_finite())
                .ok_or_else(|| format!("boundary: `{key}`: expected a finite number, got {}", table[key]))?;
            Ok(Boundary::Threshold { metric, bound, below: key == "below" })
        }
        _ if keys.len() == 3 && table.contains_key("preset") && table.contains_key("over") => {
            let (Some(preset), Some(over)) = (preset("preset")?, preset("over")?) else { unreachable!() };
            if preset == over {
                return Err(format!("boundary: `preset` and `over` are both {}", preset.to_string().trim()));
            }
            Ok(Boundary::Advantage { metric, preset, over })
        }
        _ => Err(format!("boundary: {EXPECTED}, got {v}")),
    }
}

fn positive(origin: &str, key: &str, v: Option<i64>, default: i64) -> Result<i64, String> {
    match v.unwrap_or(default) {
        n if n >= 0 => Ok(n),
        n => Err(format!("{origin}: [explore] {key}: expected a non-negative integer, got {n}")),
    }
}

impl ExploreSpec {
    /// Reads and validates an explore file; every error is one line naming the file
    /// and the key.
    pub fn load(path: &Path, overrides: &Overrides) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        Self::parse(path, &text, overrides)
    }

    /// Validates the text of an explore file read from `path`.
    pub fn parse(path: &Path, text: &str, overrides: &Overrides) -> Result<Self, String> {
        let origin = path.display().to_string();
        let file: File = toml::from_str(text).map_err(|e| {
            let line = error_line(text, &e).map_or(String::new(), |l| l.to_string());
            format!("{origin}:{line}: {}", error_message(&e))
        })?;
        let at = |what: String| format!("{origin}: [explore] {what}");
        let boundary = boundary(&file.explore.boundary).map_err(at)?;
        let base_text = toml::to_string(&file.base).map_err(|e| format!("{origin}: [base]: {e}"))?;
        let base = Scenario::from_toml(&base_text).map_err(|e| format!("{origin}: [base]: {}", error_message(&e)))?;
        let base = base.with(&overrides.set).map_err(|e| format!("--set: {e}"))?;
        if let Some((p, _)) = overrides.set.iter().find(|(p, _)| p.parameter().path == "preset")
            && matches!(boundary, Boundary::Advantage { .. })
        {
            return Err(format!(
                "--set {}: {origin}: [explore] boundary chooses the presets of its runs; drop it",
                p.path()
            ));
        }
        let mut axes = Vec::new();
        for (key, v) in &file.explore.axes {
            let path = ParamRef::parse(key).map_err(|e| at(format!("axes: `{key}`: {e}")))?;
            if !matches!(path.parameter().kind, Kind::Real | Kind::OptionalReal | Kind::Vector(_)) {
                return Err(at(format!("axes: `{key}`: expected a numeric parameter")));
            }
            let (range, log) = match v.as_table() {
                Some(t) if t.len() == 1 && t.contains_key("log") => (pair(&t["log"]), true),
                Some(t) if t.len() == 1 && t.contains_key("linear") => (pair(&t["linear"]), false),
                Some(_) => (None, false),
                None => (pair(v), false),
            };
            let (low, high) = range.ok_or_else(|| {
                at(format!("axes: `{key}`: expected [low, high], {{ linear = [low, high] }} or {{ log = [low, high] }}, got {v}"))
            })?;
            if let Some((p, _)) = overrides.set.iter().find(|(p, _)| p.overlaps(&path)) {
                return Err(format!(
                    "--set {} overrides the axis `{key}` of {origin}: [explore] axes; drop it or edit the axis",
                    p.path()
                ));
            }
            axes.push(Axis { path, low, high, log });
        }
        let initial = match overrides.initial {
            Some(n) => n,
            None => positive(&origin, "initial", file.explore.initial, DEFAULT_INITIAL as i64)? as usize,
        };
        let levels = match overrides.levels {
            Some(n) => n,
            None => u32::try_from(positive(&origin, "levels", file.explore.levels, i64::from(DEFAULT_LEVELS))?)
                .map_err(|_| at("levels: too large".into()))?,
        };
        let budget = match overrides.budget {
            Some(n) => n,
            None => positive(&origin, "budget", file.explore.budget, DEFAULT_BUDGET as i64)? as usize,
        };
        let halo = overrides.halo.or(file.explore.halo).unwrap_or(false);
        // The initial grid against the budget before the lattice's values are computed.
        let needed =
            (initial as u64).checked_pow(axes.len() as u32).map(|n| n.saturating_mul(boundary.runs_per_point() as u64));
        if let Some(needed) = needed.filter(|&n| initial >= 2 && axes.len() <= super::MAX_AXES && n > budget as u64) {
            return Err(at(format!("budget = {budget}: the initial grid alone needs {needed} runs")));
        }
        let lattice = Lattice::new(axes, initial, levels).map_err(|e| at(e.to_string()))?;
        // Every corner of the box must make a valid scenario, with every preset.
        for corner in 0..(1usize << lattice.dims()) {
            let mut c = [0u32; super::MAX_AXES];
            for (k, ck) in c.iter_mut().enumerate().take(lattice.dims()) {
                *ck = if (corner >> k) & 1 == 1 { (lattice.n - 1) as u32 } else { 0 };
            }
            for preset in boundary.presets() {
                lattice.scenario(&base, &c, preset).map_err(|e| at(format!("axes: at a corner of the box: {e}")))?;
            }
        }
        let search = Search { lattice, boundary, halo, budget };
        super::Explorer::new(search.clone()).map_err(|e| at(e.to_string()))?;
        Ok(Self { name: file.name, description: file.description, text: text.to_owned(), base, search })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ExploreSpec, String> {
        ExploreSpec::parse(Path::new("e.toml"), text, &Overrides::default())
    }

    const GOOD: &str = r#"
name = "stability"
[base]
preset = "fosmc-sta"
[explore]
boundary = "status"
initial = 5
levels = 3
[explore.axes]
"surface.alpha" = [0.0, 0.9]
"surface.lambda" = { log = [1, 20] }
"#;

    #[test]
    fn a_file_gives_a_search() {
        let spec = parse(GOOD).unwrap();
        assert_eq!(spec.name, "stability");
        let l = &spec.search.lattice;
        assert_eq!((l.dims(), l.n, spec.search.budget, spec.search.halo), (2, 33, DEFAULT_BUDGET, false));
        assert!(l.axes[1].log && l.axes[0].path.path() == "surface.alpha");
        let with = ExploreSpec::parse(
            Path::new("e.toml"),
            GOOD,
            &Overrides { levels: Some(1), budget: Some(99), halo: Some(true), ..Overrides::default() },
        )
        .unwrap();
        assert_eq!((with.search.lattice.n, with.search.budget, with.search.halo), (9, 99, true));
        let adv = parse(&GOOD.replace(
            "boundary = \"status\"",
            "boundary = { metric = \"ise_x_post\", preset = \"fosmc-sta\", over = \"ismc-sta\" }",
        ))
        .unwrap();
        assert_eq!(adv.search.boundary.runs_per_point(), 2);
        let t =
            parse(&GOOD.replace("boundary = \"status\"", "boundary = { metric = \"pos_err_max_post\", above = 0.1 }"))
                .unwrap();
        assert_eq!(
            t.search.boundary,
            Boundary::Threshold { metric: "pos_err_max_post".into(), bound: 0.1, below: false }
        );
    }

    #[test]
    fn bad_files_get_one_line_naming_the_key() {
        let cases = [
            (GOOD.replace("\"status\"", "\"ok\""), "e.toml: [explore] boundary: expected \"status\""),
            (GOOD.replace("\"status\"", "{ metric = \"nope\", below = 1 }"), "metric `nope` is not a metric (expected"),
            (
                GOOD.replace("\"status\"", "{ metric = \"pos_err_max_pots\", below = 1 }"),
                "metric `pos_err_max_pots` is not a metric; did you mean `pos_err_max_post`? (expected one of: ise_x,",
            ),
            (GOOD.replace("\"status\"", "{ metric = \"ise_x\", below = \"x\" }"), "`below`: expected a finite number"),
            (
                GOOD.replace("\"status\"", "{ metric = \"ise_x\", preset = \"ismc\", over = \"ismc\" }"),
                "`preset` and `over` are both",
            ),
            (GOOD.replace("[0.0, 0.9]", "[0.9, 0.0]"), "axis `surface.alpha`: expected finite ends with low < high"),
            (GOOD.replace("[0.0, 0.9]", "0.5"), "axes: `surface.alpha`: expected [low, high]"),
            (GOOD.replace("\"surface.alpha\"", "\"surface.alfa\""), "axes: `surface.alfa`"),
            (GOOD.replace("[1, 20]", "[-1, 20]"), "axis `surface.lambda`"),
            (GOOD.replace("levels = 3", "levels = -1"), "levels: expected a non-negative integer"),
            (GOOD.replace("levels = 3", "levels = 40"), "more than"),
            (GOOD.replace("initial = 5", "initial = 1"), "initial: expected at least 2"),
            (GOOD.replace("[0.0, 0.9]", "[0.0, 1.5]"), "at a corner of the box"),
            (
                GOOD.replace("\"surface.alpha\" = [0.0, 0.9]", "\"reaching.switching\" = [0, 1]"),
                "expected a numeric parameter",
            ),
            (GOOD.replace("halo", "hallo").replace("initial = 5", "initial = 5\nhallo = true"), "e.toml:"),
        ];
        for (text, expected) in cases {
            let e = parse(&text).unwrap_err();
            assert!(e.contains(expected) && !e.contains('\n'), "{e}\n  expected: {expected}");
        }
    }

    #[test]
    fn a_parameter_is_set_in_one_place() {
        let overlapping = GOOD.replace(
            "\"surface.lambda\" = { log = [1, 20] }",
            "\"fault.loss\" = [0, 0.5]\n\"fault.loss[0]\" = [0, 0.9]",
        );
        let e = parse(&overlapping).unwrap_err();
        assert!(e.contains("axis `fault.loss[0]`: also set by the axis `fault.loss`"), "{e}");
        assert!(parse(&overlapping.replace("\"fault.loss\" =", "\"fault.loss[1]\" =")).is_ok());
        let with = |set: &str, text: &str| {
            let set = wmr_scenario::scenario::parse_overrides(&[set.to_owned()]).unwrap();
            ExploreSpec::parse(Path::new("e.toml"), text, &Overrides { set, ..Overrides::default() })
        };
        let e = with("surface.lambda[1]=3", GOOD).unwrap_err();
        assert!(e.contains("--set surface.lambda[1] overrides the axis `surface.lambda`"), "{e}");
        assert!(with("surface.epsilon=0.7", GOOD).is_ok() && with("preset=ismc-sta", GOOD).is_ok());
        let advantage = GOOD.replace(
            "boundary = \"status\"",
            "boundary = { metric = \"ise_x_post\", preset = \"fosmc-sta\", over = \"ismc-sta\" }",
        );
        let e = with("preset=ismc-era", &advantage).unwrap_err();
        assert!(e.contains("--set preset") && e.contains("boundary") && !e.contains('\n'), "{e}");
    }

    #[test]
    fn an_initial_grid_above_the_budget_is_refused_before_the_lattice_is_built() {
        let start = std::time::Instant::now();
        let line = GOOD.replace("\"surface.lambda\" = { log = [1, 20] }\n", "");
        let e =
            parse(&line.replace("initial = 5", "initial = 67108864").replace("levels = 3", "levels = 0")).unwrap_err();
        assert!(e.contains("budget = 100000: the initial grid alone needs 67108864 runs"), "{e}");
        assert!(start.elapsed().as_secs_f64() < 1.0, "{:?}", start.elapsed());
    }
}
