"""Fixtures: the dynid command line (the package must give its numbers) and small synthetic labs made by it.

The CLI is ``$DYNID_CLI`` when set (CI sets it: it must exist), else ``target/debug/dynid`` or
``target/release/dynid`` of this checkout; tests that compare with it are skipped when none is found.
"""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SHARED_DATA = ROOT.parent / "shared" / "data"


def _find_cli():
    env = os.environ.get("DYNID_CLI")
    if env:
        p = pathlib.Path(env)
        if not p.is_file():
            raise RuntimeError(f"DYNID_CLI={env}: no such file")
        return p
    for profile in ("debug", "release"):
        p = ROOT / "target" / profile / "dynid"
        if p.is_file():
            return p
    return None


class Cli:
    def __init__(self, path):
        self.path = path

    def run(self, *args, check=True, cwd=None):
        env = dict(os.environ)
        env.setdefault("XDG_RUNTIME_DIR", "/tmp")
        r = subprocess.run(
            [str(self.path), "-q", *map(str, args)], capture_output=True, text=True, cwd=cwd, env=env
        )
        if check and r.returncode != 0:
            raise AssertionError(f"dynid {' '.join(map(str, args))} failed ({r.returncode}):\n{r.stderr}")
        return r

    def json(self, *args, cwd=None):
        return json.loads(self.run(*args, "--json", cwd=cwd).stdout)


@pytest.fixture(scope="session")
def cli():
    p = _find_cli()
    if p is None:
        pytest.skip("no dynid CLI built (cargo build) and DYNID_CLI unset")
    return Cli(p)


@pytest.fixture(scope="session")
def lab(cli, tmp_path_factory):
    """S2 (seed 2) doing the warmup series once, with the report's four IMUs; a trials CSV of two motions."""
    d = tmp_path_factory.mktemp("lab")
    cli.run("sim", "lab", "--series", "warmup", "--subject", "S2", "--repetitions", "1", "--seed", "2",
            "--imu-set", "report", "--out", d / "s2")
    motions = sorted((d / "s2" / "S2" / "warmup" / "rep01").iterdir())
    with open(d / "trials.csv", "w") as f:
        f.write("trajectory,wrench\n")
        for m in motions[:2]:
            f.write(f"{m / 'truth.csv'},{m / 'wrench.csv'}\n")
    return d


@pytest.fixture(scope="session")
def db_lab(cli, tmp_path_factory):
    """S1 (seed 1), warmup series twice: a database's recordings."""
    d = tmp_path_factory.mktemp("dblab")
    cli.run("sim", "lab", "--series", "warmup", "--subject", "S1", "--repetitions", "2", "--seed", "1",
            "--no-imu", "--out", d / "s1")
    return d
