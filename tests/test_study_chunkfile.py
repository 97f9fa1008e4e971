"""A chunk's Parquet file (built by pyarrow from the rows' columns) reads back as the frame pandas
makes of the same rows, and a worker making it imports no pandas."""

from __future__ import annotations

import io
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from gimbal_ws.study.execute import _arrow_column

COLUMNS = {
    "ints": [3, np.int64(4), -7],
    "floats": [0.5, math.nan, 2],
    "numpy floats": [np.float64(1.25), 1.5, math.inf],
    "text": ["ok", "failed", "µrad é"],
    "flags": [True, False, np.bool_(True)],
    "beyond int64": [2**63, 1, 2],
    "none": [None, None, None],
    "text or none": ["a", None, "b"],
}


def _read(data: bytes) -> pd.DataFrame:
    return pq.read_table(pa.BufferReader(data)).to_pandas()


def _by_pyarrow(columns: dict[str, list]) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(pa.table({c: _arrow_column(v) for c, v in columns.items()}), sink)
    return sink.getvalue().to_pybytes()


def _by_pandas(columns: dict[str, list]) -> bytes:
    buffer = io.BytesIO()
    pd.DataFrame(columns).to_parquet(buffer, index=False)
    return buffer.getvalue()


@pytest.mark.parametrize("name", list(COLUMNS))
def test_a_column_reads_back_as_pandas_makes_it(name):
    one = {name: COLUMNS[name]}
    ours, theirs = _read(_by_pyarrow(one)), _read(_by_pandas(one))
    assert ours.dtypes.equals(theirs.dtypes)
    assert ours.to_csv(index=False) == theirs.to_csv(index=False)


def test_chunks_of_both_writers_join():
    """A study interrupted before this writer resumes: its pandas-written chunks join the new ones."""
    rows = {c: COLUMNS[c] for c in ("ints", "floats", "text")}
    tables = [pq.read_table(pa.BufferReader(d)) for d in (_by_pandas(rows), _by_pyarrow(rows))]
    joined = pa.concat_tables(tables, promote_options="default").to_pandas()
    assert joined.to_csv(index=False) == pd.concat([pd.DataFrame(rows)] * 2).to_csv(index=False)


def test_a_chunk_file_imports_no_pandas():
    code = (
        "import sys; from gimbal_ws.study.execute import _arrow_column; import pyarrow as pa; "
        "pa.table({'a': _arrow_column([1.5, 2.0]), 'b': _arrow_column(['ok', 'x']), "
        "'c': _arrow_column([1, 2])}); print('pandas' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
