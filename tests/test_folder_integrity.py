"""Issue 27: campaign and tuning folders are verified like result files (a manifest of SHA-256
and row counts, checked by run, resume, replay and report; --repair drops what does not verify
and flies it again), folders are locked, nothing waits forever, stored descriptions continue
their folder as their header says, and two factors on one field are refused.

The abuses are generated: every way of damaging a folder (``FOLDER_ABUSES``) against every
command that reads one (``READERS``). ``python tests/test_folder_integrity.py`` prints the
count of each class."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import threading
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

import fuzzysmc as fs
from fuzzysmc.campaign import Campaign, Factor, run_campaign
from fuzzysmc.campaign.store import DESCRIPTION, FLIGHTS, PARTS, CampaignStore, read_flights
from fuzzysmc.cli import main
from fuzzysmc.files import MANIFEST

SCENARIO = {"preset": "empty", "duration": 1.0, "references": {"z": 1.0}}


def campaign(**changes):
    base = dict(controllers=["ISMC-sat", "SMC"], cases=4, seed=5, chunk=2, scenario=SCENARIO,
                name="integrity",
                factors=[Factor("vehicle.m", scale=True, low=0.9, high=1.1, name="mass")])
    base.update(changes)
    return Campaign(**base)


def same_tables(a, b):
    assert a.column_names == b.column_names
    for name in a.column_names:
        for u, v in zip(a.column(name).to_pylist(), b.column(name).to_pylist(), strict=True):
            assert u == v or (u != u and v != v), name


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    """A complete folder, a stopped one (chunks 0 and 2 of 4 flown) and the expected rows."""
    root = tmp_path_factory.mktemp("integrity")
    c = campaign()
    full = root / "full"
    run_campaign(c, full, workers=1, progress=False)
    partial = root / "partial"
    store = CampaignStore.open(partial, c)
    from fuzzysmc.campaign.runner import _factor_types, _to_table, chunk_values, fly_chunk
    from fuzzysmc.campaign.sampling import design
    from fuzzysmc.campaign.store import schema

    plan = design(c)
    sch = schema(c, _factor_types(plan))
    for chunk in (0, 2):
        flights = store.chunk_flights(chunk)
        store.write_part(chunk, _to_table(fly_chunk(c, flights.start,
                                                    chunk_values(c, plan, flights)), sch))
    store.close()
    other = root / "other"
    run_campaign(campaign(seed=6), other, workers=1, progress=False)
    return {"campaign": c, "full": full, "partial": partial, "other": other,
            "rows": read_flights(full)}


def _part(folder, k):
    return folder / PARTS / f"part-{k:06d}.parquet"


def _edit_description(folder, flown):
    p = folder / DESCRIPTION
    p.write_text(p.read_text().replace("duration = 1.0", "duration = 1.6", 1))
    return DESCRIPTION


def _foreign_part(folder, flown):
    other = campaign(seed=6)
    from fuzzysmc.campaign.runner import _factor_types, _to_table, chunk_values, fly_chunk
    from fuzzysmc.campaign.sampling import design
    from fuzzysmc.campaign.store import schema

    plan = design(other)
    cols = fly_chunk(other, 2, chunk_values(other, plan, range(2, 4)))
    pq.write_table(_to_table(cols, schema(other, _factor_types(plan))), _part(folder, 1))
    return "part-000001.parquet"


def _dropped_manifest(folder, flown):
    (folder / MANIFEST).unlink()
    return MANIFEST


def _duplicated_part(folder, flown):
    shutil.copy(_part(folder, 0), _part(folder, 1))
    return "part-000001.parquet"


def _copy_beside(folder, flown):
    shutil.copy(_part(folder, 0), folder / PARTS / "part-000000 (copy).parquet")
    return "part-000000 (copy).parquet"


def _misplaced_part(folder, flown):
    os.replace(_part(folder, 2), _part(folder, 1))
    return "part-000001.parquet"


def _tampered_rows(folder, flown):
    t = pq.read_table(_part(folder, 0))
    t = t.set_column(t.column_names.index("z_iae"), "z_iae",
                     pa.array([1.0] * t.num_rows, pa.float64()))
    pq.write_table(t, _part(folder, 0))
    return "part-000000.parquet"


def _truncated_part(folder, flown):
    p = _part(folder, 2)
    p.write_bytes(p.read_bytes()[:40])
    return "part-000002.parquet"


def _empty_part(folder, flown):
    _part(folder, 2).write_bytes(b"")
    return "part-000002.parquet"


def _garbage_part(folder, flown):
    _part(folder, 0).write_bytes(b"PAR1" + b"\x07" * 500 + b"PAR1")
    return "part-000000.parquet"


def _out_of_range_part(folder, flown):
    shutil.copy(_part(folder, 0), _part(folder, 9))
    return "part-000009.parquet"


def _edited_flights(folder, flown):
    t = pq.read_table(folder / FLIGHTS)
    pq.write_table(t.slice(0, 5), folder / FLIGHTS)
    return FLIGHTS


def _foreign_flights(folder, flown):
    shutil.copy(flown["other"] / FLIGHTS, folder / FLIGHTS)
    return FLIGHTS


def _garbage_flights(folder, flown):
    (folder / FLIGHTS).write_bytes(b"not parquet at all")
    return FLIGHTS


#: Ways of damaging a folder: (function, the folder it applies to).
FOLDER_ABUSES = {
    "edited description (stopped)": (_edit_description, "partial"),
    "edited description (complete)": (_edit_description, "full"),
    "manifest removed": (_dropped_manifest, "partial"),
    "part of another campaign": (_foreign_part, "partial"),
    "duplicated part": (_duplicated_part, "partial"),
    "copy beside a part": (_copy_beside, "partial"),
    "part in the wrong slot": (_misplaced_part, "partial"),
    "tampered rows": (_tampered_rows, "partial"),
    "truncated part": (_truncated_part, "partial"),
    "empty part": (_empty_part, "partial"),
    "garbage part": (_garbage_part, "partial"),
    "part beyond the last chunk": (_out_of_range_part, "partial"),
    "flights.parquet cut": (_edited_flights, "full"),
    "flights.parquet of another campaign": (_foreign_flights, "full"),
    "flights.parquet garbage": (_garbage_flights, "full"),
}
READERS = ("run", "report", "replay")


def _damaged(tmp_path, flown, abuse):
    damage, which = FOLDER_ABUSES[abuse]
    folder = tmp_path / which
    shutil.copytree(flown[which], folder)
    (folder / "fuzzysmc.lock").unlink(missing_ok=True)
    return folder, damage(folder, flown)


def _toml(tmp_path, c):
    path = tmp_path / "c.toml"
    path.write_text(c.to_toml())
    return path


@pytest.mark.parametrize("reader", READERS)
@pytest.mark.parametrize("abuse", sorted(FOLDER_ABUSES))
def test_a_folder_that_does_not_verify_is_refused_naming_the_file(tmp_path, capsys, flown,
                                                                  abuse, reader):
    folder, name = _damaged(tmp_path, flown, abuse)
    before = {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()}
    argv = {"run": ["campaign", "run", str(_toml(tmp_path, flown["campaign"])), "--out",
                    str(folder), "--workers", "1", "--no-progress"],
            "report": ["campaign", "report", str(folder)],
            "replay": ["campaign", "replay", str(folder), "1", "--out",
                       str(tmp_path / "r.csv")]}[reader]
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(err) == 1 and name in err[0] and "Traceback" not in err[0], err
    assert "--repair" in err[0]
    after = {p: p.stat().st_mtime_ns for p in folder.rglob("*") if p.is_file()
             and p.name != "fuzzysmc.lock"}
    assert after == {p: t for p, t in before.items() if p in after} and set(after) <= set(before)
    assert not (tmp_path / "r.csv").exists()


@pytest.mark.parametrize("abuse", sorted(FOLDER_ABUSES))
def test_repair_drops_what_does_not_verify_and_flies_it_again(tmp_path, capsys, flown, abuse):
    folder, name = _damaged(tmp_path, flown, abuse)
    toml = _toml(tmp_path, flown["campaign"])
    assert main(["campaign", "run", str(toml), "--out", str(folder), "--workers", "1",
                 "--no-progress", "--repair"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err and all("repaired: dropped" in e for e in err) and name in err[0], err
    same_tables(read_flights(folder), flown["rows"])  # nothing lost, nothing twice (verified)
    # Repaired, the folder verifies: the same command again flies nothing, silently.
    capsys.readouterr()
    assert main(["campaign", "run", str(toml), "--out", str(folder), "--no-progress"]) == 0
    assert "0 flown now" in capsys.readouterr().out


def test_a_dropped_part_flies_again_as_after_a_kill(tmp_path, flown):
    # A part the manifest lists but that is absent is what a run killed between the manifest
    # and the rename leaves: it flies again, and the rows equal an uninterrupted run's.
    folder = tmp_path / "p"
    shutil.copytree(flown["partial"], folder)
    _part(folder, 2).unlink()
    r = run_campaign(flown["campaign"], folder, workers=1, progress=False)
    assert r.flown == 8 - 2 and not r.repaired
    same_tables(read_flights(folder), flown["rows"])


def test_repair_never_turns_another_campaigns_folder_into_this_one(tmp_path, flown):
    folder = tmp_path / "o"
    shutil.copytree(flown["other"], folder)
    (folder / MANIFEST).unlink()
    with pytest.raises(fs.ConfigError, match="holds another campaign"):
        run_campaign(flown["campaign"], folder, progress=False, repair=True)
    assert (folder / FLIGHTS).is_file()


# --- the resume commands printed in the stored descriptions --------------------------------
def test_the_stored_campaign_toml_continues_its_folder_as_its_header_says(tmp_path, capsys,
                                                                          flown):
    folder = tmp_path / "p"
    shutil.copytree(flown["partial"], folder)
    stored = folder / DESCRIPTION
    assert "fuzzysmc campaign run campaign.toml --out DIR" in stored.read_text()
    copy = tmp_path / "campaign.toml"
    shutil.copy(stored, copy)
    assert main(["campaign", "run", str(copy), "--out", str(folder), "--no-progress"]) == 0
    assert "4 flown now" in capsys.readouterr().out
    same_tables(read_flights(folder), flown["rows"])
    # Edited, its identity no longer matches: refused, naming the file and the table.
    copy.write_text(copy.read_text().replace("duration = 1.0", "duration = 1.5", 1))
    assert main(["campaign", "run", str(copy), "--out", str(tmp_path / "n")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "fuzzysmc.identity" in err[0] and "campaign.toml" in err[0]


# --- locks ---------------------------------------------------------------------------------
def test_a_second_run_on_a_held_folder_says_it_is_in_use(tmp_path, capsys):
    c = campaign()
    folder = tmp_path / "held"
    store = CampaignStore.open(folder, c)
    try:
        assert main(["campaign", "run", str(_toml(tmp_path, c)), "--out", str(folder),
                     "--no-progress"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and "in use by another fuzzysmc run" in err[0], err
    finally:
        store.close()
    assert main(["campaign", "run", str(_toml(tmp_path, c)), "--out", str(folder),
                 "--workers", "1", "--no-progress"]) == 0


def test_a_killed_run_leaves_no_stuck_lock(tmp_path):
    c = campaign()
    folder = tmp_path / "k"
    folder.mkdir()
    code = ("import sys, time; from fuzzysmc.files import FolderLock; "
            f"FolderLock({str(folder)!r}, 'x', 'test'); print('held', flush=True); "
            "time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "held"
        with pytest.raises(fs.FuzzysmcError, match=r"in use .*pid"):
            run_campaign(c, folder, workers=1, progress=False)
    finally:
        proc.kill()
        proc.wait()
    assert run_campaign(c, folder, workers=1, progress=False).flown == 8


# --- nothing waits forever -----------------------------------------------------------------
def _fifo(tmp_path, name):
    path = tmp_path / name
    os.mkfifo(path)
    return path


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
@pytest.mark.parametrize("argv,needle", [
    (["campaign", "run", "{fifo}", "--out", "{tmp}/o"], "FIFO"),
    (["tune", "run", "{fifo}", "--out", "{tmp}/o"], "FIFO"),
    (["simulate", "{fifo}"], "FIFO"),
    (["campaign", "run", "/dev/zero", "--out", "{tmp}/o"], "character device"),
    (["tune", "run", "/dev/zero", "--out", "{tmp}/o"], "character device"),
])
def test_non_regular_input_files_are_refused_at_once(tmp_path, capsys, argv, needle):
    fifo = _fifo(tmp_path, "in.toml")
    argv = [a.format(fifo=fifo, tmp=tmp_path) for a in argv]
    t0 = time.monotonic()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and "out of memory" not in err[0], err
    assert time.monotonic() - t0 < 30


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no FIFOs here")
def test_a_fifo_as_a_trajectory_table_is_refused(tmp_path):
    from fuzzysmc.trajectories.table import read_trajectory_csv

    with pytest.raises(fs.FileFormatError, match="FIFO"):
        read_trajectory_csv(_fifo(tmp_path, "traj.csv"))


def _server(reply: bytes | None):
    """A TCP server on localhost that sends ``reply`` to every connection (None: says
    nothing and keeps the connection open)."""
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    s.listen(8)
    held = []

    def serve():
        while True:
            try:
                c, _ = s.accept()
            except OSError:
                return
            held.append(c)
            if reply is not None:
                try:
                    c.sendall(reply)
                except OSError:
                    pass

    threading.Thread(target=serve, daemon=True).start()
    return s, f"tcp://127.0.0.1:{s.getsockname()[1]}"


@pytest.mark.parametrize("what,reply,needle", [
    ("silent server", None, "no answer as a Dask scheduler within 2 s"),
    ("HTTP server", b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n" * 50,
     "does not answer as a Dask scheduler"),
])
def test_a_scheduler_that_is_not_one_gives_one_line_within_the_timeout(tmp_path, capsys, what,
                                                                       reply, needle):
    pytest.importorskip("distributed")
    sock, address = _server(reply)
    try:
        t0 = time.monotonic()
        assert main(["campaign", "run", str(_toml(tmp_path, campaign())), "--out",
                     str(tmp_path / "o"), "--scheduler", address, "--scheduler-timeout",
                     "2"]) == 2
        assert time.monotonic() - t0 < 20
    finally:
        sock.close()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0] and address in err[0], err
    assert "out of memory" not in err[0]


@pytest.mark.parametrize("address,needle", [
    ("http://127.0.0.1:1", "unknown address scheme 'http'"),
    ("tcp://127.0.0.1", "missing port"),
    ("127.0.0.1:8786", "expected an address like tcp://HOST:8786"),
])
def test_a_bad_scheduler_address_is_exit_2(tmp_path, capsys, address, needle):
    pytest.importorskip("distributed")
    assert main(["campaign", "run", str(_toml(tmp_path, campaign())), "--out",
                 str(tmp_path / "o"), "--scheduler", address]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err


def test_a_scheduler_without_workers_gives_up_after_the_timeout(tmp_path, capsys):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as lc:
        t0 = time.monotonic()
        assert main(["campaign", "run", str(_toml(tmp_path, campaign())), "--out",
                     str(tmp_path / "o"), "--scheduler", lc.scheduler_address,
                     "--scheduler-timeout", "1.5"]) == 2
        assert time.monotonic() - t0 < 20
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no worker joined the scheduler within 1.5 s" in err[0], err


# --- two factors on one field --------------------------------------------------------------
F = Factor
SAME_FIELD = {
    "a name and an index": ([F("scenario.x0.z", low=0, high=1, name="a"),
                             F("scenario.x0[10]", low=0, high=1, name="b")], "scenario.x0[10]"),
    "a set-point and its field": ([F("scenario.references.z", low=1, high=2, name="a"),
                                   F("scenario.references.z.value", low=1, high=2, name="b")],
                                  "scenario.references.z.value"),
    "all disturbances and one channel": (
        [F("scenario.disturbances.start", low=0.2, high=0.4, name="a"),
         F("scenario.disturbances.z.start", low=0.2, high=0.4, name="b")],
        "scenario.disturbances[0].start"),
    "one disturbance by index and by channel": (
        [F("scenario.disturbances[0].magnitude", low=-1, high=1, name="a"),
         F("scenario.disturbances.z.magnitude", low=-1, high=1, name="b")],
        "scenario.disturbances[0].magnitude"),
    "a scale and an index": ([F("config.z.K_range", scale=True, low=0.9, high=1.1, name="a"),
                              F("config.z.K_range[1]", low=10, high=12, name="b")],
                             "config.z.K_range[1]"),
    "a pair end twice": ([F("config.z.K_range[0]", low=0.5, high=1, name="a"),
                          F("config.z.K_range[0]", low=0.5, high=1, name="b")],
                         "config.z.K_range[0]"),
    "one target listed twice": ([F(["vehicle.m", "vehicle.m"], low=1, high=1.2, name="a")],
                                "vehicle.m"),
}
DISTURBED = {**SCENARIO, "disturbances": [{"channel": "z", "kind": "pulse", "magnitude": -1.0,
                                           "start": 0.3, "duration": 0.1}]}


@pytest.mark.parametrize("case", sorted(SAME_FIELD))
def test_two_factors_on_one_field_are_refused_naming_both(case):
    factors, field = SAME_FIELD[case]
    with pytest.raises(fs.ConfigError) as err:
        Campaign(controllers=["AFGS-ISMC"], cases=2, scenario=DISTURBED, factors=factors)
    msg = str(err.value)
    assert field in msg and "factor a" in msg and ("factor b" in msg or "same factor" in msg)


def test_factors_on_one_field_of_different_controllers_are_accepted():
    Campaign(controllers=["ISMC-sat", "AFGS-ISMC"], cases=2, scenario=DISTURBED, factors=[
        F("config.z.boundary_layer", low=0.1, high=0.5, name="a", applies_to=["ISMC-sat"]),
        F("config.z.boundary_layer", low=0.1, high=0.5, name="b", applies_to=["AFGS-ISMC"])])


# --- tuning folders ------------------------------------------------------------------------
TUNE = """\
[tune]
name = "integrity"
budget = 6
population = 5
seed = 3
[objective]
scales = {z_iae = 1.0}
[objective.weights]
z_iae = 1.0
[training]
cases = 2
seed = 1
[training.scenario]
preset = "empty"
duration = 1.0
[training.scenario.references]
z = 1.0
[[controllers]]
type = "ISMC-sat"
[[controllers.parameters]]
target = "config.z.K"
low = 0.5
high = 40.0
log = true
"""


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    root = tmp_path_factory.mktemp("tune")
    toml = root / "t.toml"
    toml.write_text(TUNE)
    out = root / "t"
    assert main(["tune", "run", str(toml), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    other = root / "o"
    (root / "o.toml").write_text(TUNE.replace("seed = 3", "seed = 4"))
    assert main(["tune", "run", str(root / "o.toml"), "--out", str(other), "--workers", "1",
                 "--no-progress"]) == 0
    return {"toml": toml, "out": out, "other": other,
            "best": (out / "best" / "ISMC-sat.toml").read_text(),
            "history": (out / "history" / "ISMC-sat.csv").read_text()}


def _edit_checkpoint(folder, tuned):
    import json

    p = folder / "state" / "ISMC-sat.json"
    data = json.loads(p.read_text())
    data["evaluations"][-1]["objective"] = (-1.0).hex()
    p.write_text(json.dumps(data) + "\n")
    return "state/ISMC-sat.json"


def _edit_reference(folder, tuned):
    p = folder / "reference.json"
    p.write_text(p.read_text().replace('"wall_time"', '"wall_time" ', 1))
    return "reference.json"


def _edit_tune_toml(folder, tuned):
    p = folder / "tune.toml"
    p.write_text(p.read_text().replace("budget = 6", "budget = 7", 1))
    return "tune.toml"


def _foreign_checkpoint(folder, tuned):
    shutil.copy(tuned["other"] / "state" / "ISMC-sat.json", folder / "state" / "ISMC-sat.json")
    return "state/ISMC-sat.json"


def _extra_checkpoint(folder, tuned):
    shutil.copy(folder / "state" / "ISMC-sat.json", folder / "state" / "SMC.json")
    return "state/SMC.json"


def _edited_best(folder, tuned):
    p = folder / "best" / "ISMC-sat.toml"
    p.write_text(p.read_text() + "\n# edited\n")
    return "best/ISMC-sat.toml"


def _no_tune_manifest(folder, tuned):
    (folder / MANIFEST).unlink()
    return MANIFEST


TUNE_ABUSES = {"edited checkpoint": _edit_checkpoint, "edited reference": _edit_reference,
               "edited tune.toml": _edit_tune_toml, "checkpoint of another tuning":
               _foreign_checkpoint, "checkpoint that is no controller's": _extra_checkpoint,
               "edited best configuration": _edited_best, "manifest removed": _no_tune_manifest}


@pytest.mark.parametrize("abuse", sorted(TUNE_ABUSES))
def test_a_tuning_folder_that_does_not_verify_is_refused_then_repaired(tmp_path, capsys, tuned,
                                                                       abuse):
    folder = tmp_path / "t"
    shutil.copytree(tuned["out"], folder)
    name = TUNE_ABUSES[abuse](folder, tuned)
    for argv in (["tune", "report", str(folder)],
                 ["tune", "run", str(tuned["toml"]), "--out", str(folder), "--no-progress"]):
        assert main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and name in err[0] and "--repair" in err[0], (argv, err)
    assert main(["tune", "run", str(tuned["toml"]), "--out", str(folder), "--workers", "1",
                 "--no-progress", "--repair"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err and name in err[0] and "repaired: dropped" in err[0], err
    # Repaired: the same best configuration and history as the run that was never touched.
    assert (folder / "best" / "ISMC-sat.toml").read_text() == tuned["best"]
    assert (folder / "history" / "ISMC-sat.csv").read_text() == tuned["history"]
    assert main(["tune", "report", str(folder)]) == 0


def test_the_stored_tune_toml_continues_its_folder_and_a_held_folder_is_in_use(tmp_path,
                                                                               capsys, tuned):
    folder = tmp_path / "t"
    shutil.copytree(tuned["out"], folder)
    stored = folder / "tune.toml"
    assert "fuzzysmc tune run tune.toml --out DIR" in stored.read_text()
    assert main(["tune", "run", str(stored), "--out", str(folder), "--workers", "1",
                 "--no-progress"]) == 0
    assert (folder / "best" / "ISMC-sat.toml").read_text() == tuned["best"]
    from fuzzysmc.files import FolderLock

    capsys.readouterr()
    with FolderLock(folder, "x", "test"):
        assert main(["tune", "run", str(stored), "--out", str(folder), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "in use by another fuzzysmc run" in err[0], err


def test_tune_repair_also_repairs_the_test_campaign_folder(tmp_path, capsys):
    toml = tmp_path / "t.toml"
    toml.write_text(TUNE + "[test]\ncases = 2\nseed = 2\npaper_flight = false\n")
    out = tmp_path / "t"
    argv = ["tune", "run", str(toml), "--out", str(out), "--workers", "1", "--no-progress"]
    assert main(argv) == 0
    import json

    evaluation = json.loads((out / "evaluation.json").read_text())["test"]
    flights = out / "test" / FLIGHTS
    pq.write_table(pq.read_table(flights).slice(0, 3), flights)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "test/flights.parquet" in err[0], err
    assert main([*argv, "--repair"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert any("test/flights.parquet" in e and "repaired: dropped" in e for e in err), err
    assert json.loads((out / "evaluation.json").read_text())["test"] == evaluation


if __name__ == "__main__":  # pragma: no cover
    print(f"folder abuses: {len(FOLDER_ABUSES)} x {len(READERS)} readers refused, "
          f"{len(FOLDER_ABUSES)} repaired")
    print(f"two factors on one field: {len(SAME_FIELD)} spellings")
    print(f"tuning folder abuses: {len(TUNE_ABUSES)} (refused by report and run, repaired)")
    sys.exit(0)
