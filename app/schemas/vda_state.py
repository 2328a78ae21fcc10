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

from pydantic import BeforeValidator, ConfigDict, Field, StrictBool, StrictStr, \
    ValidationInfo, with_config
from typing_extensions import NotRequired, TypedDict

from planner_core.numbers import number


def _number(v, info: ValidationInfo):
    return number(v, info.field_name or "number")


def _integer(v, info: ValidationInfo):
    return number(v, info.field_name or "integer", integer=True)


Number = Annotated[float, BeforeValidator(_number)]
Integer = Annotated[int, BeforeValidator(_integer)]


#: fields the schemas do not name are kept (no ``additionalProperties: false``); messages
#: are typed dicts, validated in pydantic's core without an object per part (faster than
#: models: docs/BENCHMARKS.md)
Open = with_config(ConfigDict(extra="allow", strict=True))


@Open
class NodePosition(TypedDict):
    x: Number
    y: Number
    theta: NotRequired[Number]
    mapId: StrictStr


@Open
class NodeState(TypedDict):
    nodeId: StrictStr
    sequenceId: Integer
    released: StrictBool
    nodeDescription: NotRequired[StrictStr]
    nodePosition: NotRequired[NodePosition]


@Open
class EdgeState(TypedDict):
    edgeId: StrictStr
    sequenceId: Integer
    released: StrictBool
    edgeDescription: NotRequired[StrictStr]


@Open
class AgvPosition(TypedDict):
    x: Number
    y: Number
    theta: Number
    mapId: StrictStr
    positionInitialized: StrictBool
    mapDescription: NotRequired[StrictStr]
    localizationScore: NotRequired[Number]
    deviationRange: NotRequired[Number]


@Open
class Velocity(TypedDict):
    vx: NotRequired[Number]
    vy: NotRequired[Number]
    omega: NotRequired[Number]


@Open
class ActionState(TypedDict):
    actionId: StrictStr
    actionStatus: Literal["WAITING", "INITIALIZING", "RUNNING", "PAUSED", "FINISHED",
                          "FAILED"]
    actionType: NotRequired[StrictStr]
    actionDescription: NotRequired[StrictStr]
    resultDescription: NotRequired[StrictStr]


@Open
class BatteryState(TypedDict):
    batteryCharge: Number
    charging: StrictBool
    batteryVoltage: NotRequired[Number]
    batteryHealth: NotRequired[Integer]
    reach: NotRequired[Integer]


@Open
class Reference(TypedDict):
    referenceKey: StrictStr
    referenceValue: StrictStr


def _report(name: str, prefix: str, levels: type) -> type:
    """An error or an information of a state: the two have the same fields, named by
    ``prefix`` (``errorType``, ``infoType``, ...), with their own ``levels``."""
    return Open(TypedDict(name, {f"{prefix}Type": StrictStr, f"{prefix}Level": levels,
                                 f"{prefix}References": NotRequired[list[Reference]],
                                 f"{prefix}Description": NotRequired[StrictStr]}))


Error = _report("Error", "error", Literal["WARNING", "FATAL"])
Information = _report("Information", "info", Literal["INFO", "DEBUG"])


@Open
class SafetyState(TypedDict):
    eStop: Literal["AUTOACK", "MANUAL", "REMOTE", "NONE"]
    fieldViolation: StrictBool


@Open
class VdaState(TypedDict):
    """A VDA 5050 ``state`` message. A session reads ``serialNumber`` (the robot's id),
    ``orderId``, ``lastNodeSequenceId`` and ``agvPosition``; ``driving`` is checked and
    kept, but changes nothing (a robot on its way to its base is held to it either way)."""
    headerId: Integer
    timestamp: StrictStr
    version: StrictStr
    manufacturer: StrictStr
    serialNumber: Annotated[StrictStr, Field(min_length=1, max_length=64)]
    orderId: StrictStr
    orderUpdateId: Integer
    zoneSetId: NotRequired[StrictStr]
    lastNodeId: StrictStr
    lastNodeSequenceId: Integer
    nodeStates: list[NodeState]
    edgeStates: list[EdgeState]
    agvPosition: NotRequired[AgvPosition]
    velocity: NotRequired[Velocity]
    loads: NotRequired[list[dict]]
    driving: StrictBool
    paused: NotRequired[StrictBool]
    newBaseRequest: NotRequired[StrictBool]
    distanceSinceLastNode: NotRequired[Number]
    operatingMode: Literal["AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"]
    actionStates: list[ActionState]
    batteryState: BatteryState
    errors: list[Error]
    information: NotRequired[list[Information]]
    safetyState: SafetyState
