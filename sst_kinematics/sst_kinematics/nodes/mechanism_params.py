"""The ``mechanism`` node parameter and the ``rrr.*`` design group, validated whole.

``mechanism`` (string, ``sst`` or ``rrr``, read-only: fixed at start) selects which
manipulator a kinematics node models. The SST is described by the ``design.*``
group (:mod:`.design_params`); the 3-RRR spherical parallel manipulator by

* ``rrr.alpha1``, ``rrr.alpha2``: proximal / distal link angles in rad, in (0, pi);
* ``rrr.beta1``, ``rrr.beta2``: base / platform cone half-angles in rad, [0, pi/2] / (0, pi/2];
* ``rrr.mode``: the working mode, one sign per leg, e.g. ``"+++"`` (see
  :mod:`sst_kinematics.rrr_kinematics`).

Defaults are the Agile Eye (:meth:`RRRDesign.agile_eye`, mode ``+++``). A set that
would not make a valid :class:`RRRDesign` (Eqs. 1-2 of Liu, Jin, Gao, "Optimum design
of 3-DOF spherical parallel manipulators with respect to the conditioning and
stiffness indices") or mode is refused with the reason and the old values kept.
The ``rrr.*`` parameters are declared whatever ``mechanism`` is, so one params file
can carry both designs.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import Any

from rclpy.node import Node
from sst_msgs_py.node import ParameterSet, ParamSpec

from ..mechanism import RRRMechanism
from ..rrr_design import RRRDesign
from ..rrr_kinematics import as_mode

MECHANISMS = ("sst", "rrr")

MECHANISM_SPEC = ParamSpec("mechanism", "sst", "which manipulator the node models: sst (the 3-RRP spherical star"
                           " triangle, design.*) or rrr (the 3-RRR spherical parallel manipulator, rrr.*); read at"
                           " start", choices=MECHANISMS, read_only=True)

_AGILE = RRRDesign.agile_eye()

RRR_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec("rrr.alpha1", _AGILE.alpha1, "3-RRR proximal link angle alpha1 = angle(u_i, w_i) in rad",
              lo=0.0, hi=math.pi, lo_open=True, hi_open=True),
    ParamSpec("rrr.alpha2", _AGILE.alpha2, "3-RRR distal link angle alpha2 = angle(w_i, v_i) in rad",
              lo=0.0, hi=math.pi, lo_open=True, hi_open=True),
    ParamSpec("rrr.beta1", _AGILE.beta1, "3-RRR base cone half-angle beta1 = angle(z, u_i) in rad",
              lo=0.0, hi=math.pi / 2),
    ParamSpec("rrr.beta2", _AGILE.beta2, "3-RRR platform cone half-angle beta2 in rad",
              lo=0.0, hi=math.pi / 2, lo_open=True),
    ParamSpec("rrr.mode", "+++", "3-RRR working mode: one sign per leg ('+' puts w_i on the +(u_i x v_i) side"
              " of the leg plane), e.g. '+++' or '+-+'"),
)
"""Parameter specs of the 3-RRR design; defaults are the Agile Eye in mode +++."""


def rrr_from_values(values: Mapping[str, Any]) -> RRRMechanism:
    """RRRMechanism from ``rrr.*`` values (name -> value). Raises ValueError with the reason."""
    design = RRRDesign(*(float(values[f"rrr.{k}"]) for k in ("alpha1", "alpha2", "beta1", "beta2")))
    return RRRMechanism(design, as_mode(str(values["rrr.mode"])))


def _check(values: Mapping[str, Any]) -> str | None:
    try:
        rrr_from_values(values)
    except ValueError as exc:
        return f"invalid rrr design: {exc}"
    return None


class MechanismParameters:
    """Declares ``mechanism`` and ``rrr.*`` on ``node``.

    ``.name`` is ``"sst"`` or ``"rrr"`` (fixed); ``.rrr`` the current :class:`RRRMechanism`
    (kept up to date even when ``.name`` is ``sst``). ``on_change(rrr)`` runs after an
    accepted change of ``rrr.*``.
    """

    def __init__(self, node: Node, on_change: Callable[[RRRMechanism], None] | None = None) -> None:
        self._callback = on_change
        self._name_params = ParameterSet(node, (MECHANISM_SPEC,))
        self.name: str = self._name_params["mechanism"]
        self.params = ParameterSet(node, RRR_SPECS, checks=[_check], on_change=self._changed)
        self.rrr = rrr_from_values(self.params.values)

    @property
    def is_rrr(self) -> bool:
        """True when the node models the 3-RRR."""
        return self.name == "rrr"

    def _changed(self, names: set[str]) -> None:
        self.rrr = rrr_from_values(self.params.values)
        if self._callback is not None:
            self._callback(self.rrr)


class UnsupportedMechanismError(ValueError):
    """A node that models only the SST was started with ``mechanism`` other than ``sst``."""


def require_sst(node: Node, why: str) -> None:
    """Declare ``mechanism`` on an SST-only node; with ``rrr`` log an error and raise.

    Raises:
        UnsupportedMechanismError: (a ValueError, so ``run_node`` exits with status 2 and a
            one-line message) when ``mechanism`` is not ``sst``.
    """
    name = ParameterSet(node, (MECHANISM_SPEC,))["mechanism"]
    if name != "sst":
        message = (f"{node.get_name()} supports only mechanism 'sst', got mechanism {name!r}: {why}; "
                   "run the 3-RRR without it (sst_bringup --mechanism rrr leaves it out)")
        node.get_logger().error(message)
        raise UnsupportedMechanismError(message)
