"""``python -m services.api``: the API as the deployments run it (the images, compose, k8s).
uvicorn with the API's own HTTP protocol, so that a request uvicorn's parser refuses is a 400
problem like every other error (uvicorn's command line knows only its own protocols)."""

from __future__ import annotations

import argparse

import uvicorn


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m services.api", description=__doc__)
    parser.add_argument("--host", default="0.0.0.0")
    parser.add_argument("--port", type=int, default=8000)
    parser.add_argument("--workers", type=int, default=1, help="uvicorn worker processes")
    parser.add_argument("--timeout-graceful-shutdown", type=int, default=None,
                        help="seconds to finish open requests on SIGTERM")
    args = parser.parse_args(argv)
    uvicorn.run("services.api.app:app", host=args.host, port=args.port, workers=args.workers,
                timeout_graceful_shutdown=args.timeout_graceful_shutdown,
                http="services.api.http_protocol:Protocol")


if __name__ == "__main__":
    main()
