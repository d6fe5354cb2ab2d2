"""``trackreplay demo -o DIR``: the main job on the bundled data, verb by verb.

Runs the verbs a user would, in order, and prints where each output went:

1. regression of the shipped proving-ground dataset ``datasets/expedition-2003-trc``
   (every recording replayed with the nominal model, metrics and FMVSS 126
   verdicts of recordings and simulations against the stored baseline);
2. the FMVSS 126 verdict of the recorded compliance campaign;
3. one recording replayed and compared (JSON, Rerun ``.rrd``, HTML report);
4. the mismatch diagnosis of the validation campaign, and only then, in the
   last step, what it found set beside the dataset's ``truth.toml``;
5. the bundled synthetic VBOX log imported and checked, to show the importer.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

DATASETS = Path(__file__).resolve().parents[2] / "datasets"
DATASET = DATASETS / "expedition-2003-trc"
SAMPLE = DATASETS / "samples" / "sample_swd.vbo"
# Sine with Dwell runs at three speeds, given as files: the diagnosis holds out the second, fifth and
# eighth in name order (003, 007, 011: one per speed), not the manifest's holdout split.
DIAGNOSIS_RUNS = ("002-swd-080.0deg-ccw-80kmh", "003-swd-100.0deg-ccw-80kmh", "004-swd-120.0deg-ccw-80kmh",
                  "005-swd-140.0deg-ccw-80kmh", "007-swd-080.0deg-ccw-60kmh", "008-swd-120.0deg-ccw-60kmh",
                  "010-swd-080.0deg-ccw-100kmh", "011-swd-120.0deg-ccw-100kmh")


def register(sub) -> None:
    p = sub.add_parser("demo", help="run the main job on the bundled data and print where outputs went")
    p.add_argument("-o", "--output", default="out", help="output folder (default: out)")
    p.set_defaults(func=run)


def _step(title: str, argv: list[str], ok=(0,)) -> int:
    from trackreplay.cli import main

    print(f"\n== {title}\n$ trackreplay {' '.join(argv)}", flush=True)
    code = main(argv)
    if code not in ok:
        raise SystemExit(code)
    return code


def run(args) -> int:
    out = Path(args.output)
    out.mkdir(parents=True, exist_ok=True)
    _step("verify the shipped dataset's checksums", ["datasets", "verify", str(DATASET)])
    _step("regression of the shipped dataset against its baseline (exit 1 would mean something moved)",
          ["regress", str(DATASET), "--json", str(out / "regress.json")])
    campaign = DATASET / "fmvss126"
    sis = sorted(str(p) for p in campaign.glob("*-sis-*.mcap"))
    swd = sorted(str(p) for p in campaign.glob("*-swd-*.mcap"))
    _step("FMVSS 126 verdict of the recorded compliance campaign (exit 1: the recorded vehicle fails)",
          ["fmvss126", *swd, "--sis", *sis, "--json", str(out / "fmvss126-recordings.json")], ok=(0, 1))
    rec = str(DATASET / "validation" / "004-swd-120.0deg-ccw-80kmh.mcap")
    sim = str(out / "004-swd-120-replay.mcap")
    _step("replay one recording through the nominal plant", ["replay", rec, "-o", sim])
    _step("compare recording and simulation",
          ["compare", rec, sim, "--json", str(out / "compare.json"), "--rrd", str(out / "compare.rrd"),
           "--report", str(out / "compare.html")])
    runs = [str(DATASET / "validation" / f"{name}.mcap") for name in DIAGNOSIS_RUNS]
    _step("diagnose the validation campaign's Sine with Dwell runs (never reads truth.toml)",
          ["diagnose", *runs, "--json", str(out / "diagnosis.json"), "--report", str(out / "diagnosis.html"),
           "--rrd", str(out / "diagnosis.rrd"), "-o", str(out / "expedition-2003-augmented.toml")], ok=(0, 1))
    print("\n== what the diagnosis found, beside the dataset's truth.toml (read only now, after it ran)")
    print(found_versus_truth(out / "diagnosis.json", DATASET / "truth.toml"))
    rec_sample = str(out / "sample_rec.mcap")
    _step("import the bundled synthetic VBOX log",
          ["import", str(SAMPLE), "-o", rec_sample, "--meta", "maneuver=swd", "--meta", "amplitude_deg=120",
           "--meta", "direction=ccw", "--meta", "entry_speed_kmh=80", "--accel-frame", "corrected"])
    _step("its data quality (exit 1 means findings, reported and not repaired)",
          ["check", rec_sample, "--json", str(out / "sample_quality.json")], ok=(0, 1))
    print(f"\nOutputs in {out}/:")
    for p in sorted(out.iterdir()):
        print(f"  {p}")
    print(f"\nOpen {out / 'compare.html'} or {out / 'diagnosis.html'} in a browser, or the .rrd files with `rerun`.")
    return 0


def found_versus_truth(diagnosis_json: Path, truth_toml: Path) -> str:
    """A table of the diagnosis's named mechanisms and recalibrations beside the dataset's concealed truth."""
    found = json.loads(diagnosis_json.read_text())
    truth = tomllib.loads(truth_toml.read_text())
    effects = truth.get("effects", {})
    named: dict[str, dict] = {}
    for h in found.get("hypotheses", []):
        if h.get("significant") and h.get("kind") == "mechanism":
            for key, value in h.get("params", {}).items():
                named.setdefault(key.split(".")[0], {})[key] = value
    lines = [f"verdict: {found.get('verdict')}", "", f"{'mechanism':28s} {'in truth':>9s} {'found':>6s}  parameters"]
    for name in sorted(set(effects) | set(named)):
        true_params = effects.get(name, {}).get("given", {})
        detail = []
        for key, value in named.get(name, {}).items():
            ref = true_params.get(key.split(".")[-1])
            detail.append(f"{key} {value:.3g}" + (f" (true {ref:.3g}, {100 * (value / ref - 1):+.1f} %)"
                                                    if ref else ""))
        if name not in named and true_params:
            detail = [f"{k} {v:.3g} (true, not found)" for k, v in true_params.items()]
        lines.append(f"{name:28s} {'yes' if name in effects else 'no':>9s} {'yes' if name in named else 'no':>6s}  "
                     + "; ".join(detail))
    recal = found.get("model", {}).get("recalibrations")   # fitted with the model's mechanisms
    if recal:
        lines += ["", f"{'recalibration':28s} {'found':>10s} {'true':>10s}"]
        # the proving ground scales the tire file's LKY for cornering stiffness: the vehicle's scale is 1 + that
        true_by_key = {("tire.cornering_stiffness_scale" if str(e.get("key", "")).startswith("tire:") else e.get("key")):
                       e.get("value", 1.0 + e.get("relative", 0.0)) for e in truth.get("perturbations", {}).values()}
        for key, value in recal.items():
            ref = true_by_key.get(key)
            lines.append(f"{key:28s} {value:10.4g} {ref if ref is None else f'{ref:10.4g}'}")
    return "\n".join(lines)
