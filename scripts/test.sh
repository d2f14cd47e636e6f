#!/bin/sh
# Install gafd-cad with its test extra into .venv and run the whole test suite.
# Also installs the system programs the tests drive (FreeCAD's console and GUI builds, Xvfb for
# the GUI test's virtual display, Chromium and its chromedriver for the web page's tests) when
# this runs as root with apt-get available; without them those tests skip with the reason.
# Usage: scripts/test.sh [pytest arguments]     (VENV=path to use another virtual environment)
set -eu
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    need=""
    command -v freecadcmd >/dev/null 2>&1 || need="$need freecad-python3"
    command -v freecad >/dev/null 2>&1 || need="$need freecad"
    command -v xvfb-run >/dev/null 2>&1 || need="$need xvfb xauth"
    command -v chromium >/dev/null 2>&1 || need="$need chromium"
    command -v chromedriver >/dev/null 2>&1 || need="$need chromium-driver"
    if [ -n "$need" ]; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $need >/dev/null
    fi
fi
[ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
"$VENV/bin/python" -m pip install -q --upgrade pip
"$VENV/bin/python" -m pip install -q -e '.[test]'
exec "$VENV/bin/python" -m pytest "$@"
