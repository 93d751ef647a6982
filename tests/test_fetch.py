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
    assert sorted(p.name for p in (tmp_path / "09").iterdir() if not p.name.startswith(".")) == [
        "09.asf",
        MANIFEST,
    ]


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
