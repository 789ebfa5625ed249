//! Benchmarks of one default simulation (30 s at h = 1 ms, the paper's fault, `gl-full`)
//! per preset, and of the per-run work of the sweep engine around it.
//!
//! `cargo bench -p wmr-runner --bench simulation`

use divan::{Bencher, black_box};
use wmr_runner::scenario::{self, Scenario};
use wmr_runner::simulation::{Workspace, simulate};

fn main() {
    divan::main();
}

const PRESETS: [&str; 4] = ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"];

fn scenario(preset: &str) -> Scenario {
    scenario::build(None, &[("preset".into(), serde_json::json!(preset))]).expect("valid preset")
}

/// One 30 s run on the circle, buffers reused as in a sweep.
#[divan::bench(args = PRESETS, sample_count = 10, sample_size = 1)]
fn default_run(bencher: Bencher, preset: &str) {
    let s = scenario(preset);
    let mut ws = Workspace::default();
    bencher.bench_local(|| simulate(black_box(&s), &mut ws));
}

/// Building, validating and hashing one scenario from overrides: the engine's per-run
/// overhead before simulating.
#[divan::bench]
fn resolve_and_hash(bencher: Bencher) {
    let overrides = vec![
        ("preset".to_owned(), serde_json::json!("fosmc-sta")),
        ("surface.alpha".to_owned(), serde_json::json!(0.6)),
        ("trajectory".to_owned(), serde_json::json!("eight")),
    ];
    let base = Scenario::default().to_tree();
    bencher.bench(|| {
        let s = scenario::build(Some(black_box(&base)), black_box(&overrides)).unwrap();
        s.run_id()
    });
}
