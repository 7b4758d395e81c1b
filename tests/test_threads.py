"""The threading set-up: parallel runs wait passively (no spinning threads on a shared machine)."""

import json
import os
import subprocess
import sys


def test_threads_wait_passively_unless_the_user_says_otherwise():
    code = ("import os, json, numpy as np; import pysphysics.jit as j, numba\n"
            "@numba.njit(parallel=True)\n"
            "def f(a):\n"
            "    for i in numba.prange(a.size): a[i] += 1\n"
            "f(np.zeros(64))\n"
            "print(json.dumps([os.environ['OMP_WAIT_POLICY'], j.threading_layer()]))")
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    policy, layer = json.loads(out)
    assert policy == "PASSIVE" and layer in ("omp", "tbb", "workqueue")
    env["OMP_WAIT_POLICY"] = "ACTIVE"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True).stdout
    assert json.loads(out)[0] == "ACTIVE"


def test_the_run_records_the_threads_wait_settings(monkeypatch):
    from pysphysics.rundir import environment_info

    monkeypatch.setenv("GOMP_SPINCOUNT", "20000")
    info = environment_info(2)
    assert info["gomp_spincount"] == "20000" and info["omp_wait_policy"] == os.environ.get(
        "OMP_WAIT_POLICY", "")
    monkeypatch.delenv("GOMP_SPINCOUNT")
    assert environment_info(2)["gomp_spincount"] == ""
