"""Interrupt an episode in each stage, resume it, and compare with an uninterrupted run.

    python benchmarks/resume_check.py --out DIR [--preset ci] [--stages capture reconstruct ...]
        [--reference RUN] [--delay-s 5]

For every stage: ``cell episode`` runs until the stage has begun (its ``[stage]`` line) and
``delay_s`` more, gets Ctrl-C (SIGINT), must exit 130, and is run again into the same folder.
The resumed run's metrics must equal the uninterrupted run's (``--reference``, or one made
first into DIR/reference), every figure but the wall times; so must its seam map and scan
path. Writes DIR/resume_check.json and prints a line per stage.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

STAGES = ("capture", "reconstruct", "segment", "localize", "scan_plan", "scan")
SHORT_STAGES_S = {"localize": 1.0, "scan_plan": 0.2}
"""Stages that take a few seconds or less are interrupted sooner, so that the signal lands in them."""
SAME_FILES = ("seam.json", "scan_path.json")


def _command(preset: str, out: Path) -> list[str]:
    return [str(Path(sys.executable).parent / "cell"), "episode", "--preset", preset, "--out", str(out)]


def _interrupted(preset: str, out: Path, stage: str, delay_s: float) -> tuple[int, float]:
    """Run until stage has begun and delay_s more, then SIGINT; (exit code, seconds into the stage)."""
    # a shell's background job starts with SIGINT ignored, and Python then keeps it ignored: give
    # the child the default disposition, so that it turns SIGINT into KeyboardInterrupt as at a terminal
    process = subprocess.Popen(_command(preset, out), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    begun = None
    for line in process.stdout:
        if line.strip() == f"[{stage}]":
            begun = time.perf_counter()
            break
    if begun is None:
        return process.wait(), float("nan")
    time.sleep(delay_s)
    process.send_signal(signal.SIGINT)
    for _ in process.stdout:  # drain, so that the child never blocks on a full pipe
        pass
    return process.wait(), time.perf_counter() - begun


def _figures(run: Path) -> dict:
    metrics = json.loads((run / "metrics.json").read_text())
    metrics.pop("stage_wall_s", None)
    return metrics


def _differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(a) | set(b)):
        va, vb = a.get(key), b.get(key)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _differences(va, vb, f"{prefix}{key}.")
        elif va != vb:
            out.append(f"{prefix}{key}: {va} != {vb}")
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--preset", default="ci")
    parser.add_argument("--stages", nargs="+", default=list(STAGES), choices=STAGES)
    parser.add_argument("--reference", type=Path, default=None, help="an uninterrupted run of the same preset")
    parser.add_argument("--delay-s", type=float, default=5.0)
    args = parser.parse_args()
    reference = args.reference or args.out / "reference"
    if not (reference / "metrics.json").is_file():
        subprocess.run(_command(args.preset, reference), check=True, stdout=subprocess.DEVNULL)
    expected = _figures(reference)
    results = {}
    for stage in args.stages:
        run = args.out / f"interrupted_in_{stage}"
        code, into_s = _interrupted(args.preset, run, stage, min(args.delay_s, SHORT_STAGES_S.get(stage, args.delay_s)))
        resumed = subprocess.run(_command(args.preset, run), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                 text=True)
        differences = _differences(expected, _figures(run)) if resumed.returncode == 0 else [resumed.stderr[-500:]]
        differences += [f"{name} differs" for name in SAME_FILES
                        if (run / name).read_bytes() != (reference / name).read_bytes()]
        results[stage] = {"exit_code_when_interrupted": code, "seconds_into_stage": round(into_s, 1),
                          "resumed_exit_code": resumed.returncode, "differences": differences}
        verdict = "same figures and files" if not differences else f"{len(differences)} differences: {differences[:3]}"
        print(f"{stage:12s} interrupted {into_s:5.1f} s in (exit {code}), resumed (exit {resumed.returncode}): "
              f"{verdict}", flush=True)
    (args.out / "resume_check.json").write_text(json.dumps(results, indent=1) + "\n")
    return 0 if all(r["exit_code_when_interrupted"] == 130 and not r["differences"] for r in results.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
