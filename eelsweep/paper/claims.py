"""Each claim of the paper's Results and Conclusions beside what eelsweep finds.

A claim is its text (paraphrased), the test that decides its verdict (``criterion``,
stated in words in the tables and REPRODUCTION.md), the tables it reads, the figure that
shows it and its check (:mod:`.checks`: a function of the tables returning an
:class:`~.checks.Outcome`, the finding, the verdict, the numbers that decide it and, for
a claim about an order, that order). :data:`CLAIMS` lists them; :func:`evaluate_claims`
runs every check on a run's tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .checks import (
    SLIGHT_HEADS,
    STRONG_HEADS,
    Outcome,
    check_accelerate,
    check_asym_summary,
    check_brake,
    check_ca,
    check_demo1,
    check_front_back,
    check_intuitive,
    check_nonsym_speed,
    check_nonsym_turn,
    check_recommend,
    check_rob1_speed,
    check_rob1_turn,
    check_search,
    check_smooth,
    check_speed,
    check_turn_fwd,
    check_turn_rev,
)

__all__ = ["CLAIMS", "evaluate_claims", "claims_markdown"]


def evaluate_claims(out):
    """Each claim of the paper's Results and Conclusions beside what eelsweep finds.

    Reads the tables in ``out/tables``. One row per (claim, model): ``claim`` (id),
    ``paper`` (the claim, paraphrased), ``model``, ``finding`` (eelsweep's numbers),
    ``verdict`` ("agrees", "partly", "disagrees", "n/a") by the test stated in
    ``criterion``, ``deciding`` (the numbers the verdict turns on), ``ranking`` (the
    order a claim about one finds, else empty; see :class:`Outcome`) and ``figure`` (the
    PNG that shows it).
    """
    import pandas as pd

    out = Path(out)
    tables = {p.stem: pd.read_csv(p) for p in (out / "tables").glob("*.csv") if p.stem != "claims"}
    rows = []
    for claim in CLAIMS:
        needed = [t for t in claim.tables if t not in tables]
        models = sorted(set(tables[claim.tables[0]]["model"])) if not needed else []
        for model in models or ["-"]:
            if needed:
                outcome = Outcome(f"not run (missing tables: {', '.join(needed)})", "n/a", "not run")
            else:
                try:
                    outcome = claim.check(
                        {
                            k: tables[k][tables[k]["model"] == model] if "model" in tables[k] else tables[k]
                            for k in claim.tables
                        },
                        out,
                        model,
                    )
                except (KeyError, ValueError, IndexError, ZeroDivisionError) as exc:
                    why = f"could not evaluate ({type(exc).__name__}: {exc})"
                    outcome = Outcome(why, "n/a", why)
            rows.append(
                {
                    "claim": claim.id,
                    "paper": claim.paper,
                    "model": model,
                    "finding": outcome.finding,
                    "verdict": outcome.verdict,
                    "deciding": outcome.deciding,
                    "ranking": outcome.ranking,
                    "criterion": claim.criterion,
                    "figure": claim.figure,
                }
            )
    return pd.DataFrame(rows)


def claims_markdown(claims, record: dict) -> str:
    """``DIR/claims.md``: the claims table of :func:`evaluate_claims` and its criteria."""
    lines = ["# Claims of the paper against eelsweep", ""]
    if record.get("reduced"):
        lines += [
            "**Reduced run** (tiny grids, 4 s runs): these verdicts are NOT the reproduction; "
            "run without --reduced for that.",
            "",
        ]
    lines += ["| claim | paper | model | eelsweep finds | verdict | figure |", "|---|---|---|---|---|---|"]
    for _, r in claims.iterrows():
        cells = [r["claim"], r["paper"], r["model"], r["finding"], r["verdict"], r["figure"]]
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    lines += ["", "Criteria:", ""]
    for claim, crit in dict(zip(claims["claim"], claims["criterion"])).items():
        lines.append(f"- **{claim}**: {crit}")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class _Claim:
    id: str
    paper: str
    criterion: str
    figure: str
    tables: tuple[str, ...]
    check: object


#: The claims, in the order the tables and REPRODUCTION.md list them.
CLAIMS = (
    _Claim(
        "demo1",
        "Demo 1: the robot accelerates from rest, swims straight, turns slightly left (C_O = -0.2) and "
        "hard right (C_A = 0.75, C_O = 1)",
        "agrees if the straight segment turns < 20 deg, the slight turn goes "
        "left (omega > 0), the hard turn right (omega < 0) with the smaller radius",
        "demo1.png",
        ("demo1",),
        check_demo1,
    ),
    _Claim(
        "controls-intuitive",
        "Raising C_A raises the speed; raising |C_O| tightens the turn",
        "agrees if on the 1/1 design the forward speed rises with C_A in {0.5, 0.75, 1} and the forward radius "
        "falls with C_O in {0.5, 0.75, 1}",
        "symlin.png",
        ("designs",),
        check_intuitive,
    ),
    _Claim(
        "smooth-transitions",
        "There is a smooth transition between different sets of controls",
        "agrees if no record-to-record change of the CoM velocity within 0.5 s of a switch exceeds 2x the run's "
        "99th percentile (partly: 5x)",
        "demo1.png, demo2.png",
        ("demo1", "demo2"),
        check_smooth,
    ),
    _Claim(
        "demo2-accelerate",
        "Demo 2: the robot accelerates from rest and cruises",
        "agrees if it reaches > 0.1 m/s in the 12 s acceleration",
        "demo2.png",
        ("demo2",),
        check_accelerate,
    ),
    _Claim(
        "demo2-brake",
        "Demo 2: the robot decelerates to rest by reversing the phase shift and flipping the "
        "amplitude ratio (3.55 s brake)",
        "agrees if |velocity| < 0.05 m/s as the 3.55 s brake ends and the "
        "robot drifts < 0.25 m afterwards; partly if another brake duration in 1-6 s ends at rest (velocity "
        "crosses zero)",
        "demo2.png, demo2_brake.png",
        ("demo2", "demo2_brake"),
        check_brake,
    ),
    _Claim(
        "amplitude-ratio",
        "The amplitude ratio with the highest steady forward speed over A_j in [0, 5] is "
        "[20 20 16 4 4] N m (ratios [5 5 4 1 1])",
        "agrees if the best ratio's direction matches the paper's "
        "(cosine >= 0.99) or the paper's ratio reaches 98 % of the best speed; partly if it reaches 90 %",
        "search.png",
        ("amplitude_search_best", "amplitude_search"),
        check_search("amplitude_search"),
    ),
    _Claim(
        "offset-ratio",
        "The offset ratio with the highest steady angular velocity over O_j in [0, 5] is [3.5 5.5 6.5 6.5 3.5]",
        "agrees if the best ratio's direction matches the paper's (cosine >= 0.99) "
        "or the paper's ratio, scaled into [0, 5], reaches 98 % of the best |omega|; partly if it reaches 90 %",
        "search.png",
        ("offset_search_best", "offset_search"),
        check_search("offset_search"),
    ),
    _Claim(
        "rob1-speed",
        "Symmetric design: linear speed is most affected by degrading the front actuators tau_1..tau_3, tau_2 most",
        "agrees if, forward and reverse, failing tau_2 costs the most speed and "
        "tau_1..tau_3 are the three costliest; partly if tau_1..tau_3 cost more on average than tau_4, tau_5 in "
        "both directions",
        "rob1.png",
        ("degradation_symmetric",),
        check_rob1_speed,
    ),
    _Claim(
        "rob1-turning",
        "Symmetric design: turning radii are most affected by tau_3 and tau_4",
        "agrees if, forward and reverse, failing tau_3 and tau_4 change the radius the most (relative change); "
        "partly if one of them is among the two largest in both",
        "rob1.png",
        ("degradation_symmetric",),
        check_rob1_turn,
    ),
    _Claim(
        "symlin-CA1",
        "At C_A = 1 slightly asymmetric designs have comparable forward speed to the symmetric "
        "design but lower reverse speed",
        "per design h = 1.05-1.30: forward speed >= 0.9x symmetric, reverse "
        "speed < symmetric; agrees if >= 80 % of these hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        check_ca(1.0, lambda x: x >= 0.9, lambda x: x < 1.0),
    ),
    _Claim(
        "symlin-CA075",
        "At C_A = 0.75 slightly asymmetric designs have similar forward and reverse speeds to the symmetric design",
        "per design h = 1.05-1.30: forward and reverse speeds within 10 % of symmetric; "
        "agrees if >= 80 % hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        check_ca(0.75, lambda x: abs(x - 1) <= 0.1, lambda x: abs(x - 1) <= 0.1),
    ),
    _Claim(
        "symlin-CA05",
        "At C_A = 0.5 asymmetric designs have higher reverse speeds than the symmetric design",
        "per design h = 1.05-1.50: reverse speed > symmetric; agrees if >= 80 % hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        check_ca(0.5, None, lambda x: x > 1.0, heads=SLIGHT_HEADS + STRONG_HEADS),
    ),
    _Claim(
        "symlin-turn-forward",
        "Slightly asymmetric designs have much lower forward turning radii than the symmetric design",
        "for each C_O in {1, 0.75, 0.5}: the forward radius falls with every step from 1/1 "
        "to 1.30/0.70 and is < 0.8x symmetric at 1.25/0.75; agrees if all three hold, partly if two",
        "symlin.png",
        ("designs",),
        check_turn_fwd,
    ),
    _Claim(
        "symlin-turn-reverse",
        "Reverse turning radii are similar to the symmetric design's, and greatly "
        "increase once the head/tail ratio passes 1.3/0.7",
        "within 25 % of symmetric for h = 1.05-1.30 and >= "
        "1.5x for h = 1.35-1.50 (all C_O); the verdict takes the weaker of the two fractions (80 % agrees, 50 % "
        "partly)",
        "symlin.png",
        ("designs",),
        check_turn_rev,
    ),
    _Claim(
        "recommend-1.25",
        "A slightly asymmetric design (1.25/0.75) is recommended: comparable speeds, greater manoeuvrability",
        "agrees if 1.25/0.75 keeps >= 0.9x the symmetric forward speed at every C_A and turns "
        "forward with < 0.8x its radius at every C_O; partly if one holds",
        "symlin.png",
        ("designs",),
        check_recommend,
    ),
    _Claim(
        "nonsym-speed",
        "For all three designs (1.5/0.5, 1.25/0.75, 1/1) degrading actuators towards the head hurts linear speed most",
        "agrees if, for every design and direction, the costliest failure is one of "
        "tau_1..tau_3 and they cost more on average than tau_4, tau_5 (partly: half of them)",
        "nonsym_*.png",
        ("degradation_designs",),
        check_nonsym_speed,
    ),
    _Claim(
        "nonsym-turning",
        "tau_3 and tau_4 degradation have a larger impact on turning radii for all designs; "
        "tau_1 and tau_2 mostly affect the reverse turning radii of the asymmetric designs",
        "agrees if tau_3 or "
        "tau_4 is among the two largest radius changes in every case and the asymmetric designs' tau_1/tau_2 "
        "effect is larger in reverse than forward; partly if half of the first holds, or the second",
        "nonsym_*.png",
        ("degradation_designs",),
        check_nonsym_turn,
    ),
    _Claim(
        "conclusion-front-back",
        "Conclusion: front actuators matter more for linear swimming, back actuators for turning radii",
        "agrees if on the symmetric design failing tau_1,2 costs more speed than tau_4,5 "
        "(both directions) and tau_4,5 change the turning radius more than tau_1,2 (both directions); partly "
        "if one holds",
        "rob1.png",
        ("degradation_symmetric",),
        check_front_back,
    ),
    _Claim(
        "conclusion-asymmetric",
        "Conclusion: asymmetric designs give comparable speeds but greater manoeuvrability",
        "for h = 1.05-1.30 at C_A = 1 / C_O = 1: forward speed >= 0.9x symmetric and a "
        "tighter forward turn; the weaker fraction decides (80 % agrees, 50 % partly)",
        "symlin.png",
        ("designs",),
        check_asym_summary,
    ),
    _Claim(
        "simulation-speed",
        "The simulator runs at over 3300 time steps per second",
        "agrees if the median steps/s of the degradation and design sweeps exceeds 3300",
        "-",
        ("designs",),
        check_speed,
    ),
)
