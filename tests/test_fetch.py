"""mgpipe fetch: from a local HTTP server and from a local folder mirror; never from the
internet."""

from __future__ import annotations

import functools
import hashlib
import http.server
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from conftest import WALK

from mgpipe.core.errors import InputError
from mgpipe.io.fetch import MANIFEST, amc_name, asf_name, fetch, read_manifest, subject_id


class _Handler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:  # keep test output clean
        pass


@pytest.fixture(scope="module")
def mirror_dir(tmp_path_factory) -> Path:
    """A CMU-layout mirror made of the embedded clips (subject 16's skeleton and walks, filed
    under subject numbers 09 and 02 as the site would hold them)."""
    root = tmp_path_factory.mktemp("cmu")
    walks = sorted(WALK.glob("16_*.amc"))
    for subject, trials in {"09": range(1, 9), "02": [3]}.items():
        (root / subject).mkdir()
        (root / subject / f"{subject}.asf").write_bytes((WALK / "16.asf").read_bytes())
        for k, t in enumerate(trials):
            amc = root / subject / f"{subject}_{t:02d}.amc"
            amc.write_bytes(walks[k % len(walks)].read_bytes())
    return root


@pytest.fixture
def http_mirror(mirror_dir: Path):
    """A mirror on 127.0.0.1 serving the shared CMU folder; yields (url, list of requested
    paths)."""
    requests: list[str] = []

    class Handler(_Handler):
        def do_GET(self) -> None:
            requests.append(self.path)
            super().do_GET()

    server = http.server.ThreadingHTTPServer(
        ("127.0.0.1", 0), functools.partial(Handler, directory=str(mirror_dir))
    )
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}", requests
    finally:
        server.shutdown()
        server.server_close()


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_names_follow_the_cmu_layout() -> None:
    assert subject_id(9) == "09" and subject_id("127") == "127"
    assert asf_name(1) == "01/01.asf"
    assert amc_name(9, 3) == "09/09_03.amc"
    with pytest.raises(InputError):
        subject_id("07-walk")


def test_fetch_over_http_is_byte_exact_and_recorded(
    http_mirror, mirror_dir: Path, tmp_path: Path
) -> None:
    url, requests = http_mirror
    paths = fetch(url, 9, [3, 8], tmp_path, log=lambda _: None)
    assert [p.relative_to(tmp_path).as_posix() for p in paths] == [
        "09/09.asf",
        "09/09_03.amc",
        "09/09_08.amc",
    ]
    for p in paths:
        assert p.read_bytes() == (mirror_dir / p.relative_to(tmp_path)).read_bytes()
    manifest = read_manifest(tmp_path / "09")
    assert manifest == {p.name: _sha(p) for p in paths}
    # sha256sum format, so `sha256sum -c SHA256SUMS` verifies the folder
    line = (tmp_path / "09" / MANIFEST).read_text().splitlines()[0]
    assert line == f"{_sha(paths[0])}  09.asf"
    assert not [p for p in (tmp_path / "09").iterdir() if p.name.endswith(".tmp")]
    assert len(requests) == 3


def test_second_fetch_downloads_only_what_is_missing(http_mirror, tmp_path: Path) -> None:
    url, requests = http_mirror
    fetch(url, 9, [3], tmp_path, log=lambda _: None)
    requests.clear()
    fetch(url, 9, [3, 8], tmp_path, log=lambda _: None)
    assert requests == ["/09/09_08.amc"]


def test_a_changed_file_is_fetched_again(http_mirror, mirror_dir: Path, tmp_path: Path) -> None:
    url, requests = http_mirror
    fetch(url, 9, [3], tmp_path, log=lambda _: None)
    amc = tmp_path / "09" / "09_03.amc"
    amc.write_bytes(amc.read_bytes()[:-100])  # damaged: no longer matches the manifest
    requests.clear()
    fetch(url, 9, [3], tmp_path, log=lambda _: None)
    assert requests == ["/09/09_03.amc"]
    assert amc.read_bytes() == (mirror_dir / "09" / "09_03.amc").read_bytes()


def test_fetch_from_a_local_folder_mirror(mirror_dir: Path, tmp_path: Path) -> None:
    paths = fetch(str(mirror_dir), "02", [3], tmp_path / "dest", log=lambda _: None)
    assert [p.name for p in paths] == ["02.asf", "02_03.amc"]
    assert paths[1].read_bytes() == (mirror_dir / "02" / "02_03.amc").read_bytes()


def test_missing_trial_is_one_clear_error_and_leaves_nothing(http_mirror, tmp_path: Path) -> None:
    url, _ = http_mirror
    with pytest.raises(InputError, match=r"09_99\.amc.*HTTP 404"):
        fetch(url, 9, [99], tmp_path, log=lambda _: None)
    # all or nothing (issue 23): the ASF fetched before the refusal is not kept either
    assert sorted(p.name for p in (tmp_path / "09").iterdir()) == [f".{MANIFEST}.lock"]


def test_a_file_that_does_not_parse_is_not_kept(mirror_dir: Path, tmp_path: Path) -> None:
    bad = tmp_path / "mirror" / "09"
    bad.mkdir(parents=True)
    (bad / "09.asf").write_bytes((mirror_dir / "09" / "09.asf").read_bytes())
    (bad / "09_03.amc").write_text("<html><body>Not here</body></html>\n")  # a mirror's error page
    with pytest.raises(InputError) as err:
        fetch(str(tmp_path / "mirror"), 9, [3], tmp_path / "dest", log=lambda _: None)
    assert "09_03.amc" in str(err.value)
    assert not (tmp_path / "dest" / "09" / "09_03.amc").exists()
    assert "09_03.amc" not in read_manifest(tmp_path / "dest" / "09")


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_mirror_fails_fast_with_one_line(tmp_path: Path) -> None:
    url = f"http://127.0.0.1:{_closed_port()}/subjects"
    t0 = time.monotonic()
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "mgpipe",
            "fetch",
            "16",
            "15",
            "--mirror",
            url,
            "--dest",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert time.monotonic() - t0 < 20
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith(f"ERROR {url}/16/16.asf: ")
    assert "cmu_mirror" in lines[0] and "local copy" in lines[0]
    assert not list(tmp_path.rglob("*.asf"))


def test_silent_mirror_times_out(tmp_path: Path) -> None:
    """A server that accepts connections but never answers: the short timeout ends the wait."""
    with socket.socket() as listener:
        listener.bind(("127.0.0.1", 0))
        listener.listen(4)  # the kernel completes handshakes; nobody ever reads or answers
        url = f"http://127.0.0.1:{listener.getsockname()[1]}"
        t0 = time.monotonic()
        with pytest.raises(InputError, match="cmu_mirror"):
            fetch(url, 16, [], tmp_path, timeout=0.5, log=lambda _: None)
        assert time.monotonic() - t0 < 10


def test_parallel_fetches_of_one_subject_keep_every_manifest_entry(
    mirror_dir: Path, tmp_path: Path
) -> None:
    fetch(str(mirror_dir), 9, [], tmp_path, log=lambda _: None)
    trials = [1, 2, 3, 4, 5, 6]
    errors: list[BaseException] = []

    def one(t: int) -> None:
        try:
            fetch(str(mirror_dir), 9, [t], tmp_path, log=lambda _: None)
        except BaseException as err:  # noqa: BLE001 — reported below
            errors.append(err)

    threads = [threading.Thread(target=one, args=(t,)) for t in trials]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert set(read_manifest(tmp_path / "09")) == {"09.asf"} | {f"09_{t:02d}.amc" for t in trials}


# ---- issue 23: subject numbers, a hostile mirror, all or nothing


@pytest.mark.parametrize("subject", ["²", "١٦", "𝟏𝟔", "16\u00b2"])
def test_subject_and_trials_are_ascii_digits_checked_before_any_download(
    http_mirror, tmp_path: Path, subject: str
) -> None:
    url, requests = http_mirror
    with pytest.raises(InputError, match=r"^subject: expected a CMU subject number"):
        fetch(url, subject, [15], tmp_path, log=lambda _: None)
    with pytest.raises(InputError, match=r"^trials: expected a CMU trial number"):
        fetch(url, 9, [1, subject], tmp_path, log=lambda _: None)  # the ASF is not fetched first
    assert requests == [] and not list(tmp_path.rglob("*.asf"))


def _serve_once(body) -> tuple[str, threading.Event]:
    """A one-connection HTTP server on 127.0.0.1 whose body is ``body(conn, stop)``."""
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    stop = threading.Event()

    def run() -> None:
        conn, _ = listener.accept()
        with conn, listener:
            conn.recv(65536)
            try:
                body(conn, stop)
            except OSError:
                pass

    threading.Thread(target=run, daemon=True).start()
    return f"http://127.0.0.1:{listener.getsockname()[1]}", stop


def test_a_trickling_mirror_is_bounded_by_the_whole_download_timeout(tmp_path: Path) -> None:
    """One byte every 0.2 s keeps each socket read alive; --timeout bounds the whole file."""

    def trickle(conn, stop) -> None:
        conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Type: text/plain\r\n\r\n")
        for _ in range(50):  # 10 s at most, so that a fetch without the bound fails, not hangs
            if stop.wait(0.2):
                break
            conn.sendall(b"#")

    url, stop = _serve_once(trickle)
    t0 = time.monotonic()
    try:
        with pytest.raises(
            InputError,
            match=r"16\.asf: expected a reachable CMU mirror.*longer than the timeout, 1 s",
        ):
            fetch(url, 16, [], tmp_path, timeout=1.0, log=lambda _: None)
    finally:
        stop.set()
    assert time.monotonic() - t0 < 4
    assert not list(tmp_path.rglob("*.asf")) and not list(tmp_path.rglob("*.tmp"))


@pytest.mark.parametrize("declared", [True, False], ids=["Content-Length", "endless body"])
def test_a_body_beyond_the_size_cap_is_refused(tmp_path: Path, monkeypatch, declared: bool) -> None:
    import mgpipe.io.fetch as fetch_mod

    monkeypatch.setattr(fetch_mod, "MAX_BYTES", 1 << 20)

    def endless(conn, stop) -> None:
        length = b"Content-Length: 5000000000\r\n" if declared else b""
        conn.sendall(b"HTTP/1.0 200 OK\r\n" + length + b"\r\n")
        block = b"x" * 65536
        while not stop.is_set():
            conn.sendall(block)

    url, stop = _serve_once(endless)
    try:
        with pytest.raises(InputError, match=r"16\.asf: expected a CMU file of at most 1\.0 MB"):
            fetch(url, 16, [], tmp_path, timeout=20, log=lambda _: None)
    finally:
        stop.set()
    assert not list(tmp_path.rglob("*.asf"))


def test_a_local_mirror_file_that_is_a_device_is_refused(tmp_path: Path) -> None:
    mirror = tmp_path / "m"
    (mirror / "16").mkdir(parents=True)
    (mirror / "16" / "16.asf").symlink_to("/dev/zero")
    with pytest.raises(InputError, match=r"16\.asf: expected this file on the local mirror, "):
        fetch(str(mirror), 16, [], tmp_path / "r", log=lambda _: None)


def test_a_refusal_at_the_lock_leaves_nothing_fetched(http_mirror, tmp_path: Path) -> None:
    url, requests = http_mirror
    (tmp_path / "09").mkdir()
    (tmp_path / "09" / f".{MANIFEST}.lock").symlink_to(tmp_path / "elsewhere")
    with pytest.raises(InputError, match="symbolic link"):
        fetch(url, 9, [1], tmp_path, log=lambda _: None)
    assert (
        requests == []
        and not list(tmp_path.rglob("*.a*c"))
        and not (tmp_path / "elsewhere").exists()
    )


def test_a_trial_refused_after_others_keeps_none_of_them(mirror_dir: Path, tmp_path: Path) -> None:
    """Trials 1 and 2 download and parse; trial 99 is missing: nothing is put in place."""
    with pytest.raises(InputError, match=r"09_99\.amc"):
        fetch(str(mirror_dir), 9, [1, 2, 99], tmp_path, log=lambda _: None)
    assert sorted(p.name for p in (tmp_path / "09").iterdir()) == [f".{MANIFEST}.lock"]
    fetch(str(mirror_dir), 9, [1, 2], tmp_path, log=lambda _: None)
    assert set(read_manifest(tmp_path / "09")) == {"09.asf", "09_01.amc", "09_02.amc"}
