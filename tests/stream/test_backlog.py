"""The server's bound on its send queue (`revi.stream.backlog`), on real loopback TCP: a
frame the peer has taken is delivered; one a peer that stopped reading still holds is
held once it is twice the usual delivery time or half a period past its hand-over."""

import asyncio
import socket

from revi.stream.backlog import SendBacklog


async def _connection(receive_buffer: int):
    """A server-side transport on 127.0.0.1 and the raw client socket it talks to."""
    accepted: asyncio.Future = asyncio.get_running_loop().create_future()

    class Side(asyncio.Protocol):
        def connection_made(self, transport):
            accepted.set_result(transport)

    listener = await asyncio.get_running_loop().create_server(Side, "127.0.0.1", 0)
    client = socket.socket()
    client.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, receive_buffer)
    client.connect(listener.sockets[0].getsockname())
    return listener, client, await accepted


async def _held(payload: int, read: bool) -> tuple:
    listener, client, transport = await _connection(4096)
    try:
        backlog = SendBacklog(transport)
        transport.write(b"x" * payload)
        now = asyncio.get_running_loop().time()
        backlog.mark(now)
        await asyncio.sleep(0.1)
        if read:
            client.setblocking(False)
            got, loop = 0, asyncio.get_running_loop()
            while got < payload:
                got += len(await asyncio.wait_for(loop.sock_recv(client, 65536), 5))
            await asyncio.sleep(0.1)
        period = 1 / 30
        return (
            backlog.held(now + 0.01, period),  # under half a period: never held
            backlog.held(now + 5.0, period),  # 5 s on
            backlog.held(now + 5.0, period=20.0),  # 5 s is under half a 20 s period
            backlog.took,
        )
    finally:
        transport.close()
        client.close()
        listener.close()


def test_a_frame_the_peer_has_not_taken_is_held_once_it_is_old():
    young, old, within_period, took = asyncio.run(_held(4 << 20, read=False))
    assert not young and old and not within_period and not took


def test_a_frame_the_peer_took_is_delivered():
    *held, took = asyncio.run(_held(200_000, read=True))
    assert held == [False, False, False] and len(took) == 1  # its delivery time noted


def test_a_connection_that_is_not_tcp_is_never_held():
    backlog = SendBacklog(None)
    backlog.mark(0.0)
    assert not backlog.held(100.0, 1.0)
