"""uvicorn's HTTP protocol with one change: a request its parser refuses (``Content-Length:
abc``, a malformed request line) is answered 400 as problem details like every other error
of the API, instead of uvicorn's plain text. ``splatscan serve`` runs it (``protocol()``), and
so does ``python -m services.api``, the deployments' command (uvicorn's own command line takes
only its own protocol names)."""

from __future__ import annotations

import json

from services.api.problems import MEDIA_TYPE, problem


def _body(msg: str) -> bytes:
    return json.dumps(problem(400, f"malformed HTTP request: {msg}")).encode()


def protocol():
    """The protocol class for ``uvicorn.run(http=…)``: httptools' when installed, else h11's."""
    try:
        from uvicorn.protocols.http.httptools_impl import HttpToolsProtocol
    except ImportError:
        return _h11()

    class ProblemHttpToolsProtocol(HttpToolsProtocol):
        def send_400_response(self, msg: str) -> None:
            body = _body(msg)
            head = [b"HTTP/1.1 400 Bad Request\r\n"]
            head += [name + b": " + value + b"\r\n" for name, value in self.server_state.default_headers]
            head += [b"content-type: " + MEDIA_TYPE.encode() + b"\r\n",
                     b"content-length: " + str(len(body)).encode() + b"\r\n", b"connection: close\r\n", b"\r\n"]
            self.transport.write(b"".join(head) + body)
            self.transport.close()

    return ProblemHttpToolsProtocol


def _h11():
    import h11
    from uvicorn.protocols.http.h11_impl import H11Protocol

    class ProblemH11Protocol(H11Protocol):
        def send_400_response(self, msg: str) -> None:
            body = _body(msg)
            headers = [(b"content-type", MEDIA_TYPE.encode()), (b"content-length", str(len(body)).encode()),
                       (b"connection", b"close")]
            for event in (h11.Response(status_code=400, headers=headers, reason=b"Bad Request"), h11.Data(data=body),
                          h11.EndOfMessage()):
                self.transport.write(self.conn.send(event))
            self.transport.close()

    return ProblemH11Protocol


# ``services.api.http_protocol:Protocol``: the import string uvicorn's config takes, so that
# every worker process of ``python -m services.api --workers N`` runs it too
Protocol = protocol()
