"""Result files: strict metadata, and a clean error for anything that is not a complete one."""

from __future__ import annotations

import json

import numpy as np
import pytest

import tdsmc
from tdsmc.io import loads_strict

SHORT = tdsmc.Scenario().with_overrides({"time.duration_s": 2.2, "metrics.rmse_window_s": [2, 2.2]})


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    res = tdsmc.simulate(SHORT, "proposed")
    path = tmp_path_factory.mktemp("res") / "result.npz"
    res.save(path)
    return res, path


def test_round_trip_and_strict_metadata(saved):
    res, path = saved
    back = tdsmc.Result.load(path)
    np.testing.assert_array_equal(back.q, res.q)
    np.testing.assert_array_equal(back.internals["gamma"], res.internals["gamma"])
    with np.load(path, allow_pickle=False) as z:
        loads_strict(str(z["meta"]))  # no NaN / Infinity tokens


@pytest.mark.parametrize(
    "damage",
    ["truncate", "garbage", "empty", "foreign_npz", "bad_meta"],
)
def test_damaged_file_is_a_clean_value_error(saved, tmp_path, damage):
    _, good = saved
    p = tmp_path / "r.npz"
    data = good.read_bytes()
    if damage == "truncate":
        p.write_bytes(data[: len(data) // 3])
    elif damage == "garbage":
        p.write_text("not a result")
    elif damage == "empty":
        p.write_bytes(b"")
    elif damage == "foreign_npz":
        np.savez(p, x=np.zeros(3))
    else:
        with np.load(good, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        arrays["meta"] = np.array(json.dumps({"status": "ok"}))
        np.savez(p, **arrays)
    with pytest.raises(ValueError, match="not a complete tdsmc result file") as ei:
        tdsmc.Result.load(p)
    assert str(p) in str(ei.value)


def test_missing_file_keeps_the_os_error(tmp_path):
    with pytest.raises(FileNotFoundError):
        tdsmc.Result.load(tmp_path / "nope.npz")
