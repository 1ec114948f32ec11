"""The launcher's check that its router's port is free: what Zenoh could listen on passes, a listener refuses."""

from __future__ import annotations

import os
import socket
import time

import pytest

from comms.launcher import check_port_free
from hrt.errors import UserInputError


def test_a_port_another_socket_listens_on_is_named():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(UserInputError, match=f"--listen tcp/127.0.0.1:{port}: the port is already taken"):
            check_port_free(f"tcp/127.0.0.1:{port}")


@pytest.mark.skipif(os.name != "posix", reason="TIME_WAIT reuse is the POSIX SO_REUSEADDR rule")
def test_a_port_whose_last_connection_lingers_in_time_wait_is_free():
    # a mission that just ended: its router closed its connections first, so they wait out TIME_WAIT on its port
    listener = socket.socket()
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    port = listener.getsockname()[1]
    client = socket.create_connection(("127.0.0.1", port))
    accepted, _ = listener.accept()
    accepted.close()  # the server's side closes first: TIME_WAIT is on the listening port's side
    time.sleep(0.05)
    client.close()
    listener.close()
    with socket.socket() as plain, pytest.raises(OSError):
        plain.bind(("127.0.0.1", port))  # the case: a plain bind is refused (else this test shows nothing)
    check_port_free(f"tcp/127.0.0.1:{port}")
