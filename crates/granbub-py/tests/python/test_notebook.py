"""The example notebook docs/notebooks/regime_map.ipynb executes without error."""

import os

import nbformat
from nbclient import NotebookClient

from conftest import REPO


def test_regime_map_notebook_executes(cache, tmp_path, monkeypatch):
    nb = nbformat.read(REPO / "docs" / "notebooks" / "regime_map.ipynb", as_version=4)
    monkeypatch.setenv("GRANBUB_CACHE", str(cache))
    NotebookClient(nb, timeout=600, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "state_hash" in text and "U_c*" in text
    assert any("image/png" in o.get("data", {}) for o in outputs)
    assert (tmp_path / "runs" / "notebook-tiny" / "summary.json").is_file()
