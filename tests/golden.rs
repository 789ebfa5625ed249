//! The paper's comparison as a regression check: the metrics of the 12 default cases
//! (4 presets × 3 trajectories, default fault, `gl-full`) are compared with
//! `tests/golden/paper_cases.json`, so that any change of behaviour is seen.
//!
//! After an intended change, regenerate the file with
//! `WMR_UPDATE_GOLDEN=1 cargo test --release --test golden` and review the diff.

use std::path::Path;

use serde_json::{Map, Value};
use wmr_controller::Preset;
use wmr_model::{METRICS, Named, Trajectory};
use wmr_runner::scenario::Scenario;
use wmr_runner::simulation::{Status, Workspace, simulate};

const GOLDEN: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/paper_cases.json");
/// Relative tolerance: loose enough for a different compiler's floating-point
/// contraction, tight enough to catch any change of the model or controller.
const RTOL: f64 = 1e-7;

fn cases() -> Map<String, Value> {
    let mut out = Map::new();
    for trajectory in Trajectory::ALL {
        for preset in Preset::PAPER {
            let scenario = Scenario { preset, trajectory, ..Scenario::default() }.resolve().unwrap();
            let record = simulate(&scenario, &mut Workspace::default());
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
    let got = cases();
    if std::env::var_os("WMR_UPDATE_GOLDEN").is_some() {
        let text = serde_json::to_string_pretty(&Value::Object(got)).unwrap() + "\n";
        std::fs::write(GOLDEN, text).unwrap();
        return;
    }
    let text = std::fs::read_to_string(Path::new(GOLDEN)).expect("tests/golden/paper_cases.json");
    let want: Map<String, Value> = serde_json::from_str(&text).unwrap();
    assert_eq!(want.len(), 12);
    let mut mismatches = Vec::new();
    for (case, metrics) in &want {
        for (name, expected) in metrics.as_object().unwrap() {
            let actual = &got[case][name];
            match (expected.as_f64(), actual.as_f64()) {
                (Some(e), Some(a)) if (a - e).abs() <= RTOL * e.abs().max(1e-12) => {}
                (None, None) => {}
                _ => mismatches.push(format!("{case} {name}: golden {expected}, now {actual}")),
            }
        }
    }
    assert!(mismatches.is_empty(), "{} metric(s) changed:\n{}", mismatches.len(), mismatches.join("\n"));
}

#[test]
fn presets_rank_as_the_golden_numbers_say() {
    // With the default gains FOSMC+STA tracks best on every reference, then ISMC+ERA,
    // ISMC+STA and ISMC (the ranking DEFAULTS.md reports) — by every integral error of
    // x and y, over the whole run and after the fault, by the peak error after the fault
    // and by the recovery time. Torque chattering ranks the other way round.
    let text = std::fs::read_to_string(Path::new(GOLDEN)).expect("tests/golden/paper_cases.json");
    let want: Map<String, Value> = serde_json::from_str(&text).unwrap();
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
