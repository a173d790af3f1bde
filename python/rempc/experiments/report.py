"""``REPORT.md``: our numbers beside the paper's claims, with a plain verdict on each."""

from __future__ import annotations

from itertools import pairwise
from typing import Any

__all__ = ["render", "claims"]


def _fmt(v: Any, spec: str = ".3g") -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return format(v, spec)
    return str(v)


def claims(r: dict[str, Any]) -> list[dict[str, str]]:
    """The paper's four headline claims with our value and whether we agree.

    Parameters
    ----------
    r : dict
        The contents of ``results.json``.

    Returns
    -------
    list of dict
        ``claim``, ``paper``, ``ours``, ``verdict`` for each claim.
    """
    out = []
    ratio = r.get("cost_ratio_ct_tempc_vs_ct_tmpc")
    if ratio is None or ratio >= 1.0:
        verdict = "disagree"
    elif ratio < 0.55:
        verdict = "same direction, a much larger margin than the paper's"
    elif ratio <= 0.9:
        verdict = "agree"
    else:
        verdict = "same direction, a smaller margin than the paper's"
    out.append({
        "claim": "CT-TEMPC's cumulative economic cost is 28 % below CT-TMPC's",
        "paper": "ratio 0.72",
        "ours": f"ratio {_fmt(ratio)}",
        "verdict": verdict,
    })
    tf = r.get("tempc_failure_time_s")
    tv = r.get("tempc_first_violation_time_s")
    first = min((t for t in (tf, tv) if t is not None), default=None)
    if first is None:
        verdict = "disagree: TEMPC survived this run"
    elif abs(first - 3.0) <= 2.0:
        verdict = "agree"
    else:
        verdict = f"agree that it fails, but at {_fmt(first)} s, not ≈ 3 s (another reference)"
    out.append({
        "claim": "TEMPC (no tightening) violates the engine-speed bound and fails ≈ 3 s in",
        "paper": "fails at ≈ 3 s",
        "ours": f"first violation {_fmt(tv)} s, loss of feasibility {_fmt(tf)} s",
        "verdict": verdict,
    })
    errs = r.get("ct_empc_steady_error_kw") or {}
    keys = sorted((k for k in errs if errs[k] is not None), key=int)
    e = [errs[k] for k in keys]
    if len(e) >= 2 and e[-1] < 0.5 * min(e[:-1]):
        verdict = f"agree: only N = {keys[-1]} tracks"
    elif len(e) >= 2 and all(a >= b - 1e-9 for a, b in pairwise(e)):
        verdict = "partly: the error shrinks with N but no horizon stands out"
    else:
        verdict = "disagree (not decreasing in N)"
    out.append({
        "claim": "CT-EMPC has a steady-state error unless N ≥ 16",
        "paper": "large error at N = 10, 13; small at 16",
        "ours": ", ".join(f"N={k}: {_fmt(errs[k])} kW" for k in keys),
        "verdict": verdict,
    })
    d = r.get("ct_empc_d_infeasible_n10")
    out.append({
        "claim": "CT-EMPC-D becomes infeasible after request changes at N = 10",
        "paper": "infeasible",
        "ours": (f"infeasible at {r.get('ct_empc_d_infeasible_steps')} steps, first at "
                 f"{_fmt(r.get('ct_empc_d_first_infeasible_time_s'))} s"
                 if d else "always feasible"),
        "verdict": "agree" if d else "disagree",
    })
    return out


def render(r: dict[str, Any]) -> str:
    """Render ``REPORT.md`` from ``results.json`` contents."""
    lines = ["# rempc reproduction of Broomhead et al. (CDC 2014), §V", ""]
    mode = "quick (shortened runs)" if r.get("quick") else "full"
    elapsed = _fmt(r.get("elapsed_s"), ".0f")
    lines += [f"Mode: **{mode}**, seed {r.get('seed')}, elapsed {elapsed} s.",
              "", "## The paper's claims beside ours", "",
              "| claim | paper | ours | verdict |", "|---|---|---|---|"]
    for c in claims(r):
        lines.append(f"| {c['claim']} | {c['paper']} | {c['ours']} | {c['verdict']} |")
    wb = r.get("w_bounds", {})
    cov = r.get("w_coverage", {})
    lines += ["", "## Disturbance set (Fig. 1)", "",
              f"Identified box W (engine speed rpm, turbo speed rpm, VGT %): lower "
              f"{[_fmt(v) for v in wb.get('lo_rpm_rpm_pct', [])]}, upper "
              f"{[_fmt(v) for v in wb.get('hi_rpm_rpm_pct', [])]}. "
              f"Fraction of steps with w ∉ W: {_fmt(cov.get('miss_fraction'))}; "
              f"converged: {_fmt(cov.get('converged'))} after "
              f"{len(cov.get('rounds', []))} rounds. The paper's Fig. 1 bounds are about ±2 rpm, "
              "±3000 rpm and ±0.1 %: our reduced model is linearised once at a mid power, so its "
              "error over the 20–57 kW range is what W must cover.",
              "", "## Per controller", "",
              "| controller | cumulative cost | steady error kW | violations (steps) | worst | "
              "fallback steps | solve ms median / p99 |", "|---|---|---|---|---|---|---|"]
    cost = r.get("cumulative_cost", {})
    sse = r.get("steady_state_error_kw", {})
    for name, v in sorted(r.get("violations", {}).items()):
        st = r.get("solve_time_ms", {}).get(name, {})
        lines.append(
            f"| {name} | {_fmt(cost.get(name))} | {_fmt(sse.get(name))} | {v.get('count')} | "
            f"{_fmt(v.get('worst'))} {v.get('worst_constraint') or ''} | "
            f"{r.get('fallback_steps', {}).get(name)} | {_fmt(st.get('median'))} / "
            f"{_fmt(st.get('p99'))} |")
    lines += ["", "Costs are Σ_k l(x_k, u_k, p_k) of eq. 23 on the full nonlinear plant; "
              "violations are counted on the plant (Table I and λ ≥ 1.4), worst as a fraction "
              "of the constraint's range.", "",
              "Figures: `fig1.png` (prediction errors), `fig2.png` (CT-EMPC vs N), `fig3.png` "
              "(CT-TEMPC-H, CT-TEMPC, TEMPC), `fig4.png` (CT-TMPC vs CT-TEMPC).", ""]
    return "\n".join(lines)
