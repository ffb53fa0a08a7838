"""``fish cache info|clear``: the compiled-step cache folder shown and removed."""

from fish_bringup import cli
from fish_sim.core import xla_cache


def test_info_and_clear(tmp_path, monkeypatch, capsys):
    folder = tmp_path / "jax"
    monkeypatch.setenv("FISH_JAX_CACHE", str(folder))
    assert cli.main(["cache", "info"]) == 0
    assert f"compilation cache: {folder}" in capsys.readouterr().out
    xla_cache.mark_warm("key")
    (folder / "jit_chunk-entry").write_bytes(b"x" * 2_000_000)
    assert cli.main(["cache", "info"]) == 0
    assert "2 files, 2.0 MB" in capsys.readouterr().out
    assert cli.main(["cache", "clear"]) == 0
    assert f"removed {folder} (2 files, 2.0 MB)" in capsys.readouterr().out
    assert not folder.exists()
    assert not xla_cache.is_warm("key")


def test_a_disabled_cache_has_nothing_to_clear(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("FISH_JAX_CACHE", "0")
    assert cli.main(["cache", "clear"]) == 0
    assert "disabled" in capsys.readouterr().out
    assert cli.main(["cache", "info"]) == 0
    assert "disabled" in capsys.readouterr().out


def test_a_file_in_place_of_the_folder_fails_without_traceback(tmp_path, monkeypatch, capsys):
    blocker = tmp_path / "cache"
    blocker.write_text("not a folder")
    monkeypatch.setenv("FISH_JAX_CACHE", str(blocker))
    assert cli.main(["cache", "clear"]) == 1
    assert "not a folder" in capsys.readouterr().err
    assert blocker.exists()
