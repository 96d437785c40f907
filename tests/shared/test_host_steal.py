"""shared.host_steal: /proc/stat's steal per CPU."""

from __future__ import annotations

import os

import pytest

from shared.host_steal import STEAL_RESOLUTION_NS, StealMeter, steal_ticks

STAT = """cpu  1248722 0 93419 852251 2943 0 2921 57750 0 0
cpu0 542822 0 38090 512977 951 0 1809 28729 0 0
cpu1 705899 0 55329 339274 1991 0 1112 29021 0 0
intr 12345 0 0
"""


def test_steal_of_all_cpus_and_of_a_set():
    assert steal_ticks(STAT, None) == 57750
    assert steal_ticks(STAT, frozenset({0})) == 28729
    assert steal_ticks(STAT, frozenset({1})) == 29021
    assert steal_ticks(STAT, frozenset({0, 1})) == 28729 + 29021


@pytest.mark.parametrize("text, cpus", [
    ("cpu  1 2 3 4 5 6 7\ncpu0 1 2 3 4 5 6 7\n", None),     # a kernel without steal
    (STAT, frozenset({2})),                                  # a CPU the text does not list
    ("cpu  1 2 3 4 5 6 7 x\n", None),                        # not a number
    ("", None),
])
def test_missing_or_bad_steal_is_none(text, cpus):
    assert steal_ticks(text, cpus) is None


def test_the_meter_reads_this_machine(tmp_path):
    meter = StealMeter()
    if not meter.available:
        pytest.skip("this kernel counts no steal")
    assert meter.stolen_ns() >= 0
    assert meter.stolen_ns() % STEAL_RESOLUTION_NS == 0
    meter.close()


def test_a_meter_without_its_file_reports_nothing(tmp_path):
    meter = StealMeter(str(tmp_path / "no-such-stat"))
    assert not meter.available and meter.stolen_ns() == 0


def test_the_meter_counts_from_the_last_reading(tmp_path):
    """Increments of a file standing in for /proc/stat."""
    path = tmp_path / "stat"
    path.write_text(STAT)
    cpus = sorted(os.sched_getaffinity(0))
    meter = StealMeter(str(path))
    if not set(cpus) <= {0, 1}:
        pytest.skip("the sample lists cpu0 and cpu1 only")
    assert meter.available and meter.stolen_ns() == 0
    bumped = STAT.replace(" 28729 ", " 28739 ").replace(" 29021 ", " 29031 ")
    path.write_text(bumped)
    expect = (10 if 0 in cpus else 0) + (10 if 1 in cpus else 0)
    assert meter.stolen_ns() == expect * STEAL_RESOLUTION_NS
    assert meter.stolen_ns() == 0
    meter.close()


def test_the_pauses_are_told_in_one_wording():
    from shared.host_steal import describe_pauses

    assert describe_pauses(0, 0, 0) == "none (the VM's host stole no gap of the DSP's CPU)"
    assert describe_pauses(1234, 3_368_000_000, 100_000_000) == (
        "1,234 (3,368 ms in all, the longest 100 ms): the VM's host stole the DSP's CPU and "
        "the emulated machine paused with it")
