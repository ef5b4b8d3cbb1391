"""``--format parquet``: results.parquet beside results.csv, the same rows in typed columns."""

from __future__ import annotations

import numpy as np
import pyarrow
import pyarrow.parquet

from master import simulate
from master.cli import EXIT_BAD_INPUT
from master.results_writer import ROW_GROUP_ROWS


def test_results_parquet_holds_the_rows_of_results_csv_in_typed_columns(probe_system, tmp_path):
    """70,000 steps: two row groups, the first of ROW_GROUP_ROWS rows; every value equals results.csv's."""
    result = simulate(probe_system, stop_time=70.0, out_dir=tmp_path, results_format="parquet")
    assert result.status == "completed" and result.files["parquet"] == tmp_path / "results.parquet"
    table = pyarrow.parquet.read_table(tmp_path / "results.parquet")
    assert table.column_names == ["time", *(c.label for c in result.columns)]
    types = {c.label: c.type_name for c in result.columns}
    expected = {"Real": pyarrow.float64(), "Integer": pyarrow.int64(), "Boolean": pyarrow.bool_()}
    for label, kind in types.items():
        assert table.schema.field(label).type == expected[kind]
    assert {"Integer", "Boolean"} <= set(types.values())
    values = np.column_stack([column.to_numpy().astype(np.float64) for column in table.columns])
    assert values.shape == (70001, len(types) + 1)
    assert np.array_equal(values, result.values)  # result.values: read back from results.csv
    metadata = pyarrow.parquet.ParquetFile(tmp_path / "results.parquet").metadata
    assert metadata.num_row_groups == 2 and metadata.row_group(0).num_rows == ROW_GROUP_ROWS
    assert result.summary["results_format"] == "parquet"
    assert not [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]  # no partial file left


def test_an_unknown_format_is_refused(probe_system, run_cli, tmp_path):
    arguments = ["simulate", probe_system, "--stop-time", "1", "--format", "hdf5"]
    process = run_cli(*arguments, "--out", tmp_path / "o")
    assert process.returncode == EXIT_BAD_INPUT and "--format" in process.stderr
