"""Secret-free logs: a log-record factory that keeps API keys, bearer credentials, URL
passwords and the deployment's secrets out of every record of a process. The API and the
workers both install it (``install_log_redaction(settings_secrets(settings))``)."""

from __future__ import annotations

import logging
import re
import threading

# `ssk_<key id>_<secret>` (splatscan.infra.keys) and any bearer credential in a header dump
_TOKEN_RE = re.compile(r"ssk_[0-9a-fA-F]+_[A-Za-z0-9_\-]+")
_BEARER_RE = re.compile(r"(?i)(bearer\s+)[^\s'\",]+")
_URL_PASSWORD_RE = re.compile(r"(://[^:/@\s]+:)[^@\s]+@")
REDACTED = "[redacted]"


class SecretRedactor:
    """Replaces API keys, bearer credentials, URL passwords and the given secret strings."""

    def __init__(self, secrets: list[str] | tuple[str, ...] = ()):
        # only strings long enough to be secrets: a 3-letter "secret" would redact words
        self.secrets = sorted({s for s in secrets if s and len(s) >= 6}, key=len, reverse=True)

    def __call__(self, text: str) -> str:
        for s in self.secrets:
            if s in text:
                text = text.replace(s, REDACTED)
        text = _TOKEN_RE.sub(REDACTED, text)
        text = _BEARER_RE.sub(lambda m: m.group(1) + REDACTED, text)
        return _URL_PASSWORD_RE.sub(lambda m: m.group(1) + REDACTED + "@", text)


class RedactingFilter(logging.Filter):
    """A handler/logger filter: formats the record's message (and traceback) once, redacted."""

    def __init__(self, redact: SecretRedactor):
        super().__init__()
        self.redact = redact

    def filter(self, record: logging.LogRecord) -> bool:
        redact_record(record, self.redact)
        return True


def redact_record(record: logging.LogRecord, redact: SecretRedactor) -> None:
    """Make the record secret-free, keeping ``msg``/``args`` usable by any formatter.

    A clean record is left as it is (uvicorn's access formatter unpacks ``record.args``). One
    whose message holds a secret gets redacted arguments when that suffices (so it keeps its
    shape); otherwise its message is formatted, redacted, and stored with ``args = ()``."""
    if getattr(record, "_splatscan_redacted", False):
        return
    try:
        message = record.getMessage()
        broken = False
    except Exception:  # a broken format string: logging would print the raw args, so collapse
        message, broken = f"{record.msg} {record.args}", True
    clean = redact(message)
    if broken or clean != message:
        redacted_args = _redact_args(record.args, redact) if not broken else None
        if redacted_args is not None and _formats_clean(record.msg, redacted_args, redact):
            record.args = redacted_args
        else:
            record.msg, record.args = clean, ()
    if record.exc_info and not record.exc_text:
        record.exc_text = redact(logging.Formatter().formatException(record.exc_info))
    elif record.exc_text:
        record.exc_text = redact(record.exc_text)
    if record.stack_info:
        record.stack_info = redact(record.stack_info)
    record._splatscan_redacted = True


def _redact_arg(value, redact: SecretRedactor):
    text = value if isinstance(value, str) else str(value)
    clean = redact(text)
    return value if clean == text else clean


def _redact_args(args, redact: SecretRedactor):
    """``args`` with each secret-bearing argument replaced by its redacted text; None when
    there are no arguments to redact (the secret is in the format string itself)."""
    if isinstance(args, tuple) and args:
        return tuple(_redact_arg(a, redact) for a in args)
    if isinstance(args, dict) and args:
        return {k: _redact_arg(v, redact) for k, v in args.items()}
    return None


def _formats_clean(msg, args, redact: SecretRedactor) -> bool:
    """Whether ``msg % args`` formats and is secret-free."""
    try:
        text = str(msg) % args
    except Exception:
        return False
    return redact(text) == text


_installed_lock = threading.Lock()
_installed: SecretRedactor | None = None


def settings_secrets(settings) -> list[str]:
    s = settings.storage
    return [settings.api_key_pepper, s.secret_key, s.access_key if s.access_key != "minioadmin" else "",
            _password(settings.database_url), _password(settings.broker_url)]


def _password(url: str) -> str:
    m = re.search(r"://[^:/@\s]+:([^@\s]+)@", url or "")
    return m.group(1) if m else ""


def install_log_redaction(secrets: list[str] | tuple[str, ...] = ()) -> SecretRedactor:
    """Redact every log record of this process, whichever logger or handler it goes to: the
    record factory formats and redacts each record as it is made. Idempotent; later calls add
    their secrets."""
    global _installed
    with _installed_lock:
        if _installed is not None:
            merged = SecretRedactor([*_installed.secrets, *secrets])
            _installed.secrets = merged.secrets
            return _installed
        redact = _installed = SecretRedactor(secrets)
        previous = logging.getLogRecordFactory()

        def factory(*args, **kwargs):
            record = previous(*args, **kwargs)
            redact_record(record, redact)
            return record

        logging.setLogRecordFactory(factory)
        return redact
