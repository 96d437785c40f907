"""shared.files: a file appears whole or not at all, with a plain open()'s mode."""

from __future__ import annotations

import os

import pytest

from shared.files import replaced_atomically, write_text_atomically


def test_a_failed_write_leaves_the_old_file_and_no_temporary(tmp_path):
    path = tmp_path / "report.json"
    path.write_text("old")
    with pytest.raises(RuntimeError, match="midway"):
        with replaced_atomically(path) as f:
            f.write("new, half")
            raise RuntimeError("midway")
    assert path.read_text() == "old"
    assert os.listdir(tmp_path) == ["report.json"]


def test_the_file_gets_a_plain_opens_mode_and_keeps_an_old_files(tmp_path):
    umask = os.umask(0o027)
    try:
        new = tmp_path / "new.toml"
        write_text_atomically(new, "a = 1\n")
        assert new.stat().st_mode & 0o7777 == 0o640        # 0666 less the umask
        old = tmp_path / "old.toml"
        old.write_text("")
        old.chmod(0o600)
        write_text_atomically(old, "b = 2\n")
        assert old.stat().st_mode & 0o7777 == 0o600 and old.read_text() == "b = 2\n"
    finally:
        os.umask(umask)


def test_an_error_names_the_file_asked_for(tmp_path):
    path = tmp_path / "no-such-dir" / "run.json"
    with pytest.raises(FileNotFoundError) as exc:
        write_text_atomically(path, "{}")
    assert exc.value.filename == str(path)


def test_the_umask_is_read_as_the_process_has_it():
    from shared.files import _umask

    old = os.umask(0o037)
    try:
        assert _umask() == 0o037
        assert os.umask(0o037) == 0o037       # and left as it was
    finally:
        os.umask(old)
