"""Check `wmr sensitivity` against SALib's `sobol.analyze` and `morris.analyze` on the same rows.

    python scripts/check_sensitivity.py RESULTS INDICES [--metric ise_x_post]

RESULTS is a results folder (or its runs.parquet) of a sweep with sensitivity designs
(each design one block, no grid axes), INDICES the output of
`wmr sensitivity RESULTS --metric M --format json`. Every group of INDICES is checked:

* Saltelli: the metric column in index order is the design's output vector in SALib's
  layout (A, AB1..ABd, [BA1..BAd], B per base sample), so `sobol.analyze` with the same
  `calc_second_order` must give the same S1, ST (and S2): the estimators are the same
  (Saltelli 2010 first order, Jansen total order, on outputs standardised by their mean
  and standard deviation).
* Morris: the rows ordered by trajectory (`design_sample`) and step (`design_role`
  step0..stepd) give the input matrix X (the factors' parameter columns, in physical
  units) and the output vector Y that `morris.analyze` reads as consecutive trajectories
  of d + 1 rows. SALib takes only the direction of each step from X and divides the
  output difference by Δ = p / (2 (p − 1)) of the unit interval, computed from
  `num_levels`; the script first checks, in unit coordinates recovered from the sweep
  file's distributions, that every step moves exactly one factor by ±Δ on the grid of
  `levels` levels, then compares μ, μ* and σ. μ*_conf is not compared: both are
  bootstrap half-widths, drawn with different random generators.

Exits 1 if any index differs by more than 1e-8 or a Morris design is not what SALib
assumes, 2 if there is nothing to check (no design group, rows without a value,
grid groups).
"""

import argparse
import json
import math
import re
import sys
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from SALib.analyze import morris, sobol

TOLERANCE = 1e-8
# The distributions a sensitivity factor may have, as in the sweep file.
DISTRIBUTIONS = ("uniform", "log-uniform", "int-uniform", "choice")


class Refused(Exception):
    """The check cannot be made on these rows (exit 2)."""


class CheckFailed(Exception):
    """The design is not the one the comparison assumes (exit 1)."""


def spec_of(table: Path) -> tuple[dict, dict]:
    """The table's manifest and the sweep file it keeps, parsed."""
    manifest = json.loads(pq.read_metadata(table).metadata[b"wmr.manifest"])
    return manifest, tomllib.loads(manifest["spec_text"])


def flat_axes(axes: dict, prefix: str = "") -> dict:
    """`{"surface": {"alpha": {...}}}` and `{"surface.alpha": {...}}` alike as paths."""
    out = {}
    for key, value in axes.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict) and value and not set(value) <= set(DISTRIBUTIONS):
            out.update(flat_axes(value, f"{path}."))
        else:
            out[path] = value
    return out


def block_design(spec: dict, block: str) -> dict:
    if "sensitivity" in spec:
        if block != "main":
            raise Refused(f"block {block}: not in the sweep file")
        return spec["sensitivity"]
    for i, b in enumerate(spec.get("block", [])):
        if b.get("name", f"block-{i}") == block and "sensitivity" in b:
            return b["sensitivity"]
    raise Refused(f"block {block}: no sensitivity design in the sweep file")


def to_unit(dist: dict, x: np.ndarray) -> np.ndarray:
    if "uniform" in dist:
        low, high = dist["uniform"]
        return (x - low) / (high - low)
    if "log-uniform" in dist:
        low, high = dist["log-uniform"]
        return (np.log(x) - math.log(low)) / (math.log(high) - math.log(low))
    raise Refused(f"distribution {dist}: not a continuous factor")


def factor_column(rows: pd.DataFrame, name: str, columns: list) -> np.ndarray:
    """The values of a factor: its column, or the equal columns of a whole vector."""
    mine = [c for c, p in columns if p == name or re.fullmatch(re.escape(name) + r"\[\d+\]", p)]
    if not mine:
        raise Refused(f"factor {name}: no parameter column in the table")
    values = [rows[c].to_numpy(dtype=float) for c in mine]
    for c, v in zip(mine[1:], values[1:]):
        if not np.array_equal(v, values[0]):
            raise CheckFailed(f"factor {name}: column {c} differs from {mine[0]} (a whole vector moves together)")
    return values[0]


def compare(labels: list, ours, theirs) -> tuple[float, float, int]:
    """Largest absolute and relative difference, and how many exceed the tolerance."""
    worst = rel = 0.0
    bad = 0
    for name, a, b in zip(labels, ours, theirs):
        diff = abs(a - b)
        worst = max(worst, diff)
        if b != 0:
            rel = max(rel, diff / abs(b))
        if not diff <= TOLERANCE:
            bad += 1
            print(f"  {name}: wmr {float(a)!r}, SALib {float(b)!r}", file=sys.stderr)
    return worst, rel, bad


def check_saltelli(group: dict, rows: pd.DataFrame, metric: str) -> int:
    names = [f["name"] for f in group["factors"]]
    d = len(names)
    second = bool(group["second_order"])
    per = 2 * d + 2 if second else d + 2
    roles = rows["design_role"].tolist()
    expected = ["A", *[f"AB{k}" for k in range(1, d + 1)], *([f"BA{k}" for k in range(1, d + 1)] if second else []), "B"]
    if roles != expected * group["samples"]:
        raise CheckFailed(f"block {group['block']}: the rows are not in SALib's order")
    y = rows[metric].to_numpy(dtype=float)
    assert len(y) == per * group["samples"]
    problem = {"num_vars": d, "names": names, "bounds": [[0.0, 1.0]] * d}
    salib = sobol.analyze(problem, y, calc_second_order=second, num_resamples=10, print_to_console=False, seed=1)
    failures = 0
    print(f"block {group['block']}: Saltelli, N = {group['samples']}, {d} factors, {metric}")
    for key in ("S1", "ST"):
        ours = [f[key] for f in group["factors"]]
        worst, _, bad = compare([f"{n} {key}" for n in names], ours, salib[key])
        failures += bad
        values = ", ".join(f"{n} {v:.4f}" for n, v in zip(names, salib[key]))
        print(f"  SALib {key}: {values}")
        print(f"    largest |difference| from wmr: {worst:.1e}")
    if second:
        pairs = group["second_order"]
        labels = [f"S2 {p['a']} x {p['b']}" for p in pairs]
        theirs = [salib["S2"][names.index(p["a"]), names.index(p["b"])] for p in pairs]
        worst, _, bad = compare(labels, [p["S2"] for p in pairs], theirs)
        failures += bad
        print(f"  S2: largest |difference| from wmr: {worst:.1e}")
    return failures


def check_morris(group: dict, rows: pd.DataFrame, metric: str, spec: dict, columns: list) -> int:
    names = [f["name"] for f in group["factors"]]
    d, r = len(names), group["samples"]
    design = block_design(spec, group["block"])
    levels = int(design.get("levels", 4))
    axes = flat_axes(design["axes"])
    # The design's trajectory order: by trajectory, then step0..stepd.
    step = rows["design_role"].str.fullmatch(r"step\d+")
    if not step.all():
        raise CheckFailed(f"block {group['block']}: rows without a Morris role")
    rows = rows.assign(_step=rows["design_role"].str[4:].astype(int)).sort_values(["design_sample", "_step"])
    expected = pd.DataFrame({"design_sample": np.repeat(np.arange(r), d + 1), "_step": np.tile(np.arange(d + 1), r)})
    if not (rows[["design_sample", "_step"]].to_numpy() == expected.to_numpy()).all():
        raise CheckFailed(f"block {group['block']}: the rows are not {r} trajectories of steps 0..{d}")
    x = np.column_stack([factor_column(rows, n, columns) for n in names])
    y = rows[metric].to_numpy(dtype=float)

    # What morris.analyze takes on faith: one factor per step, each by ±Δ on the grid.
    delta = levels / (2.0 * (levels - 1))
    u = np.column_stack([to_unit(axes[n], x[:, k]) for k, n in enumerate(names)]).reshape(r, d + 1, d)
    if not np.allclose(u * (levels - 1), np.round(u * (levels - 1)), atol=1e-9):
        raise CheckFailed(f"block {group['block']}: a point off the grid of {levels} levels")
    moves = np.diff(u, axis=1)
    moved = np.abs(moves) > 1e-9
    if not (moved.sum(axis=2) == 1).all() or not (moved.sum(axis=1) == 1).all():
        raise CheckFailed(f"block {group['block']}: a step that does not move exactly one factor, once per trajectory")
    if not np.allclose(np.abs(moves[moved]), delta, rtol=0, atol=1e-9):
        raise CheckFailed(f"block {group['block']}: a step other than Δ = {delta} of the unit interval")

    problem = {"num_vars": d, "names": names, "bounds": [[float(x[:, k].min()), float(x[:, k].max())] for k in range(d)]}
    salib = morris.analyze(problem, x, y, num_levels=levels, num_resamples=100, seed=1, print_to_console=False)
    failures = 0
    print(f"block {group['block']}: Morris, r = {r} trajectories, {d} factors, {levels} levels, {metric}")
    for key in ("mu", "mu_star", "sigma"):
        ours = [f[key] for f in group["factors"]]
        theirs = np.asarray(salib[key], dtype=float)
        worst, rel, bad = compare([f"{n} {key}" for n in names], ours, theirs)
        failures += bad
        values = ", ".join(f"{n} {v:.4g}" for n, v in zip(names, theirs))
        print(f"  SALib {key}: {values}")
        print(f"    largest |difference| from wmr: {worst:.1e} (relative {rel:.1e})")
    print("  mu_star_conf not compared (bootstrap with another random generator)")
    return failures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("indices", type=Path)
    parser.add_argument("--metric", default="ise_x_post")
    args = parser.parse_args()

    table = args.results / "runs.parquet" if args.results.is_dir() else args.results
    runs = pd.read_parquet(table).sort_values("index")
    manifest, spec = spec_of(table)
    ours = json.loads(args.indices.read_text())
    if ours["metric"] != args.metric:
        print(f"{args.indices}: indices of {ours['metric']}, not {args.metric}", file=sys.stderr)
        return 2
    failures = 0
    checked = 0
    try:
        for group in ours["groups"]:
            if group["group"]:
                raise Refused(f"block {group['block']}: grid groups {group['group']}; the check needs one design per block")
            if group["used"] != group["samples"] or group["missing"]:
                raise Refused(f"block {group['block']}: rows without a value; the check needs a complete design")
            rows = runs[runs["block"] == group["block"]]
            if group["method"] == "saltelli":
                failures += check_saltelli(group, rows, args.metric)
            elif group["method"] == "morris":
                failures += check_morris(group, rows, args.metric, spec, manifest["parameter_columns"])
            else:
                raise Refused(f"block {group['block']}: unknown method {group['method']}")
            checked += 1
    except Refused as e:
        print(f"{args.indices}: {e}", file=sys.stderr)
        return 2
    except CheckFailed as e:
        print(f"{args.indices}: {e}", file=sys.stderr)
        return 1
    if checked == 0:
        print(f"{args.indices}: no design group to check", file=sys.stderr)
        return 2
    if failures:
        print(f"{failures} index(es) differ from SALib by more than {TOLERANCE:g}", file=sys.stderr)
        return 1
    print(f"wmr sensitivity agrees with SALib to {TOLERANCE:g} on {checked} design(s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
