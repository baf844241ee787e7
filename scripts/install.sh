#!/usr/bin/env bash
# One-command install of suctionkit and everything its tests need, on Debian or Ubuntu:
#
#     bash scripts/install.sh
#
# 1. Debian packages, only those missing: libusb-1.0-0 (open3d imports libusb-1.0.so.0) and
#    chromium (the inspector's browser tests; Playwright never downloads a browser). This step
#    runs apt-get, so it needs root or sudo; without either it stops and says what to run.
#    SUCTIONKIT_SKIP_APT=1 skips it (install the two packages yourself, or go without the
#    browser tests, which then skip).
# 2. pip, into the active Python (a virtual environment if one is active): torch==2.13.0 first
#    (the CPU build; any other spec pulls a multi-GB CUDA build), then an editable install of
#    this clone with the extras in SUCTIONKIT_EXTRAS (default all,test).
#
# Afterwards `python -m pytest` passes. Python 3.10 or newer.
set -euo pipefail
cd "$(dirname "$0")/.."

PYTHON="${PYTHON:-python}"
EXTRAS="${SUCTIONKIT_EXTRAS:-all,test}"

if [ "${SUCTIONKIT_SKIP_APT:-0}" != "1" ]; then
    need_apt=()
    dpkg -s libusb-1.0-0 >/dev/null 2>&1 || need_apt+=(libusb-1.0-0)   # open3d
    command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)          # inspector browser tests
    if [ ${#need_apt[@]} -gt 0 ]; then
        if [ "$(id -u)" -eq 0 ]; then
            SUDO=()
        elif command -v sudo >/dev/null 2>&1; then
            SUDO=(sudo)
        else
            echo "install.sh: the Debian packages ${need_apt[*]} are missing and installing them" \
                 "needs root: run 'apt-get install ${need_apt[*]}' as root, or rerun with" \
                 "SUCTIONKIT_SKIP_APT=1 (open3d fails to import without libusb-1.0-0)" >&2
            exit 1
        fi
        echo "install.sh: apt-get install ${need_apt[*]}"
        "${SUDO[@]}" apt-get update -qq
        DEBIAN_FRONTEND=noninteractive "${SUDO[@]}" apt-get install -y -qq "${need_apt[@]}"
    fi
fi

echo "install.sh: pip install torch==2.13.0 and -e '.[${EXTRAS}]'"
"$PYTHON" -m pip install -q torch==2.13.0
"$PYTHON" -m pip install -q -e ".[${EXTRAS}]"
