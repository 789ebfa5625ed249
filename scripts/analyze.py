#!/usr/bin/env python3
"""Paper-style comparison of the controller presets from a `wmr sweep` results table.

For each reference trajectory, prints one row per preset (ISMC, ISMC+ERA, ISMC+STA,
FOSMC, FOSMC+ERA, FOSMC+STA, those present) with the ISE, IAE and ITAE of the x and
y tracking errors, as in Tables 2, 3, 5 and 6 of the paper, followed by a ranking of
the presets by ISE_x + ISE_y (or by the metric given with --metric; lower is better).

Only rows whose status is ``ok`` are used. When several rows share a trajectory and
a preset (a sweep over other parameters), each column reports the best (minimum)
value over those rows, the ``rows`` column gives their count, and the ranking uses
the best single run.

The table is computed independently with pandas and with polars (``--engine``);
with ``--engine both`` (the default) the script checks that the two agree to a
relative tolerance of 1e-12 and stops with an error if they do not.

Usage:
    python scripts/analyze.py [results/paper/runs.parquet | results/paper]
        [--engine pandas|polars|both] [--metric NAME] [--csv OUT]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

DEFAULT_TABLE = Path("results/paper/runs.parquet")
TABLE_FILE = "runs.parquet"

PRESETS = ["ismc", "ismc-era", "ismc-sta", "fosmc", "fosmc-era", "fosmc-sta"]
LABELS = {
    "ismc": "ISMC",
    "ismc-era": "ISMC+ERA",
    "ismc-sta": "ISMC+STA",
    "fosmc": "FOSMC",
    "fosmc-era": "FOSMC+ERA",
    "fosmc-sta": "FOSMC+STA",
}
TRAJECTORIES = ["circle", "eight", "lemniscate"]

# Columns of the comparison, in print order: (column, heading).
TABLE_METRICS = [
    ("ise_x", "ISE x"),
    ("iae_x", "IAE x"),
    ("itae_x", "ITAE x"),
    ("ise_y", "ISE y"),
    ("iae_y", "IAE y"),
    ("itae_y", "ITAE y"),
]
METRIC_COLUMNS = [
    "ise_x", "iae_x", "itae_x", "ise_y", "iae_y", "itae_y",
    "ise_theta", "iae_theta", "itae_theta",
    "ise_x_post", "iae_x_post", "itae_x_post", "ise_y_post", "iae_y_post", "itae_y_post",
    "ise_v", "ise_omega", "pos_err_max_post", "pos_err_final", "recovery_time",
    "effort", "tau_peak", "chatter_right", "chatter_left", "fault_est_rms",
]
DEFAULT_SCORE = "ise_x+ise_y"
SCORE = "score"
RTOL = 1e-12


class AnalysisError(Exception):
    """A problem with the input that ends the script with a message."""


def resolve_table(arg: str | None) -> Path:
    """The runs.parquet file named by `arg` (a file, or a results folder holding one)."""
    path = Path(arg) if arg else DEFAULT_TABLE
    if path.is_dir():
        path = path / TABLE_FILE
    if not path.is_file():
        raise AnalysisError(f"results table not found: {path}")
    return path


def score_terms(metric: str | None) -> list[str]:
    """The metric columns summed into the ranking score."""
    return ["ise_x", "ise_y"] if metric is None else [metric]


def score_name(metric: str | None) -> str:
    return "ISE x + ISE y" if metric is None else metric


def check_columns(path: Path, metric: str | None) -> list[str]:
    """The columns to load; fails naming the file when any of them is missing."""
    import pyarrow.parquet as pq

    try:
        names = pq.read_schema(path).names
    except Exception as e:  # noqa: BLE001 - any read error ends the script the same way
        raise AnalysisError(f"cannot read {path} as Parquet: {e}") from e
    needed = ["trajectory", "preset", "status"] + [m for m, _ in TABLE_METRICS]
    for term in score_terms(metric):
        if term not in needed:
            needed.append(term)
    missing = [c for c in needed if c not in names]
    if missing:
        raise AnalysisError(f"{path} lacks required column(s): {', '.join(missing)}")
    if metric is not None and metric not in METRIC_COLUMNS:
        print(f"note: {metric} is not one of the standard metric columns; ranking by it anyway", file=sys.stderr)
    return needed


# A comparison is a dict {(trajectory, preset): {"rows": int, metric: float, ..., "score": float}};
# missing values are NaN.


def compute_pandas(path: Path, columns: list[str], metric: str | None) -> tuple[dict, int]:
    """The comparison computed with pandas, and the number of rows left out (not ok)."""
    import pandas as pd

    try:
        df = pd.read_parquet(path, engine="pyarrow", columns=columns)
    except Exception as e:  # noqa: BLE001 - any read error ends the script the same way
        raise AnalysisError(f"pandas cannot read {path}: {e}") from e
    status = df["status"].astype(str)
    ok = df.loc[status == "ok"].copy()
    ok["trajectory"] = ok["trajectory"].astype(str)
    ok["preset"] = ok["preset"].astype(str)
    terms = score_terms(metric)
    score = ok[terms[0]].astype("float64")
    for term in terms[1:]:
        score = score + ok[term].astype("float64")
    ok[SCORE] = score
    value_columns = [m for m, _ in TABLE_METRICS] + [SCORE]
    grouped = ok.groupby(["trajectory", "preset"], sort=False)
    best = grouped[value_columns].min()
    counts = grouped.size()
    out = {}
    for key, row in best.iterrows():
        entry = {"rows": int(counts.loc[key])}
        for c in value_columns:
            v = row[c]
            entry[c] = float("nan") if pd.isna(v) else float(v)
        out[(str(key[0]), str(key[1]))] = entry
    return out, int(len(df) - len(ok))


def compute_polars(path: Path, columns: list[str], metric: str | None) -> tuple[dict, int]:
    """The comparison computed with polars, and the number of rows left out (not ok)."""
    import polars as pl

    try:
        df = pl.read_parquet(path, columns=columns)
    except Exception as e:  # noqa: BLE001 - any read error ends the script the same way
        raise AnalysisError(f"polars {pl.__version__} cannot read {path}: {e}") from e
    ok = df.filter(pl.col("status").cast(pl.String) == "ok").with_columns(
        pl.col("trajectory").cast(pl.String),
        pl.col("preset").cast(pl.String),
    )
    terms = score_terms(metric)
    score = pl.col(terms[0]).cast(pl.Float64)
    for term in terms[1:]:
        score = score + pl.col(term).cast(pl.Float64)
    # NaN and null both count as missing, as in pandas.
    ok = ok.with_columns(score.alias(SCORE)).with_columns(
        [pl.col(c).cast(pl.Float64).fill_nan(None) for c in [m for m, _ in TABLE_METRICS] + [SCORE]]
    )
    value_columns = [m for m, _ in TABLE_METRICS] + [SCORE]
    best = ok.group_by(["trajectory", "preset"]).agg(
        [pl.len().alias("rows")] + [pl.col(c).min() for c in value_columns]
    )
    out = {}
    for row in best.iter_rows(named=True):
        entry = {"rows": int(row["rows"])}
        for c in value_columns:
            v = row[c]
            entry[c] = float("nan") if v is None else float(v)
        out[(row["trajectory"], row["preset"])] = entry
    return out, int(df.height - ok.height)


def close(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b or abs(a - b) <= RTOL * max(abs(a), abs(b))


def compare(a: dict, b: dict) -> list[str]:
    """Differences between two comparisons (empty when they agree)."""
    problems = []
    if set(a) != set(b):
        only_a = sorted(set(a) - set(b))
        only_b = sorted(set(b) - set(a))
        problems.append(f"different groups: only pandas {only_a}, only polars {only_b}")
    for key in sorted(set(a) & set(b)):
        for c, va in a[key].items():
            vb = b[key][c]
            same = va == vb if c == "rows" else close(va, vb)
            if not same:
                problems.append(f"{key[0]}/{key[1]} {c}: pandas {va!r} vs polars {vb!r}")
    return problems


def order(values, known: list[str]) -> list[str]:
    """`values` in the order of `known`, unknown ones after them alphabetically."""
    values = set(values)
    return [v for v in known if v in values] + sorted(values - set(known))


def label(preset: str) -> str:
    return LABELS.get(preset, preset.upper())


def fmt(v: float) -> str:
    return "n/a" if math.isnan(v) else f"{v:.3e}"


def ranking(result: dict, trajectory: str) -> list[tuple[str, float]]:
    """Presets of `trajectory` by ascending score (missing scores last)."""
    items = [(p, e[SCORE]) for (t, p), e in result.items() if t == trajectory]
    known = order([p for p, _ in items], PRESETS)
    items.sort(key=lambda it: (math.isnan(it[1]), it[1] if not math.isnan(it[1]) else 0.0, known.index(it[0])))
    return items


def report(result: dict, excluded: int, path: Path, metric: str | None, engines: str) -> None:
    total_ok = sum(e["rows"] for e in result.values())
    print(f"Results: {path}")
    print(f"Rows used: {total_ok} ok ({excluded} diverged or failed left out); computed with {engines}")
    if not result:
        print("No ok rows: nothing to compare.")
        return
    several = any(e["rows"] > 1 for e in result.values())
    headings = [h for _, h in TABLE_METRICS]
    label_width = max(len("Preset"), *(len(label(p)) for _, p in result))
    for trajectory in order({t for t, _ in result}, TRAJECTORIES):
        presets = order([p for t, p in result if t == trajectory], PRESETS)
        print()
        title = f"Trajectory: {trajectory}"
        if several:
            title += " (best, i.e. minimum, of each metric over the rows of each preset; 'rows' counts them)"
        print(title)
        header = f"{'Preset':<{label_width}}  {'rows':>5}" + "".join(f"  {h:>10}" for h in headings)
        print(header)
        print("-" * len(header))
        for p in presets:
            e = result[(trajectory, p)]
            line = f"{label(p):<{label_width}}  {e['rows']:>5}"
            line += "".join(f"  {fmt(e[m]):>10}" for m, _ in TABLE_METRICS)
            print(line)
        ranked = ranking(result, trajectory)
        basis = f"{score_name(metric)}" + (" of the best run" if several else "")
        text = ""
        for i, (p, s) in enumerate(ranked):
            if i:
                text += " = " if close(s, ranked[i - 1][1]) else " < "
            text += f"{label(p)} ({fmt(s)})"
        print(f"Ranking by {basis}: {text}")


def write_csv(result: dict, out: Path, metric: str | None) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["trajectory", "preset", "label", "rows"] + [m for m, _ in TABLE_METRICS] + ["score", "rank"])
        for trajectory in order({t for t, _ in result}, TRAJECTORIES):
            ranks = {p: i + 1 for i, (p, _) in enumerate(ranking(result, trajectory))}
            for p in order([p for t, p in result if t == trajectory], PRESETS):
                e = result[(trajectory, p)]
                values = ["" if math.isnan(e[m]) else repr(e[m]) for m, _ in TABLE_METRICS + [(SCORE, "")]]
                w.writerow([trajectory, p, label(p), e["rows"]] + values + [ranks[p]])
    print(f"\nWrote {out} (score = {score_name(metric)})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description="Compare the controller presets of a wmr results table (ISE/IAE/ITAE of x and y per trajectory).",
    )
    parser.add_argument(
        "table",
        nargs="?",
        help=f"runs.parquet or the results folder holding it (default {DEFAULT_TABLE})",
    )
    parser.add_argument(
        "--engine",
        choices=["pandas", "polars", "both"],
        default="both",
        help="dataframe library computing the table; 'both' also checks that they agree (default both)",
    )
    parser.add_argument(
        "--metric",
        metavar="NAME",
        help="rank the presets by this metric column instead of ise_x + ise_y (lower is better)",
    )
    parser.add_argument("--csv", metavar="OUT", type=Path, help="also write the comparison table to this CSV file")
    args = parser.parse_args(argv)

    try:
        path = resolve_table(args.table)
        columns = check_columns(path, args.metric)
        results = {}
        if args.engine in ("pandas", "both"):
            results["pandas"] = compute_pandas(path, columns, args.metric)
        if args.engine in ("polars", "both"):
            results["polars"] = compute_polars(path, columns, args.metric)
        if args.engine == "both":
            (a, xa), (b, xb) = results["pandas"], results["polars"]
            problems = compare(a, b)
            if xa != xb:
                problems.append(f"rows left out: pandas {xa} vs polars {xb}")
            if problems:
                raise AnalysisError(
                    f"pandas and polars disagree on {path}:\n  " + "\n  ".join(problems[:20])
                )
            engines = f"pandas and polars (agree to {RTOL:g} relative)"
        else:
            engines = args.engine
        result, excluded = next(iter(results.values()))
        report(result, excluded, path, args.metric, engines)
        if args.csv:
            write_csv(result, args.csv, args.metric)
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
