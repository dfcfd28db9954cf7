"""What jobs show clients carries no server paths or host names: stage summaries, progress
messages, errors and the reproducibility record are written by workers for the server's own
logs and files (``{"scan": "/var/lib/splatscan/work/scans/<id>/scan"}``, a model folder, a
database host in a transient error), so the API (and the events and result files workers
publish) rewrite them at the boundary:

- a path inside a worker's copy of a scan becomes scan-relative (``images/f0_c1.png``, ``.``
  for the scan itself); one inside a job's result directory ``result/…`` (the names of the
  result archive);
- any other absolute path becomes its last component (``/models/owlv2`` → ``owlv2``), except
  this API's own routes (``/v1/…``);
- URL hosts, ``host:port``, IPv4 addresses and the host names this server is configured with
  (``register_hosts``) become ``<host>``."""

from __future__ import annotations

import re
import socket
from typing import Any
from urllib.parse import urlsplit

HOST = "<host>"
_PATH_CHARS = r"[^\s'\"`,;:()\[\]{}<>|=]"
# an absolute path: a "/" that does not continue a word, a URL or a relative path
_ABS_PATH = re.compile(rf"(?<![\w.~/\\:>-])/{_PATH_CHARS}+")
_WORK_COPY = re.compile(r"/scans/[^/]+/(?:scan|results/[^/]+)(?=/|$)")
_API_ROUTE = re.compile(r"/(?:v1|health)(?:/|$)")
_URL_HOST = re.compile(r"\b([a-zA-Z][a-zA-Z0-9+.-]*://)(?:[^/\s@]+@)?[^/\s:'\"]+(?::\d+)?")
_HOST_PORT = re.compile(r"(?<![\w.-])[A-Za-z][\w-]*(?:\.[\w-]+)*:\d{2,5}\b")
_IPV4 = re.compile(r"(?<![\w.])(?:(?:25[0-5]|2[0-4]\d|1?\d?\d)\.){3}(?:25[0-5]|2[0-4]\d|1?\d?\d)(?![\w.])")
_hosts: set[str] = set()


def register_hosts(*names: str | None) -> None:
    """Host names (or URLs, or ``host:port``) this server knows itself and its services by,
    which would otherwise show through in a message (``socket.gethostname()`` always is)."""
    for name in names:
        if not name:
            continue
        host = urlsplit(name).hostname if "://" in name else name.rsplit(":", 1)[0] if ":" in name else name
        if host and len(host) >= 3 and host not in ("localhost",):
            _hosts.add(host)


def _path(match: re.Match) -> str:
    p = match.group(0).rstrip(".")
    tail = match.group(0)[len(p):]
    if _API_ROUTE.match(p):
        return match.group(0)
    matches = list(_WORK_COPY.finditer(p))
    m = matches[-1] if matches else None
    if m is not None:
        rest = p[m.end():].lstrip("/")
        if "/results/" in m.group(0):
            return ("result/" + rest if rest else "result") + tail
        return (rest or ".") + tail
    return (p.rstrip("/").rsplit("/", 1)[-1] or ".") + tail


def scrub_text(text: str) -> str:
    text = _URL_HOST.sub(lambda m: m.group(1) + HOST, text)
    text = _HOST_PORT.sub(HOST, text)
    text = _IPV4.sub(HOST, text)
    for host in sorted(_hosts, key=len, reverse=True):
        text = re.sub(rf"(?<![\w.-]){re.escape(host)}(?![\w-]|\.\w)", HOST, text)
    return _ABS_PATH.sub(_path, text)


def scrub(value: Any) -> Any:
    """``value`` (a string, or JSON made of dicts and lists) with every string scrubbed."""
    if isinstance(value, str):
        return scrub_text(value)
    if isinstance(value, dict):
        return {k: scrub(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [scrub(v) for v in value]
    return value


def scrub_paths(value: Any) -> Any:
    """``value`` with only the strings that are wholly an absolute path rewritten (as
    ``scrub_text`` rewrites paths): for documents whose fields hold either a path or prose (a
    rule's clause "6.2.1.1", a label), which ``scrub`` would take for addresses."""
    if isinstance(value, str):
        m = _ABS_PATH.fullmatch(value)
        return _path(m) if m is not None else value
    if isinstance(value, dict):
        return {k: scrub_paths(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [scrub_paths(v) for v in value]
    return value


register_hosts(socket.gethostname())
