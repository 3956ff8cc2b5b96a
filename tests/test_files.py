"""Atomic files and output folders: a reader sees the old file or the new one, never a part; a
folder says whether it is complete; a rerun replaces only what fuzzysmc wrote."""

from __future__ import annotations

import errno
import hashlib
import json
import os
import signal

import pytest

from fuzzysmc import files
from fuzzysmc.errors import OutputError
from fuzzysmc.files import (
    COMPLETE_MARKER,
    INCOMPLETE_MARKER,
    AtomicFile,
    OutputFolder,
    atomic_write,
    check_output_folder,
    commit_together,
    write_text,
)


def _temps(folder):
    return sorted(p.name for p in folder.rglob(f"*{files.TEMP_SUFFIX}"))


# --- single files --------------------------------------------------------------------------
def test_atomic_write_creates_and_replaces(tmp_path):
    target = tmp_path / "a.txt"
    with atomic_write(target) as fh:
        fh.write("one")
        assert not target.exists()          # nothing visible until the block completes
        assert len(_temps(tmp_path)) == 1
    assert target.read_text() == "one"
    write_text(target, "two\r\n")
    assert target.read_bytes() == b"two\r\n"    # newlines as given
    assert _temps(tmp_path) == []


def test_exception_leaves_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError, match="boom"), atomic_write(target) as fh:
        fh.write("half of the new")
        raise RuntimeError("boom")
    assert target.read_text() == "old" and _temps(tmp_path) == []
    with pytest.raises(KeyboardInterrupt), atomic_write(target, "wb") as fh:
        fh.write(b"x")
        raise KeyboardInterrupt
    assert target.read_text() == "old" and _temps(tmp_path) == []


def test_full_disk_is_one_clear_error_and_the_old_file_survives(tmp_path, monkeypatch):
    target = tmp_path / "run.csv"
    target.write_text("old complete file")

    def no_space(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(files.os, "fsync", no_space)
    with pytest.raises(OutputError, match=r"run.csv: cannot write \(No space left"), \
            atomic_write(target) as fh:
        fh.write("new")
    assert target.read_text() == "old complete file" and _temps(tmp_path) == []


def test_new_file_permissions_follow_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        write_text(tmp_path / "p.txt", "x")
    finally:
        os.umask(old)
    assert (tmp_path / "p.txt").stat().st_mode & 0o777 == 0o640


def test_target_that_is_a_folder_or_in_a_missing_folder(tmp_path):
    (tmp_path / "d").mkdir()
    with pytest.raises(OutputError, match="is a folder"):
        write_text(tmp_path / "d", "x")
    with pytest.raises(OutputError, match=r"nope.*cannot write"):
        write_text(tmp_path / "nope" / "x.txt", "x")


def test_commit_together_touches_nothing_when_one_file_fails(tmp_path, monkeypatch):
    a, b = tmp_path / "a.csv", tmp_path / "a.csv.json"
    a.write_text("old a")
    b.write_text("old b")
    fa, fb = AtomicFile(a), AtomicFile(b)
    fa.file.write("new a")
    fb.file.write("new b")
    real = os.fsync
    calls = []

    def second_fails(fd):
        calls.append(fd)
        if len(calls) == 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        real(fd)

    monkeypatch.setattr(files.os, "fsync", second_fails)
    with pytest.raises(OutputError, match="a.csv.json"):
        commit_together([fa, fb])
    assert (a.read_text(), b.read_text()) == ("old a", "old b") and _temps(tmp_path) == []


def test_ctrl_c_during_a_paired_commit_waits_for_both_renames(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "a.csv.json"
    fa, fb = AtomicFile(a), AtomicFile(b)
    fa.file.write("A")
    fb.file.write("B")
    real_commit = AtomicFile.commit

    def commit_and_interrupt(self):
        out = real_commit(self)
        if self is fa:
            os.kill(os.getpid(), signal.SIGINT)   # a real signal between the two renames
        return out

    AtomicFile.commit = commit_and_interrupt  # type: ignore[method-assign]
    try:
        with pytest.raises(KeyboardInterrupt):
            commit_together([fa, fb])
    finally:
        AtomicFile.commit = real_commit  # type: ignore[method-assign]
    assert (a.read_text(), b.read_text()) == ("A", "B")
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


# --- output folders: validation before any work --------------------------------------------
@pytest.mark.parametrize("path,needle", [("", "empty"), ("   ", "empty"),
                                         ("-", "not standard output")])
def test_folder_names_that_are_not_folders(path, needle):
    with pytest.raises(OutputError, match=needle):
        OutputFolder(path, label="--out")


def test_folder_that_is_a_file_or_under_a_file(tmp_path):
    f = tmp_path / "a-file"
    f.write_text("x")
    with pytest.raises(OutputError, match=r"--out '.*a-file': is a file, not a folder"):
        OutputFolder(f, label="--out")
    with pytest.raises(OutputError, match=r"a-file/sub'.*cannot create it"):
        OutputFolder(f / "sub", label="--out")
    assert f.read_text() == "x"


def test_unwritable_folder(tmp_path):
    if os.geteuid() != 0:
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        with pytest.raises(OutputError, match="cannot write there"):
            OutputFolder(ro)
    # Root may write anywhere but not into sysfs / procfs.
    for special in ("/proc", "/sys"):
        if os.path.isdir(special) and not _writable(special):
            with pytest.raises(OutputError, match="cannot (write there|create it)"):
                OutputFolder(special)
            with pytest.raises(OutputError, match="cannot create it"):
                OutputFolder(os.path.join(special, "fuzzysmc-test"))
            break
    else:  # pragma: no cover
        pytest.skip("no unwritable folder available")


def _writable(folder):
    try:
        fd = os.open(os.path.join(folder, ".fuzzysmc-probe"), os.O_CREAT | os.O_WRONLY, 0o600)
    except OSError:
        return False
    os.close(fd)
    os.unlink(os.path.join(folder, ".fuzzysmc-probe"))
    return True


def test_not_enough_free_space_names_both_numbers(tmp_path):
    with pytest.raises(OutputError, match=r"MiB free, about \d+ MiB needed"):
        OutputFolder(tmp_path, min_free_bytes=2**62)


def test_validation_writes_nothing(tmp_path):
    (tmp_path / COMPLETE_MARKER).write_text("{}")
    OutputFolder(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == [COMPLETE_MARKER]


# --- output folders: markers, integrity, reruns --------------------------------------------
def test_complete_folder_lists_sizes_and_hashes(tmp_path):
    out = OutputFolder(tmp_path / "o", command="fuzzysmc test")
    with out:
        out.write_text("a.txt", "alpha")
        out.write_bytes("sub/b.bin", b"\0\1\2")
        assert (tmp_path / "o" / INCOMPLETE_MARKER).exists()
        assert not (tmp_path / "o" / COMPLETE_MARKER).exists()
    marker = json.loads((tmp_path / "o" / COMPLETE_MARKER).read_text())
    assert marker["command"] == "fuzzysmc test" and marker["complete"] is True
    assert [e["path"] for e in marker["files"]] == ["a.txt", "sub/b.bin"]
    assert marker["files"][0] == {"path": "a.txt", "bytes": 5,
                                  "sha256": hashlib.sha256(b"alpha").hexdigest()}
    assert not (tmp_path / "o" / INCOMPLETE_MARKER).exists()
    check = check_output_folder(tmp_path / "o")
    assert check.complete and check.files == ("a.txt", "sub/b.bin")


def test_check_finds_tampered_truncated_and_missing_files(tmp_path):
    with OutputFolder(tmp_path) as out:
        for name in ("a.txt", "b.txt", "c.txt"):
            out.write_text(name, "0123456789")
    (tmp_path / "a.txt").write_text("0123456780")       # same size, other bytes
    (tmp_path / "b.txt").write_text("01234")
    (tmp_path / "c.txt").unlink()
    check = check_output_folder(tmp_path)
    assert not check.complete and check.state == "complete"
    text = " | ".join(check.problems)
    assert "a.txt: content differs" in text and "b.txt: 5 bytes" in text
    assert "c.txt: missing" in text
    assert not check_output_folder(tmp_path / "nope").complete


def test_interrupted_folder_is_recognised_and_a_rerun_completes_it(tmp_path):
    (tmp_path / "notes.txt").write_text("the user's own file")
    with pytest.raises(KeyboardInterrupt), OutputFolder(tmp_path, command="first") as out:
        out.write_text("a.txt", "a")
        paths = out.files(["runs/old-only.csv", "runs/x.csv"])
        paths[0].write_text("written by the first run only")
        # A temporary file left by a killed process:
        (tmp_path / "runs" / f".x.csv.1234abcd{files.TEMP_SUFFIX}").write_text("partial")
        raise KeyboardInterrupt
    assert check_output_folder(tmp_path).state == "incomplete"
    assert not check_output_folder(tmp_path).complete
    with OutputFolder(tmp_path, command="second") as out:
        assert not (tmp_path / "runs" / "old-only.csv").exists()   # fuzzysmc's: removed
        assert _temps(tmp_path) == []
        out.write_text("a.txt", "A")
    check = check_output_folder(tmp_path)
    assert check.complete and check.command == "second" and check.files == ("a.txt",)
    assert (tmp_path / "notes.txt").read_text() == "the user's own file"
    assert not (tmp_path / "runs").exists()                         # emptied folder removed


def test_rerun_removes_the_old_marker_first_and_stale_files(tmp_path):
    with OutputFolder(tmp_path) as out:
        out.write_text("keep.txt", "1")
        out.write_text("stale.txt", "2")
    user = tmp_path / "mine.csv"
    user.write_text("user data")
    out = OutputFolder(tmp_path).begin()
    assert not (tmp_path / COMPLETE_MARKER).exists()
    assert not (tmp_path / "stale.txt").exists() and not (tmp_path / "keep.txt").exists()
    out.write_text("keep.txt", "1")
    out.finish()
    assert check_output_folder(tmp_path).files == ("keep.txt",)
    assert user.read_text() == "user data"


def test_an_edited_marker_cannot_delete_outside_the_folder(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("precious")
    inner = tmp_path / "out"
    with OutputFolder(inner) as out:
        out.write_text("a.txt", "a")
    marker = json.loads((inner / COMPLETE_MARKER).read_text())
    marker["files"] += [{"path": "../outside.txt"}, {"path": str(outside)},
                        {"path": "sub/../../outside.txt"}, {"path": 5}]
    (inner / COMPLETE_MARKER).write_text(json.dumps(marker))
    assert "bad entry" in " ".join(check_output_folder(inner).problems)
    with OutputFolder(inner):
        pass
    assert outside.read_text() == "precious"
    with pytest.raises(OutputError, match="not a file name inside"):
        OutputFolder(inner).file("../x")


# --- a real full disk (a 2 MiB tmpfs; needs root and mount, else skipped) -------------------
@pytest.fixture
def small_disk(tmp_path):
    import shutil
    import subprocess

    mount = tmp_path / "small"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None or subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(mount)],
            capture_output=True).returncode != 0:
        pytest.skip("cannot mount a small tmpfs here")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def _fill(folder, leave):
    import shutil

    free = shutil.disk_usage(folder).free
    (folder / "filler").write_bytes(b"x" * max(free - leave, 0))


def test_a_real_full_disk_keeps_the_old_files(small_disk):
    import fuzzysmc as fs

    p = fs.QuadrotorParams()
    sc = fs.Scenario.paper().replace(duration=0.3)
    old = fs.simulate(p, fs.ISMC(p), sc)
    old.save(small_disk / "run.csv")
    write_text(small_disk / "notes.md", "old notes")
    _fill(small_disk, 300 * 1024)
    longer = fs.simulate(p, fs.ISMC(p), sc.replace(duration=0.6))   # ~460 kB of CSV
    with pytest.raises(OutputError, match=r"run.csv: cannot write \(No space left"):
        longer.save(small_disk / "run.csv")
    with pytest.raises(OutputError, match="notes.md: cannot write"):
        write_text(small_disk / "notes.md", "y" * 400_000)
    assert fs.Result.load(small_disk / "run.csv").identical(old)
    assert (small_disk / "notes.md").read_text() == "old notes"
    assert _temps(small_disk) == []
    with pytest.raises(OutputError, match=r"MiB free, about \d+ MiB needed"):
        OutputFolder(small_disk / "out")
