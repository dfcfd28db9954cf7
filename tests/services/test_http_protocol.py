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


def _malformed_answer(port: int) -> bytes:
    with socket.create_connection(("127.0.0.1", port), timeout=30) as sock:
        sock.sendall(b"POST /v1/scans HTTP/1.1\r\nHost: x\r\nContent-Length: abc\r\n\r\n{}")
        answer = b""
        while chunk := sock.recv(65536):
            answer += chunk
    return answer


def test_the_deployments_entry_answers_problems_from_every_worker(tmp_path):
    """`python -m services.api` (the images', compose's and k8s' command) runs the protocol in
    each of its uvicorn worker processes, not uvicorn's plain-text answer."""
    import os
    import subprocess
    import sys
    import urllib.request

    port = free_port()
    log = open(tmp_path / "api.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "services.api", "--host", "127.0.0.1", "--port", str(port),
                             "--workers", "2"], cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT,
                            env={**os.environ, "SPLATSCAN_DATABASE_URL": f"sqlite:///{tmp_path / 'api.db'}",
                                 "SPLATSCAN_STORAGE__ROOT": str(tmp_path / "objects"),
                                 "SPLATSCAN_WORK_DIR": str(tmp_path / "work")})
    try:
        while True:  # until it listens, or until it exits (the failure then shows in its log)
            assert proc.poll() is None, (tmp_path / "api.log").read_text()[-3000:]
            try:
                urllib.request.urlopen(f"http://127.0.0.1:{port}/health", timeout=5).read()
                break
            except OSError:
                time.sleep(0.2)
        for _ in range(4):
            head, _, body = _malformed_answer(port).partition(b"\r\n\r\n")
            assert head.startswith(b"HTTP/1.1 400") and b"application/problem+json" in head.lower(), head
            assert json.loads(body)["status"] == 400
    finally:
        proc.terminate()
        proc.wait(60)
        log.close()
