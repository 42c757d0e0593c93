"""Where weights come from, and that only `latte weights download` ever downloads them."""

from __future__ import annotations

import os
from pathlib import Path
from urllib.error import URLError

import pytest
import torch
from synthetic_data import SYN_SEQ

from latte.cli import main
from latte.segmentation.weights import DOWNLOADABLE, WeightsUnavailable, resolve_weights, torch_hub_dir


def test_the_hub_folder_is_torchs_own(monkeypatch, tmp_path):
    assert torch_hub_dir() == Path(torch.hub.get_dir())  # TORCH_HOME, as the test session sets it
    monkeypatch.delenv("TORCH_HOME")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert torch_hub_dir() == Path(torch.hub.get_dir()) == tmp_path / "xdg" / "torch" / "hub"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert torch_hub_dir() == Path(torch.hub.get_dir()) == Path(os.path.expanduser("~/.cache/torch/hub"))


@pytest.mark.parametrize("key", sorted(DOWNLOADABLE))
def test_cache_file_names_are_torchvisions(key):
    source = DOWNLOADABLE[key]
    assert source.url.rsplit("/", 1)[1] == source.file_name
    assert source.cache_path.parent == torch_hub_dir() / "checkpoints"


def _no_downloads(monkeypatch):
    calls = []
    monkeypatch.setattr(torch.hub, "download_url_to_file", lambda *a, **k: calls.append(a))
    return calls


def test_the_server_never_downloads_and_says_how_to_get_weights(client, monkeypatch):
    calls = _no_downloads(monkeypatch)
    base = f"/api/frames/{SYN_SEQ}/0000000000"
    r = client.post(f"{base}/segmentation", json={"source": "maskrcnn"})
    assert r.status_code == 503 and "latte weights download --maskrcnn" in r.get_json()["detail"]
    box = {"id": "a", "center": [10, 0, -0.9], "size": [4, 1.8, 1.5], "yaw": 0}
    assert client.post(f"{base}/label", json={"box": box, "source": "maskrcnn"}).status_code == 503
    assert calls == []
    with pytest.raises(WeightsUnavailable, match="latte weights download --classifier"):
        resolve_weights(DOWNLOADABLE["classifier"])


def test_weights_download_puts_torchvisions_file_in_its_cache(monkeypatch, capsys):
    fetched = []

    def fake_download(url, dst, hash_prefix=None, progress=True):
        fetched.append((url, hash_prefix))
        Path(dst).write_bytes(b"weights")

    monkeypatch.setattr(torch.hub, "download_url_to_file", fake_download)
    source = DOWNLOADABLE["maskrcnn"]
    assert main(["weights", "download", "--maskrcnn"]) == 0
    out = capsys.readouterr().out
    assert fetched == [(source.url, "bf2d0c1e")] and source.cache_path.read_bytes() == b"weights"
    assert f"saved as {source.cache_path}" in out
    assert resolve_weights(source) == source.cache_path  # where every command looks
    assert main(["weights", "download", "--maskrcnn"]) == 0 and len(fetched) == 1  # kept, not fetched again
    assert "already in" in capsys.readouterr().out
    source.cache_path.unlink()


def test_weights_download_failures_are_clear(monkeypatch, capsys):
    def offline(url, dst, hash_prefix=None, progress=True):
        raise URLError("[Errno -2] Name or service not known")

    monkeypatch.setattr(torch.hub, "download_url_to_file", offline)
    assert main(["weights", "download", "--classifier"]) == 1
    err = capsys.readouterr().err
    assert "could not be downloaded from https://" in err and "Name or service not known" in err
    assert not DOWNLOADABLE["classifier"].cache_path.exists()
    assert main(["weights", "download"]) == 2
    assert "--maskrcnn" in capsys.readouterr().err
