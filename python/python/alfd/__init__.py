"""alfd from Python: run experiments, read their metrics and maps, and write
query strategies and oracles in Python (navigation or skill domain) that the
Rust loop calls.

>>> import alfd
>>> r = alfd.run("configs/quickstart.toml", seed=3, set={"repetitions": 1}, out="runs/py")  # doctest: +SKIP
>>> r.metrics.head()                                                                      # doctest: +SKIP

``run`` goes through the same code as ``alfd run`` (config loading, ``--set``
overrides, the experiment loop, the run folder), with the interpreter
released while Rust works. An alfd error raises :class:`ConfigError` (a bad
config: what ``alfd`` exits with code 2 for) or :class:`AlfdError` (anything
else, code 1) with alfd's own message; when a Python plugin raised, its
exception is the ``__cause__``.

Plugins (navigation domain). A **strategy** rates candidate start/goal pairs;
alfd draws the candidates (table keys ``candidates``, ``starts``,
``min_separation``) and picks the batch by ``selection`` ("proportional" or
"greedy"), exactly as for its own ``novelty`` and ``qbb``::

    class Longest:
        def score(self, candidates, view):      # candidates: int64 (n, 4)
            d = candidates[:, 2:] - candidates[:, :2]
            return np.hypot(d[:, 0], d[:, 1])  # one float per candidate

    alfd.register_strategy("longest", Longest)

An **oracle** answers a start/goal pair with a path of (row, col) cells, which
alfd checks (in the grid, from start to goal, 8-connected steps)::

    class Teacher:
        def __init__(self, world):              # once per world
            self.world = world
        def answer(self, start, goal, seed):
            return self.world.plan([(*start, *goal)], self.world.true_cost)[0]

    alfd.register_oracle("py-teacher", Teacher)

Config tables then name them: ``[arms.strategy] kind = "longest"``,
``[oracle] kind = "py-teacher"`` (with ``reference = { kind =
"optimal-expert" }`` the oracle's world has ``true_cost`` and the metrics
that need the truth are computed).

Determinism: every call gets a seed (``view.seed`` for ``score``, the
``seed`` argument of ``answer``) drawn from the named ChaCha stream alfd
uses for that call (the arm's selection stream, the answer's own stream).
Draw every random number from ``numpy.random.default_rng(seed)`` and keep
state in the plugin object (the factory is called once per arm and
repetition, once per world for an oracle): the same config and seed then
give the same run folder, byte for byte. A Python oracle's answers are
recorded in ``answers.jsonl``, so ``[oracle] kind = "replay"`` reproduces
its run without Python.

Skill domain (``domain="skill"``): a strategy rates the round's candidate
queries (:class:`SkillQuery`: a label or correction query for each segment
of the learned motion not yet confirmed, cut at its change points, and a
whole demonstration per task instance), and an oracle answers a
:class:`SkillQuery` with ``True``/``False`` or a :class:`Trajectory`::

    class LastCandidate:
        def score(self, candidates, view):      # list of SkillQuery, SkillView
            return range(len(candidates))       # the last one wins

    alfd.register_strategy("last", LastCandidate, domain="skill")
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Any, Callable, Dict, List, Mapping, Optional, Protocol, Sequence, Tuple, Union

import numpy as np

from . import _alfd
from ._alfd import AlfdError, ConfigError

__all__ = [
    "AlfdError",
    "ConfigError",
    "Oracle",
    "QueryStrategy",
    "Run",
    "SkillOracle",
    "SkillQuery",
    "SkillStrategy",
    "SkillView",
    "SkillWorld",
    "Trajectory",
    "View",
    "World",
    "plugins",
    "register_oracle",
    "load_maps",
    "register_strategy",
    "registered",
    "run",
    "unregister",
    "validate",
]

Cell = Tuple[int, int]
ConfigSource = Union[str, "os.PathLike[str]"]
Overrides = Union[Mapping[str, Any], Sequence[str], None]
METRIC_COLUMNS = ("arm", "repetition", "round", "examples", "metric", "value")


class World:
    """What a navigation plugin may see of the world: the feature raster and
    the world's planner; for an oracle with a ``reference``, the true cost.

    Arrays are built on first use and cached; they are read-only views.
    """

    def __init__(self, terrain: Mapping[str, Any]) -> None:
        # from the Rust side: shape, cell_size_m, band_names, true_cost
        # (bytes or None), features() -> bytes, plan(queries, cost bytes)
        self._terrain = terrain
        self._features: Optional[np.ndarray] = None

    @property
    def shape(self) -> Tuple[int, int]:
        """``(rows, cols)`` of the grid."""
        rows, cols = self._terrain["shape"]
        return (int(rows), int(cols))

    @property
    def cell_size_m(self) -> float:
        """Size of a cell on the ground, in metres."""
        return float(self._terrain["cell_size_m"])

    @property
    def band_names(self) -> List[str]:
        """The names of the feature bands, in band order."""
        return list(self._terrain["band_names"])

    @property
    def features(self) -> np.ndarray:
        """float32 array ``(rows, cols, bands)``."""
        if self._features is None:
            rows, cols = self.shape
            raw = np.frombuffer(self._terrain["features"](), dtype=np.float32)
            self._features = raw.reshape(rows, cols, len(self.band_names))
        return self._features

    @property
    def true_cost(self) -> Optional[np.ndarray]:
        """float64 ``(rows, cols)``: the reference oracle's true cost (an
        oracle table with ``reference``), else ``None``. Strategies never
        see it."""
        raw = self._terrain["true_cost"]
        return None if raw is None else np.frombuffer(raw, dtype=np.float64).reshape(self.shape)

    def plan(self, queries: Any, cost: Any) -> List[Optional[np.ndarray]]:
        """Optimal 8-connected paths under ``cost`` (``(rows, cols)``, every
        value finite and > 0) with the world's planner, one per query
        (``(start_row, start_col, goal_row, goal_col)`` each, e.g. the rows
        of ``candidates``): an int64 array ``(k, 2)`` of cells from start to
        goal, or ``None`` where no path exists."""
        q = np.asarray(queries, dtype=np.int64).reshape(-1, 4)
        if (q < 0).any():
            raise ValueError("queries must hold non-negative cells")
        c = np.ascontiguousarray(cost, dtype=np.float64)
        if c.shape != self.shape:
            raise ValueError(f"cost must have the grid's shape {self.shape}, got {c.shape}")
        plans = self._terrain["plan"]([tuple(int(v) for v in row) for row in q], c.tobytes())
        return [None if p is None else np.asarray(p[0], dtype=np.int64).reshape(-1, 2) for p in plans]


class View(World):
    """What a strategy sees when it scores: the world (without its truth),
    the model fitted this round and the training set so far."""

    def __init__(self, terrain: Mapping[str, Any], model: Mapping[str, Any]) -> None:
        # model, from the Rust side: round, seed, cost and initial_cost
        # (float64 bytes), demonstrations (lists of (row, col))
        super().__init__(terrain)
        self._model = model
        self._cost: Optional[np.ndarray] = None

    @property
    def round(self) -> int:
        """The round (0: the seed set)."""
        return int(self._model["round"])

    @property
    def seed(self) -> int:
        """A seed for this call's random draws, from the arm's selection stream."""
        return int(self._model["seed"])

    @property
    def rng(self) -> np.random.Generator:
        """``numpy.random.default_rng(self.seed)`` (a fresh one each access)."""
        return np.random.default_rng(self.seed)

    @property
    def cost(self) -> np.ndarray:
        """float64 ``(rows, cols)``: the learned cost of this round's model."""
        if self._cost is None:
            self._cost = np.frombuffer(self._model["cost"], dtype=np.float64).reshape(self.shape)
        return self._cost

    @property
    def initial_cost(self) -> np.ndarray:
        """float64 ``(rows, cols)``: the learner's prior cost."""
        return np.frombuffer(self._model["initial_cost"], dtype=np.float64).reshape(self.shape)

    @property
    def demonstrations(self) -> List[np.ndarray]:
        """The training set's paths, an int64 array ``(k, 2)`` of cells each."""
        return [np.asarray(p, dtype=np.int64).reshape(-1, 2) for p in self._model["demonstrations"]]

    @property
    def true_cost(self) -> None:
        """Strategies never see the truth."""
        return None

    def plan(self, queries: Any, cost: Any = None) -> List[Optional[np.ndarray]]:
        """:meth:`World.plan`, under the learned cost unless ``cost`` is given."""
        return super().plan(queries, self.cost if cost is None else cost)


class QueryStrategy(Protocol):
    """A navigation query strategy written in Python (structural: any object
    with this ``score`` will do)."""

    def score(self, candidates: np.ndarray, view: View) -> Sequence[float]:
        """One score per candidate (larger: more worth asking about; ≥ 0 for
        the ``proportional`` selection rule). ``candidates`` is an int64
        array ``(n, 4)``: start_row, start_col, goal_row, goal_col."""
        ...


class Oracle(Protocol):
    """A navigation oracle written in Python (structural)."""

    def answer(self, start: Cell, goal: Cell, seed: int) -> Any:
        """The demonstrated path from ``start`` to ``goal``: ``(row, col)``
        cells (a list of pairs or an integer array ``(k, 2)``), 8-connected,
        from the start to the goal. ``seed`` comes from this answer's random
        stream."""
        ...


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """A motion: ``q[i]`` (one value per dimension of ``names``) at time
    ``t[i]`` (s, strictly increasing). An oracle may answer with one, or
    with a ``(t, q)`` pair of arrays."""

    names: Tuple[str, ...]
    """Dimension names (joints ``right_s0`` ..., or ``x``, ``y``)."""
    t: np.ndarray
    """float64 ``(n,)``: sample times (s)."""
    q: np.ndarray
    """float64 ``(n, dims)``: the samples."""

    @property
    def duration(self) -> float:
        """``t[-1] - t[0]`` (0 for fewer than 2 samples)."""
        return float(self.t[-1] - self.t[0]) if len(self.t) > 1 else 0.0

    @staticmethod
    def _from(raw: Mapping[str, Any]) -> "Trajectory":
        names = tuple(raw["names"])
        t = np.frombuffer(raw["t"], dtype=np.float64)
        q = np.frombuffer(raw["data"], dtype=np.float64).reshape(len(t), len(names))
        return Trajectory(names, t, q)


@dataclasses.dataclass(frozen=True)
class SkillQuery:
    """A question to the skill teacher.

    ``kind``: ``"label"`` (was this segment of the executed motion done
    right?), ``"correction"`` (show me this segment again) or
    ``"demonstration"`` (show me the whole task of ``instance``)."""

    kind: str
    instance: int
    """Task instance (e.g. the box position)."""
    segment: Optional[Tuple[float, float]] = None
    """``(start_s, end_s)`` of the executed motion (label and correction)."""
    motion_s: Optional[float] = None
    """Duration of the whole executed motion (s; label and correction)."""
    executed: Optional[Trajectory] = None
    """The executed motion over the segment (given to oracles)."""

    @staticmethod
    def _from(raw: Mapping[str, Any]) -> "SkillQuery":
        seg = raw.get("segment")
        ex = raw.get("executed")
        return SkillQuery(
            kind=str(raw["kind"]),
            instance=int(raw["instance"]),
            segment=None if seg is None else (float(seg[0]), float(seg[1])),
            motion_s=None if raw.get("motion_s") is None else float(raw["motion_s"]),
            executed=None if ex is None else Trajectory._from(ex),
        )


class _SkillTask:
    """What every skill plugin sees of the task."""

    def __init__(self, raw: Mapping[str, Any]) -> None:
        self._raw = raw

    @property
    def task(self) -> str:
        """Task name (``pick-place``, ``pick-place-varying``, ``write``, ``recorded``)."""
        return str(self._raw["task"])

    @property
    def names(self) -> Tuple[str, ...]:
        """Dimension names of the motions."""
        return tuple(self._raw["names"])

    @property
    def rate_hz(self) -> float:
        """Sampling rate (Hz)."""
        return float(self._raw["rate_hz"])

    @property
    def instances(self) -> int:
        """Task instances a demonstration can be asked for."""
        return int(self._raw["instances"])

    @property
    def target_instance(self) -> int:
        """The instance the learned motion is executed on."""
        return int(self._raw["target_instance"])

    @property
    def units(self) -> Optional[str]:
        """Unit of the dimensions' values (``rad`` for the arm), if known."""
        return self._raw["units"]

    def forward(self, q: Any) -> np.ndarray:
        """End-effector positions (m, base frame) of joint vectors ``q``
        (``(dims,)`` or ``(n, dims)``): float64 ``(n, 3)``. Raises
        ``ValueError`` when the world has no kinematics."""
        f = self._raw["forward"]
        if f is None:
            raise ValueError(f"the {self.task} world has no kinematics")
        a = np.ascontiguousarray(q, dtype=np.float64).reshape(-1, len(self.names))
        return np.asarray(f(a.tobytes()), dtype=np.float64).reshape(-1, 3)


class SkillView(_SkillTask):
    """What a skill strategy sees when it scores: the task, this round's
    motion, the segments the candidates are about and the training set."""

    @property
    def round(self) -> int:
        """The round (1 for the first active round)."""
        return int(self._raw["round"])

    @property
    def seed(self) -> int:
        """A seed for this call's random draws, from the arm's selection stream."""
        return int(self._raw["seed"])

    @property
    def rng(self) -> np.random.Generator:
        """``numpy.random.default_rng(self.seed)`` (a fresh one each access)."""
        return np.random.default_rng(self.seed)

    @property
    def motion(self) -> Trajectory:
        """The motion learned this round (corrections spliced in)."""
        return Trajectory._from(self._raw["motion"])

    @property
    def initial_motion(self) -> Trajectory:
        """M_LfD, learned from the whole demonstrations alone: the motion the segments were cut on."""
        return Trajectory._from(self._raw["initial_motion"])

    @property
    def segments(self) -> List[Tuple[float, float]]:
        """Every segment ``(start_s, end_s)`` of M_LfD, in time order."""
        return [(float(a), float(b)) for a, b in self._raw["segments"]]

    @property
    def confirmed(self) -> List[bool]:
        """Per segment: its latest label is yes (confirmed segments get no candidates)."""
        return [bool(c) for c in self._raw["confirmed"]]

    @property
    def demonstrations(self) -> List[Trajectory]:
        """The whole demonstrations of the training set."""
        return [Trajectory._from(d) for d in self._raw["demonstrations"]]

    @property
    def labels(self) -> List[Tuple[Tuple[float, float], bool]]:
        """Answered label queries: ``(segment, answer)``, in order."""
        return [((float(s[0]), float(s[1])), bool(y)) for s, y in self._raw["labels"]]

    @property
    def corrections(self) -> List[Tuple[Tuple[float, float], Trajectory]]:
        """Corrections: ``(segment, the teacher's demonstration of it)``, in order."""
        return [((float(s[0]), float(s[1])), Trajectory._from(t)) for s, t in self._raw["corrections"]]


class SkillWorld(_SkillTask):
    """What a skill oracle knows: the task, and the truth a simulated
    teacher answers from."""

    @property
    def ideal(self) -> List[Trajectory]:
        """M_Std, the ideal motion of each instance (empty for a recorded world without a reference)."""
        return [Trajectory._from(t) for t in self._raw["ideal"]]

    @property
    def key_states(self) -> List[List[Dict[str, Any]]]:
        """Per instance, the task-space goals in time order: ``name``,
        ``t_s`` (time in the ideal motion), ``position`` (m), ``hold_s``."""
        return [
            [{"name": n, "t_s": t, "position": tuple(p), "hold_s": h} for n, t, p, h in ks]
            for ks in self._raw["key_states"]
        ]

    @property
    def recorded(self) -> List[Trajectory]:
        """A recorded world's demonstrations, one per instance (else empty)."""
        return [Trajectory._from(t) for t in self._raw["recorded"]]


class SkillStrategy(Protocol):
    """A skill query strategy written in Python (structural)."""

    def score(self, candidates: List[SkillQuery], view: SkillView) -> Sequence[float]:
        """One score per candidate (larger: more worth asking about; ≥ 0
        for ``proportional``); ``-inf`` for a candidate never to ask. When
        every candidate scores ``-inf`` the arm stops."""
        ...


class SkillOracle(Protocol):
    """A skill oracle written in Python (structural)."""

    def answer(self, query: SkillQuery, seed: int) -> Any:
        """``True``/``False`` for a label query; a :class:`Trajectory` (or a
        ``(t, q)`` pair) of the world's dimensions for a demonstration or a
        correction (its clock is shifted to start at the segment's start).
        ``seed`` comes from this answer's random stream."""
        ...


class _SkillStrategyAdapter:
    def __init__(self, inner: SkillStrategy) -> None:
        self.inner = inner

    def _alfd_score_skill(self, candidates: Sequence[Mapping[str, Any]], view: Mapping[str, Any]) -> List[float]:
        qs = [SkillQuery._from(c) for c in candidates]
        scores = np.asarray(list(self.inner.score(qs, SkillView(view))), dtype=np.float64).reshape(-1)
        return scores.tolist()


class _SkillOracleAdapter:
    def __init__(self, inner: SkillOracle) -> None:
        self.inner = inner

    def _alfd_answer_skill(self, query: Mapping[str, Any], seed: int) -> Tuple[Any, ...]:
        q = SkillQuery._from(query)
        a = self.inner.answer(q, int(seed))
        if isinstance(a, (bool, np.bool_)):
            return ("label", bool(a))
        if a is None:
            raise ValueError(f"answer returned None to a {q.kind} query")
        t, samples = (a.t, a.q) if isinstance(a, Trajectory) else a
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        samples = np.asarray(samples, dtype=np.float64).reshape(-1)
        return ("trajectory", t.tolist(), samples.tolist())


_DOMAINS = ("navigation", "skill")


def _domain(domain: str) -> str:
    if domain not in _DOMAINS:
        raise ValueError(f'domain must be "navigation" or "skill", got {domain!r}')
    return domain


class _StrategyAdapter:
    """What the Rust side calls: bytes in, the user's ``score``, floats out."""

    def __init__(self, inner: QueryStrategy) -> None:
        self.inner = inner

    def _alfd_score(self, candidates: bytes, terrain: Mapping[str, Any], model: Mapping[str, Any]) -> List[float]:
        c = np.frombuffer(candidates, dtype=np.int64).reshape(-1, 4).copy()
        scores = np.asarray(self.inner.score(c, View(terrain, model)), dtype=np.float64).reshape(-1)
        return scores.tolist()


class _OracleAdapter:
    def __init__(self, inner: Oracle) -> None:
        self.inner = inner

    def _alfd_answer(self, start: Cell, goal: Cell, seed: int) -> List[Cell]:
        path = self.inner.answer((int(start[0]), int(start[1])), (int(goal[0]), int(goal[1])), int(seed))
        if path is None:
            raise ValueError("answer returned None instead of a path")
        cells = np.asarray(path, dtype=np.int64).reshape(-1, 2)
        if (cells < 0).any():
            raise ValueError("the path has a negative row or column")
        return [(int(r), int(c)) for r, c in cells]


def register_strategy(
    name: str, factory: Callable[[], Any], summary: str = "", domain: str = "navigation"
) -> None:
    """Adds a query strategy of ``domain`` ("navigation" or "skill") under
    ``name`` (kebab-case; a built-in kind is refused). ``factory()`` (a
    class, or any callable without arguments) makes a fresh strategy for
    every arm and repetition. Registering a name again replaces it.

    Navigation: the object's ``score(candidates, view)`` rates start/goal
    pairs; the table of ``name`` takes the candidate keys (``candidates``,
    ``starts``, ``min_separation``, ``selection``). Skill: its
    ``score(candidates, view)`` rates :class:`SkillQuery` candidates (a
    :class:`SkillView`); the table takes ``window_s``, ``min_segment_s``
    (how M_LfD is cut into segments, as ``change-point``), ``selection``
    (default "greedy"), ``demonstrations`` (offer whole demonstrations,
    default true) and ``correct_on_no`` (a no label is followed by that
    segment's correction, default true)."""
    adapter = _StrategyAdapter if _domain(domain) == "navigation" else _SkillStrategyAdapter
    _alfd.register_strategy(
        name,
        summary or f"a Python strategy ({_describe(factory)})",
        lambda: adapter(factory()),
        domain,
    )


def register_oracle(
    name: str, factory: Callable[[Any], Any], summary: str = "", domain: str = "navigation"
) -> None:
    """Adds an oracle of ``domain`` under ``name``; ``factory(world)`` makes
    the oracle of each world. Navigation: ``world`` is a :class:`World`,
    and the table takes one optional key, ``reference`` (a simulated oracle
    table whose true cost ``world.true_cost`` holds and the metrics use).
    Skill: ``world`` is a :class:`SkillWorld` (the ideal motions and key
    states); the table takes no keys."""
    if _domain(domain) == "navigation":
        make = lambda raw: _OracleAdapter(factory(World(raw)))  # noqa: E731
    else:
        make = lambda raw: _SkillOracleAdapter(factory(SkillWorld(raw)))  # noqa: E731
    _alfd.register_oracle(name, summary or f"a Python oracle ({_describe(factory)})", make, domain)


def unregister(role: str, name: str, domain: Optional[str] = None) -> bool:
    """Removes a plugin registered from Python (``role``: "strategy" or
    "oracle"; of ``domain``, or of any domain when None); True if there
    was one."""
    return _alfd.unregister(role, name, None if domain is None else _domain(domain))


def registered() -> List[Tuple[str, str, str]]:
    """``(role, name, domain)`` of every plugin registered from Python."""
    return [tuple(r) for r in _alfd.registered()]


def plugins() -> str:
    """``alfd plugins`` for the registry :func:`run` uses (built-in and Python plugins)."""
    return _alfd.plugins_text()


def _describe(factory: Any) -> str:
    return getattr(factory, "__qualname__", None) or type(factory).__name__


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if math.isnan(f):
            return "nan"
        if math.isinf(f):
            return "inf" if f > 0 else "-inf"
        return repr(f)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, os.PathLike):
        return json.dumps(os.fspath(v))
    if isinstance(v, Mapping):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as a TOML value")


def _overrides(set: Overrides) -> List[str]:
    """``--set`` assignments: strings as given, a mapping's items as TOML."""
    if set is None:
        return []
    if isinstance(set, Mapping):
        return [f"{k}={_toml_value(v)}" for k, v in set.items()]
    if isinstance(set, str):
        return [set]
    return [str(s) for s in set]


def _source(config: ConfigSource) -> Tuple[str, bool]:
    """``(text or path, is_text)``: a path-like is a path; a string is TOML
    text if it has a newline or a ``=``, else a path."""
    if isinstance(config, os.PathLike):
        return os.fspath(config), False
    if not isinstance(config, str):
        raise TypeError(f"config must be a path or TOML text, got {type(config).__name__}")
    return config, ("\n" in config or "=" in config)


@dataclasses.dataclass
class Run:
    """A finished run."""

    dir: Path
    """The run folder."""
    summary: str
    """The text of ``summary.md``."""
    metrics: Any
    """Every measurement (``metrics.csv``): a pandas DataFrame with columns
    arm, repetition, round, examples, metric, value when pandas is
    importable, else a dict of those names to numpy arrays."""
    maps: Dict[str, np.ndarray]
    """Every scalar map the run saved as ``.npy`` (``output.rasters``),
    keyed by its path in the run folder without ``.npy``, e.g.
    ``maps/rep0/novelty/round3_learned_cost``: float64 ``(rows, cols)``."""
    resumed: int = 0
    """Finished units reused from an interrupted run (``resume=True``)."""


def _metrics(raw: Mapping[str, Any]) -> Any:
    columns = {
        "arm": np.array(raw["arm"], dtype=object),
        "repetition": np.array(raw["repetition"], dtype=np.int64),
        "round": np.array(raw["round"], dtype=np.int64),
        "examples": np.array(raw["examples"], dtype=np.int64),
        "metric": np.array(raw["metric"], dtype=object),
        "value": np.array(raw["value"], dtype=np.float64),
    }
    try:
        import pandas as pd
    except ImportError:
        return columns
    return pd.DataFrame({k: (list(v) if v.dtype == object else v) for k, v in columns.items()})


def load_maps(dir: Union[str, "os.PathLike[str]"]) -> Dict[str, np.ndarray]:
    """Every ``.npy`` array under a run folder, keyed by its relative path
    without ``.npy`` (forward slashes), in sorted order."""
    root = Path(dir)
    return {p.relative_to(root).with_suffix("").as_posix(): np.load(p) for p in sorted(root.rglob("*.npy"))}


def run(
    config: ConfigSource,
    *,
    seed: Optional[int] = None,
    set: Overrides = None,
    out: Union[str, "os.PathLike[str]", None] = None,
    scale: Optional[str] = None,
    force: bool = False,
    resume: bool = False,
) -> Run:
    """Runs one experiment, as ``alfd run CONFIG --seed SEED --set ... --out
    OUT`` would, and returns its folder, summary, metrics and maps.

    ``config``: a path, or TOML text (a string with a newline or ``=``; it
    must set ``name``). ``set``: ``--set`` overrides, as ``"key=value"``
    strings or a mapping (``{"world.size": 32, "arms[0].rounds": 2}``).
    ``out`` defaults to ``runs/<name>``; ``force`` replaces it, ``resume``
    continues an interrupted run of it. A suite config (``[[suite]]``) is
    refused: run each member.
    """
    text, is_text = _source(config)
    raw = _alfd.run(
        text,
        is_text,
        None if seed is None else int(seed),
        scale,
        _overrides(set),
        None if out is None else os.fspath(out),
        bool(force),
        bool(resume),
    )
    folder = Path(raw["dir"])
    return Run(
        dir=folder,
        summary=raw["summary"],
        metrics=_metrics(raw),
        maps=load_maps(folder),
        resumed=int(raw["resumed"]),
    )


def validate(config: ConfigSource, *, set: Overrides = None, scale: Optional[str] = None) -> str:
    """Checks a config (with the Python plugins registered) and returns it
    as TOML with every default filled in, as ``alfd validate`` prints it."""
    text, is_text = _source(config)
    return _alfd.validate(text, is_text, scale, _overrides(set))
