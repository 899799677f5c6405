"""The paper's sensor comparison (its Table III) on the power plant, as a function.

The notebook docs/sensor_study.ipynb runs :func:`sensor_study` and plots it; the test
suite runs the same function and checks its numbers.
"""

from __future__ import annotations

from typing import Iterable, List, Optional, Sequence, Tuple

from . import Rows, Scenario, compile, load

#: The arrangements compared: (label, variant of examples/power_plant.opq or None for
#: the plant as declared, what is taken away).
ARRANGEMENTS: Tuple[Tuple[str, Optional[str], Sequence[str]], ...] = (
    ("all sensors and the drone", None, ()),
    ("without the drone", "no_drone", ("d1",)),
    ("without sensor 3", "no_sensor3", ("s3",)),
    ("without the drone and sensor 3", "no_drone_no_sensor3", ("d1", "s3")),
)


def with_variant(scenario: Scenario, name: str, without: Iterable[str]) -> Scenario:
    """The scenario with one more variant, ``variant NAME { without ... }``, unless it
    has one of that name already."""
    if name in scenario.variants():
        return scenario
    text = scenario.source.rstrip("\n") + f"\n\nvariant {name} {{ without {' '.join(without)} }}\n"
    return load(text, name=scenario.name)


def sensor_study(scenario: Scenario, thresholds: Sequence[float] = (0.4, 0.6, 0.7, 0.8, 0.95)) -> Rows:
    """The largest opacity per task threshold with each arrangement of the observer's
    sensors: one row per (arrangement, threshold)."""
    for _, variant, without in ARRANGEMENTS:
        if variant is not None:
            scenario = with_variant(scenario, variant, without)
    rows: List[dict] = []
    for label, variant, _ in ARRANGEMENTS:
        r = compile(scenario, thresholds=list(thresholds), variant=variant)
        for t, v, p in zip(r.thresholds, r.values, r.task_probabilities):
            rows.append({"arrangement": label, "variant": variant, "threshold": t, "opacity": v, "task_probability": p})
    return Rows(rows)
