"""The compiled half of shared.latency: HdrHistogram(1, 60 s, 3)'s counts layout and the
record into a recorder's row (apart from the Python half, so that editing a report's line
does not invalidate every kernel cache: see shared.numba_cache)."""

from __future__ import annotations

from numba import njit, types

from shared import numba_cache

numba_cache.install()  # before the first @njit (see shared.numba_cache)

HIGHEST = 60_000_000_000        # ns: the histograms' top (60 s)
# HdrHistogram(1, HIGHEST, 3)'s layout (hdrh/histogram.py; a test checks it against hdrh):
# unit magnitude 0, 2048 sub-buckets of which each bucket above the first uses the upper
# half, 26 buckets; a value v >= 1 sits in bucket b = bit_length(v | 2047) - 11, sub-bucket
# v >> b, counts index ((b + 1) << 10) + (v >> b) - 1024.
SUB_BUCKET_BITS = 11
HALF_BITS = SUB_BUCKET_BITS - 1
COUNTS_LEN = 27 << HALF_BITS                     # (bucket_count + 1) * sub_bucket_half_count
# A recorder's row: total, min, max (the raw values, as hdrh keeps them), then the counts.
TOTAL, MIN, MAX, COUNTS = 0, 1, 2, 3
ROW = COUNTS + COUNTS_LEN


@njit(types.none(types.int64[::1], types.int64), cache=True, nogil=True)
def record_into(row, value):   # pragma: no cover (compiled)
    """Record ``value`` into ``row`` (int64 (ROW,)): below 1 as 1, above HIGHEST as HIGHEST
    (no value of int64 raises: the 1 ms path; the dispatcher refuses a Python int beyond
    int64 with OverflowError, and truncates a float)."""
    v = min(max(value, 1), HIGHEST)
    bits = SUB_BUCKET_BITS                        # bit_length(v | 2047)
    while (v >> bits) != 0:
        bits += 1
    bucket = bits - SUB_BUCKET_BITS
    row[COUNTS + ((bucket + 1) << HALF_BITS) + (v >> bucket) - (1 << HALF_BITS)] += 1
    row[TOTAL] += 1
    row[MIN] = min(row[MIN], v)
    row[MAX] = max(row[MAX], v)


@njit(types.none(types.int64[:, ::1], types.int64, types.int64), cache=True, nogil=True)
def record_pair_into(rows, a, b):   # pragma: no cover (compiled)
    """Record ``a`` into ``rows[0]`` and ``b`` into ``rows[1]`` (int64 (2, ROW)), as two
    :func:`record_into` calls would: one call a servo tick (lateness and compute)."""
    record_into(rows[0], a)
    record_into(rows[1], b)


@njit(types.none(types.int64[::1], types.int64[::1]), cache=True, nogil=True)
def record_values_into(row, values):   # pragma: no cover (compiled)
    """Record every one of ``values`` (int64, contiguous) into ``row``, as
    :func:`record_into` would one by one: a batch of a soak's telemetry."""
    for v in values:
        record_into(row, v)


@njit(types.none(types.int64[::1], types.int64[::1], types.int64), cache=True, nogil=True)
def record_lateness_into(row, lateness_ns, period_ns):   # pragma: no cover (compiled)
    """Record each lateness L, then L - k P for every deadline k = 1 .. L // P it skipped
    (coordinated omission corrected, as HdrHistogram's ``record_corrected_value``)."""
    for v in lateness_ns:
        record_into(row, v)
        missed = v - period_ns
        while missed >= 0:
            record_into(row, missed)
            missed -= period_ns
