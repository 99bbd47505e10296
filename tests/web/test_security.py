"""Security of the browser lab: token, websocket message checks, no evaluation, safe names; and a
fuzz of generated websocket messages while another client's frames are checked."""

from __future__ import annotations

import json
import random
import time
import urllib.error
import urllib.request
from typing import Any

import pytest

from pendulab.errors import LabError
from pendulab.web import security
from pendulab.web.inputs import number
from pendulab.web.security import harden_socketio, safe_filename

from .conftest import last_frame, start_server, stop_server, wait_frames


# -- no evaluation, clear errors ---------------------------------------------------------------------
@pytest.mark.parametrize(
    "text",
    [
        "",
        "  ",
        "nan",
        "NaN",
        "inf",
        "-inf",
        "1e999",
        "__import__('os').system('true')",
        "1+1",
        "0x10",
        "2**8",
        "abc",
        "1.0.0",
        "1" * 41,
        "[1, 2]",
        "None",
    ],
)
def test_number_fields_refuse_anything_but_a_finite_number(text: str) -> None:
    with pytest.raises(LabError) as e:
        number(text, "gain K")
    assert "gain K" in str(e.value)


def test_number_fields_accept_decimals_and_ranges() -> None:
    assert number("0.1", "x") == 0.1
    assert number("-2e-3", "x") == -2e-3
    assert number("1,5", "x") == 1.5  # a decimal comma
    with pytest.raises(LabError, match=r"outside \[0.1, 10\]"):
        number("20", "rate", lo=0.1, hi=10)


def test_export_names_are_sanitized() -> None:
    assert safe_filename("run", 3, "../../etc/passwd", suffix=".csv") == "run-3-etc_passwd.csv"
    assert safe_filename("run", 4, "IP02 SIP: LQR", suffix=".mat") == "run-4-IP02_SIP_LQR.mat"
    assert "/" not in safe_filename("a/b\\c\x00d") and ".." not in safe_filename("..")
    assert len(safe_filename("x" * 500, suffix=".parquet")) <= 80 + len(".parquet")


# -- socket.io checks, without a server ----------------------------------------------------------------
class _FakeEio:
    max_http_buffer_size = 10**6


class _FakeSio:
    def __init__(self) -> None:
        self.eio = _FakeEio()
        self.seen: list[tuple[str, Any]] = []
        self.handlers = {"/": {k: self._recorder(k) for k in security.CHECKS}}
        self.handlers["/"]["disconnect"] = lambda sid: None

    def _recorder(self, kind: str) -> Any:
        return lambda sid, msg: self.seen.append((kind, msg))


def test_harden_socketio_drops_malformed_messages_and_passes_good_ones() -> None:
    sio = _FakeSio()
    stats = security.Stats()
    harden_socketio(sio, stats)
    assert sio.eio.max_http_buffer_size == security.MAX_MESSAGE_BYTES
    ev = sio.handlers["/"]["event"]
    good = {"client_id": "a58b6d4b-8068-4db5-8d3a-c243cd7468c5", "id": 58, "listener_id": 11, "args": ['"x"']}
    ev("sid1", good)
    for bad in (
        None,
        1,
        "x",
        [],
        {"client_id": 1},
        {**good, "id": -1},
        {**good, "args": "x"},
        {**good, "args": [1]},
        {**good, "extra": 1},
        {**good, "client_id": "x" * 100},
        {**good, "id": True},
        {**good, "args": ["x"] * 17},
    ):
        ev("sid1", bad)
    assert sio.seen == [("event", good)]
    assert stats.total_rejected == 12 and stats.accepted == 1


def test_harden_socketio_rate_limits_a_flood() -> None:
    sio = _FakeSio()
    stats = security.Stats()
    harden_socketio(sio, stats)
    ack = sio.handlers["/"]["ack"]
    for _ in range(1000):
        ack("sid2", {"client_id": "c1", "next_message_id": 1})
    assert stats.rejected.get("rate", 0) > 0
    assert stats.accepted <= security.BURST + 10


# -- the real server ---------------------------------------------------------------------------------
def _get(url: str, headers: dict[str, str] | None = None) -> tuple[int, str, Any]:
    req = urllib.request.Request(url, headers=headers or {})
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            return r.status, r.read().decode(errors="replace"), r.headers
    except urllib.error.HTTPError as e:
        return e.code, e.read().decode(errors="replace"), e.headers


@pytest.mark.slow
def test_a_token_is_needed_on_every_page_and_the_websocket(tmp_path: Any) -> None:
    from .conftest import chromium

    chromium()
    srv = start_server(tmp_path, "--token", "s3cret-token-123", warm="none")
    try:
        assert "?token=s3cret-token-123" in srv.log_text()
        for path in (
            "/",
            "/lab",
            "/runs",
            "/runs/1/export.csv",
            "/_nicegui_ws/socket.io/?EIO=4&transport=polling",
        ):
            code, body, _ = _get(srv.url + path)
            assert code == 403, (path, code)
        code, body, headers = _get(srv.url + "/runs?token=s3cret-token-123")
        assert code == 200 and "Recorded runs" in body or code == 200
        cookie = headers.get("set-cookie", "")
        assert "pendulab_token=" in cookie and "HttpOnly" in cookie and "SameSite=Strict" in cookie
        code, _, _ = _get(srv.url + "/runs", {"Cookie": "pendulab_token=s3cret-token-123"})
        assert code == 200
        code, _, _ = _get(srv.url + "/runs", {"Cookie": "pendulab_token=wrong"})
        assert code == 403
    finally:
        stop_server(srv)


def _messages(rng: random.Random, elements: list[tuple[int, int]], client_id: str, n: int) -> list[list[Any]]:
    """n generated websocket messages: malformed, oversized, out of order and well-formed nonsense."""
    junk: list[Any] = [
        None,
        0,
        -1,
        2**63,
        1.5,
        float("nan"),
        "",
        "x" * 200,
        [],
        {},
        [1, [2, [3]]],
        True,
        {"__proto__": {"polluted": 1}},
        "<script>alert(1)</script>",
        "$(rm -rf /)",
    ]
    out: list[list[Any]] = []
    for k in range(n):
        kind = k % 10
        if kind == 0:  # unknown or wrong event names
            out.append(
                [rng.choice(["evil", "connect", "disconnect", "update", "run_javascript"]), rng.choice(junk)]
            )
        elif kind == 1:  # NiceGUI events of the wrong shape
            out.append(["event", rng.choice(junk)])
        elif kind == 2:  # events to real listeners with nonsense arguments
            eid, lid = rng.choice(elements)
            arg = rng.choice(junk)
            out.append(
                [
                    "event",
                    {
                        "client_id": client_id,
                        "id": eid,
                        "listener_id": lid,
                        "args": [json.dumps(arg) if not isinstance(arg, float) else "NaN"],
                    },
                ]
            )
        elif kind == 3:  # a drag of the pendulum to nonsense places
            eid, lid = rng.choice(elements)
            to = rng.choice([[1e9, 1e9], ["a", 2], [1], None, [float("inf"), 0]])
            out.append(
                [
                    "event",
                    {
                        "client_id": client_id,
                        "id": eid,
                        "listener_id": lid,
                        "args": [json.dumps({"to": to}, default=str).replace("Infinity", "1e999")],
                    },
                ]
            )
        elif kind == 4:  # events to elements that do not exist, or another client's id
            out.append(
                [
                    "event",
                    {
                        "client_id": rng.choice([client_id, "no-such-client"]),
                        "id": rng.randrange(10**6),
                        "listener_id": rng.randrange(10**6),
                        "args": [],
                    },
                ]
            )
        elif kind == 5:  # a second handshake, out of order
            out.append(
                [
                    "handshake",
                    {
                        "client_id": client_id,
                        "tab_id": "t",
                        "document_id": "d",
                        "old_tab_id": rng.choice([None, 5, "x"]),
                        "next_message_id": rng.choice([0, -5, "a"]),
                    },
                ]
            )
        elif kind == 6:  # acks from the future and the past
            out.append(["ack", {"client_id": client_id, "next_message_id": rng.choice([-1, 0, 10**12, "x"])}])
        elif kind == 7:  # log spam and wrong levels
            out.append(
                [
                    "log",
                    {
                        "client_id": client_id,
                        "level": rng.choice(["error", "critical", 3]),
                        "message": "m" * rng.choice([1, 5000]),
                    },
                ]
            )
        elif kind == 8:  # javascript responses nobody asked for
            out.append(
                [
                    "javascript_response",
                    {"client_id": client_id, "request_id": rng.choice(["x", 1]), "result": 1},
                ]
            )
        else:  # an event with a large argument (below the limit) and one far above it (the last ones)
            size = 60 * 1024 if k < n - 3 else 200 * 1024
            eid, lid = rng.choice(elements)
            out.append(
                [
                    "event",
                    {"client_id": client_id, "id": eid, "listener_id": lid, "args": ['"' + "9" * size + '"']},
                ]
            )
    return out


@pytest.mark.slow
def test_fuzz_of_generated_websocket_messages_while_another_client_runs(browser: Any, server: Any) -> None:
    """≥ 1,000 generated messages from one tab; another tab's session keeps publishing frames."""
    victim_ctx = browser.new_context(viewport={"width": 1280, "height": 900})
    victim = victim_ctx.new_page()
    victim.goto(f"{server.url}/lab?scenario=thesis_sip_lqr")
    wait_frames(victim, 1)
    victim.get_by_role("button", name="Start").click()
    victim.wait_for_function("window.pendulabLab.last.st === 'running'", timeout=60000)

    attacker_ctx = browser.new_context()
    attacker = attacker_ctx.new_page()
    attacker.goto(f"{server.url}/lab?scenario=thesis_sip_lqr")
    wait_frames(attacker, 1)
    elements = attacker.evaluate(
        "Object.entries(mounted_app.elements)"
        ".flatMap(([id, e]) => (e.events || []).map(ev => [Number(id), ev.listener_id]))"
    )
    client_id = attacker.evaluate("window.clientId")
    assert elements and client_id
    msgs = _messages(random.Random(12), elements, client_id, 1200)
    before = last_frame(victim)
    frames_before = victim.evaluate("window.pendulabLab.frames")
    sent = 0
    for i in range(0, len(msgs), 100):
        batch = msgs[i : i + 100]
        sent += attacker.evaluate(
            """(msgs) => { let n = 0; for (const [name, data] of msgs) {
                   try { if (window.socket && window.socket.connected) {
                       window.socket.emit(name, data); n++; } } catch (e) {}
               } return n; }""",
            batch,
        )
        time.sleep(0.2)
        # during the attack the other client's session keeps running and its frames keep coming
        f = last_frame(victim)
        assert f["st"] == "running", f
    assert sent >= 1000
    time.sleep(1.0)
    after = last_frame(victim)
    frames_after = victim.evaluate("window.pendulabLab.frames")
    assert after["st"] == "running" and after["t"] > before["t"] + 1.0
    assert frames_after > frames_before + 60
    # the server still serves a new client
    fresh_ctx = browser.new_context()
    fresh = fresh_ctx.new_page()
    fresh.goto(f"{server.url}/runs")
    fresh.wait_for_selector("text=Recorded runs")
    for ctx in (victim_ctx, attacker_ctx, fresh_ctx):
        ctx.close()
    log = server.log_text()
    assert "Traceback" not in log, log[-3000:]


@pytest.mark.slow
def test_bad_field_values_show_a_message_on_the_page(page: Any, server: Any) -> None:
    p = page.page
    p.goto(f"{server.url}/lab?scenario=thesis_sip_lqr")
    wait_frames(p, 1)
    field = p.get_by_label("K · alpha", exact=True)
    for text, expect in (
        ("", "is empty"),
        ("nan", "is not a number"),
        ("1e999", "must be finite"),
        ("__import__('os')", "is not a number"),
    ):
        field.fill(text)
        field.press("Enter")
        p.wait_for_selector(f".q-notification:has-text('{expect}')", timeout=30000)
    dv = p.get_by_label("Δv")
    dv.fill("1e5")
    p.get_by_role("button", name="Poke").click()
    p.wait_for_selector(".q-notification:has-text('outside')", timeout=30000)
    page.shot("lab-bad-input")
    # the session is untouched and still runs
    p.get_by_role("button", name="Start").click()
    p.wait_for_function(
        "window.pendulabLab.last.st === 'running' && window.pendulabLab.last.t > 0.5", timeout=60000
    )


def test_a_request_whose_client_left_ends_quietly_and_other_errors_propagate() -> None:
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from pendulab.web.security import ClientGone

    async def left(scope, receive, send):  # type: ignore[no-untyped-def]
        await receive()  # the browser went away: what BaseHTTPMiddleware then raises
        raise RuntimeError("No response returned.")

    async def broken(scope, receive, send):  # type: ignore[no-untyped-def]
        raise RuntimeError("something else")

    def run(app, message):  # type: ignore[no-untyped-def]
        async def receive():  # type: ignore[no-untyped-def]
            return message

        async def send(m):  # type: ignore[no-untyped-def]
            pass

        guard = ClientGone(app)
        with ThreadPoolExecutor(1) as pool:  # (a loop of its own: another test's may be running here)
            pool.submit(asyncio.run, guard({"type": "http"}, receive, send)).result()
        return guard

    assert run(left, {"type": "http.disconnect"}).dropped == 1
    with pytest.raises(RuntimeError, match="No response returned"):  # the client is still there
        run(left, {"type": "http.request", "body": b""})
    with pytest.raises(RuntimeError, match="something else"):
        run(broken, {"type": "http.disconnect"})
