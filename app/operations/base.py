"""What an operation is and what it runs with.

An :class:`Operation` is one kind of work of the API (its OpenAPI operation id): a
synchronous ``handler(request, ctx) -> answer`` and how it is served, where its work runs
and whether it is admitted against the planner slots. The routes serve operations through
:class:`app.operations.runner.Runner`, and jobs run the same handlers later
(:mod:`app.jobs`), so both have one code path.

An answer is a pydantic model (sent as JSON, serialised on the thread that made it),
:class:`Png` bytes, :class:`Created` (a model with a ``Location``), or None (204).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Awaitable, Callable, Literal, Protocol

from pydantic import BaseModel

from planner_core.algorithms import Algorithm

from ..budgets import AnswerBudget, TimeBudget
from ..fleet_sessions import Fleets
from ..metrics import ServiceMetrics
from ..settings import Settings
from ..sources import MapResolver
from ..store import MapStore
from ..warmup import Warmup

#: runs a function over items, in parallel, in item order: ``map_rows(fn, items)``
RowMapper = Callable[[Callable[[Any], Any], list], list]


class Png(bytes):
    """An answer that is a PNG picture."""


@dataclass
class Created:
    """An answer that made a resource: ``model`` at ``location`` (201, or 202 for a
    job)."""
    model: BaseModel
    location: str
    status: int = 201


class JobView(Protocol):
    """A job as the job operations read it (:class:`app.jobs.Job`)."""
    id: str

    def info(self) -> dict[str, object]: ...

    def info_json(self) -> bytes: ...


class JobQueue(Protocol):
    """The job store as the job operations use it (:class:`app.jobs.JobStore`, which runs
    jobs through the runner's :class:`~app.operations.runner.Executor` and so imports this
    module: a protocol keeps the arrow one way)."""
    def submit(self, kind: str, request: dict, owner: str | None = None) -> JobView: ...

    def get(self, job_id: str, caller: str | None = None) -> JobView: ...

    def cancel(self, job_id: str, caller: str | None = None) -> JobView: ...


@dataclass(frozen=True)
class Resources:
    """What an app's handlers share, made once when its lifespan starts
    (:class:`app.services.Services`)."""
    settings: Settings
    store: MapStore
    maps: MapResolver
    metrics: ServiceMetrics
    warmup: Warmup
    fleets: Fleets
    jobs: JobQueue


@dataclass
class Context:
    """What a handler works with: the app's resources, and per call its time budget, how
    its rows run, who asked and whether it wants the overlay picture itself."""
    app: Resources
    time: TimeBudget
    #: fans a request's rows (batch queries, matrix rows) out to the bulk threads; a job's
    #: mapper also counts them and stops once the job is cancelled
    map_rows: RowMapper
    #: who asked (a digest of the API key it came with; None without keys)
    caller: str | None = None
    #: the client asked for the overlay picture itself (``Accept: image/png``)
    wants_png: bool = False

    def require(self, *groups: str) -> None:
        """The kernel groups compiled (:meth:`Warmup.require`), off the request's budget."""
        self.time.exclude(self.app.warmup.require(*groups))

    def require_algorithm(self, algorithm: Algorithm) -> None:
        self.time.exclude(self.app.warmup.require_algorithm(algorithm))

    def answer_budget(self, hint: str | None = None) -> AnswerBudget:
        """The answer's points budget; ``hint``: what to do when it is spent (default:
        ask for compressed paths)."""
        return AnswerBudget(self.app.settings.max_answer_points, hint)


@dataclass(frozen=True)
class Operation:
    """One kind of work.

    ``admit``: the planner slots it takes ("interactive", "bulk", or None: bookkeeping
    that never plans); ``runs``: where the handler runs ("interactive" or "bulk" threads,
    or "orchestrate": a thread of its own, for handlers that fan rows out with
    ``ctx.map_rows`` and wait for them); ``inline``: when it may run on the event loop
    instead (work known to take well under a millisecond or two); ``prepare``: async work
    before the handler (reading an upload); ``request``: the model of its request, for
    the operations a job may run (a job's request is validated with it); ``budget``: the
    request field its time budget is named by.
    """
    name: str
    handler: Callable[[Any, Context], Any]
    admit: Literal["interactive", "bulk"] | None = "interactive"
    runs: Literal["interactive", "bulk", "orchestrate"] = "interactive"
    inline: Callable[[Any, Context], bool] | None = None
    prepare: Callable[[Any], Awaitable[Any]] | None = None
    request: type[BaseModel] | None = None
    #: the request field that sets its time budget (:class:`~app.budgets.TimeBudget`)
    budget: str = "timeout_ms"

    @property
    def rows(self) -> bool:
        """Its work is counted in rows (``ctx.map_rows``), not as one task."""
        return self.runs == "orchestrate"
