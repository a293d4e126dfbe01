"""Localization runs: stacks on a scripted route, scored by probes.

The localization benchmark and the localization tests run here. Each variant
is a :class:`~amrdock.stack.config.StackConfig` built by :func:`variant_config`
from one base configuration; every variant is a whole stack (merger, EKF,
localizer) built by :func:`~amrdock.stack.build.build_stack` and hosted under
its own namespace on the *same* simulated sensors, so variants are compared on
identical data. A scripted follower on ground truth drives the route through
the first stack's ``cmd_vel`` mux (localization is measured apart from
navigation); the initial pose reaches every stack as ``/initialpose``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from amrdock.config.scenario import Scenario
from amrdock.eval.probes import PoseProbe, PoseSamples, TruthTrack
from amrdock.eval.stackrun import StackRun, publish_initial_pose, start_stack_run
from amrdock.geometry.se2 import SE2
from amrdock.localization.params import TUNED_AMCL_ALPHAS, TUNED_AMCL_SENSOR_MODEL, tuned_amcl_params
from amrdock.maps.grid import OccupancyGrid
from amrdock.messages import DiagnosticArray
from amrdock.sim.driver import RouteDriver
from amrdock.sim.simulator import SimOptions
from amrdock.stack.config import LocalizerKind, StackConfig
from amrdock.stack.nodes.localizer import LocalizerInput

__all__ = [
    "VARIANT_CONFIGS",
    "LocalizationResult",
    "VariantSamples",
    "run_localization",
    "variant_config",
]


Tweak = Callable[[StackConfig], StackConfig]  # base configuration -> variant


def _amcl(inp: LocalizerInput, tune: Tweak | None = None) -> Tweak:
    def make(base: StackConfig) -> StackConfig:
        cfg = base.with_localizer(LocalizerKind.AMCL)
        cfg = replace(cfg, localizer=replace(cfg.localizer, input=inp))
        return tune(cfg) if tune is not None else cfg

    return make


def _tuned(cfg: StackConfig) -> StackConfig:
    return replace(cfg, amcl=tuned_amcl_params(cfg.amcl))


def _alphas(cfg: StackConfig) -> StackConfig:
    return replace(cfg, amcl=replace(cfg.amcl, **TUNED_AMCL_ALPHAS))


def _model(cfg: StackConfig) -> StackConfig:
    return replace(cfg, amcl=replace(cfg.amcl, **TUNED_AMCL_SENSOR_MODEL))


def _scan_matcher(weak: bool) -> Tweak:
    def make(base: StackConfig) -> StackConfig:
        cfg = base.with_localizer(LocalizerKind.SCAN_MATCHER)
        cfg = replace(cfg, localizer=replace(cfg.localizer, input=LocalizerInput.CLOUD))
        if weak:
            cfg = replace(
                cfg, neo_localization2_node=replace(cfg.neo_localization2_node, weak_constraints=True)
            )
        return cfg

    return make


# the benchmark's variants: name -> how its configuration differs from the base
VARIANT_CONFIGS: Mapping[str, Tweak] = {
    "A_amcl_scan": _amcl(LocalizerInput.SCAN),
    "B_amcl_cloud": _amcl(LocalizerInput.CLOUD),
    "C_amcl_both": _amcl(LocalizerInput.BOTH),
    "D_scan_matcher": _scan_matcher(weak=False),
    "A_amcl_scan_tuned": _amcl(LocalizerInput.SCAN, _tuned),
    "B_amcl_cloud_tuned": _amcl(LocalizerInput.CLOUD, _tuned),
    "C_amcl_both_tuned": _amcl(LocalizerInput.BOTH, _tuned),
    "A_amcl_scan_alphas": _amcl(LocalizerInput.SCAN, _alphas),
    "A_amcl_scan_model": _amcl(LocalizerInput.SCAN, _model),
    "D_scan_matcher_weak": _scan_matcher(weak=True),
}


def variant_config(variant: str, base: StackConfig) -> StackConfig:
    """The stack configuration of a benchmark variant (see :data:`VARIANT_CONFIGS`)."""
    if variant not in VARIANT_CONFIGS:
        raise KeyError(f"no localization variant {variant!r} (known: {', '.join(VARIANT_CONFIGS)})")
    cfg: StackConfig = VARIANT_CONFIGS[variant](base)
    # the scripted follower drives the route on ground truth, through the mux; the protective
    # fields stay in the graph but disabled (the wall route starts 15 cm from a standing person,
    # where they would rightly hold the robot)
    return replace(cfg, stack=replace(cfg.stack, perception=False), safety=replace(cfg.safety, enabled=False))


@dataclass
class VariantSamples:
    """One variant's measurements: the probe's samples, update wall times, modes, particles."""

    pose: PoseSamples
    update_ms: list[float] = field(default_factory=list)
    modes: dict[str, int] = field(default_factory=dict)
    particles: list[float] = field(default_factory=list)


@dataclass
class LocalizationResult:
    samples: dict[str, VariantSamples]
    path_m: float
    run: StackRun


class _LocalizerDiagnostics:
    """Counts the localizer's constraint modes and particle counts from its ``/diagnostics``."""

    def __init__(self, out: VariantSamples, node_name: str, score_from_ns: int) -> None:
        self.out, self.node_name, self.from_ns = out, node_name, score_from_ns

    def __call__(self, msg: object) -> None:
        assert isinstance(msg, DiagnosticArray)
        if msg.header.stamp.to_ns() < self.from_ns:
            return
        for st in msg.status:
            if st.name != self.node_name:
                continue
            values = {kv.key: kv.value for kv in st.values}
            if "mode" in values:
                self.out.modes[values["mode"]] = self.out.modes.get(values["mode"], 0) + 1
            if "particles" in values:
                self.out.particles.append(float(values["particles"]))


def run_localization(
    scenario: Scenario,
    configs: Mapping[str, StackConfig],
    *,
    start: SE2,
    waypoints: Sequence[tuple[float, float]],
    seed: int,
    grid: OccupancyGrid | None = None,
    rngs: Mapping[str, np.random.Generator] | None = None,
    initial_pose: SE2 | None = None,
    init_std_m: float = 0.1,
    init_std_deg: float = 3.0,
    speed_mps: float = 1.0,
    warmup_s: float = 0.0,
    static_s: float = 20.0,
    score_from_s: float = 0.0,
    max_time_s: float = 120.0,
    prepare: Callable[[StackRun], None] | None = None,
    on_tick: Callable[[LocalizationResult, float], None] | None = None,
) -> LocalizationResult:
    """Run every stack of ``configs`` (name -> config) on one simulated drive.

    The robot starts at ``start`` (map), stands for ``warmup_s``, then drives
    ``waypoints`` at ``speed_mps`` (or, with none, stands ``static_s`` more). Each stack
    gets ``initial_pose`` (default ``start``) with the given standard deviations as
    ``/initialpose``; ``prepare`` may change the stacks before the first step
    (e.g. start a global localization). Probes score at every merge, from
    ``score_from_s`` on.
    """
    run = start_stack_run(
        scenario, configs, seed=seed, options=SimOptions(camera=False, start_pose=start), grid=grid, rngs=rngs
    )
    session = run.session
    bus, sched = session.bus, session.scheduler
    truth = TruthTrack(bus)
    samples: dict[str, VariantSamples] = {}
    probes: dict[str, PoseProbe] = {}
    for name, stack in run.stacks.items():
        publish_initial_pose(
            bus, stack, initial_pose or start, std_xy_m=init_std_m, std_yaw_rad=math.radians(init_std_deg)
        )
        m = stack.config.stack
        period = round(1e9 / m.merger_rate_hz)
        probe = PoseProbe(
            bus,
            stack,
            truth,
            period_ns=period,
            phase_ns=round(m.merger_phase_s * 1e9),
            score_from_s=score_from_s,
            name=f"pose_probe{stack.namespace}",
        )
        sched.add(probe, period_ns=period, offset_ns=probe.phase_ns)
        probes[name] = probe
        samples[name] = VariantSamples(probe.samples)
        bus.subscribe(
            stack.topic("/diagnostics"),
            _LocalizerDiagnostics(samples[name], stack.localizer.spec.name, round(score_from_s * 1e9)),
        )
    result = LocalizationResult(samples, 0.0, run)
    if prepare is not None:
        prepare(run)
    first = next(iter(run.stacks.values()))
    try:
        sched.run_for(warmup_s)
        driver: RouteDriver | None = None
        if waypoints:
            driver = RouteDriver(
                session.sim, bus, list(waypoints), speed_mps=speed_mps, topic=first.topic("/cmd_vel/teleop")
            )
            sched.add(driver, period_ns=driver.period_ns)
            while not driver.done and sched.now_ns * 1e-9 < max_time_s:
                sched.run_for(0.2)
                if on_tick is not None:
                    on_tick(result, sched.now_ns * 1e-9)
            sched.run_for(0.5)
        else:
            t_end = sched.now_ns * 1e-9 + static_s
            while sched.now_ns * 1e-9 < t_end - 1e-9:
                sched.run_for(min(0.2, t_end - sched.now_ns * 1e-9))
                if on_tick is not None:
                    on_tick(result, sched.now_ns * 1e-9)
        trace = np.asarray(truth.path) if truth.path else np.zeros((0, 3))
        result.path_m = (
            float(np.linalg.norm(np.diff(trace[:, :2], axis=0), axis=1).sum()) if len(trace) > 1 else 0.0
        )
        for name, stack in run.stacks.items():
            node = stack.localizer.spec.name
            full = f"{stack.namespace}/{node}" if stack.namespace else node
            samples[name].update_ms = run.host.update_ms(full, stack.pose_topic)
        return result
    finally:
        session.close()
