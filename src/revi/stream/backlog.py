"""What a realtime server has sent that the link has not carried yet: the bound on its
send queue.

A frame that goes out behind frames the link still holds arrives as late as they leave.
When a link narrows, every frame queued behind the first slow one was late: the netns
bandwidth cut (a stream 3x its link) made every frame of the interval late, and the next
interval's manifest waited behind them. So before it makes a frame, the server asks
whether the link still holds one that was due long ago, and if so drops the new frame
(counted, never queued): the queue stays about one frame long, and the frame after the
link drains goes out at once (on the split the client moved to, if it moved).

"Long ago" is twice the time the link took to deliver the recent frames (the median of
the last `RECENT`, from hand-over to the last byte acknowledged, polled every few ms), or
half a frame period if that is longer: a link that delivers frames in 0.2 s (the 2x link
before the cut) or 0.13 s (100 +- 50 ms of jitter) is full when one is still in it 0.4 or
0.25 s after it was handed over. TCP's own retransmission timeout would not do: it grows
with the queueing a link already had (about 1 s on that 2x link), and a cut went unseen
for 2 s. From hand-over, not from the frame's due time: a receiver delays its ACK (a
frame a loopback peer read at once was acknowledged 24-31 ms after it was handed over,
at most 50), and a frame handed over 50 ms into an 83 ms period (12 fps) was still
unacknowledged when the next was due, counted as held, and the next one dropped: every
frame dropped in the live pairs (1-2 a session, the plain full cloud's too) was one.
The bytes come from the kernel: TCP_INFO's bytes acknowledged and the socket's unsent and
unacknowledged bytes (SIOCOUTQ), plus what the event loop still buffers. Where the
transport is not TCP (or the platform has no TCP_INFO), nothing is ever held.
"""

from __future__ import annotations

import asyncio
import contextlib
import fcntl
import socket
import statistics
import struct
import termios
from collections import deque

# struct tcp_info (linux/tcp.h): u64 tcpi_bytes_acked at byte 120.
_BYTES_ACKED, _TCP_INFO_SIZE = 120, 128
RECENT = 16  # frames whose delivery times set the bound
POLL, IDLE = 0.005, 0.05  # seconds between looks at the acknowledgements: while a frame
# is in the link, and while none is


class SendBacklog:
    def __init__(self, transport) -> None:
        """`transport`: the connection's asyncio transport (aiohttp's `request.transport`)."""
        self.transport = transport
        self.sock = transport.get_extra_info("socket") if transport is not None else None
        tcp = self.sock is not None and self.sock.type == socket.SOCK_STREAM
        if not (tcp and self.sock.family in (socket.AF_INET, socket.AF_INET6)):
            self.sock = None
        # The frames in the link: (handed over, every byte handed over by then).
        self.sent: deque[tuple[float, int]] = deque()
        self.took: deque[float] = deque(maxlen=RECENT)  # seconds each took to be delivered

    def _acked(self) -> int | None:
        """The bytes acknowledged so far; None: no TCP connection (any more)."""
        if self.sock is None or not hasattr(socket, "TCP_INFO"):
            return None
        try:
            raw = self.sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_INFO, _TCP_INFO_SIZE)
        except OSError:
            return None
        if len(raw) < _TCP_INFO_SIZE:
            return None
        return struct.unpack_from("Q", raw, _BYTES_ACKED)[0]

    def _handed(self, acked: int) -> int:
        """Every byte handed to the connection so far: those acknowledged, those the
        kernel holds (unsent or unacknowledged) and those the event loop buffers."""
        queued = fcntl.ioctl(self.sock.fileno(), termios.TIOCOUTQ, b"\0" * 4)
        return acked + struct.unpack("i", queued)[0] + self.transport.get_write_buffer_size()

    def mark(self, now: float) -> None:
        """A frame was handed over at `now`."""
        acked = self._acked()
        if acked is not None:
            with contextlib.suppress(OSError):
                self.sent.append((now, self._handed(acked)))

    def poll(self, now: float) -> None:
        """The frames delivered by `now` leave the link, their delivery times noted."""
        acked = self._acked()
        while acked is not None and self.sent and self.sent[0][1] <= acked:
            handed, _ = self.sent.popleft()
            self.took.append(now - handed)

    def held(self, now: float, period: float) -> bool:
        """Whether the link still holds a frame handed over longer ago than twice the
        usual delivery time, or half of `period` (the frame period) if that is longer."""
        self.poll(now)
        if not self.sent:
            return False
        usual = statistics.median(self.took) if self.took else 0.0
        return now - self.sent[0][0] >= max(2 * usual, period / 2)

    async def watch(self) -> None:
        """Poll the acknowledgements for good (cancel it): often while a frame is in the
        link, so that its delivery time is known to a few ms."""
        loop = asyncio.get_running_loop()
        while True:
            self.poll(loop.time())
            await asyncio.sleep(POLL if self.sent else IDLE)
