"""shared.realtime: the real-time options on a command line, and what applying them does.

SCHED_FIFO and mlockall are not applied here (they would change the test process itself);
the two-process tests run `spm dsp` with them asked and refused alike. The latency request
is applied to a file standing in for /dev/cpu_dma_latency.
"""

from __future__ import annotations

import argparse
import os
import struct

import pytest

from shared import realtime
from shared.realtime import RealtimeOptions

NOTHING = RealtimeOptions(priority=0, cpu=None, mlock=False, cpu_latency_us=-1)


def parse(argv: list[str], priority: int = 20) -> RealtimeOptions:
    p = argparse.ArgumentParser(prog="x")
    realtime.add_arguments(p, priority)
    return realtime.options_of(p.parse_args(argv))


def test_defaults_are_those_of_the_options():
    assert parse([]) == RealtimeOptions()
    assert parse([], priority=50) == RealtimeOptions(priority=50)


@pytest.mark.parametrize("options", [
    RealtimeOptions(), NOTHING, RealtimeOptions(priority=99, cpu=1, mlock=False,
                                                cpu_latency_us=25),
    RealtimeOptions(priority=1, cpu=0, mlock=True, cpu_latency_us=0),
])
def test_argv_parses_back_to_the_same_options(options):
    # spm dsp hands its options to python -m dsp_node this way.
    assert parse(realtime.argv_of(options)) == options


@pytest.mark.parametrize("argv, message", [
    (["--rt-priority", "100"], "argument --rt-priority: found '100', expected 0 (do not ask) "
                               "or 1..99"),
    (["--rt-priority", "high"], "found 'high'"),
    (["--cpu", "-1"], "argument --cpu: found '-1', expected a CPU number >= 0"),
    (["--cpu-latency-us", "-2"], "argument --cpu-latency-us: found '-2', expected -1"),
])
def test_a_bad_option_is_refused_naming_it(argv, message, capsys):
    with pytest.raises(SystemExit) as exc:
        parse(argv)
    assert exc.value.code == 2
    assert message in capsys.readouterr().err


def test_options_check_their_ranges_in_code_too():
    with pytest.raises(ValueError, match="CPU latency: found -5 us"):
        RealtimeOptions(cpu_latency_us=-5)
    with pytest.raises(ValueError, match="priority: found 100"):
        RealtimeOptions(priority=100)


def test_nothing_asked_nothing_done(tmp_path):
    qos = tmp_path / "qos"
    applied = realtime.apply(NOTHING, pm_qos_path=str(qos))
    assert applied.refused == [] and applied.cpu_latency_us is None
    assert not qos.exists()


def test_latency_request_is_written_and_held_until_released(tmp_path):
    qos = tmp_path / "qos"
    qos.write_bytes(b"")
    options = RealtimeOptions(priority=0, mlock=False, cpu_latency_us=7)
    applied = realtime.apply(options, pm_qos_path=str(qos))
    assert applied.refused == []
    assert applied.cpu_latency_us == 7
    assert struct.unpack("i", qos.read_bytes()) == (7,)      # the kernel's format: int32
    fd = applied._fd
    os.fstat(fd)                        # held open: the request lasts as long as the file
    assert not os.get_inheritable(fd)   # a child the loop starts does not hold it
    applied.release()
    with pytest.raises(OSError):
        os.fstat(fd)
    assert applied.cpu_latency_us is None
    applied.release()                   # idempotent


def test_a_refused_request_is_one_line_naming_the_file(tmp_path):
    missing = tmp_path / "no-such-dir" / "cpu_dma_latency"
    options = RealtimeOptions(priority=0, mlock=False, cpu_latency_us=0)
    applied = realtime.apply(options, pm_qos_path=str(missing))
    assert applied.cpu_latency_us is None
    assert applied.refused == [f"CPU latency 0 us ({missing}: No such file or directory)"]


def test_a_refused_affinity_is_reported_and_changes_nothing():
    before = os.sched_getaffinity(0)
    applied = realtime.apply(RealtimeOptions(priority=0, cpu=4096, mlock=False,
                                             cpu_latency_us=-1))
    assert applied.refused == ["CPU affinity 4096 (Invalid argument)"]
    assert os.sched_getaffinity(0) == before


@pytest.mark.parametrize("cpu", [2**31, 2**70])
def test_a_cpu_number_beyond_any_machine_is_a_refusal_not_an_error(cpu):
    # os.sched_setaffinity raises OverflowError, not OSError, past a C int / long.
    before = os.sched_getaffinity(0)
    applied = realtime.apply(RealtimeOptions(priority=0, cpu=cpu, mlock=False))
    assert len(applied.refused) == 1 and applied.refused[0].startswith(f"CPU affinity {cpu} (")
    assert os.sched_getaffinity(0) == before


def test_a_latency_beyond_the_kernels_int32_is_refused_as_bad_input(capsys):
    # The request is a native int32: a larger one cannot be written, so it is not accepted.
    assert parse(["--cpu-latency-us", str(2**31 - 1)]).cpu_latency_us == 2**31 - 1
    with pytest.raises(SystemExit):
        parse(["--cpu-latency-us", str(2**31)])
    assert f"found '{2**31}', expected -1 (do not ask) or 0..2147483647" in capsys.readouterr().err
    with pytest.raises(ValueError, match="CPU latency: found 2147483648 us"):
        RealtimeOptions(cpu_latency_us=2**31)
