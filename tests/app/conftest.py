"""Fixtures of the API tests: an app over a temporary data directory."""
import pytest

from tests.helpers.api import client


@pytest.fixture
def c(tmp_path):
    with client(tmp_path) as cl:
        yield cl
