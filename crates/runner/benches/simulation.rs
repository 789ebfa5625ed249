//! Benchmarks of one default simulation (30 s at h = 1 ms, the paper's fault) per preset,
//! and of the per-run work of the sweep engine around it.
//!
//! `cargo bench -p wmr-runner --bench simulation`

use divan::{Bencher, black_box};
use wmr_runner::scenario::{Scenario, parse_overrides};
use wmr_runner::simulation::{Workspace, simulate};

fn main() {
    divan::main();
}

const PRESETS: [&str; 4] = ["ismc", "ismc-era", "ismc-sta", "fosmc-sta"];

fn scenario(preset: &str) -> Scenario {
    Scenario::default().with(&parse_overrides(&[format!("preset={preset}")]).unwrap()).expect("valid preset")
}

/// One 30 s run on the circle, buffers reused as in a sweep.
#[divan::bench(args = PRESETS, sample_count = 10, sample_size = 1)]
fn default_run(bencher: Bencher, preset: &str) {
    let s = scenario(preset);
    let mut ws = Workspace::default();
    bencher.bench_local(|| simulate(black_box(&s), &mut ws));
}

/// Applying typed overrides to a block's scenario, validating and hashing it: the
/// engine's per-run overhead before simulating.
#[divan::bench]
fn resolve_and_hash(bencher: Bencher) {
    let overrides =
        parse_overrides(&["preset=fosmc-sta".into(), "surface.alpha=0.6".into(), "trajectory=eight".into()]).unwrap();
    let base = Scenario::default();
    bencher.bench(|| {
        let s = black_box(base).with(black_box(&overrides)).unwrap();
        s.run_id()
    });
}
