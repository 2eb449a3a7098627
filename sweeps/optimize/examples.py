"""The "Other examples" of docs/OPTIMIZATION.md: run three optimisation specs and tabulate them.

    python sweeps/optimize/examples.py --jobs 2                        # prints the tables
    python sweeps/optimize/examples.py --jobs 2 --doc docs/OPTIMIZATION.md  # rewrites their blocks

Runs (resumable, into ``OUT/<name>``): ``robust_speed.toml`` and the same spec without
its damaged scenario (the nominal optimum, for comparison), ``speed_power_pareto.toml``
and ``turning_offsets.toml``. Each table goes into the document's generated block of the
spec's name; the Pareto figure is saved in ``docs/img/optimize/``.
"""

from __future__ import annotations

import argparse
import re
import shutil
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _fmt(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _revision(out: Path) -> str:
    from eelsweep.optimize import load_evaluations

    return load_evaluations(out).attrs.get("eelsweep", {}).get("git_revision", "")[:7] or "unknown"


def best_table(
    res, metrics=("velocity_along_heading_m_s", "angular_velocity_rad_s", "turning_radius_m", "mean_power_w", "steady")
) -> str:
    """The best point of a run: its variables, then its metrics per scenario."""
    from eelsweep.docblocks import markdown_table

    best = res.best
    rows = [[label, *(_fmt(m.get(k)) for k in metrics)] for label, m in best.metrics.items()]
    return (
        f"Best point for {best.objective_label}: "
        + ", ".join(f"{k} = {v:.4g}" for k, v in best.x.items())
        + f" ({res.n_evaluations} evaluations, {res.n_simulations} simulations).\n\n"
        + markdown_table(["scenario", *metrics], rows)
    )


def main(argv=None) -> int:
    from eelsweep.docblocks import fill_file
    from eelsweep.optimize import optimize

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument(
        "--doc", help="a Markdown file whose blocks robust_speed, speed_power_pareto, turning_offsets are rewritten"
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    blocks = {}

    robust_text = (HERE / "robust_speed.toml").read_text(encoding="utf-8")
    robust = optimize(robust_text, out / "robust_speed", jobs=args.jobs)
    # The nominal optimum: the same spec without the damaged scenario.
    nominal_text = re.sub(r"(?m)^scenarios = .*$", 'scenarios = [{label = "healthy"}]', robust_text).replace(
        'name = "robust_speed"', 'name = "robust_speed_nominal"'
    )
    nominal = optimize(nominal_text, out / "robust_speed_nominal", jobs=args.jobs)
    blocks["robust_speed"] = (
        f"**Robust** (`robust_speed.toml`): {best_table(robust)}\n\n"
        f"**Nominal** (the same spec without the e_2 = 0.5 scenario): {best_table(nominal)}\n\n"
        f"Measured at revision `{_revision(out / 'robust_speed')}` by "
        f"`python sweeps/optimize/examples.py --jobs {args.jobs}`."
    )

    pareto = optimize(HERE / "speed_power_pareto.toml", out / "speed_power_pareto", jobs=args.jobs)
    front = pareto.pareto
    speed = front["velocity_along_heading_m_s"] if "velocity_along_heading_m_s" in front else front.iloc[:, 0]
    cols = {
        c: (front[c].min(), front[c].max())
        for c in ("head_ratio", "frequency_hz", "A_4", "A_5", "mean_power_w", "cost_of_transport")
        if c in front
    }
    blocks["speed_power_pareto"] = (
        f"{len(front)} non-dominated designs of {pareto.n_simulations} simulated ({pareto.n_evaluations} "
        f"evaluations); forward speed {speed.min():.3g} to {speed.max():.3g} m/s; "
        + "; ".join(f"{c} {lo:.3g} to {hi:.3g}" for c, (lo, hi) in cols.items())
        + f". Measured at revision `{_revision(out / 'speed_power_pareto')}`."
    )
    figure = pareto.files.get("pareto_png")
    if figure:
        shutil.copyfile(figure, HERE.parents[1] / "docs" / "img" / "optimize" / "speed_power_pareto.png")

    turning = optimize(HERE / "turning_offsets.toml", out / "turning_offsets", jobs=args.jobs)
    blocks["turning_offsets"] = f"{best_table(turning)}\n\nMeasured at revision `{_revision(out / 'turning_offsets')}`."
    for name, text in blocks.items():
        print(f"## {name}\n\n{text}\n")
    if args.doc:
        fill_file(args.doc, blocks)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
