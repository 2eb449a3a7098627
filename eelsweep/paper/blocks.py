"""The generated blocks of REPRODUCTION.md (:mod:`eelsweep.docblocks`), from a finished run.

``eelsweep reproduce --doc docs/REPRODUCTION.md`` rewrites them: ``run`` (revisions, wall
time, machine load), ``studies`` (cases, ok and steady per study), ``claims`` (one row
a claim, both models' findings and verdicts), ``criteria``, ``brake`` (the brake-length
study), ``layouts`` (the layout study) and, against a run with another ``--layout``,
``layout-change``; against a run with other ``--set`` overrides (the water's inertia,
``--set added_mass_coefficient=1``), ``override-change``: per claim and model both runs'
verdicts, the numbers that decide them and the rankings. Only a full-size run writes the
run's own blocks (a reduced run's numbers are not the reproduction);
:func:`comparison_blocks` also sets two reduced runs side by side, and says so.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .brake import SCHEDULE_BRAKE_S, zero_crossing
from .checks import fmt
from .refine import refine_dir
from .studies import MODELS, RECORD_FILE, ReproduceError

__all__ = ["reproduction_blocks", "comparison_blocks"]


def reproduction_blocks(out, baseline=None, compare=None) -> dict[str, str]:
    """The generated blocks of REPRODUCTION.md (:mod:`eelsweep.docblocks`) from a finished
    full run in ``out``: ``run`` (revisions, wall time, machine load), ``studies`` (cases,
    ok and steady per study), ``claims`` (one row a
    claim, both models' findings and verdicts), ``criteria``, ``brake`` (the brake-length
    study) and ``layouts`` (the layout study); with ``baseline``, the output of a run with
    another layout (``--layout``), also ``layout-change``: every claim's verdicts in both;
    with ``compare``, a run with other overrides (``--set``), ``override-change``
    (:func:`comparison_blocks`).
    """
    import pandas as pd

    out = Path(out)
    record, claims = _finished_run(out)
    if record.get("reduced"):
        raise ReproduceError(f"{out} holds a reduced run; REPRODUCTION.md is written from a full run only")
    blocks = {
        "run": _run_block(record, out),
        "studies": _studies_block(out, record["studies"]),
        "claims": _claims_block(claims),
        "criteria": _criteria_block(claims),
        "brake": _brake_block(pd.read_csv(out / "tables" / "demo2_brake.csv")),
        "layouts": _layouts_block(pd.read_csv(out / "tables" / "actuator_layouts.csv")),
    }
    return {**blocks, **comparison_blocks(out, baseline=baseline, compare=compare)}


def comparison_blocks(out, *, baseline=None, compare=None) -> dict[str, str]:
    """The blocks that set the run in ``out`` beside another: ``layout-change`` against
    ``baseline`` (a run with another ``--layout``: every claim's verdicts in both) and
    ``override-change`` against ``compare`` (a run with other ``--set`` overrides, e.g.
    the water's inertia: per claim and model the verdicts, the numbers that decide them
    and the rankings side by side). The runs must be of one size; two reduced runs give a
    block that says it is reduced (the machinery checked, not the paper's numbers).
    """
    runs = {"out": _finished_run(out)}
    for key, other in (("baseline", baseline), ("compare", compare)):
        if other is not None:
            runs[key] = _finished_run(other)
            if runs[key][0].get("reduced", False) != runs["out"][0].get("reduced", False):
                size = lambda r: "a reduced run" if r.get("reduced") else "a full-size run"  # noqa: E731
                raise ReproduceError(
                    f"{other} holds {size(runs[key][0])}, {out} {size(runs['out'][0])}: compare runs of one size"
                )
    (record, claims), blocks = runs["out"], {}
    if "baseline" in runs:
        blocks["layout-change"] = _change_block(claims, runs["baseline"][1], record, runs["baseline"][0])
    if "compare" in runs:
        for d, c in ((out, claims), (compare, runs["compare"][1])):
            if "deciding" not in c:
                raise ReproduceError(
                    f"{d}/tables/claims.csv has no deciding numbers (an older eelsweep wrote it): rerun eelsweep "
                    f"reproduce --out {d} with the options it ran with (reproduce.json) to rewrite its tables"
                )
        blocks["override-change"] = _override_block(claims, runs["compare"][1], record, runs["compare"][0])
    return blocks


def _finished_run(out) -> tuple[dict, object]:
    """The run record and the claims table of a reproduction."""
    import pandas as pd

    out = Path(out)
    if not (out / "tables" / "claims.csv").is_file():
        raise ReproduceError(
            f"{out}: no finished reproduction there (no tables/claims.csv): run eelsweep reproduce first"
        )
    record = json.loads((out / RECORD_FILE).read_text(encoding="utf-8"))
    return record, pd.read_csv(out / "tables" / "claims.csv", keep_default_na=False)


def _revision(record: dict) -> str:
    git = record.get("git", {})
    rev = git.get("git_revision", "")[:7] or "unknown"
    return f"`{rev}`" + (" (with uncommitted changes)" if git.get("git_dirty") == "true" else "")


def _sweep_revisions(out: Path) -> str:
    """The revisions the sweeps of ``out`` were computed at (from their Parquet metadata)."""
    import pyarrow.parquet as pq

    revs = set()
    for part in (out / "sweeps").rglob("*.parquet"):
        if any(p.startswith(("_", ".")) for p in part.relative_to(out).parts):
            continue  # sidecars and quarantined files are not results
        meta = json.loads((pq.read_schema(part).metadata or {}).get(b"eelsweep", b"{}"))
        rev = meta.get("git_revision", "")[:7] or "unknown"
        revs.add(rev + (" (with uncommitted changes)" if meta.get("git_dirty") == "true" else ""))
    return ", ".join(f"`{r}`" for r in sorted(revs)) or "none"


def _studies_block(out: Path, studies) -> str:
    """Per study: cases, how they ended, and how many reached a steady state."""
    from ..docblocks import markdown_table
    from ..sweep import load

    rows = []
    for name in studies:
        dirs = [out / "sweeps" / name, *sorted(refine_dir(out, name).glob("*"))]
        frames = [load(d) for d in dirs if d.is_dir()]
        n = sum(len(f) for f in frames)
        ok = sum(int((f["status"] == "ok").sum()) for f in frames)
        steady = sum(int(f["steady"].fillna(False).astype(bool).sum()) for f in frames)
        rows.append([name, n, f"{ok} ({100 * ok / n:.0f} %)", f"{steady} ({100 * steady / n:.0f} %)"])
    return markdown_table(["study", "cases (refinements included)", "ok", "steady"], rows) + (
        "\n\nDemo cases are never steady: their segments are shorter than the start-up."
    )


def _computing_run(record: dict) -> dict:
    """The run that computed the sweeps: the last one that started from an empty output
    directory (a record without the flag counts as one if it is the oldest)."""
    runs = [*record.get("history", []), {k: v for k, v in record.items() if k != "history"}]
    fresh = [r for r in runs if r.get("fresh_start", r is runs[0])]
    return fresh[-1] if fresh else runs[0]


def _run_block(record: dict, out: Path) -> str:
    tables_at = _revision(record)
    record = _computing_run(record)
    load = record.get("load_average_start")
    stages = ", ".join(f"{k} {v:.0f} s" for k, v in record["timings_s"].items())
    return (
        f"Sweeps computed at revision {_sweep_revisions(out)}; tables, claims and figures written at "
        f"{tables_at}. The computing run started {record['started_utc']}: "
        f"**{record['total_s'] / 60:.0f} min ({record['total_s']:.0f} s) wall** with `--jobs {record['jobs']}` "
        f"({record['backend']}) on {record.get('cpus', '?')} cores"
        f"{', from an empty output directory' if record.get('fresh_start') else ', resuming earlier results'}, "
        f"actuator layout `{record.get('actuator_layout', 'authors')}`"
        + "".join(f", `--set {k}={v}`" for k, v in record.get("overrides", {}).items() if k != "actuator_layout")
        + (f", load average {load[0]:.2f} at the start (a machine shared with other work)" if load else "")
        + f". Stages: {stages}."
    )


def _claim_order(claims) -> list[str]:
    return list(dict.fromkeys(claims["claim"]))


def _claims_block(claims) -> str:
    from ..docblocks import markdown_table

    rows = []
    for k, cid in enumerate(_claim_order(claims), 1):
        c = claims[claims["claim"] == cid].set_index("model")
        get = lambda m, col: c.loc[m, col] if m in c.index else "not run"  # noqa: E731
        first = c.iloc[0]
        rows.append(
            [
                k,
                cid,
                first["paper"],
                get("corotational", "finding"),
                get("linear", "finding"),
                f"{get('corotational', 'verdict')} / {get('linear', 'verdict')}",
                first["figure"],
            ]
        )
    return markdown_table(
        ["#", "claim", "the paper says", "corotational", "linear", "verdict (corot. / linear)", "figure"], rows
    )


def _criteria_block(claims) -> str:
    crit = dict(zip(claims["claim"], claims["criterion"]))
    return "\n".join(f"- **{cid}**: {crit[cid]}" for cid in _claim_order(claims))


def _change_block(claims, base, record: dict, base_record: dict) -> str:
    from ..docblocks import markdown_table

    def verdicts(df, cid):
        return " / ".join(_cell(df, cid, m, "verdict", "n/a") for m in MODELS)

    rows = []
    for k, cid in enumerate(_claim_order(claims), 1):
        now, before = verdicts(claims, cid), verdicts(base, cid)
        rows.append([k, cid, now, before, _changed(now, before)])
    header = [
        f"layout `{record.get('actuator_layout', 'authors')}` ({_revision(record)})",
        f"layout `{base_record.get('actuator_layout', '?')}` ({_revision(base_record)})",
    ]
    n_changed = sum(1 for r in rows if r[4])
    return (
        markdown_table(["#", "claim", *header, ""], rows)
        + f"\n\n{n_changed} of {len(rows)} claims change verdict in at least one model (verdicts corot. / linear)."
    )


def _cell(claims, cid: str, model: str, column: str, missing: str = "not run") -> str:
    """One claim's ``column`` for one model of a claims table (``missing`` if not run)."""
    c = claims[(claims["claim"] == cid) & (claims["model"] == model)]
    return str(c[column].iloc[0]) if len(c) else missing


def _changed(a: str, b: str, word: str = "changed") -> str:
    return "" if a == b else f"**{word}**"


def _settings(record: dict) -> dict:
    """The parameters a run overrode (its layout always among them)."""
    return {"actuator_layout": record.get("actuator_layout", "authors"), **record.get("overrides", {})}


def _labels(a: dict, b: dict) -> tuple[str, str]:
    """Two runs named by the settings in which they differ (a parameter a run did not
    override at its default), e.g. ``added_mass_coefficient = 0`` and ``... = 1``."""
    from ..sweep.params import lookup

    sa, sb = _settings(a), _settings(b)

    def value(s, k):
        v = s.get(k, lookup(k).default if lookup(k) else None)
        return f"{v:g}" if isinstance(v, float) else str(v)

    keys = [k for k in dict.fromkeys([*sa, *sb]) if value(sa, k) != value(sb, k)]
    if not keys:
        return "this run", "the other run"
    return tuple(", ".join(f"{k} = {value(s, k)}" for k in keys) for s in (sa, sb))


def _override_block(claims, other, record: dict, other_record: dict) -> str:
    """Per claim and model: both runs' verdicts and deciding numbers; then the rankings."""
    from ..docblocks import markdown_table

    la, lb = _labels(record, other_record)
    models = [m for m in (*MODELS, "-") if m in set(claims["model"]) | set(other["model"])]
    rows, rankings, kept = [], [], 0
    for k, cid in enumerate(_claim_order(claims), 1):
        same = True
        for m in models:
            va, vb = _cell(claims, cid, m, "verdict"), _cell(other, cid, m, "verdict")
            if va == vb == "not run":
                continue
            same &= va == vb
            rows.append([k, cid, m, va, vb, _cell(claims, cid, m, "deciding"), _cell(other, cid, m, "deciding")])
            rows[-1].append(_changed(va, vb))
            ra, rb = _cell(claims, cid, m, "ranking", ""), _cell(other, cid, m, "ranking", "")
            if ra or rb:
                rankings.append([k, cid, m, ra or "not run", rb or "not run", _ranking_change(ra, rb)])
        kept += same
    reduced = record.get("reduced") and (
        "**Reduced runs** (`--reduced`: tiny grids, 4 s runs): the numbers check the comparison, not the "
        "paper's claims; two full-size runs rewrite this block.\n\n"
    )
    head = ["#", "claim", "model", f"verdict, {la}", f"verdict, {lb}", f"deciding numbers, {la}"]
    head += [f"deciding numbers, {lb}", ""]
    n_same = sum(1 for r in rankings if not r[-1])
    n_top = sum(1 for r in rankings if r[-1] == _TOP_KEPT)
    return (
        (reduced or "")
        + f"Runs compared: {la}, its tables written at {_revision(record)}; {lb}, at {_revision(other_record)}.\n\n"
        + markdown_table(head, rows)
        + f"\n\n{kept} of {len(_claim_order(claims))} claims keep their verdict in every model.\n\n"
        + "Rankings (actuators numbered from the head, by their effect when failed, largest first; the best "
        "ratio per largest entry; the recommended design's rank among the designs):\n\n"
        + markdown_table(["#", "claim", "model", la, lb, ""], rankings)
        + f"\n\n{n_same} of {len(rankings)} rankings (claim and model) are the same in both runs, and {n_top} more "
        "keep what comes first (the most important actuator of each case) with the order below it changed."
    )


#: A ranking whose first places stay while the order below them changes.
_TOP_KEPT = "first kept, below reordered"


def _ranking_change(a: str, b: str) -> str:
    """How a ranking changed between runs: not at all (empty), only below the first place
    of each of its orders ("fwd 3 > 2 > ...; rev ..."), or in what comes first."""
    if a == b:
        return ""

    def firsts(r):
        return [part.split(" > ")[0] for part in r.split("; ")]

    return _TOP_KEPT if " > " in a and firsts(a) == firsts(b) else "**reordered**"


def _brake_block(b) -> str:
    from ..docblocks import markdown_table

    rows = []
    for model, g in b.groupby("model", sort=False):
        g = g.sort_values("brake_s")
        table_vi = g[np.isclose(g["brake_s"], SCHEDULE_BRAKE_S)].iloc[0]
        closest = g.iloc[int(np.argmin(np.abs(g["u_after_brake_m_s"].to_numpy())))]
        zero = zero_crossing(g)
        rows.append(
            [
                model,
                fmt(zero, 3) if zero == zero else "no zero crossing in the range",
                f"{fmt(closest['brake_s'], 3)} s: {fmt(closest['u_after_brake_m_s'])} m/s, "
                f"drift {fmt(closest['drift_m'], 2)} m",
                f"{fmt(table_vi['u_after_brake_m_s'])} m/s, drift {fmt(table_vi['drift_m'], 2)} m, "
                f"{fmt(table_vi['u_final_m_s'])} m/s at 30 s",
            ]
        )
    header = [
        "model",
        "brake ending at rest (s, interpolated zero crossing)",
        "closest run of the study",
        f"Table VI's {SCHEDULE_BRAKE_S} s brake: end speed, drift, final",
    ]
    return markdown_table(header, rows) + (
        f"\n\nBrake durations tried: {fmt(b['brake_s'].min(), 3)} to {fmt(b['brake_s'].max(), 3)} s "
        f"({b['brake_s'].nunique()} values, Table VI's {SCHEDULE_BRAKE_S} s among them); speeds are cycle-averaged, "
        "along the heading."
    )


def _layouts_block(t) -> str:
    """One row per layout and model variant: straight velocity and turning omega / radius
    for both gait sets, and the Demo 2 end-of-brake speed ("*": not steady at the end)."""
    from ..docblocks import markdown_table

    def cell(r, turning):
        mark = "" if str(r["steady"]).lower() == "true" else "*"
        if not turning:
            return f"{fmt(r['velocity_m_s'])}{mark}"
        radius = "straight" if not np.isfinite(r["radius_m"]) else f"{fmt(r['radius_m'])} m"
        return f"{fmt(r['omega_rad_s'])}{mark} / {radius}"

    gaits = list(dict.fromkeys(t["gait"]))
    rows = []
    for (layout, model, frame), g in t.groupby(["actuator_layout", "model", "frame"], sort=False):
        by_gait = g.set_index("gait")
        label = model + (" (authors' published frame)" if frame == "authors_published" else "")
        rows.append(
            [
                layout,
                label,
                *(cell(by_gait.loc[name], "turning" in name) for name in gaits),
                fmt(g["demo2_u_after_brake_m_s"].iloc[0]),
            ]
        )
    header = [f"{name}: {'omega (rad/s) / radius' if 'turning' in name else 'velocity (m/s)'}" for name in gaits]
    header = ["layout", "model", *header, f"Demo 2: velocity as the {SCHEDULE_BRAKE_S} s brake ends (m/s)"]
    return markdown_table(header, rows) + "\n\n\\* not steady by the end of the run."
