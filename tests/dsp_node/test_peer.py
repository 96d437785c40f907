"""A DSP that trusts no word of the PC (dsp_node._peer, ServoLoop): random bytes over the
PC's side of a live segment, or over all of it, end in PEER_CORRUPT and a controlled stop
within 50 ticks, never in an exception of the loop; each checked word on its own; the
hand-over between PCs (session, stale setpoints, the start distance). On virtual time with
a real dual-port RAM and the PC side in the same process (the fuzz), and one real trial of
two processes (slow)."""

from __future__ import annotations

import dataclasses
import mmap
import os
import random

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dsp_node._loop import ServoLoop
from hal import create_board
from shared.clock import VirtualClock, now_ns
from shared.config import load_config
from shared.dpram import (
    PID_MAX,
    Command,
    CommandResult,
    Dpram,
    Refusal,
    Side,
    Status,
    segment_path,
    unpack_command,
)
from shared.dpram._map import REFUSAL, STALE
from shared.dpram._ring import RingReader
from shared.dynamics import PcCycle
from shared.records import SETPOINT, TELEMETRY
from shared.servo_states import Fault, ServoState, fault_names
from tests.processes import kill_dsp, spawn_cli, wait_for_line

PERIOD_NS = 1_000_000
DETECT_TICKS = 50           # the target: PEER_CORRUPT within 50 ms
_runs = iter(range(1_000_000))
# The rigs' configuration, resolved once (a rig each hypothesis example: load_config was
# ~0.1 s of a rig's ~0.25 s); each rig takes its own instance.
_CONFIG = load_config(overrides=["supervisor.stop_timeout_s=0.05", "dpram.fifo_capacity=64"])


class Rig:
    """A DSP loop (loopback board, virtual clock) and a PC side attached, ARMED or RUNNING
    on setpoints at the held position, stamped for the ticks that take them."""

    def __init__(self, running: bool = True):
        instance = f"t-peer-{os.getpid()}-{next(_runs)}"
        self.config = dataclasses.replace(_CONFIG, dpram=dataclasses.replace(_CONFIG.dpram,
                                                                             instance=instance))
        self.board = create_board(self.config, "loopback")
        self.dsp = self.pc = None
        try:
            self._start(running)
        except BaseException:
            self.close()            # the segment goes even when the rig never got going
            raise

    def _start(self, running: bool) -> None:
        self.dsp = Dpram.create(self.config.dpram, Side.DSP)
        self.dsp.beat(now_ns())         # fresh at the attach, however loaded the machine
        self.pc = Dpram.attach(self.config.dpram, Side.PC)
        self.board.configure(0)
        self.board.activate()
        self.clock = VirtualClock()
        self.loop = ServoLoop(self.config, self.board, self.dsp, clock=self.clock,
                              liveness_ticks=10)
        self.entry = np.zeros((), SETPOINT)
        self.pc.beat(0)
        self.pc.open_session()
        self.serve(3)
        assert self.pc.session_taken()
        self.command(Command.ARM)
        if running:
            self.feed(20)
            assert self.command(Command.RUN) == CommandResult.ACCEPTED
            assert self.loop.core.state == ServoState.RUNNING

    def serve(self, n: int, beat: bool = True) -> str:
        why = "ticks"
        for _ in range(n):
            if beat:
                self.pc.beat(self.clock.now_ns())
            why = self.loop.serve(1)
            if why != "ticks":
                break
        return why

    def feed(self, n: int, first: int | None = None, offset_m: float = 0.0,
             rate_mps: float = 0.0) -> None:
        """Push ``n`` setpoints at the held legs (+ ``offset_m``, each leg's rate
        ``rate_mps``) from tick ``first`` (default: the next tick the DSP serves)."""
        self.entry["l_d_m"] = self.loop.core.hold_l_m + offset_m
        self.entry["l_dot_d_mps"] = rate_mps
        k = self.loop.core.tick if first is None else first
        for i in range(n):
            self.entry["tick"] = k + i
            assert self.pc.setpoints.push(self.entry) == Status.OK

    def command(self, cmd: Command):
        serial = self.pc.post_command(cmd)
        self.serve(2)
        got, _, result = unpack_command(self.pc.peer_command())
        return result if got == serial else None

    def pc_region(self) -> tuple[int, int]:
        """[start, end) of the bytes the PC writes: its words, the dynamics mailbox, the
        FIFO's head and slots (the DSP's own blocks lie between and after)."""
        m = self.dsp.segment.map
        return m.sides[0], m.sides[1]

    def close(self) -> None:
        self.board.close()
        for side in (self.pc, self.dsp):
            if side is not None:
                side.close()


def _pc_blocks(m) -> list[tuple[int, int]]:
    """The PC-written ranges of a map: its side words, dynamics, FIFO head, FIFO slots."""
    return [(m.sides[0], m.sides[1]), (m.dynamics, m.feedback), (m.fifo_head, m.fifo_tail),
            (m.fifo_slots, m.telemetry_count)]


@pytest.fixture()
def rig():
    r = Rig()
    try:
        yield r
    finally:
        r.close()


def _scribble(rig: Rig, ranges, rnd: random.Random) -> None:
    buf = rig.pc.segment.buf
    for lo, hi in ranges:
        buf[lo:hi] = rnd.randbytes(hi - lo)


def _ends_in_a_controlled_stop(rig: Rig, expected: int = Fault.PEER_CORRUPT,
                               beat: bool = True) -> None:
    loop = rig.loop
    why = rig.serve(DETECT_TICKS, beat)
    assert why in ("peer_corrupt", "internal"), (why, fault_names(loop.core.faults))
    assert loop.core.faults & expected, fault_names(loop.core.faults)
    assert loop.internal_errors == 0 and not loop.core.faults & Fault.INTERNAL
    assert loop.core.state == ServoState.STOPPING          # amplifiers on, ramping down
    assert loop.stop()
    assert loop.core.state == ServoState.IDLE and not loop.core.enable
    assert rig.pc.peer_faults() & expected                 # the PC is told
    assert loop.corrupt and "PEER_CORRUPT" in loop.summary()


@pytest.mark.parametrize("seed", range(20))
def test_random_bytes_over_the_pc_side_end_in_peer_corrupt_and_a_controlled_stop(rig, seed):
    _scribble(rig, _pc_blocks(rig.dsp.segment.map), random.Random(seed))
    _ends_in_a_controlled_stop(rig)


@pytest.mark.parametrize("seed", range(20))
def test_random_bytes_over_the_whole_live_segment_end_in_a_controlled_stop(rig, seed):
    m = rig.dsp.segment.map
    _scribble(rig, [(0, m.segment_bytes)], random.Random(1000 + seed))
    _ends_in_a_controlled_stop(rig)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(block=st.integers(0, 3), start=st.integers(0, 10_000), size=st.integers(1, 64),
       seed=st.integers(0, 2**32 - 1))
def test_random_bytes_anywhere_on_the_pc_side_never_raise_in_the_loop(block, start, size,
                                                                        seed):
    """Any run of random bytes in a PC block: the loop never raises (no INTERNAL, in the
    shell or the core) and either goes on in control or latches PEER_CORRUPT and stops."""
    r = Rig()
    try:
        lo, hi = _pc_blocks(r.dsp.segment.map)[block]
        at = lo + start % (hi - lo)
        _scribble(r, [(at, min(hi, at + size))], random.Random(seed))
        r.feed(30)
        why = r.serve(DETECT_TICKS)
        loop = r.loop
        assert loop.internal_errors == 0 and not loop.core.faults & Fault.INTERNAL
        if why == "peer_corrupt":
            assert loop.core.faults & Fault.PEER_CORRUPT
            assert loop.core.state in (ServoState.STOPPING, ServoState.IDLE)
        else:
            assert why == "ticks" and not loop.core.faults & Fault.PEER_CORRUPT
        assert loop.stop()
        assert loop.core.state in (ServoState.IDLE, ServoState.FAULT)
    finally:
        r.close()


# ---- each checked word on its own ------------------------------------------------------------
def _set_word(rig: Rig, name: str, value: int) -> None:
    from shared.dpram import SIDE_FIELDS
    rig.pc._own[SIDE_FIELDS.index(name)] = value


@pytest.mark.parametrize(("name", "value", "says"), [
    ("pid", 2**40, "pid"), ("pid", -5, "pid"), ("heartbeat_ns", -1, "heartbeat_ns"),
    ("command", 0x1_00FF, "command code 255"), ("command", 0x2_0102, "result"),
    ("command", -1, "command word"), ("session", -3, "session"), ("faults", -1, "faults"),
])
def test_a_bad_word_of_the_pc_is_named(rig, name, value, says):
    _set_word(rig, name, value)
    _ends_in_a_controlled_stop(rig, beat=False)
    assert says in rig.loop.corrupt


@pytest.mark.parametrize(("name", "value"), [
    ("command", 0x2_0102), ("session", -3), ("pid", -5), ("heartbeat_ns", -1)])
def test_no_setpoint_is_popped_from_the_tick_a_word_is_found_bad(rig, name, value):
    """The PC is not read again: from the tick that latched PEER_CORRUPT on, the FIFO is
    left as it was (its setpoints waiting, none taken, none refused as past)."""
    rig.feed(10, first=rig.loop.core.tick + 1)
    waiting, tail = rig.pc.setpoints.level(), rig.dsp.setpoints.tail
    _set_word(rig, name, value)
    assert rig.serve(1, beat=False) == "peer_corrupt"
    rig.serve(5, beat=False)
    assert (rig.pc.setpoints.level(), rig.dsp.setpoints.tail) == (waiting, tail)
    assert rig.loop.stale_setpoints == 0


def test_a_command_serial_going_back_is_corrupt(rig):
    rig.pc._own[5] = (1 << 16) | int(Command.HOLD)     # serial 1, below the ones seen
    _ends_in_a_controlled_stop(rig)
    assert "serial" in rig.loop.corrupt


def test_a_fifo_head_out_of_range_is_corrupt(rig):
    m = rig.pc.segment.map
    rig.pc.segment.buf[m.fifo_head:m.fifo_head + 8].cast("Q")[0] = 2**63
    _ends_in_a_controlled_stop(rig)
    assert "FIFO" in rig.loop.corrupt


@pytest.mark.parametrize(("field", "value", "says"), [
    ("l_d_m", np.nan, "not finite"), ("l_d_m", 5.0, "stroke"), ("l_dot_d_mps", 1e6, "l_dot"),
    ("l_dd_d_mps2", -np.inf, "not finite"), ("tick", 10**9, "setpoint tick"),
])
def test_a_bad_setpoint_is_corrupt_and_never_tracked(rig, field, value, says):
    r = rig
    n = r.pc.setpoints.level()
    r.entry["l_d_m"] = r.loop.core.hold_l_m
    r.entry["tick"] = r.loop.core.tick + n
    r.entry[field] = value
    r.pc.setpoints.push(r.entry)
    _ends_in_a_controlled_stop(r)
    assert says in r.loop.corrupt
    batch = np.zeros(256, TELEMETRY)
    k = r.pc.telemetry.drain(batch)
    assert np.isfinite(batch["setpoint"]["l_d_m"][:k]).all()
    assert (np.abs(batch["setpoint"]["l_d_m"][:k]) < 1).all()


@pytest.mark.parametrize(("field", "value", "says"), [
    ("m_kg", np.nan, "not finite"), ("m_kg", -1.0, "m_kg"), ("v_n", 1e9, "v_n"),
    ("g_n", np.inf, "not finite"), ("valid", 7, "valid"), ("tick", 10**9, "dynamics tick"),
])
def test_a_bad_dynamics_record_is_corrupt_and_never_used(rig, field, value, says):
    from shared.dynamics import PcCycle
    r = rig
    m_before = r.loop.core.m_kg.copy()
    dyn = PcCycle.new_record()
    dyn["valid"], dyn["tick"] = 1, r.loop.core.tick - 1
    dyn["m_kg"] = np.eye(6) * 5.0
    dyn[field] = value
    r.pc.dynamics.write(dyn)
    _ends_in_a_controlled_stop(r)
    assert says in r.loop.corrupt
    assert np.array_equal(r.loop.core.m_kg, m_before)


# ---- the hand-over between runs --------------------------------------------------------------
def test_setpoints_stamped_for_a_past_tick_are_refused_and_counted(rig):
    r = rig
    tick = r.loop.core.tick
    level = r.pc.setpoints.level()
    r.loop.dpram.setpoints.discard()
    r.feed(5, first=tick - 1000)                        # an earlier run's, thousands old
    r.feed(10, first=tick - 1)                          # this run's (the first one late)
    r.serve(5)
    assert r.loop.stale_setpoints == 5 + 1 and r.pc.peer[STALE] == 6, level
    batch = np.zeros(512, TELEMETRY)
    rows = batch[:r.pc.telemetry.drain(batch)]
    rows = rows[rows["feedback"]["tick"] >= tick]
    assert (rows["feedback"]["state"] == ServoState.RUNNING).all()
    assert (rows["status"]["setpoint_tick"] == rows["feedback"]["tick"]).all()   # in step
    assert "6 refused as stamped for a past tick" in r.loop.summary()


def test_a_run_whose_first_setpoint_is_far_from_the_legs_is_refused():
    r = Rig(running=False)
    try:
        tol = r.config.supervisor.start_tolerance_m
        r.feed(20, offset_m=3 * tol)
        assert r.command(Command.RUN) == CommandResult.REFUSED
        assert r.loop.core.state == ServoState.ARMED and r.loop.refused_runs == 1
        assert r.pc.peer[REFUSAL] & 0xFF == Refusal.START_DISTANCE
        why = r.pc.peer_refusal()
        mm = float(why.split(" mm from a leg")[0].split()[-1])
        assert 2 * tol < mm * 1e-3 < 4 * tol, why
        assert r.loop.dpram.setpoints.level() == 0     # the refused run's setpoints gone
        r.feed(20, offset_m=0.5 * tol)
        assert r.command(Command.RUN) == CommandResult.ACCEPTED
        assert r.loop.core.state == ServoState.RUNNING
    finally:
        r.close()


@pytest.mark.parametrize("factor, accepted", [(0.5, True), (1.0, True), (1.01, False),
                                               (-1.01, False), (20.0, False)])
def test_a_run_whose_first_setpoint_is_not_at_rest_is_refused(factor, accepted):
    """A run starts from rest: a first setpoint that moves a leg faster than
    start_speed_mps (a PC that posted its RUN late, the DSP starting mid-move) is refused,
    START_SPEED with the speed; at exactly the limit it is taken."""
    r = Rig(running=False)
    try:
        v = factor * r.config.supervisor.start_speed_mps
        r.feed(20, rate_mps=v)
        result = r.command(Command.RUN)
        if accepted:
            assert result == CommandResult.ACCEPTED and r.loop.refused_runs == 0
            return
        assert result == CommandResult.REFUSED
        assert r.loop.core.state == ServoState.ARMED and r.loop.refused_runs == 1
        assert r.pc.peer[REFUSAL] & 0xFF == Refusal.START_SPEED
        assert f"moves a leg at {abs(v) * 1e3:.3f} mm/s" in r.pc.peer_refusal()
        assert r.loop.dpram.setpoints.level() == 0
    finally:
        r.close()


def test_a_new_pc_finds_nothing_of_the_last_one(rig):
    """The last PC vanished mid-run with a full FIFO, a model and an acknowledged command;
    the next PC's session empties the FIFO, resets the acknowledgement and the mailbox."""
    r = rig
    r.feed(30, first=r.loop.core.tick + 5)
    serial = r.pc.post_command(Command.HOLD)
    r.serve(2)
    assert r.loop.core.state == ServoState.HOLD
    r.pc.close()                                        # gone (PID 0): seen at the next check
    r.serve(30)
    assert r.loop.dpram.setpoints.level() == 0
    r.dsp.beat(now_ns())            # the attach judges the heartbeat on the wall clock
    pc2 = r.pc = Dpram.attach(r.config.dpram, Side.PC)
    pc2.beat(r.clock.now_ns())
    assert pc2.peer_command() == 0                      # no answer of the last PC's left
    session = pc2.open_session()
    r.serve(1)
    assert pc2.session_taken() and r.loop._session == session
    assert unpack_command(pc2.peer_command())[0] != serial or pc2.peer_command() == 0
    s2 = pc2.post_command(Command.STOP)
    assert s2 > serial                                  # serials go on growing
    r.serve(2)
    assert unpack_command(pc2.peer_command())[:1] == (s2,)


# ---- two processes ---------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.timeout(300)
@pytest.mark.parametrize("whole", [False, True])
def test_a_real_dsp_whose_live_segment_is_scribbled_on_stops_and_exits_1(repo_root, whole):
    instance = f"t-peer-proc-{os.getpid()}-{int(whole)}"
    dsp = spawn_cli("dsp", "--rt-priority", "0", "--no-mlock", "--set",
                    f'dpram.instance="{instance}"', cwd=repo_root)
    try:
        wait_for_line(dsp.stderr, "ready", 120)
        path = segment_path(instance)
        fd = os.open(path, os.O_RDWR)
        try:
            with mmap.mmap(fd, os.fstat(fd).st_size) as mm:
                rnd = random.Random(7)
                if whole:
                    mm[:] = rnd.randbytes(len(mm))
                else:
                    from shared.dpram import segment_map
                    m = segment_map(256, 4096)
                    for lo, hi in _pc_blocks(m):
                        mm[lo:hi] = rnd.randbytes(hi - lo)
        finally:
            os.close(fd)
        out, err = dsp.communicate(timeout=30)
        assert dsp.returncode == 1, err
        assert "PEER_CORRUPT" in err and "Traceback" not in err
        assert not os.path.exists(path) and not os.path.exists(path + ".bell")
    finally:
        kill_dsp(dsp, instance)


# ---- the FIFO is popped only by a tick that tracks ---------------------------------------------
def test_the_pre_fill_is_kept_while_armed_and_held_and_the_run_starts_with_its_first():
    """Only RUNNING (and the tick that takes RUN) pops: the PC's pre-fill waits in the FIFO
    whole however long the DSP stays ARMED or IDLE, and the RUN tracks its first entry."""
    r = Rig(running=False)
    try:
        lead = 40
        first = r.loop.core.tick + lead
        r.feed(20, first=first)
        level = r.pc.setpoints.level()
        assert level == 20
        for _ in range(lead - 5):                      # ARMED: every tick leaves it whole
            r.serve(1)
            assert r.loop.core.state == ServoState.ARMED
            assert r.pc.setpoints.level() == level
        assert r.loop.stale_setpoints == 0
        r.pc.post_command(Command.RUN)
        r.serve(1)
        assert r.loop.core.state == ServoState.RUNNING
        assert r.pc.setpoints.level() == level - 1     # the RUN's tick took exactly one
        batch = np.zeros(256, TELEMETRY)
        rows = batch[:r.pc.telemetry.drain(batch)]
        assert int(rows["status"]["setpoint_tick"][-1]) == first
    finally:
        r.close()


def test_hold_leaves_the_fifo_alone(rig):
    r = rig
    r.feed(40, first=r.loop.core.tick + 20)
    r.pc.post_command(Command.HOLD)
    r.serve(2)
    assert r.loop.core.state == ServoState.HOLD
    level = r.pc.setpoints.level()
    for _ in range(20):
        r.serve(1)
        assert r.loop.core.state == ServoState.HOLD and r.pc.setpoints.level() == level


def test_idle_leaves_the_fifo_alone():
    r = Rig(running=False)
    try:
        assert r.loop.stop() and r.loop.core.state == ServoState.IDLE
        r.feed(10, first=r.loop.core.tick + 100)
        r.serve(30)
        assert r.pc.setpoints.level() == 10 and r.loop.stale_setpoints == 0
    finally:
        r.close()


def test_runs_in_a_row_on_one_dsp_track_no_setpoint_of_another_run():
    """Three PCs in a row on one DSP loop, each dying mid-run with its FIFO full of setpoints
    stamped for ticks still ahead (the replay of issue 17: not stale, only the hand-over can
    drop them), each the other way from the held legs: every RUNNING tick of a run tracks a
    setpoint of that run, at its stamp, never one of the run before."""
    r = Rig(running=False)
    try:
        m = r.dsp.segment.map
        ring = RingReader(r.dsp.segment.buf, m.telemetry_count, m.telemetry_slots,
                          m.telemetry_slot_bytes, m.telemetry_capacity, TELEMETRY,
                          r.dsp.segment.checksum, 8)
        batch, chunks = np.zeros(1024, TELEMETRY), []

        def drain():
            while (k := ring.drain(batch)) > 0:
                chunks.append(batch[:k].copy())

        tol = r.config.supervisor.start_tolerance_m
        runs = []                                   # (ARM tick, offset, stamps pushed)
        for k, off in enumerate((0.4 * tol, -0.4 * tol, 0.2 * tol)):
            if k:
                r.dsp.beat(now_ns())
                r.pc = Dpram.attach(r.config.dpram, Side.PC)
                r.pc.beat(r.clock.now_ns())
                r.pc.open_session()
                r.serve(2)
                assert r.pc.session_taken()
                assert r.command(Command.ARM) == CommandResult.ACCEPTED
            arm = r.loop.core.tick
            hold = r.loop.core.hold_l_m.copy()
            core, dyn = r.loop.core, PcCycle.new_record()     # a fresh model (the last
            dyn["valid"], dyn["tick"] = 1, core.tick - 1        # run's is too old to RUN on)
            dyn["m_kg"], dyn["v_n"], dyn["g_n"] = core.m_kg, core.v_n, core.g_n
            r.pc.dynamics.write(dyn)
            r.serve(1)
            first = r.loop.core.tick
            r.feed(60, first=first, offset_m=off)
            assert r.command(Command.RUN) == CommandResult.ACCEPTED
            r.serve(15)
            assert r.loop.core.state == ServoState.RUNNING, (k, fault_names(r.loop.core.faults))
            runs.append((arm, off, hold, set(range(first, first + 60))))
            drain()
            r.pc.close()                            # dies mid-run, 40 setpoints ahead queued
            for _ in range(3000):                   # PC lost: HOLD, STOPPING, IDLE
                r.serve(1, beat=False)
                drain()
                if r.loop.core.state == ServoState.IDLE:
                    break
            assert r.loop.core.state == ServoState.IDLE, fault_names(r.loop.core.faults)
            assert r.loop.dpram.setpoints.level() == 0
        drain()
        assert ring.lost == 0
        rows = np.concatenate(chunks)
        fb, sp = rows["feedback"], rows["setpoint"]
        running = fb["state"] == ServoState.RUNNING
        bounds = [a for a, *_ in runs] + [np.iinfo(np.int64).max]
        for (arm, off, hold, stamps), nxt in zip(runs, bounds[1:]):
            mine = running & (fb["tick"] >= arm) & (fb["tick"] < nxt)
            assert mine.sum() >= 15
            assert set(rows["status"]["setpoint_tick"][mine].tolist()) <= stamps
            assert (rows["status"]["setpoint_tick"][mine] == fb["tick"][mine]).all()
            assert np.allclose(sp["l_d_m"][mine] - hold, off, atol=1e-12, rtol=0)
    finally:
        r.close()


# ---- every word at its limit (usable) and just beyond it (PEER_CORRUPT) -------------------------
def _word_case(name: str, value_of):
    """A case setting the PC's side word ``name`` to ``value_of(rig)``."""
    return lambda r: _set_word(r, name, value_of(r))


def _fifo_level_case(extra: int):
    def apply(r: Rig) -> None:
        m = r.pc.segment.map
        buf = r.pc.segment.buf
        tail = buf[m.fifo_tail:m.fifo_tail + 8].cast("Q")[0]
        buf[m.fifo_head:m.fifo_head + 8].cast("Q")[0] = tail + r.config.dpram.fifo_capacity + extra
    return apply


def _setpoint_case(field: str, value_of):
    def apply(r: Rig) -> None:
        r.loop.dpram.setpoints.discard()            # the next one popped: this one
        r.entry["l_d_m"] = r.loop.core.hold_l_m
        r.entry["l_dot_d_mps"] = r.entry["l_dd_d_mps2"] = 0.0
        r.entry["tick"] = r.loop.core.tick
        if field == "tick":
            r.entry["tick"] = value_of(r)
        else:
            r.entry[field][0] = value_of(r)
        r.pc.setpoints.push(r.entry)
    return apply


def _dynamics_case(field: str, value_of):
    def apply(r: Rig) -> None:
        from shared.dynamics import PcCycle
        dyn = PcCycle.new_record()
        dyn["valid"], dyn["tick"] = 1, r.loop.core.tick - 1
        dyn["m_kg"] = r.loop.core.m_kg
        if field == "m_kg":
            dyn["m_kg"][0, 0] = value_of(r)
        elif field in ("v_n", "g_n"):
            dyn[field][0] = value_of(r)
        else:
            dyn[field] = value_of(r)
        r.pc.dynamics.write(dyn)
    return apply


# (what, at the limit, just beyond): each applied to a RUNNING rig on its own.
BOUNDARIES = [
    ("pid", _word_case("pid", lambda r: PID_MAX), _word_case("pid", lambda r: PID_MAX + 1)),
    ("pid low", _word_case("pid", lambda r: 0), _word_case("pid", lambda r: -1)),
    ("heartbeat", _word_case("heartbeat", lambda r: 0), _word_case("heartbeat", lambda r: -1)),
    ("heartbeat_ns", _word_case("heartbeat_ns", lambda r: 0),
     _word_case("heartbeat_ns", lambda r: -1)),
    ("state", _word_case("state", lambda r: 255), _word_case("state", lambda r: 256)),
    ("state low", _word_case("state", lambda r: 0), _word_case("state", lambda r: -1)),
    ("faults", _word_case("faults", lambda r: 0), _word_case("faults", lambda r: -1)),
    ("refusal", _word_case("refusal", lambda r: 0), _word_case("refusal", lambda r: -1)),
    ("stale", _word_case("stale", lambda r: 0), _word_case("stale", lambda r: -1)),
    ("session", _word_case("session", lambda r: (1 << 47) - 1),
     _word_case("session", lambda r: 1 << 47)),
    ("session back", _word_case("session", lambda r: r.loop._session),
     _word_case("session", lambda r: r.loop._session - 1)),
    ("command code", _word_case("command", lambda r: (r.loop._serial << 16) | max(Command)),
     _word_case("command", lambda r: (r.loop._serial << 16) | (max(Command) + 1))),
    ("command serial", _word_case("command", lambda r: (r.loop._serial << 16) | Command.NONE),
     _word_case("command", lambda r: ((r.loop._serial - 1) << 16) | Command.HOLD)),
    ("fifo level", _fifo_level_case(0), _fifo_level_case(1)),
    ("setpoint stroke low", _setpoint_case("l_d_m", lambda r: r.loop.limits.stroke_lo_m),
     _setpoint_case("l_d_m", lambda r: np.nextafter(r.loop.limits.stroke_lo_m, 0))),
    ("setpoint stroke high", _setpoint_case("l_d_m", lambda r: r.loop.limits.stroke_hi_m),
     _setpoint_case("l_d_m", lambda r: np.nextafter(r.loop.limits.stroke_hi_m, 1))),
    ("setpoint rate", _setpoint_case("l_dot_d_mps", lambda r: -r.loop.limits.rate_max_mps),
     _setpoint_case("l_dot_d_mps", lambda r: np.nextafter(-r.loop.limits.rate_max_mps, -9))),
    ("setpoint accel", _setpoint_case("l_dd_d_mps2", lambda r: r.loop.limits.accel_max_mps2),
     _setpoint_case("l_dd_d_mps2", lambda r: np.nextafter(r.loop.limits.accel_max_mps2, 1e9))),
    ("setpoint tick", _setpoint_case("tick", lambda r: r.loop.core.tick + 64),
     _setpoint_case("tick", lambda r: r.loop.core.tick + 10_000)),
    ("dynamics valid", _dynamics_case("valid", lambda r: 1),
     _dynamics_case("valid", lambda r: 2)),
    ("dynamics tick", _dynamics_case("tick", lambda r: r.loop.core.tick),
     _dynamics_case("tick", lambda r: r.loop.core.tick + 5)),
    ("dynamics tick low", _dynamics_case("tick", lambda r: -1),
     _dynamics_case("tick", lambda r: -2)),
    ("dynamics m diagonal", _dynamics_case("m_kg", lambda r: 1e-9),
     _dynamics_case("m_kg", lambda r: 0.0)),
    ("dynamics m size", _dynamics_case("m_kg", lambda r: r.loop.limits.m_max_kg),
     _dynamics_case("m_kg", lambda r: np.nextafter(r.loop.limits.m_max_kg, np.inf))),
    ("dynamics force", _dynamics_case("g_n", lambda r: -r.loop.limits.force_max_n),
     _dynamics_case("g_n", lambda r: np.nextafter(-r.loop.limits.force_max_n, -np.inf))),
]


@pytest.mark.parametrize(("what", "at_limit", "beyond"), BOUNDARIES,
                         ids=[b[0] for b in BOUNDARIES])
def test_every_word_at_its_limit_is_used_and_just_beyond_is_peer_corrupt(what, at_limit,
                                                                         beyond):
    r = Rig()
    try:
        at_limit(r)
        r.serve(3, beat=False)
        assert r.loop.corrupt is None, (what, r.loop.corrupt)
        assert not r.loop.core.faults & Fault.PEER_CORRUPT
        assert r.loop.internal_errors == 0
    finally:
        r.close()
    r = Rig()
    try:
        beyond(r)
        _ends_in_a_controlled_stop(r, beat=False)
    finally:
        r.close()
