"""The live steering server (docs/serve.md): one ``LiveSession`` ticked every 0.1 s on a thread,
and a small JSON-over-HTTP interface the page polls.

Routes: ``GET /`` the page, ``GET /plotly.js``, ``GET /frames?since=K&played=P`` the joint
positions of view frames from K (the client has played view frame P), ``POST /steer``
``{"heading": rad, "speed": m/s}`` or ``{"target": [x, z], "speed": m/s}``, ``POST /save``,
``GET /stats``. A malformed request gets a 4xx reply ``{"error": "one line"}``; the server goes
on serving. It binds to 127.0.0.1 only: the page can write files (``/save``) and steer.
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
import urllib.parse
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np

from ...core.errors import InputError
from ...synth.live import LiveSession
from ...synth.steer import MAX_SPEED_MPS, MIN_SPEED_MPS, Command
from .page import live_config, live_page

LOOPBACK = "127.0.0.1"
TICK_S = 0.1  # replanning period
MAX_BODY = 64 * 1024  # bytes a request body may have
MAX_VIEW_FRAMES = 240  # view frames one /frames reply carries at most
STEER_FIELDS = {"heading", "speed", "target"}


class RequestError(Exception):
    """A request the server refuses: its HTTP status and a one-line reason."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def check_host(host: str) -> str:
    """Only the loopback address: anyone who can reach the server can steer and save."""
    if host != LOOPBACK:
        raise InputError.of_param(
            "host", f"expected {LOOPBACK} (the server binds only to loopback)", f"found {host!r}"
        )
    return host


class LiveServer:
    """The HTTP server, the session and the thread that ticks it."""

    def __init__(
        self,
        session: LiveSession,
        out: str | os.PathLike,
        path_tsv: str | os.PathLike,
        *,
        host: str = LOOPBACK,
        port: int = 0,
        title: str = "",
    ) -> None:
        self.session = session
        self.out, self.path_tsv = str(out), str(path_tsv)
        self.lock = threading.Lock()  # the session: ticks and readers
        self.save_lock = threading.Lock()
        self.stop = threading.Event()
        self.config = live_config(session)
        self.page = live_page(self.config, title or "mgpipe serve").encode("utf-8")
        self.httpd = ThreadingHTTPServer((check_host(host), port), _Handler)
        self.httpd.daemon_threads = True
        self.httpd.app = self  # type: ignore[attr-defined]
        self.played_view = 0  # the client's last report (view frames) …
        self.played_at = time.monotonic()  # … and when it came
        self.pending: Command | None = None  # the newest command, for the next tick
        with self.lock:
            session.prime()
        self.ticker = threading.Thread(target=self._tick_loop, name="mgpipe-steer", daemon=True)

    @property
    def url(self) -> str:
        host, port = self.httpd.server_address[:2]
        return f"http://{host}:{port}/"

    def serve_forever(self) -> None:
        self.ticker.start()
        self.httpd.serve_forever(poll_interval=0.1)

    def close(self) -> None:
        """Stop ticking and serving and free the port (safe to call twice)."""
        self.stop.set()
        if self.ticker.is_alive():
            self.ticker.join(5)
        self.httpd.server_close()

    def _tick_loop(self) -> None:
        nxt = time.monotonic()
        while not self.stop.wait(max(0.0, nxt - time.monotonic())):
            with self.lock:
                s = self.session
                cmd, self.pending = self.pending, None
                if cmd is not None:
                    s.steer_to(cmd)
                s.tick(self.played_now())
            nxt = max(nxt + TICK_S, time.monotonic() - TICK_S)

    def played_now(self) -> int:
        """The output frame the client is at by now: its last report, moved on at real time
        since (the ticks keep pace without waiting for the next poll), never past what it has."""
        s = self.session
        ahead = (time.monotonic() - self.played_at) * s.seg.fps
        return int(min(self.played_view * s.view_step + ahead, s.motion.final))

    # ---- the routes ---------------------------------------------------------------------

    def frames(self, query: dict[str, str]) -> dict:
        since = _int_param(query, "since")
        played = _int_param(query, "played", since)
        # no lock: the tick thread only appends to these lists (a slice of a list is atomic),
        # so a poll never waits for a replan
        pos = self.session.positions
        have = len(pos)
        if played >= self.played_view:
            self.played_view, self.played_at = min(played, have), time.monotonic()
        k = min(max(since, 0), have)
        part = pos[k : min(have, k + MAX_VIEW_FRAMES)]
        cmd = self.pending or self.session.steer.cmd
        lead = self.session.stats.lead_frames[-1] / self.session.seg.fps
        q = np.round(np.asarray(part) / self.config["scale"]).astype(np.int64) if part else []
        return {
            "since": k,
            "n": len(part),
            "total": have,
            "positions": q.reshape(-1).tolist() if len(part) else [],
            "lead_s": round(lead, 3),
            "command": _command_json(cmd),
        }

    def steer(self, body: dict) -> dict:
        unknown = set(body) - STEER_FIELDS
        if unknown:
            raise RequestError(
                400,
                f"unknown field(s) {', '.join(sorted(unknown))}; expected "
                f"{', '.join(sorted(STEER_FIELDS))}",
            )
        cmd = self.pending or self.session.steer.cmd
        heading = _number(body, "heading", cmd.heading)
        speed = _number(body, "speed", cmd.speed)
        if not MIN_SPEED_MPS <= speed <= MAX_SPEED_MPS:
            raise RequestError(
                400, f"speed: expected {MIN_SPEED_MPS:g} … {MAX_SPEED_MPS:g} m/s, found {speed:g}"
            )
        target = body.get("target")
        if target is not None:
            if not (isinstance(target, list) and len(target) == 2):
                raise RequestError(400, f"target: expected [x, z] in metres, found {target!r}")
            target = (_number({"x": target[0]}, "x", 0.0), _number({"z": target[1]}, "z", 0.0))
        try:
            new = Command(heading=heading, speed=speed, target=target).check()
        except InputError as err:
            raise RequestError(400, str(err)) from None
        self.pending = new  # the next tick plans for it (a poll or a key never waits for one)
        return {"command": _command_json(new)}

    def save(self, body: dict) -> dict:
        if body:
            raise RequestError(400, f"unknown field(s) {', '.join(sorted(body))}; expected none")
        with self.save_lock:
            with self.lock:
                synth = self.session.synthesis()
            self.session.write(synth, self.out, self.path_tsv)
        return {"amc": self.out, "path": self.path_tsv, "frames": int(synth.walk.n_frames)}

    def stats(self) -> dict:
        with self.lock:
            st = self.session.stats
            r = np.asarray(st.replan_s) * 1e3
            return {
                "replans": int(r.size),
                "reused": st.reused,
                "replan_ms": _percentiles(r),
                "tick_ms": _percentiles(np.asarray(st.tick_s) * 1e3),
                "stalls": st.stalls,
                "frames": self.session.motion.final,
                "committed": self.session.steer.final_frames,  # where a new command can start
                "played": self.played_view * self.session.view_step,
            }


def _percentiles(v: np.ndarray) -> dict:
    if v.size == 0:
        return {}
    p = np.percentile(v, [50, 90, 99, 100])
    return dict(zip(("p50", "p90", "p99", "max"), (round(float(x), 3) for x in p)))


def _command_json(cmd: Command) -> dict:
    return {
        "heading": round(cmd.heading, 6),
        "speed": round(cmd.speed, 6),
        "target": None if cmd.target is None else [round(v, 6) for v in cmd.target],
    }


def _number(body: dict, key: str, default: float) -> float:
    v = body.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise RequestError(400, f"{key}: expected a number, found {v!r}")
    v = float(v)
    if not math.isfinite(v):
        raise RequestError(400, f"{key}: expected a finite number, found {v}")
    return v


def _int_param(query: dict[str, str], key: str, default: int | None = None) -> int:
    v = query.get(key)
    if v is None:
        if default is None:
            raise RequestError(400, f"{key}: expected a frame index, found none")
        return default
    if not v.isdigit() or len(v) > 12:
        raise RequestError(400, f"{key}: expected a frame index ≥ 0, found {v[:40]!r}")
    return int(v)


class _Handler(BaseHTTPRequestHandler):
    server_version = "mgpipe-serve"
    protocol_version = "HTTP/1.1"

    @property
    def app(self) -> LiveServer:
        return self.server.app  # type: ignore[attr-defined]

    def log_message(self, format: str, *args) -> None:  # noqa: A002 (the base class's name)
        pass  # one line per poll would drown the terminal

    def _reply(self, status: int, body: bytes, kind: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", kind)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj: dict) -> None:
        self._reply(status, json.dumps(obj, allow_nan=False).encode(), "application/json")

    def _route(self, method: str) -> None:
        try:
            url = urllib.parse.urlsplit(self.path)
            pairs = urllib.parse.parse_qsl(url.query, keep_blank_values=True)
            query = dict(pairs)
            if len(query) != len(pairs):
                raise RequestError(400, "a query parameter is given twice")
            routes = {
                ("GET", "/"): lambda: self._reply(200, self.app.page, "text/html; charset=utf-8"),
                ("GET", "/plotly.js"): self._plotly,
                ("GET", "/favicon.ico"): lambda: self._reply(204, b"", "image/x-icon"),
                ("GET", "/frames"): lambda: self._json(
                    200, self.app.frames(_only(query, {"since", "played"}))
                ),
                ("GET", "/stats"): lambda: self._json(200, self.app.stats()),
                ("POST", "/steer"): lambda: self._json(200, self.app.steer(self._body())),
                ("POST", "/save"): lambda: self._json(200, self.app.save(self._body())),
            }
            fn = routes.get((method, url.path))
            if fn is None:
                known = {p for m, p in routes}
                if url.path in known:
                    raise RequestError(405, f"{method} {url.path}: method not allowed")
                raise RequestError(404, f"{url.path[:80]}: no such page (try /)")
            if method == "GET" and url.path in ("/", "/plotly.js", "/stats"):
                _only(query, {"view"} if url.path == "/" else set())  # ?view=map: the page's
            fn()
        except RequestError as err:
            self._json(err.status, {"error": str(err)})
        except InputError as err:
            self._json(400, {"error": str(err)})
        except (BrokenPipeError, ConnectionResetError):
            pass  # the client went away; nothing to tell it
        except Exception as err:  # a bug: say so, keep serving
            self._json(500, {"error": f"unexpected {type(err).__name__}: {str(err)[:200]}"})

    def _body(self) -> dict:
        n = self.headers.get("Content-Length")
        if n is None or not n.isdigit():
            raise RequestError(411, "expected a Content-Length")
        if int(n) > MAX_BODY:
            raise RequestError(413, f"body of {n} bytes; expected at most {MAX_BODY}")
        raw = self.rfile.read(int(n))
        if not raw.strip():
            return {}
        try:
            body = json.loads(raw)
        except (ValueError, UnicodeDecodeError) as err:
            raise RequestError(400, f"bad JSON: {str(err)[:120]}") from None
        if not isinstance(body, dict):
            raise RequestError(400, f"expected a JSON object, found {type(body).__name__}")
        return body

    def _plotly(self) -> None:
        from plotly.offline import get_plotlyjs

        self._reply(200, get_plotlyjs().encode("utf-8"), "text/javascript; charset=utf-8")

    def do_GET(self) -> None:  # noqa: N802 (the base class's name)
        self._route("GET")

    def do_HEAD(self) -> None:  # noqa: N802
        self._route("GET")

    def do_POST(self) -> None:  # noqa: N802
        self._route("POST")

    def do_PUT(self) -> None:  # noqa: N802
        self._route("PUT")

    def do_DELETE(self) -> None:  # noqa: N802
        self._route("DELETE")


def _only(query: dict[str, str], allowed: set[str]) -> dict[str, str]:
    extra = set(query) - allowed
    if extra:
        raise RequestError(400, f"unknown parameter(s) {', '.join(sorted(extra))}")
    return query
