#!/usr/bin/env python3
"""What a `wmr sweep` varied, and which runs were best, from its results table.

For each reference trajectory and controller preset the script prints the best *run*
(the one with the lowest score, ISE x + ISE y by default or --metric), whole: its
ISE/IAE/ITAE of x and y (the paper's tables 2, 3, 5 and 6), the values of every swept
parameter it ran with, and its run id -- never minima taken from different runs.
Then, for each swept parameter other than preset and trajectory, the best score at each
of its values, per preset and trajectory: how the outcome depends on what was varied.

Names come from the table itself: presets, trajectories and the swept parameter columns
(listed in the manifest embedded in the Parquet metadata, key ``wmr.manifest``); the
preset labels follow the tool's naming rule (``fosmc-sta`` is FOSMC+STA).

Only rows whose status is ``ok`` are used; the others are counted. The best runs are
computed independently with pandas and with polars (``--engine``); with ``--engine both``
(the default) the script checks that the two agree exactly and stops with an error if
they do not.

Usage:
    python scripts/analyze.py [results/alpha | results/alpha/runs.parquet]
        [--engine pandas|polars|both] [--metric NAME] [--csv OUT]
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import sys
from pathlib import Path

DEFAULT_TABLE = Path("results/paper/runs.parquet")
TABLE_FILE = "runs.parquet"
TABLE_METRICS = [
    ("ise_x", "ISE x"),
    ("iae_x", "IAE x"),
    ("itae_x", "ITAE x"),
    ("ise_y", "ISE y"),
    ("iae_y", "IAE y"),
    ("itae_y", "ITAE y"),
]
SCORE = "score"
IDENTITY = ["trajectory", "preset"]


class AnalysisError(Exception):
    """A problem with the input that ends the script with a message."""


def resolve_table(arg: str | None) -> Path:
    path = Path(arg) if arg else DEFAULT_TABLE
    if path.is_dir():
        path = path / TABLE_FILE
    if not path.is_file():
        raise AnalysisError(f"results table not found: {path}")
    return path


def label(preset: str) -> str:
    """The paper's label of a preset name: `fosmc-sta` -> `FOSMC+STA`."""
    return preset.upper().replace("-", "+")


def table_info(path: Path) -> tuple[list[str], list[str]]:
    """The table's column names and its swept parameter columns (from the manifest)."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_metadata(path)
        names = pq.read_schema(path).names
    except Exception as e:  # noqa: BLE001 - any read error ends the script the same way
        raise AnalysisError(f"cannot read {path} as Parquet: {e}") from e
    kv = {k.decode(): v.decode() for k, v in (meta.metadata or {}).items()}
    if "wmr.manifest" not in kv:
        raise AnalysisError(f"{path} is not a wmr results table (no wmr.manifest metadata)")
    manifest = json.loads(kv["wmr.manifest"])
    swept = [c for c, _ in manifest.get("parameter_columns", [])]
    if manifest.get("status") == "interrupted":
        print(f"warning: {path} is an interrupted sweep; resume it before trusting its best runs", file=sys.stderr)
    return names, swept


def score_terms(metric: str | None) -> list[str]:
    return ["ise_x", "ise_y"] if metric is None else [metric]


def best_pandas(path: Path, columns: list[str], terms: list[str], keys: list[str]) -> tuple[dict, int]:
    """The best run of each group of `keys` (pandas), and the rows left out."""
    import pandas as pd

    df = pd.read_parquet(path, engine="pyarrow", columns=columns)
    ok = df[df["status"].astype(str) == "ok"].copy()
    for k in keys:
        if str(ok[k].dtype) in ("category", "str", "object", "string"):
            ok[k] = ok[k].astype(str)
    ok[SCORE] = sum(ok[t].astype("float64") for t in terms)
    ok = ok[ok[SCORE].notna()].sort_values([SCORE, "index"], kind="mergesort")
    best = ok.groupby(keys, sort=False, dropna=False).head(1)
    out = {}
    for _, row in best.iterrows():
        out[tuple(str(row[k]) if isinstance(row[k], str) else float(row[k]) for k in keys)] = {
            c: (row[c] if not isinstance(row[c], float) else float(row[c])) for c in columns + [SCORE]
        }
    return out, int(len(df) - len(ok))


def best_polars(path: Path, columns: list[str], terms: list[str], keys: list[str]) -> tuple[dict, int]:
    """The best run of each group of `keys` (polars), and the rows left out."""
    import polars as pl

    df = pl.read_parquet(path, columns=columns)
    casts = [pl.col(k).cast(pl.String) for k in keys if df.schema[k] in (pl.Categorical, pl.String)]
    ok = df.filter(pl.col("status").cast(pl.String) == "ok").with_columns(casts)
    score = sum((pl.col(t).cast(pl.Float64) for t in terms[1:]), pl.col(terms[0]).cast(pl.Float64))
    ok = ok.with_columns(score.fill_nan(None).alias(SCORE)).drop_nulls(SCORE).sort([SCORE, "index"])
    best = ok.group_by(keys, maintain_order=True).first()
    out = {}
    for row in best.iter_rows(named=True):
        out[tuple(row[k] if isinstance(row[k], str) else float(row[k]) for k in keys)] = {
            c: row[c] for c in columns + [SCORE]
        }
    return out, int(df.height - ok.height)


def agree(a: dict, b: dict) -> list[str]:
    problems = []
    if set(a) != set(b):
        problems.append(f"different groups: {sorted(set(a) ^ set(b), key=str)[:5]}")
    for key in set(a) & set(b):
        if a[key]["run_id"] != b[key]["run_id"]:
            problems.append(f"{key}: best run {a[key]['run_id']} (pandas) vs {b[key]['run_id']} (polars)")
    return problems


def fmt(v) -> str:
    if isinstance(v, float):
        return "n/a" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def compute(path: Path, columns: list[str], terms: list[str], keys: list[str], engine: str) -> tuple[dict, int]:
    results = {}
    if engine in ("pandas", "both"):
        results["pandas"] = best_pandas(path, columns, terms, keys)
    if engine in ("polars", "both"):
        results["polars"] = best_polars(path, columns, terms, keys)
    if engine == "both":
        (a, xa), (b, xb) = results["pandas"], results["polars"]
        problems = agree(a, b) + ([f"rows left out: {xa} vs {xb}"] if xa != xb else [])
        if problems:
            raise AnalysisError(f"pandas and polars disagree on {path}:\n  " + "\n  ".join(problems[:20]))
    return next(iter(results.values()))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Best runs of a wmr results table, and what the sweep varied.")
    parser.add_argument("table", nargs="?", help=f"runs.parquet or its results folder (default {DEFAULT_TABLE})")
    parser.add_argument("--engine", choices=["pandas", "polars", "both"], default="both")
    parser.add_argument("--metric", metavar="NAME", help="rank by this metric column instead of ise_x + ise_y")
    parser.add_argument("--csv", metavar="OUT", type=Path, help="also write the best runs to this CSV file")
    args = parser.parse_args(argv)
    try:
        path = resolve_table(args.table)
        names, swept = table_info(path)
        terms = score_terms(args.metric)
        needed = IDENTITY + ["index", "run_id", "status"] + [m for m, _ in TABLE_METRICS] + terms + swept
        missing = [c for c in needed if c not in names]
        if missing:
            raise AnalysisError(f"{path} lacks column(s): {', '.join(missing)}; columns are {', '.join(names)}")
        columns = list(dict.fromkeys(needed))
        others = [c for c in swept if c not in IDENTITY]
        best, excluded = compute(path, columns, terms, IDENTITY, args.engine)
        basis = "ISE x + ISE y" if args.metric is None else args.metric
        print(f"Results: {path}")
        print(f"Swept: {', '.join(IDENTITY + others)}; {excluded} rows not ok (diverged, failed, timeout) left out")
        print(f"Best run of each preset and trajectory by {basis} (whole runs; computed with {args.engine})")
        header = ["trajectory", "preset", *[h for _, h in TABLE_METRICS], basis, *others, "run_id"]
        rows = []
        for key in sorted(best, key=lambda k: (k[0], best[k][SCORE])):
            r = best[key]
            rows.append([key[0], label(key[1]), *[fmt(r[m]) for m, _ in TABLE_METRICS], fmt(r[SCORE]),
                         *[fmt(r[c]) for c in others], r["run_id"]])
        widths = [max(len(str(x)) for x in col) for col in zip(header, *rows)]
        print("  ".join(h.rjust(w) for h, w in zip(header, widths)))
        for row in rows:
            print("  ".join(str(x).rjust(w) for x, w in zip(row, widths)))
        for param in others:
            by_value, _ = compute(path, columns, terms, IDENTITY + [param], args.engine)
            print(f"\nBest {basis} against {param} (per trajectory and preset):")
            groups = sorted({k[:2] for k in by_value})
            values = sorted({k[2] for k in by_value}, key=lambda v: (isinstance(v, str), v))
            shown = values if len(values) <= 12 else values[:: max(1, len(values) // 12)]
            print("  ".join([f"{param:>14}"] + [f"{t[:6]}/{label(p):>9}" for t, p in groups]))
            for v in shown:
                cells = [fmt(by_value[(t, p, v)][SCORE]) if (t, p, v) in by_value else "—" for t, p in groups]
                print("  ".join([f"{fmt(v):>14}"] + [f"{c:>16}" for c in cells]))
            if len(shown) < len(values):
                print(f"  ({len(shown)} of {len(values)} values shown)")
        if args.csv:
            args.csv.parent.mkdir(parents=True, exist_ok=True)
            with args.csv.open("w", newline="") as f:
                w = csv.writer(f)
                w.writerow(header)
                w.writerows(rows)
            print(f"\nWrote {args.csv}")
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
