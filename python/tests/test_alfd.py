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
    assert alfd.registered() == [("strategy", "raiser", "navigation")]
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
        # big enough to last well over 0.2 s on a fast idle machine (160² and 8 iterations took 0.18 s)
        alfd.run(TINY, out=tmp_path / "run", set={"world.size": 256, "learner.iterations": 24})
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
        for role, name, domain in alfd.registered():
            alfd.unregister(role, name, domain)
    assert result.attempted > 10
    assert result.failed == 0


# ---- the skill domain -------------------------------------------------------

TINY_SKILL = HERE / "tiny_skill.toml"


def skill_key(q):
    """(kind, instance, segment) of a queries.json / answers.jsonl skill query
    (serde's externally tagged enum) or of an alfd.SkillQuery."""
    if isinstance(q, alfd.SkillQuery):
        return (q.kind, q.instance, q.segment)
    (kind, body), = q.items()
    seg = body.get("segment")
    return (kind.lower(), body["instance"], None if seg is None else (seg["start_s"], seg["end_s"]))


def skill_asked(run_dir, arm):
    """The queries `arm` asked, by round, as skill_key tuples."""
    by_round = {}
    for rec in json.loads((Path(run_dir) / "queries.json").read_text()):
        if rec["arm"] == arm and rec["round"] > 0:
            by_round.setdefault(rec["round"], []).append(skill_key(rec["query"]))
    return by_round


def skill_answers(run_dir, arm=None):
    """(at, query key, answer) of every answers.jsonl record (of `arm`)."""
    out = []
    for line in (Path(run_dir) / "answers.jsonl").read_text().splitlines():
        r = json.loads(line)
        if arm is None or r["arm"] == arm:
            out.append((r, skill_key(r["query"]), r["answer"]))
    return out


def skill_arm(kind, **table):
    """Overrides replacing the `lfd` arm by a Python strategy arm `py`."""
    return {"arms[1].name": "py", "arms[1].rounds": 4, "arms[1].strategy": {"kind": kind, **table}}


class Picker:
    """Scores the candidates so that `pick(n)` wins; keeps what it was shown."""

    instances = []

    def __init__(self, pick):
        self.pick = pick
        self.calls = []
        Picker.instances.append(self)

    def score(self, candidates, view):
        self.calls.append((view.round, list(candidates), view.segments, view.confirmed, len(view.labels)))
        assert view.motion.q.shape == (len(view.motion.t), len(view.names)) == (len(view.motion.t), 7)
        assert view.forward(view.motion.q[:2]).shape == (2, 3)
        s = np.zeros(len(candidates))
        s[self.pick(len(candidates))] = 1.0
        return s


def _used(cls):
    used = [p for p in cls.instances if p.calls]
    assert len(used) == 1, "one Python arm, one repetition: one strategy object scores"
    return used[0]


def test_python_skill_strategy_last_candidate_gives_the_recorded_queries(tmp_path):
    alfd.register_strategy("last", lambda: Picker(lambda n: n - 1), domain="skill")
    try:
        for demos in (True, False):
            Picker.instances.clear()
            r = alfd.run(TINY_SKILL, out=tmp_path / f"demos-{demos}", set=skill_arm("last", demonstrations=demos))
            p = _used(Picker)
            asked = skill_asked(r.dir, "py")
            assert sorted(asked) == [c[0] for c in p.calls] == [1, 2, 3, 4]
            for rd, candidates, segments, confirmed, _ in p.calls:
                open_segments = [s for s, c in zip(segments, confirmed) if not c]
                kinds = [("label", s) for s in open_segments for _ in (0, 1)]
                assert [(c.kind if c.kind == "demonstration" else "label", c.segment) for c in candidates][: len(kinds)] \
                    == kinds
                assert all(c.kind == ("label" if i % 2 == 0 else "correction")
                           for i, c in enumerate(candidates[: len(kinds)]))
                n_demo = sum(c.kind == "demonstration" for c in candidates)
                assert n_demo == (4 if demos else 0)
                # the last candidate, and nothing else: no follow-up after a demonstration or a correction
                assert asked[rd] == [skill_key(candidates[-1])], f"round {rd}"
            if demos:
                assert all(q == [("demonstration", 3, None)] for q in asked.values())
            else:
                assert all(q[0][0] == "correction" for q in asked.values())
            last = r.metrics[(r.metrics["arm"] == "py") & (r.metrics["round"] == 4)].set_index("metric")["value"]
            assert last["demonstrations"] == (8 if demos else 4)
            assert last["demo_queries"] == (0 if demos else 4)
    finally:
        alfd.unregister("strategy", "last")


def test_python_skill_strategy_labels_are_followed_by_corrections_on_no(tmp_path):
    alfd.register_strategy("first", lambda: Picker(lambda n: 0), domain="skill")
    try:
        Picker.instances.clear()
        r = alfd.run(TINY_SKILL, out=tmp_path / "run", set=skill_arm("first"))
        p = _used(Picker)
        asked = skill_asked(r.dir, "py")
        answers = {(a["round"], a["index"]): ans for a, _, ans in skill_answers(r.dir, "py")}
        saw_no = False
        for rd, candidates, segments, confirmed, n_labels in p.calls:
            first = candidates[0]
            assert first.kind == "label" and first.segment == segments[confirmed.index(False)]
            label = answers[(rd, 0)]["Label"]
            follow = [] if label else [("correction", first.instance, first.segment)]
            assert asked[rd] == [skill_key(first)] + follow, f"round {rd}"
            saw_no |= not label
        assert saw_no, "the varying box makes M_LfD miss a subtask: some label is no"
        # a yes confirms its segment: it is offered no more
        for (_, _, segs, conf, _), (_, cands, _, _, _) in zip(p.calls, p.calls[1:]):
            assert sum(conf) <= len(segs)
    finally:
        alfd.unregister("strategy", "first")


class IdealTeacher:
    """A skill oracle in Python: the ideal motion plus seeded noise; labels
    say no to the first segment once, yes to everything else."""

    given = []

    def __init__(self, world):
        assert len(world.ideal) == world.instances == 4 and world.key_states[0]
        assert world.ideal[0].names == world.names
        self.world = world
        self.said_no = False

    def answer(self, query, seed):
        rng = np.random.default_rng(seed)
        if query.kind == "label":
            assert query.executed is not None and query.executed.t[-1] <= query.motion_s + query.executed.t[0]
            no = query.segment[0] == 0.0 and not self.said_no
            self.said_no |= no
            a = not no
        elif query.kind == "demonstration":
            ideal = self.world.ideal[query.instance]
            a = alfd.Trajectory(ideal.names, ideal.t * 1.1, ideal.q + rng.normal(0.0, 1e-3, ideal.q.shape))
        else:
            ideal = self.world.ideal[query.instance]
            scale = ideal.duration / query.motion_s
            keep = (ideal.t >= query.segment[0] * scale) & (ideal.t <= query.segment[1] * scale)
            a = (ideal.t[keep], ideal.q[keep] + rng.normal(0.0, 1e-3, ideal.q[keep].shape))  # a (t, q) pair
        IdealTeacher.given.append((skill_key(query), a))
        return a


def _same_answer(recorded, given):
    if isinstance(given, bool):
        return recorded == {"Label": given}
    (kind, traj), = recorded.items()
    t, q = (given.t, given.q) if isinstance(given, alfd.Trajectory) else given
    shift = traj["t"][0] - t[0] if kind == "Correction" else 0.0
    return np.array_equal(np.asarray(traj["t"]), t + shift) and np.array_equal(
        np.asarray(traj["data"]).reshape(q.shape), q)


def test_python_skill_oracle_answers_are_used_and_recorded(tmp_path):
    alfd.register_oracle("ideal-teacher", IdealTeacher, domain="skill")
    try:
        IdealTeacher.given.clear()
        r = alfd.run(TINY_SKILL, out=tmp_path / "py", set={"oracle.kind": "ideal-teacher"})
        records = skill_answers(r.dir)
        assert len(records) == len(IdealTeacher.given) > 4
        # every answer alfd recorded is one the Python oracle gave (arms ask in parallel: match by query)
        for at, key, answer in records:
            assert any(k == key and _same_answer(answer, g) for k, g in IdealTeacher.given), (at, key)
        # ... and the loop used them: 4 demonstrations 1.1 x the ideal's length, one no label, one correction
        m = r.metrics.set_index(["arm", "round", "metric"])["value"]
        seed_demos = [g for k, g in IdealTeacher.given if k[0] == "demonstration"][:4]
        assert m[("change-point", 0, "demo_seconds")] == pytest.approx(sum(g.duration for g in seed_demos))
        last = r.metrics[r.metrics["arm"] == "change-point"]["round"].max()
        labels = [g for k, g in IdealTeacher.given if k[0] == "label"]
        assert m[("change-point", last, "label_queries")] == len(labels) and labels.count(False) == 1
        assert m[("change-point", last, "demo_queries")] == 1
        # replayed without Python: the same run
        replay = {"oracle": {"kind": "replay", "file": str(r.dir / "answers.jsonl")}}
        alfd.unregister("oracle", "ideal-teacher")
        again = alfd.run(TINY_SKILL, out=tmp_path / "replayed", set=replay)
        assert (again.dir / "metrics.csv").read_bytes() == (r.dir / "metrics.csv").read_bytes()
    finally:
        alfd.unregister("oracle", "ideal-teacher")


class BadTeacher:
    def __init__(self, world):
        self.names = world.names

    def answer(self, query, seed):
        t = np.array([0.0, 1.0, 1.0])  # not strictly increasing
        return (t, np.zeros((3, len(self.names))))


class LabelForDemo:
    def __init__(self, world):
        pass

    def answer(self, query, seed):
        return True


class ScoreRaiser:
    def score(self, candidates, view):
        raise RuntimeError("this skill strategy is broken on purpose")


class TooFewScores:
    def score(self, candidates, view):
        return [1.0]


def test_python_skill_plugin_errors_name_the_plugin(tmp_path):
    alfd.register_oracle("bad-teacher", BadTeacher, domain="skill")
    alfd.register_oracle("label-for-demo", LabelForDemo, domain="skill")
    alfd.register_strategy("score-raiser", ScoreRaiser, domain="skill")
    alfd.register_strategy("too-few", TooFewScores, domain="skill")
    try:
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY_SKILL, out=tmp_path / "a", set={"oracle.kind": "bad-teacher"})
        assert ("bad-teacher: the answer to the demonstration query of instance 0: times must increase "
                "strictly: sample 2 (t = 1) follows t = 1") in str(e.value)
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY_SKILL, out=tmp_path / "b", set={"oracle.kind": "label-for-demo"})
        assert ("label-for-demo: the answer to the demonstration query of instance 0: this query is answered "
                "with a trajectory, got true") in str(e.value)
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY_SKILL, out=tmp_path / "c", set=skill_arm("score-raiser"))
        assert "score-raiser: Python score raised RuntimeError: this skill strategy is broken on purpose" in str(e.value)
        assert isinstance(e.value.__cause__, RuntimeError)
        with pytest.raises(alfd.AlfdError) as e:
            alfd.run(TINY_SKILL, out=tmp_path / "d", set=skill_arm("too-few"))
        assert "too-few: score returned 1 scores for" in str(e.value)
        with pytest.raises(alfd.ConfigError) as e:
            alfd.run(TINY_SKILL, out=tmp_path / "e", set=skill_arm("too-few", window_s=0))
        assert str(e.value).startswith("arms[1].strategy.window_s")
        # a skill kind is no navigation kind
        with pytest.raises(alfd.ConfigError, match='unknown strategy kind "too-few"'):
            alfd.run(TINY, out=tmp_path / "f", set=python_arm("too-few"))
        with pytest.raises(ValueError, match="domain must be"):
            alfd.register_strategy("x", TooFewScores, domain="skills")
        assert ("strategy", "too-few", "skill") in alfd.registered()
    finally:
        for role, name, domain in alfd.registered():
            alfd.unregister(role, name, domain)
