#!/usr/bin/env bash
# Set up aptk on a fresh machine: system libraries, a virtualenv in .venv, the package and its deps.
# Idempotent: a second run only reinstalls when pyproject.toml changed.
set -euo pipefail
cd "$(dirname "$0")/.."

PY=${PYTHON:-python3.11}
command -v "$PY" >/dev/null 2>&1 || PY=python3
if ! "$PY" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)'; then
  echo "setup: aptk needs Python 3.11 (found $("$PY" --version 2>&1)); set PYTHON=/path/to/python3.11" >&2
  exit 1
fi

# open3d needs libusb-1.0 at import time.
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing the Debian package libusb-1.0-0 (open3d needs it)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libusb-1.0-0 >/dev/null
  else
    echo "setup: the system library libusb-1.0 is missing; install the Debian package libusb-1.0-0 (sudo apt-get install libusb-1.0-0), then rerun" >&2
    exit 1
  fi
fi

# The annotation tool's browser tests drive Debian's chromium through Playwright (no browser download).
if ! command -v chromium >/dev/null 2>&1; then
  if [ "$(id -u)" = "0" ] && command -v apt-get >/dev/null 2>&1; then
    echo "setup: installing the Debian package chromium (browser tests of aptk annotate)"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
  else
    echo "setup: chromium is missing; the annotate browser tests will skip (sudo apt-get install chromium)" >&2
  fi
fi

stamp=.venv/.aptk-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv"
  "$PY" -m venv .venv
fi
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  echo "setup: installing aptk and its dependencies into .venv (torch is pinned to the CPU build 2.13.0)"
  .venv/bin/python -m pip install -q --disable-pip-version-check -U pip
  .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[test]'
  echo "$want" > "$stamp"
fi
.venv/bin/python -c 'import toolkit, open3d, gtsam, torch, rerun' || { echo "setup: the installed environment does not import; remove .venv and rerun" >&2; exit 1; }
echo "setup: ready (.venv/bin/aptk)"
