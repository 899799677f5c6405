"""opq from Python: plan for secrecy with probabilistic opacity and transparency.

Load a scenario, compile it, and read the verified result::

    import opq
    result = opq.compile(opq.load("examples/power_plant.opq"), thresholds=[0.4, 0.6])
    result.values              # the opacity PH (or transparency PT) per threshold
    result.policy(0.6)         # the plan, one row per MDP state
    result.render(0.6)         # the plan as SVG (shown by notebooks)

Every problem opq finds in a scenario is raised as :class:`OpqError`, with the
diagnostic's code (``opq::syntax``, ``opq::limit``, ...), message, line, column and the
report the command line prints. A compile releases the GIL and stops on Ctrl-C.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Dict, Iterable, List, Optional, Sequence, Union

from . import _opq
from ._opq import OpqError, Scenario

__all__ = [
    "OpqError",
    "Scenario",
    "Result",
    "Svg",
    "Rows",
    "load",
    "compile",
    "export",
    "codes",
    "__version__",
]

__version__: str = _opq.__version__

PathLike = Union[str, "os.PathLike[str]"]


def load(path_or_source: Union[PathLike, str], name: Optional[str] = None) -> Scenario:
    """Load a scenario from a file or from its text.

    ``path_or_source`` is read as a path when it is an ``os.PathLike`` or a string
    without a newline naming an existing file; otherwise it is the scenario's text,
    which diagnostics call ``name`` (default ``<string>``). A file is read within opq's
    input size limit, as UTF-8, with the model files it imports (from its folder and
    below). Raises :class:`OpqError` (code ``opq::io``) if the file cannot be read.
    """
    if isinstance(path_or_source, os.PathLike):
        return _opq.load_file(os.fspath(path_or_source))
    text = str(path_or_source)
    if "\n" not in text and os.path.exists(text):
        return _opq.load_file(text)
    if "\n" not in text and text.endswith(".opq"):
        # A missing file: let the reader report it as opq::io.
        return _opq.load_file(text)
    return _opq.load_source(text, name or "<string>")


def _scenario(scenario: Union[Scenario, PathLike, str]) -> Scenario:
    return scenario if isinstance(scenario, Scenario) else load(scenario)


def _thresholds(thresholds: Union[None, float, Iterable[float]]) -> Optional[List[float]]:
    if thresholds is None:
        return None
    if isinstance(thresholds, (int, float)):
        return [float(thresholds)]
    return [float(t) for t in thresholds]


def compile(
    scenario: Union[Scenario, PathLike, str],
    thresholds: Union[None, float, Iterable[float]] = None,
    objective: Optional[str] = None,
    variant: Optional[str] = None,
    solver: str = "policy-iteration",
    max_states: Optional[int] = None,
    progress: Optional[Callable[[str], Any]] = None,
) -> "Result":
    """Compile a scenario to verified policies, one per task threshold.

    Args:
        scenario: a :class:`Scenario` from :func:`load`, or a path or text to load.
        thresholds: the task thresholds (a number or a list); default: the file's
            ``thresholds``.
        objective: ``"opacity"`` (keep the secret) or ``"transparency"`` (reveal it);
            default: the file's ``objective``.
        variant: the name of a ``variant`` of the scenario to compile instead.
        solver: ``"policy-iteration"`` (exact, the default) or ``"clarabel"``.
        max_states: the size limit of every stage (by default one state per KiB of
            half the machine's memory, at least 2,000,000); past it the compile raises
            :class:`OpqError` with code ``opq::limit``.
        progress: called with a line of text as each stage starts.

    Returns:
        a :class:`Result`.

    Raises:
        OpqError: a diagnostic (bad scenario, infeasible threshold, limit, ...).
        KeyboardInterrupt: on Ctrl-C; the compile stops at its next stage.
    """
    inner = _opq.compile(
        _scenario(scenario),
        thresholds=_thresholds(thresholds),
        objective=objective,
        variant=variant,
        solver=solver,
        max_states=max_states,
        progress=progress,
    )
    return Result(inner)


def export(
    scenario: Union[Scenario, PathLike, str],
    to: str,
    directory: PathLike,
    thresholds: Union[None, float, Iterable[float]] = None,
    objective: Optional[str] = None,
    variant: Optional[str] = None,
    max_states: Optional[int] = None,
) -> List[str]:
    """Write what ``opq export --to TO`` writes into ``directory``; return the paths.

    ``to`` is one of ``prism``, ``prism-model``, ``storm``, ``prism-dtmc``, ``dot``,
    ``mps`` or ``lp`` (the last three and ``prism-dtmc`` need exactly one threshold).
    """
    paths = _opq.export(
        _scenario(scenario),
        to,
        os.fspath(directory),
        thresholds=_thresholds(thresholds),
        objective=objective,
        variant=variant,
        max_states=max_states,
    )
    return [os.fspath(p) for p in paths]


def codes() -> Dict[str, str]:
    """Every diagnostic code opq uses, with what it means and how to fix it."""
    return dict(_opq.codes())


class Svg(str):
    """SVG text that a notebook displays as a picture."""

    def _repr_svg_(self) -> str:
        return str(self)


class Rows(list):
    """A list of dicts (one per row) with :meth:`to_pandas`."""

    def to_pandas(self) -> Any:
        """The rows as a ``pandas.DataFrame`` (needs pandas installed)."""
        try:
            import pandas
        except ImportError as e:  # pragma: no cover - depends on the environment
            raise ImportError("to_pandas() needs pandas: pip install pandas") from e
        return pandas.DataFrame(list(self))


class Result:
    """A compiled scenario: the verified policy of every threshold and its values.

    Thresholds are given to the methods either as a threshold value (``0.6``) that
    was compiled, or by position with ``index=``.
    """

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __repr__(self) -> str:
        return f"<opq.Result {self.scenario}: {self.objective} {self.values} at thresholds {self.thresholds}>"

    @property
    def scenario(self) -> str:
        """The scenario's name (``name/variant`` for a variant)."""
        return self._inner.scenario

    @property
    def objective(self) -> str:
        """``"opacity"`` or ``"transparency"``."""
        return self._inner.objective

    @property
    def thresholds(self) -> List[float]:
        """The task thresholds, in the order compiled."""
        return self._inner.thresholds

    @property
    def values(self) -> List[float]:
        """Per threshold, the objective's value: PH for opacity, PT for transparency."""
        return self._inner.values

    @property
    def task_probabilities(self) -> List[float]:
        """Per threshold, the probability that the policy satisfies the task."""
        return self._inner.task_probabilities

    @property
    def max_task_probability(self) -> float:
        """The largest task probability any policy reaches."""
        return self._inner.max_task_probability

    @property
    def noise(self) -> Rows:
        """The noisy sensors and cameras (gridworlds) or states (explicit scenarios).

        One row per noisy one, as the JSON's ``noise`` lists them: ``kind``
        (``"sensor"``, ``"drone"`` for a drone's camera, or ``"state"``) and ``name``;
        a sensor or camera has ``miss`` (the probability that it overlooks the robot it
        covers) and ``false_alarm`` (that a binary sensor reads ``on`` where the robot
        is not; 0 for precise sensors and cameras); a state has ``emits``, the classes
        entering it may emit (``class``, ``states``, ``silent``, ``probability``), its
        own first. Empty when every observation is exact.
        """
        return Rows(self._inner.noise)

    @property
    def sizes(self) -> Dict[str, Any]:
        """States of the MDP, the automata, the product and its quotient; LP size."""
        return self._inner.sizes

    @property
    def timings(self) -> Dict[str, float]:
        """Milliseconds per stage."""
        return self._inner.timings

    @property
    def warnings(self) -> List[Dict[str, Any]]:
        """The compile's warnings (code, severity, message, help, line, column)."""
        return self._inner.warnings

    def _index(self, threshold: Optional[float], index: Optional[int]) -> int:
        if index is not None:
            if not 0 <= index < len(self.thresholds):
                raise IndexError(f"index {index}: {len(self.thresholds)} thresholds were compiled")
            return index
        if threshold is None:
            if len(self.thresholds) == 1:
                return 0
            raise TypeError(f"give a threshold, one of {self.thresholds}")
        i = self._inner.index_of(float(threshold))
        if i is None:
            raise KeyError(f"threshold {threshold} was not compiled; the thresholds are {self.thresholds}")
        return i

    def summary(self) -> Rows:
        """One row per threshold: threshold, value, task probability."""
        return Rows(
            {"threshold": t, "value": v, "task_probability": p}
            for t, v, p in zip(self.thresholds, self.values, self.task_probabilities)
        )

    def policy(self, threshold: Optional[float] = None, *, index: Optional[int] = None, memory: bool = False) -> Rows:
        """The policy at a threshold as rows.

        By default one row per MDP state the policy reaches, summed over the policy's
        memory: ``mdp_state``, ``occupancy`` (expected visits), ``actions`` (name to
        share of the visits) and ``memory_dependent`` (the choice depends on the
        memory). With ``memory=True`` one row per product state, with what its memory
        means: ``task_state``, ``opaque_state``, ``task_done``, ``task``,
        ``observer_secret`` and ``robot_in`` (the states the observer considers
        possible).
        """
        i = self._index(threshold, index)
        return Rows(self._inner.policy_memory(i) if memory else self._inner.policy(i))

    def frontier(self) -> Dict[str, Any]:
        """The exact trade-off curve between task probability and the objective.

        ``breakpoints`` (task probability, value, and the multipliers' range),
        ``thresholds`` (the compiled ones, on the curve) and ``svg`` (a plot).
        """
        f = self._inner.frontier()
        f["breakpoints"] = Rows(f["breakpoints"])
        f["svg"] = Svg(f["svg"])
        return f

    def render(self, threshold: Optional[float] = None, *, index: Optional[int] = None, format: str = "svg") -> Any:
        """The plan at a threshold as a picture.

        ``format="svg"`` returns :class:`Svg` text (notebooks show it); ``"png"``
        bytes; ``"dot"`` Graphviz text (explicit scenarios). An explicit scenario's SVG
        and PNG need Graphviz's ``dot``.
        """
        i = self._index(threshold, index)
        if format == "svg":
            return Svg(self._inner.render_svg(i))
        if format == "png":
            return self._inner.render_png(i)
        if format == "dot":
            return self._inner.render_dot(i)
        raise ValueError(f"format must be 'svg', 'png' or 'dot', not {format!r}")

    def simulate(self, runs: int = 10000, seed: int = 1) -> Rows:
        """Simulate every threshold's policy ``runs`` times from ``seed``.

        One row per threshold with the simulated frequencies, their 95% intervals and
        the computed values; a disagreement beyond 4 standard errors raises
        :class:`OpqError` (``opq::simulation``).
        """
        return Rows(self._inner.simulate(int(runs), int(seed)))

    def evaluate(self, policy: Union[str, PathLike, "Result"] = "uniform") -> Rows:
        """Evaluate policies exactly on this compile's product MDP.

        ``policy`` is ``"uniform"`` (every enabled choice alike), a policy file's path
        or JSON text (what :meth:`to_json` and ``opq compile --format json`` write), or
        another :class:`Result` of the same scenario. One row per policy: ``threshold``,
        ``opacity``, ``transparency``, ``task_probability``.
        """
        if isinstance(policy, Result):
            return Rows(self._inner.evaluate(policy.to_json(), "<result>"))
        if isinstance(policy, str) and policy == "uniform":
            row = self._inner.evaluate_uniform()
            row["threshold"] = None
            return Rows([row])
        if isinstance(policy, os.PathLike) or (isinstance(policy, str) and not policy.lstrip().startswith("{")):
            path = os.fspath(policy)
            with open(path, encoding="utf-8") as f:
                return Rows(self._inner.evaluate(f.read(), path))
        return Rows(self._inner.evaluate(policy, "<policy>"))

    def to_json(self, timings: bool = False) -> str:
        """The JSON of ``opq compile --format json`` (timings 0 unless asked for)."""
        return self._inner.json(timings)

    def table(self, full: bool = False) -> str:
        """The table of ``opq compile`` (``full``: every product state)."""
        return self._inner.table(full)

    def to_csv(self) -> str:
        """The CSV of ``opq compile --format csv``."""
        return self._inner.csv()

    def to_pandas(self) -> Any:
        """The values per threshold as a ``pandas.DataFrame`` (needs pandas)."""
        return self.summary().to_pandas()

    def _repr_svg_(self) -> Optional[str]:
        try:
            return str(self.render(index=0))
        except OpqError:
            return None
