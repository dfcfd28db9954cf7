"""What a job's parameters may name on the server (docs/jobs.md, "What job parameters may
name"). A parameter that names a server-side thing is checked twice: when the job is
submitted (the API answers 404 or 422 naming the field) and again in the worker before the
stage uses it, since a job's parameters are data in the database that the worker must not
trust more than the API did.

- Resources by id (another scan, a job, a comparison) are resolved and must belong to the
  caller's organisation, with the same "not found" wording as every route uses for ids of
  another organisation.
- Files on the server are never named by a client: rule sets are named from the server's
  built-in list; model weights are server settings; paths the worker fills in are refused.

``CHECKED_FIELDS`` is the one list of such parameters; tests/services/test_job_params.py walks
every stage's parameters class and fails on a field that looks like a path or a foreign id
and is not listed here.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from sqlalchemy import select
from sqlalchemy.orm import Session

from splatscan.errors import InputError
from splatscan.infra.db import Comparison, Job, Scan

Kind = Literal["server_setting", "worker_filled", "server_file", "ruleset_names", "baseline_scan",
               "baseline_result", "comparison"]

CHECKED_FIELDS: dict[tuple[str, str], Kind] = {
    ("ingestion", "drone_mask"): "server_file",
    ("detection", "owlv2"): "server_setting",
    ("detection", "sam"): "server_setting",
    ("detection", "sam_type"): "server_setting",
    ("detection", "classes_file"): "server_file",
    ("checks", "rules"): "ruleset_names",
    ("compare", "baseline_scan_id"): "baseline_scan",
    ("compare", "baseline_job_id"): "baseline_result",
    ("compare", "comparison_id"): "comparison",
    ("compare", "base_scan"): "worker_filled",
    ("compare", "base_result"): "worker_filled",
    ("design_check", "design"): "worker_filled",
}
ECHO_MAX = 64  # characters of a refused value quoted back


class ParamRefused(InputError):
    """A job parameter names something the caller may not name: ``status`` is the API's
    answer (404 for an id that is not the caller's, 422 otherwise), ``field`` the dotted
    parameter (``compare.baseline_scan_id``)."""

    def __init__(self, status: int, field: str, message: str):
        super().__init__(f"params.{field}: {message}")
        self.status, self.field, self.message = status, field, message


def _short(value) -> str:
    """A client's value as quoted back: at most ECHO_MAX characters."""
    text = str(value)
    return text if len(text) <= ECHO_MAX else text[:ECHO_MAX] + "…"


def _echo(value) -> str:
    return repr(_short(value))


def builtin_rulesets() -> list[str]:
    """The names of the rule sets this server ships (splatscan/checks/rulesets)."""
    from splatscan.checks.rules import RULESET_DIR

    return sorted(p.stem for p in RULESET_DIR.glob("*.yaml"))


def _looks_like_path(text: str) -> bool:
    return any(c in text for c in "/\\:~") or text.startswith(".") or "." in text or "\x00" in text


def _ruleset_names(stage: str, name: str, value) -> None:
    names = [value] if isinstance(value, str) else value
    if not isinstance(names, (list, tuple)):
        raise ParamRefused(422, f"{stage}.{name}", "expected a list of built-in rule set names")
    known = builtin_rulesets()
    for i, rule_set in enumerate(names):
        where = f"{stage}.{name}[{i}]"
        if not isinstance(rule_set, str) or _looks_like_path(rule_set):
            raise ParamRefused(422, where, f"{_echo(rule_set)} is not a rule set name: job parameters never name "
                                           f"files on the server; name a built-in rule set ({', '.join(known)})")
        if rule_set not in known:
            raise ParamRefused(422, where, f"unknown rule set {_echo(rule_set)}; the built-in rule sets are "
                                           f"{', '.join(known)}")


def _refuse_named(stage: str, name: str, kind: Kind) -> None:
    why = {"server_setting": f"is one of the server settings (SPLATSCAN_{stage.upper()}__{name.upper()}, "
                             f"docs/detection.md), not a job parameter",
           "worker_filled": "is filled in by the worker (its local copy of the baseline or of the uploaded design "
                            "model), not a job parameter",
           "server_file": "names a file on the server, which job parameters never do; run this step locally "
                          "(splatscan CLI) or leave it out"}[kind]
    raise ParamRefused(422, f"{stage}.{name}", why)


def check_values(params: dict[str, dict]) -> None:
    """The checks that need no database: no server setting, worker-filled path or server file
    is given, and rule sets are built-in names. Raises ParamRefused on the first problem."""
    for (stage, name), kind in CHECKED_FIELDS.items():
        given = params.get(stage) or {}
        if name not in given:
            continue
        if kind in ("server_setting", "worker_filled", "server_file"):
            _refuse_named(stage, name, kind)
        elif kind == "ruleset_names":
            _ruleset_names(stage, name, given[name])


@dataclass(frozen=True)
class _Refs:
    session: Session
    scan: Scan  # the job's scan: its org is the caller's


def _id(value, field: str) -> str:
    if not isinstance(value, str) or not value:
        raise ParamRefused(422, field, "expected an id (a non-empty string)")
    return value


def _baseline_scan(refs: _Refs, value) -> Scan:
    sid = _id(value, "compare.baseline_scan_id")
    base = refs.session.scalar(select(Scan).where(Scan.id == sid, Scan.org_id == refs.scan.org_id))
    if base is None:
        raise ParamRefused(404, "compare.baseline_scan_id", f"baseline scan {_short(sid)} not found")
    return base


def _baseline_result(refs: _Refs, base: Scan, value) -> Job:
    jid = _id(value, "compare.baseline_job_id")
    job = refs.session.scalar(select(Job).where(Job.id == jid, Job.scan_id == base.id))
    if job is None or "codebook" not in (job.stages or []) or job.status != "succeeded":
        raise ParamRefused(404, "compare.baseline_job_id",
                           f"codebook result {_short(jid)} not found for scan {base.id}")
    return job


def _comparison(refs: _Refs, value) -> Comparison:
    cid = _id(value, "compare.comparison_id")
    row = refs.session.scalar(select(Comparison).where(Comparison.id == cid, Comparison.scan_id == refs.scan.id))
    if row is None:
        raise ParamRefused(404, "compare.comparison_id", f"comparison {_short(cid)} not found for scan "
                                                         f"{refs.scan.id}")
    return row


def _check_compare(refs: _Refs, given: dict, *, fill: bool) -> dict:
    """The comparison's ids: the comparison must be one of the job's scan, the baseline scan
    one of its organisation and the baseline result one of that scan, and they must be the
    comparison's own. ``fill``: ids left out are taken from the comparison."""
    ids = ("baseline_scan_id", "baseline_job_id", "comparison_id")
    if not any(k in given for k in ids):
        return given
    if "comparison_id" not in given:
        raise ParamRefused(422, "compare.comparison_id", "the compare stage runs one comparison: name it (start a "
                                                         "new one with POST /v1/scans/{id}/comparisons)")
    row = _comparison(refs, given["comparison_id"])
    out = dict(given)
    if fill:
        out.setdefault("baseline_scan_id", row.baseline_scan_id)
        out.setdefault("baseline_job_id", row.baseline_job_id)
    base = _baseline_scan(refs, out.get("baseline_scan_id"))
    result = _baseline_result(refs, base, out.get("baseline_job_id"))
    if (base.id, result.id) != (row.baseline_scan_id, row.baseline_job_id):
        raise ParamRefused(422, "compare.baseline_scan_id",
                           f"comparison {row.id} compares with scan {row.baseline_scan_id}'s result "
                           f"{row.baseline_job_id}; leave baseline_scan_id and baseline_job_id out")
    return out


REFERENCE_CHECKS: dict[str, Callable[[_Refs, dict, bool], dict]] = {
    "compare": lambda refs, given, fill: _check_compare(refs, given, fill=fill),
}


def check_submitted(session: Session, scan: Scan, params: dict[str, dict]) -> dict[str, dict]:
    """At submit (POST /v1/scans/{id}/jobs): every checked parameter of ``params``; returns
    the parameters with the ids a comparison implies filled in. Raises ParamRefused."""
    check_values(params)
    refs = _Refs(session, scan)
    out = dict(params)
    for stage, check in REFERENCE_CHECKS.items():
        if stage in out:
            out[stage] = check(refs, dict(out[stage] or {}), True)
    return out


def check_in_worker(session: Session, scan: Scan, stage: str, params: dict) -> None:
    """In the worker, before ``stage`` uses its stored ``params``: the same checks again
    (nothing filled in: the job holds what the API accepted). Raises ParamRefused."""
    check_values({stage: params})
    if stage in REFERENCE_CHECKS:
        REFERENCE_CHECKS[stage](_Refs(session, scan), dict(params), False)
