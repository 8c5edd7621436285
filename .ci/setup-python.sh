#!/usr/bin/env bash
# Creates <repo>/.venv with the Python VTK readers (meshio, vtk) that the
# granbub-dem VTK reader test uses. Idempotent: does nothing when .venv already
# matches .ci/python-requirements.txt.
set -euo pipefail
cd "$(dirname "$0")/.."

req=.ci/python-requirements.txt
stamp=.venv/.granbub-requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)

if [ -x .venv/bin/python ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] \
    && .venv/bin/python -c 'import meshio, vtkmodules.vtkIOXML' 2>/dev/null; then
    echo "setup-python: .venv up to date"
    exit 0
fi

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
.venv/bin/python -m pip install --disable-pip-version-check --quiet -r "$req"
.venv/bin/python -c 'import meshio, vtkmodules.vtkIOXML; print("setup-python: meshio", meshio.__version__)'
echo "$want" > "$stamp"
