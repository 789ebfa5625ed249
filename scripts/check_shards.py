#!/usr/bin/env python3
"""Checks the shards of a split `wmr sweep` (``wmr sweep --shard I/N --out DIR``) against a
single-process run of the same sweep.

* The shard tables ``DIR/shards/*/runs.parquet`` read as one data set, before any merge,
  with polars (``pl.scan_parquet`` on the glob) and with pandas (``pd.read_parquet`` on
  the list of files, through pyarrow's dataset reader): each gives the reference's rows
  once sorted by ``index``, with every value identical (``wall_time`` apart).
* When ``DIR/runs.parquet`` exists (after ``wmr merge DIR``), it is the reference table:
  the same columns with the same types, the same Parquet and Arrow metadata keys,
  ``wmr.status`` complete, rows in index order, and every value bit-identical apart
  from ``wall_time``; its manifest counts the same rows and statuses.

Usage:
    python scripts/check_shards.py DIR --reference results/smoke/runs.parquet

Exits with status 1 and a message at the first difference (2 for bad arguments).
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
from pathlib import Path

# Differs between two runs of the same scenario by design.
IGNORED = {"wall_time"}


class CheckFailed(Exception):
    """A failed check; the message says which and why."""


def check(condition: bool, message: str) -> None:
    if not condition:
        raise CheckFailed(message)


def plain(column):
    """A column as one array of plain values: dictionaries decoded, large strings as strings."""
    import pyarrow as pa

    array = column.combine_chunks()
    if pa.types.is_dictionary(array.type):
        array = array.dictionary_decode()
    if pa.types.is_large_string(array.type):
        array = array.cast(pa.string())
    return array


def same_values(what: str, left, right) -> None:
    """Two pyarrow tables hold the same rows, column by column (bitwise for floats)."""
    import numpy as np
    import pyarrow as pa

    check(left.num_rows == right.num_rows, f"{what}: {left.num_rows} rows, expected {right.num_rows}")
    check(
        left.column_names == right.column_names,
        f"{what}: columns {left.column_names} differ from {right.column_names}",
    )
    for name in left.column_names:
        if name in IGNORED:
            continue
        a, b = plain(left.column(name)), plain(right.column(name))
        if a.null_count == len(a) and b.null_count == len(b):
            # A column null in every row (the design columns of an ordinary sweep) comes
            # back from a pandas round trip with another type (null, float64): nothing to
            # compare.
            continue
        check(a.type == b.type, f"{what}: column {name} has type {a.type}, expected {b.type}")
        check(
            a.is_null().to_pylist() == b.is_null().to_pylist(),
            f"{what}: column {name} has nulls in other rows",
        )
        if pa.types.is_floating(a.type):
            x = np.asarray(a.fill_null(0.0)).view(np.uint64)
            y = np.asarray(b.fill_null(0.0)).view(np.uint64)
            bad = np.nonzero(x != y)[0]
            check(len(bad) == 0, f"{what}: column {name} differs in {len(bad)} row(s), first at row {bad[:1]}")
        else:
            check(a.to_pylist() == b.to_pylist(), f"{what}: column {name} differs")


def read_dataset(shards: Path):
    """The shard tables as one table, sorted by index, three ways; all must agree."""
    import pandas as pd
    import polars as pl
    import pyarrow as pa

    pattern = str(shards / "*" / "runs.parquet")
    files = sorted(glob.glob(pattern))
    check(len(files) > 0, f"no shard table matches {pattern}")
    # polars: one lazy scan over the glob.
    by_polars = pl.scan_parquet(pattern).sort("index").collect()
    # pandas: the list of files, read by pyarrow as one dataset.
    by_pandas = pd.read_parquet(files, engine="pyarrow").sort_values("index", ignore_index=True)
    check(
        by_polars.height == len(by_pandas),
        f"polars reads {by_polars.height} rows from {pattern}, pandas {len(by_pandas)}",
    )
    check(
        by_polars["index"].to_list() == by_pandas["index"].tolist(),
        "polars and pandas read other indices from the shard tables",
    )
    # Both back to Arrow with the table's own types, for an exact comparison.
    table = pa.Table.from_pandas(by_pandas, preserve_index=False)
    return files, table, by_polars


def run(directory: Path, reference: Path) -> None:
    import polars as pl
    import pyarrow.parquet as pq

    check(reference.is_file(), f"reference table not found: {reference}")
    want = pq.read_table(reference)
    shards = directory / "shards"
    check(shards.is_dir(), f"{directory}: no shards/ folder; expected the --out of `wmr sweep --shard`")

    files, table, by_polars = read_dataset(shards)
    same_values(f"pandas on {len(files)} shard tables", table.select(want.column_names), want)
    want_polars = pl.read_parquet(reference)
    check(by_polars.columns == want_polars.columns, "polars: the shard tables have other columns")
    for name in want_polars.columns:
        if name in IGNORED:
            continue
        left, right = by_polars[name], want_polars[name]
        if left.dtype in (pl.Categorical, pl.Enum) or right.dtype in (pl.Categorical, pl.Enum):
            left, right = left.cast(pl.String), right.cast(pl.String)
        check(left.equals(right, check_names=True), f"polars on the shard tables: column {name} differs")
    print(f"{shards}: {len(files)} shard tables read as one data set by polars and pandas: {table.num_rows} rows, as the reference")

    merged = directory / "runs.parquet"
    if not merged.exists():
        return
    got = pq.read_table(merged)
    check(got.schema.remove_metadata() == want.schema.remove_metadata(), f"{merged}: schema differs from {reference}")
    same_values(str(merged), got, want)
    kv_got, kv_want = pq.read_metadata(merged).metadata or {}, pq.read_metadata(reference).metadata or {}
    check(sorted(kv_got) == sorted(kv_want), f"{merged}: metadata keys {sorted(kv_got)}, expected {sorted(kv_want)}")
    check(
        sorted(got.schema.metadata or {}) == sorted(want.schema.metadata or {}),
        f"{merged}: Arrow schema metadata keys differ",
    )
    check(kv_got[b"wmr.status"] == b"complete", f"{merged}: wmr.status is {kv_got[b'wmr.status']!r}")
    m_got, m_want = json.loads(kv_got[b"wmr.manifest"]), json.loads(kv_want[b"wmr.manifest"])
    for key in ["spec_hash", "overrides", "runs", "rows", "status_counts", "status", "parameter_columns"]:
        check(m_got[key] == m_want[key], f"{merged}: manifest {key} is {m_got[key]!r}, expected {m_want[key]!r}")
    on_disk = json.loads((directory / "manifest.json").read_text())
    check(on_disk == m_got, f"{directory}/manifest.json differs from the manifest in {merged}")
    index = got.column("index").to_pylist()
    check(index == sorted(index) and len(set(index)) == len(index), f"{merged}: rows are not in index order")
    print(f"{merged}: identical to {reference} apart from wall_time ({got.num_rows} rows, status complete)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="Check the shards of a split wmr sweep against a single-process run.")
    parser.add_argument("directory", type=Path, help="the --out folder of the split sweep")
    parser.add_argument("--reference", type=Path, required=True, help="runs.parquet of a single-process run")
    args = parser.parse_args(argv)
    try:
        run(args.directory, args.reference)
    except CheckFailed as e:
        print(f"check_shards: FAILED: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
