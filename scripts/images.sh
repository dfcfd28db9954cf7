#!/usr/bin/env bash
# Build the SplatScan images with BuildKit:
#   splatscan/api:latest, splatscan/worker-cpu:latest        always
#   splatscan/worker-cuda:latest                             with --cuda (needs nvidia/cuda pullable)
#   splatscan/s3-moto:latest and, where redis:7-alpine / postgres:16-alpine cannot be pulled,
#   splatscan/redis:7-debian / splatscan/postgres:15-debian   with --smoke (scripts/compose-smoke.sh)
#
# Where a Dockerfile's default base (python:3.11-slim, debian:bookworm-slim) cannot be pulled, a
# local base is made from Debian packages (mmdebstrap, as root) and passed as BASE. This machine's
# pip configuration (indexes, find-links, constraints; `pip config list` and PIP_* variables) is
# passed to pip inside the builds as the BuildKit secret "pip.conf": local folders it names are
# served read-only on 127.0.0.1 for the build's duration. Nothing of it is written to a layer or
# to the repository.
#
#   bash scripts/images.sh [--cuda] [--smoke] [--base IMAGE] [--env-out FILE] [--log-dir DIR]
#
# --env-out FILE writes the image names docker-compose.yml reads (SPLATSCAN_REDIS_IMAGE, ...).
set -euo pipefail
cd "$(dirname "$0")/.."

CUDA=0 SMOKE=0 BASE_OVERRIDE="" ENV_OUT="" LOG_DIR="${TMPDIR:-/tmp}/splatscan-images"
while [ $# -gt 0 ]; do
    case "$1" in
        --cuda) CUDA=1 ;;
        --smoke) SMOKE=1 ;;
        --base) BASE_OVERRIDE="$2"; shift ;;
        --env-out) ENV_OUT="$2"; shift ;;
        --log-dir) LOG_DIR="$2"; shift ;;
        -h|--help) sed -n '2,17p' "$0"; exit 0 ;;
        *) echo "images.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    esac
    shift
done
mkdir -p "$LOG_DIR"
LOCAL_BASE=splatscan/base:bookworm
say() { echo "images.sh: $*" >&2; }
die() { say "ERROR: $*"; exit 1; }

docker info >/dev/null 2>&1 || die "no Docker engine answers (start dockerd, or run scripts/compose-smoke.sh as root)"

# BuildKit: `docker buildx build` where the plugin exists; else a docker CLI older than 23, whose
# `docker build` has BuildKit built in (newer CLIs without buildx refuse DOCKER_BUILDKIT=1)
BUILD=()
if docker buildx version >/dev/null 2>&1; then
    BUILD=(docker buildx build --load)
else
    for d in $(type -ap docker); do
        v=$("$d" version --format '{{.Client.Version}}' 2>/dev/null || true)
        if [ -n "$v" ] && [ "${v%%.*}" -lt 23 ] 2>/dev/null; then BUILD=(env DOCKER_BUILDKIT=1 "$d" build); break; fi
    done
fi
[ ${#BUILD[@]} -gt 0 ] || die "no BuildKit builder: install docker-buildx (Debian: docker-buildx, or the docker.io package's CLI)"

TMP=$(mktemp -d)
HTTP_PID=""
cleanup() {
    if [ -n "$HTTP_PID" ]; then kill "$HTTP_PID" 2>/dev/null || true; fi
    rm -rf "$TMP"
}
trap cleanup EXIT

# --- this machine's pip configuration, as a secret pip.conf ------------------------------------
PORT=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 - "$TMP" "$PORT" <<'PY'
import os, shlex, subprocess, sys
from pathlib import Path
from urllib.parse import unquote, urlparse

tmp, port = Path(sys.argv[1]), sys.argv[2]
srv = tmp / "srv"
srv.mkdir()
try:
    listing = subprocess.run([sys.executable, "-m", "pip", "config", "list"], capture_output=True,
                             text=True, check=True).stdout
except (subprocess.CalledProcessError, FileNotFoundError):
    listing = ""
conf: dict[str, dict[str, str]] = {}
for line in listing.splitlines():
    name, sep, value = line.partition("=")
    if not sep or "." not in name:
        continue
    section, key = name.rsplit(".", 1)
    section = "global" if section in (":env:", "global", "user", "site") else section
    value = " ".join(shlex.split(value))
    if name.startswith(":env:") or key not in conf.get(section, {}):  # PIP_* beat files
        conf.setdefault(section, {})[key] = value

served = []
def serve(path: Path, is_index: bool) -> str:
    # a simple index's pages link to "../../files/…": serve the folder above "simple"
    target = path.parent if is_index and path.is_dir() else path
    link = srv / str(target).lstrip("/")
    if not any(str(target).startswith(str(s) + "/") or target == s for s in served):
        link.parent.mkdir(parents=True, exist_ok=True)
        link.symlink_to(target)
        served.append(target)
    return f"http://127.0.0.1:{port}{path}{'/' if path.is_dir() else ''}"

LOCAL = {"index-url": True, "extra-index-url": True, "find-links": False, "constraint": False}
notes = []
for section, items in conf.items():
    for key, value in list(items.items()):
        if key == "cert":  # the CA bundle pip trusts here (e.g. a proxy's CA): the secret "pip-cert"
            if Path(value).is_file():
                (tmp / "pip-cert.pem").write_bytes(Path(value).read_bytes())
                items[key] = "/etc/pip-cert.pem"
            else:
                del items[key]
                notes.append(f"cert={value} does not exist here; left out")
            continue
        if key == "client-cert":
            del items[key]
            notes.append("client-cert is not passed into the builds")
            continue
        if key not in LOCAL:
            continue
        out = []
        for token in value.split():
            path = Path(unquote(urlparse(token).path)) if token.startswith("file:") else (
                Path(token) if token.startswith("/") else None)
            if path is None:
                out.append(token)
            elif path.exists():
                out.append(serve(path, LOCAL[key]))
            else:
                notes.append(f"{key}: {token} does not exist here; left out")
        items[key] = " ".join(out)
text = "".join(f"[{s}]\n" + "".join(f"{k} = {v}\n" for k, v in items.items() if v) for s, items in conf.items())
(tmp / "pip.conf").write_text(text)
(tmp / "served").write_text("\n".join(map(str, served)))
for n in notes:
    print(f"images.sh: pip config: {n}", file=sys.stderr)
PY
chmod 600 "$TMP/pip.conf"
SECRETS=(--secret "id=pip.conf,src=$TMP/pip.conf")
if [ -f "$TMP/pip-cert.pem" ]; then SECRETS+=(--secret "id=pip-cert,src=$TMP/pip-cert.pem"); fi
if [ -s "$TMP/served" ]; then
    python3 -m http.server --bind 127.0.0.1 --directory "$TMP/srv" "$PORT" >"$LOG_DIR/pip-http.log" 2>&1 &
    HTTP_PID=$!
    for _ in $(seq 50); do
        python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$PORT/', timeout=1)" 2>/dev/null && break
        sleep 0.2
    done
    say "pip: serving $(tr '\n' ' ' < "$TMP/served") on 127.0.0.1:$PORT for the builds"
fi
if [ -s "$TMP/pip.conf" ]; then say "pip: the builds get this machine's pip configuration (indexes, find-links, constraints)"; fi

# --- base images --------------------------------------------------------------------------------
have_image() { docker image inspect "$1" >/dev/null 2>&1; }
pullable() { have_image "$1" || docker pull -q "$1" >/dev/null 2>&1; }
local_base() {
    if ! have_image "$LOCAL_BASE"; then
        [ "$(id -u)" = 0 ] || die "cannot pull $1 and building a local base needs root (mmdebstrap): run as root or pass --base IMAGE"
        command -v mmdebstrap >/dev/null || { say "installing mmdebstrap"; apt-get install -y -qq mmdebstrap >/dev/null; }
        say "cannot pull $1: building $LOCAL_BASE from Debian packages (mmdebstrap, ~1 min)"
        nice -n 5 mmdebstrap --quiet --variant=minbase --include=python3,python3-venv,ca-certificates \
            bookworm "$TMP/rootfs.tar" >"$LOG_DIR/mmdebstrap.log" 2>&1 \
            || die "mmdebstrap failed (log: $LOG_DIR/mmdebstrap.log)"
        docker import "$TMP/rootfs.tar" "$LOCAL_BASE" >/dev/null
        rm -f "$TMP/rootfs.tar"
    fi
    echo "$LOCAL_BASE"
}
base_for() {  # the image to pass as BASE for a Dockerfile whose default is $1
    if [ -n "$BASE_OVERRIDE" ]; then echo "$BASE_OVERRIDE"
    elif pullable "$1"; then echo "$1"
    else local_base "$1"; fi
}

build() {  # build NAME DOCKERFILE TAG [--build-arg ...]
    local name=$1 dockerfile=$2 tag=$3 t0=$SECONDS old
    shift 3
    old=$(docker image inspect -f '{{.Id}}' "$tag" 2>/dev/null || true)
    say "building $tag ($dockerfile $*)"
    if ! nice -n 5 "${BUILD[@]}" --network host --progress plain "${SECRETS[@]}" \
            -f "$dockerfile" -t "$tag" "$@" . >"$LOG_DIR/build-$name.log" 2>&1; then
        tail -n 40 "$LOG_DIR/build-$name.log" >&2
        die "building $tag failed (full log: $LOG_DIR/build-$name.log)"
    fi
    say "built $tag in $((SECONDS - t0)) s"
    # the image this build replaced, unless a container still uses it
    if [ -n "$old" ] && [ "$old" != "$(docker image inspect -f '{{.Id}}' "$tag")" ]; then
        docker rmi "$old" >/dev/null 2>&1 || true
    fi
}

PY_BASE=$(base_for python:3.11-slim)
TORCH_INDEX=https://download.pytorch.org/whl/cpu
if ! python3 -c "import urllib.request; urllib.request.urlopen('$TORCH_INDEX/torch/', timeout=10)" 2>/dev/null; then
    say "$TORCH_INDEX cannot be reached: worker-cpu takes torch from the configured index (PyPI: the CUDA 13.0 build, larger)"
    TORCH_INDEX=""
fi
build api docker/api.Dockerfile splatscan/api:latest --build-arg "BASE=$PY_BASE"
build worker-cpu docker/worker-cpu.Dockerfile splatscan/worker-cpu:latest --build-arg "BASE=$PY_BASE" \
    --build-arg "TORCH_INDEX=$TORCH_INDEX"
if [ "$CUDA" = 1 ]; then
    pullable nvidia/cuda:13.0.1-cudnn-devel-ubuntu22.04 || [ -n "$BASE_OVERRIDE" ] \
        || die "the CUDA image needs its base nvidia/cuda:13.0.1-cudnn-devel-ubuntu22.04 (no local substitute)"
    build worker-cuda docker/worker-cuda.Dockerfile splatscan/worker-cuda:latest \
        ${BASE_OVERRIDE:+--build-arg "BASE=$BASE_OVERRIDE"}
fi

REDIS_IMAGE=redis:7-alpine POSTGRES_IMAGE=postgres:16-alpine
if [ "$SMOKE" = 1 ]; then
    build s3-moto docker/s3-moto.Dockerfile splatscan/s3-moto:latest --build-arg "BASE=$PY_BASE"
    if ! pullable "$REDIS_IMAGE" || ! pullable "$POSTGRES_IMAGE"; then
        DEBIAN_BASE=$(base_for debian:bookworm-slim)
    fi
    if ! pullable "$REDIS_IMAGE"; then
        REDIS_IMAGE=splatscan/redis:7-debian
        build redis docker/redis.Dockerfile "$REDIS_IMAGE" --build-arg "BASE=$DEBIAN_BASE"
    fi
    if ! pullable "$POSTGRES_IMAGE"; then
        POSTGRES_IMAGE=splatscan/postgres:15-debian
        build postgres docker/postgres.Dockerfile "$POSTGRES_IMAGE" --build-arg "BASE=$DEBIAN_BASE"
    fi
fi
if [ -n "$ENV_OUT" ]; then
    printf 'SPLATSCAN_REDIS_IMAGE=%s\nSPLATSCAN_POSTGRES_IMAGE=%s\n' "$REDIS_IMAGE" "$POSTGRES_IMAGE" > "$ENV_OUT"
fi
say "done"
