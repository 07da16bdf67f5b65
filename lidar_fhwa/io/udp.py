"""Live sensor packets from a non-blocking UDP socket: one receiver, one decoder per sensor."""

from __future__ import annotations

import select
import socket
import time
from collections.abc import Mapping
from typing import Self

from .errors import PacketError
from .frame import Frame

# A socket is drained for at most this long per poll, so a flood cannot starve the caller.
MAX_DRAIN_S = 0.05


def bind_udp(host: str, port: int, receive_buffer_bytes: int = 4 * 1024 * 1024) -> socket.socket:
    """A non-blocking UDP socket bound to host:port. Raises PacketError when it cannot be."""
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer_bytes)
        sock.bind((host, port))
    except OSError as err:
        sock.close()
        msg = f'Cannot bind UDP {host!r}:{port!r}: {err}'
        raise PacketError(msg) from err
    sock.setblocking(False)  # noqa: FBT003
    return sock


class UdpPacketReceiver:
    """Bind a socket, feed each payload to the sensor's decoder (`_feed`), return its frames.

    Use as a context manager or call :meth:`close`. ``port=0`` binds an ephemeral port;
    :attr:`port` says which.
    """

    def __init__(self, host: str, port: int, *, receive_buffer_bytes: int) -> None:
        self._socket = bind_udp(host, port, receive_buffer_bytes)

    def _feed(self, stamp_s: float, payload: bytes) -> list[Frame]:
        raise NotImplementedError

    @property
    def dropped(self) -> Mapping[str, int]:
        """Payloads dropped so far, by reason."""
        raise NotImplementedError

    @property
    def port(self) -> int:
        """The bound UDP port."""
        return int(self._socket.getsockname()[1])

    def poll(self, timeout_s: float = 0.0) -> list[Frame]:
        """Wait up to ``timeout_s`` [s] for data, then drain what is queued.

        Returns:
            The frames completed by the packets received.

        """
        frames: list[Frame] = []
        readable, _, _ = select.select([self._socket], [], [], max(timeout_s, 0.0))
        deadline = time.monotonic() + MAX_DRAIN_S
        while readable and time.monotonic() < deadline:
            try:
                payload = self._socket.recv(65535)
            except BlockingIOError:
                break
            frames.extend(self._feed(time.time(), payload))
        return frames

    def close(self) -> None:
        """Close the socket."""
        self._socket.close()

    def __enter__(self) -> Self:
        """Return self."""
        return self

    def __exit__(self, *_: object) -> None:
        """Close the socket."""
        self.close()
