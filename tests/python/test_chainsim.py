"""python/chainsim against files the C++ writes: labels from `chainsim schema`, runs, refusals."""
import copy
import fcntl
import os
import re
import shutil
import signal
import threading
import time

import h5py
import numpy as np
import pytest

import chainsim
from conftest import MODEL, PAPER


def hdf5_values(path, name):
    with h5py.File(path, "r") as f:
        d = f[name]
        return d.asstr()[()] if h5py.check_string_dtype(d.dtype) is not None else d[()]


def check_round_trip(path, ds):
    """Every variable holds its dataset's values, on the schema's dimensions (in the file's group)."""
    sch = {e["path"]: e for e in chainsim.schema()["datasets"]}
    seen = 0
    for name, var in ds.variables.items():
        where = var.attrs.get("hdf5_path")
        if where is None:
            continue
        want = hdf5_values(path, where)
        got = var.values
        assert got.shape == np.shape(want), name
        if got.dtype.kind == "f":
            np.testing.assert_array_equal(got, want, err_msg=name)  # NaN matches NaN
        else:
            assert got.tolist() == np.asarray(want).tolist(), name
        if where in sch:
            assert var.dims == tuple(sch[where]["dimensions"]), name
            assert var.attrs["long_name"] == sch[where]["description"]
            seen += 1
    return seen


def test_schema_describes_every_dataset():
    sch = chainsim.schema()
    assert sch["chainsim_version"]
    dims = {d["name"]: d for d in sch["dimensions"]}
    letters = {"M": "M", "MxN": "MN", "MxS": "MS", "MxK": "MK", "MxKxN": "MKN", "K": "K", "B": "B", "Blobs": "B",
               "G": "G", "MxT": "MT", "MxTxG": "MTG"}
    variables = set()
    for e in sch["datasets"]:
        assert e["description"] and "units" in e, e["path"]
        assert [dims[n]["extent"] for n in e["dimensions"]] == list(letters[e["shape"]]), e["path"]
        assert e["role"] in ("parameter", "coordinate", "index", "data")
        assert e["variable"] not in variables
        variables.add(e["variable"])
    assert {a["name"] for a in sch["attributes"]} >= {"chainsim_version", "complete", "scene"}


def test_paper_round_trip(files):
    ds = chainsim.open_results(files["paper"])
    assert check_round_trip(files["paper"], ds) > 20
    assert ds.sizes["member"] == 9 and ds.sizes["grain"] == 2000 and ds.sizes["snapshot"] == 3
    assert ds.peak_value.dims == ("member", "grain")
    assert ds.max_compression.dims == ("member", "contact")
    assert ds.snapshot_velocity.dims == ("member", "snapshot", "grain")
    assert list(ds.grain.values[:2]) == [1, 2]
    assert ds.v_i.dims == ("member",) and "v_i" in ds.coords and "energy_time" in ds.coords
    assert ds.peak_value.attrs["units"] == "program velocity"
    assert ds.attrs["complete"] == 1 and ds.attrs["chainsim_version"] == chainsim.schema()["chainsim_version"]
    assert "t_end = 2" in ds.attrs["scene"]
    row = ds.peak_value.sel(v_i=0.1, method="nearest")
    np.testing.assert_array_equal(row.values, hdf5_values(files["paper"], "/peaks/value")[2])
    assert set(ds.method.values) == {"gear4"} and set(ds.precision.values) == {"double"}


def test_model_round_trip(files):
    ds = chainsim.open_results(files["model"])
    assert check_round_trip(files["model"], ds) > 30
    assert ds.sizes["member"] == 2
    assert ds.grain_radius.values[0, :2].tolist() == [50.0, 35.0]
    assert ds.striker_mass.values.tolist() == [0.5, 2.0]
    assert "model" in ds.coords and all(ds.model.values)
    assert ds.dissipated.dims == ("member", "sample") and ds.striker_velocity.dims == ("member", "sample")


def test_every_schema_entry_present(files, interrupted):
    found = {}
    for path in (files["paper"], files["model"], files["driven"], interrupted):
        ds = chainsim.open_results(path, allow_incomplete=True)
        for var in ds.variables.values():
            if "hdf5_path" in var.attrs:
                found[var.attrs["hdf5_path"]] = var.dims
    with h5py.File(interrupted, "r") as f:
        assert len(f["checkpoint/blobs"]) > 0  # bytes for chainsim alone: not a variable
    for e in chainsim.schema()["datasets"]:
        if e["element"] == "bytes":
            continue
        assert e["path"] in found, e["path"]
        assert found[e["path"]] == tuple(e["dimensions"]), e["path"]


def test_dataset_added_to_the_schema_appears(files, monkeypatch):
    # What a new C++ table entry does: the reader takes it from the schema, with no Python change.
    sch = copy.deepcopy(chainsim.schema())
    entry = dict(sch["datasets"][0], path="/peaks/time", variable="added_peak_time", role="data",
                 dimensions=["member", "grain"], units="program time", description="added")
    sch["datasets"] = [e for e in sch["datasets"] if e["path"] != "/peaks/time"] + [entry]
    monkeypatch.setattr(chainsim._reader, "schema", lambda: sch)
    ds = chainsim.open_results(files["paper"])
    assert ds.added_peak_time.dims == ("member", "grain") and "peak_time" not in ds


def test_sweep_unstacked(tmp_path):
    ds = chainsim.run(PAPER, set={"chain.p": [1.5, 2.0], "kick.v_i": [0.01, 1.0, 6.0], "chain.grains": 200,
                                  "run.t_end": 1, "observe.snapshots": [0.5]},
                      output=tmp_path / "sweep.h5", threads=2, progress=False)
    assert ds.sizes["member"] == 6
    assert ds.chainsim.swept() == ["p", "v_i"]
    u = ds.chainsim.unstack()
    assert u.peak_value.dims == ("p", "v_i", "grain")
    assert u.sizes["p"] == 2 and u.sizes["v_i"] == 3
    m = int(np.nonzero((ds.p.values == 2.0) & (ds.v_i.values == 6.0))[0][0])
    np.testing.assert_array_equal(u.peak_value.sel(p=2.0, v_i=6.0).values, ds.peak_value.values[m])
    with pytest.raises(ValueError, match="not one each"):
        ds.isel(member=[0, 1, 3]).chainsim.unstack(["p", "v_i"])


def test_bad_input_raises_chainsims_line(tmp_path):
    out = tmp_path / "bad.h5"
    with pytest.raises(chainsim.InputError) as e:
        chainsim.run(PAPER, set={"chain.p": -1}, output=out, progress=False)
    assert "chain.p" in e.value.message and "\n" not in e.value.message and e.value.returncode == 2
    assert not out.exists() and not os.path.exists(str(out) + ".lock")
    bad = dict(MODEL, chain=dict(MODEL["chain"], colour="red"))
    with pytest.raises(chainsim.InputError, match="colour"):
        chainsim.run(bad, output=out, progress=False)
    with pytest.raises(chainsim.InputError):  # refuses to overwrite
        chainsim.run(MODEL, output=tmp_path / "x.h5", progress=False, open=False)
        chainsim.run(MODEL, output=tmp_path / "x.h5", progress=False, open=False)
    with pytest.raises(chainsim.ResultsError):
        chainsim.open_results(PAPER)  # a TOML file


def wait_for(condition, seconds=60):
    end = time.monotonic() + seconds
    while not condition():
        assert time.monotonic() < end, "timed out"
        time.sleep(0.05)


@pytest.fixture(scope="session")
def interrupted(files, tmp_path_factory):
    """A complete file, run over again (--overwrite) and stopped by Ctrl-C: while it runs its lock is
    held (open_results refuses), and the SIGINT leaves the checkpoint of an unfinished run."""
    path = str(tmp_path_factory.mktemp("interrupted") / "paper.h5")
    shutil.copy(files["paper"], path)
    seen = {}

    def holder_after(seconds=15):  # the run still holding the lock then, or None (a SIGINT stops it in ~1 s)
        end = time.monotonic() + seconds
        while (holder := chainsim._reader._lock_holder(path)) is not None and time.monotonic() < end:
            time.sleep(0.05)
        return holder

    def watch():
        try:
            wait_for(lambda: chainsim._reader._lock_holder(path) is not None)
            try:
                chainsim.open_results(path)
            except chainsim.ResultsLocked as e:
                seen["locked"] = str(e)
        finally:
            os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C, as a terminal or Jupyter sends it
        holder = holder_after()
        if holder is not None:  # it never reached the run: stop it here and fail below, rather than wait for t_end
            seen["lost"] = holder
            os.kill(int(re.search(r"pid (\d+)", holder).group(1)), signal.SIGINT)

    # Python's own Ctrl-C handler, whatever this process inherited: a pytest started in the
    # background of a shell without job control (`.ci/run &`) ignores SIGINT, so the Ctrl-C never
    # became a KeyboardInterrupt and the run went on towards t_end (twice here, in CI runs
    # started that way).
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    thread = threading.Thread(target=watch)
    thread.start()
    try:
        chainsim.run(PAPER, set={"run.t_end": 1e5, "run.sample_every": 10}, output=path, overwrite=True,
                     progress=False)
    except chainsim.RunInterrupted as e:
        seen["interrupted"] = e
    finally:
        thread.join()
        signal.signal(signal.SIGINT, before)
    assert "lost" not in seen, "the Ctrl-C did not reach the run: " + seen.get("lost", "")
    assert "locked" in seen and "running chainsim" in seen["locked"]
    assert "interrupted" in seen, "the run was not interrupted"
    assert "resumable" in str(seen["interrupted"]) and seen["interrupted"].path == path
    return path


def test_interrupt_leaves_a_resumable_file(interrupted):
    assert isinstance(chainsim.RunInterrupted("x", "p"), KeyboardInterrupt)
    with pytest.raises(chainsim.IncompleteResults, match="resume"):
        chainsim.open_results(interrupted)
    ds = chainsim.open_results(interrupted, allow_incomplete=True)
    assert ds.attrs["complete"] == 0 and "checkpoint_samples_done" in ds.attrs and (ds.status_step.values > 0).all()
    assert set(ds.status_code.values) == {5}  # interrupted
    assert ds.checkpoint_energy0.dims == ("member",)


def test_locked_file_refused(files, tmp_path):
    # The lock as chainsim takes it (an exclusive flock of PATH.lock), held here.
    path = str(tmp_path / "held.h5")
    shutil.copy(files["model"], path)
    with open(path + ".lock", "w") as lock:
        lock.write("pid 1 on host since now\n")
        lock.flush()
        fcntl.flock(lock, fcntl.LOCK_EX)
        with pytest.raises(chainsim.ResultsLocked, match="pid 1"):
            chainsim.open_results(path)
        fcntl.flock(lock, fcntl.LOCK_UN)
    assert chainsim.open_results(path).sizes["member"] == 2  # a lock file nobody holds: fine


def test_analyze(files, tmp_path):
    path = tmp_path / "paper.h5"
    shutil.copy(files["paper"], path)
    an = chainsim.analyze(path, write=False)
    assert len(an["members"]) == 9
    assert "analysis/json" not in chainsim.open_results(path)
    an = chainsim.analyze(path)
    ds = chainsim.open_results(path)
    np.testing.assert_allclose(ds["analysis/exponent"].values, [m["exponent"] for m in an["members"]], rtol=1e-9)
    with pytest.raises(chainsim.ChainsimError):
        chainsim.analyze(tmp_path / "missing.h5")


def test_set_values_as_toml():
    assert chainsim.toml_value([0.01, 6]) == "[0.01, 6]"
    assert chainsim.toml_value("auto") == '"auto"'
    assert chainsim.toml_value(True) == "true"
    assert chainsim.toml_value(np.float64(0.5)) == "0.5"
    assert chainsim.toml_value({"from": 1, "to": 2}) == "{from = 1, to = 2}"


def test_series_and_snapshot_acceleration(files):
    ds = chainsim.open_results(files["driven"])
    assert ds.series_velocity.dims == ("member", "series_stop", "series_grain")
    assert list(ds.series_grain.values) == list(range(1, 11))
    assert ds.series_time.dims == ("member", "series_stop")
    assert ds.snapshot_acceleration.dims == ("member", "snapshot", "grain")
    # Stops every 100 steps of dt = 0.005 (0.5) and every sample (2.0): t = 0, 0.5, ..., 10.
    assert ds.sizes["series_stop"] == 21
