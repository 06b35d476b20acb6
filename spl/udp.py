"""UDP sockets for the GameController's packets, kept on loopback unless a user names an address.

Broadcasts go to `DEFAULT_BROADCAST` (the loopback broadcast 127.255.255.255, received by sockets
bound to 0.0.0.0 or 127.0.0.1 on this machine); 255.255.255.255 is refused (it leaves through the
external interface here): a real field names its own subnet's broadcast address.
"""

from __future__ import annotations

import ipaddress
import socket

DEFAULT_BROADCAST = "127.255.255.255"


def check_udp_address(address: str) -> str:
    try:
        ip = ipaddress.IPv4Address(address)
    except ValueError:
        raise ValueError(f"--udp-address must be an IPv4 address, got {address!r}") from None
    if ip == ipaddress.IPv4Address("255.255.255.255"):
        raise ValueError("--udp-address 255.255.255.255 would leave this machine: use 127.255.255.255 or the field subnet's broadcast address")
    return address


def check_port(port: int, what: str = "port") -> int:
    if not 1 <= int(port) <= 65535:
        raise ValueError(f"{what} must be 1..65535, got {port}")
    return int(port)


def sender(broadcast: bool = True) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    if broadcast:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
    return s


def receiver(port: int, host: str = "0.0.0.0") -> socket.socket:
    """A non-blocking socket on `port` that several processes of this machine may share
    (each receives every broadcast). OSError when the port cannot be had."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    if hasattr(socket, "SO_REUSEPORT"):
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEPORT, 1)
    s.bind((host, port))
    s.setblocking(False)
    return s


def drain(sock: socket.socket, limit: int = 1000) -> list[tuple[bytes, tuple[str, int]]]:
    """Every datagram waiting on a non-blocking socket (at most `limit`)."""
    out = []
    for _ in range(limit):
        try:
            out.append(sock.recvfrom(2048))
        except (BlockingIOError, InterruptedError):
            break
        except OSError:
            break
    return out
