#!/usr/bin/env bash
# What a machine with an NVIDIA GPU gives the episode, and what each GPU path is: run it when one
# is at hand, nothing else depends on it.
#
#   bash benchmarks/gpu_check.sh OUT [--facts-only]
#
# Writes OUT/facts.json (the GPU, whether torch and pycolmap see CUDA, which OpenGL renderer
# MuJoCo's EGL context gets) and, unless --facts-only, OUT/episode_bench.txt (the ci episode's
# stages against their libraries, benchmarks/episode_bench.py) and OUT/segment_bench.txt. Where
# pycolmap has CUDA the reconstruction takes COLMAP's PatchMatch stereo, and the segment stage
# runs torch on CUDA; MuJoCo renders through EGL on the NVIDIA driver when it is installed.
# `make venv` installs the CPU builds; for the GPU paths install into the venv first, e.g.
#   .venv/bin/pip install pycolmap-cuda12==4.2.1 torch==2.13.0 --index-url <a CUDA wheel index>
# (pycolmap-cuda12 in place of pycolmap; facts.json says what was found).
set -euo pipefail
out=${1:?give a folder for the figures: bash benchmarks/gpu_check.sh OUT [--facts-only]}
mkdir -p "$out"
root=$(cd "$(dirname "$0")/.." && pwd)
python=${PYTHON:-$root/.venv/bin/python}
export MUJOCO_GL=${MUJOCO_GL:-egl}

"$python" - "$out/facts.json" <<'EOF'
import json, subprocess, sys

facts = {}
try:
    facts["nvidia_smi"] = subprocess.run(["nvidia-smi", "--query-gpu=name,driver_version,memory.total",
                                          "--format=csv,noheader"], capture_output=True, text=True,
                                         check=True).stdout.strip()
except (OSError, subprocess.CalledProcessError) as err:
    facts["nvidia_smi"] = f"unavailable ({err})"
import torch

facts["torch"] = torch.__version__
facts["torch_cuda"] = torch.cuda.is_available()
facts["torch_device"] = torch.cuda.get_device_name(0) if torch.cuda.is_available() else None
import pycolmap

facts["pycolmap"] = pycolmap.__version__
facts["pycolmap_cuda"] = bool(pycolmap.has_cuda)
import mujoco
from mujoco import gl_context
from OpenGL import GL

context = gl_context.GLContext(64, 64)
context.make_current()
facts["mujoco"] = mujoco.__version__
facts["opengl_vendor"] = GL.glGetString(GL.GL_VENDOR).decode()
facts["opengl_renderer"] = GL.glGetString(GL.GL_RENDERER).decode()
context.free()
with open(sys.argv[1], "w") as f:
    json.dump(facts, f, indent=1)
print(json.dumps(facts, indent=1))
EOF

if [[ "${2:-}" == "--facts-only" ]]; then
    exit 0
fi
"$python" "$root/benchmarks/episode_bench.py" --workdir "$out/episodes" --presets ci | tee "$out/episode_bench.txt"
"$python" "$root/benchmarks/segment_bench.py" | tee "$out/segment_bench.txt"
