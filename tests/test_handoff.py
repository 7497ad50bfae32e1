"""The context handed to worker processes through one shared file (core/handoff.py)."""
import os
import pickle
import subprocess
import sys

import numpy as np

from manylights import handoff


def _payload():
    rng = np.random.default_rng(0)
    return {"big": rng.random(300_000), "small": np.arange(5), "name": "scene",
            "strided": rng.random((400, 400))[:, ::2]}  # not contiguous: pickled in band


def test_a_large_payload_goes_through_one_file_and_comes_back_the_same():
    msg, path = handoff.write("init", _payload())
    try:
        assert path is not None and os.path.getsize(path) >= 300_000 * 8
        assert len(msg) < 400 * 200 * 8 + 10_000  # the big array is not in the message
        kind, back = handoff.read(pickle.loads(msg))
        want = _payload()
        assert kind == "init" and back["name"] == "scene"
        for k in ("big", "small", "strided"):
            assert np.array_equal(back[k], want[k])
        back["big"][0] = -1.0  # copy-on-write: the worker's own, the file untouched
        again = handoff.read(pickle.loads(msg))[1]
        assert again["big"][0] == want["big"][0]
    finally:
        handoff.remove(path)
    assert not os.path.exists(path)


def test_without_room_or_for_a_small_payload_the_pipes_carry_it(monkeypatch):
    msg, path = handoff.write("init", {"small": np.arange(10)})
    assert path is None and handoff.read(pickle.loads(msg))[0] == "init"

    class Full:
        f_bavail, f_frsize = 0, 4096
    monkeypatch.setattr(os, "statvfs", lambda d: Full())
    msg, path = handoff.write("init", _payload())
    kind, back = handoff.read(pickle.loads(msg))
    assert path is None and np.array_equal(back["big"], _payload()["big"])


def test_a_killed_parents_file_is_swept_and_a_living_ones_kept():
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True,
                          text=True).stdout.strip()
    d = handoff._dirs()[0]
    stale = os.path.join(d, f"{handoff.PREFIX}{dead}-test")
    mine = os.path.join(d, f"{handoff.PREFIX}{os.getpid()}-test")
    for p in (stale, mine):
        open(p, "wb").close()
    try:
        handoff.sweep()
        assert not os.path.exists(stale) and os.path.exists(mine)
    finally:
        handoff.remove(stale)
        handoff.remove(mine)
