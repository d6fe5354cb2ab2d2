"""``trackreplay diagnose``: name the physics a model misses, from recordings (issue 9)."""

from __future__ import annotations

import sys
from pathlib import Path

from replay.simulate import DEFAULT_VEHICLE
from trackreplay.errors import staged_outputs


def register(sub) -> None:
    p = sub.add_parser("diagnose", help="locate and name the mechanism behind a sim-vs-recording mismatch",
                       description="Replay the runs with the nominal model, locate the structured residual, "
                                   "screen and fit the candidate mechanisms and recalibrations, and give a "
                                   "verdict (identified | none | ambiguous | unexplained). Never reads truth.toml.")
    p.add_argument("inputs", nargs="+", metavar="DATASET|RUN.mcap", help="a dataset folder (its manifest says which runs are held out) or recordings (the second, fifth, ... in name order are held out)")
    p.add_argument("--vehicle", default=DEFAULT_VEHICLE, help="nominal vehicle file")
    p.add_argument("--json", dest="json_out", metavar="OUT.json")
    p.add_argument("--report", metavar="OUT.html")
    p.add_argument("--rrd", metavar="OUT.rrd")
    p.add_argument("-o", "--output", metavar="AUGMENTED_VEHICLE.toml", help="write the augmented vehicle")
    p.add_argument("--jobs", type=int, default=None, help="worker processes (default: all cores)")
    p.set_defaults(func=run)


def run(args) -> int:
    from validation.diagnosis import augment, report
    from validation.diagnosis.pipeline import diagnose

    dx = diagnose(args.inputs, args.vehicle, workers=args.jobs, log=lambda m: print(m, file=sys.stderr))
    source = ", ".join(args.inputs)
    aug = str(Path(args.output)) if args.output else None
    with staged_outputs() as stage:   # all outputs or none
        if args.output:
            augment.write_augmented(dx, stage(args.output), source)
        if args.json_out:
            report.write_json(dx, stage(args.json_out), aug)
        if args.report:
            report.write_html(dx, stage(args.report), f"Diagnosis of {source}")
        if args.rrd:
            report.write_rrd(dx, stage(args.rrd))
    print(f"verdict: {dx.verdict}")
    for s in report.sentences(dx):
        print(s)
    print(f"({dx.timings['total_s']:.0f} s, {dx.timings['replays']} replays)")
    return 0
