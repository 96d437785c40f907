"""Words of the other side checked, not trusted: PIDs (any int answered, EPERM counts as a
process), segments of another user refused by name, a corrupt command word named, the
FIFO level range-checked, the hand-over words (session), and the telemetry ring counting as
lost only what a reader missed after its attach."""

from __future__ import annotations

import os
import pwd
import signal
import subprocess

import numpy as np
import pytest

from shared import records
from shared.clock import now_ns
from shared.config import load_config
from shared.dpram import (
    Command,
    CommandResult,
    Dpram,
    Side,
    Status,
    pid_alive,
    reap,
    segment_path,
    unpack_command,
)
from shared.dpram import _segment as segment_module
from shared.dpram._map import HEADER, MAP_VERSION, header_crc
from shared.dpram._segment import side_words
from shared.errors import OperationError, StartupError

CAP = 64


@pytest.mark.parametrize("pid", [2**31, 2**63 - 1, -(2**63), -1, 0, (1 << 22) + 1])
def test_pid_alive_answers_any_word_without_raising(pid):
    assert pid_alive(pid) is False


def test_a_process_we_may_not_signal_is_alive(monkeypatch):
    """kill(pid, 0) failing with EPERM: the process exists, owned by another user."""
    def kill(pid, sig):
        raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(segment_module.os, "kill", kill)
    assert pid_alive(4242) is True


def test_a_gone_process_is_not_alive(monkeypatch):
    def kill(pid, sig):
        raise ProcessLookupError(3, "No such process")
    monkeypatch.setattr(segment_module.os, "kill", kill)
    assert pid_alive(4242) is False


def _nobody() -> int:
    try:
        return pwd.getpwnam("nobody").pw_uid
    except KeyError:
        return 65534


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_a_segment_of_another_user_is_refused_by_name_and_never_removed(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp:
        path = dsp.segment.path
        os.chown(path, _nobody(), -1)
        try:
            for attempt in (lambda: Dpram.attach(cfg, Side.PC),
                            lambda: Dpram.create(cfg, Side.DSP),
                            lambda: reap(cfg.instance, 0)):
                with pytest.raises(StartupError, match=f"owned by uid {_nobody()}") as info:
                    attempt()
                assert path in str(info.value) and "uid 0" in str(info.value)
            assert os.path.exists(path)
        finally:
            os.chown(path, 0, -1)


def test_a_segment_we_may_not_open_is_a_message_naming_path_and_owner(cfg, monkeypatch):
    with Dpram.create(cfg, Side.DSP):
        path = segment_path(cfg.instance)
        real = os.open

        def denied(p, *args, **kwargs):
            if p == path:
                raise PermissionError(13, "Permission denied", p)
            return real(p, *args, **kwargs)
        monkeypatch.setattr(segment_module.os, "open", denied)
        for attempt in (lambda: Dpram.attach(cfg, Side.PC), lambda: reap(cfg.instance, 0)):
            with pytest.raises(StartupError, match="permission denied") as info:
                attempt()
            assert path in str(info.value) and "owned by uid" in str(info.value)


@pytest.mark.parametrize(("word", "says"), [
    (0x1_00FF, "command code 255"), (0x1_0901, "command result 9"), (-1, "command word -1")])
def test_a_corrupt_command_word_is_named_not_a_traceback(word, says):
    with pytest.raises(OperationError, match=says):
        unpack_command(word)


def test_a_fifo_head_out_of_range_is_corrupt_not_an_index(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp, Dpram.attach(cfg, Side.PC) as pc:
        m = dsp.segment.map
        head = dsp.segment.buf[m.fifo_head:m.fifo_head + 8].cast("Q")
        out = np.zeros((), records.SETPOINT)
        tail = dsp.segment.buf[m.fifo_tail:m.fifo_tail + 8].cast("Q")
        for bad in (2**64 - 1, cfg.fifo_capacity + 1):
            head[0] = bad                      # the DSP's view of the PC's word
            assert dsp.setpoints.level() == -1
            assert dsp.setpoints.pop(out) == Status.CORRUPT
            tail[0] = bad                      # the PC's view of the DSP's word
            assert pc.setpoints.push(out) == Status.CORRUPT
        head.release()
        tail.release()


def test_a_new_session_empties_the_fifo_and_resets_the_answers(cfg):
    with Dpram.create(cfg, Side.DSP) as dsp, Dpram.attach(cfg, Side.PC) as pc:
        entry = np.zeros((), records.SETPOINT)
        for _ in range(5):
            pc.setpoints.push(entry)
        serial = pc.post_command(Command.ARM)
        dsp.acknowledge(dsp.peer_command(), CommandResult.ACCEPTED)
        pc.dynamics.write(np.zeros((), records.DYNAMICS))
        session = pc.open_session()
        assert session == 1 and not pc.session_taken()
        assert unpack_command(pc._own[5])[1] == Command.NONE      # reset, its serial kept
        assert dsp.dynamics.read(np.zeros((), records.DYNAMICS)) == Status.EMPTY
        assert dsp.take_session(dsp.peer_session()) == 5
        assert pc.session_taken() and dsp.setpoints.level() == 0
        assert dsp.peer_command() >> 16 == serial and pc.peer_command() == 0
        assert pc.post_command(Command.ARM) == serial + 1          # above every answer
        assert pc.open_session() == 2                              # sessions only grow


def test_a_new_reader_of_a_wrapped_ring_counts_nothing_lost(cfg):
    """A reader attached to a ring that has wrapped starts at the oldest record kept (its
    position, ``next``), and what the writer overwrites of that history before the first
    read is not lost: only records written after the attach can be."""
    with Dpram.create(cfg) as pc, Dpram.attach(cfg) as dsp:
        rec, out = np.zeros((), records.TELEMETRY), np.zeros((), records.TELEMETRY)
        for n in range(3 * CAP):
            rec["feedback"]["tick"] = n
            dsp.telemetry.write(rec)
        late = Dpram.attach(cfg, pc.side)
        try:
            ring = late.telemetry
            assert ring.next == 2 * CAP and ring.lag() == CAP
            for n in range(3 * CAP, 3 * CAP + 10):        # before the first read
                rec["feedback"]["tick"] = n
                dsp.telemetry.write(rec)
            assert ring.read(out) == Status.OK
            assert int(out["feedback"]["tick"]) == 2 * CAP + 10
            assert (ring.lost, ring.before_attach) == (0, 2 * CAP + 10)
            for n in range(3 * CAP + 10, 4 * CAP + 20):   # the reader falls behind
                rec["feedback"]["tick"] = n
                dsp.telemetry.write(rec)
            assert ring.read(out) == Status.OK
            # 3 CAP .. 3 CAP + 19: written after the attach, overwritten unread: lost
            # of the 3 CAP records of before the attach, one (2 CAP + 10) was read
            assert ring.lost == 20 and ring.before_attach == 3 * CAP - 1
            assert int(out["feedback"]["tick"]) == 3 * CAP + 20
            assert 2 + ring.lost + ring.lag() + ring.before_attach == 4 * CAP + 20
        finally:
            late.close()


# ---- what spm dsp and spm pc say of a segment they cannot use -----------------------------------
# Each a one-line message naming the segment, what was found and what was expected; spm dsp
# (Dpram.create) exits 1, spm pc (Dpram.attach) exits 2; never a traceback.
def _full(instance: str):
    return load_config(overrides=[f'dpram.instance="{instance}"']).dpram


def _left_by(cfg, pid: int, pc_pid: int = 0) -> None:
    """A segment of ``cfg`` whose DSP side is ``pid`` (heartbeat now) and PC side
    ``pc_pid``, left behind (nobody here removes it)."""
    dp = Dpram.create(cfg, Side.DSP)
    seg = dp.segment
    for side, p in ((Side.DSP, pid), (Side.PC, pc_pid)):
        with side_words(seg.buf, seg.map, side) as words:
            words[0] = p
            words[2] = now_ns()
    seg.owner, seg.side = False, None
    dp.close()


def _dead_pid() -> int:
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def _patch(cfg, field: str, value) -> None:
    with open(segment_path(cfg.instance), "r+b") as f:
        h = np.frombuffer(bytearray(f.read(HEADER.itemsize)), HEADER)[0]
        h[field] = value
        h["header_crc32"] = header_crc(h.tobytes())
        f.seek(0)
        f.write(h.tobytes())


@pytest.fixture()
def cli(instance, capsys):
    """spm dsp's main (to its Dpram.create) and spm pc's in this process: (exit code, stderr);
    the signal handlers spm dsp installs are put back."""
    from dsp_node._process import main as dsp_main
    from pc_host.cli import main as spm_main
    handlers = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    sets = ["--set", f'dpram.instance="{instance}"']

    def run(which: str):
        capsys.readouterr()
        if which == "dsp":
            code = dsp_main([*sets, "--rt-priority", "0", "--no-mlock", "--floor-s", "0"])
        else:
            code = spm_main(["pc", "--no-telemetry", "--trajectory", "ptp:x=1mm,T=0.1", *sets])
        err = capsys.readouterr().err
        assert "Traceback" not in err, err
        return code, err
    try:
        yield run
    finally:
        for s, h in handlers.items():
            signal.signal(s, h)


def test_spm_pc_refuses_a_stale_segment_naming_its_dead_sides(cli, instance):
    cfg = _full(instance)
    pid = _dead_pid()
    _left_by(cfg, pid)
    code, err = cli("pc")
    assert code == 2
    assert f"{segment_path(instance)}: stale (pc: none; dsp: PID {pid} gone); refused" in err


def test_a_corrupt_segment_is_refused_by_both_and_left_alone(cli, instance):
    path = segment_path(instance)
    with open(path, "wb") as f:
        f.write(b"\x5a" * 4096)
    os.chmod(path, 0o600)
    code, err = cli("dsp")
    assert code == 1, err
    assert f"{path}: exists and not a dual-port RAM: magic 0x5a5a5a5a5a5a5a5a" in err
    assert "not replaced (remove it by hand if no emulator uses it)" in err
    code, err = cli("pc")
    assert code == 2 and "not a dual-port RAM: magic 0x5a5a5a5a5a5a5a5a" in err
    assert "refused" in err and os.path.exists(path)


def test_a_segment_of_another_version_is_refused_by_both_naming_the_version(cli, instance):
    cfg = _full(instance)
    _left_by(cfg, os.getpid())
    _patch(cfg, "map_version", MAP_VERSION + 1)
    expected = f"another layout version: map_version {MAP_VERSION + 1}, expected {MAP_VERSION}"
    for which, rc in (("dsp", 1), ("pc", 2)):
        code, err = cli(which)
        assert code == rc and expected in err, err
    assert os.path.exists(segment_path(instance))


def test_a_second_dsp_is_refused_naming_the_live_one(cli, instance):
    with Dpram.create(_full(instance), Side.DSP):
        code, err = cli("dsp")
    assert code == 1
    assert (f"{segment_path(instance)}: in use by PID {os.getpid()} (pc: none; dsp: PID "
            f"{os.getpid()} live); a second instance needs another [dpram] instance name") in err


def test_a_second_pc_is_refused_naming_the_live_one(cli, instance):
    cfg = _full(instance)
    with Dpram.create(cfg, Side.DSP) as dsp:
        with side_words(dsp.segment.buf, dsp.segment.map, Side.PC) as words:
            words[0], words[2] = 1, now_ns()          # PID 1 lives: a PC attached
        code, err = cli("pc")
    assert code == 2
    assert "the pc side is held by PID 1; a second one is refused" in err


@pytest.mark.skipif(os.geteuid() != 0, reason="chown to another user needs root")
def test_a_segment_of_another_user_is_refused_by_both_naming_the_owner(cli, instance):
    cfg = _full(instance)
    with Dpram.create(cfg, Side.DSP) as dsp:
        os.chown(dsp.segment.path, _nobody(), -1)
        try:
            owner = f"owned by uid {_nobody()}"
            code, err = cli("dsp")
            assert code == 1 and f"exists and is {owner}" in err and "not replaced" in err
            code, err = cli("pc")
            assert code == 2 and owner in err and "expected uid 0" in err, err
        finally:
            os.chown(dsp.segment.path, 0, -1)


def test_a_segment_we_may_not_open_is_a_message_of_both(cli, instance, monkeypatch):
    cfg = _full(instance)
    _left_by(cfg, _dead_pid())
    path = segment_path(instance)
    real = os.open

    def denied(p, flags, *args, **kwargs):
        if p == path:       # as root's 0600 segment to another user (create: it exists)
            if flags & os.O_EXCL:
                raise FileExistsError(17, "File exists", p)
            raise PermissionError(13, "Permission denied", p)
        return real(p, flags, *args, **kwargs)
    monkeypatch.setattr(segment_module.os, "open", denied)
    for which, rc in (("dsp", 1), ("pc", 2)):
        code, err = cli(which)
        assert code == rc and f"{path}: permission denied (owned by uid" in err, err


def test_a_stale_bell_we_may_not_remove_is_a_message_of_spm_dsp(cli, instance, monkeypatch):
    cfg = _full(instance)
    _left_by(cfg, _dead_pid())
    bell = segment_path(instance) + ".bell"
    real = os.unlink

    def denied(p, *args, **kwargs):
        if p == bell:       # another user's, in the sticky /dev/shm
            raise PermissionError(1, "Operation not permitted", p)
        return real(p, *args, **kwargs)
    monkeypatch.setattr(segment_module.os, "unlink", denied)
    code, err = cli("dsp")
    assert code == 1 and f"{bell}: permission denied (owned by uid" in err, err
    assert "not removed" in err


def test_a_segment_we_may_not_create_is_a_message(cfg, monkeypatch):
    real = os.open

    def denied(p, flags, *args, **kwargs):
        if p == segment_path(cfg.instance) and flags & os.O_CREAT:
            raise PermissionError(13, "Permission denied", p)
        return real(p, flags, *args, **kwargs)
    monkeypatch.setattr(segment_module.os, "open", denied)
    with pytest.raises(StartupError, match="permission denied creating it in /dev/shm"):
        Dpram.create(cfg, Side.DSP)
