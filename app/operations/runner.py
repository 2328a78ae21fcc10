"""Serving an operation from a route: admission, the thread it runs on, the answer.

Every route that does work is one call, ``await runner(name, request)``, so each inherits
the same mechanisms: the admission limit of its kind (503 OVERLOADED), its work off the
event loop (inline only for work known to be tiny, and only when nothing else is in
flight), and its answer serialised on the thread that made it (:class:`Executor`, which
jobs run their operations with too).
"""
from __future__ import annotations

import asyncio
from contextlib import nullcontext
from typing import Any, Callable

from fastapi.responses import Response
from pydantic import BaseModel

from planner_core.errors import PlanningError
from planner_core.search.workspace import WorkspacePool, using

from ..scheduler import Scheduler
from . import OPERATIONS
from .base import Context, Created, Operation, Png


def respond(result: Any) -> Response:
    """A handler's answer as a response (made on the handler's thread)."""
    if isinstance(result, Response):
        return result
    if isinstance(result, Png):
        return Response(bytes(result), media_type="image/png")
    if result is None:
        return Response(status_code=204)
    if isinstance(result, Created):
        return Response(_json(result.model), status_code=result.status,
                        media_type="application/json", headers={"Location": result.location})
    return Response(_json(result), media_type="application/json")


def _json(model: BaseModel) -> bytes:
    return model.__pydantic_serializer__.to_json(model)


class Executor:
    """Runs an operation's handler on the calling thread, for a route or a job: the
    request's budget starts, the search workspaces come from the app's pool, and the
    answer is made (serialised) here."""

    def __init__(self, workspaces: WorkspacePool):
        self.workspaces = workspaces

    def __call__(self, op: Operation, request: Any, ctx: Context) -> Response:
        ctx.time.field = op.budget
        ctx.time.start()
        with using(self.workspaces):
            try:
                return respond(op.handler(request, ctx))
            except PlanningError as e:
                raise ctx.time.terms(e) from None


class Runner:
    """Serves the operation table for one app."""

    def __init__(self, scheduler: Scheduler, context: Callable[..., Context],
                 execute: Executor):
        self.scheduler, self.context, self.execute = scheduler, context, execute

    async def __call__(self, name: str, request: Any, *, wants_png: bool = False,
                       caller: str | None = None) -> Response:
        op = OPERATIONS[name]
        if op.prepare is not None:
            request = await op.prepare(request)
        ctx = self.context(wants_png=wants_png, caller=caller)
        admission = nullcontext() if op.admit is None else self.scheduler.admit(op.admit)
        async with admission:
            return await self._run(op, request, ctx)

    async def _run(self, op: Operation, request: Any, ctx: Context) -> Response:
        def work() -> Response:
            return self.execute(op, request, ctx)

        s = self.scheduler
        if op.runs == "orchestrate":
            return await asyncio.to_thread(work)
        if op.runs == "bulk":
            return await s.bulk.run(work)
        if op.inline is not None and s.idle() and op.inline(request, ctx):
            return work()
        return await s.interactive.run(work)
