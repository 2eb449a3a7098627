"""Each claim of the paper's Results and Conclusions beside what eelsweep finds.

A claim is its text (paraphrased), the test that decides its verdict (``criterion``,
stated in words in the tables and REPRODUCTION.md), the tables it reads and the figure
that shows it. Each check takes ``{table name: that model's rows}``, the output
directory and the model, and returns ``(finding, verdict)``; the thresholds are the
ones its criterion states. The actuator numbers below are the paper's (1 = head).

Why one module of ~500 lines: twenty claims, each a short check beside the text of its
claim and criterion (:data:`CLAIMS`, a fifth of the file); split up, a check and the
words that state its test would live apart.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .brake import SCHEDULE_BRAKE_S, zero_crossing
from .refine import SEARCHES, point_columns

__all__ = ["CLAIMS", "evaluate_claims", "claims_markdown", "fmt"]

#: "Slightly asymmetric" designs: head factors above 1 up to the paper's 1.3/0.7 limit.
SLIGHT_HEADS = (1.05, 1.10, 1.15, 1.20, 1.25, 1.30)
#: Designs beyond the paper's 1.3/0.7 limit.
STRONG_HEADS = (1.35, 1.40, 1.45, 1.50)
#: The design the paper recommends (head factor of 1.25/0.75).
RECOMMENDED_HEAD = 1.25
#: The C_A (straight) and C_O (turning) levels of Fig. symLin the design claims compare at.
SYMLIN_LEVELS = (1.0, 0.75, 0.5)
#: The symmetric design, and the three designs of Fig. nonsym.
SYMMETRIC_TAPER = "1.00/1.00"
NONSYM_TAPERS = ("1.50/0.50", "1.25/0.75", SYMMETRIC_TAPER)
#: The paper's front actuators (tau_1..tau_3) and back ones, for linear speed.
FRONT_ACTUATORS = (1, 2, 3)
BACK_ACTUATORS = (4, 5)
#: The actuator whose failure the paper finds costs the most speed (Fig. rob1).
COSTLIEST_ACTUATOR = 2
#: The actuators the paper finds matter most for the turning radius (Figs. rob1, nonsym).
TURNING_ACTUATORS = (3, 4)
#: The conclusion's front and back pairs.
HEAD_PAIR = (1, 2)
TAIL_PAIR = (4, 5)
#: The simulation speed the paper reports (time steps per second).
PAPER_STEPS_PER_S = 3300


def evaluate_claims(out):
    """Each claim of the paper's Results and Conclusions beside what eelsweep finds.

    Reads the tables in ``out/tables``. One row per (claim, model): ``claim`` (id),
    ``paper`` (the claim, paraphrased), ``model``, ``finding`` (eelsweep's numbers),
    ``verdict`` ("agrees", "partly", "disagrees", "n/a") by the test stated in
    ``criterion``, and ``figure`` (the PNG that shows it).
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
                finding, verdict = f"not run (missing tables: {', '.join(needed)})", "n/a"
            else:
                try:
                    finding, verdict = claim.check(
                        {
                            k: tables[k][tables[k]["model"] == model] if "model" in tables[k] else tables[k]
                            for k in claim.tables
                        },
                        out,
                        model,
                    )
                except (KeyError, ValueError, IndexError, ZeroDivisionError) as exc:
                    finding, verdict = f"could not evaluate ({type(exc).__name__}: {exc})", "n/a"
            rows.append(
                {
                    "claim": claim.id,
                    "paper": claim.paper,
                    "model": model,
                    "finding": finding,
                    "verdict": verdict,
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


def fmt(x, digits=3) -> str:
    """A number of a finding: ``digits`` significant digits, ``nan``/``inf`` spelled out."""
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "nan"
    if isinstance(x, float) and math.isinf(x):
        return "inf"
    return f"{x:.{digits}g}"


def _by_fraction(frac: float, agree=0.8, partly=0.5) -> str:
    return "agrees" if frac >= agree else "partly" if frac >= partly else "disagrees"


def _segments(table):
    """A demo table's rows indexed by segment label ("straight", "brake", ...)."""
    return table.set_index("label")


# ------------------------------------------------------------------ the demos
def _check_demo1(t, out, model):
    d = _segments(t["demo1"])
    s, l, h = d.loc["straight"], d.loc["slight left turn"], d.loc["hard right turn"]
    ok = (
        abs(s["heading_change_deg"]) < 20
        and l["angular_velocity_rad_s"] > 0
        and h["angular_velocity_rad_s"] < 0
        and h["turning_radius_m"] < l["turning_radius_m"]
    )
    finding = (
        f"straight {fmt(s['speed_m_s'])} m/s (heading drifts {fmt(s['heading_change_deg'], 2)} deg); "
        f"slight left: omega {fmt(l['angular_velocity_rad_s'])} rad/s, R {fmt(l['turning_radius_m'])} m; "
        f"hard right: omega {fmt(h['angular_velocity_rad_s'])} rad/s, R {fmt(h['turning_radius_m'])} m, "
        f"{fmt(h['speed_m_s'])} m/s"
    )
    return finding, "agrees" if ok else "disagrees"


def _check_smooth(t, out, model):
    jumps, parts = [], []
    for demo in ("demo1", "demo2"):
        d = t[demo]
        jumps += [x for x in d["entry_jump"] if x == x]
        parts.append(
            f"{demo}: "
            + ", ".join(
                f"into {r['label']} {fmt(r['entry_jump'], 2)}"
                for _, r in d.iterrows()
                if r["entry_jump"] == r["entry_jump"]
            )
        )
    worst = max(jumps) if jumps else math.nan
    finding = (
        "largest record-to-record change of the CoM velocity in the 0.5 s after each switch, over the run's "
        f"99th percentile of that change: {'; '.join(parts)}"
    )
    return finding, "agrees" if worst <= 2.0 else "partly" if worst <= 5.0 else "disagrees"


def _check_accelerate(t, out, model):
    d = _segments(t["demo2"])
    a, c = d.loc["accelerate"], d.loc["cruise"]
    finding = (
        f"from rest to {fmt(a['u_end_m_s'])} m/s in {fmt(a['end_s'] - a['start_s'])} s; coasting with the "
        f"actuators off {fmt(c['u_start_m_s'])} -> {fmt(c['u_end_m_s'])} m/s over "
        f"{fmt(c['end_s'] - c['start_s'])} s"
    )
    return finding, "agrees" if a["u_end_m_s"] > 0.1 else "disagrees"


def _check_brake(t, out, model):
    d = _segments(t["demo2"])
    b = t["demo2_brake"]
    brake, stop = d.loc["brake"], d.loc["stopped"]
    paper = b[np.isclose(b["brake_s"], SCHEDULE_BRAKE_S)]
    drift = float(paper["drift_m"].iloc[0]) if len(paper) else math.nan
    zero = zero_crossing(b)
    at_zero = ""
    if zero == zero:
        near = b.iloc[(b["brake_s"] - zero).abs().argsort()[:1]]
        at_zero = (
            f"; a brake of {fmt(zero, 3)} s ends near rest (the nearest run, "
            f"{fmt(near['brake_s'].iloc[0], 3)} s, drifts {fmt(near['drift_m'].iloc[0], 2)} m after it)"
        )
    finding = (
        f"velocity {fmt(brake['u_start_m_s'])} m/s as the {SCHEDULE_BRAKE_S:g} s brake starts, "
        f"{fmt(brake['u_end_m_s'])} m/s as it ends; the 'stopped' robot drifts {fmt(drift, 2)} m (tail first "
        f"if negative) and still moves at {fmt(stop['u_end_m_s'])} m/s at 30 s{at_zero}"
    )
    at_rest = abs(brake["u_end_m_s"]) < 0.05 and abs(drift) < 0.25
    return finding, "agrees" if at_rest else "partly" if zero == zero else "disagrees"


# --------------------------------------------------------------- the searches
def _check_search(name):
    def check(t, out, model):
        b = t[f"{name}_best"].iloc[0]
        columns = point_columns(name)
        vec = [b[c] for c in columns]
        paper_score = b["paper_point_objective"]
        scaled = b["paper_scaled_objective"]
        rel = scaled / b["objective"] if b["objective"] else math.nan
        table = t[name]
        inside = table[(table[columns] <= SEARCHES[name]["bounds"][1] + 1e-9).all(axis=1)]
        flat = int((inside["objective"].dropna() >= 0.99 * b["objective"]).sum())
        outside = not math.isclose(scaled, paper_score) if scaled == scaled and paper_score == paper_score else False
        finding = (
            f"best {[float(x) for x in vec]} (per largest entry: {b['normalised']}) = {fmt(b['objective'])} "
            f"over {int(b['n_points'])} points ({flat} within 1 % of it); the paper's [{b['paper']}] "
            + (
                f"lies outside [0, 5] and scores {fmt(paper_score)}; scaled into the box, [{b['paper_scaled']}], "
                f"it scores {fmt(scaled)}"
                if outside
                else f"scores {fmt(paper_score)}"
            )
            + f" ({fmt(100 * rel, 3)} % of the best); cosine(best, paper) = {fmt(b['cosine_to_paper'], 3)}"
        )
        if b["cosine_to_paper"] >= 0.99 or (rel == rel and rel >= 0.98):
            verdict = "agrees"
        elif rel == rel and rel >= 0.90:
            verdict = "partly"
        else:
            verdict = "disagrees"
        return finding, verdict

    return check


# ------------------------------------------------------------- the degradation
def _losses(tab, setting, col, *, relative_change=False):
    """Per actuator: the metric at e_j = 0 against the healthy robot.

    Speed: the fractional loss 1 - v(0) / v(1). Radius: |R(0) / R(1) - 1|."""
    g = tab[tab["setting"] == setting]
    out = {}
    for j, a in g.groupby("actuator"):
        a = a.set_index("functionality")[col]
        if 1.0 not in a.index or 0.0 not in a.index:
            continue
        healthy, failed = float(a.loc[1.0]), float(a.loc[0.0])
        out[int(j)] = abs(failed / healthy - 1.0) if relative_change else 1.0 - failed / healthy
    return out


def _rank(losses: dict) -> list[int]:
    return sorted(losses, key=lambda j: -np.nan_to_num(losses[j], nan=-np.inf))


def _loss_text(losses: dict, pct=True) -> str:
    return ", ".join(
        f"tau_{j} {100 * losses[j]:.0f}%" if pct else f"tau_{j} {fmt(losses[j], 2)}" for j in sorted(losses)
    )


def _mean_of(losses: dict, actuators) -> float:
    return np.mean([losses[j] for j in actuators if j in losses])


def _check_rob1_speed(t, out, model, table="degradation_symmetric", taper=SYMMETRIC_TAPER):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, agree, partly = [], 0, 0
    for setting in ("forward straight", "reverse straight"):
        loss = _losses(tab, setting, "linear_speed_m_s")
        order = _rank(loss)
        front, back = _mean_of(loss, FRONT_ACTUATORS), _mean_of(loss, BACK_ACTUATORS)
        agree += order[0] == COSTLIEST_ACTUATOR and set(order[: len(FRONT_ACTUATORS)]) == set(FRONT_ACTUATORS)
        partly += front > back
        parts.append(f"{setting.split()[0]}: speed lost with tau_j failed: {_loss_text(loss)} (most: tau_{order[0]})")
    verdict = "agrees" if agree == 2 else "partly" if partly == 2 or agree else "disagrees"
    return "; ".join(parts), verdict


def _check_rob1_turn(t, out, model, table="degradation_symmetric", taper=SYMMETRIC_TAPER):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, hits, any_hit = [], 0, 0
    for setting in ("forward turning", "reverse turning"):
        ch = _losses(tab, setting, "turning_radius_m", relative_change=True)
        order = _rank(ch)
        top = set(order[: len(TURNING_ACTUATORS)])
        hits += top == set(TURNING_ACTUATORS)
        any_hit += bool(set(TURNING_ACTUATORS) & top)
        parts.append(
            f"{setting.split()[0]}: turning-radius change with tau_j failed: {_loss_text(ch)} "
            f"(largest: tau_{order[0]}, tau_{order[1]})"
        )
    verdict = "agrees" if hits == 2 else "partly" if any_hit == 2 else "disagrees"
    return "; ".join(parts), verdict


def _check_nonsym_speed(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, total = [], 0, 0
    for taper in NONSYM_TAPERS:
        g = tab[tab["taper"] == taper]
        for setting in ("forward straight", "reverse straight"):
            loss = _losses(g, setting, "linear_speed_m_s")
            if not loss:
                continue
            order = _rank(loss)
            front, back = _mean_of(loss, FRONT_ACTUATORS), _mean_of(loss, BACK_ACTUATORS)
            hits += order[0] in FRONT_ACTUATORS and front > back
            total += 1
            parts.append(f"{taper} {setting.split()[0]}: {_loss_text(loss)}")
    return "speed lost with tau_j failed: " + "; ".join(parts), _by_fraction(hits / total, agree=1.0)


def _check_nonsym_turn(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, head_rev = [], [], []
    for taper in NONSYM_TAPERS:
        g = tab[tab["taper"] == taper]
        for setting in ("forward turning", "reverse turning"):
            ch = _losses(g, setting, "turning_radius_m", relative_change=True)
            if not ch:
                continue
            order = _rank(ch)
            hits.append(bool(set(TURNING_ACTUATORS) & set(order[: len(TURNING_ACTUATORS)])))
            if taper != SYMMETRIC_TAPER:
                head = max(ch.get(j, 0) for j in HEAD_PAIR)
                head_rev.append((setting.startswith("reverse"), head))
            parts.append(f"{taper} {setting.split()[0]}: {_loss_text(ch)}")
    fwd_head = [h for rev, h in head_rev if not rev]
    rev_head = [h for rev, h in head_rev if rev]
    reverse_more = bool(fwd_head and rev_head and np.mean(rev_head) > np.mean(fwd_head))
    frac = float(np.mean(hits))
    verdict = "agrees" if frac == 1.0 and reverse_more else "partly" if frac >= 0.5 or reverse_more else "disagrees"
    finding = (
        "turning-radius change with tau_j failed: "
        + "; ".join(parts)
        + f"; tau_3 or tau_4 among the two largest in {100 * frac:.0f} % of cases; asymmetric designs' "
        f"tau_1/tau_2 effect larger in reverse than forward: {'yes' if reverse_more else 'no'}"
    )
    return finding, verdict


def _check_front_back(t, out, model):
    tab = t["degradation_symmetric"]
    sp = [
        _mean_of(_losses(tab, s, "linear_speed_m_s"), js)
        for s in ("forward straight", "reverse straight")
        for js in (HEAD_PAIR, TAIL_PAIR)
    ]
    tr = [
        _mean_of(_losses(tab, s, "turning_radius_m", relative_change=True), js)
        for s in ("forward turning", "reverse turning")
        for js in (HEAD_PAIR, TAIL_PAIR)
    ]
    speed_front = sp[0] > sp[1] and sp[2] > sp[3]
    turn_back = tr[1] > tr[0] and tr[3] > tr[2]
    finding = (
        f"mean speed loss, front (tau_1,2) vs back (tau_4,5): forward {100 * sp[0]:.0f}% vs {100 * sp[1]:.0f}%, "
        f"reverse {100 * sp[2]:.0f}% vs {100 * sp[3]:.0f}%; mean turning-radius change front vs back: forward "
        f"{100 * tr[0]:.0f}% vs {100 * tr[1]:.0f}%, reverse {100 * tr[2]:.0f}% vs {100 * tr[3]:.0f}%"
    )
    return finding, "agrees" if speed_front and turn_back else "partly" if speed_front or turn_back else "disagrees"


# ----------------------------------------------------------------- the designs
def _design_ratio(d, kind, level, direction, col, heads):
    g = d[(d["kind"] == kind) & np.isclose(d["level"], level) & (d["direction"] == direction)]
    g = g.set_index(g["head_ratio"].round(2))[col]
    sym = float(g.loc[1.0])
    return {h: float(g.loc[h]) / sym for h in heads if h in g.index}, sym


def _ratio_text(r: dict) -> str:
    return ", ".join(f"{h:.2f}: {x:.2f}" for h, x in sorted(r.items(), reverse=True))


def _check_intuitive(t, out, model):
    d = t["designs"]
    d = d[(d["taper"] == SYMMETRIC_TAPER) & (d["direction"] == "forward")]
    v = d[d["kind"] == "straight"].set_index("level")["linear_speed_m_s"].sort_index()
    r = d[d["kind"] == "turning"].set_index("level")["turning_radius_m"].sort_index()
    speed_up = bool(np.all(np.diff(v.to_numpy()) > 0))
    tighter = bool(np.all(np.diff(r.to_numpy()) < 0))
    finding = (
        "1/1 forward speed at C_A "
        + ", ".join(f"{k:g}: {fmt(x)}" for k, x in v.items())
        + " m/s; turning radius at C_O "
        + ", ".join(f"{k:g}: {fmt(x)}" for k, x in r.items())
        + " m "
        "(C_omega not swept)"
    )
    return finding, "agrees" if speed_up and tighter else "partly" if speed_up or tighter else "disagrees"


def _check_ca(level, forward_rule, reverse_rule, heads=SLIGHT_HEADS):
    def check(t, out, model):
        d = t["designs"]
        fr, fs = _design_ratio(d, "straight", level, "forward", "linear_speed_m_s", heads)
        rr, rs = _design_ratio(d, "straight", level, "reverse", "linear_speed_m_s", heads)
        tests = [forward_rule(x) for x in fr.values() if forward_rule] + [
            reverse_rule(x) for x in rr.values() if reverse_rule
        ]
        finding = (
            f"C_A = {level:g}, speed / symmetric ({fmt(fs)} fwd, {fmt(rs)} rev m/s) by head factor: "
            f"forward {_ratio_text(fr)}; reverse {_ratio_text(rr)}"
        )
        return finding, _by_fraction(float(np.mean(tests)) if tests else math.nan)

    return check


def _check_turn_fwd(t, out, model):
    d = t["designs"]
    parts, tests = [], []
    for level in SYMLIN_LEVELS:
        r, sym = _design_ratio(d, "turning", level, "forward", "turning_radius_m", SLIGHT_HEADS)
        ratios = [1.0] + [r[h] for h in sorted(r)]  # from 1/1 towards 1.30/0.70
        tests.append(bool(np.all(np.diff(ratios) < 0)) and r.get(RECOMMENDED_HEAD, math.inf) < 0.8)
        parts.append(f"C_O = {level:g} (1/1: {fmt(sym)} m): {_ratio_text(r)}")
    return "forward turning radius / symmetric: " + "; ".join(parts), _by_fraction(float(np.mean(tests)), agree=1.0)


def _check_turn_rev(t, out, model):
    d = t["designs"]
    parts, similar, beyond = [], [], []
    for level in SYMLIN_LEVELS:
        r, sym = _design_ratio(d, "turning", level, "reverse", "turning_radius_m", SLIGHT_HEADS + STRONG_HEADS)
        similar += [abs(x - 1.0) <= 0.25 for h, x in r.items() if h in SLIGHT_HEADS]
        beyond += [x >= 1.5 for h, x in r.items() if h in STRONG_HEADS]
        parts.append(f"C_O = {level:g} (1/1: {fmt(sym)} m): {_ratio_text(r)}")
    fs, fb = float(np.mean(similar)), float(np.mean(beyond))
    finding = (
        f"reverse turning radius / symmetric: {'; '.join(parts)}; within 25 % for h <= 1.30: {100 * fs:.0f} %,"
        f" >= 1.5x for h >= 1.35: {100 * fb:.0f} %"
    )
    return finding, _by_fraction(min(fs, fb))


def _check_recommend(t, out, model):
    d = t["designs"]

    def ratios(kind, direction, col):
        return [
            _design_ratio(d, kind, lv, direction, col, (RECOMMENDED_HEAD,))[0].get(RECOMMENDED_HEAD)
            for lv in SYMLIN_LEVELS
        ]

    speed = ratios("straight", "forward", "linear_speed_m_s")
    rev = ratios("straight", "reverse", "linear_speed_m_s")
    radius = ratios("turning", "forward", "turning_radius_m")
    rrad = ratios("turning", "reverse", "turning_radius_m")
    good_speed = all(x >= 0.9 for x in speed)
    good_turn = all(x <= 0.8 for x in radius)

    def text(xs):
        return ", ".join(f"{x:.2f}" for x in xs)

    finding = (
        f"1.25/0.75 against 1/1 at levels 1, 0.75, 0.5: forward speed x {text(speed)}; reverse speed x "
        f"{text(rev)}; forward turning radius x {text(radius)}; reverse turning radius x {text(rrad)}"
    )
    return finding, "agrees" if good_speed and good_turn else "partly" if good_speed or good_turn else "disagrees"


def _check_asym_summary(t, out, model):
    d = t["designs"]
    fr, _ = _design_ratio(d, "straight", 1.0, "forward", "linear_speed_m_s", SLIGHT_HEADS)
    rr, _ = _design_ratio(d, "turning", 1.0, "forward", "turning_radius_m", SLIGHT_HEADS)
    comparable = float(np.mean([x >= 0.9 for x in fr.values()]))
    tighter = float(np.mean([x < 1.0 for x in rr.values()]))
    finding = (
        f"h = 1.05-1.30 at C_A = 1: forward speed within 10 % of 1/1 (or faster) for {100 * comparable:.0f} %, "
        f"tighter forward turns (C_O = 1) for {100 * tighter:.0f} %"
    )
    return finding, _by_fraction(min(comparable, tighter))


# ---------------------------------------------------------------- the simulator
def _check_speed(t, out, model):
    import pandas as pd

    from ..sweep import load
    from ..sweep.case import CHOSEN_DT_COLUMN, steps_taken

    rates, dts = [], []
    for name in ("degradation_designs", "designs", "degradation_symmetric"):
        path = out / "sweeps" / name
        if path.is_dir():
            df = load(path)
            df = df[(df["model"] == model) & (df["status"] == "ok")]
            # the steps each run took (it may have stopped when steady), not duration / dt
            rates.append(steps_taken(df) / df["wall_time_s"])
            dts.append(df[CHOSEN_DT_COLUMN] if CHOSEN_DT_COLUMN in df else df["dt"])
    rate = float(pd.concat(rates).median()) if rates else math.nan
    dt_ms = 1e3 * float(pd.concat(dts).median()) if dts else math.nan
    finding = (
        f"median {rate:,.0f} time steps per second per worker (20 elements, dt = {dt_ms:g} ms, simulation and "
        "metrics, on the shared 2-core machine)"
    )
    return finding, "agrees" if rate > PAPER_STEPS_PER_S else "disagrees"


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
        _check_demo1,
    ),
    _Claim(
        "controls-intuitive",
        "Raising C_A raises the speed; raising |C_O| tightens the turn",
        "agrees if on the 1/1 design the forward speed rises with C_A in {0.5, 0.75, 1} and the forward radius "
        "falls with C_O in {0.5, 0.75, 1}",
        "symlin.png",
        ("designs",),
        _check_intuitive,
    ),
    _Claim(
        "smooth-transitions",
        "There is a smooth transition between different sets of controls",
        "agrees if no record-to-record change of the CoM velocity within 0.5 s of a switch exceeds 2x the run's "
        "99th percentile (partly: 5x)",
        "demo1.png, demo2.png",
        ("demo1", "demo2"),
        _check_smooth,
    ),
    _Claim(
        "demo2-accelerate",
        "Demo 2: the robot accelerates from rest and cruises",
        "agrees if it reaches > 0.1 m/s in the 12 s acceleration",
        "demo2.png",
        ("demo2",),
        _check_accelerate,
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
        _check_brake,
    ),
    _Claim(
        "amplitude-ratio",
        "The amplitude ratio with the highest steady forward speed over A_j in [0, 5] is "
        "[20 20 16 4 4] N m (ratios [5 5 4 1 1])",
        "agrees if the best ratio's direction matches the paper's "
        "(cosine >= 0.99) or the paper's ratio reaches 98 % of the best speed; partly if it reaches 90 %",
        "search.png",
        ("amplitude_search_best", "amplitude_search"),
        _check_search("amplitude_search"),
    ),
    _Claim(
        "offset-ratio",
        "The offset ratio with the highest steady angular velocity over O_j in [0, 5] is [3.5 5.5 6.5 6.5 3.5]",
        "agrees if the best ratio's direction matches the paper's (cosine >= 0.99) "
        "or the paper's ratio, scaled into [0, 5], reaches 98 % of the best |omega|; partly if it reaches 90 %",
        "search.png",
        ("offset_search_best", "offset_search"),
        _check_search("offset_search"),
    ),
    _Claim(
        "rob1-speed",
        "Symmetric design: linear speed is most affected by degrading the front actuators tau_1..tau_3, tau_2 most",
        "agrees if, forward and reverse, failing tau_2 costs the most speed and "
        "tau_1..tau_3 are the three costliest; partly if tau_1..tau_3 cost more on average than tau_4, tau_5 in "
        "both directions",
        "rob1.png",
        ("degradation_symmetric",),
        _check_rob1_speed,
    ),
    _Claim(
        "rob1-turning",
        "Symmetric design: turning radii are most affected by tau_3 and tau_4",
        "agrees if, forward and reverse, failing tau_3 and tau_4 change the radius the most (relative change); "
        "partly if one of them is among the two largest in both",
        "rob1.png",
        ("degradation_symmetric",),
        _check_rob1_turn,
    ),
    _Claim(
        "symlin-CA1",
        "At C_A = 1 slightly asymmetric designs have comparable forward speed to the symmetric "
        "design but lower reverse speed",
        "per design h = 1.05-1.30: forward speed >= 0.9x symmetric, reverse "
        "speed < symmetric; agrees if >= 80 % of these hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        _check_ca(1.0, lambda x: x >= 0.9, lambda x: x < 1.0),
    ),
    _Claim(
        "symlin-CA075",
        "At C_A = 0.75 slightly asymmetric designs have similar forward and reverse speeds to the symmetric design",
        "per design h = 1.05-1.30: forward and reverse speeds within 10 % of symmetric; "
        "agrees if >= 80 % hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        _check_ca(0.75, lambda x: abs(x - 1) <= 0.1, lambda x: abs(x - 1) <= 0.1),
    ),
    _Claim(
        "symlin-CA05",
        "At C_A = 0.5 asymmetric designs have higher reverse speeds than the symmetric design",
        "per design h = 1.05-1.50: reverse speed > symmetric; agrees if >= 80 % hold, partly if >= 50 %",
        "symlin.png",
        ("designs",),
        _check_ca(0.5, None, lambda x: x > 1.0, heads=SLIGHT_HEADS + STRONG_HEADS),
    ),
    _Claim(
        "symlin-turn-forward",
        "Slightly asymmetric designs have much lower forward turning radii than the symmetric design",
        "for each C_O in {1, 0.75, 0.5}: the forward radius falls with every step from 1/1 "
        "to 1.30/0.70 and is < 0.8x symmetric at 1.25/0.75; agrees if all three hold, partly if two",
        "symlin.png",
        ("designs",),
        _check_turn_fwd,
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
        _check_turn_rev,
    ),
    _Claim(
        "recommend-1.25",
        "A slightly asymmetric design (1.25/0.75) is recommended: comparable speeds, greater manoeuvrability",
        "agrees if 1.25/0.75 keeps >= 0.9x the symmetric forward speed at every C_A and turns "
        "forward with < 0.8x its radius at every C_O; partly if one holds",
        "symlin.png",
        ("designs",),
        _check_recommend,
    ),
    _Claim(
        "nonsym-speed",
        "For all three designs (1.5/0.5, 1.25/0.75, 1/1) degrading actuators towards the head hurts linear speed most",
        "agrees if, for every design and direction, the costliest failure is one of "
        "tau_1..tau_3 and they cost more on average than tau_4, tau_5 (partly: half of them)",
        "nonsym_*.png",
        ("degradation_designs",),
        _check_nonsym_speed,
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
        _check_nonsym_turn,
    ),
    _Claim(
        "conclusion-front-back",
        "Conclusion: front actuators matter more for linear swimming, back actuators for turning radii",
        "agrees if on the symmetric design failing tau_1,2 costs more speed than tau_4,5 "
        "(both directions) and tau_4,5 change the turning radius more than tau_1,2 (both directions); partly "
        "if one holds",
        "rob1.png",
        ("degradation_symmetric",),
        _check_front_back,
    ),
    _Claim(
        "conclusion-asymmetric",
        "Conclusion: asymmetric designs give comparable speeds but greater manoeuvrability",
        "for h = 1.05-1.30 at C_A = 1 / C_O = 1: forward speed >= 0.9x symmetric and a "
        "tighter forward turn; the weaker fraction decides (80 % agrees, 50 % partly)",
        "symlin.png",
        ("designs",),
        _check_asym_summary,
    ),
    _Claim(
        "simulation-speed",
        "The simulator runs at over 3300 time steps per second",
        "agrees if the median steps/s of the degradation and design sweeps exceeds 3300",
        "-",
        ("designs",),
        _check_speed,
    ),
)
