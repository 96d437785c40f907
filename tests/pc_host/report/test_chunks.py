"""The report in chunks: any chunk size gives the same report.json and the same figure
series as one chunk of the whole run, bit for bit (chunk boundaries on a step, inside the
models' lookback, on a lost tick, one row a chunk)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pc_host.report._report import report_pass
from pc_host.runlog import Run
from tests.pc_host.report.synthetic import N_APPROACH, synthetic_run

N = N_APPROACH + 700


def _awkward_run(config, age: int, lost: list[int], step_at: int, no_truth: tuple) -> Run:
    """A run with a step of the setpoint, ticks lost from the log, a stretch without truth,
    NaN poses of a failed FK and a model ``age`` ticks old."""
    run = synthetic_run(config, age_ticks=age, n=N,
                        s_mps=np.sin(np.arange(N) * 0.01)[:, None] * np.linspace(0.01, 0.1, 6),
                        u_n=150 + 40 * np.cos(np.arange(N) * 0.03)[:, None] * np.ones(6),
                        meta={"trajectory": "paper-smooth"})
    tel = run.telemetry
    tel["setpoint"]["l_d_m"][step_at:] += 0.01            # a step: reported apart
    tel["feedback"]["e_m"] = tel["feedback"]["l_m"] - tel["setpoint"]["l_d_m"]
    a, b = no_truth
    tel["truth_valid"][a:b] = 0
    tel["setpoint"]["l_d_m"][N - 3] = np.nan             # FK fails: a NaN commanded pose
    return Run(folder=run.folder, telemetry=np.delete(tel, lost), dynamics=run.dynamics,
               meta=run.meta, config=config)


def _series_arrays(series) -> list[np.ndarray]:
    out = [series.cmd_max, np.array([series.truth])]
    for t, y in series.fig3_lines().values():
        out += [t, y]
    for env in (*series.fig4.values(), series.s, series.u, series.ff):
        out += list(env.result())
    return out


@settings(max_examples=12, deadline=None)
@given(chunk=st.one_of(st.integers(1, 5), st.integers(6, 400)), age=st.integers(0, 9),
       lost=st.lists(st.integers(N_APPROACH + 1, N - 10), max_size=4, unique=True),
       step_at=st.integers(N_APPROACH + 1, N - 50),
       no_truth=st.tuples(st.integers(0, N), st.integers(0, 120)))
def test_any_chunk_size_gives_the_report_and_the_figures_of_the_whole_run(
        config, chunk, age, lost, step_at, no_truth):
    run = _awkward_run(config, age, lost, step_at, (no_truth[0], no_truth[0] + no_truth[1]))
    whole, s_whole, _ = report_pass(run, chunk_rows=len(run.telemetry))
    part, s_part, _ = report_pass(run, chunk_rows=chunk)
    assert part == whole
    assert whole["tracking"]["steps_excluded"] and whole["phases"]["step"]["ticks"]
    for x, y in zip(_series_arrays(s_part), _series_arrays(s_whole), strict=True):
        np.testing.assert_array_equal(x, y)
