"""MAVLink transport over pymavlink: opening a link safely, sending, and receiving without blocking.

URLs are pymavlink's (``udpin:HOST:PORT`` listens, ``udpout:HOST:PORT`` sends to a listener,
``tcp:``/``tcpin:``), plus ``serial:DEVICE[:BAUD]`` for a UART (pymavlink itself takes the device path
and a ``baud`` argument). A *listening* URL must use a loopback address unless remote access is allowed
explicitly (``bridge.allow_remote``): a socket open to the network accepts a vehicle state or a deck
pose from anyone. The link always speaks MAVLink 2 with the ``common`` dialect (ODOMETRY, id 331, only
exists in MAVLink 2).

MAVLink 2 signing: with a key (:func:`read_signing_key`: a file holding 32 bytes, raw or as 64 hex
digits; never on the command line) every packet sent is signed and every packet received must carry a
valid signature; unsigned packets and wrong signatures are dropped and counted in
:attr:`MavlinkLink.rejected` (pymavlink's ``setup_signing``).

pymavlink is imported on the first :func:`open_link`, never at import time.
"""

from __future__ import annotations

import ipaddress
import logging
import os
import select
import socket
from collections.abc import Iterator
from typing import Any

from rvhmpc.errors import ConfigError, RvhmpcError

__all__ = [
    "MavlinkLink",
    "MissingDependencyError",
    "check_listen_url",
    "mavlink_module",
    "open_link",
    "read_signing_key",
]

logger = logging.getLogger(__name__)

_INSTALL_HINT = 'pymavlink is required to talk MAVLink: pip install "rvhmpc[fly]"'
_LISTENING = ("udpin:", "tcpin:")
_KNOWN = ("udpin:", "udpout:", "udpbcast:", "tcp:", "tcpin:", "serial:")


class MissingDependencyError(RvhmpcError, ImportError):
    """An optional dependency of the bridge is not installed (the message says which extra to install)."""


def mavlink_module() -> Any:
    """pymavlink's MAVLink 2 ``common`` dialect module (message classes and constants)."""
    return _mavutil().mavlink


def _mavutil() -> Any:
    os.environ["MAVLINK20"] = "1"  # pymavlink picks the wire version from the environment
    try:
        from pymavlink import mavutil
    except ImportError as exc:  # pragma: no cover - the extra is installed in CI
        raise MissingDependencyError(_INSTALL_HINT) from exc
    if (
        getattr(mavutil, "current_dialect", None) != "common"
        or mavutil.mavlink.WIRE_PROTOCOL_VERSION != "2.0"
    ):
        mavutil.set_dialect("common")
    return mavutil


def _is_loopback(host: str) -> bool:
    if host in ("localhost", ""):
        return host == "localhost"
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        try:
            return ipaddress.ip_address(socket.gethostbyname(host)).is_loopback
        except OSError:
            return False


def check_listen_url(url: str, option: str, allow_remote: bool) -> None:
    """Refuse a malformed URL, or a listening one on a non-loopback address unless ``allow_remote``.

    Raises
    ------
    ConfigError
        Naming ``option`` and the fix.
    """
    if not url.startswith(_KNOWN):
        raise ConfigError(
            f"{option}: {url!r} is not a MAVLink URL; use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
            "or serial:DEVICE:BAUD"
        )
    if url.startswith("serial:"):
        return
    rest = url.split(":", 1)[1]
    host, _, port = rest.rpartition(":")
    if not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(
            f"{option}: {url!r} needs HOST:PORT with a port in 1-65535, e.g. udpin:127.0.0.1:14540"
        )
    if url.startswith(_LISTENING) and not allow_remote and not _is_loopback(host):
        raise ConfigError(
            f"{option}: {url!r} would listen on {host}, reachable from the network; listen on 127.0.0.1, or "
            "set bridge.allow_remote = true in the config if the vehicle is on another machine"
        )


class MavlinkLink:
    """A pymavlink connection with non-blocking receive and a waitable file descriptor.

    Parameters
    ----------
    conn : pymavlink ``mavfile``
        An open connection (see :func:`open_link`).
    url : str
    """

    def __init__(self, conn: Any, url: str, signing_key: bytes | None = None) -> None:
        self.conn = conn
        self.url = url
        self.mavlink = mavlink_module()
        self.signed = signing_key is not None
        self.rejected = 0
        """Packets dropped for a missing or wrong signature (signed links only)."""
        if signing_key is not None:
            conn.setup_signing(signing_key, sign_outgoing=True, allow_unsigned_callback=_refuse_unsigned)

    @property
    def mav(self) -> Any:
        """The encoder of this link (``link.mav.heartbeat_send(...)``, ``link.mav.send(msg)``)."""
        return self.conn.mav

    def encoder(self, source_system: int, source_component: int) -> Any:
        """A second encoder writing to this link with another source id (e.g. a mocap system)."""
        enc = self.mavlink.MAVLink(self.conn, srcSystem=source_system, srcComponent=source_component)
        if self.signed:
            enc.signing = self.conn.mav.signing  # the same key, timestamps and link id
        return enc

    def messages(self, limit: int = 10000) -> Iterator[Any]:
        """Every message already received, without blocking (bad data skipped)."""
        for _ in range(limit):
            msg = self.conn.recv_msg()
            if msg is None:
                return
            if msg.get_type() == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")):
                    self.rejected += 1
                continue
            yield msg

    def wait(self, timeout: float) -> bool:
        """Block up to ``timeout`` [s] until data is readable; True if it is."""
        fd = getattr(self.conn, "fd", None)
        if fd is None:  # pragma: no cover - serial ports on some platforms
            return True
        try:
            readable, _, _ = select.select([fd], [], [], max(0.0, timeout))
        except (OSError, ValueError):
            return False
        return bool(readable)

    def close(self) -> None:
        try:
            self.conn.close()
        except Exception:  # pragma: no cover - closing a dead socket
            logger.debug("closing %s failed", self.url, exc_info=True)


def _refuse_unsigned(mav: Any, msg_id: int) -> bool:
    return False  # counted by pymavlink (reject_count), dropped as BAD_DATA


def read_signing_key(path: str | os.PathLike, field: str) -> bytes:
    """The 32-byte MAVLink 2 signing key in the file ``path`` (raw bytes or 64 hex digits).

    Raises
    ------
    ConfigError
        Naming ``field`` (e.g. ``bridge.signing_key``): unreadable, or not a 32-byte key.
    """
    try:
        data = open(path, "rb").read()  # noqa: SIM115 - a small file read at once
    except OSError as exc:
        raise ConfigError(f"{field}: cannot read the signing key file {str(path)!r}: {exc}") from None
    text = data.strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text.decode("ascii"))
        except (UnicodeDecodeError, ValueError):
            pass
    if len(data) == 32:
        return data
    raise ConfigError(
        f"{field}: {str(path)!r} holds {len(data)} bytes; a MAVLink 2 key is 32 bytes (raw) or 64 hex "
        'digits, e.g. python -c "import secrets; print(secrets.token_hex(32))" > key'
    )


def open_link(
    url: str,
    source_system: int,
    source_component: int,
    *,
    option: str = "--connect",
    allow_remote: bool = False,
    signing_key: bytes | None = None,
) -> MavlinkLink:
    """Open a MAVLink 2 link (see the module docstring for the URLs).

    signing_key : bytes, optional
        Sign and require signatures (module docstring).

    Raises
    ------
    ConfigError
        Bad or unsafe URL (naming ``option``), or the port cannot be opened.
    """
    check_listen_url(url, option, allow_remote)
    mavutil = _mavutil()
    try:
        if url.startswith("serial:"):
            device, _, baud = url[len("serial:") :].partition(":")
            if baud and not baud.isdigit():
                raise ConfigError(
                    f"{option}: baud rate {baud!r} is not a number (serial:/dev/ttyAMA0:921600)"
                )
            conn = mavutil.mavlink_connection(
                device,
                baud=int(baud or 921600),
                source_system=source_system,
                source_component=source_component,
            )
        else:
            conn = mavutil.mavlink_connection(
                url, source_system=source_system, source_component=source_component
            )
    except OSError as exc:
        raise ConfigError(f"{option}: cannot open {url!r}: {exc}") from None
    logger.info(
        "MAVLink link %s open (MAVLink 2%s, system %d component %d)",
        url,
        ", signed" if signing_key is not None else "",
        source_system,
        source_component,
    )
    return MavlinkLink(conn, url, signing_key)
