#!/usr/bin/env bash
# Set up tin from scratch on Debian: system libraries, a virtual environment in .venv,
# and the package with every extra its tests and benchmarks use.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
# open3d (outlier filters) loads libusb-1.0; gdal-bin gives gdaldem/gdal_grid, the
# references that tests compare against.
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || need_apt+=(libusb-1.0-0)
command -v gdaldem >/dev/null 2>&1 || need_apt+=(gdal-bin)
if [ ${#need_apt[@]} -gt 0 ]; then
    if [ "$(id -u)" = 0 ]; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need_apt[@]}" >/dev/null
    else
        echo "setup: please install ${need_apt[*]} (sudo apt-get install ${need_apt[*]})" >&2
    fi
fi

PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[all]"
# Compile and cache the numba kernels the main pipeline uses, so that its first run is warm.
.venv/bin/python -m tin._warmup
