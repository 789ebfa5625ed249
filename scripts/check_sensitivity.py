"""Check `wmr sensitivity` against SALib's `sobol.analyze` on the same rows.

    python scripts/check_sensitivity.py results/sensitivity indices.json [--metric ise_x_post]

The first argument is a results folder of a sweep with a Saltelli design (one block,
no grid axes), the second the output of
`wmr sensitivity RESULTS --metric M --format json`. The metric column in index order is
the design's output vector in SALib's layout (A, AB1..ABd, [BA1..BAd], B per base
sample), so SALib's `sobol.analyze` with the same `calc_second_order` must give the same
S1, ST (and S2) to rounding: the estimators are the same (Saltelli 2010 first order,
Jansen total order, on outputs standardised by their mean and standard deviation).
Exits 1 if any index differs by more than 1e-8.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from SALib.analyze import sobol

TOLERANCE = 1e-8


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path)
    parser.add_argument("indices", type=Path)
    parser.add_argument("--metric", default="ise_x_post")
    args = parser.parse_args()

    table = args.results / "runs.parquet" if args.results.is_dir() else args.results
    runs = pd.read_parquet(table).sort_values("index")
    ours = json.loads(args.indices.read_text())
    if ours["metric"] != args.metric:
        print(f"{args.indices}: indices of {ours['metric']}, not {args.metric}", file=sys.stderr)
        return 2
    failures = 0
    for group in ours["groups"]:
        if group["method"] != "saltelli":
            continue
        rows = runs[runs["block"] == group["block"]]
        if group["used"] != group["samples"] or group["missing"]:
            print(f"block {group['block']}: rows without a value; the check needs a complete design", file=sys.stderr)
            return 2
        names = [f["name"] for f in group["factors"]]
        d = len(names)
        second = bool(group["second_order"])
        per = 2 * d + 2 if second else d + 2
        roles = rows["design_role"].tolist()
        expected = ["A", *[f"AB{k}" for k in range(1, d + 1)], *([f"BA{k}" for k in range(1, d + 1)] if second else []), "B"]
        if roles != expected * group["samples"]:
            print(f"block {group['block']}: the rows are not in SALib's order", file=sys.stderr)
            return 1
        y = rows[args.metric].to_numpy(dtype=float)
        assert len(y) == per * group["samples"]
        problem = {"num_vars": d, "names": names, "bounds": [[0.0, 1.0]] * d}
        salib = sobol.analyze(problem, y, calc_second_order=second, num_resamples=10, print_to_console=False, seed=1)
        worst = 0.0
        for k, factor in enumerate(group["factors"]):
            for key in ("S1", "ST"):
                diff = abs(factor[key] - salib[key][k])
                worst = max(worst, diff)
                if not diff <= TOLERANCE:
                    failures += 1
                    print(f"  {factor['name']} {key}: wmr {factor[key]!r}, SALib {salib[key][k]!r}", file=sys.stderr)
        if second:
            for pair in group["second_order"]:
                j, k = names.index(pair["a"]), names.index(pair["b"])
                diff = abs(pair["S2"] - salib["S2"][j, k])
                worst = max(worst, diff)
                if not diff <= TOLERANCE:
                    failures += 1
                    print(f"  S2 {pair['a']} x {pair['b']}: wmr {pair['S2']!r}, SALib {salib['S2'][j, k]!r}", file=sys.stderr)
        s1 = ", ".join(f"{n} {v:.4f}" for n, v in zip(names, salib["S1"]))
        st = ", ".join(f"{n} {v:.4f}" for n, v in zip(names, salib["ST"]))
        print(f"block {group['block']}: N = {group['samples']}, {d} factors, {args.metric}")
        print(f"  SALib S1: {s1}")
        print(f"  SALib ST: {st}")
        print(f"  largest difference from wmr: {worst:.2e} (tolerance {TOLERANCE:g})")
    if failures:
        print(f"{failures} index(es) differ from SALib by more than {TOLERANCE:g}", file=sys.stderr)
        return 1
    print("wmr sensitivity agrees with SALib's sobol.analyze")
    return 0


if __name__ == "__main__":
    sys.exit(main())
