"""mgpipe serve: live steering (docs/serve.md) — the steering planner, the server's replies to
bad requests, a browser steering it with the keyboard, and Ctrl-C."""

from __future__ import annotations

import json
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from conftest import WALK
from test_synthesis import _rotation_steps

from mgpipe.cli.main import main
from mgpipe.core.errors import InputError
from mgpipe.graph.build import build_graph
from mgpipe.graph.distance import compute_distances
from mgpipe.graph.graph_file import write_graph
from mgpipe.graph.segments import write_segments
from mgpipe.io.amc import parse_amc
from mgpipe.io.pathtable import read_path
from mgpipe.io.store import convert
from mgpipe.motion.kinematics import motion_positions
from mgpipe.synth.live import LiveSession
from mgpipe.synth.steer import Command
from mgpipe.synth.walkgraph import load_graph
from mgpipe.viz.live.server import LiveServer


@pytest.fixture(scope="module")
def walk16(tmp_path_factory):
    """The embedded walk (CMU subject 16): segments L=30, Nb=10 and the default graph."""
    tmp = tmp_path_factory.mktemp("serve16")
    clips = []
    for amc in sorted(WALK.glob("*.amc")):
        convert(WALK / "16.asf", amc, tmp / f"{amc.stem}.h5")
        clips.append(tmp / f"{amc.stem}.h5")
    seg = write_segments(tmp / "segments.h5", clips, 30, 10)
    r = build_graph(compute_distances(seg, "joint_angle").distances, seg, threshold="auto")
    gpath = tmp / "graph.graphml"
    write_graph(gpath, r, seg, segments_fingerprint=seg.fingerprint)
    return {"tmp": tmp, "seg": seg, "graph": load_graph(gpath, seg), "gpath": gpath}


def steered(w, script: list[tuple[float, float]], seconds_each: float = 5.0, **kw) -> LiveSession:
    """A session ticked as the server ticks it (the client playing in real time), each
    (heading, speed) of ``script`` held for ``seconds_each``."""
    s = LiveSession(w["graph"], w["seg"], **kw)
    played, per = 0, int(round(0.1 * w["seg"].fps))
    for heading, speed in script:
        s.steer_to(Command(heading=heading, speed=speed))
        for _ in range(int(round(seconds_each / 0.1))):
            s.tick(played)
            played += per
    return s


def _direction(d: np.ndarray) -> float:
    """Heading (rad, the facing rule atan2(dx, dz)) of a ground displacement (x, z)."""
    return math.atan2(d[0], d[1])


def _off(a: float, b: float) -> float:
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


# ---- the planner ----------------------------------------------------------------------------


def test_the_root_moves_in_the_commanded_direction(walk16):
    """Measured on the frames the session made (assembled, foot-cleaned), not on the plan."""
    fps = walk16["seg"].fps
    script = [(0.0, 1.0), (math.pi / 2, 1.0), (math.pi, 1.0)]
    s = steered(walk16, script, seconds_each=5.0, foot_cleanup="off")
    xz = s.root_track()
    n = int(5.0 * fps)
    for k, heading in enumerate([0.0, math.pi / 2, math.pi]):
        end = min((k + 1) * n, xz.shape[0]) - 1
        d = xz[end] - xz[end - int(2.0 * fps)]  # the last 2 s of each command
        assert np.linalg.norm(d) > 1.0, (k, d)  # walking, not dawdling
        assert _off(_direction(d), heading) < math.radians(30), (k, d)
    assert s.stats.stalls == 0 and min(s.stats.lead_frames) >= 0


def test_same_commands_same_walk_and_frames(walk16):
    script = [(0.3, 1.0), (-1.2, 1.2)]
    a = steered(walk16, script, seconds_each=1.5, foot_cleanup="off")
    b = steered(walk16, script, seconds_each=1.5, foot_cleanup="off")
    wa, wb = a.steer.walk(), b.steer.walk()
    assert np.array_equal(wa.nodes, wb.nodes) and np.array_equal(wa.output_start, wb.output_start)
    fa, fb = a.motion.frames(), b.motion.frames()
    assert np.array_equal(fa.root_translation, fb.root_translation)
    assert np.array_equal(fa.local_rotations, fb.local_rotations)
    c = steered(
        walk16, [(0.3, 1.0), (1.9, 1.2)], seconds_each=1.5, foot_cleanup="off"
    )  # another command, another walk
    assert not np.array_equal(c.steer.walk().nodes[: wa.nodes.size], wa.nodes[: wa.nodes.size])


@pytest.mark.parametrize(
    "cmd, param",
    [
        (Command(heading=math.nan), "heading"),
        (Command(speed=0.0), "speed"),
        (Command(speed=math.inf), "speed"),
        (Command(speed=99.0), "speed"),
        (Command(target=(math.nan, 0.0)), "target"),
        (Command(target=(1e9, 0.0)), "target"),
    ],
)
def test_a_command_out_of_range_names_its_parameter(cmd, param):
    with pytest.raises(InputError, match=f"^{param}: expected"):
        cmd.check()


@pytest.mark.slow
def test_a_target_is_walked_to(walk16):
    s = LiveSession(walk16["graph"], walk16["seg"])
    s.steer_to(Command(heading=0.0, speed=1.0, target=(-3.0, 2.0)))
    played = 0
    best = math.inf
    for _ in range(100):  # 10 s
        s.tick(played)
        played += 12
        xz = s.root_track()
        if xz.shape[0]:
            best = min(best, float(np.hypot(*(xz[-1] - [-3.0, 2.0]))))
    assert best < 0.6, best


# ---- the saved motion: the seam checks of a random walk (tests/test_synthesis.py) ------------


def check_seams(w, amc: Path, tsv: Path) -> int:
    """The saved motion passes the checks a synthesized random walk passes: rows tile the output
    and follow the graph (test_walk_rows_tile_the_output_and_follow_the_graph), and no channel
    jumps at a join (test_euler_channels_stay_continuous_across_joins). Returns its frames."""
    seg, g = w["seg"], w["graph"]
    m = parse_amc(amc, seg.skeleton)
    n = m.channels.shape[0]
    rows = read_path(tsv, n_frames=n)
    assert rows[0]["output_start"] == 0 and rows[-1]["output_stop"] == n
    nat = seg.natural_next()
    for a, b in zip(rows, rows[1:]):
        assert b["output_start"] == a["output_stop"]
        assert b["node"] in g.targets[a["node"]]
        assert b["transition"] == int(nat[a["node"]] != b["node"])
    for r in rows:
        i = r["node"]
        assert r["source_start"] == seg.seg_start[i] and r["source_stop"] <= seg.seg_stop[i]
        assert r["source_stop"] - r["source_start"] == r["output_stop"] - r["output_start"] > 0
    joins = np.zeros(n, dtype=bool)
    for r in rows:
        if r["transition"]:
            joins[r["output_start"] : r["output_start"] + seg.blend] = True
    joins = (joins[1:] | joins[:-1])[: n - 1]
    assert joins.any()
    tpl = seg.amc_template
    srcs = [parse_amc(p, seg.skeleton).channels for p in sorted(WALK.glob("*.amc"))]
    for bone in tpl.bone_order:
        k = [
            i
            for i, (b, d) in enumerate(zip(tpl.channel_bones, tpl.channel_dofs))
            if b == bone and d.startswith("r")
        ]
        if not k:
            continue
        if bone == "root":
            step = _rotation_steps(m.channels[:, k])[joins].max()
            src = max(_rotation_steps(c[:, k]).max() for c in srcs)
        else:
            step = np.abs(np.diff(m.channels[:, k], axis=0))[joins].max()
            src = max(np.abs(np.diff(c[:, k], axis=0)).max() for c in srcs)
            assert step < 45, (bone, step)
        assert step <= 1.5 * src + 0.5, (bone, step, src)
    return n


@pytest.mark.slow
def test_a_save_writes_the_motion_so_far_and_it_passes_the_seam_checks(walk16, tmp_path):
    s = steered(walk16, [(0.0, 1.0), (2.0, 1.0), (-2.0, 1.0)], seconds_each=3.0)
    n = s.save(tmp_path / "s.amc", tmp_path / "s.path.tsv")
    assert n == s.motion.final > 0
    assert check_seams(walk16, tmp_path / "s.amc", tmp_path / "s.path.tsv") == n
    # what the file holds is what the session made (root track through FK of the AMC)
    m = parse_amc(tmp_path / "s.amc", walk16["seg"].skeleton)
    pos = motion_positions(walk16["seg"].skeleton, m) * walk16["seg"].meters_per_unit
    assert np.abs(pos[:, 0, [0, 2]] - s.root_track()).max() < 1e-4
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temp file left


# ---- the server -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def server(walk16, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("server")
    srv = LiveServer(LiveSession(walk16["graph"], walk16["seg"]), tmp / "o.amc", tmp / "o.tsv")
    t = threading.Thread(target=srv.serve_forever, daemon=True)
    t.start()
    yield srv
    srv.httpd.shutdown()
    srv.close()


def request(url: str, body: bytes | None = None, method: str | None = None) -> tuple[int, dict]:
    req = urllib.request.Request(url, data=body, method=method)
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as err:
        return err.code, json.loads(err.read())


@pytest.mark.parametrize(
    "path, body, method, status, message",
    [
        ("steer", b"{bad", None, 400, "bad JSON"),
        ("steer", b'{"heading": 1, "color": "red"}', None, 400, "unknown field(s) color"),
        ("steer", b'{"speed": 40}', None, 400, "speed: expected"),
        ("steer", b'{"speed": -1}', None, 400, "speed: expected"),
        ("steer", b'{"heading": NaN}', None, 400, "heading: expected a finite number"),
        ("steer", b'{"heading": "north"}', None, 400, "heading: expected a number"),
        ("steer", b'{"target": [1]}', None, 400, "target: expected [x, z]"),
        ("steer", b'{"target": [1e300, 0]}', None, 400, "target: expected"),
        ("steer", b"[1, 2]", None, 400, "expected a JSON object"),
        ("save", b'{"path": "/etc/passwd"}', None, 400, "unknown field(s) path"),
        ("nowhere", None, None, 404, "no such page"),
        ("steer", None, "GET", 405, "method not allowed"),
        ("frames?since=-3", None, None, 400, "since: expected a frame index"),
        ("frames?since=0&nan=1", None, None, 400, "unknown parameter(s) nan"),
        ("frames?since=NaN", None, None, 400, "since: expected a frame index"),
    ],
)
def test_a_malformed_request_gets_a_4xx_and_the_server_goes_on(
    server, path, body, method, status, message
):
    code, reply = request(server.url + path, body, method)
    assert code == status and message in reply["error"], (code, reply)
    assert "\n" not in reply["error"]
    code, reply = request(server.url + "frames?since=0&played=0")  # still serving
    assert code == 200 and reply["n"] > 0
    code, reply = request(server.url + "steer", b'{"heading": 1.5, "speed": 1.1}')
    assert code == 200 and reply["command"]["heading"] == 1.5


def test_the_page_and_plotly_are_served(server):
    with urllib.request.urlopen(server.url, timeout=10) as r:
        page = r.read().decode()
    assert "mgpipe-live-config" in page and 'src="/plotly.js"' in page
    with urllib.request.urlopen(server.url + "plotly.js", timeout=30) as r:
        assert r.status == 200 and len(r.read()) > 1_000_000


def test_only_loopback_is_bound(walk16, tmp_path, capsys):
    with pytest.raises(InputError, match="^host: expected 127.0.0.1"):
        LiveServer(
            LiveSession(walk16["graph"], walk16["seg"]),
            tmp_path / "a",
            tmp_path / "b",
            host="0.0.0.0",
        )
    g, s = str(walk16["gpath"]), str(walk16["tmp"] / "segments.h5")
    assert main(["serve", g, s, "--host", "0.0.0.0", "--out", str(tmp_path / "x.amc")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("ERROR --host: expected 127.0.0.1") and "\n" not in err
    assert list(tmp_path.iterdir()) == []


# ---- a real `mgpipe serve` ------------------------------------------------------------------


def start_serve(w, out: Path) -> tuple[subprocess.Popen, str]:
    cmd = [sys.executable, "-m", "mgpipe", "serve", str(w["gpath"]), str(w["tmp"] / "segments.h5")]
    proc = subprocess.Popen(
        [*cmd, "--out", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    line = proc.stdout.readline()
    if "steer at http://127.0.0.1:" not in line:
        proc.kill()
        proc.communicate()
        raise AssertionError((line, proc.returncode))
    return proc, line.split("steer at ")[1].split()[0]


def stop(proc: subprocess.Popen) -> None:
    """Ctrl-C, and a kill if it has not stopped within 20 s (no server outlives its test)."""
    proc.send_signal(signal.SIGINT)
    try:
        proc.communicate(timeout=20)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        raise


def _port_free(port: int) -> bool:
    """The port can be listened on again as ``mgpipe serve --port`` would (SO_REUSEADDR, as
    ``http.server`` sets: the closed connections' TIME_WAIT does not count) and nothing answers."""
    with socket.socket() as c:
        if c.connect_ex(("127.0.0.1", port)) == 0:
            return False
    with socket.socket() as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(("127.0.0.1", port))
        except OSError:
            return False
        return True


@pytest.mark.slow
def test_ctrl_c_stops_serve_cleanly(walk16, tmp_path):
    proc, url = start_serve(walk16, tmp_path / "out" / "s.amc")
    try:
        end = time.monotonic() + 30
        while request(url + "frames?since=0&played=0")[1]["n"] == 0:  # it streams
            assert time.monotonic() < end
            time.sleep(0.2)
        port = int(url.rsplit(":", 1)[1].strip("/"))
        assert not _port_free(port)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode in (0, 130), (proc.returncode, err)
    assert "Traceback" not in err and "stopped after" in err, err
    assert _port_free(port)
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


@pytest.mark.slow
def test_keys_in_a_browser_steer_the_character(walk16, tmp_path):
    """Headless Chromium loads the page (its map view: software WebGL would take the cores the
    server needs) and holds ArrowRight for 2 s (DevTools
    Input.dispatchKeyEvent); the saved motion — read back from the .amc, not from the planner —
    walks +z before the key (the start heading) and +x 3–5 s after the first frame the key could
    change (the end of the walk committed when it was pressed: the lead and the foot cleanup's
    hold come first), passes the seam checks, and the page never ran out of frames."""
    from browser import Chromium, chromium_path

    if chromium_path() is None:
        pytest.skip("chromium is not installed")
    out = tmp_path / "steered.amc"
    proc, url = start_serve(walk16, out)
    fps = walk16["seg"].fps
    try:
        with Chromium() as b:
            since = len(b.events)
            b.send("Page.navigate", url=url + "?view=map")  # no WebGL: the test's load is less
            b.wait_event("Page.loadEventFired", since)
            b.evaluate("window.mgLive.ready")

            def state() -> dict:
                return b.evaluate(
                    "({frame: mgLive.frame, have: mgLive.have, stalls: mgLive.stalls,"
                    " started: mgLive.started, sent: mgLive.sent, saved: mgLive.saved,"
                    " errors: mgLive.errors, last: mgLive.lastError})"
                )

            end = time.monotonic() + 30
            while not state()["started"]:
                assert time.monotonic() < end, state()
                time.sleep(0.1)
            time.sleep(2.5)  # walking at the start heading (+z)
            step = b.evaluate(
                "JSON.parse(document.getElementById('mgpipe-live-config').textContent).step"
            )
            key = dict(key="ArrowRight", code="ArrowRight", windowsVirtualKeyCode=39)
            press = state()["frame"] * step
            b.send("Input.dispatchKeyEvent", type="rawKeyDown", **key)
            # the first frame the new command can change: the committed walk's end then
            turn = request(url + "stats")[1]["committed"]
            time.sleep(2.0)
            b.send("Input.dispatchKeyEvent", type="keyUp", **key)
            assert state()["sent"] == 1  # one command: heading +x
            want = turn + int(5.0 * fps)  # 3 s to turn, 2 s to measure
            end = time.monotonic() + 60
            while state()["frame"] * step < want:  # played that far (the saved frames: further)
                assert time.monotonic() < end, (state(), want)
                time.sleep(0.2)
            b.evaluate("document.getElementById('mg-save').click()")
            end = time.monotonic() + 30
            while state()["saved"] is None:
                assert time.monotonic() < end, state()
                time.sleep(0.2)
            st, served = state(), request(url + "stats")[1]
            assert st["errors"] == 0 and b.errors() == [], (st, b.errors())
    finally:
        stop(proc)
    assert proc.returncode in (0, 130)
    n = check_seams(walk16, out, tmp_path / "steered.path.tsv")
    seg = walk16["seg"]
    root = motion_positions(seg.skeleton, parse_amc(out, seg.skeleton))[:, 0] * seg.meters_per_unit
    xz = root[:, [0, 2]]
    before = xz[press] - xz[press - int(1.5 * fps)]
    assert before[1] > 0.8 and abs(before[0]) < 0.5 * before[1], before  # +z: the start heading
    assert n >= want and press < turn
    after = xz[want - 1] - xz[want - 1 - int(2.0 * fps)]
    assert after[0] > 0.8 and abs(after[1]) < 0.5 * after[0], after  # +x: ArrowRight
    # the stream never ran out (last: on an overloaded machine this is what fails, docs/serve.md)
    assert st["stalls"] == 0, (st, served)


def test_the_page_script_parses_as_served(walk16, tmp_path):
    """``node --check`` parses live.js with its tokens filled in (eslint lints it in .ci/run)."""
    import shutil

    from mgpipe.viz.live.page import live_config, live_page

    if shutil.which("node") is None:
        pytest.skip("node is not installed")
    page = live_page(live_config(LiveSession(walk16["graph"], walk16["seg"])), "t")
    script = page.split("<script>\n", 1)[1].split("</script>", 1)[0]
    assert "CONFIG_ID" not in script and "mgpipe-live-config" in script
    (tmp_path / "live.js").write_text(script, encoding="utf-8")
    r = subprocess.run(
        ["node", "--check", str(tmp_path / "live.js")], capture_output=True, text=True
    )
    assert r.returncode == 0, r.stderr
