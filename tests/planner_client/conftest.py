from tests.app.conftest import c  # noqa: F401  (the app test client)
