"""The operator link's shared key: commands are signed with HMAC-SHA256, statuses are not.

Who may *command* the robot is what matters; anyone on the machine may *watch*
(statuses and the state stream carry no secret and stay on loopback by
default). So every command message carries three fields besides its own:

- ``t``: the sender's clock, Unix time [s];
- ``nonce``: a random string, new for every message;
- ``mac``: hex HMAC-SHA256 under the shared key of the message without ``mac``,
  serialized canonically (:func:`canonical`: sorted keys, no spaces).

The robot (:class:`Verifier`) rejects a message without ``mac``, with a wrong one,
with ``t`` more than ``window`` seconds from its own clock, or whose nonce it has
already seen within the window (a replay). The key never travels: a listener on
the link learns neither the key nor a command it could replay later.

The key is a file of one line (at least :data:`MIN_KEY_CHARS` characters) readable
only by its owner, like an SSH key. By default it is ``teleop.key`` in this user's
private run directory (:func:`default_key_file`), created with a random key by the
first run that needs it, so that a robot and a console started by the same user on
one machine agree without setup; an operator station on another machine gets a copy.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import os
import secrets
import stat
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from conductor.errors import ConfigError
from conductor.rundir import registry_dir

#: Fields of a signed message that belong to the signature, not to the command.
AUTH_FIELDS = ("t", "nonce", "mac")
#: Shortest key accepted [characters].
MIN_KEY_CHARS = 16


def default_key_file() -> Path:
    """``teleop.key`` beside this user's registry of live runs (a 0700 directory)."""
    return registry_dir().parent / "teleop.key"


def load_key(path: str | Path | None, *, create: bool = False) -> bytes:
    """The shared key in ``path`` (None: :func:`default_key_file`).

    Args:
        path: key file.
        create: write a new random key (mode 0600) when the file does not exist.

    Raises:
        ConfigError: ``"<file>: ..."``: missing, unreadable, readable by others, or too short.
    """
    file = Path(path) if path is not None else default_key_file()
    if create and not file.exists():
        file.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        fd = os.open(file, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as out:
            out.write(secrets.token_hex(24) + "\n")
    try:
        mode = file.stat().st_mode
        text = file.read_text().strip()
    except FileNotFoundError:
        raise ConfigError(f"{file}: teleop key file not found (write a key of at least {MIN_KEY_CHARS} "
                          "characters into it, mode 0600)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{file}: cannot read the teleop key: {exc}") from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ConfigError(f"{file}: the teleop key is readable by others (mode {stat.S_IMODE(mode):04o}); "
                          f"chmod 600 {file}")
    if len(text) < MIN_KEY_CHARS:
        raise ConfigError(f"{file}: the teleop key has {len(text)} characters, fewer than {MIN_KEY_CHARS}")
    return text.encode()


def canonical(message: Mapping[str, Any]) -> bytes:
    """The bytes a MAC covers: JSON with sorted keys and no spaces."""
    return json.dumps(message, sort_keys=True, separators=(",", ":")).encode()


def sign(key: bytes, command: Mapping[str, Any], now: float | None = None) -> dict[str, Any]:
    """``command`` with ``t``, a fresh ``nonce`` and its ``mac`` (the operator side)."""
    message = {**command, "t": time.time() if now is None else now, "nonce": secrets.token_hex(8)}
    message["mac"] = hmac.new(key, canonical(message), hashlib.sha256).hexdigest()
    return message


class Verifier:
    """Checks signed messages (the robot side) and remembers their nonces for one window.

    Args:
        key: the shared key.
        window: largest difference between the sender's ``t`` and this clock [s].
    """

    def __init__(self, key: bytes, window: float):
        self.key = key
        self.window = window
        self._seen: dict[str, float] = {}

    def check(self, message: Mapping[str, Any], now: float | None = None) -> dict[str, Any]:
        """The message without its auth fields, if it is signed, fresh and new.

        Raises:
            ConfigError: ``"auth: ..."`` saying what was wrong (never the key).
        """
        now = time.time() if now is None else now
        mac, sent, nonce = message.get("mac"), message.get("t"), message.get("nonce")
        if mac is None:
            raise ConfigError("auth: the command is not signed (no mac field; commands need the shared key)")
        if not isinstance(mac, str) or not isinstance(nonce, str) or isinstance(sent, bool) \
                or not isinstance(sent, (int, float)):
            raise ConfigError("auth: mac and nonce must be strings and t a number")
        body = {k: v for k, v in message.items() if k != "mac"}
        expected = hmac.new(self.key, canonical(body), hashlib.sha256).hexdigest()
        if not hmac.compare_digest(mac, expected):
            raise ConfigError("auth: wrong mac (not signed with this robot's key, or altered)")
        if abs(now - sent) > self.window:
            raise ConfigError(f"auth: stale command (t is {now - sent:+.1f} s from the robot's clock; "
                              f"window {self.window:g} s)")
        self._seen = {n: t for n, t in self._seen.items() if now - t <= 2 * self.window}
        if nonce in self._seen:
            raise ConfigError("auth: replayed command (its nonce was already used)")
        self._seen[nonce] = now
        return {k: v for k, v in message.items() if k not in AUTH_FIELDS}
