"""``trackreplay regress DATASET [--baseline FILE] [--update-baseline] [--jobs N] [--json OUT.json]``.

Replays every run of the dataset with the nominal model (its manifest's
vehicle file, each run's ESC and CES state), computes the comparison metrics
and the FMVSS 126 numbers and verdicts of recordings and simulations, and
compares them with the stored baseline (``DATASET/baseline.json``) using the
per-metric tolerances stored in it. Prints a table of what moved; exit 1
when something moved beyond its tolerance, 0 otherwise, 2 on bad input.
``--update-baseline`` rewrites the baseline (keeping its tolerances) and
prints the diff. Runs fan out over a process pool; results are cached under
``.cache/regress`` (a second run with nothing changed reads the cache, an
interrupted one resumes from it).
"""

from __future__ import annotations

import sys
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("regress", help="replay a dataset with the nominal model and compare with its baseline",
                       description=__doc__.split("\n\n")[1].replace("\n", " "))
    p.add_argument("dataset", metavar="DATASET", help="dataset directory (with manifest.toml)")
    p.add_argument("--baseline", metavar="FILE", help="baseline JSON (default DATASET/baseline.json)")
    p.add_argument("--update-baseline", action="store_true", help="rewrite the baseline and print the diff")
    p.add_argument("--jobs", type=int, metavar="N", help="worker processes (default: the machine's cores)")
    p.add_argument("--json", metavar="OUT.json", help="write every metric and what moved as JSON")
    p.add_argument("--no-cache", action="store_true", help="recompute every run (the cache is not read or written)")
    p.set_defaults(func=run)


def run(args) -> int:
    from trackreplay.errors import atomic_output
    from validation.regress import baseline as B
    from validation.regress import regress

    if args.jobs is not None and args.jobs < 1:
        from trackreplay.errors import InputError
        raise InputError("<command line>", "--jobs must be at least 1")
    result = regress(args.dataset, baseline=None if args.update_baseline else args.baseline, jobs=args.jobs,
                     use_cache=not args.no_cache)
    print(f"{result.dataset}: {len(result.runs)} runs ({result.computed} replayed, {result.cached} from the cache) "
          f"in {result.wall_time_s:.1f} s")
    for name, c in result.campaigns.items():
        print(f"  FMVSS 126 {name}: recordings {c['rec.verdict']} (A {_a(c['rec.a_deg'])}), "
              f"simulations {c['sim.verdict']} (A {_a(c['sim.a_deg'])})")
    if args.json:
        import json
        with atomic_output(args.json) as tmp:
            tmp.write_text(json.dumps(result.to_json(), indent=1, allow_nan=False) + "\n", encoding="utf-8")
    if args.update_baseline:
        path = Path(args.baseline) if args.baseline else result.default_baseline
        old = B.load(path) if path.is_file() else None
        tolerances = old.get("tolerances") if old else None
        doc = result.document(tolerances)
        if old and old.get("metric_tolerances"):
            doc["metric_tolerances"] = old["metric_tolerances"]
        B.write(path, doc)
        diff = B.moved(doc, old, changed_only=True) if old else []
        print(f"baseline written: {path} ({'new' if old is None else f'{len(diff)} value(s) changed'})")
        if diff:
            print(B.format_table(diff))
        return 0
    if result.baseline_path is None:
        print(f"no baseline in {args.dataset} (make one with --update-baseline)", file=sys.stderr)
        return 1
    if result.moved:
        print(f"MOVED beyond tolerance against {result.baseline_path}: {len(result.moved)} metric(s)")
        print(B.format_table(result.moved, limit=60))
        return 1
    print(f"nothing moved against {result.baseline_path}")
    return 0


def _a(a) -> str:
    return "-" if a is None else f"{a:g} deg"
