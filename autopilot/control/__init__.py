"""Controllers and the wind estimator: pure algorithms, time passed in, no I/O.

- :mod:`.base`: the :class:`Controller` protocol, :class:`NominalModel` (params NOM_*), input checks.
- :mod:`.feedback_linearization`: the paper's feedback-linearized controller (III, eqs. 9-15), ``"fl"``.
- :mod:`.adaptive`: the paper's adaptive inverse-dynamics controller (IV, eqs. 17-22), ``"adaptive"``.
- :mod:`.geometric`: Lee, Leok & McClamroch's SE(3) tracking controller (2010), ``"geometric"``.
- :mod:`.wind_estimator`: the paper's wind estimator (V, eqs. 23-30), ``"paper"``, and a drag-model
  disturbance observer, ``"drag"``; both give a :class:`WindEstimate` whose force the controllers cancel
  through ``set_disturbance_force_ned``.

Selecting by name: ``make_controller(name, params, airframe)``, ``make_wind_estimator(name, params,
airframe)``. The controllers take their nominal model from the parameters (NOM_*), never from the
airframe, so experiments can give them a wrong model; the airframe only gives geometry to the mixer
and the estimators' aerodynamic constants.

``PARAMS`` here is every parameter of this package (the mixer's are ``autopilot.control.mixer.PARAMS``).
May import: the standard library, numpy/scipy (construction time only), autopilot.{frames, types,
params, vehicle}.
"""

from __future__ import annotations

from autopilot.control import adaptive, base, feedback_linearization, geometric, wind_estimator
from autopilot.control.adaptive import AdaptiveController
from autopilot.control.base import Controller, ControllerError, NominalModel
from autopilot.control.feedback_linearization import FeedbackLinearizationController
from autopilot.control.geometric import GeometricController
from autopilot.control.wind_estimator import (
    WIND_ESTIMATOR_NAMES,
    DragWindEstimator,
    PaperWindEstimator,
    WindEstimate,
    WindEstimator,
    make_wind_estimator,
)
from autopilot.model.params import ParamSpec, ParamStore
from autopilot.model.vehicle import Airframe

CONTROLLER_NAMES: tuple[str, ...] = ("fl", "adaptive", "geometric")

PARAMS: tuple[ParamSpec, ...] = (base.PARAMS + feedback_linearization.PARAMS + adaptive.PARAMS
                                 + geometric.PARAMS + wind_estimator.PARAMS)


def make_controller(name: str, params: ParamStore, airframe: Airframe) -> Controller:
    """A controller by name (one of :data:`CONTROLLER_NAMES`). Unknown name -> ValueError listing the names.

    ``airframe`` is accepted for symmetry and future geometry needs; the model comes from ``params``.
    """
    if name == "fl":
        return FeedbackLinearizationController(params)
    if name == "adaptive":
        return AdaptiveController(params)
    if name == "geometric":
        return GeometricController(params)
    raise ValueError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLER_NAMES)}")


__all__ = [
    "CONTROLLER_NAMES", "PARAMS", "WIND_ESTIMATOR_NAMES", "AdaptiveController", "Controller", "ControllerError",
    "DragWindEstimator", "FeedbackLinearizationController", "GeometricController", "NominalModel",
    "PaperWindEstimator", "WindEstimate", "WindEstimator", "make_controller", "make_wind_estimator",
]
