"""The full diagnosis proof (issue 9): every library mechanism, the null case, an
out-of-library effect and three pairs. ``make proof`` only.

Same rules as tests/test_diagnosis.py, on the full 12-run proving-ground ``diagnosis``
campaign (8 train, 4 holdout, ESC runs included: brake_hydraulics needs braking),
``--perturb default --noise default``; seeds and magnitudes from this file, the diagnosis
never reads truth.toml. Tolerance on the main parameter: 25 %, 35 % for tire_relaxation
and sensor_lag (weakly identifiable at the Sine with Dwell's 0.7 Hz: a lag of a few
hundredths of a second is a few degrees of phase). The held-out NRMSE of each mechanism's
affected channels (:data:`AFFECTED`: the channels it mainly moves on these maneuvers) must at
least halve from the nominal model's to the diagnosed model's; brake hydraulics' on the held-out
runs with ESC braking, the only ones it acts in.

At the end of the module the pass/fail table per case goes to ``out/proof-diagnosis.md``
(for the README).
"""

from __future__ import annotations

import math
import subprocess
import time
from concurrent.futures import ProcessPoolExecutor
from datetime import datetime, timezone
from pathlib import Path

import pytest

from replay.proving_ground import generate_campaign
from trackreplay import catalog
from trackreplay.errors import atomic_output
from validation.diagnosis.pipeline import diagnose
from validation.diagnosis.rank import channel_nrmse

from diagnosis_ci import fitted_params, split_effect, stiffer_front_bar  # the CI part's helpers (tests/ is on sys.path)

pytestmark = pytest.mark.proof

SEED = 11
CREATED_AT = "2025-01-15T00:00:00Z"  # pinned: the same arguments give the same recordings
REPORT = Path(__file__).resolve().parents[1] / "out" / "proof-diagnosis.md"

ROLL, ROLL_RATE, YAW_RATE, AY, PITCH_RATE, SPEED = (catalog.get(n).name for n in (
    "roll_angle", "roll_rate", "yaw_rate", "lateral_acceleration", "pitch_rate", "speed"))
BRAKE_PRESSURES = tuple(catalog.get(f"brake_pressure_{c}").name for c in ("fl", "fr", "rl", "rr"))

# mechanism -> (effect NAME.PARAM=VALUE at a realistic magnitude, tolerance on the main parameter)
CASES = {
    "body_mount_compliance": ("body_mount_compliance.roll_stiffness=2.5e5", 0.25),
    "steering_compliance": ("steering_compliance.compliance=3e-5", 0.25),
    "tire_relaxation": ("tire_relaxation.lateral_length=1.3", 0.35),
    "brake_hydraulics": ("brake_hydraulics.dead_time=0.1", 0.25),
    "damper_friction": ("damper_friction.friction_force=150.0", 0.25),
    "damper_frequency_dependence": ("damper_frequency_dependence.series_stiffness=3e5", 0.25),
    "aero_drag": ("aero_drag.drag_area=1.35", 0.25),
    "rolling_resistance": ("rolling_resistance.coefficient=0.012", 0.25),
    "road": ("road.crossfall_angle=0.02", 0.25),
    # stated accel_frame='corrected', sensor body-fixed: the unstated share of gravity is 1
    "accelerometer_gravity": ("accelerometer_gravity.gravity_scale=1.0", 0.25),
    "sensor_offset": ("sensor_offset.offset_x=-0.8", 0.25),
    "sensor_lag": ("sensor_lag.time_constant=0.03", 0.35),
}
# mechanism -> channels whose held-out NRMSE must at least halve (what it mainly moves in a SwD or SIS)
AFFECTED = {
    "body_mount_compliance": (ROLL, ROLL_RATE),
    "steering_compliance": (YAW_RATE, AY),
    "tire_relaxation": (YAW_RATE, AY),              # the lateral force lags the slip
    "brake_hydraulics": BRAKE_PRESSURES,            # ... on the held-out ESC runs (BRAKING)
    "damper_friction": (ROLL_RATE,),
    "damper_frequency_dependence": (PITCH_RATE,),   # its stiffness acts at the pitch frequency and above
    "aero_drag": (SPEED,),
    "rolling_resistance": (SPEED,),
    "road": (YAW_RATE, AY),                         # the crossfall's pull
    "accelerometer_gravity": (AY,),
    "sensor_offset": (AY,),
    "sensor_lag": (YAW_RATE, AY, ROLL_RATE),        # the three large inertial signals
}
BRAKING = ("brake_hydraulics",)   # act only while braking: their check is on the held-out ESC runs
PAIRS = (("body_mount_compliance", "accelerometer_gravity"), ("steering_compliance", "sensor_offset"),
         ("tire_relaxation", "aero_drag"))


@pytest.fixture(scope="module")
def pool():
    with ProcessPoolExecutor(2) as p:
        yield p


@pytest.fixture(scope="module")
def table():
    """Rows of the pass/fail table, written to :data:`REPORT` when the module is done."""
    rows: list[dict] = []
    yield rows
    if rows:
        _write_table(rows)


def _diagnosed(pool, folder, effects):
    """Generate the full diagnosis campaign with ``effects`` and diagnose it; also the two times, s."""
    t0 = time.perf_counter()
    generate_campaign("diagnosis", folder, effects=list(effects), perturb="default", noise="default", seed=SEED,
                      workers=2, progress=None, created_at=CREATED_AT)
    t1 = time.perf_counter()
    dx = diagnose([str(folder)], pool=pool, workers=2)
    return dx, t1 - t0, time.perf_counter() - t1


def _named(dx) -> set[str]:
    return {c.name for w in dx.winners for c in w.fit.candidates}


def _fitted_vs_true(dx, effects) -> str:
    p = fitted_params(dx)
    out = []
    for effect in effects:
        key, truth = split_effect(effect)
        param = key.rpartition(".")[2]
        if key in p:
            out.append(f"{param} {p[key]:.3g} / {truth:.3g} ({100 * (p[key] / truth - 1):+.0f} %)")
        else:
            out.append(f"{param} not fitted / {truth:.3g}")
    return "; ".join(out) or "-"


def _single_failures(dx, mechanism: str) -> list[str]:
    effect, tol = CASES[mechanism]
    key, truth = split_effect(effect)
    failures = []
    if dx.verdict != "identified":
        failures.append(f"verdict {dx.verdict}")
    top = dx.winners[0] if dx.winners else None
    names = [c.name for c in top.fit.candidates] if top else []
    if names != [mechanism]:
        failures.append(f"top {' + '.join(names) or 'nothing'}")
    value = fitted_params(dx).get(key)
    if value is None or abs(value - truth) > tol * abs(truth):
        failures.append(f"{key} {value} vs {truth} (tolerance {100 * tol:.0f} %)")
    if mechanism not in AFFECTED:
        failures.append("no affected channels stated")
    for c, (before, _, after) in _heldout_nrmse(dx, [mechanism]).items():
        if not after <= 0.5 * before:   # NaN fails too
            failures.append(f"held-out NRMSE {c} {after} vs nominal {before} (not halved)")
    others = [h.fit.name for h in dx.hypotheses if h.significant and h is not top]
    if others:
        failures.append(f"also significant: {', '.join(others)}")
    return failures


def _heldout_nrmse(dx, mechanisms) -> dict[str, tuple[float, float, float]]:
    """Held-out NRMSE (fraction) of the mechanisms' affected channels: nominal model, recalibration-only
    model, diagnosed model."""
    problem = dx.problem
    runs = range(len(problem.holdout))
    if all(m in BRAKING for m in mechanisms):
        runs = [i for i in runs if problem.holdout[i].info.esc != "off"]
    obs = [problem.holdout[i] for i in runs]
    models = (problem.sims_nominal_holdout, dx.baseline.heldout_sims, dx.model.heldout_sims)
    nrmse = [channel_nrmse(problem, obs, [sims[i] for i in runs]) for sims in models]
    channels = dict.fromkeys(c for m in mechanisms for c in AFFECTED.get(m, ()))
    return {c: tuple(n.get(c, math.nan) for n in nrmse) for c in channels}


def _heldout_cell(dx, mechanisms) -> str:
    """``channel nominal -> diagnosed %`` per affected channel, with the recalibration-only model's
    figure (how much of the cut the recalibrations alone make: the perturbations are misfits too)."""
    cells = [f"{c} {100 * b:.2f} -> {100 * a:.2f} % (recalibrated only {100 * r:.2f} %)"
             for c, (b, r, a) in _heldout_nrmse(dx, mechanisms).items()]
    return "; ".join(cells) or "-"


def _record(table, case, effects, run, check, mechanisms=()):
    """Run the case, append its row, fail with the reasons (a crash is recorded too)."""
    try:
        dx, t_gen, t_dx = run()
    except Exception as exc:
        table.append({"case": case, "effects": effects, "verdict": "error", "named": "-", "fitted": "-",
                      "heldout": "-", "failures": [f"{type(exc).__name__}: {exc}"], "time": "-"})
        _write_table(table)
        raise
    failures = check(dx)
    table.append({"case": case, "effects": effects, "verdict": dx.verdict,
                  "named": " + ".join(sorted(_named(dx))) or "-", "fitted": _fitted_vs_true(dx, effects),
                  "heldout": _heldout_cell(dx, mechanisms), "failures": failures,
                  "time": f"{t_gen:.0f} s + {t_dx:.0f} s"})
    _write_table(table)  # after every case: a proof stopped part-way keeps what it measured
    assert not failures, (failures, dx.reasons)


@pytest.mark.parametrize("mechanism", sorted(CASES))
def test_every_mechanism(mechanism, pool, tmp_path, table):
    effects = [CASES[mechanism][0]]
    _record(table, mechanism, effects, lambda: _diagnosed(pool, tmp_path / mechanism, effects),
            lambda dx: _single_failures(dx, mechanism), [mechanism])


def test_null_case(pool, tmp_path, table):
    def check(dx):
        failures = [] if dx.verdict == "none" else [f"verdict {dx.verdict}"]
        significant = [h.fit.name for h in dx.hypotheses if h.significant]
        return failures + ([f"significant: {', '.join(significant)}"] if significant else [])

    _record(table, "null (perturbations and noise only)", [], lambda: _diagnosed(pool, tmp_path / "null", []),
            check)


def test_out_of_library_effect(pool, tmp_path, table):
    effects = [stiffer_front_bar()]

    def check(dx):
        return [] if dx.verdict in ("unexplained", "ambiguous") else [f"verdict {dx.verdict}"]

    _record(table, "out of library (front anti-roll bar x1.8)", effects,
            lambda: _diagnosed(pool, tmp_path / "ool", effects), check)


@pytest.mark.parametrize("pair", PAIRS, ids=["+".join(p) for p in PAIRS])
def test_pairs(pair, pool, tmp_path, table):
    effects = [CASES[m][0] for m in pair]

    def check(dx):
        failures = [] if dx.verdict == "identified" else [f"verdict {dx.verdict}"]
        named = _named(dx)
        return failures + ([] if named == set(pair) else [f"named {' + '.join(sorted(named)) or 'nothing'}"])

    _record(table, " + ".join(pair), effects, lambda: _diagnosed(pool, tmp_path / "pair", effects), check, pair)


def _write_table(rows: list[dict]) -> None:
    """Write the table; rows of cases not run this time are kept from the last table, with their date."""
    today = f"{datetime.now(timezone.utc):%Y-%m-%d} {_commit()}"
    for r in rows:
        r.setdefault("date", today)
    merged = {r["case"]: r for r in _previous_rows()}
    merged.update({r["case"]: r for r in rows})
    rows = list(merged.values())
    passed = sum(1 for r in rows if _result(r) == "pass")
    lines = [
        "# Diagnosis proof on concealed effects (`make proof`)",
        "",
        f"tests/test_diagnosis_proof.py: each case is a proving-ground "
        f"`diagnosis` campaign (12 runs: 8 train, 4 holdout) with only its effects on, `--perturb default "
        f"--noise default`, seed {SEED}. Main parameter within 25 % (35 % for tire_relaxation and sensor_lag); "
        f"held-out NRMSE of the affected channels, nominal -> diagnosed model, at least halved (single "
        f"mechanisms; shown for pairs); time = generation + diagnosis on 2 cores. "
        f"{passed} of {len(rows)} cases pass.",
        "",
        HEADER,
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cells = (r["case"], r["verdict"], r["named"], r["fitted"], r.get("heldout", "-"), _result(r), r["time"],
                 r["date"])
        lines.append("| " + " | ".join(c.replace("|", "/") for c in cells) + " |")
    with atomic_output(REPORT) as tmp:
        tmp.write_text("\n".join(lines) + "\n", encoding="utf-8")


HEADER = ("| case | verdict | named | main parameter: fitted / true | held-out NRMSE of the affected channels "
          "| result | time | date, commit |")
#: The headers of earlier tables (their rows are read with the held-out cell "-").
OLD_HEADERS = ("| case | verdict | named | main parameter: fitted / true | result | time | date, commit |",
               "| case | verdict | named | main parameter: fitted / true | result | time | date |")


def _commit() -> str:
    """The checkout's commit (``+`` when code has changes; documents do not count): rows of one table
    may come from different code."""
    root = REPORT.parents[1]
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"], capture_output=True,
                              text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--",
                                ".", ":(exclude)*.md"], capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "-"
    return head + ("+" if dirty else "")


def _result(row: dict) -> str:
    if "result" in row:
        return row["result"]
    return "pass" if not row["failures"] else "FAIL: " + "; ".join(row["failures"])


def _previous_rows() -> list[dict]:
    """The rows of the last table (a run of part of the proof keeps the other cases' latest result)."""
    if not REPORT.exists():
        return []
    keys = ("case", "verdict", "named", "fitted", "heldout", "result", "time", "date")
    lines = REPORT.read_text(encoding="utf-8").splitlines()
    header = next((h for h in (HEADER,) + OLD_HEADERS if h in lines), None)
    if header is None:
        return []
    rows = []
    for line in lines[lines.index(header) + 2:]:
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if header != HEADER and len(cells) == len(keys) - 1:
            cells.insert(4, "-")
        if len(cells) == len(keys):
            rows.append(dict(zip(keys, cells)))
    return rows
