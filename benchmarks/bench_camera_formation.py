"""The sim's corner errors under ``REAL_FORMATION`` against the real ChArUco photos.

Usage::

    .venv/bin/python benchmarks/bench_camera_formation.py [--frames 30] [--data DIR]

Renders ``benchmark_room-v1`` (the pinhole camera, no calibration error) with the
image formation of :data:`amrdock.sim.image_formation.REAL_FORMATION` and runs
``amrdock.eval.corner_study.run_corner_study`` (the frames of ``amrdock bench
corners``); prints per detector the corner error against the truth and the rig-fit
residual (the dock's markers fitted as one rigid body, the definition of the real
photos' figure), next to the real photos' residual (``run_dataset_study``) and the
clean render's (the scenario's own camera noise).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from amrdock.config.scenario import Scenario, load_scenario
from amrdock.eval.corner_study import dataset_missing, run_corner_study, run_dataset_study
from amrdock.sim.image_formation import REAL_FORMATION

METHODS = ("opencv_none", "opencv_subpix", "opencv_apriltag", "opencv_edge")


def _all_rows(sc: Scenario, frames: int) -> dict[str, dict[str, Any]]:
    rows = run_corner_study(sc, methods=METHODS, frames=frames, seed=0)
    return {r["method"]: r for r in rows if r["condition"] == "all" and "error" not in r}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--data", default="../shared/testdata/opencv_aruco_charuco")
    a = ap.parse_args()
    room = load_scenario("benchmark_room-v1")
    cam = dataclasses.replace(room.noise.camera, **REAL_FORMATION)  # type: ignore[arg-type]
    real_sc = dataclasses.replace(room, noise=dataclasses.replace(room.noise, camera=cam))
    clean = _all_rows(room, a.frames)
    sim = _all_rows(real_sc, a.frames)
    real: dict[str, dict[str, Any]] = {}
    if dataset_missing(a.data) is None:
        real = {r["method"]: r for r in run_dataset_study(a.data, methods=METHODS) if "error" not in r}
    else:
        print(f"real photos skipped: {dataset_missing(a.data)}")
    print(f"{a.frames} frames; px p50 / p95")
    print(
        "| method | clean render: corner err | REAL_FORMATION: corner err | REAL_FORMATION: fit residual "
        "| real photos: fit residual | sim / real (fit residual p50) |"
    )
    print("|---|---|---|---|---|---|")
    for m in METHODS:
        c, s = clean[m]["corner_err_px"], sim[m]
        e, f = s["corner_err_px"], s["fit_residual_px"]
        r = real.get(m, {}).get("fit_residual_px")
        rtxt = f"{r['p50']:.3f} / {r['p95']:.3f}" if r else "n/a"
        ratio = f"{f['p50'] / r['p50']:.2f}" if r else "n/a"
        print(
            f"| `{m}` | {c['p50']:.3f} / {c['p95']:.3f} | {e['p50']:.3f} / {e['p95']:.3f} "
            f"| {f['p50']:.3f} / {f['p95']:.3f} | {rtxt} | {ratio} |"
        )


if __name__ == "__main__":
    main()
