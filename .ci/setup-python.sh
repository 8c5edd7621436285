#!/usr/bin/env bash
# Creates <repo>/.venv with the Python packages the tests use (.ci/python-requirements.txt:
# the VTK readers meshio and vtk for the granbub-dem VTK reader test; maturin, pandas, pytest,
# nbclient and ipykernel for the granbub Python package), then builds the granbub wheel from
# crates/granbub-py (one release build, abi3) and installs it into .venv for
# crates/granbub-py/tests/python.rs. The requirements step does nothing when .venv already
# matches the requirements; the wheel is always rebuilt (cargo rebuilds only what changed).
set -euo pipefail
cd "$(dirname "$0")/.."

req=.ci/python-requirements.txt
stamp=.venv/.granbub-requirements.sha256
want=$(sha256sum "$req" | cut -d' ' -f1)

if [ -x .venv/bin/python ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ] \
    && .venv/bin/python -c 'import meshio, vtkmodules.vtkIOXML, pandas, pytest, nbclient, ipykernel' 2>/dev/null; then
    echo "setup-python: .venv requirements up to date"
else
    if [ ! -x .venv/bin/python ]; then
        python3 -m venv .venv
    fi
    .venv/bin/python -m pip install --disable-pip-version-check --quiet -r "$req"
    .venv/bin/python -c 'import meshio, vtkmodules.vtkIOXML; print("setup-python: meshio", meshio.__version__)'
    echo "$want" > "$stamp"
fi

# The granbub Python package: the same wheel `pip install ./crates/granbub-py` builds.
wheels=target/wheels
rm -f "$wheels"/granbub-*.whl
.venv/bin/maturin build --release --quiet -m crates/granbub-py/Cargo.toml -o "$wheels" -i .venv/bin/python
.venv/bin/python -m pip install --disable-pip-version-check --quiet --no-deps --force-reinstall "$wheels"/granbub-*.whl
.venv/bin/python -c 'import granbub; print("setup-python: granbub", granbub.__version__, "from", granbub.__file__)'
