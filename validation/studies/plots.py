"""Study figures (PNG, Matplotlib's Agg canvas; no pyplot, so no global figure state).

Time histories follow the seed's layout: six panels, one per amplitude
(80, 120, 160, 200, 240, 300 deg where the study has them), every
configuration in each panel, time in s from BOS. Only the counterclockwise
runs are drawn in the time histories (the clockwise ones mirror them; the
tables have both).
"""

from __future__ import annotations

from typing import Callable, Mapping, Sequence

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from trackreplay import catalog
from trackreplay.errors import atomic_output
from validation.fmvss126.procedure import RunData
from validation.studies.measures import CORNERS, RunMeasures

COLORS = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple", "tab:brown")
CORNER_COLORS = dict(zip(CORNERS, ("tab:blue", "tab:red", "tab:green", "tab:orange")))


def save(fig: Figure, path) -> None:
    """Write ``fig`` as PNG atomically."""
    FigureCanvasAgg(fig)
    with atomic_output(path) as tmp:
        fig.savefig(tmp, format="png", dpi=110, metadata={"Software": None})


def panel_amplitudes(available: Sequence[float], wanted: Sequence[float], n: int = 6) -> list[float]:
    """The wanted panel amplitudes the study has; else up to ``n`` spread over what it has."""
    have = sorted(set(available))
    picked = [a for a in wanted if any(abs(a - h) < 1e-6 for h in have)]
    if len(picked) >= min(n, len(have)):
        return picked[:n]
    idx = np.unique(np.round(np.linspace(0, len(have) - 1, min(n, len(have)))).astype(int))
    return [have[i] for i in idx]


def _grid(n: int, title: str, width: float = 13.0) -> tuple[Figure, list]:
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(width, 3.2 * rows + 0.6), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel().tolist()
    for ax in axes[n:]:
        ax.set_visible(False)
    fig.suptitle(title)
    return fig, axes[:n]


def _from_bos(run: RunData, m: RunMeasures) -> np.ndarray:
    return run.frame.index.to_numpy() - (m.bos_s or 0.0)


def time_histories(path, title: str, ylabel: str, series: Callable[[RunData], np.ndarray | None],
                   arms: Mapping[str, Mapping[float, tuple[RunData, RunMeasures]]], amplitudes: Sequence[float],
                   t_max_s: float = 5.0) -> None:
    """One panel per amplitude, one line per arm (configuration label -> {amplitude: run})."""
    fig, axes = _grid(len(amplitudes), title)
    for ax, amp in zip(axes, amplitudes):
        for color, (label, runs) in zip(COLORS, arms.items()):
            if amp not in runs:
                continue
            run, m = runs[amp]
            y = series(run)
            if y is None:
                continue
            t = _from_bos(run, m)
            keep = (t >= -0.5) & (t <= t_max_s)
            ax.plot(t[keep], y[keep], color=color, lw=1.2, label=label)
        ax.set_title(f"{amp:g} deg")
        ax.set_xlabel("time from BOS [s]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    save(fig, path)


def channel(name: str, scale: float = 1.0) -> Callable[[RunData], np.ndarray | None]:
    """A series getter: catalog channel ``name`` times ``scale`` (None when the run lacks it; a name
    the catalog does not have is an error here, not a plot left empty)."""
    name = catalog.get(name).name
    def get(run: RunData):
        return run.frame[name].to_numpy() * scale if name in run.frame else None
    return get


def brake_pressures(path, title: str, runs: Mapping[float, tuple[RunData, RunMeasures]],
                    amplitudes: Sequence[float], t_max_s: float = 5.0) -> None:
    """The four wheel pressures of one arm, one panel per amplitude (the seed's Figs. 5.12-5.14)."""
    fig, axes = _grid(len(amplitudes), title)
    for ax, amp in zip(axes, amplitudes):
        if amp not in runs:
            continue
        run, m = runs[amp]
        t = _from_bos(run, m)
        keep = (t >= -0.5) & (t <= t_max_s)
        for c in CORNERS:
            name = f"brake_pressure_{c}"
            if name in run.frame:
                ax.plot(t[keep], run.frame[name].to_numpy()[keep] / 1e6, color=CORNER_COLORS[c], lw=1.2,
                        label=c.upper())
        ax.set_title(f"{amp:g} deg")
        ax.set_xlabel("time from BOS [s]")
        ax.set_ylabel("brake pressure [MPa]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    save(fig, path)


def ratios_against_amplitude(path, title: str, measures: Sequence[RunMeasures], limits=(0.35, 0.20)) -> None:
    """Yaw-rate ratios at COS + 1.00 s and + 1.75 s against amplitude, per configuration and direction."""
    fig = Figure(figsize=(12.0, 4.4), layout="constrained")
    axes = fig.subplots(1, 2)
    labels = list(dict.fromkeys(m.configuration for m in measures))
    for ax, attr, when, limit in zip(axes, ("yaw_rate_ratio_1_00", "yaw_rate_ratio_1_75"), ("1.00", "1.75"),
                                     limits):
        for color, label in zip(COLORS, labels):
            for direction, style in (("ccw", "-o"), ("cw", "--s")):
                ms = sorted((m for m in measures if m.configuration == label and m.direction == direction),
                            key=lambda m: m.amplitude_deg)
                x = [m.amplitude_deg for m in ms if getattr(m, attr) is not None]
                y = [getattr(m, attr) for m in ms if getattr(m, attr) is not None]
                if x:
                    ax.plot(x, y, style, color=color, ms=4, lw=1.0, label=f"{label} {direction}")
        ax.axhline(limit, color="k", lw=0.8, ls=":", label=f"FMVSS 126 limit {limit:.2f}")
        ax.set_xlabel("steering amplitude [deg]")
        ax.set_ylabel(f"yaw-rate ratio at COS + {when} s [1]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    save(fig, path)


def pulse_map(path, title: str, measures: Sequence[RunMeasures]) -> None:
    """Onset (from BOS) of every significant pulse against amplitude, per wheel; marker area ~ peak pressure."""
    directions = [d for d in ("ccw", "cw") if any(m.direction == d for m in measures)]
    fig = Figure(figsize=(6.2 * len(directions), 4.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, len(directions)))
    for ax, direction in zip(axes, directions):
        for c in CORNERS:
            pts = [(m.amplitude_deg, p.onset_s, p.peak_mpa) for m in measures if m.direction == direction
                   for p in m.significant_pulses(c)]
            if pts:
                a, t, peak = zip(*pts)
                ax.scatter(a, t, s=[12 + 14 * x for x in peak], color=CORNER_COLORS[c], alpha=0.7, label=c.upper())
        ax.set_title(f"first turn {direction}")
        ax.set_xlabel("steering amplitude [deg]")
        ax.set_ylabel("pulse onset from BOS [s]")
        ax.grid(alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    fig.suptitle(title)
    save(fig, path)


def damper_characteristic(path, title: str, corner: str,
                          arms: Mapping[str, Mapping[float, tuple[RunData, RunMeasures]]],
                          amplitudes: Sequence[float]) -> None:
    """Damper force against damper velocity of one corner, per arm (the seed's Fig. 6.8)."""
    fig, axes = _grid(len(amplitudes), title)
    for ax, amp in zip(axes, amplitudes):
        for color, (label, runs) in zip(COLORS, arms.items()):
            if amp not in runs:
                continue
            frame = runs[amp][0].frame
            v, f = f"damper_velocity_{corner}", f"damper_force_{corner}"
            if v in frame and f in frame:
                ax.plot(frame[v].to_numpy(), frame[f].to_numpy(), ".", ms=1.5, color=color, label=label)
        ax.set_title(f"{amp:g} deg")
        ax.set_xlabel(f"damper velocity {corner.upper()} [m/s] (+ compression)")
        ax.set_ylabel("damper force [N]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, markerscale=6)
    save(fig, path)


def against_amplitude(path, title: str, measures: Sequence[RunMeasures],
                      quantities: Sequence[tuple[str, str]]) -> None:
    """Scalar measures (attribute, axis label) against amplitude, per configuration and direction."""
    n = len(quantities)
    cols = min(2, n)
    rows = int(np.ceil(n / cols))
    fig = Figure(figsize=(11.0, 3.6 * rows + 0.5), layout="constrained")
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    labels = list(dict.fromkeys(m.configuration for m in measures))
    for ax, (attr, ylabel) in zip(axes, quantities):
        for color, label in zip(COLORS, labels):
            for direction, style in (("ccw", "-o"), ("cw", "--s")):
                ms = sorted((m for m in measures if m.configuration == label and m.direction == direction),
                            key=lambda m: m.amplitude_deg)
                pts = [(m.amplitude_deg, getattr(m, attr)) for m in ms if getattr(m, attr) is not None]
                if pts:
                    x, y = zip(*pts)
                    ax.plot(x, y, style, color=color, ms=4, lw=1.0, label=f"{label} {direction}")
        ax.set_xlabel("steering amplitude [deg]")
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
    for ax in axes[n:]:
        ax.set_visible(False)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    save(fig, path)
