"""Optimiser against grid on the paper's amplitude-ratio question (the study in docs/OPTIMIZATION.md).

    eelsweep run sweeps/optimize/amplitude_grid.toml --out out/amplitude_grid --jobs 2
    python sweeps/optimize/compare_grid.py --grid out/amplitude_grid --seeds 1 2 3 --jobs 2

runs ``amplitude_ratios.toml`` once per seed (the spec's seed replaced; each into
``out/amplitude_ratios-seed<k>``, resumable), then prints the comparison table and writes
``out/amplitude_ratios-compare.png`` (best-so-far speed against simulations, grid bests
marked) and ``out/amplitude_ratios-compare.json``. ``--spec`` and ``--tag`` compare
another budget split the same way. ``--doc docs/OPTIMIZATION.md`` also rewrites that
document's generated block ``TAG`` (:mod:`eelsweep.docblocks`) with the tables.

The grids compared are the full {0, 1, ..., 5}^5 sweep and two of its sub-grids,
{1, ..., 5}^5 and {1, 3, 5}^5, whose cases the full sweep contains (same inputs, same
case ids), so they cost nothing extra to evaluate.
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
METRIC = "velocity_along_heading_m_s"
AMPS = [f"A_{j}" for j in range(1, 6)]
SUBGRIDS = {
    "{0,1,2,3,4,5}^5": (0.0, 1.0, 2.0, 3.0, 4.0, 5.0),
    "{1,2,3,4,5}^5": (1.0, 2.0, 3.0, 4.0, 5.0),
    "{1,3,5}^5": (1.0, 3.0, 5.0),
}
PAPER = (5.0, 5.0, 4.0, 1.0, 1.0)  # Table III's [20 20 16 4 4] N m at 4 N m per unit ratio


def grid_bests(grid):
    out = {}
    for label, levels in SUBGRIDS.items():
        sub = grid[grid[AMPS].isin(levels).all(axis=1)]
        assert len(sub) == len(levels) ** 5, (label, len(sub))
        best = sub.loc[sub[METRIC].idxmax()]
        out[label] = dict(
            n_cases=len(sub),
            best=float(best[METRIC]),
            x=[float(best[a]) for a in AMPS],
            steady=bool(best["steady"]),
            mean_power_w=float(best["mean_power_w"]),
        )
    paper = grid[np.all(grid[AMPS].to_numpy() == PAPER, axis=1)].iloc[0]
    out["paper Table III"] = dict(
        n_cases=1,
        best=float(paper[METRIC]),
        x=list(PAPER),
        steady=bool(paper["steady"]),
        mean_power_w=float(paper["mean_power_w"]),
    )
    return out


def trace(df):
    """Best-so-far metric against distinct simulations run (the cost), per evaluation."""
    nominal = df[df["scenario_index"] == 0]
    sims = np.cumsum(~nominal["cached"].to_numpy() & (nominal["status"] != "infeasible").to_numpy())
    speed = nominal[METRIC].to_numpy(float)
    speed = np.where(nominal["feasible"].to_numpy(), speed, -np.inf)
    return sims, np.maximum.accumulate(np.nan_to_num(speed, nan=-np.inf))


def tables(grid, bests, runs, args) -> str:
    """The comparison as Markdown: one row per grid and seed, then the cost to reach each
    grid's best, and the revisions the grid and the runs were computed at."""
    from eelsweep.docblocks import markdown_table

    rows = [
        [
            f"grid {label}" if label.startswith("{") else "the paper's ratios (Table III)",
            g["n_cases"],
            f"{g['best']:.4f}",
            " ".join(f"{v:g}" for v in g["x"]),
            g["steady"],
        ]
        for label, g in bests.items()
    ]
    rows += [
        [
            f"DE + Powell, seed {seed}",
            r["n_simulations"],
            f"**{r['best']:.4f}**",
            " ".join(f"{v:.3f}" for v in r["x"]),
            r["steady"],
        ]
        for seed, r in runs.items()
    ]
    main_table = markdown_table(["search", "simulations", "best forward speed (m/s)", "A_1 .. A_5", "steady"], rows)
    reach_rows = [
        [
            f"seed {seed}",
            *(v if v is not None else "not reached" for v in r["reach"].values()),
            f"{r['de_best']:.4f} ({r['de_simulations']} simulations)",
        ]
        for seed, r in runs.items()
    ]
    reach_table = markdown_table(["", *(f"reached the {k} best" for k in bests), "DE alone"], reach_rows)
    revisions = sorted({grid.attrs["eelsweep"]["git_revision"][:7], *(r["revision"] for r in runs.values())})
    command = (
        f"python sweeps/optimize/compare_grid.py --grid {args.grid} --spec {_shown(args.spec)} --tag {args.tag} "
        f"--seeds {' '.join(map(str, runs))} --jobs {args.jobs}"
    )
    return (
        f"{main_table}\n\nSimulations needed to reach each grid's best:\n\n{reach_table}\n\n"
        f"Measured at revision {', '.join(f'`{r}`' for r in revisions)} by `{command}`."
    )


def _shown(path) -> str:
    """``path`` as a command typed at the repository root would give it (the default is absolute)."""
    try:
        return Path(path).resolve().relative_to(HERE.parents[1]).as_posix()
    except ValueError:
        return str(path)


def main(argv=None) -> int:
    from eelsweep.optimize import load_evaluations, optimize
    from eelsweep.sweep import load

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", default="out/amplitude_grid")
    ap.add_argument("--spec", default=str(HERE / "amplitude_ratios.toml"))
    ap.add_argument("--seeds", type=int, nargs="+", default=[1])
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="out")
    ap.add_argument(
        "--tag", default="amplitude_ratios", help="runs go to OUT/TAG-seed<k>, figure to OUT/TAG-compare.png"
    )
    ap.add_argument("--doc", help="a Markdown file whose generated block TAG is rewritten with the tables")
    ap.add_argument("--figure", help="also save the figure here (e.g. docs/img/optimize/amplitude_compare.png)")
    args = ap.parse_args(argv)

    grid = load(args.grid)
    assert len(grid) == 7776 and (grid["status"] == "ok").all(), "run the whole grid first"
    bests = grid_bests(grid)
    text = Path(args.spec).read_text(encoding="utf-8")
    runs = {}
    for seed in args.seeds:
        out = Path(args.out) / f"{args.tag}-seed{seed}"
        spec = re.sub(r"(?m)^seed = \d+", f"seed = {seed}", text)
        res = optimize(spec, out, jobs=args.jobs)
        df = load_evaluations(out)
        sims, best_so_far = trace(df)
        reach = {
            label: (int(sims[np.argmax(best_so_far >= g["best"])]) if (best_so_far >= g["best"]).any() else None)
            for label, g in bests.items()
        }
        de = df[df["method"] == "differential_evolution"]
        runs[seed] = dict(
            best=-res.best.objective,
            x=[res.best.x[a] for a in AMPS],
            n_evaluations=res.n_evaluations,
            n_simulations=res.n_simulations,
            de_best=float(de[METRIC].max()),
            de_simulations=int(((~de["cached"]) & (de["status"] != "infeasible")).sum()),
            reach=reach,
            steady=bool(res.best.metrics["nominal"]["steady"]),
            mean_power_w=float(res.best.metrics["nominal"]["mean_power_w"]),
            revision=df.attrs.get("eelsweep", {}).get("git_revision", "")[:7] or "unknown",
            trace=[sims.tolist(), best_so_far.tolist()],
        )

    text = tables(grid, bests, runs, args)
    print(text)
    if args.doc:
        from eelsweep.docblocks import fill_file

        fill_file(args.doc, {args.tag: text})

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.8, 4.4))
    for seed, r in runs.items():
        ax.step(r["trace"][0], r["trace"][1], where="post", label=f"DE + Powell, seed {seed}")
    colours = ["k", "tab:gray", "tab:brown", "tab:purple"]
    for (label, g), c in zip(bests.items(), colours):
        ax.axhline(g["best"], color=c, ls="--", lw=0.8)
        name = f"grid {label}: {g['n_cases']} cases" if label.startswith("{") else f"{label}: A = 5 5 4 1 1"
        ax.plot([g["n_cases"]], [g["best"]], "s", color=c, label=name)
    ax.set_xscale("log")
    ax.set_ylim(bottom=max(0.0, min(g["best"] for g in bests.values()) - 0.15))
    ax.set_xlabel("simulations run")
    ax.set_ylabel(f"best {METRIC} so far (m/s)")
    ax.set_title("Amplitude ratios A_1..A_5 in [0, 5]: optimiser against grids", fontsize=10)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    Path(args.out).mkdir(parents=True, exist_ok=True)
    fig.savefig(Path(args.out) / f"{args.tag}-compare.png", dpi=130)
    if args.figure:
        fig.savefig(args.figure, dpi=130)
    for r in runs.values():
        r.pop("trace")
    (Path(args.out) / f"{args.tag}-compare.json").write_text(json.dumps(dict(grids=bests, runs=runs), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
