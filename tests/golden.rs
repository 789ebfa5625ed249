//! The paper's comparison as a regression check: the metrics of the 12 default cases
//! (4 presets × 3 trajectories, default fault, the default fractional method) are compared
//! with `tests/golden/paper_cases.json`, which records the method that produced them and
//! the relative tolerance of the comparison, so that any change of behaviour is seen.
//!
//! After an intended change, regenerate the file with
//! `WMR_UPDATE_GOLDEN=1 cargo test --release --test golden` and review the diff.

use std::path::Path;

use serde_json::{Map, Value, json};
use wmr_controller::{FractionalMethod, Preset};
use wmr_model::{METRICS, Named, Trajectory};
use wmr_scenario::scenario::Scenario;
use wmr_scenario::simulation::{Status, Workspace, simulate};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/paper_cases.json");
/// Relative tolerance written into a regenerated file: loose enough for a different
/// compiler's floating-point contraction, tight enough to catch any change of the model
/// or controller.
const RTOL: f64 = 1e-7;

fn golden() -> Value {
    serde_json::from_str(&std::fs::read_to_string(Path::new(GOLDEN)).expect("tests/golden/paper_cases.json")).unwrap()
}

fn cases(method: FractionalMethod) -> Map<String, Value> {
    let mut out = Map::new();
    for trajectory in Trajectory::ALL {
        for preset in Preset::PAPER {
            let mut scenario = Scenario { preset, trajectory, ..Scenario::default() };
            scenario.surface.method = method;
            let record = simulate(&scenario.resolve().unwrap(), &mut Workspace::default());
            assert_eq!(record.status, Status::Ok, "{preset:?} on {trajectory:?}: {:?}", record.message);
            let values = record.metrics.unwrap().values();
            let metrics: Map<String, Value> = METRICS
                .iter()
                .zip(values)
                .map(|(m, v)| (m.name.to_owned(), v.map_or(Value::Null, Value::from)))
                .collect();
            out.insert(format!("{}/{}", trajectory.name(), preset.name()), Value::Object(metrics));
        }
    }
    out
}

#[test]
fn twelve_paper_cases_match_the_golden_file() {
    if std::env::var_os("WMR_UPDATE_GOLDEN").is_some() {
        let method = FractionalMethod::default();
        let file = json!({ "method": method.name(), "rtol": RTOL, "cases": cases(method) });
        std::fs::write(GOLDEN, serde_json::to_string_pretty(&file).unwrap() + "\n").unwrap();
        return;
    }
    let want = golden();
    let method: FractionalMethod = serde_json::from_value(want["method"].clone()).expect("the golden file's method");
    assert_eq!(method, FractionalMethod::default(), "the golden file records the default method");
    let rtol = want["rtol"].as_f64().expect("the golden file's rtol");
    let want = want["cases"].as_object().unwrap();
    assert_eq!(want.len(), 12);
    let got = cases(method);
    let mut mismatches = Vec::new();
    for (case, metrics) in want {
        for (name, expected) in metrics.as_object().unwrap() {
            let actual = &got[case][name];
            match (expected.as_f64(), actual.as_f64()) {
                (Some(e), Some(a)) if (a - e).abs() <= rtol * e.abs().max(1e-12) => {}
                (None, None) => {}
                _ => mismatches.push(format!("{case} {name}: golden {expected}, now {actual}")),
            }
        }
    }
    assert!(mismatches.is_empty(), "{} metric(s) changed:\n{}", mismatches.len(), mismatches.join("\n"));
}

#[test]
fn the_reference_method_gives_the_golden_numbers_up_to_the_runs_own_sensitivity() {
    // gl-full, the definition, against the golden file of the default method: every
    // metric within 1e-8 relative, but the torque chattering of the fractional runs, which
    // moves by ~1e-6 when the initial pose moves by 1e-15 (the power |e|^ε with ε < 1
    // amplifies rounding near e = 0; measured in crates/controller/tests/methods.rs).
    let want = golden();
    let got = cases(FractionalMethod::GlFull);
    for (case, metrics) in want["cases"].as_object().unwrap() {
        for (name, expected) in metrics.as_object().unwrap() {
            let (Some(e), Some(a)) = (expected.as_f64(), got[case][name].as_f64()) else {
                assert_eq!(expected, &got[case][name], "{case} {name}");
                continue;
            };
            let tolerance = if name.starts_with("chatter") { 1e-5 } else { 1e-8 };
            assert!((a - e).abs() <= tolerance * e.abs().max(1e-12), "{case} {name}: golden {e}, gl-full {a}");
        }
    }
}

#[test]
fn presets_rank_as_the_golden_numbers_say() {
    // With the default gains FOSMC+STA tracks best on every reference, then ISMC+ERA,
    // ISMC+STA and ISMC (the ranking of docs/model.md §9) — by every integral error of
    // x and y, over the whole run and after the fault, by the peak error after the fault
    // and by the recovery time. Torque chattering ranks the other way round.
    let want = golden();
    let want = want["cases"].as_object().unwrap();
    let rank = |trajectory: Trajectory, metric: &str| {
        let value = |p: &Preset| want[&format!("{}/{}", trajectory.name(), p.name())][metric].as_f64().unwrap();
        let mut ranked = Preset::PAPER.to_vec();
        ranked.sort_by(|a, b| value(a).total_cmp(&value(b)));
        ranked
    };
    let tracking = ["ise_x", "iae_x", "itae_x", "ise_y", "iae_y", "itae_y"];
    let post = ["ise_x_post", "iae_x_post", "itae_x_post", "ise_y_post", "iae_y_post", "itae_y_post"];
    for trajectory in Trajectory::ALL {
        for metric in tracking.iter().chain(&post).chain(&["pos_err_max_post", "recovery_time"]) {
            assert_eq!(
                rank(trajectory, metric),
                [Preset::FOSMC_STA, Preset::ISMC_ERA, Preset::ISMC_STA, Preset::ISMC],
                "{trajectory:?} {metric}"
            );
        }
        assert_eq!(rank(trajectory, "chatter_right").last(), Some(&Preset::FOSMC_STA), "{trajectory:?}");
    }
}

/// `convergence_time` recomputed from the recorded trace of every step (a second
/// method: the stored series instead of the streaming accumulator) for every paper case.
#[test]
fn convergence_time_agrees_with_the_trace_of_every_step() {
    use wmr_scenario::simulation::{TRACE_COLUMNS, Trace, simulate_with_probe};
    let col = |trace: &Trace, name: &str| trace.columns[TRACE_COLUMNS.iter().position(|c| *c == name).unwrap()].clone();
    for trajectory in Trajectory::ALL {
        for preset in Preset::PAPER {
            let scenario = Scenario { preset, trajectory, ..Scenario::default() }.resolve().unwrap();
            let mut trace = Trace::new(1);
            let record = simulate_with_probe(&scenario, &mut Workspace::default(), &mut trace);
            let (t, ex, ey) = (col(&trace, "t"), col(&trace, "e_x"), col(&trace, "e_y"));
            let pre: Vec<usize> = (0..t.len()).filter(|&k| t[k] < scenario.fault.onset - 1e-9).collect();
            let outside: Vec<usize> =
                pre.iter().copied().filter(|&k| ex[k].hypot(ey[k]) >= scenario.solver.recovery_band).collect();
            let expected = match outside.last() {
                None => Some(0.0),
                Some(&k) if k == *pre.last().unwrap() => None,
                Some(&k) => Some(t[k] + scenario.solver.step),
            };
            let got = record.metrics.unwrap().convergence_time;
            assert_eq!(got, expected, "{preset:?} on {trajectory:?}");
            // Every paper case converges within the first two seconds.
            assert!(got.is_some_and(|c| c > 0.5 && c < 2.0), "{preset:?} on {trajectory:?}: {got:?}");
        }
    }
}
