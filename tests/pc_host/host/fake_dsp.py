"""A fake DSP for the PC's tests: the DPRAM contract without dsp_node or hal.

A thread that creates the segment as the DSP does, serves ticks at ``period_ns`` on the wall
clock, acknowledges commands (IDLE -ARM-> ARMED -RUN-> RUNNING -STOP-> IDLE, HOLD -RUN->
RUNNING as the real supervisor), pops one
setpoint a tick while RUNNING (as the real DSP: the next entry, whatever its stamp),
moves its "measured" legs a share of the way toward the setpoint, writes feedback and
telemetry, rings the bell and beats. It records what it popped, the models it read and
the feedback it wrote, for the tests to compare. Bounded: ``max_ticks``; stopped in finally.
"""

from __future__ import annotations

import threading

import numpy as np

from shared.clock import now_ns, sleep_until_ns
from shared.dpram import Command, CommandResult, Dpram, Side, Status, unpack_command
from shared.kinematics import Kinematics
from shared.records import DYNAMICS, SERVO_FEEDBACK, SETPOINT, TELEMETRY
from shared.servo_states import ServoState


class FakeDsp:
    def __init__(self, config, start_pose=None, gain: float = 1.0, fault_at_run_tick=None,
                 fault_word: int = 0, go_to: ServoState = ServoState.FAULT,
                 max_ticks: int = 30_000, freeze_at_run_tick=None, hold_offset_m: float = 0.0,
                 beat_while_frozen: bool = False):
        """``freeze_at_run_tick``: it stops ticking then (a hung DSP), the segment kept; with
        ``beat_while_frozen`` its heartbeat goes on (a loop hung beside a live beat).
        ``fault_at_run_tick``: a RUNNING tick count (or several) at which it goes to
        ``go_to`` with ``fault_word`` (each once); ``hold_offset_m``: a HOLD ends this far
        (every leg, m) from the last setpoint (as a ramped hold may), at rest."""
        self.config = config
        self.period_ns = config.dsp.period_ns
        kin = Kinematics(config.geometry)
        self.l = kin.leg_lengths(np.zeros(6) if start_pose is None else start_pose).copy()
        self.gain = gain
        self.fault_at = sorted(np.atleast_1d(fault_at_run_tick).tolist()
                               if fault_at_run_tick is not None else [])
        self.fault_word, self.go_to = fault_word, go_to
        self.hold_offset_m = hold_offset_m
        self.max_ticks = max_ticks
        self.freeze_at_run_tick = freeze_at_run_tick
        self.beat_while_frozen = beat_while_frozen
        self.state = ServoState.IDLE
        self.commands: list[Command] = []
        self.popped: list[np.ndarray] = []
        # len(popped) at each fault_at: the setpoints after it are the resumed run's. Not
        # the fault's run tick - 1: a tick with the FIFO empty pops none (in CI, on a fresh
        # clone, the fake had popped 58 fewer by its fault: the PC in-process fell behind).
        self.popped_at_fault: list[int] = []
        self.models: list[np.ndarray] = []
        self.feedback: dict[int, np.ndarray] = {}
        self.dp = Dpram.create(config.dpram, Side.DSP)
        self._halt = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self.error: BaseException | None = None

    def __enter__(self) -> FakeDsp:
        self.dp.set_state(self.state)
        self.dp.beat(now_ns())
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._halt.set()
        self._thread.join(5.0)
        self.dp.close()

    def _serve(self) -> None:
        try:
            self._loop()
        except BaseException as e:  # noqa: BLE001 - reported by the test
            self.error = e

    def _loop(self) -> None:
        dp = self.dp
        fb, tel = np.zeros((), SERVO_FEEDBACK), np.zeros((), TELEMETRY)
        sp, dyn = np.zeros((), SETPOINT), np.zeros((), DYNAMICS)
        last_cmd, model_tick, run_ticks, hold_l = 0, -1, 0, self.l.copy()
        session = 0
        l_dot = np.zeros(6)
        deadline = now_ns()
        for tick in range(self.max_ticks):
            if self._halt.is_set():
                return
            deadline += self.period_ns
            sleep_until_ns(deadline)
            if dp.peer_session() != session:      # a new PC: take its session over, as the DSP
                session = dp.peer_session()
                dp.take_session(session)
                last_cmd = dp.peer_command()
            word = dp.peer_command()
            if word != last_cmd and word & 0xFF == Command.NONE:   # a PC's reset: not a command
                last_cmd = word
            if word != last_cmd:
                last_cmd = word
                _, cmd, _ = unpack_command(word)
                self.commands.append(cmd)
                ok = ((cmd == Command.ARM and self.state == ServoState.IDLE)
                      or (cmd == Command.RUN and self.state in (ServoState.ARMED,
                                                                ServoState.HOLD))
                      or cmd in (Command.STOP, Command.HOLD))
                dp.acknowledge(word, CommandResult.ACCEPTED if ok else CommandResult.REFUSED)
                if ok:
                    self.state = {Command.ARM: ServoState.ARMED, Command.RUN: ServoState.RUNNING,
                                  Command.STOP: ServoState.IDLE,
                                  Command.HOLD: ServoState.HOLD}[cmd]
            target, target_rate, used = hold_l, np.zeros(6), -1
            if self.state == ServoState.RUNNING:
                run_ticks += 1
                if self.freeze_at_run_tick is not None and run_ticks >= self.freeze_at_run_tick:
                    beat_ns = self.period_ns if self.beat_while_frozen else 10_000_000_000
                    for _ in range(10_000_000_000 // beat_ns):      # 10 s at most
                        if self._halt.wait(beat_ns * 1e-9):
                            break
                        if self.beat_while_frozen:
                            dp.beat(now_ns())
                    return
                if self.fault_at and run_ticks >= self.fault_at[0]:
                    self.fault_at.pop(0)
                    self.popped_at_fault.append(len(self.popped))
                    self.state = self.go_to
                    dp.set_faults(self.fault_word)
                    hold_l = hold_l + self.hold_offset_m
                if self.state == ServoState.RUNNING and dp.setpoints.pop(sp) == Status.OK:
                    # one a tick, as the real DSP
                    self.popped.append(sp.copy())
                    target, target_rate, used = sp["l_d_m"], sp["l_dot_d_mps"], int(sp["tick"])
                    hold_l = target.copy()
            if dp.dynamics.read(dyn) == Status.OK:
                self.models.append(dyn.copy())
                model_tick = int(dyn["tick"])
            new_l = self.l + self.gain * (target - self.l)
            l_dot = target_rate if self.gain == 1.0 else (new_l - self.l) * 1e9 / self.period_ns
            self.l = new_l
            fb["tick"], fb["t_ns"], fb["l_m"], fb["l_dot_mps"] = tick, now_ns(), self.l, l_dot
            fb["state"], fb["faults"] = self.state, self._faults()
            fb["e_m"] = self.l - target
            self.feedback[tick] = fb.copy()
            dp.feedback.write(fb)
            tel["feedback"] = fb
            tel["status"]["model_tick"] = model_tick
            tel["status"]["model_age_ticks"] = tick - model_tick if model_tick >= 0 else 0
            tel["status"]["setpoint_tick"] = used
            tel["setpoint"] = sp if used >= 0 else np.zeros((), SETPOINT)
            tel["setpoint"]["tick"] = used
            dp.telemetry.write(tel)
            dp.set_state(self.state)
            dp.bell.ring()
            dp.beat(now_ns())

    def _faults(self) -> int:
        return self.fault_word if self.state in (ServoState.FAULT, ServoState.HOLD) else 0


def main(argv=None) -> int:
    """``python -m tests.pc_host.host.fake_dsp --set k=v ... --seconds S``: serve S seconds
    (the benchmark runs the fake DSP as its own process, so the PC's CPU share is its own)."""
    import argparse
    import signal
    import time

    from shared.config import load_config
    p = argparse.ArgumentParser()
    p.add_argument("--set", action="append", default=[], dest="overrides")
    p.add_argument("--seconds", type=float, default=10.0)
    args = p.parse_args(argv)
    config = load_config(None, args.overrides)
    with FakeDsp(config, max_ticks=int(args.seconds * 1e9 / config.dsp.period_ns)) as dsp:
        # SIGTERM/SIGINT: leave through __exit__, which removes the segment (its creator's).
        for s in (signal.SIGTERM, signal.SIGINT):
            signal.signal(s, lambda *_: dsp._halt.set())
        deadline = time.monotonic() + args.seconds + 5.0
        while dsp._thread.is_alive() and not dsp._halt.is_set() and time.monotonic() < deadline:
            time.sleep(0.05)
    return 0 if dsp.error is None else 1


if __name__ == "__main__":
    raise SystemExit(main())
