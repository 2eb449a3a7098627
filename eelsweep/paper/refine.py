"""The local refinement of the paper's two searches (Table III's amplitude and offset ratios).

Each search is a coarse grid (``sweeps/paper/{amplitude,offset}_search.toml``); around
each model's best coarse point a pattern search on a lattice then evaluates the
neighbourhood at step 1, then 0.5 (:data:`SEARCH_REFINE`), one sweep per round into
``DIR/sweeps/<study>_refine/<model>-s<step>-r<round>/``, until the best point stays.
The paper's own answer is evaluated too (``<model>-paper``), so the tables can say how
it scores here.

Why not :mod:`eelsweep.optimize`'s local polish: that is a continuous method (Powell,
Nelder-Mead, ...) over scaled variables, evaluating the points it chooses into one
evaluations table. This refinement is a discrete lattice search whose rounds are plain
sweeps that the tables, figures and claims read per round; expressed through optimize it
would evaluate other points and find other optima, so the reproduction's results would
change. The two answer different questions (the best point of a fine lattice, the paper's
method, against the best point anywhere) and both stay.
"""

from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass
from pathlib import Path

from .studies import ReproduceError

__all__ = [
    "SEARCHES",
    "Refine",
    "SEARCH_REFINE",
    "point_columns",
    "search_objective",
    "in_bounds",
    "scaled_into_box",
    "refine_dir",
    "refine_search",
]

#: The two searches: per-actuator parameter letter, the metric maximised and whether
#: its absolute value is (angular velocity: offsets >= 0 turn clockwise, omega < 0),
#: and the paper's answer in the spec's units (A as ratios of 4 N m, O in N m); the
#: answer's length is the number of actuators searched.
SEARCHES: dict[str, dict] = {
    "amplitude_search": dict(
        letter="A",
        metric="velocity_along_heading_m_s",
        absolute=False,
        paper=(5.0, 5.0, 4.0, 1.0, 1.0),
        bounds=(0.0, 5.0),
    ),
    "offset_search": dict(
        letter="O", metric="angular_velocity_rad_s", absolute=True, paper=(3.5, 5.5, 6.5, 6.5, 3.5), bounds=(0.0, 5.0)
    ),
}

#: Lattice points are rounded to this many decimals, so that a point reached twice (by
#: different rounds, or read back from Parquet) is one key.
_DECIMALS = 6
#: Slack of the bounds test: a point read back at the bound is inside.
_BOUND_SLACK = 1e-9


@dataclass(frozen=True)
class Refine:
    """How a search refines around its best coarse point.

    For each step ``s`` of ``steps`` (with at most ``max_rounds[k]`` rounds), a round
    evaluates the neighbourhood of the current best point ``b`` not yet run:
    ``"product"``, every combination of ``{b_j - s, b_j, b_j + s}`` (clipped to the
    search bounds; up to 3^5 = 243 points), or ``"axes"``, one coordinate at a time
    moved by +-s (up to 10 points). Rounds at a step stop once the best point stays.
    """

    steps: tuple[float, ...]
    max_rounds: tuple[int, ...]
    neighbourhood: str = "product"


#: Refinement of the searches, full size and reduced.
SEARCH_REFINE = {
    "full": Refine(steps=(1.0, 0.5), max_rounds=(3, 1), neighbourhood="product"),
    "reduced": Refine(steps=(1.0,), max_rounds=(1,), neighbourhood="axes"),
}


def point_columns(name: str) -> list[str]:
    """The per-actuator columns of search ``name``, head first: ``A_1..A_5`` or ``O_1..O_5``."""
    info = SEARCHES[name]
    return [f"{info['letter']}_{j}" for j in range(1, len(info["paper"]) + 1)]


def search_objective(df, name: str):
    """The maximised value of each row of a search table (NaN unless it finished ok)."""
    info = SEARCHES[name]
    value = df[info["metric"]].astype(float)
    value = value.abs() if info["absolute"] else value
    return value.where(df["status"] == "ok")


def in_bounds(point, bounds) -> bool:
    return all(bounds[0] - _BOUND_SLACK <= x <= bounds[1] + _BOUND_SLACK for x in point)


def scaled_into_box(point, bounds) -> tuple[float, ...]:
    """``point`` shrunk (same ratio) until its largest entry is within the upper bound."""
    factor = min(1.0, bounds[1] / max(point))
    return tuple(round(x * factor, _DECIMALS) for x in point)


def refine_dir(out, name: str) -> Path:
    """Where the refinement rounds of search ``name`` are: one sweep folder per round."""
    return Path(out) / "sweeps" / f"{name}_refine"


def _point(row, columns) -> tuple[float, ...]:
    return tuple(round(float(row[c]), _DECIMALS) for c in columns)


def _neighbourhood(best, step: float, bounds, kind: str):
    lo, hi = bounds
    clip = lambda v: round(min(max(v, lo), hi), _DECIMALS)  # noqa: E731
    if kind == "product":
        choices = [sorted({clip(b - step), b, clip(b + step)}) for b in best]
        return [tuple(p) for p in itertools.product(*choices)]
    if kind == "axes":
        out = [tuple(best)]
        for j in range(len(best)):
            for d in (-step, step):
                p = list(best)
                p[j] = clip(best[j] + d)
                out.append(tuple(p))
        return list(dict.fromkeys(out))
    raise ReproduceError(f"unknown refine neighbourhood {kind!r}; use 'product' or 'axes'")


def _refine_spec(doc: dict, name: str, model: str, tag: str, points, what: str):
    """A spec running ``points`` (ratio tuples) with the coarse spec's base, for one model."""
    from ..sweep import spec_from_dict

    columns = point_columns(name)
    sub = copy.deepcopy(doc)
    sub["sweep"] = {"name": f"{name}_refine_{tag}", "description": f"{name}: {what} ({model})"}
    sub["base"]["model"] = model
    sub["axes"] = [{"label": "points", "cases": [{c: float(v) for c, v in zip(columns, p)} for p in points]}]
    return spec_from_dict(sub, f"{name}_refine_{tag}")


def refine_search(name: str, coarse_spec, coarse_df, *, models, refine: Refine, run, say) -> None:
    """Refine search ``name`` around each model's best coarse point (see :class:`Refine`).

    ``run(spec, tag)`` runs (or resumes) one round's sweep into ``refine_dir(out, name) /
    tag`` and returns its table; ``say(text)`` reports progress.
    """
    info = SEARCHES[name]
    columns = point_columns(name)
    bounds = info["bounds"]
    doc = coarse_spec.doc

    def record(seen, df):
        for (_, r), v in zip(df.iterrows(), search_objective(df, name)):
            seen[_point(r, columns)] = v

    for model in models:
        seen = {}
        record(seen, coarse_df[coarse_df["model"] == model])
        # The paper's answer as given, and scaled into the search box (same ratio), so the
        # table can say how it scores here; a point outside the box never counts as best.
        paper = tuple(float(x) for x in info["paper"])
        points = list(dict.fromkeys([scaled_into_box(paper, bounds), paper]))
        todo = [p for p in points if p not in seen]
        if todo:
            record(
                seen,
                run(_refine_spec(doc, name, model, f"{model}-paper", todo, "the paper's answer"), f"{model}-paper"),
            )
        for step, max_rounds in zip(refine.steps, refine.max_rounds):
            for rnd in range(1, max_rounds + 1):
                scored = {p: v for p, v in seen.items() if v == v and in_bounds(p, bounds)}
                if not scored:
                    say(f"  {name} {model}: no coarse point finished ok; nothing to refine")
                    break
                best = max(scored, key=scored.get)
                todo = [p for p in _neighbourhood(best, step, bounds, refine.neighbourhood) if p not in seen]
                if not todo:
                    break
                tag = f"{model}-s{step:g}-r{rnd}"
                spec = _refine_spec(
                    doc, name, model, tag, todo, f"refinement round {rnd} at step {step:g} around {list(best)}"
                )
                record(seen, run(spec, tag))
                new_best = max((p for p, v in seen.items() if v == v and in_bounds(p, bounds)), key=lambda p: seen[p])
                say(
                    f"  {name} {model} step {step:g} round {rnd}: {len(todo)} points, best {list(new_best)} "
                    f"= {seen[new_best]:.4g}"
                )
                if new_best == best:
                    break
