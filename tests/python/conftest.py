"""The Python package against the chainsim binary of the build (CHAINSIM_BINARY, else build/openmp)."""
import os
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "python"))
os.environ.setdefault("CHAINSIM_BINARY", os.path.join(ROOT, "build", "openmp", "chainsim"))
os.environ.setdefault("OMP_NUM_THREADS", "2")
os.environ.setdefault("OMP_PROC_BIND", "false")

import chainsim  # noqa: E402

# Short runs of scenes the C++ writes: the paper's (every observer of fig. 2) and a chain model with
# a grain profile, a striker and losses (every optional group but the drive's, which has its own).
PAPER = os.path.join(ROOT, "runs", "paper-fig2.toml")
MODEL = {
    "chain": {"grains": 60, "diameter": 100.0, "mass": 1.0, "gravity": 0.0,
              "profile": {"radius": {"pattern": [50.0, 35.0]}}},
    "striker": {"mass": [0.5, 2.0], "velocity": 1.0, "radius": 50.0},
    "damping": {"kuwabara_kono": 2.0},
    "integrator": {"method": "gear4", "dt": "auto"},
    "run": {"t_end": 2.0, "sample_every": 0.1},
    "observe": {"leading_peak": True, "energy": True, "pulse": True, "front": True, "snapshots": [1.0, 2.0]},
}
DRIVEN = os.path.join(ROOT, "runs", "models", "driven.toml")


@pytest.fixture(scope="session")
def files(tmp_path_factory):
    out = tmp_path_factory.mktemp("results")
    quiet = {"progress": False, "open": False}
    paths = {
        "paper": chainsim.run(PAPER, set={"run.t_end": 2, "observe.snapshots": [1, 1.5, 2]}, output=out / "paper.h5",
                              **quiet),
        "model": chainsim.run(MODEL, output=out / "model.h5", **quiet),
        "driven": chainsim.run(DRIVEN, set={"run.t_end": 10, "chain.grains": 50, "observe.snapshots": [5, 10],
                                            "observe.snapshot_acceleration": True,
                                            "observe.series.grains": {"first": 1, "last": 10},
                                            "observe.series.every_steps": 100},
                               output=out / "driven.h5", **quiet),
    }
    return paths
