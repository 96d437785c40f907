"""RunLog -> load_run: the rows, meta and config come back; a crash leaves a loadable log."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from pc_host import runlog
from pc_host.runlog import (
    RunFolderError,
    RunFolderExists,
    RunLog,
    flat_columns,
    load_run,
    row_chunks,
)
from pc_host.runlog._npy_stream import _header
from shared.config import config_to_toml, load_config
from shared.records import DYNAMICS, LAYOUT_VERSION, TELEMETRY


def telemetry_rows(n: int, first: int = 0) -> np.ndarray:
    rows = np.zeros(n, TELEMETRY)
    rows["feedback"]["tick"] = first + np.arange(n)
    rows["feedback"]["l_m"] = 0.5 + 1e-3 * np.arange(n)[:, None] + 1e-5 * np.arange(6)
    rows["true_pose_m_rad"][:, 5] = -np.arange(n)
    return rows


def dynamics_rows(n: int) -> np.ndarray:
    rows = np.zeros(n, DYNAMICS)
    rows["tick"] = np.arange(n)
    rows["m_kg"] = np.arange(36.0).reshape(6, 6) + np.arange(n)[:, None, None]
    return rows


def test_round_trip_in_chunks_of_any_size(tmp_path, config):
    tel, dyn = telemetry_rows(1000), dynamics_rows(40)
    log = RunLog(tmp_path / "run", config, chunk_rows=64)
    for a, b in ((0, 1), (1, 64), (64, 300), (300, 1000)):    # a row, a chunk, several, the rest
        log.telemetry(tel[a:b])
    for k in range(40):
        log.dynamics(dyn[k, ...])                              # one 0-d record at a time
    log.close({"trajectory": "paper", "mode": "lockstep", "phases": {"track": [10, 20]},
               "period_ns": np.int64(1_000_000), "cycle_ns": {"p50": np.float64(1.5)}})
    run = load_run(tmp_path / "run")
    assert run.complete
    np.testing.assert_array_equal(run.telemetry, tel)
    np.testing.assert_array_equal(run.dynamics, dyn)
    assert run.meta["trajectory"] == "paper" and run.meta["phases"] == {"track": [10, 20]}
    assert run.meta["period_ns"] == 1_000_000 and run.meta["cycle_ns"] == {"p50": 1.5}
    assert run.meta["log"]["rows"] == {"telemetry": 1000, "dynamics": 40}
    assert run.meta["log"]["records_layout_version"] == LAYOUT_VERSION
    assert config_to_toml(run.config) == config_to_toml(config)
    assert np.load(tmp_path / "run" / "telemetry.npy").shape == (1000,)   # the one-liner


def test_strided_rows_and_contiguous_ones_are_logged_alike(tmp_path, config):
    tel = telemetry_rows(300)
    log = RunLog(tmp_path / "run", config, chunk_rows=64)
    log.telemetry(tel[:100])            # contiguous: copied as bytes
    log.telemetry(tel[100::2])          # strided: numpy's copy
    log.close({})
    np.testing.assert_array_equal(load_run(tmp_path / "run").telemetry,
                                  np.concatenate([tel[:100], tel[100::2]]))


def test_the_config_written_is_the_one_used(tmp_path):
    config = load_config(overrides=["control.lambda_rad_s=45", "platform.mass_kg=90"])
    RunLog(tmp_path / "run", config).close({})
    run = load_run(tmp_path / "run")
    assert run.config.control.lambda_rad_s == 45 and run.config.platform.mass_kg == 90
    assert config_to_toml(run.config) == config_to_toml(config)


def test_rows_are_copied(tmp_path, config):
    rows = telemetry_rows(10)
    log = RunLog(tmp_path / "run", config, chunk_rows=4)
    log.telemetry(rows)
    rows["feedback"]["tick"] = 99           # the caller reuses its array
    log.close({})
    np.testing.assert_array_equal(load_run(tmp_path / "run").telemetry["feedback"]["tick"],
                                  np.arange(10))


def test_a_killed_run_loads_up_to_its_last_flush(tmp_path, repo_root):
    """The process dies by SIGKILL after 250 rows in chunks of 100: no close, no run.json's
    end; the log holds the 200 rows flushed, the config, and says it is not complete."""
    folder = tmp_path / "run"
    script = textwrap.dedent(f"""
        import os, signal
        import numpy as np
        from pc_host.runlog import RunLog
        from shared.config import load_config
        from tests.pc_host.runlog.test_runlog import telemetry_rows, dynamics_rows
        log = RunLog({str(folder)!r}, load_config(), chunk_rows=100)
        log.telemetry(telemetry_rows(250))
        log.dynamics(dynamics_rows(130))
        os.kill(os.getpid(), signal.SIGKILL)
    """)
    done = subprocess.run([sys.executable, "-c", script], timeout=120, capture_output=True,
                          cwd=repo_root, env={**os.environ, "PYTHONPATH": str(repo_root)})
    assert done.returncode == -9, done.stderr.decode()
    run = load_run(folder)
    assert not run.complete and run.meta["log"]["end"] is None
    np.testing.assert_array_equal(run.telemetry, telemetry_rows(200))
    np.testing.assert_array_equal(run.dynamics, dynamics_rows(100))


def test_flush_makes_the_rows_so_far_loadable(tmp_path, config):
    log = RunLog(tmp_path / "run", config, chunk_rows=1000)
    log.telemetry(telemetry_rows(7))
    assert np.load(tmp_path / "run" / "telemetry.npy").shape == (0,)    # still buffered
    log.flush()
    np.testing.assert_array_equal(np.load(tmp_path / "run" / "telemetry.npy"),
                                  telemetry_rows(7))
    log.close({})


def test_a_non_empty_folder_is_refused(tmp_path, config):
    folder = tmp_path / "run"
    folder.mkdir()
    (folder / "telemetry.npy").write_bytes(b"an older run")
    with pytest.raises(RunFolderExists, match=r"run folder .*run: found 1 entries "
                       r"\(telemetry.npy\), expected a new or empty folder"):
        RunLog(folder, config)
    assert (folder / "telemetry.npy").read_bytes() == b"an older run"
    with pytest.raises(FileExistsError, match="found a file"):
        RunLog(folder / "telemetry.npy", config)


def test_an_empty_folder_and_missing_parents_are_fine(tmp_path, config):
    (tmp_path / "empty").mkdir()
    RunLog(tmp_path / "empty", config).close({})
    RunLog(tmp_path / "a" / "b" / "run", config).close({})
    assert load_run(tmp_path / "a" / "b" / "run").complete


def test_rows_of_another_dtype_are_a_type_error(tmp_path, config):
    log = RunLog(tmp_path / "run", config)
    with pytest.raises(TypeError, match="RunLog.telemetry: found .* expected .* TELEMETRY"):
        log.telemetry(dynamics_rows(2))
    with pytest.raises(TypeError, match="RunLog.dynamics"):
        log.dynamics(np.zeros((2, 2), DYNAMICS))
    log.close({})


def test_meta_must_be_json_safe_and_leave_log_alone(tmp_path, config):
    log = RunLog(tmp_path / "run", config)
    log.telemetry(telemetry_rows(3))
    with pytest.raises(ValueError, match="'log' key"):
        log.close({"log": 1})
    with pytest.raises(TypeError, match=r"meta.timing.what: found a object"):
        log.close({"timing": {"what": object()}})
    log.close({"x": float("nan"), "path": tmp_path})      # a second try with good meta
    meta = json.loads((tmp_path / "run" / "run.json").read_text())
    assert meta["x"] is None and meta["path"] == str(tmp_path)
    assert load_run(tmp_path / "run").telemetry.shape == (3,)
    with pytest.raises(RuntimeError, match="already closed"):
        log.close({})


def test_large_files_are_memory_mapped(tmp_path, config, monkeypatch):
    log = RunLog(tmp_path / "run", config)
    log.telemetry(telemetry_rows(5))
    log.close({})
    assert not isinstance(load_run(tmp_path / "run").telemetry, np.memmap)
    monkeypatch.setattr(runlog._load, "MMAP_BYTES", 0)
    run = load_run(tmp_path / "run")
    assert isinstance(run.telemetry, np.memmap) and not run.telemetry.flags.writeable
    np.testing.assert_array_equal(run.telemetry, telemetry_rows(5))


def test_load_names_what_is_missing(tmp_path, config):
    with pytest.raises(RunFolderError, match="no such folder"):
        load_run(tmp_path / "nothing")
    RunLog(tmp_path / "run", config).close({})
    (tmp_path / "run" / "dynamics.npy").unlink()
    with pytest.raises(RunFolderError, match="dynamics.npy: found no such file"):
        load_run(tmp_path / "run")
    np.save(tmp_path / "run" / "dynamics.npy", np.zeros(3))
    with pytest.raises(RunFolderError, match="dynamics.npy: found rows of another layout"):
        load_run(tmp_path / "run")


def test_the_header_has_room_for_any_count():
    descr = repr(np.lib.format.dtype_to_descr(TELEMETRY))
    size = len(_header(descr, 0))
    assert size % 64 == 0
    assert len(_header(descr, 10**19, size)) == size


def test_flat_columns_name_legs_axes_and_matrix_entries():
    tel, dyn = telemetry_rows(4), dynamics_rows(4)
    cols = flat_columns(tel)
    assert len(cols) == 81     # feedback 34, status 9, setpoint 19, u_request, truth 19
    np.testing.assert_array_equal(cols["feedback.tick"], np.arange(4))
    np.testing.assert_array_equal(cols["feedback.l_m.3"], tel["feedback"]["l_m"][:, 2])
    np.testing.assert_array_equal(cols["true_pose_m_rad.gamma"], -np.arange(4))
    assert "setpoint.l_dd_d_mps2.6" in cols and "feedback.l_m.0" not in cols
    m = flat_columns(dyn)
    np.testing.assert_array_equal(m["m_kg.1.2"], dyn["m_kg"][:, 0, 1])
    assert all(c.shape == (4,) for c in (*cols.values(), *m.values()))
    scalars = sum(int(np.prod(DYNAMICS[n].shape)) for n in DYNAMICS.names)
    assert len(m) == scalars


@pytest.mark.parametrize("chunk", [1, 3, 64, 999, 1000, 5000])
def test_row_chunks_give_every_row_once_in_order_from_a_map_or_an_array(tmp_path, chunk):
    rows = np.zeros(1000, TELEMETRY)
    rows["feedback"]["tick"] = np.arange(1000)
    np.save(tmp_path / "t.npy", rows)
    mapped = np.load(tmp_path / "t.npy", mmap_mode="r")
    for source in (mapped, rows):
        parts = list(row_chunks(source, chunk))
        assert [a for a, _ in parts] == list(range(0, 1000, chunk))
        assert all(type(p) is np.ndarray for _, p in parts)      # copies, not the map
        np.testing.assert_array_equal(np.concatenate([p for _, p in parts]), rows)
    with pytest.raises(ValueError, match="chunk_rows: found 0, expected at least 1"):
        next(row_chunks(rows, 0))
