"""``trackreplay replay``: drive the plant with a recording, or repeat a replay exactly.

    trackreplay replay REC.mcap -o SIM.mcap [--vehicle FILE] [--esc thesis|reference|off|recorded]
                       [--ces on|off] [--set KEY=VALUE ...] [--accept-quality] [--output-rate HZ]
    trackreplay replay --again SIM.mcap [-o OUT.mcap]

``--again`` reads the recording's path and sha256 and the whole configuration
from SIM.mcap's metadata and replays it again; the output has the same bytes.
Without ``-o`` it only checks that (exit 0: identical, 1: differs).
"""

from __future__ import annotations

import math
import sys
import tempfile
from pathlib import Path

from plant.vehicle import DEFAULT_VEHICLE
from replay.replaying import ESC_MODES, ReplayOptions, replay, replay_again
from trackreplay.commands.simulate import parse_sets
from trackreplay.errors import TrackreplayError, refuse_overwrite

# Options that --again takes from the replayed run, so they must not be given with it.
_FROM_RUN = ("vehicle", "esc", "ces", "set", "output_rate", "run_id")


def register(sub) -> None:
    p = sub.add_parser("replay", help="replay a recording through the plant (or repeat a replay exactly)",
                       description="The recorded hand-wheel angle drives the plant from the recorded initial "
                                   "speed (straight running); the speed is held or released as the recording's "
                                   "maneuver says. The simulated run links the recording (replays_run_id, "
                                   "replays_sha256, path) and carries its whole configuration, so "
                                   "`trackreplay replay --again SIM.mcap` repeats it bit for bit.")
    p.add_argument("recording", nargs="?", help="recorded run (.mcap); only read")
    p.add_argument("-o", "--output", help="simulated run to write (.mcap)")
    p.add_argument("--again", metavar="SIM.mcap",
                   help="repeat the replay that made SIM.mcap from its metadata alone (with -o: write it there; "
                        "without: only check that the bytes come out the same)")
    p.add_argument("--vehicle", default=None, help=f"vehicle file (TOML; default {DEFAULT_VEHICLE.name})")
    p.add_argument("--esc", choices=ESC_MODES, default=None,
                   help="ESC closed loop (thesis, reference), none (off, the default), or the recorded wheel "
                        "brake pressures open loop (recorded)")
    p.add_argument("--ces", choices=("on", "off"), default=None, help="semi-active dampers (default off)")
    p.add_argument("--set", action="append", default=None, metavar="KEY=VALUE",
                   help="override a vehicle parameter for a what-if, e.g. tire.front_mu_scale=0.9 (repeatable)")
    p.add_argument("--accept-quality", action="store_true",
                   help="replay even though the steering has a spike or gap in the maneuver window "
                        "(recorded in the simulation's metadata)")
    p.add_argument("--output-rate", type=float, default=None,
                   help="logging rate, Hz (default: the recording's steering rate when it is a whole number "
                        "of 1 ms intervals, else 200)")
    p.add_argument("--run-id", default=None, help="run id of the simulation (default replay-<recording id>-...)")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.again is not None:
        return _again(args)
    if args.recording is None or args.output is None:
        raise TrackreplayError("give a recording and -o SIM.mcap (or --again SIM.mcap)")
    try:
        options = ReplayOptions(vehicle_file=args.vehicle or str(DEFAULT_VEHICLE), esc=args.esc or "off",
                                ces=args.ces == "on", overrides=parse_sets(args.set or []),
                                accept_quality=args.accept_quality, output_rate_hz=args.output_rate)
    except ValueError as exc:
        raise TrackreplayError(str(exc)) from None
    refuse_overwrite(args.recording, args.output)
    result = replay(args.recording, options, output=args.output, run_id=args.run_id)
    result.write(args.output)
    _report(args.output, result)
    return 0


def _report(output, result) -> None:
    sim, plan, rec = result.simulation, result.plan, result.recording
    hold = "throughout" if math.isinf(plan.hold_until_s) else f"until {plan.hold_until_s:.3f} s"
    print(f"{output}: {sim.metadata.run_id}, replays {rec.metadata.run_id} ({rec.metadata.maneuver}), "
          f"{sim.simulated_s:.2f} s simulated in {sim.wall_time_s:.2f} s")
    print(f"  start {plan.entry_speed_mps * 3.6:.2f} km/h ({plan.entry_speed_rule}); speed held {hold}: "
          f"{plan.speed_rule}")
    if result.accepted_findings:
        print(f"  --accept-quality: {len(result.accepted_findings)} steering finding(s) in the maneuver window "
              "accepted and recorded in the metadata", file=sys.stderr)
    esc = sim.metadata.parameters.get("esc")
    if esc == "off" and rec.brakes == {} and _has_brakes(rec.path):
        print("  note: the recording has wheel brake pressures; --esc recorded applies them open loop",
              file=sys.stderr)


def _has_brakes(path) -> bool:
    from replay.replaying import BRAKE_PRESSURES
    from replay.runfile import open_run

    with open_run(path) as run:
        return any(p in run.channels for p in BRAKE_PRESSURES)


def _again(args) -> int:
    given = [f"--{name.replace('_', '-')}" for name in _FROM_RUN if getattr(args, name) is not None]
    if args.accept_quality:
        given.append("--accept-quality")
    if args.recording is not None or given:
        extra = ([args.recording] if args.recording else []) + given
        raise TrackreplayError(f"--again takes everything from the replayed run; remove {', '.join(extra)}")
    if args.output is not None:
        refuse_overwrite(args.again, args.output)
    result = replay_again(args.again)
    original = Path(args.again).read_bytes()
    if args.output is not None:
        result.write(args.output)
        same = Path(args.output).read_bytes() == original
        print(f"{args.output}: {'identical to' if same else 'DIFFERS from'} {args.again} "
              f"({result.simulation.metadata.run_id})")
        return 0 if same else 1
    with tempfile.TemporaryDirectory(prefix="trackreplay-again-") as tmp:
        out = Path(tmp) / "again.mcap"
        result.write(out)
        same = out.read_bytes() == original
    print(f"{args.again}: the replay {'reproduces it bit for bit' if same else 'DIFFERS (not reproduced)'} "
          f"({result.simulation.metadata.run_id})")
    return 0 if same else 1
