"""The recorded runs committed under ``bags/``: their scripts, their generation and their replay.

Each :class:`Scenario` is a short scripted run of the suite on simulated time
(:class:`~sst_bringup.bringup.Bringup` with ``sim_time``, the drive in lock-step,
seeded encoder noise): a list of inputs (targets, tool wrenches) at fixed times
on the simulated time line. :func:`generate` runs one and writes its bag;
:func:`sst_bringup.bag_replay.replay` feeds a bag's recorded inputs through freshly started nodes and
returns what they publish (the regression tests compare it with the bag).

Regeneration is byte-identical run to run:

* every input is put on the simulated time line (``Bringup.call_at``), and the
  simulated clock settles after the inputs due at a tick and after each tick: it
  spins until every message published in the process has been handled by every
  subscription on its topic (:class:`~sst_bringup.delivery.Delivery`), so the
  nodes see the same messages at the same simulated times whatever the DDS
  latencies and the machine's load;
* the recorder logs stamped messages at their header stamp (``use_header_stamp``)
  and unstamped ones (targets, ``target_status``) at their receive time, which
  for an input and what it triggers is the tick before it is due (the loop
  settles every input before it publishes the next /clock);
* the recording is then rewritten canonically (:func:`canonical_copy`): channels
  in a fixed topic order, messages sorted by (log time, topic, sequence), chunks
  closed on log time only (never on wall time), no wall-clock field anywhere
  (metadata times are the simulated log times).

Command line (``scripts/regenerate-bags``)::

    python -m sst_bringup.bag_scenarios [--out bags] [--only NAME ...] [--no-progress] [--domain-id N]
"""

from __future__ import annotations

import argparse
import functools
import math
import random
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sst_msgs_py import topics

from .demo_script import zyz_target

SIM_STEP = 0.01
"""Simulated time step of every scenario, s (the drive publishes joint_states every step: 100 Hz)."""
WRENCH_PERIOD = 0.05
"""s between wrench samples (a 20 Hz force/torque sensor)."""
CHUNK_DURATION = 1.0
"""Longest chunk of a canonical bag, s of log time."""

RECORDED_TOPICS: tuple[topics.TopicSpec, ...] = (
    topics.TARGET_ORIENTATION, topics.COMPENSATED_TARGET, topics.WRENCH, topics.ACTUATOR_COMMANDS,
    topics.TARGET_STATUS, topics.JOINT_STATES, topics.MEASURED_ORIENTATION, topics.TRACKING_ERROR,
    topics.DEFLECTION, topics.DEFLECTED_ORIENTATION,
)
"""What the committed bags hold, in channel order (inputs first, then outputs)."""
INPUT_TOPICS = ("/" + topics.TARGET_ORIENTATION.name, "/" + topics.WRENCH.name)
"""Topics :func:`sst_bringup.bag_replay.replay` feeds back in."""


@dataclass(frozen=True)
class TargetInput:
    """A target (x, y, z, w) published on ``target_orientation`` at ``t`` s after the start."""

    t: float
    quaternion: tuple[float, float, float, float]
    label: str = ""


@dataclass(frozen=True)
class WrenchInput:
    """A wrench (force N, torque N m) in ``frame`` on ``wrench`` at ``t`` s after the start, stamped t."""

    t: float
    torque: tuple[float, float, float]
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame: str = topics.TOOL_FRAME


@dataclass(frozen=True)
class Scenario:
    """One committed run: its name (= bag directory), what it shows, its inputs and bringup settings."""

    name: str
    description: str
    inputs: tuple[TargetInput | WrenchInput, ...]
    duration: float
    compensate: bool = False
    noise_std: float = 2e-6
    seed: int = 1
    overrides: dict[str, dict[str, Any]] = field(default_factory=dict)
    tool_sensor: bool = False  # also run tool_sensor_node and record tool_imu
    recorded: tuple[topics.TopicSpec, ...] | None = None  # what the bag holds (None = RECORDED_TOPICS)
    params_file: str | None = None  # the nodes' params file (None = the bringup's default, isotropic.yaml)

    @property
    def targets(self) -> list[TargetInput]:
        return [i for i in self.inputs if isinstance(i, TargetInput)]


def _target(t: float, theta: float, phi: float, psi: float, label: str | None = None) -> TargetInput:
    tgt = zyz_target(label or f"zyz ({theta:g}, {phi:g}, {psi:g}) deg", theta, phi, psi, True)
    return TargetInput(t, tgt.quaternion, tgt.label)


HOME_PHI = math.degrees(math.acos(1.0 / math.sqrt(3.0)))
"""Tilt φ of the isotropic design's home pose, deg (54.7356...)."""


def _step_targets() -> Scenario:
    poses = [(45.0, HOME_PHI, 0.0), (60.0, 45.0, 10.0), (30.0, 65.0, -15.0), (50.0, 50.0, 25.0)]
    inputs = tuple(_target(0.1 + 0.8 * k, *p) for k, p in enumerate(poses))
    return Scenario("step_targets", "step-target sequence: home, then three tilts held 0.8 s each, no load",
                    inputs, duration=0.1 + 0.8 * len(poses), seed=11)


PSI_SWEEP_DEG = (-100.0, -75.0, -50.0, -25.0, 0.0, 25.0, 50.0, 75.0, 100.0)
"""ψ of the sweep at the home tilt (θ = 45°, φ = 54.7°), deg; the ends are outside the workspace."""


def _psi_sweep() -> Scenario:
    inputs = tuple(_target(0.1 + 0.4 * k, 45.0, HOME_PHI, psi, f"psi = {psi:g} deg")
                   for k, psi in enumerate(PSI_SWEEP_DEG))
    return Scenario("psi_sweep", "psi sweep -100..100 deg at the home tilt, 0.4 s per target; "
                    "the unreachable ones are rejected on target_status", inputs,
                    duration=0.1 + 0.4 * len(PSI_SWEEP_DEG), seed=22)


def _loaded() -> Scenario:
    inputs: list[TargetInput | WrenchInput] = [_target(0.1, 45.0, HOME_PHI, 0.0, "home"),
                                               _target(1.5, 60.0, 45.0, 10.0)]
    t = 0.3
    while t < 2.8 - 1e-9:
        torque = (0.0, 15.0, 25.0) if t < 2.0 else (10.0, -5.0, 20.0)
        inputs.append(WrenchInput(round(t, 6), torque))
        t += WRENCH_PERIOD
    inputs.sort(key=lambda i: i.t)
    return Scenario("loaded_compensated", "tool-frame torque (0, 15, 25) then (10, -5, 20) N m at 20 Hz "
                    "with deflection compensation on; a target change under load", tuple(inputs),
                    duration=3.0, compensate=True, seed=33)


def _calibration() -> Scenario:
    from .calibration_run import calibration_scenario

    return calibration_scenario(Scenario, TargetInput)  # (this module's classes, also when run as __main__)


def _calibration_rrr() -> Scenario:
    from .calibration_run import rrr_calibration_scenario

    return rrr_calibration_scenario(Scenario, TargetInput)


@functools.cache
def scenarios() -> dict[str, Scenario]:
    """The committed runs by name (bag directory under ``bags/``), also as the module attribute ``SCENARIOS``.

    Built on first use (the calibration runs' D-optimal poses take seconds on a loaded host), so that importing
    this module is quick and a Ctrl-C while they are computed ends :func:`main` as cleanly as one mid-run."""
    return {s.name: s for s in (_step_targets(), _psi_sweep(), _loaded(), _calibration(), _calibration_rrr())}


def __getattr__(name: str) -> Any:
    if name == "SCENARIOS":
        return scenarios()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def bringup_kwargs(scenario: Scenario) -> dict[str, Any]:
    """The Bringup settings of a scenario (simulated time, as fast as possible, paused until resumed)."""
    overrides = {"motor_driver_node": {"rate_hz": 1.0 / SIM_STEP, "servo.noise_std": scenario.noise_std,
                                       "servo.seed": scenario.seed}}
    for node, params in scenario.overrides.items():
        overrides.setdefault(node, {}).update(params)
    return {"sim_time": True, "sim_step": SIM_STEP, "real_time_factor": 0.0, "start_paused": True,
            "compensate": scenario.compensate, "without": ("viz_node",), "overrides": overrides,
            "tool_sensor": scenario.tool_sensor,
            **({"params_file": scenario.params_file} if scenario.params_file else {})}


class _Script:
    """The scenario's publishers on one node of the bringup."""

    def __init__(self, bringup: Any) -> None:
        from geometry_msgs.msg import Quaternion, WrenchStamped

        from sst_msgs_py import qos

        self.node = bringup.create_node("sst_bag_script")
        self.target = self.node.create_publisher(Quaternion, topics.TARGET_ORIENTATION.name,
                                                 qos.profile(topics.TARGET_ORIENTATION))
        self.wrench = self.node.create_publisher(WrenchStamped, topics.WRENCH.name, qos.profile(topics.WRENCH))

    def send(self, item: TargetInput | WrenchInput, t_ns: int) -> None:
        from geometry_msgs.msg import Quaternion, WrenchStamped
        from rclpy.time import Time

        if isinstance(item, TargetInput):
            x, y, z, w = item.quaternion
            self.target.publish(Quaternion(x=x, y=y, z=z, w=w))
            return
        msg = WrenchStamped()
        msg.header.stamp = Time(nanoseconds=t_ns).to_msg()
        msg.header.frame_id = item.frame
        (msg.wrench.force.x, msg.wrench.force.y, msg.wrench.force.z) = (float(v) for v in item.force)
        (msg.wrench.torque.x, msg.wrench.torque.y, msg.wrench.torque.z) = (float(v) for v in item.torque)
        self.wrench.publish(msg)


def run_schedule(bringup: Any, schedule: Sequence[tuple[int, Any]], end_ns: int, progress: bool, label: str) -> None:
    """Put ``schedule`` [(t_ns, fn)] on the simulated time line, run to ``end_ns`` (tqdm on stderr), stop the clock.

    The clock settles the inputs due at each tick and each tick itself on the delivery
    counts of every node of the process (:class:`~sst_bringup.delivery.Delivery`).
    """
    from tqdm import tqdm

    bringup.wait_matched(20.0)
    clock = bringup.clock
    for t_ns, fn in schedule:
        bringup.call_at(t_ns * 1e-9, fn)
    bringup.call_at(end_ns * 1e-9, lambda: setattr(clock, "paused", True))
    start_ns = clock.now_ns
    bringup.resume()
    total = (end_ns - start_ns) * 1e-9
    with tqdm(total=round(total, 3), desc=label, unit="sim s", file=sys.stderr, disable=not progress,
              leave=False) as bar:
        wall_end = time.monotonic() + 60.0 + 20.0 * total
        while not clock.held:
            bringup.check()
            if time.monotonic() > wall_end:
                raise RuntimeError(f"{label}: simulated time did not reach its end in time")
            bar.n = round(min(clock.now_ns - start_ns, end_ns - start_ns) * 1e-9, 3)
            bar.refresh()
            time.sleep(0.05)
        bar.n = bar.total
    # held: the last tick has settled, every message of the run has been handled


def generate(scenario: Scenario, out_dir: str | Path, *, progress: bool = True, domain_id: int | None = None) -> Path:
    """Run ``scenario`` and write its canonical bag to ``out_dir`` (must not exist); returns the bag path.

    ``domain_id``: ROS domain of the run (None = ROS_DOMAIN_ID). Use one nothing else
    runs on: any other publisher of the suite's topics on it ends up in the bag.
    """
    from .bringup import Bringup

    out = Path(out_dir)
    if out.exists():
        raise FileExistsError(f"{out} exists; remove it first")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f".{scenario.name}.", dir=out.parent) as tmp:
        raw = Path(tmp) / scenario.name
        recorded = scenario.recorded or RECORDED_TOPICS
        overrides = {"sst_record": {"topics": ",".join(t.name for t in recorded), "use_header_stamp": True,
                                    "chunk_duration": 60.0}}
        kwargs = bringup_kwargs(scenario)
        for node, params in overrides.items():
            kwargs["overrides"].setdefault(node, {}).update(params)
        bringup = Bringup(record=True, bag_dir=raw, domain_id=domain_id, **kwargs)
        bringup.start()
        try:
            bringup.spin_in_thread()
            script = _Script(bringup)
            t0 = bringup.clock.now_ns
            schedule = []
            for item in scenario.inputs:
                t_ns = t0 + int(round(item.t * 1e9))
                schedule.append((t_ns, lambda item=item, t_ns=t_ns: script.send(item, t_ns)))
            run_schedule(bringup, schedule, t0 + int(round(scenario.duration * 1e9)), progress, scenario.name)
        finally:
            bringup.stop()
        custom = {"scenario": scenario.name, "description": scenario.description, "sim_step": repr(SIM_STEP),
                  "generated_by": "scripts/regenerate-bags (sst_bringup.bag_scenarios)"}
        canonical_copy(raw, out, custom_data=custom)
    return out


def _rank(name: str) -> int:
    order = ["/" + t.name for t in RECORDED_TOPICS]
    return order.index(name) if name in order else len(order)


def canonical_copy(src: str | Path, dst: str | Path, *, custom_data: dict[str, str] | None = None) -> Path:
    """Rewrite the bag ``src`` into ``dst`` in a canonical form that depends only on its messages.

    Channels are registered in :data:`RECORDED_TOPICS` order (then by name), with the
    offered QoS of ``src``; messages sorted by (log time, channel, original sequence);
    chunks closed every :data:`CHUNK_DURATION` s of log time; publish time = log time.
    """
    from mcap.reader import make_reader
    from sst_msgs_py.bag.metadata import read_metadata
    from sst_msgs_py.bag.writer import BagWriter

    src = Path(src)
    meta = read_metadata(src)
    recs = sorted(meta.topics, key=lambda t: (_rank(t.name), t.name))
    msgs = []
    for rel in meta.relative_file_paths:
        with open(src / rel, "rb") as f:
            for _s, channel, m in make_reader(f).iter_messages(log_time_order=False):
                msgs.append((m.log_time, _rank(channel.topic), channel.topic, m.sequence, bytes(m.data)))
    msgs.sort(key=lambda r: r[:4])
    with BagWriter(dst, compression="zstd", chunk_duration=CHUNK_DURATION, custom_data=custom_data) as writer:
        channels = {t.name: writer.add_topic(t.name, t.type, offered_qos_profiles=t.offered_qos_profiles,
                                             type_hash=t.type_description_hash or None) for t in recs}
        for log_time, _r, topic, _seq, data in msgs:
            writer.write(channels[topic], data, log_time, log_time)
    return Path(dst)


# ------------------------------------------------------------------------------------------ command line

def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="regenerate-bags", description="Regenerate the committed bags (bags/) "
                                "on simulated time; deterministic, so a model change shows as a diff.")
    p.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "bags",
                   help="directory holding the bag directories (default: the repository's bags/)")
    p.add_argument("--only", nargs="+", choices=sorted(scenarios()), help="regenerate only these")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.add_argument("--domain-id", type=int, default=None,
                   help="ROS domain of the runs (default: a random one in 150..199, so that nothing else "
                        "running on this host ends up in the bags)")
    return p


def main(args: Sequence[str] | None = None) -> int:
    """Regenerate the bags: 0 on success, 130 on Ctrl-C (the bags already written are kept, none half-written)."""
    import rclpy.logging

    # the recorder's per-topic "recording ..." lines would bury the progress bars; warnings still show
    rclpy.logging.set_logger_level("sst_record", rclpy.logging.LoggingSeverity.WARN)
    try:
        ns = build_parser().parse_args(args)  # (its --only choices build the scenarios)
        names = ns.only or list(scenarios())
        domain = ns.domain_id if ns.domain_id is not None else random.SystemRandom().randrange(150, 200)
        ns.out.mkdir(parents=True, exist_ok=True)
        for name in names:
            target = ns.out / name
            with tempfile.TemporaryDirectory(prefix=f".{name}.new.", dir=ns.out) as tmp:
                bag = generate(scenarios()[name], Path(tmp) / name, progress=not ns.no_progress, domain_id=domain)
                if target.exists():
                    shutil.rmtree(target)
                bag.rename(target)
            size = sum(f.stat().st_size for f in target.iterdir())
            print(f"{target}: {size / 1024:.1f} KiB", flush=True)
    except KeyboardInterrupt:
        print("regenerate-bags: interrupted; bags not yet regenerated are unchanged", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
