"""[monte_carlo] per_sample: each Latin-hypercube sample point gets draws of its own."""

from __future__ import annotations

import pytest

from rhex_mj.errors import RhexError
from rhex_mj.studies.sweep import count_runs, expand, load_sweep

SWEEP = """
[sweep]
name = "per_sample"
missions = ["wall"]
samples = 6
seed = 3

[variables]
"world.wall_height_m" = { low = 5.0, high = 7.0 }
"design.payload_kg" = [0.0, 0.2]

[monte_carlo]
runs = {runs}
seed = 1
thrust_sigma = 0.05
{extra}
"""


def _load(tmp_path, runs=1, extra="per_sample = true"):
    path = tmp_path / "s.toml"
    path.write_text(SWEEP.replace("{runs}", str(runs)).replace("{extra}", extra))
    return load_sweep(path)


def test_each_sample_point_meets_its_own_draws_and_every_grid_point_the_same(tmp_path):
    spec = _load(tmp_path, runs=2)
    tasks = expand(spec)
    assert len(tasks) == count_runs(spec) == 2 * 6 * 2
    by_point: dict = {}
    for t in tasks:
        key = (t["overrides"]["world.wall_height_m"], t["seed"])
        by_point.setdefault(key, set()).add(t["disturbance"]["mc.thrust_scale"])
    assert all(len(v) == 1 for v in by_point.values())  # both payloads meet the same draw
    seeds = {t["seed"] for t in tasks}
    assert seeds == set(range(12))  # 6 samples x 2 draws, each its own
    scales = {t["disturbance"]["mc.thrust_scale"] for t in tasks}
    assert len(scales) == 12


def test_without_per_sample_every_sample_repeats_the_same_draws(tmp_path):
    tasks = expand(_load(tmp_path, runs=2, extra=""))
    assert {t["seed"] for t in tasks} == {0, 1}
    assert len({t["disturbance"]["mc.thrust_scale"] for t in tasks}) == 2


def test_per_sample_must_be_true_or_false(tmp_path):
    with pytest.raises(RhexError, match=r"s\.toml: monte_carlo\.per_sample must be true or false"):
        _load(tmp_path, extra='per_sample = "yes"')
