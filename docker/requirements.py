"""Print the requirements of pyproject.toml's core dependencies plus EXTRAS, one per line,
so an image can install its dependencies in a layer that only changes when they change.

    python3 docker/requirements.py pyproject.toml workers            # everything but torch
    python3 docker/requirements.py pyproject.toml workers --only torch,torchvision

Self-references (``splatscan[api,gpu]``) are expanded. ``--only`` keeps the named packages,
``--skip`` drops them (torch comes from its own index: it is installed in a step of its own)."""

from __future__ import annotations

import argparse
import re
import tomllib


def _name(req: str) -> str:
    return re.split(r"[\s\[<>=!~;]", req, maxsplit=1)[0].lower().replace("_", "-")


def requirements(project: dict, extras: list[str]) -> list[str]:
    name = project["name"].lower()
    optional = project.get("optional-dependencies", {})
    out: list[str] = list(project.get("dependencies", []))
    seen: set[str] = set()
    todo = list(extras)
    while todo:
        extra = todo.pop()
        if extra in seen:
            continue
        if extra not in optional:
            raise SystemExit(f"pyproject.toml has no optional dependency group '{extra}'")
        seen.add(extra)
        for req in optional[extra]:
            if _name(req) == name:  # "splatscan[api,gpu]"
                todo += [e.strip() for e in req[req.index("[") + 1:req.index("]")].split(",")]
            else:
                out.append(req)
    return sorted(set(out), key=_name)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("pyproject")
    ap.add_argument("extras", nargs="*")
    ap.add_argument("--only", default="")
    ap.add_argument("--skip", default="")
    args = ap.parse_args()
    with open(args.pyproject, "rb") as f:
        project = tomllib.load(f)["project"]
    only = {n for n in args.only.split(",") if n}
    skip = {n for n in args.skip.split(",") if n}
    reqs = [r for r in requirements(project, args.extras)
            if (not only or _name(r) in only) and _name(r) not in skip]
    if only and {_name(r) for r in reqs} != only:
        raise SystemExit(f"pyproject.toml does not pin all of {sorted(only)}")
    print("\n".join(reqs))


if __name__ == "__main__":
    main()
