"""Where the session token comes from, and the warning when there is none off loopback."""

import contextlib
import math
import socket
import threading
import time
from urllib.parse import urlparse

import pytest
import typer

from revi.cli.stream import TOKEN_ENV, session_token
from revi.stream.server import ServerConfig, open_warning


def test_the_token_comes_from_a_file_or_the_environment(tmp_path, monkeypatch):
    monkeypatch.delenv(TOKEN_ENV, raising=False)
    assert session_token(None, None) is None
    path = tmp_path / "token"
    path.write_text("s3cret\n")
    assert session_token(None, path) == "s3cret"  # not on the command line: not in ps
    monkeypatch.setenv(TOKEN_ENV, "from-env")
    assert session_token(None, None) == "from-env"
    assert session_token("given", None) == "given"
    with pytest.raises(typer.BadParameter, match="not both"):
        session_token("given", path)
    with pytest.raises(typer.BadParameter, match="cannot read"):
        session_token(None, tmp_path / "missing")
    (tmp_path / "empty").write_text("\n")
    with pytest.raises(typer.BadParameter, match="holds no token"):
        session_token(None, tmp_path / "empty")


def test_serving_off_loopback_without_a_token_is_warned(tmp_path):
    assert open_warning(ServerConfig(tmp_path, "127.0.0.1")) is None
    assert "without a token" in open_warning(ServerConfig(tmp_path, "0.0.0.0"))
    assert "without a token" not in open_warning(ServerConfig(tmp_path, "0.0.0.0", token="t"))


def test_a_token_off_loopback_without_tls_is_warned(tmp_path):
    config = ServerConfig(tmp_path, "0.0.0.0", token="s3cret")
    assert "without TLS" in open_warning(config)
    tls = ServerConfig(tmp_path, "0.0.0.0", token="s3cret", cert=tmp_path / "c", key=tmp_path / "k")
    assert open_warning(tls) is None


def _self_signed(folder):
    """A certificate for 127.0.0.1 and its key, made by openssl."""
    import subprocess

    cert, key = folder / "cert.pem", folder / "key.pem"
    subprocess.run(
        ["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
         "-subj", "/CN=127.0.0.1", "-addext", "subjectAltName=IP:127.0.0.1",
         "-keyout", str(key), "-out", str(cert)],
        check=True, capture_output=True,
    )  # fmt: skip
    return cert, key


def test_a_tls_server_streams_to_a_client_that_trusts_its_certificate(stream_scene, tmp_path):
    from revi.stream.client import PlayOptions
    from revi.stream.play import play
    from revi.stream.wire import StreamError

    from .conftest import start_server

    cert, key = _self_signed(tmp_path)
    server, url = start_server(stream_scene, "--crf", "30", "--cert", cert, "--key", key)
    try:
        assert url.startswith("wss://127.0.0.1:")
        silent = _silent_for(urlparse(url).port)  # beside the sessions below
        options = PlayOptions("client-background", 0.5)
        with pytest.raises(StreamError, match="certificate is not trusted.*--cafile"):
            play(url, stream_scene, tmp_path / "untrusted", options)
        summary = play(url, stream_scene, tmp_path / "play", options, cafile=cert)
        assert summary.frames == 16 and summary.late_frames == 0
        silent.join(60)
    finally:
        server.terminate()
        server.wait(timeout=10)
    # A TCP connection that never sends its ClientHello is closed at the header
    # timeout (10 s), not asyncio's TLS default of 60 s.
    assert 5.0 < silent.held < 20.0, silent.held


def _silent_for(port: int) -> threading.Thread:
    """A thread holding a TCP connection that says nothing; `.held`: seconds until the
    server closed it."""

    def hold() -> None:
        with socket.create_connection(("127.0.0.1", port)) as s:
            s.settimeout(90)
            start = time.perf_counter()
            with contextlib.suppress(OSError):
                s.recv(1)
            thread.held = time.perf_counter() - start

    thread = threading.Thread(target=hold, daemon=True)
    thread.held = math.inf
    thread.start()
    return thread
