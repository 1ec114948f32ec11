"""Every test keeps mission credentials (hrt mission writes them under $HRT_STATE_DIR) in its own folder."""

import pytest


@pytest.fixture(autouse=True)
def _state_dir(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("HRT_STATE_DIR", str(tmp_path_factory.mktemp("state")))
