"""Pure control core: numpy and the standard library only, no clock, no I/O.

Modules: ``geometry`` (angles, rotation matrices), ``quaternion`` (quaternions, for the whole
ground station), ``formation`` (eqs. (1)-(6)), ``kinematic`` (eq. (3)), ``compensator`` (the
dynamic layer's protocol), ``adaptive`` (eqs. (15)-(20)), ``pid`` (the baseline), ``shaping``
(cable-flatness references), ``command_mapping`` (u -> attitude + climb rate / thrust),
``estimator`` (velocity from positions), ``predictor`` (delay compensation: state prediction
through the commands already sent, reference preview), ``latency`` (the delay compensation
derived from the loop's latency), ``scaling`` (a preset converted to each vehicle's limits:
scale-free presets), ``params`` (configuration),
``validation`` (field constraints), ``controller`` (the step), ``types`` (shared types).
"""

from groundstation.core.controller import (
    ControllerState,
    ControlOutput,
    ControlTelemetry,
    FormationController,
    VehicleControllerState,
)
from groundstation.core.formation import (
    FormationReference,
    formation_from_positions,
    formation_reference,
    inverse_jacobian,
    jacobian,
    payload_from_formation,
    positions_from_formation,
)
from groundstation.core.params import (
    AccelerationReference,
    AdaptationTimeBase,
    CompensatorKind,
    ControllerParams,
    DelayCompensation,
    ParameterBounds,
    PayloadGeometry,
    PidGains,
    ReferenceLimits,
    ReferenceShaping,
    ThrustEmulation,
    TiltLimit,
    VehicleModel,
)
from groundstation.core.types import (
    GRAVITY_M_S2,
    AutopilotKind,
    NonFiniteInputError,
    PayloadReference,
    VehicleCommand,
    VehicleState,
)

__all__ = [
    "GRAVITY_M_S2",
    "AccelerationReference",
    "AdaptationTimeBase",
    "AutopilotKind",
    "CompensatorKind",
    "ControlOutput",
    "ControlTelemetry",
    "ControllerParams",
    "ControllerState",
    "DelayCompensation",
    "FormationController",
    "FormationReference",
    "NonFiniteInputError",
    "ParameterBounds",
    "PayloadGeometry",
    "PayloadReference",
    "PidGains",
    "ReferenceLimits",
    "ReferenceShaping",
    "ThrustEmulation",
    "TiltLimit",
    "VehicleCommand",
    "VehicleControllerState",
    "VehicleModel",
    "VehicleState",
    "formation_from_positions",
    "formation_reference",
    "inverse_jacobian",
    "jacobian",
    "payload_from_formation",
    "positions_from_formation",
]
