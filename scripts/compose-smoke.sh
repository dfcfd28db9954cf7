#!/usr/bin/env bash
# The compose deployment, run for real: `sudo bash scripts/compose-smoke.sh` (or as root).
#
#  1. a Docker engine: reuses one that answers, else starts `dockerd --iptables=false` (overlay2
#     where the kernel has it; else --storage-driver=vfs; or SPLATSCAN_DOCKERD_ARGS) under nice,
#     logging to $SMOKE_WORK/dockerd.log; checks the disk space the storage driver needs;
#  2. the images: scripts/images.sh --smoke (local Debian base where python:3.11-slim cannot be pulled);
#  3. docker-compose.yml + docker/compose.smoke.yml up (project splatscan-smoke; API on
#     127.0.0.1:18000, S3 on 127.0.0.1:19000), waits for health;
#  4. an API key (`docker-compose exec api splatscan keys create`), a tiny synthetic scan
#     (reconstruction + simulated masks + ground truth) imported over REST and the default job as a
#     user submits it (`{}`: codebook -> register -> checks -> evaluation) on the worker containers;
#     the inventory against `splatscan codebook` run locally on the same scan; a synthetic re-scan
#     of it imported, its default job, and the re-scan comparison (POST …/comparisons);
#  5. a tiny synthetic 360° video (padded to 200 MiB) uploaded through the resumable path as a user does
#     (`splatscan upload --parallel 2`, interrupted once, run again), ingestion -> reconstruction (SfM)
#     on the workers, the stored video's SHA-256 checked by the ingestion worker;
#  6. the codebook worker killed (SIGKILL) mid-stage and restarted: the job must still end with
#     exactly one inventory;
#  7. `docker-compose down -v`.
# One line per check (PASS/FAIL name detail); bench/results/compose_smoke.json holds every check and
# the wall time of every phase. Exit status 0 only when every check passed. Not part of the tests.
#
#   --keep       leave the stack (and a dockerd this script started) running
#   --no-build   use the images already built
set -uo pipefail
cd "$(dirname "$0")/.."
ROOT=$(pwd)
KEEP=0 BUILD=1
for a in "$@"; do
    case "$a" in
        --keep) KEEP=1 ;;
        --no-build) BUILD=0 ;;
        -h|--help) sed -n '2,25p' "$0"; exit 0 ;;
        *) echo "compose-smoke.sh: unknown option $a (see --help)" >&2; exit 2 ;;
    esac
done
if [ "$(id -u)" != 0 ] && ! docker info >/dev/null 2>&1; then
    echo "compose-smoke.sh: run as root (sudo bash scripts/compose-smoke.sh): it may have to start dockerd" >&2
    exit 2
fi
export SMOKE_WORK="${SMOKE_WORK:-${TMPDIR:-/tmp}/splatscan-compose-smoke}"
mkdir -p "$SMOKE_WORK"
VENV=$(bash scripts/venv.sh) || { echo "compose-smoke.sh: scripts/venv.sh failed" >&2; exit 1; }
export SMOKE_KEEP=$KEEP SMOKE_BUILD=$BUILD SMOKE_ROOT=$ROOT
exec nice -n 5 "$VENV/bin/python" - <<'PY'
import io
import json
import os
import platform
import secrets
import shutil
import socket
import subprocess
import sys
import tarfile
import time
import urllib.error
import urllib.request
from pathlib import Path

ROOT = Path(os.environ["SMOKE_ROOT"])
WORK = Path(os.environ["SMOKE_WORK"])
KEEP, BUILD = os.environ["SMOKE_KEEP"] == "1", os.environ["SMOKE_BUILD"] == "1"
BIN = Path(sys.executable).parent
OUT = ROOT / "bench" / "results" / "compose_smoke.json"
PROJECT = "splatscan-smoke"
FILES = ["-f", "docker-compose.yml", "-f", "docker/compose.smoke.yml"]
SWAPPED = {"minio": "moto S3 server (splatscan/s3-moto)",
           "minio-init": "bucket creation on moto with the app's keys (no MinIO admin API there)",
           "reconstruction": "reconstruction-cpu: splatscan/worker-cpu, no GPU reservation",
           "detection": "detection-cpu: splatscan/worker-cpu, no GPU reservation"}

checks: list[dict] = []
phases: dict[str, float] = {}
started = time.time()


def check(name: str, ok: bool, detail: str = "") -> bool:
    checks.append({"name": name, "pass": bool(ok), "detail": detail})
    print(f"{'PASS' if ok else 'FAIL'} {name} {detail}", flush=True)
    return ok


class Phase:
    def __init__(self, name):
        self.name = name

    def __enter__(self):
        self.t0 = time.monotonic()
        print(f"--- {self.name}", flush=True)

    def __exit__(self, *exc):
        phases[self.name] = round(time.monotonic() - self.t0, 1)


def sh(cmd, *, check_rc=True, timeout=None, env=None, capture=True):
    r = subprocess.run(cmd, cwd=ROOT, env=env, timeout=timeout, text=True,
                       stdout=subprocess.PIPE if capture else None, stderr=subprocess.STDOUT if capture else None)
    if check_rc and r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{(r.stdout or '')[-3000:]}")
    return r


class Abort(Exception):
    """A step everything after it needs failed (already recorded as a failed check)."""


# --- 1. the engine -------------------------------------------------------------------------------
def docker_ok() -> bool:
    return subprocess.run(["docker", "info"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode == 0


dockerd = None


def start_dockerd(args: list[str]) -> bool:
    global dockerd
    log = open(WORK / "dockerd.log", "ab")
    dockerd = subprocess.Popen(["nice", "-n", "5", "dockerd", *args], stdout=log, stderr=subprocess.STDOUT,
                               start_new_session=True)
    for _ in range(120):
        if docker_ok() or dockerd.poll() is not None:
            break
        time.sleep(0.5)
    if docker_ok():
        return True
    dockerd.terminate()
    dockerd.wait(30)
    dockerd = None
    return False


with Phase("engine"):
    if docker_ok():
        check("engine", True, "a Docker engine already answers: reused")
    elif not shutil.which("dockerd"):
        check("engine", False, "no dockerd: apt-get install -y docker.io docker-compose")
        sys.exit(1)
    else:
        # the storage driver dockerd picks (overlay2 where the kernel has it), else vfs
        tried = [os.environ["SPLATSCAN_DOCKERD_ARGS"].split()] if os.environ.get("SPLATSCAN_DOCKERD_ARGS") else [
            ["--iptables=false"], ["--iptables=false", "--storage-driver=vfs"]]
        started_with = next((a for a in tried if start_dockerd(a)), None)
        if not check("engine", started_with is not None,
                     f"started dockerd {' '.join(started_with)} (pid {dockerd.pid}, log {WORK / 'dockerd.log'})"
                     if started_with else f"dockerd did not start with {tried}: see {WORK / 'dockerd.log'}"):
            sys.exit(1)
    # vfs copies every layer of an image into each layer above it and into every container:
    # the stack's 5 worker containers alone are 5 copies of the ~7.7 GB worker image
    driver = subprocess.run(["docker", "info", "--format", "{{.Driver}} {{.DockerRootDir}}"], capture_output=True,
                            text=True).stdout.split()
    need_gb = 90 if driver and driver[0] == "vfs" else 25
    free_gb = shutil.disk_usage(driver[1]).free / 2**30 if len(driver) > 1 and Path(driver[1]).exists() else 0.0
    if not check("disk_space", free_gb >= need_gb, f"storage driver {driver[0] if driver else '?'}: "
                 f"{free_gb:.0f} GiB free under {driver[1] if len(driver) > 1 else '?'}, needs ~{need_gb}"
                 + ("" if free_gb >= need_gb or need_gb == 25 else "; vfs: use a driver with shared layers (overlay2)")):
        sys.exit(1)

DOCKER_VERSION = subprocess.run(["docker", "version", "--format", "{{.Server.Version}}"], capture_output=True,
                                text=True).stdout.strip()
COMPOSE = ["docker-compose"] if shutil.which("docker-compose") else ["docker", "compose"]


COMPOSE_VERSION = sh([*COMPOSE, "version", "--short"], check_rc=False).stdout.strip()


# --- the smoke stack's configuration ---------------------------------------------------------------
env = dict(os.environ)
for line in (ROOT / "docker" / "compose.smoke.env").read_text().splitlines():
    if line.strip() and not line.startswith("#"):
        k, v = line.split("=", 1)
        env[k] = v
api_port = int(env["SPLATSCAN_API_PUBLISH"].rsplit(":", 1)[1])
s3_port = int(env["SPLATSCAN_S3_PUBLISH"].rsplit(":", 1)[1])
API = f"http://127.0.0.1:{api_port}"
VISIBILITY_S = 90  # a killed worker's message comes back after this (the shipped 12 h would outlast the run)
settings = {  # .env.example with fresh secrets: what `cp .env.example .env` plus editing gives
    "SPLATSCAN_API_KEY_PEPPER": secrets.token_hex(32),
    "SPLATSCAN_STORAGE__PUBLIC_ENDPOINT": f"127.0.0.1:{s3_port}",
    "SPLATSCAN_VISIBILITY_TIMEOUT_S": str(VISIBILITY_S),
    "POSTGRES_PASSWORD": secrets.token_hex(12),
    "MINIO_ROOT_PASSWORD": secrets.token_hex(12),
    "MINIO_APP_PASSWORD": secrets.token_hex(12),
}
kept = [ln for ln in (ROOT / ".env.example").read_text().splitlines()
        if ln.split("=", 1)[0] not in settings]
env_file = WORK / "smoke.env"
env_file.write_text("\n".join(kept + [f"{k}={v}" for k, v in settings.items()]) + "\n")
env_file.chmod(0o600)
env.update({k: v for k, v in settings.items() if not k.startswith("SPLATSCAN_")})
env["SPLATSCAN_ENV_FILE"] = str(env_file)


def compose(*args, **kw):
    return sh([*COMPOSE, "-p", PROJECT, *FILES, *args], env=env, **kw)


def container(service: str) -> str:
    return compose("ps", "-a", "-q", service).stdout.strip()


def inspect(cid: str, fmt: str) -> str:
    return sh(["docker", "inspect", "-f", fmt, cid], check_rc=False).stdout.strip()


# --- HTTP -------------------------------------------------------------------------------------------
KEY = ""


def http(method: str, path: str, body=None, *, raw: bytes | None = None, timeout=120):
    headers = {"Authorization": f"Bearer {KEY}"} if KEY else {}
    data = raw
    if body is not None:
        data, headers["content-type"] = json.dumps(body).encode(), "application/json"
    elif raw is not None:
        headers["content-type"] = "application/octet-stream"
    req = urllib.request.Request(API + path, data=data, method=method, headers=headers)
    try:
        with urllib.request.urlopen(req, timeout=timeout) as r:
            payload = r.read()
            status = r.status
    except urllib.error.HTTPError as exc:
        payload, status = exc.read(), exc.code
    try:
        return status, json.loads(payload) if payload else None
    except ValueError:
        return status, payload.decode(errors="replace")


def wait_job(job_id: str, timeout: float, on_poll=None) -> dict:
    deadline = time.monotonic() + timeout
    job = {}
    while time.monotonic() < deadline:
        status, job = http("GET", f"/v1/jobs/{job_id}")
        if status == 200 and job["status"] in ("succeeded", "failed", "cancelled"):
            return job
        if on_poll and status == 200:
            on_poll(job)
        time.sleep(1.0)
    return {**(job if isinstance(job, dict) else {}), "status": f"still {job.get('status') if isinstance(job, dict) else '?'} after {timeout:.0f} s"}


def assets(scan_id: str) -> list[dict]:
    items, cursor = [], None
    while True:
        q = f"/v1/scans/{scan_id}/assets?sort=id&limit=200" + (f"&cursor={cursor}" if cursor else "")
        status, page = http("GET", q)
        if status != 200:
            raise RuntimeError(f"GET assets: {status} {page}")
        items += page["items"]
        if not (cursor := page.get("next_cursor")):
            return items


def runs(job: dict) -> str:
    return ", ".join(f"{r['stage']}={r['status']}(attempts {r['attempts']})" for r in job.get("stage_runs", []))


def save_logs(tag: str) -> Path:
    d = WORK / "logs" / tag
    d.mkdir(parents=True, exist_ok=True)
    for svc in compose("ps", "--services", check_rc=False).stdout.split():
        (d / f"{svc}.log").write_text(compose("logs", "--no-color", "--tail", "400", svc, check_rc=False).stdout)
    return d


def port_free(port: int) -> bool:
    with socket.socket() as s:
        return s.connect_ex(("127.0.0.1", port)) != 0


def run_all():
    global KEY
    # --- 2. images ------------------------------------------------------------------------------
    if BUILD:
        with Phase("images"):
            r = sh(["bash", "scripts/images.sh", "--smoke", "--env-out", str(WORK / "images.env"),
                    "--log-dir", str(WORK / "images")], check_rc=False, capture=False)
        if not check("images", r.returncode == 0, f"scripts/images.sh --smoke in {phases['images']} s"
                     + ("" if r.returncode == 0 else f" (exit {r.returncode}; logs {WORK / 'images'})")):
            raise Abort
    if (WORK / "images.env").is_file():
        for line in (WORK / "images.env").read_text().splitlines():
            k, v = line.split("=", 1)
            env[k] = v
    # --- 3. up ----------------------------------------------------------------------------------
    with Phase("up"):
        busy = [p for p in (api_port, s3_port) if not port_free(p)]
        if not check("ports_free", not busy, f"127.0.0.1:{api_port}, 127.0.0.1:{s3_port}"
                     + (f"; in use: {busy}" if busy else "")):
            raise Abort
        compose("down", "-v", "--remove-orphans", check_rc=False)  # a previous run's leftovers
        r = compose("up", "-d", "--no-build", check_rc=False, timeout=900)
        if not check("compose_up", r.returncode == 0, f"{' '.join(COMPOSE)} ({COMPOSE_VERSION}) up -d"
                     + ("" if r.returncode == 0 else f": {r.stdout[-1500:]}")):
            save_logs("up")
            raise Abort
        deadline, health = time.monotonic() + 300, ""
        while time.monotonic() < deadline:
            health = inspect(container("api"), "{{.State.Health.Status}}")
            if health == "healthy":
                break
            time.sleep(2)
        states = {}
        for svc in compose("ps", "--services").stdout.split():
            cid = container(svc)
            states[svc] = inspect(cid, "{{.State.Status}}/{{.State.ExitCode}}") if cid else "missing"
        one_shot, parked = {"migrate", "minio-init"}, {"reconstruction", "detection"}  # parked: profile "gpu"
        states = {s: st for s, st in states.items() if not (s in parked and st == "missing")}
        bad = {s: st for s, st in states.items()
               if ((st != "exited/0") if s in one_shot else not st.startswith("running"))}
        if not check("stack_healthy", health == "healthy" and not bad,
                     f"api {health or 'no health'}; " + ", ".join(f"{s}={st}" for s, st in sorted(states.items()))):
            save_logs("up")
            raise Abort
    # what the run shows about the deployment files themselves
    published = sh(["docker", "ps", "--filter", f"label=com.docker.compose.project={PROJECT}",
                    "--format", "{{.Label \"com.docker.compose.service\"}} {{.Ports}}"]).stdout.splitlines()
    pub = {ln.split(" ", 1)[0]: ln.split(" ", 1)[1] for ln in published if " " in ln and "->" in ln}
    loopback = all(all(p.strip().startswith("127.0.0.1:") for p in ports.split(",") if "->" in p)
                   for ports in pub.values())
    check("published_ports", set(pub) == {"api", "minio"} and loopback,
          "; ".join(f"{s}: {p}" for s, p in sorted(pub.items())))
    owner = compose("exec", "-T", "codebook", "stat", "-c", "%U:%G %a", "/var/lib/splatscan/work", check_rc=False)
    write = compose("exec", "-T", "codebook", "sh", "-c", "touch /var/lib/splatscan/work/.w && rm /var/lib/splatscan/work/.w",
                    check_rc=False)
    check("work_volume_writable", owner.stdout.startswith("splatscan:") and write.returncode == 0,
          f"/var/lib/splatscan/work in codebook: {owner.stdout.strip()}, write {'ok' if write.returncode == 0 else write.stdout.strip()}")
    fl = compose("exec", "-T", "flower", "python", "-c",
                 "import urllib.request; print(urllib.request.urlopen('http://localhost:5555/healthcheck').read().decode())",
                 check_rc=False)
    check("flower_running_unpublished", fl.returncode == 0 and "OK" in fl.stdout and "flower" not in pub,
          f"healthcheck {fl.stdout.strip()[-200:]!r}; published: {'flower' in pub}")
    keys_env = compose("exec", "-T", "api", "env", check_rc=False).stdout
    leaked = [k for k in ("MINIO_ROOT_PASSWORD", "MINIO_ROOT_USER")
              if any(ln.startswith(k + "=") and ln != k + "=" for ln in keys_env.splitlines())]
    app_key = next((ln.split("=", 1)[1] for ln in keys_env.splitlines() if ln.startswith("SPLATSCAN_STORAGE__ACCESS_KEY=")), "")
    check("app_uses_app_s3_user", not leaked and app_key == env.get("MINIO_APP_USER", "splatscan-app"),
          f"api's S3 access key {app_key!r}; root credentials in its environment: {leaked or 'none'}")

    # --- 4. key, import, the default job, the re-scan ------------------------------------------------------
    with Phase("api_key"):
        r = compose("exec", "-T", "api", "splatscan", "keys", "create", "--org", "smoke", "--name", "compose-smoke",
                    check_rc=False)
        lines = [ln.strip() for ln in r.stdout.splitlines() if ln.strip()]
        KEY = lines[-1] if r.returncode == 0 and lines else ""
        status, _ = http("GET", "/v1/scans") if KEY else (0, None)
        if not check("api_key", status == 200, "docker-compose exec api splatscan keys create --org smoke"
                     + ("" if status == 200 else f": exit {r.returncode} {r.stdout[-500:]!r}, GET /v1/scans {status}")):
            raise Abort
    sid, inventory = synthetic_branch()
    if sid is not None:
        rescan_branch(sid)
    else:
        check("rescan_comparison", False, f"not run: {SYNTH.get('failed', 'the synthetic branch failed')}")
    vscan, params = video_branch()
    # --- 6. a worker killed mid-stage: the codebook (one inventory), else the SfM (no inventory to make)
    if sid is not None:
        # the same scan imported afresh: its codebook renders the depth again, so the stage runs
        # long enough to be killed half-way (with the first run's depth it ends within seconds)
        status, fresh = http("POST", "/v1/scans", {"name": "smoke-kill", "classes": SYNTH["classes"]})
        status, out = http("PUT", f"/v1/scans/{fresh['id']}/reconstruction", raw=SYNTH["archive"], timeout=600)
        if check("kill_scan_imported", status == 200, f"PUT reconstruction: {status}"):
            kill_branch("codebook", fresh["id"], {"to_stage": "codebook"}, inventory)
    elif vscan is not None:
        check("worker_kill_one_inventory", False, f"not run: {SYNTH.get('failed', 'the synthetic branch failed')}; "
              "the kill is tried on the reconstruction stage instead (worker_kill_redelivery)")
        kill_branch("reconstruction", vscan, {"from_stage": "reconstruction", "to_stage": "reconstruction",
                                              "params": params}, None)


SYNTH: dict = {}  # the synthetic scan's archive and classes, imported again for the kill test


def synthetic_branch():
    """4: a synthetic scan imported, the default job; returns (scan id, inventory) or (None, None)."""
    scan_dir = WORK / "scan"
    with Phase("synthetic_scan"):
        shutil.rmtree(scan_dir, ignore_errors=True)
        sh([str(BIN / "splatscan"), "synth", "--preset", "corridor", "--size", "tiny", "--seed", "0",
            "--noise", "paper", "--no-contact-sheet", "--out", str(scan_dir)])
        archive = scan_archive(scan_dir)
    SYNTH.update(archive=archive, classes=json.loads((scan_dir / "scan.json").read_text())["classes"])
    blocked = ("default_job_started", "default_job", "evaluation_metrics", "inventory_matches_embedded")
    with Phase("import"):
        classes = json.loads((scan_dir / "scan.json").read_text())["classes"]
        status, scan = http("POST", "/v1/scans", {"name": "smoke-synthetic", "classes": classes})
        if not check("scan_created", status == 201, f"POST /v1/scans: {status}" + ("" if status == 201 else f" {scan}")):
            SYNTH["failed"] = "POST /v1/scans failed"
            return None, None
        sid = scan["id"]
        status, out = http("PUT", f"/v1/scans/{sid}/reconstruction", raw=archive, timeout=600)
        ok = status == 200 and out.get("masks", 0) > 0 and out.get("has_gt")
        if not check("import_reconstruction", ok, f"PUT reconstruction ({len(archive) / 1e6:.1f} MB): {status} {out}"
                     + ("" if ok else f"; api log: {api_error()}")):
            for name in blocked:
                check(name, False, "not run: import_reconstruction failed")
            SYNTH["failed"] = "import_reconstruction failed"
            return None, None
    with Phase("default_job"):
        job, ok = default_job(sid, "default_job")
        if not ok:
            SYNTH["failed"] = f"the default job on the imported scan {job['status']} ({job.get('error')!r})"
            return None, None
    inventory = assets(sid)
    status, metrics = http("GET", f"/v1/scans/{sid}/evaluation")
    m = metrics.get("metrics", {}) if isinstance(metrics, dict) else {}
    check("evaluation_metrics", status == 200 and m.get("format") == "splatscan-metrics/1",
          f"GET evaluation: {status}, format {m.get('format')!r}")
    with Phase("embedded_codebook"):
        embedded = WORK / "embedded"
        shutil.rmtree(embedded, ignore_errors=True)
        sh([str(BIN / "splatscan"), "codebook", str(scan_dir), "--out", str(embedded)])
        objects = json.loads((embedded / "codebook.json").read_text())["objects"]
    ours = sorted(a["label"] for a in inventory)
    theirs = sorted(o["label"] for o in objects)
    check("inventory_matches_embedded", ours == theirs and len(inventory) > 0,
          f"API {len(inventory)} assets, embedded `splatscan codebook` {len(objects)} objects"
          + ("" if ours == theirs else f"; labels API {ours} vs embedded {theirs}"))
    return sid, inventory


DEFAULT_STAGES = ["codebook", "register", "checks", "evaluation"]  # what `{}` runs on an imported scan with gt/


def default_job(scan_id: str, name: str):
    """The job a user submits with `{}`: every stage the scan's inputs allow; returns (job, ok)."""
    status, job = http("POST", f"/v1/scans/{scan_id}/jobs", {})
    if not check(f"{name}_started", status == 202, f"POST jobs {{}}: {status} {job if status != 202 else job['stages']}"):
        return {"status": f"refused ({status})", "error": job}, False
    job = wait_job(job["id"], 1200)
    ran = [r["stage"] for r in job.get("stage_runs", [])]
    failed = [f"{r['stage']}={r['status']}" for r in job.get("stage_runs", []) if r["status"] != "succeeded"]
    ok = job["status"] == "succeeded" and ran == DEFAULT_STAGES and not failed
    check(name, ok, f"{job['status']}: {runs(job)}" + ("" if ok else
          f"; expected {DEFAULT_STAGES} all succeeded; not succeeded: {failed or 'none'}; "
          f"error {job.get('error')!r}; logs {save_logs(name)}"))
    return job, ok


def rescan_branch(base_id: str) -> None:
    """A synthetic re-scan of the imported scan (moved, removed and added assets), its default job,
    then POST …/comparisons against the first scan: the compare stage on its worker."""
    base_dir, new_dir = WORK / "scan", WORK / "rescan"
    with Phase("rescan"):
        shutil.rmtree(new_dir, ignore_errors=True)
        sh([str(BIN / "splatscan"), "synth", "--rescan-of", str(base_dir), "--changes", "moved=1,removed=1,added=1",
            "--seed", "1", "--noise", "paper", "--no-contact-sheet", "--out", str(new_dir)])
        status, scan = http("POST", "/v1/scans", {"name": "smoke-rescan", "classes": SYNTH["classes"]})
        if not check("rescan_created", status == 201, f"POST /v1/scans: {status}"):
            return
        status, out = http("PUT", f"/v1/scans/{scan['id']}/reconstruction", raw=scan_archive(new_dir), timeout=600)
        if not check("rescan_imported", status == 200, f"PUT reconstruction: {status} {out}"):
            return
        _, ok = default_job(scan["id"], "rescan_default_job")
        if not ok:
            check("rescan_comparison", False, "not run: the re-scan's default job did not succeed")
            return
        status, cmp_ = http("POST", f"/v1/scans/{scan['id']}/comparisons", {"baseline_scan_id": base_id})
        if not check("rescan_comparison_started", status == 202, f"POST comparisons: {status} {cmp_}"):
            return
        job = wait_job(cmp_["job_id"], 1200)
        status, cmp_ = http("GET", f"/v1/scans/{scan['id']}/comparisons/{cmp_['id']}")
        summary = cmp_.get("summary") if isinstance(cmp_, dict) else None
        truth = json.loads((new_dir / "gt" / "changes.json").read_text())
        ok = job["status"] == "succeeded" and status == 200 and bool(summary)
        check("rescan_comparison", ok, f"compare job {job['status']}: {runs(job)}; summary {summary}; planted "
              f"{sorted({c.get('class', c.get('kind', '?')) for c in truth.get('changes', [])})}"
              + ("" if ok else f"; error {job.get('error')!r}; logs {save_logs('compare')}"))


def scan_archive(scan_dir: Path) -> bytes:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tar:  # the archive PUT .../reconstruction takes
        for p in sorted(scan_dir.rglob("*")):
            rel = p.relative_to(scan_dir).as_posix()
            if p.is_file() and rel.split("/")[0] in ("sparse", "gaussians.ply", "images", "masks", "gt"):
                tar.add(p, arcname=f"scan/{rel}")
    return buf.getvalue()


def api_error() -> str:
    """The last exception line of the API's log (what a 500 was)."""
    log = compose("logs", "--no-color", "--tail", "300", "api", check_rc=False).stdout.splitlines()
    errs = [ln.split("|", 1)[-1].strip() for ln in log if "Error" in ln and "Traceback" not in ln
            and "Internal Server Error" not in ln and "ERROR:" not in ln]
    return errs[-1] if errs else "no exception in the log"

UPLOAD_BYTES = 200 * 1024 * 1024  # 40 parts of 5 MiB: time to interrupt the first run part-way


def resumable_upload(scan_id: str, video: Path) -> bool:
    """The video through the resumable path as a user sends it: `splatscan upload --parallel 2`
    in 5 MiB parts straight to the store's pre-signed URLs, interrupted (SIGINT, as Ctrl-C) once
    the store holds some parts, then the same command again, which sends only the rest. The
    ingestion stage later checks the stored file's SHA-256 against the client's (video_verified)."""
    import signal

    state = WORK / "upload-state"
    shutil.rmtree(state, ignore_errors=True)
    cmd = [sys.executable, "-m", "splatscan", "upload", str(video), "--server", API, "--key", KEY, "--scan", scan_id,
           "--parallel", "2", "--part-size-mib", "5", "--state-dir", str(state)]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    stored, deadline = 0, time.monotonic() + 300
    while first.poll() is None and time.monotonic() < deadline:
        saved = next(state.glob("*.json"), None) if state.is_dir() else None
        if saved is not None:
            upload_id = json.loads(saved.read_text())["upload_id"]
            status, up = http("GET", f"/v1/scans/{scan_id}/video/uploads/{upload_id}")
            stored = len(up.get("parts_done", [])) if status == 200 else 0
            if stored >= 2:
                first.send_signal(signal.SIGINT)
                break
        time.sleep(0.1)
    out, err = first.communicate(timeout=120)
    interrupted = first.returncode == 130
    if not check("upload_interrupted", interrupted, f"first run: exit {first.returncode} after {stored} of "
                 f"{-(-UPLOAD_BYTES // (5 << 20))} parts stored; {err.strip()[-300:]}"):
        return False
    again = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    line = again.stdout.strip().splitlines()[-1] if again.stdout.strip() else again.stderr.strip()[-300:]
    return check("upload_resumed", again.returncode == 0 and "already stored" in line, f"second run: exit "
                 f"{again.returncode}: {line}")


def video_branch():
    """5: video -> ingestion -> reconstruction (SfM); returns (scan id, job params) or (None, None)."""
    with Phase("video"):
        video = WORK / "room.mp4"
        sh([sys.executable, "-c", "import sys; from splatscan.capture.synthetic_video import TexturedRoom, "
            "make_synthetic_video; make_synthetic_video(TexturedRoom(n_frames=5, seed=1), sys.argv[1], width=512, fps=3.0)",
            str(video)])
        # many 5 MiB parts; the padding is a free box every reader skips
        sh([sys.executable, "-c", "import sys; from splatscan.capture.synthetic_video import pad_mp4; "
            "pad_mp4(sys.argv[1], int(sys.argv[2]))", str(video), str(UPLOAD_BYTES)])
        status, vscan = http("POST", "/v1/scans", {"name": "smoke-video", "classes": ["door"]})
        if status != 201:
            check("video_upload", False, f"POST /v1/scans: {status} {vscan}")
            return None, None
        if not resumable_upload(vscan["id"], video):
            return None, None
    with Phase("ingestion_reconstruction"):
        params = {"ingestion": {"fps": 3.0, "size": 160},
                  "reconstruction": {"stage": "sfm", "matcher": "sequential", "overlap": 2,
                                     "max_num_features": 1024, "num_threads": 2}}
        status, job = http("POST", f"/v1/scans/{vscan['id']}/jobs", {"to_stage": "reconstruction", "params": params})
        if not check("video_job_started", status == 202, f"POST jobs: {status} {job if status != 202 else job['stages']}"):
            return None, None
        job = wait_job(job["id"], 1200)
        sfm = next((r["summary"].get("sfm", {}) for r in job.get("stage_runs", []) if r["stage"] == "reconstruction"), {})
        ok = job["status"] == "succeeded" and sfm.get("registered_fraction", 0) >= 0.5
        check("ingestion_reconstruction_job", ok,
              f"{job['status']}: {runs(job)}; SfM registered {sfm.get('registered_views')} views "
              f"({sfm.get('registered_fraction')})" + ("" if ok else f"; error {job.get('error')!r}; logs {save_logs('video')}"))
        status, scan = http("GET", f"/v1/scans/{vscan['id']}")
        check("upload_byte_identical", status == 200 and scan.get("video_verified") is True,
              f"the ingestion worker's SHA-256 of the stored video matches the client's: {scan.get('video_verified')} "
              f"({scan.get('video_bytes')} B)")
    return vscan["id"], params


def kill_branch(stage: str, scan_id: str, body: dict, inventory):
    service = {"reconstruction": "reconstruction-cpu", "detection": "detection-cpu"}.get(stage, stage)
    with Phase("worker_kill"):
        status, job = http("POST", f"/v1/scans/{scan_id}/jobs", body)
        if not check("rerun_job_started", status == 202, f"POST jobs {body}: {status}" + ("" if status == 202 else f" {job}")):
            return
        killed = {}

        def kill_when_running(j):
            run = next((r for r in j["stage_runs"] if r["stage"] == stage), None)
            if not killed and run and run["status"] == "running" and run["progress"] > 0:
                time.sleep(1)  # inside the stage: inputs fetched, computing
                cid = container(service)
                sh(["docker", "kill", "-s", "KILL", cid])
                killed.update(cid=cid, progress=run["progress"])
                time.sleep(3)
                if inspect(cid, "{{.State.Running}}") != "true":  # docker kill counts as a manual stop
                    sh(["docker", "start", cid])
                    killed["restarted"] = "docker start"
                else:
                    killed["restarted"] = "its restart policy"

        job = wait_job(job["id"], VISIBILITY_S + 900, on_poll=kill_when_running)
        what = (f"{service} container SIGKILLed in {stage} at progress {killed.get('progress')}, restarted by "
                f"{killed.get('restarted')}; " if killed else f"the {stage} stage was never seen running; ")
        what += f"job {job['status']}: {runs(job)}; error {job.get('error')!r}"
        if inventory is None:
            run = next((r for r in job.get("stage_runs", []) if r["stage"] == stage), {})
            ok = bool(killed) and job["status"] == "succeeded" and run.get("attempts", 0) >= 2
            check("worker_kill_redelivery", ok, what + ("" if ok else f"; logs {save_logs('kill')}"))
            return
        after = assets(scan_id)
        status, scan = http("GET", f"/v1/scans/{scan_id}")
        ids = [a["id"] for a in after]
        mine = scan.get("inventory_job_id") == job.get("id")
        killed_run = next((r for r in job.get("stage_runs", []) if r["stage"] == stage), {})
        made = (killed_run.get("summary") or {}).get("n_objects")
        ok = bool(killed) and job["status"] == "succeeded" and mine and len(after) == made == len(inventory) \
            and len(set(ids)) == len(ids) and killed_run.get("attempts", 0) >= 2  # interrupted, then redelivered
        check("worker_kill_one_inventory", ok, what + f"; {len(after)} assets for the {made} objects the redelivered "
              f"attempt made ({len(ids) - len(set(ids))} duplicate ids; the first run's inventory had "
              f"{len(inventory)}), the scan's inventory job "
              f"{'is this job' if mine else scan.get('inventory_job_id')}" + ("" if ok else f"; logs {save_logs('kill')}"))

try:
    try:
        run_all()
    except Abort:
        pass
    except Exception as exc:  # a step crashed: record it, still tear down
        check("smoke_driver", False, f"{type(exc).__name__}: {exc}"[-2000:])
finally:
    if not KEEP and docker_ok():
        with Phase("down"):
            r = compose("down", "-v", "--remove-orphans", check_rc=False, timeout=300)
            left = sh(["docker", "ps", "-aq", "--filter", f"label=com.docker.compose.project={PROJECT}"]).stdout.split()
            vols = sh(["docker", "volume", "ls", "-q", "--filter", f"label=com.docker.compose.project={PROJECT}"]).stdout.split()
            check("teardown", r.returncode == 0 and not left and not vols,
                  f"down -v: exit {r.returncode}, {len(left)} containers and {len(vols)} volumes left")
    if dockerd is not None and not KEEP:
        dockerd.terminate()
        try:
            dockerd.wait(60)
        except subprocess.TimeoutExpired:
            dockerd.kill()
    total = round(time.time() - started, 1)
    sys.path.insert(0, str(ROOT / "bench"))
    from _results import write_json  # machine and container paths made portable

    write_json(OUT, {
        "format": "splatscan-compose-smoke/1",
        "started_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "machine": {"cores": os.cpu_count(), "kernel": platform.release(),
                    "docker": DOCKER_VERSION, "storage_driver": driver[0] if driver else None,
                    "compose": f"{' '.join(COMPOSE)} {COMPOSE_VERSION}"},
        "commit": sh(["git", "rev-parse", "--short", "HEAD"], check_rc=False).stdout.strip() or None,
        "images_built": BUILD,
        "swapped_services": SWAPPED,
        "passed": all(c["pass"] for c in checks) and bool(checks),
        "checks": checks,
        "phases_s": phases,
        "total_s": total,
    })
    n_fail = sum(not c["pass"] for c in checks)
    print(f"{len(checks) - n_fail}/{len(checks)} checks passed in {total / 60:.1f} min; {OUT.relative_to(ROOT)}", flush=True)
    sys.exit(1 if n_fail else 0)
PY
