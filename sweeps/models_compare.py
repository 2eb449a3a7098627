"""The models table of docs/model.md: run ``models_compare.toml`` and print (or fill) the table.

    python sweeps/models_compare.py --jobs 2                   # prints the Markdown table
    python sweeps/models_compare.py --jobs 2 --doc docs/model.md   # rewrites its generated block

The sweep goes to ``out/models_compare`` (resumable; ``--out`` to move it).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
LABELS = {
    ("forward", 1.0, 0.0): "straight, C_A = 1",
    ("reverse", 1.0, 0.0): "reverse, C_A = 1",
    ("forward", 1.0, 1.0): "turning, C_O = 1",
    ("forward", 0.75, 1.0): "turning, C_A = 0.75, C_O = 1",
    ("forward", 0.1, 0.0): "small, C_A = 0.1",
}


def _cells(r) -> list[str]:
    radius = "inf" if math.isinf(r["turning_radius_m"]) else f"{r['turning_radius_m']:.2f}"
    mark = "" if r["steady"] else "*"
    return [
        f"{r['velocity_along_heading_m_s']:.3f}{mark}",
        f"{r['angular_velocity_rad_s']:.3f}",
        radius,
        f"{r['mean_power_w']:.3g}",
    ]


def table(df) -> str:
    from eelsweep.docblocks import markdown_table

    rows = []
    kv = df[df["damping"] == "kelvin_voigt"]
    for key, label in LABELS.items():
        sel = kv[(kv["direction"] == key[0]) & (kv["c_a"] == key[1]) & (kv["c_o"] == key[2])].set_index("model")
        rows.append([label, *_cells(sel.loc["linear"]), *_cells(sel.loc["corotational"])])
    quantities = ["velocity (m/s)", "omega (rad/s)", "R (m)", "P (W)"]
    header = ["gait", *(f"linear: {q}" for q in quantities), *(f"corotational: {q}" for q in quantities)]
    modal = df[(df["damping"] == "modal") & (df["c_a"] == 1.0) & (df["c_o"] == 0.0) & (df["direction"] == "forward")]
    straight = kv[
        (kv["model"] == "corotational") & (kv["direction"] == "forward") & (kv["c_a"] == 1.0) & (kv["c_o"] == 0.0)
    ].iloc[0]
    revs = sorted({df.attrs["eelsweep"]["git_revision"][:7]})
    assert (df["status"] == "ok").all(), "every case must finish ok"
    return (
        markdown_table(header, rows) + "\n\n"
        "\\* not steady after 30 s (the small gait accelerates for minutes). "
        f"With its own default (modal) damping the linear model swims straight at "
        f"{modal['velocity_along_heading_m_s'].iloc[0]:.3f} m/s for {modal['mean_power_w'].iloc[0]:.3g} W. "
        f"Where the power goes (corotational, straight): of {straight['mean_power_w']:.3g} W of actuator power, "
        f"{straight['mean_damping_power_w']:.3g} W "
        f"({100 * straight['mean_damping_power_w'] / straight['mean_power_w']:.0f} %) into structural damping "
        f"and {straight['mean_fluid_power_w']:.2g} W into the water; cost of transport "
        f"{straight['cost_of_transport']:.2f}. "
        f"Measured at revision `{', '.join(revs)}` by `python sweeps/models_compare.py --jobs 2 --doc docs/model.md`."
    )


def main(argv=None) -> int:
    from eelsweep.docblocks import fill_file
    from eelsweep.sweep import load, run_sweep

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/models_compare")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--doc", help="a Markdown file whose 'models-table' block is rewritten")
    args = ap.parse_args(argv)
    run_sweep(HERE / "models_compare.toml", args.out, jobs=args.jobs)
    text = table(load(args.out))
    if args.doc:
        fill_file(args.doc, {"models-table": text})
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
