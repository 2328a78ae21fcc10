"""The FastAPI service around planner_core (``create_app`` in :mod:`app.main`)."""
