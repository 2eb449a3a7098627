"""The worked study of docs/SENSITIVITY.md: Morris screening, then Sobol' on the survivors.

    python sweeps/sensitivity/study.py --jobs 2                          # prints the blocks
    python sweeps/sensitivity/study.py --jobs 2 --doc docs/SENSITIVITY.md   # rewrites its blocks
    python sweeps/sensitivity/study.py --jobs 2 --durations 20,30,60 --doc docs/SENSITIVITY.md
                                            # only the duration check (Morris at each duration)

Stages (each resumable, into ``OUT/<name>``):

1. ``morris.toml``: Morris screening of the 14 variables for five outputs.
2. Survivors: per gait, the variables whose mu* reaches ``--keep`` (10 %) of the largest
   mu* of some output of that gait (``speed_m_s`` and the cost of transport, as it is and
   as its logarithm, at C_O = 0; the turning radius and its logarithm at C_O = 1), at
   least ``--min-survivors`` of them (the next by mu* otherwise).
3. Sobol' on each gait's survivors, the others fixed at the paper's values (``[base]``),
   ``--n-straight`` / ``--n-turning`` base samples (powers of 2), from the Morris spec's
   own distributions.
4. Convergence: the same estimators on the first N/8, N/4, N/2 base samples (a prefix of
   a Sobol' design is the design of that size), to state the sample size that resolves
   the top five.
"""

from __future__ import annotations

import argparse
import copy
import math
import os
import time
import tomllib
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
STRAIGHT = ("speed_m_s", "cost_of_transport", "log(cost_of_transport)")
TURN = ("turning_radius_m@turn", "log(turning_radius_m)@turn")
#: The paper's degradation conclusion, as actuator groups (1 = head).
FRONT, BACK = ("A_1", "A_2"), ("A_4", "A_5")


def _fmt(v, digits=3) -> str:
    return "nan" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}g}"


def morris_doc() -> dict:
    return tomllib.loads((HERE / "morris.toml").read_text(encoding="utf-8"))


def survivors(indices, outputs, keep: float, minimum: int) -> list[str]:
    """Variables whose mu* reaches ``keep`` x the largest mu* of one of ``outputs``."""
    share = {}
    for output in outputs:
        b = indices[(indices["output"] == output) & (indices["status"] == "ok")]
        if b.empty:
            continue
        top = b["mu_star"].max()
        for name, mu in zip(b["variable"], b["mu_star"]):
            share[name] = max(share.get(name, 0.0), mu / top if top > 0 else 0.0)
    ranked = sorted(share, key=lambda n: -share[n])
    chosen = [n for n in ranked if share[n] >= keep]
    return ranked[: max(len(chosen), minimum)]


def sobol_doc(morris: dict, names: list[str], outputs, n: int, name: str) -> dict:
    doc = copy.deepcopy(morris)
    doc["sensitivity"].update(
        name=name,
        method="sobol",
        n=n,
        outputs=list(outputs),
        description=f"Sobol' indices of the Morris survivors for {', '.join(outputs)}",
    )
    doc["sensitivity"].pop("num_levels", None)
    doc["variables"] = {k: v for k, v in morris["variables"].items() if k in names}
    if not any("@" in o for o in outputs):
        doc.pop("scenarios", None)
    return doc


def convergence(result, sizes) -> dict:
    """``{output: {n: resolved ranks}}`` from prefixes of the Sobol' design of ``result``."""
    from eelsweep.sensitivity import sensitivity_spec_from_dict
    from eelsweep.sensitivity.report import indices_frame, resolved_ranks
    from eelsweep.sensitivity.run import SensitivityResult, analyse, draw_samples, evaluation_spec
    from eelsweep.sweep import load

    table = load(result.out_dir / "cases")
    by_id = {r["case_id"]: r for r in table.to_dict("records")}
    out = {o.label: {} for o in result.spec.outputs}
    for n in sizes:
        doc = copy.deepcopy(result.spec.doc)
        doc["sensitivity"]["n"] = n
        spec = sensitivity_spec_from_dict(doc)
        samples = draw_samples(spec)
        rows = {c.index: by_id[c.case_id] for c in evaluation_spec(spec, samples).cases()}
        sub = SensitivityResult(
            result.out_dir, spec, samples, result.sweep, analyse(spec, samples, rows), None, None, ""
        )
        frame = indices_frame(sub)
        for a in sub.analyses:
            out[a.output.label][n] = resolved_ranks(frame, a.output.label) if a.status == "ok" else None
    return out


def needed_n(result, output: str, ranks: int = 5) -> tuple[int | None, list]:
    """The base samples N at which ranks 1..``ranks`` of ``output`` would be resolved.

    Each pair (k, k + 1) is resolved once the half-width of the bootstrap interval of
    ``ST_k - ST_k+1`` falls below their gap; that half-width shrinks as 1 / sqrt(N), so
    the pair needs ``N x (half / gap)^2``. Returns the largest over the pairs (None if a
    gap is 0) and the pairs' ``(k, gap, half)``.
    """
    from scipy.stats import norm

    a = next(x for x in result.analyses if x.output.label == output)
    st = np.asarray(a.indices["ST"])
    boot = np.asarray(a.indices["ST_conf_all"])
    order = np.argsort(-st, kind="stable")
    z = norm.ppf(0.5 + result.spec.conf_level / 2)
    pairs, worst = [], 0.0
    for k in range(min(ranks, len(order) - 1)):
        i, j = order[k], order[k + 1]
        gap, half = st[i] - st[j], z * np.std(boot[:, i] - boot[:, j], ddof=1)
        pairs.append((k + 1, gap, half))
        if gap <= 0:
            return None, pairs
        worst = max(worst, result.spec.n * (half / gap) ** 2)
    return int(math.ceil(worst)), pairs


def morris_block(result, keep, straight, turn) -> str:
    from eelsweep.docblocks import markdown_table
    from eelsweep.sweep import load

    df = result.indices
    cases = load(result.out_dir / "cases")
    steady = cases.groupby(cases["c_o"] == 1.0)["steady"].mean()
    lines = [
        f"{len(result.samples.X)} samples ({result.spec.n} trajectories of {len(result.spec.variables) + 1}) per "
        f"gait, {result.sweep.n_cases} simulations; {100 * steady.get(False, math.nan):.0f} % of the straight "
        f"and {100 * steady.get(True, math.nan):.0f} % of the turning runs reached the strict steady state "
        "within the run (an output is the mean over the settled window after min_time_s, or over the last cycles, "
        "at least nine, of a run that has not settled).",
        "",
    ]
    outputs = [a.output.label for a in result.analyses]
    names = list(result.spec.names)
    header = ["variable", *[f"{o} mu* (rank)" for o in outputs]]
    rows = []
    for name in names:
        cells = [f"`{name}`"]
        for o in outputs:
            b = df[(df["output"] == o) & (df["variable"] == name)].iloc[0]
            cells.append(
                f"{_fmt(b['mu_star'])} ± {_fmt(b['mu_star_conf'], 2)} ({b['rank']})"
                if b["status"] == "ok"
                else b["status"]
            )
        rows.append(cells)
    lines.append(markdown_table(header, rows))
    notes = [f"{a.output.label}: {a.reason}" for a in result.analyses if a.reason]
    if notes:
        lines += ["", "Failed samples: " + "; ".join(notes) + " (each listed in `failures.csv`)."]
    lines += [
        "",
        f"Survivors (mu* at least {keep:.0%} of an output's largest): straight gait "
        + ", ".join(f"`{n}`" for n in straight)
        + "; turning gait "
        + ", ".join(f"`{n}`" for n in turn)
        + ".",
    ]
    return "\n".join(lines)


def sobol_block(result, conv) -> str:
    from eelsweep.docblocks import markdown_table
    from eelsweep.sensitivity.report import resolved_ranks

    df = result.indices
    spec = result.spec
    lines = [
        f"`{spec.name}`: {len(spec.variables)} variables, N = {spec.n} base samples, "
        f"{len(result.samples.X)} samples per gait ({spec.n} x ({len(spec.variables)} + 2)), "
        f"{result.sweep.n_cases} simulations; {spec.conf_level:.0%} bootstrap intervals ({spec.num_resamples} "
        "resamples).",
        "",
    ]
    for a in result.analyses:
        o = a.output.label
        if a.status != "ok":
            lines += [f"**{o}**: {a.status}: {a.reason}", ""]
            continue
        b = df[(df["output"] == o) & (df["variable_2"].fillna("") == "")].sort_values("rank")
        k = resolved_ranks(df, o)
        sizes = ", ".join(f"N = {n}: {conv[o][n]}" for n in sorted(conv[o]))
        need, pairs = needed_n(result, o)
        need_text = (
            f"resolving the first five needs N = {need}"
            + (
                f" (about {2 ** math.ceil(math.log2(need))} as a power of 2, "
                f"{2 ** math.ceil(math.log2(need)) * (len(spec.variables) + 2)} runs)"
                if need > spec.n
                else ", reached"
            )
            if need
            else "a gap among the first five is 0"
        )
        gaps = "; ".join(f"{r}-{r + 1}: gap {g:.3f}, ± {h:.3f}" for r, g, h in pairs)
        lines.append(
            f"**{o}** ({a.n_groups_used} of {a.n_groups} blocks{'; ' + a.reason if a.reason else ''}): the "
            f"intervals resolve the first {k} rank(s) (by prefix of the design: {sizes}); {need_text}, "
            f"from the ST differences of neighbouring ranks and their paired intervals ({gaps}), which "
            "shrink as 1/sqrt(N)."
        )
        lines.append("")
        rows = [
            [
                r["rank"],
                f"`{r['variable']}`",
                f"{_fmt(r['S1'])} ± {_fmt(r['S1_conf'], 2)}",
                f"{_fmt(r['ST'])} ± {_fmt(r['ST_conf'], 2)}",
                "yes" if r["separated"] else "no",
            ]
            for r in b.to_dict("records")
        ]
        lines += [markdown_table(["rank", "variable", "S1", "ST", "separated from next"], rows), ""]
    return "\n".join(lines).rstrip()


def degradation_block(straight, turn) -> str:
    """The paper's conclusion (front actuators for speed, back ones for turning) against ST."""

    def total(result, output, names):
        df = result.indices
        b = df[(df["output"] == output) & (df["variable"].isin(names))]
        return float(b["ST"].sum()), [n for n in names if n in set(b["variable"])]

    lines = []
    for result, output in (
        (straight, "speed_m_s"),
        (straight, "log(cost_of_transport)"),
        (turn, "turning_radius_m@turn"),
        (turn, "log(turning_radius_m)@turn"),
    ):
        if result is None:
            continue
        front, fn = total(result, output, FRONT)
        back, bn = total(result, output, BACK)
        more = "front" if front > back else "back"
        lines.append(
            f"- `{output}`: ST of the front amplitudes ({', '.join(fn) or 'none survived'}) {front:.3f}, of "
            f"the back ones ({', '.join(bn) or 'none survived'}) {back:.3f}: the {more} actuators matter more."
        )
    if turn is not None:
        df = turn.indices
        off = df[(df["output"] == "log(turning_radius_m)@turn") & df["variable"].str.startswith("O_")]
        if not off.empty:
            lines.append(
                "- offsets for `log(turning_radius_m)@turn`: "
                + ", ".join(
                    f"`{r['variable']}` ST {r['ST']:.3f}" for r in off.sort_values("variable").to_dict("records")
                )
                + "."
            )
    return "\n".join(lines)


def durations_block(out: Path, durations, jobs: int) -> str:
    """Morris at each duration (min_time = half of it): the top five of every output."""
    from eelsweep.docblocks import markdown_table
    from eelsweep.sensitivity import run_sensitivity, sensitivity_spec_from_dict
    from eelsweep.sweep import load

    tops, cost, ran, revs = {}, {}, {}, set()
    for d in durations:
        doc = morris_doc()
        doc["base"]["duration"] = d
        doc["base"]["metrics"]["min_time_s"] = d / 2
        doc["sensitivity"]["name"] = f"paper_robot_morris_{d:g}s"
        r = run_sensitivity(sensitivity_spec_from_dict(doc), out / f"morris_{d:g}s", jobs=jobs)
        cases = load(out / f"morris_{d:g}s" / "cases")
        cost[d] = float(cases["wall_time_s"].mean())
        revs.add((cases.attrs["eelsweep"].get("git_revision") or "unknown")[:7])
        ran[d] = (r.sweep.n_run, r.sweep.n_cases)
        df = r.indices
        for a in r.analyses:
            b = df[df["output"] == a.output.label].sort_values("rank")
            tops.setdefault(a.output.label, {})[d] = list(b["variable"][:5]) if a.status == "ok" else None
    rows = []
    for o, by_d in tops.items():
        longest = by_d[max(durations)]
        cells = [o]
        for d in durations:
            top = by_d[d]
            if top is None:
                cells.append("refused")
                continue
            same = len(set(top) & set(longest or []))
            cells.append(f"{', '.join(top)} ({same}/5 of the {max(durations):g} s top five)")
        rows.append(cells)
    return (
        markdown_table(["output", *[f"{d:g} s: Morris top five by mu*" for d in durations]], rows)
        + "\n\nMean time per case (simulation and metrics, in a worker): "
        + ", ".join(f"{d:g} s runs {cost[d]:.3f} s" for d in durations)
        + f"; {sum(n for n, _ in ran.values())} of {sum(c for _, c in ran.values())} simulations run by this call; "
        f"simulated at revision {', '.join(f'`{r}`' for r in sorted(revs))}, ranked at `{_head()}`."
    )


def _head() -> str:
    """The revision of the checkout this script analyses with (``+`` if files differ)."""
    import subprocess

    def git(*a):
        return subprocess.run(["git", "-C", str(HERE), *a], capture_output=True, text=True).stdout.strip()

    rev = git("rev-parse", "--short=7", "HEAD") or "unknown"
    return rev + (" with uncommitted changes" if git("status", "--porcelain", "--untracked-files=no") else "")


def main(argv=None) -> int:
    from eelsweep.docblocks import fill_file
    from eelsweep.sensitivity import run_sensitivity, sensitivity_spec_from_dict

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/sensitivity")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--n-straight", type=int, default=512, help="Sobol' base samples at C_O = 0 (a power of 2)")
    ap.add_argument("--n-turning", type=int, default=256, help="Sobol' base samples at C_O = 1 (a power of 2)")
    ap.add_argument("--keep", type=float, default=0.1, help="survivor threshold, a share of the largest mu*")
    ap.add_argument("--min-survivors", type=int, default=6)
    ap.add_argument("--durations", help="only the duration check: comma-separated durations (s)")
    ap.add_argument("--doc", help="a Markdown file whose generated blocks are rewritten")
    args = ap.parse_args(argv)
    out = Path(args.out)
    blocks = {}
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    if args.durations:
        durations = [float(d) for d in args.durations.split(",")]
        blocks["durations"] = durations_block(out, durations, args.jobs)
    else:
        morris = run_sensitivity(HERE / "morris.toml", out / "morris", jobs=args.jobs)
        straight_names = survivors(morris.indices, STRAIGHT, args.keep, args.min_survivors)
        turn_names = survivors(morris.indices, TURN, args.keep, args.min_survivors)
        blocks["morris"] = morris_block(morris, args.keep, straight_names, turn_names)
        results = {}
        for gait, names, outputs, n in (
            ("straight", straight_names, STRAIGHT, args.n_straight),
            ("turning", turn_names, TURN, args.n_turning),
        ):
            doc = sobol_doc(morris_doc(), names, outputs, n, f"paper_robot_sobol_{gait}")
            res = run_sensitivity(
                sensitivity_spec_from_dict(doc, f"study.py ({gait})"), out / f"sobol_{gait}", jobs=args.jobs
            )
            conv = convergence(res, [n // 8, n // 4, n // 2, n])
            blocks[f"sobol_{gait}"] = sobol_block(res, conv)
            results[gait] = res
        blocks["degradation"] = degradation_block(results["straight"], results["turning"])
        n_sims = morris.sweep.n_cases + sum(r.sweep.n_cases for r in results.values())
        ran = morris.sweep.n_run + sum(r.sweep.n_run for r in results.values())
        simulated = sorted({(r.git_revision or "unknown")[:7] for r in (morris, *results.values())})
        blocks["run"] = (
            f"{n_sims} simulations ({ran} run by this call, {time.perf_counter() - t0:.0f} s wall with "
            f"`python sweeps/sensitivity/study.py --jobs {args.jobs}`, load average {load:.1f} at the start, "
            f"2 cores), simulated at revision {', '.join(f'`{r}`' for r in simulated)}, indices computed at "
            f"`{_head()}`."
        )
        for name, res in (("morris", morris), *results.items()):
            dest = HERE.parents[1] / "docs" / "img" / "sensitivity" / f"{name}.png"
            dest.parent.mkdir(exist_ok=True)
            dest.write_bytes(Path(res.files["plot"]).read_bytes())
    for name, text in blocks.items():
        print(f"## {name}\n\n{text}\n")
    if args.doc:
        fill_file(args.doc, blocks)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
