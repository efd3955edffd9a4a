"""Shared secrets for binpick's two HTTP endpoints: the planning service and a remote cell.

Both take their token the same way, so that it never has to appear on a command line (where
``ps`` shows it to every local user): from an environment variable (``BINPICK_TOKEN`` for
``binpick serve``, ``BINPICK_CELL_TOKEN`` for a remote cell) or from a file named by the same
variable with ``_FILE`` appended (its first line; the file should be readable by its owner only).
A client sends it as ``Authorization: Bearer TOKEN``.  Neither endpoint speaks TLS: across a
network, put a reverse proxy that terminates TLS in front of it.
"""

from __future__ import annotations

import hmac
import ipaddress
import os
import socket
from pathlib import Path

from .errors import ConfigError, MissingFileError

__all__ = ["token_from_env", "read_token_file", "token_matches", "is_loopback", "bearer"]

MIN_TOKEN_CHARS = 16
"""A shorter shared secret is refused: it can be guessed over a network."""


def read_token_file(path: str | Path) -> str:
    """The token in the first line of ``path`` (surrounding white space removed)."""
    path = Path(path)
    if not path.is_file():
        raise MissingFileError(f"token file {path} does not exist")
    lines = path.read_text(errors="replace").splitlines()
    return _checked(lines[0].strip() if lines else "", str(path))


def token_from_env(variable: str) -> str | None:
    """The token in ``$variable``, else in the file named by ``$variable_FILE``, else None."""
    value = os.environ.get(variable)
    if value is not None:
        return _checked(value.strip(), f"${variable}")
    file = os.environ.get(f"{variable}_FILE")
    return read_token_file(file) if file else None


def _checked(token: str, source: str) -> str:
    if len(token) < MIN_TOKEN_CHARS:
        raise ConfigError(
            f"the token from {source} has {len(token)} characters; use at least {MIN_TOKEN_CHARS} "
            "(e.g. python -c 'import secrets; print(secrets.token_urlsafe())')"
        )
    return token


def bearer(token: str) -> dict[str, str]:
    """The request header that carries ``token``."""
    return {"Authorization": f"Bearer {token}"}


def token_matches(authorization: str | None, token: str) -> bool:
    """Whether an ``Authorization`` header value carries ``token`` (compared in constant time)."""
    given = (authorization or "").removeprefix("Bearer ").strip()
    return hmac.compare_digest(given.encode(), token.encode())


def is_loopback(host: str) -> bool:
    """Whether binding ``host`` keeps a server reachable from this machine only (every address
    the name resolves to is a loopback one)."""
    if not host:  # "" binds every interface
        return False
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        pass
    try:
        addresses = {info[4][0] for info in socket.getaddrinfo(host, None)}
    except OSError:
        return False
    return bool(addresses) and all(ipaddress.ip_address(a.split("%")[0]).is_loopback for a in addresses)
