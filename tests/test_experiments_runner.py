"""The campaign runner: seeds, ordering, failures recorded, identical results on every scheduler."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from rvhmpc.errors import ConfigError
from rvhmpc.experiments.runner import Kernel, make_tasks, parse_scheduler, run_tasks, spawn_seeds


def _setup(shared):
    return {"offset": shared}


def _draw(ctx, task):
    if task.params == "boom":
        raise RuntimeError(f"task {task.index} exploded")
    return float(task.rng().normal()) + ctx["offset"]


KERNEL = Kernel(setup=_setup, run=_draw)


def test_spawn_seeds_are_prefix_stable_and_distinct():
    a, b = spawn_seeds(3, 5), spawn_seeds(3, 8)
    assert a == b[:5]
    assert len(set(b)) == 8
    assert spawn_seeds(4, 5) != a
    with pytest.raises(ConfigError, match="--seed"):
        spawn_seeds(-1, 2)


def test_results_do_not_depend_on_workers_and_are_ordered():
    tasks = make_tasks(["p"] * 23, spawn_seeds(11, 23))
    serial = run_tasks(KERNEL, tasks, 10.0, workers=1, progress=False)
    pooled = run_tasks(KERNEL, tasks, 10.0, workers=2, progress=False)
    assert [r.index for r in pooled] == list(range(23))
    assert [r.row for r in serial] == [r.row for r in pooled]
    expected = [float(np.random.default_rng(s).normal()) + 10.0 for s in spawn_seeds(11, 23)]
    assert [r.row for r in pooled] == expected


@pytest.mark.parametrize("workers", [1, 2])
def test_a_run_that_raises_is_recorded_not_fatal(workers, caplog):
    params = ["p", "boom", "p", "p", "boom", "p"]
    tasks = make_tasks(params, spawn_seeds(0, len(params)))
    with caplog.at_level(logging.WARNING):
        recs = run_tasks(KERNEL, tasks, 0.0, workers=workers, progress=False)
    assert [r.ok for r in recs] == [p != "boom" for p in params]
    assert "RuntimeError: task 1 exploded" in recs[1].error and recs[1].row is None
    assert all(isinstance(r.row, float) for r in recs if r.ok)
    assert "2 of 6 runs raised" in caplog.text


def test_progress_log_lines_have_no_carriage_returns(caplog):
    tasks = make_tasks(["p"] * 4, spawn_seeds(0, 4))
    with caplog.at_level(logging.INFO, logger="rvhmpc.experiments.runner"):
        run_tasks(KERNEL, tasks, 0.0, workers=1, progress=True, label="demo")
    assert "demo: 4/4 runs (0 failed)" in caplog.text
    assert "\r" not in caplog.text


def test_bad_scheduler_and_workers_name_the_option():
    with pytest.raises(ConfigError, match="--scheduler"):
        parse_scheduler("threads")
    assert parse_scheduler("tcp://127.0.0.1:8786") == "tcp://127.0.0.1:8786"
    with pytest.raises(ConfigError, match="--workers"):
        run_tasks(KERNEL, [], 0.0, workers=0)
