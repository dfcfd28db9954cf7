#!/usr/bin/env bash
# The GPU path in one run (bench/gpu_check.py): finds a Python with torch, adds what
# the parts import and it lacks, runs every part and writes bench/results/gpu.json.
#
#   bash bench/gpu_check.sh [--cpu-smoke] [--trained-splat] [gpu_check.py options]
#     --trained-splat: afterwards, bench/trained_splat.py with gsplat on corridor and office medium
#     (30k iterations each; about 10 more minutes) -> bench/results/trained_splat_cuda.json
#   bash bench/gpu_check.sh --fetch-wheels   # where PyPI is reachable: the wheels a bare GPU machine lacks, into .whl/
#
# Python, first found: $SPLATSCAN_PY; the project's venv (scripts/venv.sh's, $SPLATSCAN_VENV or
# ~/.cache/splatscan/venv) if it holds torch; the machine's python3 if it holds torch; else a
# new venv from scripts/venv.sh (torch 2.14.1 from the package index: minutes). On a CUDA
# machine the packages it lacks go into $SPLATSCAN_GPU_SITE (/tmp/splatscan-gpu-site), with
# --no-deps: from the wheels in .whl/ when there are any, else from the package index (60 s at
# most). The JSON's environment.how says which of these happened.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
t0=$(date +%s)
site="${SPLATSCAN_GPU_SITE:-/tmp/splatscan-gpu-site}"
wheels="${SPLATSCAN_WHEELS:-$root/.whl}"
# import name:pip name of what the parts import (gsplat's own needs included)
needs=(gsplat:gsplat pytorch_msssim:pytorch-msssim segment_anything:segment-anything pycocotools:pycocotools
       plyfile:plyfile transformers:transformers numba:numba scipy:scipy cv2:opencv-python-headless PIL:pillow
       pytest:pytest jaxtyping:jaxtyping rich:rich ninja:ninja)
lacking=(gsplat pytorch-msssim segment-anything pycocotools plyfile)  # not in the GPU machines' image

if [ "${1:-}" = "--fetch-wheels" ]; then
  mkdir -p "$wheels"
  plats=()
  for p in manylinux_2_28_x86_64 manylinux_2_27_x86_64 manylinux_2_17_x86_64 manylinux2014_x86_64 manylinux1_x86_64; do
    plats+=(--platform "$p")
  done
  python3 -m pip download -q --no-deps --only-binary=:all: --python-version "${GPU_PYTHON_VERSION:-3.12}" \
    --implementation cp "${plats[@]}" -d "$wheels" "${lacking[@]}" || exit
  ls -l "$wheels"
  echo "carry .whl (git ignores it) to the GPU machine; this script installs from it there"
  exit 0
fi

has_torch() { [ -x "$(command -v "$1" 2>/dev/null)" ] && "$1" -c "import torch" >/dev/null 2>&1; }
venv="${SPLATSCAN_VENV:-$HOME/.cache/splatscan/venv}"
if [ -n "${SPLATSCAN_PY:-}" ]; then
  py="$SPLATSCAN_PY"; how="SPLATSCAN_PY ($py)"
elif has_torch "$venv/bin/python"; then
  py="$venv/bin/python"; how="the project's venv ($venv)"
elif has_torch python3; then
  py="$(command -v python3)"; how="the machine's python3 and its own torch (not the project's pinned 2.14.1)"
elif made="$(PYTHON="${PYTHON:-$(command -v python3.11 || command -v python3)}" timeout 420 bash scripts/venv.sh)"; then
  py="$made/bin/python"; how="a new venv from scripts/venv.sh ($made)"
else
  py="$(command -v python3)"; how="no python with torch found and scripts/venv.sh failed: $py as it is"
fi

export PYTHONPATH="$root/shared:$root:$site${PYTHONPATH:+:$PYTHONPATH}"
missing() {
  "$py" - "${needs[@]}" <<'EOF'
import importlib.util, sys
print(" ".join(spec for m, spec in (a.split(":") for a in sys.argv[1:]) if importlib.util.find_spec(m) is None))
EOF
}
cuda="$("$py" -c "import torch; print(int(torch.cuda.is_available()))" 2>/dev/null || echo 0)"
want="$(missing)"
case " $* " in *" --cpu-smoke "*) smoke=1 ;; *) smoke=0 ;; esac
if [ -n "$want" ] && [ "$cuda" = 1 ] && [ "$smoke" = 0 ]; then
  pipi=("$py" -m pip install -q --disable-pip-version-check --no-deps --no-compile --target "$site" --upgrade)
  if compgen -G "$wheels/*.whl" >/dev/null; then
    if "${pipi[@]}" --no-index "$wheels"/*.whl >&2; then how="$how + wheels from $wheels"
    else how="$how; installing the wheels from $wheels failed"; fi
  elif timeout 60 "${pipi[@]}" --timeout 10 --retries 1 $want >&2; then
    how="$how + from the package index: $want"
  else
    how="$how; pip could not install $want (no package index reachable?)"
  fi
  want="$(missing)"
fi
[ -n "$want" ] && how="$how; still missing: $want"
setup=$(( $(date +%s) - t0 ))
echo "[gpu_check] python: $how (${setup} s)" >&2
export SPLATSCAN_GPU_ENV="$how" SPLATSCAN_GPU_SETUP_S="$setup"
args=(); trained=0
for a in "$@"; do [ "$a" = "--trained-splat" ] && trained=1 || args+=("$a"); done
"$py" bench/gpu_check.py --budget "$(( setup < 330 ? 450 - setup : 120 ))" "${args[@]}"
rc=$?
if [ "$trained" = 1 ] && [ "$cuda" = 1 ]; then
  # the codebook on splats gsplat trained (30k iterations) against the same scans' surface splats
  "$py" bench/trained_splat.py --device cuda --iterations 30000 --presets corridor,office --sizes medium \
    --variant default --variant gaga --work "${SPLATSCAN_GPU_WORK:-/tmp/splatscan-gpu-trained}" \
    --results bench/results/trained_splat_cuda.json || rc=$?
fi
exit $rc
