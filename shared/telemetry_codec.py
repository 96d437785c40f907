"""The telemetry codec: batches of records on the wire (zenoh), declared once.

A batch is a msgpack map ``{"v": LAYOUT_VERSION, "record": name, "n": rows, "lost": count,
"data": raw bytes of the rows}`` (native-endian, the layout of ``shared.records``): a reader
built from other sources refuses it by ``v`` instead of misreading. The PC's status is a
plain msgpack map.
"""

from __future__ import annotations

import msgpack
import numpy as np

from shared import records


def encode_batch(rows: np.ndarray, lost: int = 0) -> bytes:
    """rows: a 1-d array of one record dtype of ``records.RECORDS``; lost: records the
    reader never got before these."""
    name = next((k for k, d in records.RECORDS.items() if d == rows.dtype), None)
    if name is None or rows.ndim != 1:
        raise ValueError(f"telemetry batch: found {rows.dtype} of shape {rows.shape}, "
                         "expected a 1-d array of a shared.records dtype")
    return msgpack.packb({"v": records.LAYOUT_VERSION, "record": name, "n": int(rows.size),
                          "lost": int(lost), "data": rows.tobytes()})


def decode_batch(payload: bytes) -> tuple[np.ndarray, int]:
    """(rows, lost) of a batch; ValueError naming what does not match."""
    m = msgpack.unpackb(payload)
    if not isinstance(m, dict) or m.get("v") != records.LAYOUT_VERSION:
        found = m.get("v") if isinstance(m, dict) else type(m).__name__
        raise ValueError(f"telemetry batch: layout version {found}, "
                         f"expected {records.LAYOUT_VERSION}")
    dtype = records.RECORDS.get(m.get("record"))
    if dtype is None:
        raise ValueError(f"telemetry batch: record {m.get('record')!r}, expected one of "
                         f"{sorted(records.RECORDS)}")
    rows = np.frombuffer(m["data"], dtype).copy()
    if rows.size != m["n"]:
        raise ValueError(f"telemetry batch: {rows.size} rows in the data, header says {m['n']}")
    return rows, int(m["lost"])


def encode_status(status: dict) -> bytes:
    return msgpack.packb(status)


def decode_status(payload: bytes) -> dict:
    return msgpack.unpackb(payload)
