"""The registry of drive backends: :data:`BACKENDS`, name -> :class:`BackendSpec` (no rclpy).

``motor_driver_node`` declares every registered backend's parameters (each under its own prefix:
``servo.*`` / ``fault.*`` for ``sim``, ``dynamixel.*``, ``canopen.*``) and builds the one its ``drive``
parameter names with :attr:`BackendSpec.make`. A backend module defines its ``SPEC`` and is added to
:data:`BACKENDS` here, in one line; ``drive`` refuses any other name with the list of the registered ones.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from sst_msgs_py.param_spec import ParamSpec

from .canopen.spec import CANOPEN_PARAMS, check_canopen
from .canopen.spec import make_backend as make_canopen
from .dynamixel import DYNAMIXEL_PARAMS, check_dynamixel, make_dynamixel
from .interface import DriveBackend
from .sim_backend import SIM_LIVE, SIM_PARAMS, SimBackend, check_sim

CrossCheck = Callable[[Mapping[str, Any]], "str | None"]


@dataclass(frozen=True)
class BackendSpec:
    """One backend.

    Attributes:
        name: the ``drive`` parameter's value that picks it.
        params: its node parameters (under its own prefix), declared by ``motor_driver_node``.
        make: ``make(values, joint_names)`` -> a :class:`~.interface.DriveBackend`, unconfigured; ``values``
            maps every name of ``params`` (and the node's ``torque_on_deactivate``) to its value,
            ``joint_names`` are the axes' names in details (``gamma_1``.., ``theta_1``..). ``values`` also holds the
            node's ``limits.*`` (:data:`~.limits.LIMIT_SPECS`), which the backend enforces per axis.
            Raises ValueError for values that make no backend.
        live: the names of ``params`` (or of ``limits.*``) that may change while configured (passed to the
            backend's ``update(values)``); the others are refused while configured (cleanup first).
        check: a cross-parameter check over ``values`` (the reason, or None), run on every set.
        simulated: True if the backend needs ``DriveAxes.start`` (a model starts there; hardware starts
            where it is).
    """

    name: str
    params: tuple[ParamSpec, ...]
    make: Callable[[Mapping[str, Any], tuple[str, ...]], DriveBackend]
    live: frozenset[str] = frozenset()
    check: CrossCheck | None = None
    simulated: bool = False


BACKENDS: dict[str, BackendSpec] = {
    "sim": BackendSpec("sim", SIM_PARAMS, lambda values, joint_names: SimBackend(values), live=SIM_LIVE,
                       check=check_sim, simulated=True),
    "dynamixel": BackendSpec("dynamixel", DYNAMIXEL_PARAMS, make_dynamixel, check=check_dynamixel),
    "canopen": BackendSpec("canopen", CANOPEN_PARAMS, make_canopen, check=check_canopen),
}
"""Every registered backend by name; ``sim`` is the default."""

DEFAULT_BACKEND = "sim"



__all__ = ["BACKENDS", "DEFAULT_BACKEND", "BackendSpec"]
