"""Shared fixtures of the Python tests: the repository, the CLI binary, a short log."""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
MAP = ROOT / "maps" / "three_boxes.toml"


def pqs_bin():
    """The `pqs` binary the CLI comparisons run (PQS_BIN, else target/debug/pqs)."""
    path = os.environ.get("PQS_BIN") or str(ROOT / "target" / "debug" / "pqs")
    return path if os.path.exists(path) else None


def run_cli(*args, check=True):
    """Runs the CLI; returns the completed process."""
    exe = pqs_bin()
    if exe is None:
        pytest.skip("no pqs binary (set PQS_BIN)")
    return subprocess.run([exe, *map(str, args)], capture_output=True, text=True, check=check)


@pytest.fixture(scope="session")
def three_boxes():
    import pqs

    return pqs.Map.load(MAP)


@pytest.fixture(scope="session")
def short_log(tmp_path_factory, three_boxes):
    import pqs

    path = tmp_path_factory.mktemp("logs") / "sim.mcap"
    pqs.simulate(three_boxes, path, seed=11, duration=20.0)
    return path


@pytest.fixture()
def workdir(tmp_path):
    return tmp_path


__all__ = ["ROOT", "MAP", "pqs_bin", "run_cli", "shutil"]
