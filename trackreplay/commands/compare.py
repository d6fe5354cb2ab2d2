"""``trackreplay compare REC SIM``: how close did the simulation come to the recording?

REC and SIM are two run files, or two folders whose runs are paired by the
simulation's metadata link (``replays_run_id``, checked against
``replays_sha256`` when given). Prints the alignment and a line per channel
and per wheel; ``--json``, ``--rrd`` and ``--report`` write the full result.
All comparisons are computed before anything is written, and the outputs land all
or none.
"""

from __future__ import annotations

import re
from pathlib import Path

from trackreplay import params as P
from trackreplay.errors import ConfigError, InputError, staged_outputs
from validation.compare import CompareParams, LoadedRun, compare
from validation.compare.pairing import pair_folders
from validation.compare.result import write_json

EXAMPLE = "trackreplay compare rec.mcap sim.mcap --json cmp.json --rrd cmp.rrd --report cmp.html"


def register(sub) -> None:
    p = sub.add_parser("compare", help="compare a simulation with a recording (files or folders)",
                       description=__doc__.splitlines()[0], epilog=f"example: {EXAMPLE}")
    p.add_argument("rec", help="recorded run (.mcap) or folder of recordings")
    p.add_argument("sim", help="simulated run (.mcap) or folder of simulations")
    p.add_argument("--json", metavar="OUT.json", help="write the metrics as JSON")
    p.add_argument("--rrd", metavar="OUT.rrd",
                   help="write the Rerun view (with two folders: a folder, one .rrd per pair)")
    p.add_argument("--report", metavar="OUT.html", help="write a self-contained HTML report")
    add_param_options(p)
    p.set_defaults(func=run)


def add_param_options(p) -> None:
    p.add_argument("--params", metavar="FILE.toml", help="comparison parameters (validation.compare.params)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override one parameter, e.g. --set corridors.yaw_rate.relative=0.2")
    p.add_argument("--align", choices=("auto", "bos", "xcorr", "none"), help="alignment method (default: auto)")
    p.add_argument("--window", nargs=2, type=float, metavar=("START", "END"),
                   help="comparison window, s from BOS (default: BOS to COS + 2 s for a SwD)")


def load_params(args) -> CompareParams:
    """Parameters from --params, then each --set, then --align/--window."""
    try:
        params = P.load(CompareParams, args.params) if args.params else CompareParams()
        for item in args.set:
            key, sep, value = item.partition("=")
            if not sep:
                raise ConfigError("--set", f"expected KEY=VALUE, got {item!r}")
            params = P.override(params, key.strip(), value.strip())
        if args.align:
            params = P.override(params, "alignment", args.align, file="--align")
        if args.window:
            params = P.override(params, "window", list(args.window), file="--window")
    except (ValueError, KeyError) as exc:
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else str(exc)
        raise ConfigError(args.params or "--set", message) from None
    return params


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9._-]+", "_", name)


def pair_file_names(pairs, comparisons) -> list[str]:
    """``REC__SIM.rrd`` of each pair from the run ids; where two pairs would share a name (two
    simulations of one recording under the default run id), the simulation's file name is added."""
    names = [f"{_safe(c.result.recording.run_id)}__{_safe(c.result.simulation.run_id)}" for c in comparisons]
    shared = {n for n in names if names.count(n) > 1}
    return [f"{n}__{_safe(Path(p.sim_path).stem)}.rrd" if n in shared else f"{n}.rrd" for n, p in zip(names, pairs)]


def _print(result) -> None:
    al = result.alignment
    print(f"{result.recording.run_id} vs {result.simulation.run_id}: aligned by {al.method}, "
          f"offset {al.offset_s * 1e3:+.3f} ms; window {result.window_s[0]:+.3f} .. {result.window_s[1]:+.3f} s "
          f"from BOS at {result.rate_hz:g} Hz")
    print(f"  {'channel':<22} {'RMSE (SI)':>11} {'NRMSE':>7} {'corr':>7} {'gain':>7} {'phase deg':>9} "
          f"{'corridor':>8}")
    for m in result.channels:
        corridor = "-" if m.corridor_fraction is None else f"{100 * m.corridor_fraction:.1f}%"
        print(f"  {m.channel:<22} {m.rmse:>11.4g} {100 * m.nrmse:>6.2f}% {m.correlation:>7.4f} {m.gain:>7.4f} "
              f"{m.phase_deg:>9.2f} {corridor:>8}")
    for w in result.pulses:
        delays = ", ".join(f"{1e3 * m.onset_delay_s:+.1f}" for m in w.matches) or "-"
        print(f"  brakes {w.wheel.upper()}: rec {len(w.rec)}, sim {len(w.sim)} pulses; matched {len(w.matches)} "
              f"(onset delay ms: {delays}), missed {len(w.missed)}, extra {len(w.extra)}")
    for note in result.notes:
        print(f"  note: {note}")


def run(args) -> int:
    from validation import report, rerun_view

    params = load_params(args)
    rec, sim = Path(args.rec), Path(args.sim)
    pairing = None
    if rec.is_dir() or sim.is_dir():
        if not (rec.is_dir() and sim.is_dir()):
            raise InputError(rec if not rec.is_dir() else sim, "give two run files or two folders, not one of each")
        pairing = pair_folders(rec, sim)
        comparisons = [compare(LoadedRun.read(p.rec_path), LoadedRun.read(p.sim_path), params)
                       for p in pairing.pairs]
    else:
        comparisons = [compare(LoadedRun.read(rec), LoadedRun.read(sim), params)]
    for c in comparisons:
        _print(c.result)
    if pairing is not None:
        print(f"{len(pairing.pairs)} pair(s); unpaired: {len(pairing.unpaired_recordings)} recording(s), "
              f"{len(pairing.unpaired_simulations)} simulation(s)")
        for u in (*pairing.unpaired_recordings, *pairing.unpaired_simulations):
            print(f"  unpaired {u.path}: {u.reason}")
    written = []
    with staged_outputs() as stage:   # all outputs or none
        if args.json:
            if pairing is None:
                write_json(stage(args.json), comparisons[0].result)
            else:
                write_json(stage(args.json), {"pairing": pairing.to_dict(),
                                              "comparisons": [c.result.to_dict() for c in comparisons]})
            written.append(args.json)
        if args.rrd:
            if pairing is None:
                rerun_view.write_comparison(stage(args.rrd), comparisons[0])
                written.append(args.rrd)
            else:
                folder = stage(args.rrd, directory=True)
                for c, name in zip(comparisons, pair_file_names(pairing.pairs, comparisons)):
                    rerun_view.write_comparison(folder / name, c)
                    written.append(str(Path(args.rrd) / name))
        if args.report:
            report.write_report(stage(args.report), comparisons, pairing)
            written.append(args.report)
    for path in written:
        print(f"wrote {path}")
    return 0
