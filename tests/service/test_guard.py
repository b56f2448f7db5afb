"""Checks before the route (issue 13 items 5 and 6) and the security headers, on the real app.

Item 6: "token check before any work" was documented, but garbage JSON without a token answered 422 and a
19 MiB upload with ``?send=true`` was read in full before its 401. Item 5: token-free state changes (an
upload, ``PUT /api/twin``) were accepted from any origin, so a page of another site could replace the
operator twin that a later authenticated "send" moves the robot to; the page had no security headers.
"""

from __future__ import annotations

import asyncio
import socket
from html.parser import HTMLParser

import pytest

from pose2robot.service.app import STATIC_DIR, create_app
from pose2robot.service.config import ServiceConfig
from pose2robot.service.guard import token_rules

from .browser import ServerThread
from .helpers import AUTH, TOKEN, FakeEstimator, assert_error

GATED = [  # every request that can move the robot: (method, path with query)
    ("POST", "/api/robot/send"),
    ("POST", "/api/robot/stop"),
    ("POST", "/api/robot/reset"),
    ("POST", "/api/transfers?send=true"),
    ("POST", "/api/map?send=1"),
    ("PUT", "/api/twin?send=yes"),
    ("POST", "/api/twin/reset?send=on"),
    ("POST", "/api/transfers?send=maybe"),  # not a boolean: still asks to send, so the token comes first
]


def test_the_guard_reads_the_robot_moving_operations_from_the_routes():
    rules = {(r.method, r.path.pattern, r.only_when_sending) for r in token_rules(create_app().openapi())}
    assert rules == {
        ("POST", "/api/robot/send", False),
        ("POST", "/api/robot/stop", False),
        ("POST", "/api/robot/reset", False),
        ("POST", "/api/transfers", True),
        ("POST", "/api/map", True),
        ("PUT", "/api/twin", True),
        ("POST", "/api/twin/reset", True),
        ("POST", "/api/stream/start", False),
        ("POST", "/api/stream/stop", False),
    }


@pytest.mark.parametrize(("method", "path"), GATED)
@pytest.mark.parametrize("body", [b"{garbage", b"", b"\x00" * 100])
def test_no_token_is_401_whatever_the_body(client, estimator, method, path, body):
    r = client.request(method, path, content=body, headers={"Content-Type": "application/json"})
    assert_error(r, 401, "Unauthorized", "token")
    assert r.headers["www-authenticate"].startswith("Bearer")
    assert estimator.calls == 0


@pytest.mark.parametrize(("method", "path"), GATED[:4])
def test_without_a_configured_token_it_is_403_before_the_body(estimator, method, path):
    from .helpers import make_client

    with make_client(estimator, token=None) as c:
        r = c.request(method, path, content=b"{garbage", headers={**AUTH, "Content-Type": "application/json"})
        assert_error(r, 403, "RobotControlDisabled")


def test_send_false_needs_no_token(client):
    r = client.post("/api/twin/reset?send=false", json={"from": "neutral"})
    assert r.status_code == 200, r.text


def _multipart_stream(total: int, chunk: int = 1 << 16):
    head = (
        b'--xyz\r\nContent-Disposition: form-data; name="image"; filename="a.jpg"\r\nContent-Type: image/jpeg\r\n\r\n'
    )
    tail = b"\r\n--xyz--\r\n"
    state = {"sent": 0}

    async def receive() -> dict:
        n = min(chunk, total - state["sent"])
        body = (head if state["sent"] == 0 else b"") + b"\0" * n + (tail if state["sent"] + n >= total else b"")
        state["sent"] += n
        return {"type": "http.request", "body": body, "more_body": state["sent"] < total}

    return receive, state


@pytest.mark.parametrize("token", [None, "wrong-token-0123456789"])
def test_a_19_mib_upload_with_send_is_refused_before_its_body_is_read(token):
    """ASGI level: the app answers 401 without calling ``receive`` once (before: all 19 MiB were read)."""
    app = create_app(ServiceConfig(token=TOKEN), estimator=FakeEstimator())
    total = 19 * 2**20
    receive, state = _multipart_stream(total)
    answer: dict = {}

    async def send(message: dict) -> None:
        if message["type"] == "http.response.start" and not answer:
            answer.update(status=message["status"], read=state["sent"], headers=dict(message["headers"]))

    headers = [(b"host", b"testserver"), (b"content-type", b"multipart/form-data; boundary=xyz")]
    headers += [(b"content-length", str(total).encode())]
    if token:
        headers.append((b"authorization", f"Bearer {token}".encode()))
    scope = {
        "type": "http",
        "asgi": {"version": "3.0"},
        "http_version": "1.1",
        "method": "POST",
        "scheme": "http",
        "path": "/api/transfers",
        "raw_path": b"/api/transfers",
        "query_string": b"send=true",
        "root_path": "",
        "headers": headers,
        "client": ("127.0.0.1", 1),
        "server": ("testserver", 80),
        "state": {},
    }
    asyncio.run(app(scope, receive, send))
    assert answer["status"] == 401 and answer["read"] == 0
    assert answer["headers"][b"connection"] == b"close"


def test_a_real_server_answers_401_while_the_upload_is_still_being_sent(estimator):
    """On uvicorn over loopback: only the headers of a 19 MiB upload are sent, and the 401 comes back
    (before: the server waited for the whole body). The 30 s limit only bounds a failing run."""
    app = create_app(ServiceConfig(token=TOKEN), estimator=estimator)
    with ServerThread(app) as url, socket.create_connection(("127.0.0.1", int(url.rsplit(":", 1)[1]))) as sock:
        sock.settimeout(30)
        sock.sendall(
            b"POST /api/transfers?send=true HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            b"Content-Type: multipart/form-data; boundary=xyz\r\n" + f"Content-Length: {19 * 2**20}\r\n\r\n".encode()
        )
        status_line = sock.recv(4096).split(b"\r\n", 1)[0]
    assert status_line == b"HTTP/1.1 401 Unauthorized"
    assert estimator.calls == 0


# ---- item 5: cross-origin state changes --------------------------------------------------------------
CROSS = [
    {"Origin": "http://evil.example"},
    {"Origin": "http://testserver.evil.example"},
    {"Origin": "null"},  # sandboxed frames, some redirects
    {"Sec-Fetch-Site": "cross-site"},
    {"Sec-Fetch-Site": "same-site"},  # another port of this host (e.g. meshcat on :7000)
    {"Origin": "http://testserver", "Sec-Fetch-Site": "cross-site"},
]


@pytest.mark.parametrize("headers", CROSS)
def test_a_cross_origin_upload_does_not_replace_the_twin(client, estimator, photo_jpg, headers):
    before = client.get("/api/twin").json()
    r = client.post("/api/transfers", files={"image": ("p.jpg", photo_jpg, "image/jpeg")}, headers=headers)
    assert_error(r, 403, "CrossOriginRefused", "another site")
    assert estimator.calls == 0
    after = client.get("/api/twin").json()
    assert after["twin"] == before["twin"] and after["has_recognised"] is False


@pytest.mark.parametrize("headers", CROSS)
@pytest.mark.parametrize(
    ("method", "path", "body"),
    [
        ("PUT", "/api/twin", {"joints": {"left_elbow": {"euler_deg": [0, -60, 0]}}}),
        ("POST", "/api/twin/reset", {"from": "neutral"}),
        ("POST", "/api/map", {"joints": {}}),
    ],
)
def test_cross_origin_state_changes_are_refused(client, headers, method, path, body):
    before = client.get("/api/twin").json()["twin"]
    assert_error(client.request(method, path, json=body, headers=headers), 403, "CrossOriginRefused")
    assert client.get("/api/twin").json()["twin"] == before


@pytest.mark.parametrize(
    "headers",
    [
        {},  # curl, scripts: no browser headers
        {"Origin": "http://testserver", "Sec-Fetch-Site": "same-origin"},  # the operator page
        {"Sec-Fetch-Site": "none"},  # typed into the address bar
        {"Origin": "HTTP://TESTSERVER"},
    ],
)
def test_same_origin_and_non_browser_clients_change_state(client, headers):
    r = client.put("/api/twin", json={"joints": {"left_elbow": {"euler_deg": [0, -60, 0]}}}, headers=headers)
    assert r.status_code == 200, r.text


def test_reading_is_allowed_from_anywhere(client):
    assert client.get("/api/twin", headers={"Origin": "http://evil.example"}).status_code == 200


# ---- security headers ---------------------------------------------------------------------------------
def _directives(csp: str) -> dict[str, list[str]]:
    return {d.split()[0]: d.split()[1:] for d in csp.split(";") if d.strip()}


@pytest.mark.parametrize("path", ["/", "/static/viewer.html", "/static/app.js"])
def test_the_page_has_security_headers_and_a_script_policy_without_inline(client, path):
    r = client.get(path)
    assert r.status_code == 200
    assert r.headers["x-frame-options"] == "SAMEORIGIN"
    assert r.headers["x-content-type-options"] == "nosniff"
    assert r.headers["referrer-policy"] == "no-referrer"
    csp = _directives(r.headers["content-security-policy"])
    assert csp["script-src"] == ["'self'"]  # no 'unsafe-inline', no 'unsafe-eval'
    assert csp["frame-ancestors"] == ["'self'"] and csp["object-src"] == ["'none'"]
    assert "*" not in " ".join(sum(csp.values(), []))


@pytest.mark.parametrize("path", ["/api/health", "/api/twin", "/api/nope"])
def test_api_answers_have_the_headers_too(client, path):
    r = client.get(path)
    assert r.headers["x-content-type-options"] == "nosniff" and "content-security-policy" in r.headers


class _Scripts(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.inline: list[str] = []
        self._in_script = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        names = {k for k, _ in attrs}
        if tag == "script":
            self._in_script = "src" not in names
        self.inline += [f"<{tag} {k}>" for k in names if k.startswith("on")]  # inline event handlers

    def handle_endtag(self, tag: str) -> None:
        self._in_script = self._in_script and tag != "script"

    def handle_data(self, data: str) -> None:
        if self._in_script and data.strip():
            self.inline.append(data.strip()[:60])


@pytest.mark.parametrize("name", ["index.html", "viewer.html"])
def test_the_pages_have_no_inline_script_for_the_policy_to_block(name):
    parser = _Scripts()
    parser.feed((STATIC_DIR / name).read_text())
    assert parser.inline == []
