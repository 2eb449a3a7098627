"""docs/TASKS.md's study: the 11 Table IV tapers on the slalom, gains tuned once, healthy and each actuator at 50 %.

    python sweeps/tasks/study.py --jobs 2                  # runs (resumable) and prints the blocks
    python sweeps/tasks/study.py --jobs 2 --doc docs/TASKS.md   # and rewrites its generated blocks
    python sweeps/tasks/study.py --reduced --out DIR       # a small version (tests): 2 tapers, 2 cases each,
                                                           # the preset's gains instead of tuned ones

Each stage is a resumable results directory under ``--out`` (default ``out/tasks``):

1. ``tune/``: ``eelsweep optimize sweeps/tasks/slalom_tune.toml``, the heading PD gains
   and lookahead with the least mean completion time of the slalom over the 11 tapers
   (healthy, no collision): the gains, tuned once;
2. ``slalom/``: the 11 tapers x (healthy, e_1 .. e_5 = 0.5) on the slalom with those gains;
3. ``steady/``: what the paper measures instead, per taper: the steady straight speed and
   the forward turning radius at C_O = 1 (paper gait, open loop);
4. the figure ``docs/img/tasks/slalom_tapers.png`` (the paths of 1.00/1.00, 1.25/0.75
   and 1.50/0.50, healthy).

Every number of docs/TASKS.md is in a block written here, with the revision it was measured at.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
TUNE_SPEC = HERE / "slalom_tune.toml"
FIGURE = HERE.parents[1] / "docs" / "img" / "tasks" / "slalom_tapers.png"
COMMAND = "python sweeps/tasks/study.py --jobs 2 --doc docs/TASKS.md"
GAINS = ("heading_kp", "heading_kd", "lookahead_m")
DT = 2e-3
#: The degradation cases: healthy, then each actuator at half strength.
SCENARIOS = ("healthy", "e_1", "e_2", "e_3", "e_4", "e_5")
STEADY_DURATION_S, STEADY_MIN_TIME_S = 30.0, 8.0


def _revision(df) -> str:
    return df.attrs.get("eelsweep", {}).get("git_revision", "")[:7] or "unknown"


def _scenario(row) -> str:
    return next((f"e_{j}" for j in range(1, 6) if row[f"e_{j}"] < 1.0), "healthy")


# ------------------------------------------------------------------------ stages
def tune(out: Path, jobs: int):
    """Stage 1: the gains, tuned once (the optimiser's best point)."""
    from eelsweep.optimize import load_evaluations, optimize

    result = optimize(TUNE_SPEC, out / "tune", jobs=jobs)
    return result, load_evaluations(out / "tune")


def slalom_doc(gains: dict, tapers, scenarios) -> dict:
    union = [{"cases": [{"e_1": 1.0}]} if s == "healthy" else {"param": s, "values": [0.5]} for s in scenarios]
    return {
        "sweep": {
            "name": "tasks_slalom",
            "description": "11 tapers on the slalom, gains tuned once, healthy and each actuator at 50 %",
        },
        "base": {"task": "slalom", "dt": DT, **gains},
        "axes": [{"param": "taper", "values": list(tapers)}, {"union": union}],
    }


def steady_doc(tapers) -> dict:
    return {
        "sweep": {"name": "tasks_steady", "description": "steady straight speed and forward turning radius per taper"},
        "base": {
            "gait": "paper",
            "duration": STEADY_DURATION_S,
            "dt": DT,
            "metrics": {"min_time_s": STEADY_MIN_TIME_S},
        },
        "axes": [{"param": "taper", "values": list(tapers)}, {"param": "c_o", "values": [0.0, 1.0]}],
    }


def run(out: Path, jobs: int, reduced: bool):
    from eelsweep import TAPER_PRESETS, load
    from eelsweep.sweep import run_sweep, spec_from_dict
    from eelsweep.tasks import task_param_values, task_preset

    tapers = ("1.00/1.00", "1.50/0.50") if reduced else tuple(TAPER_PRESETS)
    scenarios = ("healthy", "e_3") if reduced else SCENARIOS
    if reduced:  # no tuning: the slalom preset's own gains
        preset = task_param_values(task_preset("slalom"))
        gains, tuning = {g: preset[g] for g in GAINS}, None
    else:
        result, evals = tune(out, jobs)
        gains, tuning = dict(result.best.x), (result, evals)
    run_sweep(spec_from_dict(slalom_doc(gains, tapers, scenarios), "tasks/slalom"), out / "slalom", jobs=jobs)
    run_sweep(spec_from_dict(steady_doc(tapers), "tasks/steady"), out / "steady", jobs=jobs)
    slalom, steady = load(out / "slalom"), load(out / "steady")
    slalom["scenario"] = slalom.apply(_scenario, axis=1)
    return gains, tuning, slalom, steady


# ------------------------------------------------------------------------ blocks
def _time_cell(r) -> str:
    if r["status"] != "ok":
        return r["status"]
    if not r["task_completed"]:
        return f"gate {int(r['task_targets_passed']) + 1} not passed"
    hits = int(r["task_collisions"])
    return f"{r['task_completion_time_s']:.1f}" + (f" ({hits} hit{'s' if hits > 1 else ''})" if hits else "")


def _worst(group) -> float:
    """Worst completion time over a design's cases; inf if any case did not complete."""
    ok = group["task_completed"] & (group["status"] == "ok")
    return float(group["task_completion_time_s"].max()) if ok.all() else math.inf


def tuning_block(gains: dict, tuning) -> str:
    from eelsweep.docblocks import markdown_table

    if tuning is None:
        return (
            "Gains not tuned (`--reduced`): the slalom preset's own, "
            + ", ".join(f"{k} = {v:.3g}" for k, v in gains.items())
            + "."
        )
    result, evals = tuning
    best = evals[evals["eval_index"] == result.best.eval_index]
    rows = [
        [g, f"{gains[g]:.3g}", {"heading_kp": "C_O per rad", "heading_kd": "C_O per rad/s", "lookahead_m": "m"}[g]]
        for g in GAINS
    ]
    done = int(best["task_completed"].sum())
    hits = int(best["task_collisions"].sum())
    return (
        markdown_table(["gain", "tuned value", "unit"], rows) + "\n\n"
        f"Mean of task_time_penalised_s over the {len(best)} tuning designs at these gains: "
        f"{result.best.objective:.1f} s ({done} of {len(best)} completed the slalom, {hits} buoy(s) touched); "
        f"{result.n_evaluations} gain sets tried, {result.n_simulations} simulations "
        f"({', '.join(dict.fromkeys(evals['method']))}, seed {result_seed()}). "
        f"Measured at revision `{_revision(evals)}` by `{COMMAND}`."
    )


def result_seed() -> int:
    from eelsweep.optimize import load_optimization_spec

    return load_optimization_spec(TUNE_SPEC).seed


def slalom_block(slalom) -> str:
    from eelsweep.docblocks import markdown_table

    scenarios = [s for s in SCENARIOS if s in set(slalom["scenario"])]
    names = {"healthy": "healthy", **{f"e_{j}": f"actuator {j} at 50 %" for j in range(1, 6)}}
    rows = []
    worst = {}
    for taper, g in slalom.groupby("taper", sort=True):
        by = g.set_index("scenario")
        worst[taper] = _worst(g)
        rows.append(
            [
                taper,
                *(_time_cell(by.loc[s]) for s in scenarios),
                f"{worst[taper]:.1f}" if math.isfinite(worst[taper]) else "-",
            ]
        )
    rows.sort(key=lambda r: r[0], reverse=True)  # 1.50/0.50 first, as Table IV
    n_done = int(slalom["task_completed"].sum())
    return (
        markdown_table(["taper (head/tail)", *(names[s] for s in scenarios), "worst case"], rows) + "\n\n"
        f"Completion time of the slalom (s); 'gate k not passed': the run reached its time limit "
        f"({slalom['duration'].iloc[0]:g} s) without passing gate k (missed, or too slow to reach it); "
        f"'hit': buoys touched. {n_done} of {len(slalom)} runs completed. "
        f"Measured at revision `{_revision(slalom)}` by `{COMMAND}`."
    )


def _ranks(values: dict) -> dict:
    order = sorted(values, key=lambda k: (values[k], k))
    return {k: i + 1 for i, k in enumerate(order)}


def _spearman(a: list[float], b: list[float]) -> float:
    from scipy.stats import spearmanr

    return float(spearmanr(a, b).statistic)


def answer_block(slalom, steady) -> str:
    from eelsweep.docblocks import markdown_table

    healthy = slalom[slalom["scenario"] == "healthy"].set_index("taper")
    t_h = {k: (float(r["task_completion_time_s"]) if r["task_completed"] else math.inf) for k, r in healthy.iterrows()}
    worst = {k: _worst(g) for k, g in slalom.groupby("taper")}
    st = steady.set_index(["taper", "c_o"])
    speed = {k: float(st.loc[(k, 0.0), "velocity_along_heading_m_s"]) for k in t_h}
    radius = {k: float(st.loc[(k, 1.0), "turning_radius_m"]) for k in t_h}
    unsteady = {k for k in t_h if not (st.loc[(k, 0.0), "steady"] and st.loc[(k, 1.0), "steady"])}
    r_time, r_worst = _ranks(t_h), _ranks(worst)
    r_radius, r_speed = _ranks(radius), _ranks({k: -v for k, v in speed.items()})
    rows = []
    for k in sorted(t_h, reverse=True):
        h = healthy.loc[k]
        done_k = math.isfinite(t_h[k])
        rows.append(
            [
                k,
                f"{t_h[k]:.1f}" if done_k else "-",
                r_time[k],
                f"{worst[k]:.1f}" if math.isfinite(worst[k]) else "-",
                r_worst[k],
                f"{h['task_path_length_m']:.1f}" if done_k else "-",
                f"{h['task_path_length_m'] / t_h[k]:.3f}" if done_k else "-",
                f"{h['task_mean_cross_track_m']:.2f}",
                f"{h['task_energy_j'] / 1e3:.2f}",
                f"{speed[k]:.3f}" + ("*" if k in unsteady else ""),
                r_speed[k],
                f"{radius[k]:.2f}",
                r_radius[k],
            ]
        )
    table = markdown_table(
        [
            "taper",
            "slalom (s)",
            "rank",
            "worst case (s)",
            "rank",
            "path (m)",
            "mean speed on it (m/s)",
            "mean cross-track (m)",
            "energy (kJ)",
            "straight speed (m/s)",
            "rank",
            "turning radius at C_O = 1 (m)",
            "rank",
        ],
        rows,
    )
    fastest, robust = min(t_h, key=t_h.get), min(worst, key=worst.get)
    tightest, quickest = min(radius, key=radius.get), max(speed, key=speed.get)
    done = [k for k in t_h if math.isfinite(t_h[k])]
    rec = "1.25/0.75"
    lines = [
        f"- Fastest on the slalom, healthy: **{fastest}** ({t_h[fastest]:.1f} s); in the worst case over its "
        f"{slalom['scenario'].nunique()} cases (healthy, each actuator at 50 %): **{robust}** ({worst[robust]:.1f} s).",
        f"- Smallest steady forward turning radius (the paper's manoeuvrability measure): {tightest} "
        f"({radius[tightest]:.2f} m); fastest straight: {quickest} ({speed[quickest]:.3f} m/s).",
    ]
    if rec in t_h:
        gap = (t_h[rec] / t_h[fastest] - 1) * 100 if math.isfinite(t_h[rec]) else math.inf
        lines.append(
            f"- {rec}: slalom rank {r_time[rec]} of {len(t_h)} healthy ({t_h[rec]:.1f} s, "
            f"{gap:+.1f} % against the fastest), rank {r_worst[rec]} in the worst case; steady turning "
            f"radius rank {r_radius[rec]} ({radius[rec] / radius['1.00/1.00']:.2f}x the symmetric design's)."
        )
    if len(done) >= 3:
        rho_r = _spearman([t_h[k] for k in done], [radius[k] for k in done])
        rho_s = _spearman([t_h[k] for k in done], [-speed[k] for k in done])
        lines.append(
            f"- Over the {len(done)} designs that completed it healthy, the slalom time's rank correlation "
            f"(Spearman) with the steady turning radius is {rho_r:+.2f}, with the straight speed "
            f"(faster first) {rho_s:+.2f}."
        )
    lines.append(
        f"\nSteady figures: open loop, paper gait, {STEADY_DURATION_S:g} s at dt = {DT * 1e3:g} ms, the first "
        f"{STEADY_MIN_TIME_S:g} s discarded (\\* not settled by then: {len(unsteady)} design(s)). "
        f"Measured at revision `{_revision(slalom)}` (slalom) and "
        f"`{_revision(steady)}` (steady) by `{COMMAND}`."
    )
    return table + "\n\n" + "\n".join(lines)


# ------------------------------------------------------------------------ figure
def figure(gains: dict, path: Path, tapers=("1.00/1.00", "1.25/0.75", "1.50/0.50")) -> None:
    import matplotlib.pyplot as plt

    from eelsweep import Design, simulate, task_metrics, task_preset
    from eelsweep.plotting import plot_course

    fig, ax = plt.subplots(figsize=(9.0, 4.2), dpi=120)
    task = task_preset("slalom", **gains)
    plot_course(ax, task.course)
    for taper, colour in zip(tapers, ("tab:blue", "tab:orange", "tab:purple")):
        r = simulate(Design.from_taper(taper), task, dt=DT)
        m = task_metrics(r)
        t_end = m.task_completion_time_s if m.task_completed else r.t[-1]
        keep = r.t <= t_end
        label = f"{taper}: " + (f"{t_end:.1f} s" if m.task_completed else f"{m.task_targets_passed} gates")
        ax.plot(r.com[keep, 0], r.com[keep, 1], color=colour, linewidth=1.6, label=label)
    ax.plot(0.0, 0.0, "k^", markersize=6, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title("slalom, gains tuned once: centre-of-mass paths of three Table IV designs, healthy", fontsize=10)
    ax.legend(loc="lower right", fontsize=8, framealpha=0.85, ncol=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, bbox_inches="tight")
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/tasks", help="results directories go here (resumable)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--doc", help="a Markdown file whose blocks tasks-tuning, tasks-slalom, tasks-answer are rewritten")
    ap.add_argument("--reduced", action="store_true", help="2 tapers, 2 cases each, no tuning (smoke test)")
    ap.add_argument("--figure", default=str(FIGURE), help="where the paths figure goes ('' for none)")
    args = ap.parse_args(argv)
    gains, tuning, slalom, steady = run(Path(args.out), args.jobs, args.reduced)
    blocks = {
        "tasks-tuning": tuning_block(gains, tuning),
        "tasks-slalom": slalom_block(slalom),
        "tasks-answer": answer_block(slalom, steady),
    }
    for name, text in blocks.items():
        print(f"--- {name}\n{text}\n")
    if args.figure:
        figure(gains, Path(args.figure))
        print(f"wrote {args.figure}")
    if args.doc:
        from eelsweep.docblocks import fill_file

        fill_file(args.doc, blocks)
        print(f"rewrote the blocks of {args.doc}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
