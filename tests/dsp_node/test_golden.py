"""The servo against the simulated board in lock-step, compared with its stored trace to
1e-12 relative to each field's largest magnitude (at least 1): a force near zero is the sum
of terms of hundreds of newtons, whose last bits differ between numba/LLVM or MuJoCo releases;
a change of the logic moves it by far more (regenerate: ``python -m tests.dsp_node.golden_trace``, see that module)."""

from __future__ import annotations

import numpy as np

from shared.records import LAYOUT_VERSION, TELEMETRY
from shared.servo_states import Fault, ServoState
from tests.dsp_node.golden_trace import GOLDEN, generate


def _leaves(a: np.ndarray, prefix: str = ""):
    for name in a.dtype.names:
        sub = a[name]
        if sub.dtype.names:
            yield from _leaves(sub, f"{prefix}{name}.")
        else:
            yield prefix + name, sub


def test_trace_matches_the_golden_one(config):
    stored = np.load(GOLDEN)
    assert int(stored["layout_version"]) == LAYOUT_VERSION, \
        "the records changed: regenerate the golden trace (tests/dsp_node/golden_trace.py)"
    golden = stored["telemetry"]
    assert golden.dtype == TELEMETRY
    trace = generate(config)
    bad = []
    for (name, got), (_, want) in zip(_leaves(trace), _leaves(golden), strict=True):
        if got.dtype.kind == "f":
            diff = np.abs(got - want) / max(1.0, float(np.abs(want).max(initial=0.0)))
            if not diff.max() <= 1e-12:
                bad.append(f"{name}: max relative diff {diff.max():.3g} at tick "
                           f"{int(np.unravel_index(diff.argmax(), diff.shape)[0])}")
        elif not np.array_equal(got, want):
            first = int(np.flatnonzero((got != want).reshape(len(got), -1).any(1))[0])
            bad.append(f"{name}: differs from tick {first}")
    assert not bad, "; ".join(bad)


def test_golden_trace_is_a_tracking_run():
    """What the stored trace holds (so that a regenerated one is checked for sense too)."""
    golden = np.load(GOLDEN)["telemetry"]
    fb = golden["feedback"]
    assert fb["state"][0] == ServoState.IDLE and fb["state"][25] == ServoState.RUNNING
    assert fb["state"][-1] == ServoState.HOLD and fb["faults"][-1] == Fault.FIFO_UNDERFLOW
    running = fb["state"] == ServoState.RUNNING
    assert np.abs(fb["e_m"][running]).max() < 0.3e-3      # measured 0.244 mm
    assert golden["truth_valid"].all()
    assert (golden["status"]["model_age_ticks"][running] == 3).all()
