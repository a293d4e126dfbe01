"""Odometry calibration (latency, scale, drift), the parameter checks, the fitted
parameter file through the CLI, and the real-data protocols (skipped without ../shared)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from synth_odom import SynthLog, make_log, write_carmen

from amrdock.cli import main
from amrdock.eval.bench_realdata import (
    OdomDegradation,
    degrade_odometry,
    fitted_neo_params,
    run_realdata_trial,
    thin_by_motion,
)
from amrdock.eval.localize_carmen import build_reference_map, estimate_odom_time_offset, write_params_file
from amrdock.geometry.se2 import SE2
from amrdock.localization import LOCALIZERS, Observation
from amrdock.localization.calibrate import (
    calibrate,
    calibrate_log,
    check_min_score,
    check_params,
    match_scan_pair,
    param_overrides,
)
from amrdock.localization.carmen import CarmenLog, LaserRecord, read_carmen
from amrdock.localization.observation import BeamSet
from amrdock.localization.params import AmclParams, NeoLocalizationParams
from amrdock.stack.config import load_stack_config
from conftest import testdata as shared_testdata


def _clouds(log: SynthLog) -> list[np.ndarray]:
    out = []
    for r in log.ranges:
        b = BeamSet(SE2(), r, np.linspace(-math.pi / 2, math.pi / 2, r.size), 0.0, 81.0)
        out.append(b.endpoints_in_base(b.valid(0.05, 30.0)))
    return out


@pytest.fixture(scope="module")
def synth() -> SynthLog:
    return make_log(scale=1.03, latency_s=0.05, drift_rad_per_m=math.radians(1.5))


@pytest.fixture(scope="module")
def synth_cal(synth: SynthLog):  # type: ignore[no-untyped-def]
    return calibrate(synth.t_scan, _clouds(synth), synth.odom_t, synth.odom)


def test_scan_pair_match_recovers_a_known_increment(synth: SynthLog) -> None:
    clouds = _clouds(synth)
    a, b = synth.truth[10], synth.truth[14]
    true = SE2(*a).inverse() * SE2(*b)
    guess = SE2(true.x + 0.1, true.y - 0.08, true.yaw + math.radians(4.0))
    got, rms, frac = match_scan_pair(clouds[10], clouds[14], guess)
    assert abs(got.x - true.x) < 0.01 and abs(got.y - true.y) < 0.01
    assert abs(got.yaw - true.yaw) < math.radians(0.2)
    assert rms < 0.03 and frac > 0.8


def test_recovers_injected_scale_latency_and_drift(synth_cal) -> None:  # type: ignore[no-untyped-def]
    c = synth_cal
    assert c.pairs_used > 0.8 * c.pairs
    assert c.latency_s.value == pytest.approx(0.05, abs=max(0.01, 3 * c.latency_s.std))
    assert 0.0 < c.latency_s.std < 0.02
    assert c.trans_scale.value == pytest.approx(1.03, abs=0.004)
    assert abs(c.trans_scale.value - 1.03) < 4 * c.trans_scale.std + 0.001
    assert math.degrees(c.yaw_drift_rad_per_m.value) == pytest.approx(1.5, abs=0.15)
    assert c.rot_scale.value == pytest.approx(1.0, abs=0.02)
    assert "latency" in c.summary() and "3.0" in c.summary()


def test_no_error_injected_gives_none_measured() -> None:
    log = make_log(scale=1.0, latency_s=0.0, duration_s=30.0)
    c = calibrate(log.t_scan, _clouds(log), log.odom_t, log.odom)
    assert abs(c.latency_s.value) < 0.01
    assert c.trans_scale.value == pytest.approx(1.0, abs=0.003)
    assert abs(math.degrees(c.yaw_drift_rad_per_m.value)) < 0.1


def test_warnings_fire_for_the_thesis_values_and_not_for_the_fitted_ones(synth_cal) -> None:  # type: ignore[no-untyped-def]
    neo, amcl = NeoLocalizationParams(), AmclParams(alpha1=0.0002, alpha2=0.0002, alpha3=0.0002)
    warn = check_params(synth_cal, neo=neo, amcl=amcl, odom_time_offset_s=0.0)
    keys = {(w.node, w.key) for w in warn}
    assert ("neo_localization2_node", "odometry_std_xy") in keys  # 0.01 / m against 3 % scale
    assert ("amcl", "alpha3") in keys and ("amcl", "alpha2") in keys
    assert ("localize", "odom_time_offset_s") in keys
    lat = next(w for w in warn if w.key == "odom_time_offset_s")
    offset = float(lat.message.split("--odom-time-offset ")[1].split()[0])
    assert offset == pytest.approx(0.05, abs=0.015) and lat.required == pytest.approx(offset, abs=1e-3)
    xy = next(w for w in warn if w.key == "odometry_std_xy")
    assert "odometry_std_xy: " in xy.message and xy.required > 0.03
    over = param_overrides(synth_cal, neo=neo, amcl=amcl)
    fitted_neo = replace(neo, **over["neo_localization2_node"])  # type: ignore[arg-type]
    fitted_amcl = replace(amcl, **over["amcl"])  # type: ignore[arg-type]
    quiet = check_params(
        synth_cal, neo=fitted_neo, amcl=fitted_amcl, odom_time_offset_s=synth_cal.latency_s.value
    )
    assert quiet == []


def test_min_score_check() -> None:
    w = check_min_score(0.2, 0.23)
    assert w is not None and w.required == pytest.approx(0.115) and "min_score: 0.115" in w.message
    assert check_min_score(0.1, 0.23) is None
    assert check_min_score(0.2, math.nan) is None


def test_fitted_parameter_file_round_trips(synth_cal, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    base = load_stack_config("amr-v1")
    over = param_overrides(synth_cal, neo=base.neo_localization2_node, amcl=base.amcl, start_score=0.2)
    assert "alpha3" in over["amcl"]  # amr-v1's 2e-4 is too small for 3 %
    out = write_params_file(over, tmp_path / "fitted.yaml", base="amr-v1", header="fitted\nby a test")
    cfg = load_stack_config(out)
    neo = cfg.neo_localization2_node
    assert neo.odometry_std_xy == over["neo_localization2_node"]["odometry_std_xy"]
    assert neo.min_score == pytest.approx(0.1) and neo.search_every_update
    assert cfg.amcl.sigma_hit == 0.05  # the rest of amr-v1 kept
    assert out.read_text(encoding="utf-8").startswith("# fitted\n# by a test\n")
    assert check_params(synth_cal, neo=neo, amcl=cfg.amcl) == []


def test_cli_warns_writes_params_and_is_quiet_with_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = write_carmen(make_log(scale=1.03, latency_s=0.05, duration_s=30.0), tmp_path / "synth.clf")
    out = tmp_path / "fitted.yaml"
    assert main(["localize", "--carmen", str(log), "--write-params", str(out)]) == 0
    r = capsys.readouterr()
    assert "translation scale error: 3.0" in r.out
    assert "WARNING: neo_localization2_node.odometry_std_xy is 0.01" in r.err
    offset = r.err.split("--odom-time-offset ")[1].split()[0]
    assert float(offset) == pytest.approx(0.05, abs=0.015)
    assert main(["localize", "--carmen", str(log), "--params", str(out), "--odom-time-offset", offset]) == 0
    r2 = capsys.readouterr()
    assert "WARNING" not in r2.err and "the parameters fit the log" in r2.out
    assert main(["localize", "--carmen", str(log), "--json", str(tmp_path / "x.json")]) != 0
    assert "--map and --json go together" in capsys.readouterr().err


def test_degradation_is_seeded_and_reproducible() -> None:
    t = np.linspace(0.0, 40.0, 41)
    truth = np.column_stack([t, 0.1 * np.sin(t), 0.05 * np.cos(t)])
    a = degrade_odometry(truth, OdomDegradation(), seed=3)
    b = degrade_odometry(truth, OdomDegradation(), seed=3)
    c = degrade_odometry(truth, OdomDegradation(), seed=4)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    exact = degrade_odometry(truth, OdomDegradation(0.03, 0.0, 0.0, 0.0, 0.0), seed=0)
    path = np.hypot(*np.diff(truth[:, :2], axis=0).T).sum()
    odo = np.hypot(*np.diff(exact[:, :2], axis=0).T).sum()
    assert odo / path == pytest.approx(1.03, rel=1e-9)
    drift = degrade_odometry(truth, OdomDegradation(0.0, math.radians(1.5), 0.0, 0.0, 0.0), seed=0)
    yaw_err = abs(drift[-1, 2] - truth[-1, 2])
    assert math.degrees(yaw_err) == pytest.approx(1.5 * path, rel=1e-6)


def test_thin_by_motion() -> None:
    p = np.column_stack([np.arange(0.0, 5.01, 0.25), np.zeros(21), np.zeros(21)])
    assert thin_by_motion(p) == [0, 4, 8, 12, 16, 20]
    turn = np.column_stack([np.zeros(5), np.zeros(5), np.radians([0, 20, 31, 45, 70])])
    assert thin_by_motion(turn) == [0, 2, 4]


def test_fitted_neo_params_raise_only_what_is_too_small(synth_cal) -> None:  # type: ignore[no-untyped-def]
    big = NeoLocalizationParams(odometry_std_xy=0.5)
    got = fitted_neo_params(synth_cal, big, start_score=0.3)
    assert got.odometry_std_xy == 0.5 and got.min_score == 0.2  # 0.2 <= 0.8 * 0.3: kept
    assert got.min_sample_std_xy >= NeoLocalizationParams().min_sample_std_xy


# ---------------------------------------------------------------- real data
def test_latency_on_the_raw_csail_log_agrees_with_the_reference_estimate() -> None:
    d = shared_testdata("mit_csail_2d")
    raw, ref = read_carmen(d / "mit-csail.clf"), read_carmen(d / "csail-corrected.log.gz")
    cal = calibrate_log(raw, indices=range(400))
    by_ref = estimate_odom_time_offset(raw, ref, range(0, 406, 2))
    assert cal.latency_s.value == pytest.approx(by_ref, abs=max(0.04, 3 * cal.latency_s.std))
    assert cal.latency_s.value < -0.05


def test_calibration_recovers_the_degradation_of_a_corrected_log() -> None:
    ref = read_carmen(shared_testdata("radish_corrected_logs", "intel-corrected.log.gz"))
    truth = np.array([r.laser_pose.as_array() for r in ref.lasers[:300]])
    keep = thin_by_motion(truth)
    odo = degrade_odometry(truth[keep], OdomDegradation(), seed=1)
    recs = tuple(
        replace(ref.lasers[k], stamp_s=float(i), odom_pose=SE2(*o), laser_pose=SE2(*o))
        for i, (k, o) in enumerate(zip(keep, odo, strict=True))
    )
    cal = calibrate_log(CarmenLog("intel-degraded", {}, (), recs))
    assert cal.trans_scale.value == pytest.approx(1.03, abs=0.01)
    assert abs(math.degrees(cal.yaw_drift_rad_per_m.value)) == pytest.approx(1.5, abs=0.25)
    assert "latency" in cal.latency_note or math.isnan(cal.latency_s.value)


def test_short_corrected_log_protocol_run() -> None:
    d = shared_testdata()
    res = run_realdata_trial(d, "intel", seed=0, max_scans=160)
    fitted, thesis = res["variants"]["fitted"], res["variants"]["thesis"]
    e = np.asarray(fitted["errors_m"])
    assert res["protocol"] == "corrected_degraded" and e.size >= 30
    assert np.percentile(e, 95) < 0.3
    assert res["fitted"]["search_every_update"] == 1.0 and res["warnings"]
    assert np.percentile(np.asarray(thesis["errors_m"]), 95) > np.percentile(e, 95)


def _synth_records(log: SynthLog, poses: np.ndarray, idx: list[int]) -> list[LaserRecord]:
    """Laser records of the scans ``idx`` of ``log`` at ``poses`` (one second apart)."""
    inc = math.pi / (log.ranges.shape[1] - 1)
    return [
        LaserRecord("FLASER", float(j), log.ranges[k], -math.pi / 2, inc, 81.0, SE2(*p), SE2(*p), 0)
        for j, (k, p) in enumerate(zip(idx, poses, strict=True))
    ]


@pytest.mark.parametrize("every", [True, False])
def test_search_every_update_keeps_track_of_odometry_read_every_metre(every: bool) -> None:
    log = make_log(scale=1.0, latency_s=0.0, duration_s=60.0)
    keep = thin_by_motion(log.truth)  # about 1 m between readings
    truth = log.truth[keep]
    grid = build_reference_map(_synth_records(log, truth, keep))
    odo = degrade_odometry(truth, OdomDegradation(0.05, math.radians(4.0), 0.0, 0.0, 0.0), seed=0)
    recs = _synth_records(log, odo, keep)
    cal = calibrate_log(CarmenLog("synth", {}, (), tuple(recs)))
    params = replace(fitted_neo_params(cal, start_score=0.23), search_every_update=every)
    loc = LOCALIZERS["scan_matcher"](grid, params, np.random.default_rng(0))
    loc.set_initial_pose(SE2(*truth[0]), np.diag([1e-4, 1e-4, 1e-4]))
    errs = []
    for r, t in zip(recs, truth, strict=True):
        loc.update(Observation(r.stamp_s, (r.beams(),)), r.odom_pose)
        p = loc.map_to_odom * r.odom_pose
        errs.append(math.hypot(p.x - t[0], p.y - t[1]))
    p95 = float(np.percentile(errs, 95))
    if every:
        assert p95 < 0.3  # the 1D modes of this plain room leave the along-wall error to odometry
    else:
        assert p95 > 1.0  # the solver's own basin does not reach 5 cm + 4 deg per update


def test_bench_realdata_without_the_data_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code = main(["bench", "realdata", "--data", str(tmp_path), "--json", str(tmp_path / "r.json")])
    assert code != 0
    err = capsys.readouterr().err
    assert "--data" in err and "mit_csail_2d" in err and "radish_corrected_logs" in err
    assert not (tmp_path / "r.trials.jsonl").exists()
