"""The lock-step harness: the real PC host and the real servo loop on one virtual clock."""

from __future__ import annotations

import dataclasses
import os

import numpy as np
import pytest
from numpy.lib.recfunctions import repack_fields

from pc_host.host import Infeasible, setpoints
from pc_host.lockstep import PROGRESS_TICKS, run_lockstep
from pc_host.trajectory import load_trajectory
from shared.config import load_config, lockstep_problems, nominal_plant
from shared.dynamics import DynamicsModel
from shared.errors import ConfigError
from shared.kinematics import Kinematics
from shared.records import DYNAMICS, TELEMETRY
from shared.servo_states import ServoState
from tests.pc_host.model_checks import assert_model_of_feedback

SPEC = "ptp:x=10mm,z=5mm,T=0.6"
OVERRIDES = ("host.settle_s=0.05",)


class Recorder:
    """A run-log sink that keeps copies of everything (the interface of common4.md)."""

    def __init__(self):
        self.tel, self.dyn = [], []

    def telemetry(self, rows):
        self.tel.append(np.array(rows, TELEMETRY, copy=True))

    def dynamics(self, rows):
        self.dyn.append(np.atleast_1d(np.array(rows, DYNAMICS, copy=True)))

    def arrays(self):
        return (np.concatenate(self.tel) if self.tel else np.zeros(0, TELEMETRY),
                np.concatenate(self.dyn) if self.dyn else np.zeros(0, DYNAMICS))


def _bits(rows: np.ndarray) -> bytes:
    """The fields' bytes, without the padding of the nested records too (a copy need not
    keep padding; comparing only the top level's made this test fail now and then)."""
    return repack_fields(rows, recurse=True).tobytes()


def _run(*overrides, spec=SPEC, config=None, **kw):
    sink = Recorder()
    config = config or load_config(None, [*OVERRIDES, *overrides])
    result = run_lockstep(config, load_trajectory(spec), sink=sink, **kw)
    return result, *sink.arrays()


@pytest.fixture(scope="module")
def run():
    calls = []
    result, tel, dyn = _run(progress=lambda done, total: calls.append((done, total)))
    return result, tel, dyn, calls


def test_a_run_goes_home_arm_approach_track_stop_idle(run):
    result, tel, _, _ = run
    assert result.exit_code == 0 and result.outcome == "done", result
    assert result.state == "IDLE" and result.faults == []
    assert list(result.phases) == ["approach", "settle", "track", "finish"]
    states = tel["feedback"]["state"]
    # IDLE, ARMED, RUNNING, STOPPING, IDLE: each once, in that order.
    changes = states[np.r_[True, states[1:] != states[:-1]]].tolist()
    assert changes == [ServoState.IDLE, ServoState.ARMED, ServoState.RUNNING,
                       ServoState.STOPPING, ServoState.IDLE]
    assert result.telemetry_lost == 0


def test_the_sink_gets_every_telemetry_row_and_every_model_written(run):
    result, tel, dyn, _ = run
    assert tel["feedback"]["tick"].tolist() == list(range(result.ticks))
    assert result.telemetry_read == result.ticks
    # Every model computed reached the mailbox but those still held back at the end.
    delay = load_config().lockstep.model_delay_ticks
    assert result.models - (delay - 1) == dyn.size
    assert np.array_equal(np.diff(dyn["tick"]), np.ones(dyn.size - 1))


def test_the_dsp_tracks_each_setpoint_at_its_own_tick_and_it_is_ik_of_the_plan(run):
    result, tel, _, _ = run
    running = tel["feedback"]["state"] == ServoState.RUNNING
    sp = tel["setpoint"][running]
    # The stamps are the DSP's ticks (START_LEAD_TICKS agrees with the DSP's FIFO rule).
    assert np.array_equal(sp["tick"], tel["feedback"]["tick"][running])
    config = load_config(None, OVERRIDES)
    kin = Kinematics(config.geometry)
    from pc_host.host import RunPlan
    plan = RunPlan(load_trajectory(SPEC), config.hal.homing.reference_pose, config, kin)
    tick0 = result.phases["approach"][0]
    assert tick0 == sp["tick"][0]
    want = setpoints(plan, kin, config.dsp.period_ns, tick0, 0, sp.size)
    # The plan's start is FK of the homed feedback, within the solver's tolerance of the
    # reference pose: IK of the two agrees to well below a count (2 um).
    for f in ("l_d_m", "l_dot_d_mps", "l_dd_d_mps2"):
        assert np.abs(sp[f] - want[f]).max() < 1e-9, f


def test_the_approach_joins_the_track_without_a_step_in_the_fed_setpoints(run):
    result, tel, _, _ = run
    running = tel["feedback"]["state"] == ServoState.RUNNING
    sp = tel["setpoint"][running]
    dt = load_config().dsp.period_ns * 1e-9
    for name in ("settle", "track"):
        i = int(np.searchsorted(sp["tick"], result.phases[name][0]))
        around = slice(i - 3, i + 4)
        # Differences of the fed l_d and l_dot_d across the join match the fed rate and
        # acceleration (what a step would break), to the discretisation's second order.
        dl = np.diff(sp["l_d_m"][around], axis=0) / dt
        mid_rate = 0.5 * (sp["l_dot_d_mps"][around][1:] + sp["l_dot_d_mps"][around][:-1])
        assert np.abs(dl - mid_rate).max() < 1e-6, name
        dv = np.diff(sp["l_dot_d_mps"][around], axis=0) / dt
        mid_acc = 0.5 * (sp["l_dd_d_mps2"][around][1:] + sp["l_dd_d_mps2"][around][:-1])
        assert np.abs(dv - mid_acc).max() < 1e-3, name
        assert np.abs(np.diff(sp["l_dd_d_mps2"][around], axis=0)).max() < 1e-2, name


def test_the_dynamics_mailbox_carries_the_model_at_the_fk_pose_of_its_feedback(run):
    _, tel, dyn, _ = run
    config = load_config()
    kin, model = Kinematics(config.geometry), DynamicsModel(config.machine)
    by_tick = {int(t): i for i, t in enumerate(tel["feedback"]["tick"])}
    valid = dyn[dyn["valid"] == 1]
    assert valid.size == dyn.size > 100
    for m in valid[:: valid.size // 30]:
        fb = tel["feedback"][by_tick[int(m["tick"])]]
        assert_model_of_feedback(kin, model, m, fb)


@pytest.mark.parametrize("delay", [1, 2, 4])
def test_the_model_reaches_the_dsp_model_delay_ticks_after_its_feedback(delay):
    result, tel, _ = _run(f"lockstep.model_delay_ticks={delay}", spec="ptp:x=2mm,T=0.2")
    running = tel["feedback"]["state"] == ServoState.RUNNING
    ages = tel["status"]["model_age_ticks"][running & (tel["status"]["model_tick"] >= 0)]
    assert ages.size > 200 and set(ages.tolist()) == {delay}
    assert result.model_age_ticks["p50"] == result.model_age_ticks["max"] == delay


def test_two_runs_are_equal_bit_for_bit(run):
    result, tel, dyn, _ = run
    again, tel2, dyn2 = _run()
    assert tel.size == tel2.size and _bits(tel) == _bits(tel2)
    # The models too, but for the wall time the PC's step took.
    dyn, dyn2 = dyn.copy(), dyn2.copy()
    dyn["compute_ns"] = dyn2["compute_ns"] = 0
    assert _bits(dyn) == _bits(dyn2)
    assert (again.phases, again.ticks, again.models) == (result.phases, result.ticks,
                                                          result.models)


def test_progress_is_told_every_few_hundred_ticks_and_at_the_end(run):
    result, _, _, calls = run
    done = [d for d, _ in calls]
    assert done[:-1] == list(range(PROGRESS_TICKS, result.ticks + 1, PROGRESS_TICKS))
    assert calls[-1] == (result.ticks, result.ticks)
    assert all(d <= t for d, t in calls)


def test_a_nominal_plant_runs_and_tracks_closer_than_the_departed_one(run):
    result, _, _, _ = run
    nominal, tel, _ = _run(config=nominal_plant(load_config(None, OVERRIDES)))
    assert nominal.exit_code == 0 and nominal.state == "IDLE", nominal
    assert tel["feedback"]["tick"].tolist() == list(range(nominal.ticks))
    assert nominal.max_error_m["track"] < result.max_error_m["track"]


def test_an_infeasible_trajectory_is_refused_before_anything_exists():
    sink = Recorder()
    with pytest.raises(Infeasible) as info:
        run_lockstep(load_config(), load_trajectory("ptp:x=150mm,T=0.2"), sink=sink)
    assert not info.value.report.feasible
    assert sink.tel == [] and sink.dyn == []     # no tick served: nothing moved


def test_a_model_delay_beyond_the_models_maximum_age_is_refused_before_anything_exists():
    sink = Recorder()
    limit = round(load_config().supervisor.model_max_age_s * 1000)    # ticks of 1 ms
    config = load_config(None, [f"lockstep.model_delay_ticks={limit + 1}"])   # loads: a slow
    with pytest.raises(ConfigError) as info:                  # servo's config may never run
        run_lockstep(config, load_trajectory(SPEC), sink=sink)       # in lock-step
    assert "lock-step: 1 problem" in str(info.value)
    assert f"lockstep.model_delay_ticks: found {limit + 1}" in str(info.value)
    assert f"<= {limit}" in str(info.value) and sink.tel == []
    assert lockstep_problems(load_config(None, [f"lockstep.model_delay_ticks={limit}"])) == []


def test_a_model_delay_longer_than_the_cycles_default_queue_reaches_the_dsp():
    """A delay of 100 ticks (the queue held 64 models and overwrote each before its release:
    no model ever reached the DSP, the run refused after 2 s)."""
    config = load_config(None, ["lockstep.model_delay_ticks=100"])
    result = run_lockstep(config, load_trajectory(SPEC), duration_s=0.3)
    assert result.exit_code == 0, result


def test_the_segments_of_a_killed_harness_are_reaped_and_live_ones_left(tmp_path):
    """A ``spm sim`` killed by SIGKILL leaves its private segment; the next run removes it
    (its PID, in the name, is gone), never one of a harness that runs (this process's own,
    or another live PID's)."""
    import shutil
    import subprocess

    from pc_host.lockstep import reap_lockstep
    from shared.dpram import Dpram, Side

    gone = subprocess.Popen(["true"])
    gone.wait()
    cfg = load_config(None, []).dpram
    names = {pid: f"spm-lockstep-{pid}-1" for pid in (gone.pid, os.getpid(), 1)}
    made = Dpram.create(dataclasses.replace(cfg, instance="lockstep-made-1"), Side.DSP,
                        str(tmp_path))
    try:
        for name in names.values():
            shutil.copy(tmp_path / "spm-lockstep-made-1", tmp_path / name)
            os.mkfifo(tmp_path / (name + ".bell"))       # the doorbell is a FIFO
    finally:
        made.close()
    removed = reap_lockstep(0, str(tmp_path))
    assert len(removed) == 1 and names[gone.pid] in removed[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        n + e for pid, n in names.items() if pid != gone.pid for e in ("", ".bell"))
