"""openapi-core adapters for httpx requests and responses (the test client's and a real
server's): validate real answers against the service's own /openapi.json."""
from __future__ import annotations

from urllib.parse import parse_qs, urlparse

import httpx
from openapi_core import OpenAPI
from openapi_core.datatypes import RequestParameters
from werkzeug.datastructures import Headers, ImmutableMultiDict


class HttpxRequest:
    def __init__(self, request: httpx.Request):
        self.request = request
        self._url = urlparse(str(request.url))
        self.parameters = RequestParameters(
            query=ImmutableMultiDict(parse_qs(self._url.query)),
            header=Headers(dict(request.headers)), cookie=ImmutableMultiDict({}))

    @property
    def host_url(self) -> str:
        return f"{self._url.scheme}://{self._url.netloc}"

    @property
    def path(self) -> str:
        return self._url.path

    @property
    def method(self) -> str:
        return self.request.method.lower()

    @property
    def body(self) -> bytes | None:
        return self.request.content or None

    @property
    def content_type(self) -> str:
        return self.request.headers.get("content-type", "").lower()


class HttpxResponse:
    def __init__(self, response: httpx.Response):
        self.response = response

    @property
    def status_code(self) -> int:
        return self.response.status_code

    @property
    def content_type(self) -> str:
        return self.response.headers.get("content-type", "").lower()

    @property
    def headers(self) -> Headers:
        return Headers(dict(self.response.headers))

    @property
    def data(self) -> bytes:
        return self.response.content


def validator(spec: dict) -> OpenAPI:
    return OpenAPI.from_dict(spec)


def validate(api: OpenAPI, response: httpx.Response) -> None:
    """Raise when ``response`` (with its request) does not match the document."""
    api.validate_response(HttpxRequest(response.request), HttpxResponse(response))
