"""VDA 5050 ``state`` messages (versions 2.0.0 and 2.1.0), as a fleet session's step takes
them for observations: every field the official schemas require, with their types and
enumerations, checked; the optional fields named here are checked when they are given
(an edge's ``trajectory``, a load's fields and 2.1.0's ``maps`` are kept unchecked: a
session reads none of them, and the 2.0.0 schema allows any ``maps``),
and fields the schemas do not name are kept (they allow them). An optional field is left out
or given; ``null`` is not one of its types, in the schemas or here.

Numbers go through the service's one number parser (:func:`planner_core.numbers.number`):
a JSON integer may be written ``3.0`` (as JSON Schema allows), and no number may pass
±1e15 (the service's bound, which the schemas do not set).
"""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, StrictBool, StrictStr, \
    ValidationInfo

from planner_core.numbers import number


def _number(v, info: ValidationInfo):
    return number(v, info.field_name or "number")


def _integer(v, info: ValidationInfo):
    return number(v, info.field_name or "integer", integer=True)


Number = Annotated[float, BeforeValidator(_number)]
Integer = Annotated[int, BeforeValidator(_integer)]


class Open(BaseModel):
    """Fields the schema does not name are kept (no ``additionalProperties: false``)."""
    model_config = ConfigDict(extra="allow", strict=True)


class NodePosition(Open):
    x: Number
    y: Number
    theta: Number = None
    mapId: StrictStr


class NodeState(Open):
    nodeId: StrictStr
    sequenceId: Integer
    released: StrictBool
    nodeDescription: StrictStr = None
    nodePosition: NodePosition = None


class EdgeState(Open):
    edgeId: StrictStr
    sequenceId: Integer
    released: StrictBool
    edgeDescription: StrictStr = None


class AgvPosition(Open):
    x: Number
    y: Number
    theta: Number
    mapId: StrictStr
    positionInitialized: StrictBool
    mapDescription: StrictStr = None
    localizationScore: Number = None
    deviationRange: Number = None


class Velocity(Open):
    vx: Number = None
    vy: Number = None
    omega: Number = None


class ActionState(Open):
    actionId: StrictStr
    actionStatus: Literal["WAITING", "INITIALIZING", "RUNNING", "PAUSED", "FINISHED",
                          "FAILED"]
    actionType: StrictStr = None
    actionDescription: StrictStr = None
    resultDescription: StrictStr = None


class BatteryState(Open):
    batteryCharge: Number
    charging: StrictBool
    batteryVoltage: Number = None
    batteryHealth: Integer = None
    reach: Integer = None


class Reference(Open):
    referenceKey: StrictStr
    referenceValue: StrictStr


class Error(Open):
    errorType: StrictStr
    errorLevel: Literal["WARNING", "FATAL"]
    errorReferences: list[Reference] = None
    errorDescription: StrictStr = None


class Information(Open):
    infoType: StrictStr
    infoLevel: Literal["INFO", "DEBUG"]
    infoReferences: list[Reference] = None
    infoDescription: StrictStr = None


class SafetyState(Open):
    eStop: Literal["AUTOACK", "MANUAL", "REMOTE", "NONE"]
    fieldViolation: StrictBool


class VdaState(Open):
    """A VDA 5050 ``state`` message. A session reads ``serialNumber`` (the robot's id),
    ``orderId``, ``lastNodeSequenceId`` and ``agvPosition``; ``driving`` is checked and
    kept, but changes nothing (a robot on its way to its base is held to it either way)."""
    headerId: Integer
    timestamp: StrictStr
    version: StrictStr
    manufacturer: StrictStr
    serialNumber: StrictStr = Field(..., min_length=1, max_length=64)
    orderId: StrictStr
    orderUpdateId: Integer
    zoneSetId: StrictStr = None
    lastNodeId: StrictStr
    lastNodeSequenceId: Integer
    nodeStates: list[NodeState]
    edgeStates: list[EdgeState]
    agvPosition: AgvPosition = None
    velocity: Velocity = None
    loads: list[Open] = None
    driving: StrictBool
    paused: StrictBool = None
    newBaseRequest: StrictBool = None
    distanceSinceLastNode: Number = None
    operatingMode: Literal["AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"]
    actionStates: list[ActionState]
    batteryState: BatteryState
    errors: list[Error]
    information: list[Information] = None
    safetyState: SafetyState
