"""The diagnosis's outputs: JSON (the issue's schema), a self-contained HTML report and a ``.rrd``.

One plain sentence per finding, and one for the conclusion, written from the numbers.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math

import numpy as np

from trackreplay import catalog
from trackreplay.errors import atomic_output
from validation.diagnosis.locate import LIMIT, RESIDUAL

PLOT_CHANNELS = 4


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %" if math.isfinite(x) else "n/a"


def hypothesis_json(dx, s) -> dict:
    f = s.fit
    params, ci = {}, {}
    i = 0
    for c in f.candidates:
        for var in c.variables:
            params[var.key] = f.values[i]
            lo, hi = f.ci[i] if i < len(f.ci) else (math.nan, math.nan)
            ci[var.key] = [lo, hi]
            i += 1
    return {"name": f.name, "kind": "mechanism", "mechanisms": [c.name for c in f.candidates],
            "params": params, "ci": ci, "significant": bool(s.significant), "delta_ic": s.delta_ic,
            "heldout_chi2_reduction": s.heldout_gain,
            "heldout_nrmse_before": dx.nominal_heldout_nrmse, "heldout_nrmse_after": s.heldout_nrmse,
            "recalibration_factors": dx.problem.recal_factors(f.delta),
            "ci_method": "profile likelihood" if s.profile is not None else "linearised (Gauss-Newton)",
            "refined": f.refined,   # fitted again with whole Jacobians before the verdict (fit.refined)
            "ci_at_range_limit": ({v.key: [v.low_at_limit, v.high_at_limit] for v in s.profile.variables}
                                  if s.profile is not None else {})}


def recalibrated_params(dx, delta) -> dict:
    """Recalibrated parameter values (SI) of the log factors ``delta``: nominal x factor."""
    factors = dx.problem.recal_factors(delta)
    return {rc.key: rc.nominal * factors[rc.name] for rc in dx.problem.recals}


def recalibration_json(dx) -> dict:
    """The recalibration-only hypothesis: its own factors and held-out NRMSE (the model's recalibrations,
    fitted with its mechanisms, are under ``model``)."""
    factors = dx.problem.recal_factors(dx.baseline.fit.delta)
    params = recalibrated_params(dx, dx.baseline.fit.delta)
    return {"name": "recalibration", "kind": "recalibration", "mechanisms": [], "params": params,
            "ci": {k: [math.nan, math.nan] for k in params}, "significant": False,
            "delta_ic": 0.0, "heldout_chi2_reduction": dx.baseline.heldout_gain,
            "heldout_nrmse_before": dx.nominal_heldout_nrmse, "heldout_nrmse_after": dx.baseline.heldout_nrmse,
            "factors": factors}


def to_json(dx, augmented_path: str | None) -> dict:
    hyps = [hypothesis_json(dx, s) for s in dx.hypotheses] + [recalibration_json(dx)]
    return {"verdict": dx.verdict,
            "findings": [f.to_json() for f in dx.findings],
            "hypotheses": hyps,
            "suggested_runs": dx.suggested_runs,
            "augmented_vehicle": augmented_path,
            "model": {"name": dx.model.fit.name, "recalibrations": recalibrated_params(dx, dx.model.fit.delta)},
            "sentences": sentences(dx),
            "reasons": dx.reasons,
            "noise_floors": dx.problem.floors,
            "timings_s": dx.timings}


def _clean(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return _clean(x.item())
    return x


def write_json(dx, path, augmented_path: str | None) -> None:
    with atomic_output(path) as tmp:
        tmp.write_text(json.dumps(_clean(to_json(dx, augmented_path)), indent=2) + "\n")


def sentences(dx) -> list[str]:
    """One plain sentence per finding, then the conclusion."""
    out = []
    residual = [f for f in dx.findings if f.kind == RESIDUAL]
    for f in residual[:6]:
        n = f.numbers
        s = f"{f.channel.replace('_', ' ').capitalize()}: the residual is {f.size_sigmas:.1f} times the noise floor"
        if "gain" in n:
            more = n["gain"] - 1.0
            s += (f"; the recordings show {abs(100 * more):.0f} % {'more' if more > 0 else 'less'} than the "
                  f"model (±{100 * n['gain_se']:.0f} %), phase {n['phase_deg']:+.0f} deg")
        s += f", most in the {f.window} window and at {f.regime}."
        out.append(s)
    out += [f"{f.description[0].upper()}{f.description[1:]}." for f in dx.findings if f.kind == LIMIT]
    if dx.verdict == "none":
        out.append("Nothing stands above the noise floor once mass, CG height, yaw inertia and friction are "
                   "recalibrated: no missing mechanism is needed.")
    elif dx.verdict == "unexplained":
        where = ", ".join(f.channel for f in residual[:3]) or "no channel"
        out.append(f"The residual stays structured (in {where}) and no candidate brings it to the noise floor: "
                   "it is left unexplained rather than forced onto a name.")
    else:
        f = dx.model.fit
        parts = []
        i = 0
        for c in f.candidates:
            for var in c.variables:
                lo, hi = f.ci[i] if i < len(f.ci) else (math.nan, math.nan)
                half = 50 * (hi - lo) / f.values[i] if f.values[i] and math.isfinite(lo) else math.nan
                parts.append(f"{c.name.replace('_', ' ')} ({var.key.split('.')[-1]} {f.values[i]:.3g} "
                             f"{var.unit} ±{half:.0f} %)")
                i += 1
        s = f"Explained by {' and '.join(parts)}."
        if dx.verdict == "ambiguous":
            others = [h.fit.name for h in dx.hypotheses if h.significant and h is not dx.model]
            s = (f"Ambiguous: {dx.model.fit.name} and {', '.join(others)} explain the data equally well; "
                 f"{'; '.join(dx.suggested_runs)} would separate them.")
        ch = _most_improved(dx)
        if ch:
            s += (f" Held-out {ch.replace('_', ' ')} NRMSE falls from {_pct(dx.nominal_heldout_nrmse[ch])} "
                  f"to {_pct(dx.model.heldout_nrmse[ch])}.")
        out.append(s)
    return out


def _most_improved(dx) -> str | None:
    before, after = dx.nominal_heldout_nrmse, dx.model.heldout_nrmse
    common = [c for c in before if c in after and before[c] > 0]
    if not common:
        return None
    return max(common, key=lambda c: before[c] - after[c])


def overlays(dx, channels: list[str]):
    """Held-out overlays: ``[(run_label, {series: {channel: (t from steer start, values)}})]``."""
    out = []
    p = dx.problem
    aug = dx.model.heldout_sims
    for k, ob in enumerate(p.holdout):
        t = ob.t - ob.steer_start
        series = {"recording": {c: (t, ob.values[c]) for c in channels if c in ob.values},
                  "nominal": {c: (t, p.sims_nominal_holdout[k][c]) for c in channels if c in ob.values}}
        if aug:
            series["augmented"] = {c: (t, aug[k][c]) for c in channels if c in ob.values}
        out.append((ob.info.label, series))
    return out


def plot_channels(dx) -> list[str]:
    chans = [f.channel for f in dx.findings if f.kind == RESIDUAL][:PLOT_CHANNELS]
    for c in (catalog.get(n).name for n in ("roll_angle", "yaw_rate", "lateral_acceleration")):
        if len(chans) < PLOT_CHANNELS and c in dx.problem.channels and c not in chans:
            chans.append(c)
    return chans


def write_html(dx, path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    chans = plot_channels(dx)
    figs = []
    for label, series in overlays(dx, chans):
        fig, axes = plt.subplots(len(chans), 1, figsize=(8, 2.0 * len(chans)), sharex=True, squeeze=False)
        for ax, c in zip(axes[:, 0], chans):
            for name, style in (("recording", dict(color="#1f77b4", lw=1.0)),
                                ("nominal", dict(color="#ff7f0e", lw=1.2, ls="--")),
                                ("augmented", dict(color="#2ca02c", lw=1.2))):
                if name in series and c in series[name]:
                    t, x = series[name][c]
                    ax.plot(t, x, label=name, **style)
            ax.set_ylabel(f"{c}\n[{catalog.get(c).unit}]", fontsize=7)
            ax.grid(alpha=0.3)
        axes[0, 0].legend(fontsize=7, loc="upper right")
        axes[0, 0].set_title(f"held-out run {label}", fontsize=9)
        axes[-1, 0].set_xlabel("time from steer start [s]")
        fig.tight_layout()
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=80)
        plt.close(fig)
        figs.append(base64.b64encode(buf.getvalue()).decode("ascii"))
    doc = to_json(dx, None)
    rows = "".join(
        f"<tr><td>{html.escape(h['name'])}</td><td>{h['kind']}</td><td>{'yes' if h['significant'] else 'no'}</td>"
        f"<td>{h['delta_ic']:.1f}</td><td>{html.escape(', '.join(f'{k} = {v:.4g}' for k, v in h['params'].items()))}"
        f"</td></tr>" for h in doc["hypotheses"])
    nr = "".join(f"<tr><td>{c}</td><td>{_pct(b)}</td><td>{_pct(dx.model.heldout_nrmse.get(c, math.nan))}</td></tr>"
                 for c, b in dx.nominal_heldout_nrmse.items())
    body = (f"<h1>{html.escape(title)}</h1><p><b>Verdict: {dx.verdict}</b></p>"
            + "".join(f"<p>{html.escape(s)}</p>" for s in doc["sentences"])
            + "<h2>Hypotheses</h2><table border=1 cellpadding=3><tr><th>name</th><th>kind</th><th>significant</th>"
              "<th>delta IC</th><th>parameters (SI)</th></tr>" + rows + "</table>"
            + "<h2>Held-out NRMSE</h2><table border=1 cellpadding=3><tr><th>channel</th><th>nominal</th>"
              "<th>augmented</th></tr>" + nr + "</table>"
            + "<h2>Findings</h2><ul>" + "".join(f"<li>{html.escape(f['description'])}</li>" for f in doc["findings"])
            + "</ul><h2>Held-out overlays</h2>"
            + "".join(f'<img src="data:image/png;base64,{b}"/>' for b in figs)
            + "<h2>Why</h2><ul>" + "".join(f"<li>{html.escape(r)}</li>" for r in dx.reasons) + "</ul>")
    with atomic_output(path) as tmp:
        tmp.write_text(f"<!doctype html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
                       f"</head><body style='font-family:sans-serif;max-width:60em'>{body}</body></html>\n")


def write_rrd(dx, path) -> None:
    from validation.rerun_view import write_diagnosis

    write_diagnosis(path, overlays(dx, plot_channels(dx)))
