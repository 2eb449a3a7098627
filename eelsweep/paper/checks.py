"""The check of each claim of the paper (:data:`eelsweep.paper.claims.CLAIMS` names them
beside their claim and criterion): a function of ``{table name: that model's rows}``, the
output directory and the model, returning an :class:`Outcome`: the finding, the verdict,
the few numbers that decide it and, for a claim about an order (which actuator matters
most, which design or ratio is best), that order, so that two runs can be set side by
side (``eelsweep reproduce --compare``). The thresholds are the ones the criteria state.
The actuator numbers below are the paper's (1 = head).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .brake import SCHEDULE_BRAKE_S, zero_crossing
from .refine import SEARCHES, point_columns

__all__ = [
    "Outcome",
    "SLIGHT_HEADS",
    "STRONG_HEADS",
    "fmt",
    "check_accelerate",
    "check_asym_summary",
    "check_brake",
    "check_ca",
    "check_demo1",
    "check_front_back",
    "check_intuitive",
    "check_nonsym_speed",
    "check_nonsym_turn",
    "check_recommend",
    "check_rob1_speed",
    "check_rob1_turn",
    "check_search",
    "check_smooth",
    "check_speed",
    "check_turn_fwd",
    "check_turn_rev",
]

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


@dataclass(frozen=True)
class Outcome:
    """What a claim's check finds: ``finding`` (eelsweep's numbers, in full), ``verdict``,
    ``deciding`` (the few numbers the verdict turns on, short enough to set two runs side
    by side) and, for a claim about an order, ``ranking``: that order (actuators by
    effect, largest first; the best ratio; a design's rank), compared as text between runs."""

    finding: str
    verdict: str
    deciding: str
    ranking: str = ""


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
def check_demo1(t, out, model):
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
    deciding = (
        f"straight turns {fmt(s['heading_change_deg'], 2)} deg; omega {fmt(l['angular_velocity_rad_s'])} / "
        f"{fmt(h['angular_velocity_rad_s'])} rad/s, R {fmt(l['turning_radius_m'])} / {fmt(h['turning_radius_m'])} m"
    )
    return Outcome(finding, "agrees" if ok else "disagrees", deciding)


def check_smooth(t, out, model):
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
    verdict = "agrees" if worst <= 2.0 else "partly" if worst <= 5.0 else "disagrees"
    return Outcome(finding, verdict, f"largest jump {fmt(worst, 2)}x the 99th percentile")


def check_accelerate(t, out, model):
    d = _segments(t["demo2"])
    a, c = d.loc["accelerate"], d.loc["cruise"]
    finding = (
        f"from rest to {fmt(a['u_end_m_s'])} m/s in {fmt(a['end_s'] - a['start_s'])} s; coasting with the "
        f"actuators off {fmt(c['u_start_m_s'])} -> {fmt(c['u_end_m_s'])} m/s over "
        f"{fmt(c['end_s'] - c['start_s'])} s"
    )
    verdict = "agrees" if a["u_end_m_s"] > 0.1 else "disagrees"
    return Outcome(finding, verdict, f"{fmt(a['u_end_m_s'])} m/s after {fmt(a['end_s'] - a['start_s'])} s")


def check_brake(t, out, model):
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
    deciding = f"{fmt(brake['u_end_m_s'])} m/s as the brake ends, drift {fmt(drift, 2)} m; " + (
        f"a {fmt(zero, 3)} s brake ends at rest" if zero == zero else "no brake in the study ends at rest"
    )
    return Outcome(finding, "agrees" if at_rest else "partly" if zero == zero else "disagrees", deciding)


# --------------------------------------------------------------- the searches
def check_search(name):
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
        deciding = f"the paper's {fmt(100 * rel, 3)} % of the best, cosine {fmt(b['cosine_to_paper'], 3)}"
        return Outcome(finding, verdict, deciding, f"best {b['normalised']}")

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


def _short(setting: str) -> str:
    """ "fwd" or "rev": the direction of a degradation setting ("forward straight", ...)."""
    return {"forward": "fwd", "reverse": "rev"}[setting.split()[0]]


def _order_text(losses: dict) -> str:
    """The actuators by effect, largest first: ``3 > 2 > 1 > 4 > 5``."""
    return " > ".join(str(j) for j in _rank(losses))


def _pct_text(losses: dict) -> str:
    """The effects of tau_1, tau_2, ... in per cent: ``36 47 49 8 6 %``."""
    return " ".join(f"{100 * losses[j]:.0f}" for j in sorted(losses)) + " %"


def _mean_of(losses: dict, actuators) -> float:
    return np.mean([losses[j] for j in actuators if j in losses])


def check_rob1_speed(t, out, model, table="degradation_symmetric", taper=SYMMETRIC_TAPER):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, agree, partly, pcts, orders = [], 0, 0, [], []
    for setting in ("forward straight", "reverse straight"):
        loss = _losses(tab, setting, "linear_speed_m_s")
        order = _rank(loss)
        front, back = _mean_of(loss, FRONT_ACTUATORS), _mean_of(loss, BACK_ACTUATORS)
        agree += order[0] == COSTLIEST_ACTUATOR and set(order[: len(FRONT_ACTUATORS)]) == set(FRONT_ACTUATORS)
        partly += front > back
        parts.append(f"{setting.split()[0]}: speed lost with tau_j failed: {_loss_text(loss)} (most: tau_{order[0]})")
        pcts.append(f"{_short(setting)} {_pct_text(loss)}")
        orders.append(f"{_short(setting)} {_order_text(loss)}")
    verdict = "agrees" if agree == 2 else "partly" if partly == 2 or agree else "disagrees"
    return Outcome("; ".join(parts), verdict, "speed lost, tau_1..5: " + "; ".join(pcts), "; ".join(orders))


def check_rob1_turn(t, out, model, table="degradation_symmetric", taper=SYMMETRIC_TAPER):
    tab = t[table]
    tab = tab[tab["taper"] == taper]
    parts, hits, any_hit, pcts, orders = [], 0, 0, [], []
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
        pcts.append(f"{_short(setting)} {_pct_text(ch)}")
        orders.append(f"{_short(setting)} {_order_text(ch)}")
    verdict = "agrees" if hits == 2 else "partly" if any_hit == 2 else "disagrees"
    return Outcome("; ".join(parts), verdict, "radius change, tau_1..5: " + "; ".join(pcts), "; ".join(orders))


def check_nonsym_speed(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, total, orders = [], 0, 0, []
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
            orders.append(f"{taper} {_short(setting)} {_order_text(loss)}")
    finding = "speed lost with tau_j failed: " + "; ".join(parts)
    deciding = f"costliest failure in front and front > back in {hits} of {total} cases"
    return Outcome(finding, _by_fraction(hits / total, agree=1.0), deciding, "; ".join(orders))


def check_nonsym_turn(t, out, model):
    tab = t["degradation_designs"]
    parts, hits, head_rev, orders = [], [], [], []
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
            orders.append(f"{taper} {_short(setting)} {_order_text(ch)}")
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
    deciding = (
        f"tau_3 or tau_4 in the top two in {100 * frac:.0f} % of cases; tau_1/tau_2 matter more in reverse: "
        f"{'yes' if reverse_more else 'no'}"
    )
    return Outcome(finding, verdict, deciding, "; ".join(orders))


def check_front_back(t, out, model):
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
    verdict = "agrees" if speed_front and turn_back else "partly" if speed_front or turn_back else "disagrees"
    deciding = (
        f"front/back: speed lost fwd {100 * sp[0]:.0f}/{100 * sp[1]:.0f} %, rev {100 * sp[2]:.0f}/{100 * sp[3]:.0f} "
        f"%; radius change fwd {100 * tr[0]:.0f}/{100 * tr[1]:.0f} %, rev {100 * tr[2]:.0f}/{100 * tr[3]:.0f} %"
    )

    def more(front, back):
        return "front" if front > back else "back"

    ranking = (  # which pair matters more, per metric and direction
        f"speed: fwd {more(sp[0], sp[1])}, rev {more(sp[2], sp[3])}; radius: fwd {more(tr[0], tr[1])}, "
        f"rev {more(tr[2], tr[3])}"
    )
    return Outcome(finding, verdict, deciding, ranking)


# ----------------------------------------------------------------- the designs
def _design_ratio(d, kind, level, direction, col, heads):
    g = d[(d["kind"] == kind) & np.isclose(d["level"], level) & (d["direction"] == direction)]
    g = g.set_index(g["head_ratio"].round(2))[col]
    sym = float(g.loc[1.0])
    return {h: float(g.loc[h]) / sym for h in heads if h in g.index}, sym


def _span(r: dict) -> str:
    """The range of a design-to-symmetric ratio over the designs: ``0.98-1.10`` (or one value)."""
    if not r:
        return "-"
    lo, hi = f"{min(r.values()):.2f}", f"{max(r.values()):.2f}"
    return lo if lo == hi else f"{lo}-{hi}"


def _ratio_text(r: dict) -> str:
    return ", ".join(f"{h:.2f}: {x:.2f}" for h, x in sorted(r.items(), reverse=True))


def check_intuitive(t, out, model):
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
    deciding = (
        f"v at C_A {', '.join(f'{k:g}' for k in v.index)}: {', '.join(fmt(x) for x in v)} m/s; R at C_O "
        f"{', '.join(f'{k:g}' for k in r.index)}: {', '.join(fmt(x) for x in r)} m"
    )
    verdict = "agrees" if speed_up and tighter else "partly" if speed_up or tighter else "disagrees"
    return Outcome(finding, verdict, deciding)


def check_ca(level, forward_rule, reverse_rule, heads=SLIGHT_HEADS):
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
        deciding = f"{sum(tests)} of {len(tests)} hold; x symmetric: fwd {_span(fr)}, rev {_span(rr)}"
        return Outcome(finding, _by_fraction(float(np.mean(tests)) if tests else math.nan), deciding)

    return check


def check_turn_fwd(t, out, model):
    d = t["designs"]
    parts, tests, at_rec = [], [], []
    for level in SYMLIN_LEVELS:
        r, sym = _design_ratio(d, "turning", level, "forward", "turning_radius_m", SLIGHT_HEADS)
        ratios = [1.0] + [r[h] for h in sorted(r)]  # from 1/1 towards 1.30/0.70
        falls = bool(np.all(np.diff(ratios) < 0))
        tests.append(falls and r.get(RECOMMENDED_HEAD, math.inf) < 0.8)
        parts.append(f"C_O = {level:g} (1/1: {fmt(sym)} m): {_ratio_text(r)}")
        at_rec.append(f"{level:g}: {r.get(RECOMMENDED_HEAD, math.nan):.2f}{'' if falls else ' (not falling)'}")
    deciding = f"1.25/0.75 radius x symmetric at C_O {', '.join(at_rec)}"
    verdict = _by_fraction(float(np.mean(tests)), agree=1.0)
    return Outcome("forward turning radius / symmetric: " + "; ".join(parts), verdict, deciding)


def check_turn_rev(t, out, model):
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
    deciding = f"within 25 % (h <= 1.30): {100 * fs:.0f} %; >= 1.5x (h >= 1.35): {100 * fb:.0f} %"
    return Outcome(finding, _by_fraction(min(fs, fb)), deciding)


def check_recommend(t, out, model):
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
    verdict = "agrees" if good_speed and good_turn else "partly" if good_speed or good_turn else "disagrees"
    deciding = f"x 1/1 at levels 1, 0.75, 0.5: forward speed {text(speed)}; forward radius {text(radius)}"
    ranking = (
        f"1.25/0.75 {_design_rank(d, 'straight', 'linear_speed_m_s', fastest=True)} in forward speed (C_A = 1), "
        f"{_design_rank(d, 'turning', 'turning_radius_m', fastest=False)} in forward turning radius (C_O = 1)"
    )
    return Outcome(finding, verdict, deciding, ranking)


def _design_rank(d, kind, col, *, fastest: bool) -> str:
    """The recommended design's rank among all, forward at level 1, and the first design."""
    g = d[(d["kind"] == kind) & np.isclose(d["level"], 1.0) & (d["direction"] == "forward")]
    g = g.set_index(g["head_ratio"].round(2))[col].sort_values(ascending=not fastest)
    order = list(g.index)
    return f"ranks {order.index(RECOMMENDED_HEAD) + 1} of {len(order)} (first: {order[0]:.2f}/{2 - order[0]:.2f})"


def check_asym_summary(t, out, model):
    d = t["designs"]
    fr, _ = _design_ratio(d, "straight", 1.0, "forward", "linear_speed_m_s", SLIGHT_HEADS)
    rr, _ = _design_ratio(d, "turning", 1.0, "forward", "turning_radius_m", SLIGHT_HEADS)
    comparable = float(np.mean([x >= 0.9 for x in fr.values()]))
    tighter = float(np.mean([x < 1.0 for x in rr.values()]))
    finding = (
        f"h = 1.05-1.30 at C_A = 1: forward speed within 10 % of 1/1 (or faster) for {100 * comparable:.0f} %, "
        f"tighter forward turns (C_O = 1) for {100 * tighter:.0f} %"
    )
    deciding = f"comparable forward speed {100 * comparable:.0f} %, tighter forward turn {100 * tighter:.0f} %"
    return Outcome(finding, _by_fraction(min(comparable, tighter)), deciding)


# ---------------------------------------------------------------- the simulator
def check_speed(t, out, model):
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
    return Outcome(finding, "agrees" if rate > PAPER_STEPS_PER_S else "disagrees", f"{rate:,.0f} steps/s")
