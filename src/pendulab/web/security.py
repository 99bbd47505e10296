"""What keeps the browser lab safe to serve: the access token, checked messages, safe names.

* **Binding.** ``pendulab lab`` binds 127.0.0.1 by default.  Any other host requires an access
  token — generated and printed when none is given — on every request: every page, every static
  file and the websocket (:class:`AccessGuard`, an ASGI middleware, so the Socket.IO endpoint that
  NiceGUI mounts is behind it too).  The token arrives once in the URL (``?token=…``) and is then
  kept in an HttpOnly, SameSite=Strict cookie; it is compared in constant time.
* **Websocket messages.**  Every Socket.IO message is at most :data:`MAX_MESSAGE_BYTES` (larger ones
  close that connection: Engine.IO's ``max_http_buffer_size``), and each NiceGUI message type has
  its fields checked before NiceGUI sees it (:func:`harden_socketio`): a message of the wrong shape,
  type or size, or beyond the per-connection rate, is dropped and counted in :data:`STATS`.  The lab's
  own handlers then validate their arguments (:mod:`pendulab.web.inputs`).
* **No code from users.**  Nothing a user types is evaluated: fields are parsed as numbers by
  :func:`pendulab.web.inputs.number`, scenario uploads are TOML (data), and no user text is ever put
  into JavaScript.
* **Export names** are built from sanitized parts (:func:`safe_filename`).
"""

from __future__ import annotations

import asyncio
import contextvars
import hmac
import logging
import re
import secrets
import time
import urllib.parse
from collections.abc import Callable
from dataclasses import dataclass, field
from http.cookies import SimpleCookie
from typing import Any

#: the largest websocket message accepted (bytes); the lab's largest legitimate one is < 8 kB
MAX_MESSAGE_BYTES = 64 * 1024
#: messages per second a connection may send (sustained) and in a burst
RATE_PER_S, BURST = 120.0, 240.0
#: hosts that are this machine: no token needed there
LOCAL_HOSTS = ("127.0.0.1", "localhost", "::1")
COOKIE = "pendulab_token"
_log = logging.getLogger("pendulab.web")


def is_local(host: str) -> bool:
    return host in LOCAL_HOSTS or host.startswith("127.")


def new_token() -> str:
    return secrets.token_urlsafe(18)


def _cookie_token(headers: list[tuple[bytes, bytes]]) -> str | None:
    for k, v in headers:
        if k == b"cookie":
            c: SimpleCookie = SimpleCookie()
            try:
                c.load(v.decode("latin-1"))
            except Exception:  # noqa: BLE001 - a malformed cookie header is just no token
                return None
            if COOKIE in c:
                return c[COOKIE].value
    return None


class AccessGuard:
    """ASGI middleware: every HTTP request and websocket must carry the token (see module doc)."""

    def __init__(self, app: Any, token: str) -> None:
        self.app = app
        self.token = token
        self.refused = 0

    def _ok(self, given: str | None) -> bool:
        return given is not None and hmac.compare_digest(given.encode(), self.token.encode())

    async def __call__(
        self, scope: dict[str, Any], receive: Callable[..., Any], send: Callable[..., Any]
    ) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        query = urllib.parse.parse_qs(scope.get("query_string", b"").decode("latin-1"))
        from_query = query.get("token", [None])[0]
        if self._ok(_cookie_token(scope.get("headers", []))):
            await self.app(scope, receive, send)
            return
        if self._ok(from_query):
            if scope["type"] == "http":

                async def send_with_cookie(message: dict[str, Any]) -> None:
                    if message["type"] == "http.response.start":
                        headers = list(message.get("headers", []))
                        headers.append(
                            (
                                b"set-cookie",
                                f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict".encode(),
                            )
                        )
                        message = {**message, "headers": headers}
                    await send(message)

                await self.app(scope, receive, send_with_cookie)
            else:
                await self.app(scope, receive, send)
            return
        self.refused += 1
        if scope["type"] == "websocket":
            await send({"type": "websocket.close", "code": 1008})
            return
        body = (
            b"<!doctype html><title>pendulab lab: access token needed</title>"
            b"<p style='font-family:system-ui;margin:3em'>This pendulab lab needs its access token: open "
            b"the address that <code>pendulab lab</code> printed (it ends in <code>?token=...</code>).</p>"
        )
        await send(
            {
                "type": "http.response.start",
                "status": 403,
                "headers": [
                    (b"content-type", b"text/html; charset=utf-8"),
                    (b"content-length", str(len(body)).encode()),
                ],
            }
        )
        await send({"type": "http.response.body", "body": body})


class ClientGone:
    """ASGI middleware: a request whose browser went away before its answer ends quietly.

    Starlette's ``BaseHTTPMiddleware`` (NiceGUI's own middlewares are built on it) raises
    ``RuntimeError("No response returned.")`` when the client disconnects mid-request — a page
    navigated away, a tab closed, a download cancelled — and uvicorn logs it as an "Exception in
    ASGI application" traceback although nothing went wrong in the lab.  This layer, the
    outermost, watches the request's messages: that error after an ``http.disconnect`` is the
    client's leaving and is dropped; every other exception, and that one while the client is
    still there, propagates as before.
    """

    def __init__(self, app: Any) -> None:
        self.app = app
        self.dropped = 0

    async def __call__(
        self, scope: dict[str, Any], receive: Callable[..., Any], send: Callable[..., Any]
    ) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        gone = False

        async def watched() -> Any:
            nonlocal gone
            message = await receive()
            if message.get("type") == "http.disconnect":
                gone = True
            return message

        try:
            await self.app(scope, watched, send)
        except RuntimeError as exc:
            if not (gone and str(exc) == "No response returned."):
                raise
            self.dropped += 1


# -- websocket message checks -----------------------------------------------------------------------
@dataclass
class Stats:
    """Counts of dropped websocket messages, by reason (read by tests and the benchmark)."""

    rejected: dict[str, int] = field(default_factory=dict)
    accepted: int = 0

    def reject(self, why: str) -> None:
        self.rejected[why] = self.rejected.get(why, 0) + 1

    @property
    def total_rejected(self) -> int:
        return sum(self.rejected.values())


STATS = Stats()

_ID = re.compile(r"^[A-Za-z0-9_-]{1,64}$")


def _str(v: Any, n: int = 64) -> bool:
    return isinstance(v, str) and 0 < len(v) <= n


def _id(v: Any) -> bool:
    return isinstance(v, str) and bool(_ID.match(v))


def _int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**53


def _json_ok(text: str) -> bool:
    """The argument parses as NiceGUI will parse it (finite numbers only)."""
    from nicegui import json as ng_json

    try:
        ng_json.loads(text)
    except Exception:  # noqa: BLE001 - whatever the parser refuses, NiceGUI would crash on
        return False
    return True


def _event_ok(m: dict[str, Any]) -> bool:
    args = m.get("args", [])
    return bool(
        _id(m.get("client_id"))
        and _int(m.get("id"))
        and (_int(m.get("listener_id")) or _id(m.get("listener_id")))
        and isinstance(args, list)
        and len(args) <= 16
        and all(
            a is None or (isinstance(a, str) and len(a) <= MAX_MESSAGE_BYTES and _json_ok(a)) for a in args
        )
        and set(m) <= {"client_id", "id", "listener_id", "args"}
    )


#: set while a client's event is dispatched: an exception then comes from that client's input
UNTRUSTED: contextvars.ContextVar[bool] = contextvars.ContextVar("pendulab_untrusted", default=False)


def exception_handler(exc: Exception) -> None:
    """NiceGUI's app-wide exception handler: a handler that fails on a client's malformed event
    (an element given arguments of the wrong shape) is one line in the log and a count; any other
    exception keeps its full traceback."""
    if UNTRUSTED.get():
        STATS.reject(f"handler: {type(exc).__name__}")
        _log.warning("pendulab lab: dropped a malformed event (%s: %s)", type(exc).__name__, str(exc)[:120])
        return
    _log.error("pendulab lab: unexpected error", exc_info=exc)


def _handshake_ok(m: dict[str, Any]) -> bool:
    return (
        _id(m.get("client_id"))
        and _id(m.get("tab_id"))
        and _id(m.get("document_id"))
        and (m.get("old_tab_id") is None or _id(m.get("old_tab_id")))
        and (m.get("next_message_id") is None or _int(m.get("next_message_id")))
        and set(m) <= {"client_id", "tab_id", "old_tab_id", "document_id", "next_message_id"}
    )


def _js_response_ok(m: dict[str, Any]) -> bool:
    return (
        _id(m.get("client_id"))
        and _str(m.get("request_id"), 64)
        and set(m) <= {"client_id", "request_id", "result"}
    )


def _ack_ok(m: dict[str, Any]) -> bool:
    return (
        _id(m.get("client_id"))
        and _int(m.get("next_message_id"))
        and set(m) <= {"client_id", "next_message_id"}
    )


def _log_ok(m: dict[str, Any]) -> bool:
    return (
        _id(m.get("client_id"))
        and m.get("level") in ("debug", "info", "warning", "error")
        and isinstance(m.get("message"), str)
        and len(m["message"]) <= 4096
        and set(m) <= {"client_id", "level", "message"}
    )


#: NiceGUI's client → server message types and their checks
CHECKS: dict[str, Callable[[dict[str, Any]], bool]] = {
    "event": _event_ok,
    "handshake": _handshake_ok,
    "javascript_response": _js_response_ok,
    "ack": _ack_ok,
    "log": _log_ok,
}


class _Bucket:
    def __init__(self) -> None:
        self.level = BURST
        self.at = time.monotonic()

    def take(self) -> bool:
        now = time.monotonic()
        self.level = min(BURST, self.level + (now - self.at) * RATE_PER_S)
        self.at = now
        if self.level < 1.0:
            return False
        self.level -= 1.0
        return True


def harden_socketio(sio: Any, stats: Stats = STATS) -> None:
    """Size limit, shape checks and a rate limit in front of NiceGUI's Socket.IO handlers."""
    sio.eio.max_http_buffer_size = MAX_MESSAGE_BYTES
    handlers = sio.handlers.setdefault("/", {})
    buckets: dict[str, _Bucket] = {}

    def admit(kind: str, sid: Any, msg: Any) -> bool:
        if not isinstance(sid, str):
            stats.reject("sid")
            return False
        bucket = buckets.get(sid)
        if bucket is None:
            if len(buckets) > 10_000:
                buckets.clear()
            bucket = buckets[sid] = _Bucket()
        if not bucket.take():
            stats.reject("rate")
            return False
        if not isinstance(msg, dict):
            stats.reject(f"{kind}: not an object")
            return False
        try:
            ok = CHECKS[kind](msg)
        except Exception:  # noqa: BLE001 - a check that cannot read the message rejects it
            ok = False
        if not ok:
            stats.reject(f"{kind}: bad fields")
            return False
        stats.accepted += 1
        return True

    def wrap(kind: str, handler: Callable[..., Any]) -> Callable[..., Any]:
        if asyncio.iscoroutinefunction(handler):

            async def checked_async(sid: Any, msg: Any = None, *rest: Any) -> Any:
                if rest or not admit(kind, sid, msg):
                    return False if kind == "handshake" else None
                return await handler(sid, msg)

            return checked_async

        def checked(sid: Any, msg: Any = None, *rest: Any) -> Any:
            if rest or not admit(kind, sid, msg):
                return None
            token = UNTRUSTED.set(True)
            try:
                return handler(sid, msg)
            except Exception as exc:  # noqa: BLE001 - NiceGUI's dispatch failed on this message
                exception_handler(exc)
                return None
            finally:
                UNTRUSTED.reset(token)

        return checked

    for kind in CHECKS:
        if kind in handlers and not getattr(handlers[kind], "_pendulab_checked", False):
            wrapped = wrap(kind, handlers[kind])
            wrapped._pendulab_checked = True  # type: ignore[attr-defined]
            handlers[kind] = wrapped
    disconnect = handlers.get("disconnect")
    if disconnect is not None and not getattr(disconnect, "_pendulab_checked", False):

        def on_disconnect(sid: Any, *rest: Any) -> Any:
            buckets.pop(sid, None)
            return disconnect(sid)

        on_disconnect._pendulab_checked = True  # type: ignore[attr-defined]
        handlers["disconnect"] = on_disconnect


# -- names ----------------------------------------------------------------------------------------
_UNSAFE = re.compile(r"[^A-Za-z0-9_-]+")


def safe_filename(*parts: object, suffix: str = "", limit: int = 80) -> str:
    """A file name of ``parts`` joined by '-', each reduced to [A-Za-z0-9_-], then ``suffix``.

    >>> safe_filename("run", 12, "IP02 SIP: LQR/../../etc", suffix=".csv")
    'run-12-IP02_SIP_LQR_etc.csv'
    """
    text = "-".join(_UNSAFE.sub("_", str(p)).strip("_") for p in parts if str(p))
    text = text.lstrip("-") or "run"
    return text[:limit] + suffix


__all__ = [
    "AccessGuard",
    "BURST",
    "CHECKS",
    "MAX_MESSAGE_BYTES",
    "RATE_PER_S",
    "STATS",
    "Stats",
    "exception_handler",
    "harden_socketio",
    "is_local",
    "new_token",
    "safe_filename",
]
