"""sd_notify without a dependency: READY=1, WATCHDOG=1 and STOPPING=1 over $NOTIFY_SOCKET (an AF_UNIX datagram
socket; a leading '@' names the abstract namespace). With WATCHDOG_USEC set, the service manager restarts or kills
serve when the decide loop stops petting it for that long; serve pets at half that period, and only while its
output is not withheld (docs/SERVE.md, deploy/)."""
from __future__ import annotations

import os
import socket


class SdNotify:
    def __init__(self, address: str | None, watchdog_usec: int | None):
        self.address = address
        self.period_ns = watchdog_usec * 1000 // 2 if watchdog_usec else None
        self._next = 0
        self._sock = None
        if address:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self._sock.setblocking(False)
        self.sent = 0
        self.errors = 0

    @staticmethod
    def from_environment(env=os.environ) -> "SdNotify":
        address = env.get("NOTIFY_SOCKET") or None
        usec = env.get("WATCHDOG_USEC")
        pid = env.get("WATCHDOG_PID")
        watchdog = int(usec) if usec and usec.isdigit() and int(usec) > 0 else None
        if pid and pid.isdigit() and int(pid) != os.getpid():
            watchdog = None                    # the watchdog is meant for another process
        return SdNotify(address, watchdog)

    def _target(self):
        a = self.address
        return "\0" + a[1:] if a.startswith("@") else a

    def send(self, text: str) -> bool:
        if self._sock is None:
            return False
        try:
            self._sock.sendto(text.encode(), self._target())
            self.sent += 1
            return True
        except OSError:
            self.errors += 1
            return False

    def watchdog_due(self, now_ns: int) -> bool:
        if self.period_ns is None or now_ns < self._next:
            return False
        self._next = now_ns + self.period_ns
        return True
