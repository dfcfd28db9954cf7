"""A request uvicorn's parser refuses is answered as problem details by the protocol
``splatscan serve`` runs (services/api/http_protocol.py), on httptools and on h11."""

import json
import socket
import threading
import time

import pytest

from fixtures import free_port
from services.api import http_protocol


def _serve(protocol_class):
    import uvicorn

    async def app(scope, receive, send):  # never reached by a malformed request
        await send({"type": "http.response.start", "status": 200, "headers": []})
        await send({"type": "http.response.body", "body": b"ok"})

    port = free_port()
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, http=protocol_class, log_level="error",
                                           lifespan="off"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not server.started and time.monotonic() < deadline:
        time.sleep(0.05)
    return server, thread, port


@pytest.mark.parametrize("kind", ["httptools", "h11"])
def test_a_bad_content_length_is_a_problem(kind):
    protocol = http_protocol.protocol() if kind == "httptools" else http_protocol._h11()
    server, thread, port = _serve(protocol)
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
            sock.sendall(b"POST /v1/scans HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n{}")
            answer = b""
            while chunk := sock.recv(65536):
                answer += chunk
    finally:
        server.should_exit = True
        thread.join(10)
    head, _, body = answer.partition(b"\r\n\r\n")
    assert head.startswith(b"HTTP/1.1 400"), answer
    assert b"application/problem+json" in head.lower(), head
    doc = json.loads(body)
    assert doc["status"] == 400 and doc["detail"].startswith("malformed HTTP request"), doc
