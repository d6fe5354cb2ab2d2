"""``trackreplay fmvss126 RUN.mcap ... [--sis SIS.mcap ...] [--gvwr KG] [--json OUT.json]``.

FMVSS No. 126 on given runs: A from the Slowly Increasing Steer runs, every
Sine with Dwell run processed per S7.11 and judged per S5.2, a table per run
and the vehicle's verdict over the series. Exit code 0 when the series
complies, 1 when it fails or is incomplete, 2 on bad input (nothing written).

``--simulate [--vehicle FILE] [--esc thesis|reference|off] [--ces on|off] -o DIR``
runs the whole procedure on the plant instead (:mod:`validation.fmvss126.simulate`):
six SIS runs, A, both Sine with Dwell series up to the final amplitude, every
run written into DIR, judged by the same :func:`validation.fmvss126.run_series`
as recordings; the verdict goes to DIR/fmvss126.json. Same exit codes.
"""

from __future__ import annotations

from replay.runfile import open_run
from trackreplay.errors import InputError, staged_outputs
from validation.fmvss126 import report, run_series
from validation.fmvss126.procedure import RunData, as_run_data


def register(sub) -> None:
    p = sub.add_parser("fmvss126", help="FMVSS 126 pass/fail of Sine with Dwell runs (A from SIS runs)",
                       description=__doc__.splitlines()[0].strip("`"))
    p.add_argument("runs", nargs="*", metavar="RUN.mcap", help="Sine with Dwell runs, both directions")
    p.add_argument("--sis", nargs="+", action="extend", default=[], metavar="SIS.mcap",
                   help="Slowly Increasing Steer runs (six: 3 ccw, 3 cw) that give A")
    p.add_argument("--gvwr", type=float, metavar="KG",
                   help="gross vehicle weight rating, kg (default: the runs' metadata)")
    p.add_argument("--json", metavar="OUT.json", help="write the results as JSON (atomically)")
    p.add_argument("--simulate", action="store_true",
                   help="run the whole procedure on the plant (SIS, A, both series) into -o DIR")
    p.add_argument("--vehicle", metavar="FILE", help="with --simulate: vehicle parameter file")
    p.add_argument("--esc", metavar="KIND", help="with --simulate: thesis (default), reference or off")
    p.add_argument("--ces", metavar="on|off", help="with --simulate: CES semi-active dampers (default off)")
    p.add_argument("-o", "--output", metavar="DIR", help="with --simulate: directory for the simulated runs")
    p.set_defaults(func=run)


def load(paths: list[str]) -> list[RunData]:
    """Read each run file fully into memory (bad files raise InputError)."""
    out = []
    for path in paths:
        with open_run(path) as r:
            out.append(as_run_data(r))
    return out


def run(args) -> int:
    if args.simulate:
        return run_simulated(args)
    if not args.runs:
        raise InputError("<command line>", "no Sine with Dwell runs given (RUN.mcap ...)")
    if args.gvwr is not None and not 0.0 < args.gvwr < 1e5:
        raise InputError("<command line>", f"--gvwr {args.gvwr:g} kg is not a plausible GVWR")
    runs = load(args.runs)
    sis = load(args.sis)
    result = run_series(runs, sis, args.gvwr)
    if args.json:
        report.write_json(args.json, result)
    print(report.format_table(result))
    return 0 if result.verdict == "pass" else 1


def run_simulated(args) -> int:
    """``--simulate``: the whole procedure on the plant (:mod:`validation.fmvss126.simulate`).

    ``--esc`` is ``thesis`` (default), ``reference`` or ``off``; ``--ces`` is
    ``on`` or ``off`` (default). Every run goes into ``-o DIR`` as MCAP, the
    result as ``DIR/fmvss126.json`` (and ``--json`` when given). Bad input
    stops before anything is simulated or written.
    """
    from pathlib import Path

    from replay.simulate import DEFAULT_VEHICLE, ESC_CHOICES, SimulationSetup, load_setup_vehicle
    from validation.fmvss126.simulate import RESULT_FILE, run_procedure

    if args.runs or args.sis:
        raise InputError("<command line>", "--simulate makes its own runs: give no RUN.mcap or --sis files")
    if not args.output:
        raise InputError("<command line>", "--simulate needs -o DIR for the simulated runs")
    esc, ces = args.esc or "thesis", args.ces or "off"
    if esc not in ESC_CHOICES:
        raise InputError("<command line>", f"--esc {esc!r}: with --simulate choose one of {', '.join(ESC_CHOICES)}")
    if ces not in ("on", "off"):
        raise InputError("<command line>", f"--ces {ces!r}: with --simulate choose on or off")
    if args.gvwr is not None and not 0.0 < args.gvwr < 1e5:
        raise InputError("<command line>", f"--gvwr {args.gvwr:g} kg is not a plausible GVWR")
    out = Path(args.output)
    if out.exists() and not out.is_dir():
        raise InputError(out, "-o must be a directory")
    setup = SimulationSetup(vehicle_file=args.vehicle or DEFAULT_VEHICLE, esc=esc, ces=ces == "on")
    vehicle = load_setup_vehicle(setup)  # a bad vehicle file stops here, before any output
    gvwr = args.gvwr if args.gvwr is not None else getattr(vehicle, "gvwr_kg", None)
    # The runs and the result land together or not at all (a run failing part-way leaves -o as it was).
    with staged_outputs() as stage:
        folder = stage(out, directory=True)
        result = run_procedure(setup, folder, gvwr_kg=gvwr)
        report.write_json(folder / RESULT_FILE, result.series)
        if args.json:
            report.write_json(stage(args.json), result.series)
    print(report.format_table(result.series))
    print(f"{len(result.sis_files)} SIS and {len(result.swd_files)} Sine with Dwell runs, and {RESULT_FILE}, in {out}")
    return 0 if result.verdict == "pass" else 1
