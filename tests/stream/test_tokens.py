"""Where the session token comes from, and the warning when there is none off loopback."""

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
    assert open_warning(ServerConfig(tmp_path, "0.0.0.0", token="t")) is None
