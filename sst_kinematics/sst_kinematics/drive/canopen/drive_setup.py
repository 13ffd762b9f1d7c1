"""The ``canopen`` backend's configuration and CiA 402 state machine, by SDO (see :mod:`.backend`).

A mixin of :class:`~.backend.CanopenBackend`: **configure** connects, checks and sets up every drive (device
type, NMT, heartbeat, cycle period, mode, limits, PDO mappings, the first heartbeats); :meth:`_enable` drives
one axis through the state machine to Operation enabled; :meth:`_sdo` turns the library's SDO errors into
:class:`~sst_kinematics.drive.interface.DriveFault` reasons.
"""

from __future__ import annotations

import logging
import math
import time

import can
import canopen
from canopen.sdo import SdoAbortedError, SdoCommunicationError

from ..axes import DriveAxes
from ..interface import DriveFault
from . import cia402
from .axis import Axis
from .cia402 import State
from .config import MODES
from .eds import load_od

SEND_ERRORS = (can.CanError, OSError, RuntimeError, ValueError)
"""What python-can / canopen raise when the bus fails to send: ``bus_lost``."""


class DriveSetup:
    """Configure and enable the drives of :class:`~.backend.CanopenBackend` (which owns the state this uses)."""

    # ------------------------------------------------------------------ configure
    def configure(self, axes: DriveAxes) -> None:
        """Connect, verify and set up every drive (see the :mod:`.backend` docstring). Raises DriveFault."""
        self.cleanup()
        self.axes = axes
        cfg = self.config
        ods = [load_od(cfg.eds, node_id) for node_id in cfg.node_ids]
        self._connect()
        try:
            for i, od in enumerate(ods):
                self._setup(i, od)
            self._await_heartbeats()
            for ax in self._axes:
                ax.node.nmt.state = "OPERATIONAL"
        except BaseException:
            self.cleanup()
            raise

    def _connect(self) -> None:
        cfg = self.config
        kwargs: dict[str, object] = {"interface": cfg.interface, "channel": cfg.channel}
        if cfg.interface == "socketcand":
            # TCP_NODELAY: without it Nagle holds a cycle's SYNC behind its RPDOs until the server's delayed ACK
            kwargs.update(host=cfg.host, port=cfg.port, tcp_tune=True)
            # python-can warns "Got incomplete message" whenever a TCP read ends inside a frame's text, which
            # is normal on a stream (it waits for the rest); keep its real errors
            logging.getLogger("can.interfaces.socketcand.socketcand").setLevel(logging.ERROR)
        elif cfg.interface == "virtual":
            kwargs["receive_own_messages"] = False
        else:
            kwargs["bitrate"] = cfg.bitrate
        network = canopen.Network()
        try:
            network.connect(**kwargs)
        except Exception as exc:  # python-can raises CanError, OSError, ValueError, ImportError, TimeoutError
            raise DriveFault("bus_unavailable", f"cannot open CAN interface {cfg.interface!r} channel"
                             f" {cfg.channel!r}: {type(exc).__name__}: {' '.join(str(exc).split())}") from None
        network.notifier.add_listener(self._watch)
        self.network = network

    def _fault(self, i: int, reason: str, text: str) -> DriveFault:
        return DriveFault(reason, f"{self.names[i]} (node {self.config.node_ids[i]}): {text}", axis=i)

    def _sdo(self, i: int, action: str, call: object) -> object:
        """Run one SDO ``call``; an abort is ``sdo_abort``, no answer ``no_response``."""
        try:
            return call()  # type: ignore[operator]
        except SdoAbortedError as exc:
            raise self._fault(i, "sdo_abort", f"{action}: SDO abort 0x{exc.code:08X} {exc}") from None
        except SdoCommunicationError as exc:
            raise self._fault(i, "no_response", f"{action}: no SDO answer ({exc})") from None
        except SEND_ERRORS as exc:
            raise DriveFault("bus_lost", f"{action}: the bus failed: {type(exc).__name__}: {exc}") from None

    def _setup(self, i: int, od: canopen.ObjectDictionary) -> None:
        cfg, units = self.config, self.config.units[i]
        assert self.network is not None and self.axes is not None
        node = canopen.RemoteNode(cfg.node_ids[i], od)
        node.sdo.RESPONSE_TIMEOUT = cfg.sdo_timeout
        node.sdo.MAX_RETRIES = 1  # canopen counts tries: 1 = no retry (0 retries forever)
        self.network.add_node(node)
        ax = Axis(node)
        self._axes.append(ax)
        node.nmt.add_heartbeat_callback(ax.on_heartbeat)
        node.emcy.add_callback(ax.on_emcy)
        device_type = self._sdo(i, "reading device type 0x1000", lambda: node.sdo[0x1000].raw)
        if int(device_type) & 0xFFFF != 402:  # type: ignore[call-overload]
            raise self._fault(i, "not_a_402_drive", f"device type 0x1000 = 0x{device_type:08X}: profile"
                              f" {int(device_type) & 0xFFFF}, not CiA 402")  # type: ignore[call-overload]
        node.nmt.state = "PRE-OPERATIONAL"
        mode = MODES[cfg.mode]
        supported = int(self._sdo(i, "reading supported drive modes 0x6502", lambda: node.sdo[0x6502].raw))  # type: ignore[call-overload]
        bit = {1: 0, 8: 7}[mode]
        if not supported >> bit & 1:
            raise self._fault(i, "mode_refused", f"mode {cfg.mode} ({mode}) not in supported drive modes 0x6502 ="
                              f" 0x{supported:08X}")
        sdo = node.sdo
        self._sdo(i, "writing producer heartbeat 0x1017",
                  lambda: setattr(sdo[0x1017], "raw", max(1, round(cfg.heartbeat_period * 1000))))
        if 0x1006 in od:
            self._sdo(i, "writing cycle period 0x1006",
                      lambda: setattr(sdo[0x1006], "raw", round(cfg.sync_period * 1e6)))
        try:
            sdo[0x6060].raw = mode
        except SdoAbortedError as exc:
            raise self._fault(i, "mode_refused", f"mode {cfg.mode} ({mode}) refused: SDO abort 0x{exc.code:08X}"
                              f" {exc}") from None
        except SdoCommunicationError as exc:
            raise self._fault(i, "no_response", f"writing modes of operation 0x6060: no SDO answer ({exc})") from None
        # the limits.* the planner uses too, in counts, rounded down: the drive's profile never exceeds them
        speed = max(1, math.floor(cfg.max_velocity[i] * abs(units.counts_per_rad) + 1e-9))
        accel = max(1, math.floor(cfg.max_acceleration[i] * abs(units.counts_per_rad) + 1e-9))
        for index, value, what in ((0x607F, speed, "velocity limit"), (0x6081, speed, "velocity limit"),
                                   (0x6083, accel, "profile acceleration"), (0x6084, accel, "profile deceleration")):
            if index in od:
                self._sdo(i, f"writing {what} 0x{index:04X}", lambda index=index, value=value: setattr(
                    sdo[index], "raw", value))
        if 0x607D in od and not bool(self.axes.continuous[i]):
            ends = sorted((units.to_counts(float(self.axes.lower[i])), units.to_counts(float(self.axes.upper[i]))))
            self._sdo(i, "writing software position limits 0x607D", lambda: (
                setattr(sdo[0x607D][1], "raw", ends[0]), setattr(sdo[0x607D][2], "raw", ends[1])))
        if 0x6076 in od:
            ax.rated_torque = float(self._sdo(i, "reading motor rated torque 0x6076", lambda: sdo[0x6076].raw))  # type: ignore[arg-type]
        self._sdo(i, "mapping the PDOs", lambda: self._map_pdos(node, cfg.velocity_every))
        node.tpdo[1].add_callback(ax.on_tpdo)
        ax.bind()

    @staticmethod
    def _map_pdos(node: canopen.RemoteNode, velocity_every: int) -> None:
        node.rpdo.read()
        node.tpdo.read()
        rx = node.rpdo[1]
        rx.clear()
        rx.add_variable(0x6040)
        rx.add_variable(0x607A)
        rx.trans_type, rx.enabled = 1, True
        for n in range(2, len(node.rpdo) + 1):
            node.rpdo[n].enabled = False
        layout = {1: (0x6041, 0x6064, 0x603F), 2: (0x606C, 0x6077, 0x6061)}
        for n, objects in layout.items():
            tx = node.tpdo[n]
            tx.clear()
            for index in objects:
                if index in node.object_dictionary:
                    tx.add_variable(index)
            tx.trans_type, tx.enabled = (1 if n == 1 else velocity_every), True
        for n in range(3, len(node.tpdo) + 1):
            node.tpdo[n].enabled = False
        node.rpdo.save()
        node.tpdo.save()

    def _await_heartbeats(self) -> None:
        deadline = time.monotonic() + self.config.heartbeat_timeout
        while time.monotonic() < deadline and any(ax.heartbeat_at is None for ax in self._axes):
            time.sleep(0.002)
        for i, ax in enumerate(self._axes):
            if ax.heartbeat_at is None:
                raise self._fault(i, "heartbeat_lost", f"no heartbeat within {self.config.heartbeat_timeout:g} s"
                                  f" of setting 0x1017 to {self.config.heartbeat_period * 1000:g} ms")

    # ------------------------------------------------------------------ state machine
    def _statusword(self, i: int) -> int:
        return int(self._sdo(i, "reading statusword 0x6041", lambda: self._axes[i].node.sdo[0x6041].raw))  # type: ignore[call-overload]

    def _controlword(self, i: int, word: int) -> None:
        self._axes[i].controlword = word
        self._sdo(i, "writing controlword 0x6040", lambda: setattr(self._axes[i].node.sdo[0x6040], "raw", word))

    def _enable(self, i: int) -> None:
        """Drive axis ``i`` to Operation enabled, one transition at a time, each within transition_timeout."""
        previous = 0
        for _ in range(8):
            state = cia402.state_of(self._statusword(i))
            if state is State.OPERATION_ENABLED:
                return
            if state is State.FAULT:
                previous = self._axes[i].controlword
            word = cia402.command_toward(state, previous)
            self._controlword(i, word)
            deadline = time.monotonic() + self.config.transition_timeout
            while cia402.state_of(self._statusword(i)) is state and word != 0:
                if time.monotonic() > deadline:
                    raise self._fault(i, "timeout", f"no CiA 402 transition from {state.value if state else '?'} on"
                                      f" controlword 0x{word:04X} within {self.config.transition_timeout:g} s")
                time.sleep(0.002)
            previous = word
        raise self._fault(i, "timeout", "did not reach operation_enabled")
