"""``planner serve``: uvicorn with the settings' host, port and workers."""
from __future__ import annotations

import uvicorn

from .settings import Settings


def serve(host: str | None = None, port: int | None = None, workers: int | None = None) -> int:
    s = Settings()
    uvicorn.run("app.main:create_app", factory=True, host=host or s.host, port=port or s.port,
                workers=workers or s.workers, proxy_headers=True, timeout_graceful_shutdown=30,
                log_level="info")
    return 0
