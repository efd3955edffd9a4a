"""Shared secrets for the service and the remote cell: from the environment or a file, never short."""

import pytest

from binpick.auth import bearer, is_loopback, read_token_file, token_from_env, token_matches
from binpick.errors import ConfigError, MissingFileError


def test_a_token_comes_from_the_variable_or_the_file_it_names(tmp_path, monkeypatch):
    monkeypatch.delenv("SOME_TOKEN", raising=False)
    monkeypatch.delenv("SOME_TOKEN_FILE", raising=False)
    assert token_from_env("SOME_TOKEN") is None
    (tmp_path / "token").write_text("  from-a-file-0123456789\nsecond line ignored\n")
    monkeypatch.setenv("SOME_TOKEN_FILE", str(tmp_path / "token"))
    assert token_from_env("SOME_TOKEN") == "from-a-file-0123456789"
    monkeypatch.setenv("SOME_TOKEN", "from-the-variable-0123")  # the variable wins over the file
    assert token_from_env("SOME_TOKEN") == "from-the-variable-0123"


@pytest.mark.parametrize("content", ["", "short", "\n"])
def test_a_short_or_empty_token_is_refused_naming_its_source(tmp_path, content):
    (tmp_path / "token").write_text(content)
    with pytest.raises(ConfigError, match=f"token from {tmp_path / 'token'} has .* characters"):
        read_token_file(tmp_path / "token")
    with pytest.raises(MissingFileError, match="does not exist"):
        read_token_file(tmp_path / "absent")


def test_a_header_matches_only_its_token_and_loopback_is_told_from_the_network():
    token = "a-shared-secret-of-length"
    assert token_matches(bearer(token)["Authorization"], token)
    assert not token_matches(None, token) and not token_matches("Bearer a-shared-secret-of-lengtX", token)
    assert is_loopback("127.0.0.1") and is_loopback("localhost") and is_loopback("::1")
    assert not is_loopback("0.0.0.0") and not is_loopback("") and not is_loopback("192.168.1.20")
