"""What stands in front of every route of ``gafd-cad serve``: the ``--token`` check and the upload
size limit, as one ASGI middleware.

The token is accepted as ``Authorization: Bearer T``, as the ``gafd_token`` cookie, or once as
``?token=T`` in a page's address (which sets the cookie, so the page's own requests carry it);
it is compared in constant time.  The body of a request is counted as it arrives: one larger
than the limit is refused with 413 before it is stored anywhere.
"""

from __future__ import annotations

import json
import secrets
from http.cookies import SimpleCookie
from urllib.parse import parse_qs

COOKIE = "gafd_token"


class TooLarge(Exception):
    """Raised from the counted body: the upload route answers 413 (the others read no body)."""


def too_large(limit_mb: float) -> str:
    return (f"the upload is larger than this server's limit of {limit_mb:g} MB (gafd-cad serve --max-upload-mb); "
            f"simplify the part or run gafd-cad on it directly")


def _reply(status: int, message: str, extra_headers=()):
    body = json.dumps({"error": message}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode()), *extra_headers]
    return [{"type": "http.response.start", "status": status, "headers": headers},
            {"type": "http.response.body", "body": body}]


class Guard:
    def __init__(self, app, token: str | None, limit_mb: float, allowance_bytes: int = 2_000_000):
        self.app = app
        self.token = token
        self.limit_mb = limit_mb
        self.max_body = int(limit_mb * 1e6) + allowance_bytes  #: the part, plus a gripper file and the fields

    def _authorised(self, scope) -> tuple[bool, bool]:
        """(allowed, came in the query string)."""
        if not self.token:
            return True, False
        headers = {k.decode("latin-1").lower(): v.decode("latin-1") for k, v in scope.get("headers", [])}
        candidates = []
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            candidates.append(auth[7:].strip())
        if "cookie" in headers:
            c = SimpleCookie()
            try:
                c.load(headers["cookie"])
            except Exception:  # noqa: BLE001 - a malformed cookie header is no token
                pass
            if COOKIE in c:
                candidates.append(c[COOKIE].value)
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        from_query = query.get("token", [])
        candidates += from_query
        ok = any(secrets.compare_digest(t.encode(), self.token.encode()) for t in candidates)
        return ok, ok and any(secrets.compare_digest(t.encode(), self.token.encode()) for t in from_query)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        ok, via_query = self._authorised(scope)
        if not ok:
            for m in _reply(401, "this server needs its token: open the address gafd-cad serve printed "
                                 "(it ends in ?token=...) or send Authorization: Bearer TOKEN"):
                await send(m)
            return
        headers = dict(scope.get("headers", []))
        length = headers.get(b"content-length")
        if length is not None and length.isdigit() and int(length) > self.max_body:
            await self._too_large(receive, send)
            return
        seen = 0

        async def counted():
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.max_body:
                    raise TooLarge()
            return message

        async def send_with_cookie(message):
            if via_query and message["type"] == "http.response.start":
                cookie = f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict".encode()
                message = {**message, "headers": [*message.get("headers", []), (b"set-cookie", cookie)]}
            await send(message)

        await self.app(scope, counted, send_with_cookie)

    async def _too_large(self, receive, send):
        for m in _reply(413, too_large(self.limit_mb), [(b"connection", b"close")]):
            await send(m)
