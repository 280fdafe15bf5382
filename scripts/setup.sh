#!/usr/bin/env bash
# Installs whatever is missing to build and test motionrecon on Debian 12:
# system packages with apt-get (through sudo when not root) and the Python
# packages into the project's virtual environment .venv. When everything is
# already there it only checks, in about a second.
#
#   scripts/setup.sh          build requirements (make demo)
#   scripts/setup.sh test     also Blender, the real BVH consumer one test imports into, the
#                             detect extra, MediaPipe Pose (requirements-detect.txt), the batch
#                             extra, Dask distributed (requirements-batch.txt), Clang and Atheris
#                             for the fuzz targets (requirements-fuzz.txt) and the linters, ruff
#                             and clang-format (requirements-lint.txt) (make test)
#   scripts/setup.sh lint     only .venv and the linters (make lint)
#   scripts/setup.sh bench    also the benchmark peers (requirements-bench.txt) and the batch
#                             extra (benchmarks/run_batch_benchmarks.py)
set -euo pipefail
cd "$(dirname "$0")/.."

apt_packages=(cmake ninja-build g++ make libglm-dev libceres-dev libgtest-dev libbenchmark-dev)
# make test also runs the fuzz targets briefly: Clang with libFuzzer and the sanitizers.
[ "${1:-}" = "test" ] && apt_packages+=(blender clang-14 libclang-rt-14-dev)
# make lint builds nothing: the linters come from PyPI into .venv.
[ "${1:-}" = "lint" ] && apt_packages=()
python=${PYTHON:-python3}

missing=()
for p in "${apt_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ! command -v "$python" >/dev/null 2>&1; then
  missing+=(python3 python3-venv python3-dev)
  python=python3
else
  # A virtual environment with pip, and the headers pybind11 compiles against.
  "$python" -c "import venv, ensurepip" 2>/dev/null || missing+=(python3-venv)
  "$python" -c "import os, sys, sysconfig; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()['include'], 'Python.h')))" \
    || missing+=(python3-dev)
fi
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -ne 0 ] && sudo=sudo
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $("$python" --version)"
  "$python" -m venv .venv
fi

install_requirements() {  # $1 = requirements file; reinstalls only when it changed
  local stamp=".venv/.stamp-$(basename "$1")-$(sha256sum "$1" | cut -c1-16)"
  if [ ! -f "$stamp" ]; then
    echo "setup: pip install -r $1"
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -r "$1"
    if [ "${2:-}" = "headless-opencv" ]; then
      # mediapipe brings opencv-contrib-python, whose cv2 (built with Qt: libGL, X11) shares the
      # folder of the headless one; reinstalled last, the headless cv2 is the one imported.
      local v
      v=$(.venv/bin/python -m pip show opencv-python-headless | sed -n 's/^Version: //p')
      .venv/bin/python -m pip install -q --force-reinstall --no-deps "opencv-python-headless==$v"
    fi
    rm -f .venv/.stamp-"$(basename "$1")"-*
    touch "$stamp"
  fi
}
if [ "${1:-}" = "lint" ]; then
  install_requirements requirements-lint.txt
  exit 0
fi
install_requirements requirements-dev.txt
if [ "${1:-}" = "test" ]; then
  install_requirements requirements-detect.txt headless-opencv
  install_requirements requirements-batch.txt
  install_requirements requirements-fuzz.txt
  install_requirements requirements-lint.txt
fi
if [ "${1:-}" = "bench" ]; then
  install_requirements requirements-bench.txt
  install_requirements requirements-batch.txt
fi
