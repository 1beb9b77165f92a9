"""The alfd Python package against a tiny navigation experiment (tiny.toml)."""

import json
import os
import shutil
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import alfd

HERE = Path(__file__).resolve().parent
TINY = HERE / "tiny.toml"
ROOT = HERE.parent.parent
ALFD_BIN = ROOT / "target" / "release" / "alfd"


def cells(q):
    """(start_row, start_col, goal_row, goal_col) of a queries.json query."""
    s, g = q["start"], q["goal"]
    return (s["row"], s["col"], g["row"], g["col"])


def asked(run_dir, arm):
    """The queries `arm` asked, by round, from the run's queries.json."""
    by_round = {}
    for rec in json.loads((Path(run_dir) / "queries.json").read_text()):
        if rec["arm"] == arm and rec["round"] > 0:
            by_round.setdefault(rec["round"], []).append(cells(rec["query"]))
    return by_round


def python_arm(kind, **table):
    """`--set` overrides that replace the novelty arm by one of kind `kind`
    (arm `py`: the arm's name names its random streams)."""
    spec = {"kind": kind, **table}
    return {"arms[1].name": "py", "arms[1].strategy": spec}


def test_metrics_are_metrics_csv(tmp_path):
    r = alfd.run(TINY, out=tmp_path / "run")
    csv = pd.read_csv(r.dir / "metrics.csv")
    assert list(r.metrics.columns) == list(alfd.METRIC_COLUMNS)
    assert len(r.metrics) == len(csv) > 0
    pd.testing.assert_frame_equal(r.metrics, csv, check_dtype=False)
    for c in ("repetition", "round", "examples"):
        assert r.metrics[c].dtype == np.int64
    assert r.metrics["value"].dtype == np.float64
    assert set(r.metrics["arm"]) == {"random", "novelty"}
    assert r.summary == (r.dir / "summary.md").read_text()


def test_metrics_without_pandas_are_numpy_columns(tmp_path, monkeypatch):
    import builtins

    real_import = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas" or name.startswith("pandas."):
            raise ImportError("no pandas here")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    r = alfd.run(TINY, out=tmp_path / "run")
    monkeypatch.undo()
    assert isinstance(r.metrics, dict) and list(r.metrics) == list(alfd.METRIC_COLUMNS)
    csv = pd.read_csv(r.dir / "metrics.csv")
    np.testing.assert_array_equal(r.metrics["value"], csv["value"].to_numpy())
    np.testing.assert_array_equal(r.metrics["round"], csv["round"].to_numpy())
    assert list(r.metrics["metric"]) == list(csv["metric"])


def test_maps_are_the_saved_rasters(tmp_path):
    r = alfd.run(TINY, out=tmp_path / "run", set={"world.size": 40})
    files = sorted(r.dir.rglob("*.npy"))
    assert len(files) == len(r.maps) > 0
    assert "maps/rep0/true_cost" in r.maps and "maps/rep0/novelty/round2_learned_cost" in r.maps
    for k, a in r.maps.items():
        assert a.dtype == np.float64 and a.shape == (40, 40), k
        np.testing.assert_array_equal(a, np.load(r.dir / (k + ".npy")))


def test_same_seed_same_run_other_seed_other_run(tmp_path):
    a = alfd.run(TINY, seed=11, out=tmp_path / "a")
    b = alfd.run(TINY, seed=11, out=tmp_path / "b")
    c = alfd.run(TINY, seed=12, out=tmp_path / "c")
    pd.testing.assert_frame_equal(a.metrics, b.metrics)
    assert (a.dir / "metrics.csv").read_bytes() == (b.dir / "metrics.csv").read_bytes()
    assert a.maps.keys() == b.maps.keys()
    for k in a.maps:
        np.testing.assert_array_equal(a.maps[k], b.maps[k])
    assert not a.metrics["value"].equals(c.metrics["value"])


def test_config_text_runs_like_the_file(tmp_path):
    text = TINY.read_text().replace('name = "tiny"', 'name = "tiny-text"')
    a = alfd.run(TINY, out=tmp_path / "file")
    b = alfd.run(text, out=tmp_path / "text")
    pd.testing.assert_frame_equal(a.metrics, b.metrics)
    nameless = TINY.read_text().replace('name = "tiny"', "")
    with pytest.raises(alfd.ConfigError, match="^name: must be a run name"):
        alfd.run(nameless, out=tmp_path / "nameless")


def test_default_out_is_runs_name(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = alfd.run(TINY)
    assert r.dir == Path("runs") / "tiny" and (tmp_path / "runs" / "tiny" / "metrics.csv").is_file()
    with pytest.raises(alfd.AlfdError, match="exists"):
        alfd.run(TINY)
    alfd.run(TINY, force=True)


class Recorder:
    """Scores candidates by `key` and keeps every pool it was handed."""

    instances = []

    def __init__(self, key):
        self.key = key
        self.pools = []
        self.views = []
        Recorder.instances.append(self)

    def score(self, candidates, view):
        self.pools.append((view.round, candidates.copy()))
        self.views.append((view.round, view.seed, view.cost.copy(), len(view.demonstrations)))
        return [self.key(c) for c in candidates]


def length(c):
    return float(np.hypot(c[2] - c[0], c[3] - c[1]))


def top(pool, key, k):
    """The `k` best candidates by `key`, ties to the lower index (alfd's top_k)."""
    order = sorted(range(len(pool)), key=lambda i: (-key(pool[i]), i))
    return [tuple(int(v) for v in pool[i]) for i in order[:k]]


def test_python_strategy_chooses_the_longest_candidates(tmp_path):
    Recorder.instances.clear()
    alfd.register_strategy("longest", lambda: Recorder(length))
    alfd.register_strategy("shortest", lambda: Recorder(lambda c: -length(c)))
    try:
        runs = {}
        for kind in ("longest", "shortest"):
            Recorder.instances.clear()
            r = alfd.run(TINY, out=tmp_path / kind, set=python_arm(kind, candidates=30, selection="greedy"))
            used = [s for s in Recorder.instances if s.pools]
            assert len(used) == 1, "one arm, one repetition: one strategy object is asked"
            chosen = asked(r.dir, "py")
            rounds = [rd for rd, _ in used[0].pools]
            assert rounds == [1, 2] and sorted(chosen) == rounds
            for rd, pool in used[0].pools:
                assert pool.shape == (30, 4) and pool.dtype == np.int64
                assert chosen[rd] == top(pool, used[0].key, 2), f"{kind}, round {rd}"
            # what the view showed: the learned cost of the round, the training set so far
            for rd, seed, cost, n_demos in used[0].views:
                assert cost.shape == (48, 48) and (cost > 0).all()
                assert n_demos == 2 + 2 * (rd - 1)
            runs[kind] = (r, used[0])
        (rl, sl), (rs, ss) = runs["longest"], runs["shortest"]
        # the same candidates in round 1 (the same stream), opposite choices
        np.testing.assert_array_equal(sl.pools[0][1], ss.pools[0][1])
        longest, shortest = asked(rl.dir, "py")[1], asked(rs.dir, "py")[1]
        assert min(length(c) for c in longest) > max(length(c) for c in shortest)
        assert set(rl.metrics["arm"]) == {"random", "py"}
        # the seeds come from the arm's stream: the same on a second run
        Recorder.instances.clear()
        alfd.run(TINY, out=tmp_path / "again", set=python_arm("longest", candidates=30, selection="greedy"))
        again = [s for s in Recorder.instances if s.pools][0]
        assert [v[1] for v in again.views] == [v[1] for v in sl.views]
    finally:
        alfd.unregister("strategy", "longest")
        alfd.unregister("strategy", "shortest")


class Planned:
    """An expert in Python: the optimal path under the reference's true cost,
    optionally on a cost disturbed by noise drawn from the answer's seed."""

    def __init__(self, world, noise=0.0):
        assert world.true_cost is not None, "the oracle table has a reference"
        self.world = world
        self.noise = noise

    def answer(self, start, goal, seed):
        cost = self.world.true_cost
        if self.noise:
            cost = cost * np.exp(self.noise * np.random.default_rng(seed).standard_normal(cost.shape))
        return self.world.plan([(*start, *goal)], cost)[0]


def test_python_oracle_answers_like_the_built_in_expert(tmp_path):
    alfd.register_oracle("py-expert", Planned)
    try:
        oracle = {"oracle": {"kind": "py-expert", "reference": {"kind": "optimal-expert"}}}
        built_in = alfd.run(TINY, out=tmp_path / "rust", set={"output.answers": True})
        python = alfd.run(TINY, out=tmp_path / "python", set=oracle)
        # the same demonstrations, so the same metrics (regret included: the reference's truth)
        assert _answers(built_in.dir) == _answers(python.dir)
        pd.testing.assert_frame_equal(built_in.metrics, python.metrics)
    finally:
        alfd.unregister("oracle", "py-expert")


def _answers(run_dir):
    """Every (query, answer) of a run's answers.jsonl, in order."""
    lines = (Path(run_dir) / "answers.jsonl").read_text().splitlines()
    return [(r["query"], r["answer"]) for r in map(json.loads, lines)]


def test_noisy_python_oracle_is_reproducible_and_replayable(tmp_path):
    alfd.register_oracle("py-noisy", lambda w: Planned(w, noise=0.5))
    try:
        oracle = {"oracle": {"kind": "py-noisy", "reference": {"kind": "optimal-expert"}}}
        a = alfd.run(TINY, out=tmp_path / "a", set=oracle)
        b = alfd.run(TINY, out=tmp_path / "b", set=oracle)
        exact = alfd.run(TINY, out=tmp_path / "exact")
        assert (a.dir / "metrics.csv").read_bytes() == (b.dir / "metrics.csv").read_bytes()
        assert (a.dir / "answers.jsonl").read_bytes() == (b.dir / "answers.jsonl").read_bytes()
        assert not a.metrics["value"].equals(exact.metrics["value"]), "the noise changes the demonstrations"
        replay = {"oracle": {"kind": "replay", "file": str(a.dir / "answers.jsonl"),
                             "reference": {"kind": "optimal-expert"}}}
        alfd.unregister("oracle", "py-noisy")
        replayed = alfd.run(TINY, out=tmp_path / "replayed", set=replay)
        assert (replayed.dir / "metrics.csv").read_bytes() == (a.dir / "metrics.csv").read_bytes()
    finally:
        alfd.unregister("oracle", "py-noisy")


class Jumper:
    """Answers with the start and the goal only: not 8-connected."""

    def __init__(self, world):
        pass

    def answer(self, start, goal, seed):
        return [start, goal]


class Raiser:
    def score(self, candidates, view):
        raise RuntimeError("this strategy is broken on purpose")


def test_errors_carry_alfds_message(tmp_path):
    with pytest.raises(alfd.ConfigError) as e:
        alfd.run(TINY, out=tmp_path / "a", set={"arms[0].strategy.kind": "no-such-kind"})
    assert str(e.value) == (
        'arms[0].strategy: unknown strategy kind "no-such-kind"; registered strategy kinds: '
        "expert-choice, novelty, qbb, plan-divergence, random, from-pool, bandit"
    )
    with pytest.raises(alfd.ConfigError, match=r"^learner\.iterations"):
        alfd.run(TINY, out=tmp_path / "b", set={"learner.iterations": 0})
    with pytest.raises(alfd.ConfigError, match="no-such-file.toml"):
        alfd.run(HERE / "no-such-file.toml")
    with pytest.raises(alfd.ConfigError) as e:
        alfd.run(TINY, set=["world.size=="])
    assert str(e.value) == 'world.size: invalid type: string "=", expected usize'
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.mark.skipif(not ALFD_BIN.exists(), reason="target/release/alfd not built")
def test_error_messages_are_the_command_lines(tmp_path):
    args = ["--set", "learner.iterations=0", "--set", "arms[1].strategy.candidates=-3"]
    cli = subprocess.run([str(ALFD_BIN), "run", str(TINY), "--out", str(tmp_path / "cli"), *args],
                         capture_output=True, text=True)
    assert cli.returncode == 2
    with pytest.raises(alfd.ConfigError) as e:
        alfd.run(TINY, out=tmp_path / "py", set=args[1::2])
    assert cli.stderr.strip() == f"error: {e.value}"


def test_plugin_failures_name_the_plugin_and_keep_the_python_exception(tmp_path):
    alfd.register_strategy("raiser", Raiser)
    alfd.register_oracle("jumper", Jumper)
    try:
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY, out=tmp_path / "a", set=python_arm("raiser"))
        assert "raiser: Python score raised RuntimeError: this strategy is broken on purpose" in str(e.value)
        assert isinstance(e.value.__cause__, RuntimeError)
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY, out=tmp_path / "b", set={"oracle.kind": "jumper"})
        assert "jumper: the path answering" in str(e.value)
        assert "is not a move to one of the 8 neighbours" in str(e.value)
        assert e.value.__cause__ is None
    finally:
        alfd.unregister("strategy", "raiser")
        alfd.unregister("oracle", "jumper")


def test_registration_refuses_built_in_and_bad_names():
    with pytest.raises(alfd.ConfigError, match='random'):
        alfd.register_strategy("random", Raiser)
    with pytest.raises(alfd.ConfigError, match="Not_Kebab"):
        alfd.register_strategy("Not_Kebab", Raiser)
    assert alfd.registered() == []
    alfd.register_strategy("raiser", Raiser, summary="raises on purpose")
    assert alfd.registered() == [("strategy", "raiser")]
    assert "raiser: raises on purpose" in alfd.plugins()
    assert alfd.unregister("strategy", "raiser") and not alfd.unregister("strategy", "raiser")


def test_validate_fills_in_defaults():
    text = alfd.validate(TINY)
    assert "[learner]" in text and "iterations = 4" in text


def test_the_interpreter_is_released_while_rust_runs(tmp_path):
    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    t.start()
    try:
        time.sleep(0.05)
        start = time.perf_counter()
        alfd.run(TINY, out=tmp_path / "run", set={"world.size": 160, "learner.iterations": 8})
        end = time.perf_counter()
    finally:
        stop.set()
        t.join()
    during = [x for x in ticks if start + 0.05 < x < end - 0.05]
    assert end - start > 0.2, "the run is long enough to tell"
    # a held interpreter would stop the ticking thread for the whole run
    assert len(during) > 10, f"{len(during)} ticks during a {end - start:.2f} s run"


def test_docs_python_md_runs_as_shown(tmp_path, monkeypatch):
    """docs/python.md is a doctest: every cell runs and prints what it shows."""
    import doctest

    monkeypatch.chdir(tmp_path)
    try:
        result = doctest.testfile(
            str(ROOT / "docs" / "python.md"),
            module_relative=False,
            optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
            raise_on_error=False,
            verbose=False,
        )
    finally:
        for role, name in alfd.registered():
            alfd.unregister(role, name)
    assert result.attempted > 10
    assert result.failed == 0
