"""``HOST[:PORT]`` endpoint strings of the command line (robot and client addresses)."""

from __future__ import annotations

from lbrtrack.errors import ParameterError


def parse_address(text: str, default_port: int | None, option: str) -> tuple[str, int | None]:
    """``HOST`` or ``HOST:PORT`` -> (host, port or ``default_port``); errors name ``option``."""
    host, sep, port = text.rpartition(":")
    if not sep:
        return text, default_port
    if not host:
        raise ParameterError(f"{option} {text!r}: expected HOST or HOST:PORT")
    try:
        value = int(port)
    except ValueError:
        raise ParameterError(f"{option} {text!r}: port {port!r} is not an integer") from None
    if not 1 <= value <= 65535:
        raise ParameterError(f"{option} {text!r}: port must be in 1..65535")
    return host, value
