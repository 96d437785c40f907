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


# ---------------------------------------------------------------- outputs that are not files
# The rename replaces whatever has the name: only a regular file may be replaced (as root,
# -o /dev/null once turned /dev/null into a file for every process of the machine).

def _device(tmp_path, name: str, minor: int):
    """A character device made here with Linux's numbers for mem devices (1, 3: null;
    1, 7: full), or a skip saying why not."""
    import stat

    path = tmp_path / name
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, minor))
    except (PermissionError, AttributeError) as exc:
        pytest.skip(f"cannot make a character device here ({exc}): needs root on Linux")
    return path


def test_a_device_is_written_as_it_is_never_replaced_by_a_file(tmp_path):
    import stat

    null = _device(tmp_path, "null", 3)
    write_text_atomically(null, "gone\n")
    assert stat.S_ISCHR(null.stat().st_mode) and os.listdir(tmp_path) == ["null"]


def test_a_full_device_names_the_file_asked_for(tmp_path):
    import errno
    import stat

    full = _device(tmp_path, "full", 7)
    with pytest.raises(OSError) as exc:
        with replaced_atomically(full) as f:
            f.write("x" * 100_000)
    assert exc.value.errno == errno.ENOSPC and exc.value.filename == str(full)
    assert stat.S_ISCHR(full.stat().st_mode)


def test_a_fifo_is_written_as_it_is(tmp_path):
    import stat
    import threading

    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    # The reader opens non-blocking, so that a writer that never comes cannot hang it.
    fd = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)

    def read():
        with os.fdopen(fd, "rb") as f:
            for _ in range(500):            # bounded: 5 s at most
                chunk = f.read()
                if chunk:
                    got.append(chunk)
                if b"end\n" in b"".join(got):
                    return
                threading.Event().wait(0.01)

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    write_text_atomically(fifo, "a line\nend\n")
    reader.join(timeout=10)
    assert b"".join(got) == b"a line\nend\n"
    assert stat.S_ISFIFO(fifo.stat().st_mode) and os.listdir(tmp_path) == ["fifo"]


def test_a_directory_or_a_socket_is_refused_before_anything_is_written(tmp_path):
    import socket

    with pytest.raises(IsADirectoryError) as exc:
        write_text_atomically(tmp_path, "x")
    assert exc.value.filename == str(tmp_path) and "a directory" in exc.value.strerror
    path = tmp_path / "sock"
    with socket.socket(socket.AF_UNIX) as s:
        s.bind(str(path))
        with pytest.raises(OSError, match="a socket") as exc:
            write_text_atomically(path, "x")
    assert exc.value.filename == str(path) and os.listdir(tmp_path) == ["sock"]


def test_dash_is_standard_output_and_a_link_keeps_being_a_link(tmp_path, capsys):
    write_text_atomically("-", "to stdout\n")
    assert capsys.readouterr().out == "to stdout\n"
    real, link = tmp_path / "real.csv", tmp_path / "link.csv"
    real.write_text("old")
    link.symlink_to(real)
    write_text_atomically(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_spm_names_a_full_disk_and_calls_it_no_bad_input(tmp_path, capsys):
    """A full disk is the machine's failure: exit 1 with the file named, not 2 (bad input)."""
    from pc_host.cli import main

    full = _device(tmp_path, "full", 7)
    assert main(["ik", "ptp:x=1mm,T=1", "-o", str(full)]) == 1
    assert f"spm ik: {full}: No space left on device" in capsys.readouterr().err
