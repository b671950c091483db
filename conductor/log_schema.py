"""Column metadata of the Parquet log: every column's unit and description, in the file.

Each Parquet part of ``DIR/log/`` carries the Arrow schema built here: per field
metadata ``unit`` (SI symbol, ``"1"`` for dimensionless) and ``description``,
and file-level metadata ``platform``, ``schema_version`` (:data:`SCHEMA_VERSION`)
and ``conductor_version``. A log read years later, or by a tool that knows
nothing of Conductor, still says what ``ft.lfoot.mx`` is and in which unit
(``docs/state-variables.md`` shows how to read it with pyarrow).

A variable without a description is an error here, so that no column is ever
written without one.
"""

from __future__ import annotations

import pyarrow as pa

import conductor
from conductor.errors import StateError
from conductor.state import Schema

#: Version of the log layout: one ``tick`` column, then one float64 column per state variable.
SCHEMA_VERSION = "conductor-log/1"

#: The ``tick`` column's metadata (it is not a state variable).
TICK_UNIT = "1"
TICK_DESCRIPTION = "control tick index, 0 at the first tick of the run"


def field_metadata(unit: str, description: str) -> dict[bytes, bytes]:
    """Arrow field metadata of one column."""
    return {b"unit": unit.encode(), b"description": description.encode()}


def arrow_schema(schema: Schema) -> pa.Schema:
    """The Arrow schema of a run's Parquet parts: ``tick`` then every variable, with metadata.

    Raises:
        StateError: a variable has no unit or no description (the message names it).
    """
    fields = [pa.field("tick", pa.int64(), metadata=field_metadata(TICK_UNIT, TICK_DESCRIPTION))]
    for var in schema.variables:
        if not var.unit or not var.description:
            raise StateError(f"platform {schema.platform_name}: state variable {var.name!r} has no "
                             f"{'unit' if not var.unit else 'description'}; every logged column needs both")
        fields.append(pa.field(var.name, pa.float64(), metadata=field_metadata(var.unit, var.description)))
    metadata = {b"platform": schema.platform_name.encode(), b"schema_version": SCHEMA_VERSION.encode(),
                b"conductor_version": conductor.__version__.encode()}
    return pa.schema(fields, metadata=metadata)

