"""The model and work tuples: the compiled views of a work buffer are the numpy ones, they
tile the buffer, and the builders refuse a bad shape."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from shared.dynamics._params import N_PARAMS
from shared.dynamics._tuples import (
    DYN_NARROW_ROWS,
    DYN_WORK_SIZE,
    dyn_model,
    dyn_work_buffer,
    dyn_work_from,
    dyn_work_of,
)
from shared.kinematics import (
    KIN_WORK_SIZE,
    KinWork,
    buffer_layout,
    kin_work_buffer,
    kin_work_of,
    leg_geometry,
)
from shared.kinematics._tuples import kin_work_from


@njit
def _kin_fields(buf):
    wk = kin_work_from(buf)
    return (wk.rot.copy(), wk.r.copy(), wk.n.copy(), wk.l.copy(), wk.e.copy(), wk.edot.copy(),
            wk.jac.copy(), wk.jdot.copy(), wk.inv.copy(), wk.scratch.copy())


@njit
def _dyn_fields(buf):
    wk = dyn_work_from(buf, DYN_NARROW_ROWS)
    return (wk.kin.l.copy(), wk.a2.copy(), wk.w.copy(), wk.tan2.copy(), wk.jt.copy(),
            wk.jinv.copy(), wk.scratch.copy(), wk.mt.copy(), wk.xi.copy(), wk.xid.copy(),
            wk.wr.copy(), wk.ld.copy(), wk.ldd.copy(), wk.zero.copy(), wk.tmp.copy())


def _numbered(buf):
    buf[:] = np.arange(buf.size)
    return buf


def _tiles(views, size):
    """Every element of the buffer is in exactly one view, and every view is C-contiguous."""
    assert all(v.flags.c_contiguous for v in views)
    used = np.concatenate([v.ravel() for v in views])
    return sorted(used.tolist()) == list(range(size))


def test_compiled_kin_views_are_the_numpy_views_and_tile_the_buffer():
    buf = _numbered(kin_work_buffer())
    assert buf.shape == (KIN_WORK_SIZE,)
    ours, theirs = kin_work_of(buf), _kin_fields(buf)
    for name, a, b in zip(KinWork._fields, ours, theirs, strict=True):
        assert np.array_equal(a, b), name
    assert _tiles(ours, KIN_WORK_SIZE)


def test_compiled_dyn_views_are_the_numpy_views_and_tile_the_buffer():
    buf = _numbered(dyn_work_buffer())
    assert buf.shape == (DYN_WORK_SIZE,)
    ours = dyn_work_of(buf)
    theirs = _dyn_fields(buf)
    assert np.array_equal(ours.kin.l, theirs[0])
    for name, a, b in zip(ours._fields[1:], ours[1:], theirs[1:], strict=True):
        assert np.array_equal(a, b), name
    assert _tiles((*ours.kin, *ours[1:]), DYN_WORK_SIZE)


def test_buffer_layout_stacks_row_blocks_in_a_narrow_and_a_wide_part():
    assert buffer_layout(((3, 3), (6,), (6, 3), (6, 6), (3,))) == (
        (0, 1, 0, 1, 0), (0, 0, 3, 1, 9), 10, 7)
    assert buffer_layout(((6, 3), (6,)), 4, 2) == ((0, 1), (4, 2), 10, 3)
    with pytest.raises(ValueError, match=r"work field shape \(2, 7\)"):
        buffer_layout(((2, 7),))


def test_leg_geometry_is_read_only_and_checks_shapes():
    geo = leg_geometry(np.zeros((6, 3)), np.ones((6, 3)), 0.5, 0.4, 0.7)
    assert not geo.base_m.flags.writeable and geo.z0_m == 0.5
    with pytest.raises(ValueError, match=r"platform_m: found shape \(5, 3\)"):
        leg_geometry(np.zeros((6, 3)), np.ones((5, 3)), 0.5, 0.4, 0.7)


def test_dyn_model_is_read_only_and_names_the_array_of_a_wrong_shape():
    geo = leg_geometry(np.zeros((6, 3)), np.ones((6, 3)), 0.5, 0.4, 0.7)
    model = dyn_model(geo, np.zeros((6, 3, 3)), np.zeros(N_PARAMS))
    assert not model.frames.flags.writeable and not model.prm.flags.writeable
    with pytest.raises(ValueError, match=r"dynamics model frames: found shape \(6, 3\), "
                                         r"expected \(6, 3, 3\)"):
        dyn_model(geo, np.zeros((6, 3)), np.zeros(N_PARAMS))
    with pytest.raises(ValueError, match=r"dynamics model prm: found shape"):
        dyn_model(geo, np.zeros((6, 3, 3)), np.zeros(N_PARAMS + 1))
