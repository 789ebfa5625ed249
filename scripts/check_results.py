#!/usr/bin/env python3
"""Interoperability check of a `wmr sweep` results table with pandas, polars and pyarrow.

Loads runs.parquet with pandas (pyarrow engine) and with polars and checks that both
read the table the runner meant to write:

* the row count is the expected one (``--rows``) and ``index`` runs 0..N-1 in order;
* ``index`` is uint64, ``run_id`` a string of 16 lowercase hex digits (equal
  scenarios share an id, so ids need not be unique), ``preset``, ``trajectory``,
  ``block`` and ``status`` are categorical, and every metric column is float64;
* the Parquet key-value metadata holds the manifest (``wmr.manifest``) and the table's
  status (``wmr.status``), the Arrow schema metadata holds the same two, and every
  parameter column the manifest names is present;
* at least one row is ok, and on ok rows the parameter columns (but those of
  parameters unset by default, such as plant.torque_limit) and the metrics have no
  missing values, except where a metric is legitimately undefined: the post-fault
  metrics (``*_post``, ``pos_err_max_post``, ``fault_est_rms``, ``recovery_time``)
  when the run has no post-fault samples (fault disabled, or its onset after the
  last sample), and ``recovery_time`` when the run never recovered.

The fault switch, onset and time step of each row come from its parameter columns
when the sweep varies them, else from the sweep's ``[base]`` table, else from the
scenario defaults (fault enabled, onset 10 s, step 1 ms).

Prints a short summary and exits with status 1 and a message at the first failed
check (status 2 for bad arguments).

Usage:
    python scripts/check_results.py results/smoke/runs.parquet --rows 48
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import tomllib
from pathlib import Path

METRICS = [
    "ise_x", "iae_x", "itae_x", "ise_y", "iae_y", "itae_y",
    "ise_theta", "iae_theta", "itae_theta",
    "ise_x_post", "iae_x_post", "itae_x_post", "ise_y_post", "iae_y_post", "itae_y_post",
    "ise_v", "ise_omega", "pos_err_max_post", "pos_err_final", "recovery_time", "convergence_time",
    "effort", "tau_peak", "chatter_right", "chatter_left", "fault_est_rms",
]
# Defined only when the run has post-fault samples.
POST_FAULT = [
    "ise_x_post", "iae_x_post", "itae_x_post", "ise_y_post", "iae_y_post", "itae_y_post",
    "pos_err_max_post", "fault_est_rms",
]
# Also undefined when the run never recovered.
RECOVERY = "recovery_time"
# Undefined when the error never settles before the fault (or the fault starts at t = 0).
CONVERGENCE = "convergence_time"
ALWAYS = [m for m in METRICS if m not in POST_FAULT and m not in (RECOVERY, CONVERGENCE)]
CATEGORICAL = ["block", "preset", "trajectory", "status"]
# Parameter columns of scenario parameters whose default is unset (null): rows that
# leave them at the default have no value there.
NULLABLE_PARAMS = {"plant_torque_limit"}
STATUSES = {"ok", "diverged", "failed"}
RUN_ID = re.compile(r"[0-9a-f]{16}")

# Scenario defaults of the quantities that decide whether a run has post-fault samples.
DEFAULT_FAULT_ENABLED = True
DEFAULT_FAULT_ONSET = 10.0
DEFAULT_STEP = 1e-3
# Slack on the onset-versus-last-sample comparison (sample times are n·h in floating point).
TIME_SLACK = 1e-9


class CheckFailed(Exception):
    """A failed check; the message says which and why."""


def check(condition: bool, message: str) -> None:
    if not condition:
        raise CheckFailed(message)


def flatten(table: dict, prefix: str = "") -> dict:
    """A TOML table as {dotted.path: value}, whatever mix of sub-tables and dotted keys it uses."""
    out = {}
    for key, value in table.items():
        path = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, path + "."))
        else:
            out[path] = value
    return out


class FaultSource:
    """Where the fault switch, onset and step of the rows come from: a column name or a constant."""

    def __init__(self, columns: set[str], base: dict):
        self.items = {}
        for key, column, default in [
            ("enabled", "fault_enabled", DEFAULT_FAULT_ENABLED),
            ("onset", "fault_onset", DEFAULT_FAULT_ONSET),
            ("step", "solver_step", DEFAULT_STEP),
        ]:
            path = {"enabled": "fault.enabled", "onset": "fault.onset", "step": "solver.step"}[key]
            if column in columns:
                self.items[key] = ("column", column)
            elif path in base:
                self.items[key] = ("base", base[path])
            else:
                self.items[key] = ("default", default)

    def describe(self) -> str:
        parts = []
        for key, (kind, value) in self.items.items():
            parts.append(f"{key} from column {value}" if kind == "column" else f"{key} = {value} ({kind})")
        return ", ".join(parts)


def read_metadata(path: Path) -> tuple[dict, dict]:
    """The manifest (file key-value metadata) and its copy in the Arrow schema metadata."""
    import pyarrow.parquet as pq

    try:
        kv = pq.read_metadata(path).metadata or {}
        schema_meta = pq.read_schema(path).metadata or {}
    except Exception as e:  # noqa: BLE001 - any read error is a failed check
        raise CheckFailed(f"cannot read {path} as Parquet: {e}") from e
    check(b"wmr.manifest" in kv, f"{path}: Parquet key-value metadata has no wmr.manifest (keys: {sorted(kv)})")
    check(b"wmr.manifest" in schema_meta, f"{path}: Arrow schema metadata has no wmr.manifest (keys: {sorted(schema_meta)})")
    try:
        manifest = json.loads(kv[b"wmr.manifest"])
        schema_manifest = json.loads(schema_meta[b"wmr.manifest"])
    except json.JSONDecodeError as e:
        raise CheckFailed(f"{path}: wmr.manifest metadata is not valid JSON: {e}") from e
    for key in ["name", "kind", "runs", "rows", "status_counts", "parameter_columns", "spec_text"]:
        check(key in manifest, f"{path}: manifest (wmr.manifest) lacks the key {key!r}")
    # What pyarrow.parquet.read_schema (and polars) show is the same manifest and status.
    check(schema_manifest == manifest, f"{path}: the Arrow schema's wmr.manifest differs from the file's")
    check(
        schema_meta.get(b"wmr.status") == kv.get(b"wmr.status"),
        f"{path}: wmr.status differs between the Arrow schema ({schema_meta.get(b'wmr.status')!r}) and the file ({kv.get(b'wmr.status')!r})",
    )
    return manifest, schema_manifest


def parameter_columns(manifest: dict, path: Path) -> list[str]:
    cols = manifest["parameter_columns"]
    check(
        isinstance(cols, list) and all(isinstance(c, list) and len(c) == 2 for c in cols),
        f"{path}: manifest parameter_columns is not a list of [column, scenario path] pairs",
    )
    return [c[0] for c in cols]


def base_table(manifest: dict, path: Path) -> dict:
    try:
        spec = tomllib.loads(manifest["spec_text"])
    except tomllib.TOMLDecodeError as e:
        raise CheckFailed(f"{path}: manifest spec_text is not valid TOML: {e}") from e
    return flatten(spec.get("base", {}))


def check_pandas(path: Path, n: int, params: list[str], fault: FaultSource) -> dict:
    """The checks on the pandas view; returns the status counts."""
    import pandas as pd

    engine = "pandas"
    try:
        df = pd.read_parquet(path, engine="pyarrow")
    except Exception as e:  # noqa: BLE001 - any read error is a failed check
        raise CheckFailed(f"{engine} (pyarrow engine) cannot read {path}: {e}") from e
    check(len(df) == n, f"{engine}: {path} has {len(df)} rows, expected {n}")
    required = ["index", "run_id", "replicate", "message", "end_time", "wall_time"] + CATEGORICAL + METRICS
    missing = [c for c in required + params if c not in df.columns]
    check(not missing, f"{engine}: {path} lacks column(s) {missing}")

    check(str(df["index"].dtype) == "uint64", f"{engine}: index has dtype {df['index'].dtype}, expected uint64")
    check(
        df["index"].tolist() == list(range(n)),
        f"{engine}: index is not 0..{n - 1} in order",
    )
    run_id = df["run_id"]
    check(
        pd.api.types.is_string_dtype(run_id.dtype) and all(isinstance(v, str) for v in run_id),
        f"{engine}: run_id has dtype {run_id.dtype}, expected strings",
    )
    bad = [v for v in run_id if not RUN_ID.fullmatch(v)]
    if bad:
        raise CheckFailed(f"{engine}: run_id {bad[0]!r} is not 16 lowercase hex digits ({len(bad)} such rows)")
    for c in CATEGORICAL:
        check(
            isinstance(df[c].dtype, pd.CategoricalDtype),
            f"{engine}: {c} has dtype {df[c].dtype}, expected category",
        )
    for c in METRICS:
        check(str(df[c].dtype) == "float64", f"{engine}: metric {c} has dtype {df[c].dtype}, expected float64")

    status = df["status"].astype(str)
    unknown = sorted(set(status) - STATUSES)
    check(not unknown, f"{engine}: unknown status value(s) {unknown}")
    ok = df[status == "ok"]
    check(len(ok) > 0, f"{engine}: no row has status ok")

    for c in params:
        if c in NULLABLE_PARAMS:
            continue
        nulls = int(ok[c].isna().sum())
        check(nulls == 0, f"{engine}: parameter column {c} has {nulls} missing value(s) on ok rows")
    for c in ALWAYS:
        nulls = int(ok[c].isna().sum())
        check(nulls == 0, f"{engine}: metric {c} has {nulls} missing value(s) on ok rows")

    def value(key: str):
        kind, v = fault.items[key]
        return ok[v] if kind == "column" else v

    enabled = value("enabled")
    enabled = enabled.astype(bool) if isinstance(enabled, pd.Series) else pd.Series(bool(enabled), index=ok.index)
    last_sample = ok["end_time"] - value("step")
    onset = value("onset")
    has_post = enabled & (onset <= last_sample - TIME_SLACK)
    no_post = ~enabled | (onset > last_sample + TIME_SLACK)
    for c in POST_FAULT + [RECOVERY]:
        isna = ok[c].isna()
        if c != RECOVERY:
            bad = ok.index[isna & has_post]
            check(
                len(bad) == 0,
                f"{engine}: metric {c} is missing on {len(bad)} ok row(s) with a fault inside the run "
                f"(first index {ok.loc[bad[0], 'index'] if len(bad) else ''})",
            )
        bad = ok.index[~isna & no_post]
        check(
            len(bad) == 0,
            f"{engine}: metric {c} has a value on {len(bad)} ok row(s) without post-fault samples "
            f"(first index {ok.loc[bad[0], 'index'] if len(bad) else ''})",
        )
    # recovery_time is only ever missing alone (never recovered) or with the whole post-fault group.
    lone = ok[RECOVERY].notna() & ok[POST_FAULT[0]].isna()
    check(not lone.any(), f"{engine}: recovery_time has a value where the post-fault metrics are missing")
    return {
        "status": status.value_counts().to_dict(),
        "post_fault_rows": int(ok[POST_FAULT[0]].notna().sum()),
        "never_recovered": int((ok[RECOVERY].isna() & ok[POST_FAULT[0]].notna()).sum()),
    }


def check_polars(path: Path, n: int, params: list[str], fault: FaultSource) -> dict:
    """The checks on the polars view; returns the status counts."""
    import polars as pl

    engine = "polars"
    try:
        df = pl.read_parquet(path)
    except Exception as e:  # noqa: BLE001 - any read error is a failed check
        raise CheckFailed(f"{engine} {pl.__version__} cannot read {path}: {e}") from e
    check(df.height == n, f"{engine}: {path} has {df.height} rows, expected {n}")
    required = ["index", "run_id", "replicate", "message", "end_time", "wall_time"] + CATEGORICAL + METRICS
    missing = [c for c in required + params if c not in df.columns]
    check(not missing, f"{engine}: {path} lacks column(s) {missing}")
    schema = df.schema

    check(schema["index"] == pl.UInt64, f"{engine}: index has dtype {schema['index']}, expected UInt64")
    check(
        df["index"].to_list() == list(range(n)),
        f"{engine}: index is not 0..{n - 1} in order",
    )
    check(schema["run_id"] == pl.String, f"{engine}: run_id has dtype {schema['run_id']}, expected String")
    bad = df.filter(~pl.col("run_id").str.contains(r"^[0-9a-f]{16}$"))
    check(bad.height == 0, f"{engine}: run_id of {bad.height} row(s) is not 16 lowercase hex digits")
    for c in CATEGORICAL:
        check(
            isinstance(schema[c], (pl.Categorical, pl.Enum)),
            f"{engine}: {c} has dtype {schema[c]}, expected Categorical or Enum",
        )
    for c in METRICS:
        check(schema[c] == pl.Float64, f"{engine}: metric {c} has dtype {schema[c]}, expected Float64")

    df = df.with_columns(pl.col("status").cast(pl.String))
    unknown = sorted(set(df["status"].unique().to_list()) - STATUSES)
    check(not unknown, f"{engine}: unknown status value(s) {unknown}")
    ok = df.filter(pl.col("status") == "ok")
    check(ok.height > 0, f"{engine}: no row has status ok")

    def missing_expr(c: str) -> pl.Expr:
        e = pl.col(c).is_null()
        return e | pl.col(c).is_nan() if ok.schema[c] in (pl.Float32, pl.Float64) else e

    for c in params:
        if c in NULLABLE_PARAMS:
            continue
        nulls = ok.select(missing_expr(c).sum()).item()
        check(nulls == 0, f"{engine}: parameter column {c} has {nulls} missing value(s) on ok rows")
    for c in ALWAYS:
        nulls = ok.select(missing_expr(c).sum()).item()
        check(nulls == 0, f"{engine}: metric {c} has {nulls} missing value(s) on ok rows")

    def value(key: str) -> pl.Expr:
        kind, v = fault.items[key]
        return pl.col(v) if kind == "column" else pl.lit(v)

    enabled = value("enabled").cast(pl.Boolean)
    last_sample = pl.col("end_time") - value("step")
    onset = value("onset").cast(pl.Float64)
    ok = ok.with_columns(
        (enabled & (onset <= last_sample - TIME_SLACK)).alias("_has_post"),
        (~enabled | (onset > last_sample + TIME_SLACK)).alias("_no_post"),
    )
    for c in POST_FAULT + [RECOVERY]:
        if c != RECOVERY:
            bad = ok.filter(missing_expr(c) & pl.col("_has_post"))
            check(
                bad.height == 0,
                f"{engine}: metric {c} is missing on {bad.height} ok row(s) with a fault inside the run",
            )
        bad = ok.filter(~missing_expr(c) & pl.col("_no_post"))
        check(
            bad.height == 0,
            f"{engine}: metric {c} has a value on {bad.height} ok row(s) without post-fault samples",
        )
    lone = ok.filter(~missing_expr(RECOVERY) & missing_expr(POST_FAULT[0])).height
    check(lone == 0, f"{engine}: recovery_time has a value where the post-fault metrics are missing")
    counts = df.group_by("status").len()
    return {
        "status": dict(zip(counts["status"].to_list(), counts["len"].to_list())),
        "post_fault_rows": ok.filter(~missing_expr(POST_FAULT[0])).height,
        "never_recovered": ok.filter(missing_expr(RECOVERY) & ~missing_expr(POST_FAULT[0])).height,
    }


def run(path: Path, n: int) -> None:
    check(path.is_file(), f"results table not found: {path}")
    manifest, _sweep = read_metadata(path)
    params = parameter_columns(manifest, path)
    base = base_table(manifest, path)

    import pyarrow.parquet as pq

    columns = set(pq.read_schema(path).names)
    fault = FaultSource(columns, base)

    summary_pd = check_pandas(path, n, params, fault)
    summary_pl = check_polars(path, n, params, fault)
    counts = {s: summary_pd["status"].get(s, 0) for s in sorted(STATUSES)}
    check(
        counts == {s: summary_pl["status"].get(s, 0) for s in sorted(STATUSES)},
        f"pandas and polars count statuses differently: {summary_pd['status']} vs {summary_pl['status']}",
    )
    for key in ["post_fault_rows", "never_recovered"]:
        check(summary_pd[key] == summary_pl[key], f"pandas and polars disagree on {key}: {summary_pd[key]} vs {summary_pl[key]}")
    check(manifest["rows"] == n, f"{path}: manifest says {manifest['rows']} rows, the table has {n}")
    manifest_counts = {s: manifest["status_counts"].get(s, 0) for s in sorted(STATUSES)}
    check(manifest_counts == counts, f"{path}: manifest status_counts {manifest_counts} differ from the table's {counts}")

    import pandas as pd
    import polars as pl
    import pyarrow as pa

    print(f"{path}: sweep {manifest['name']!r}, {n} rows, {len(params)} parameter column(s), {len(METRICS)} metrics")
    print("  status: " + ", ".join(f"{s} {counts[s]}" for s in ["ok", "diverged", "failed"]))
    print(
        f"  ok rows with post-fault metrics: {summary_pd['post_fault_rows']}"
        f" (never recovered: {summary_pd['never_recovered']}); fault: {fault.describe()}"
    )
    print(f"  read with pandas {pd.__version__}, polars {pl.__version__}, pyarrow {pa.__version__}: all checks passed")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Check that pandas and polars read a wmr results table correctly.")
    parser.add_argument("table", type=Path, help="runs.parquet, or the results folder holding it")
    parser.add_argument("--rows", type=int, required=True, metavar="N", help="expected number of rows")
    args = parser.parse_args(argv)
    path = args.table / "runs.parquet" if args.table.is_dir() else args.table
    try:
        run(path, args.rows)
    except CheckFailed as e:
        print(f"check_results: FAILED: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
