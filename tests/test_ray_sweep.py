"""The Ray backend on a real Ray cluster: the test starts a head on 127.0.0.1 (with token
authentication, Ray's default since 2.61), runs a 4-run sweep on it and shuts the head down;
and an address where nothing listens fails fast.

The sweep connects to the head's GCS address, as a driver on a cluster node does. Through
Ray Client (``ray://``) the same sweep works, but Ray 2.61's client proxy now and then
loses the server it forks for a new driver and makes it wait 40 s (``run_sweep`` retries
that), which is no test to run in CI."""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("ray")

SWEEP = """\
seeds = 2
envs = ["RLBasics/GridWorld-v0", "RLBasics/RecyclingRobot-v0"]
algos = ["q-learning"]
timesteps = 3000
"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))  # the ephemeral range: clear of Ray's worker ports
        return s.getsockname()[1]


def _listening(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), timeout=1).close()
        return True
    except OSError:
        return False


@pytest.fixture(scope="module")
def ray_head(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, dict]]:
    """A Ray head of this test's own (its files in a folder of the test's), its address,
    and the environment a driver needs (the head's token)."""
    # a short path: Ray's unix sockets live under it and may not exceed 107 bytes
    temp = tmp_path_factory.mktemp("ray")
    env = {
        **os.environ,
        "RAY_AUTH_TOKEN": secrets.token_hex(32),
        "RAY_USAGE_STATS_ENABLED": "0",
    }
    gcs, client = _free_port(), _free_port()
    ray = Path(sys.executable).with_name("ray")
    head = subprocess.Popen(
        [str(ray), "start", "--head", "--block", "--node-ip-address=127.0.0.1",
         f"--port={gcs}", f"--ray-client-server-port={client}", "--num-cpus=2",
         "--include-dashboard=false", "--disable-usage-stats", f"--temp-dir={temp}"],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=(temp / "head.log").open("w"),
        start_new_session=True,  # its processes in one group, to stop them all
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 90
        while not (_listening(gcs) and _listening(client)):
            assert head.poll() is None, (temp / "head.log").read_text()[-3000:]
            assert time.monotonic() < deadline, "the Ray head did not start in 90 s"
            time.sleep(0.25)
        yield f"127.0.0.1:{gcs}", env
    finally:
        head.send_signal(signal.SIGTERM)  # --block: ray stops the processes it started
        try:
            head.wait(timeout=60)
        finally:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(head.pid, signal.SIGKILL)  # whatever is left


def _sweep(file: Path, store: Path, address: str, env: dict | None = None):
    return subprocess.run(
        [sys.executable, "-m", "rl_envs.cli", "sweep", str(file), "--out", str(store),
         "--backend", "ray", "--address", address, "--no-progress"],
        capture_output=True,
        text=True,
        env=env,
        timeout=300,
    )  # fmt: skip


@pytest.mark.slow
def test_a_sweep_on_a_ray_cluster(ray_head, tmp_path):
    address, env = ray_head
    file = tmp_path / "ray.toml"
    file.write_text(SWEEP)
    store = tmp_path / "store"
    proc = _sweep(file, store, address, env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "4 runs: 0 finished before, 4 run now (4 ok, 0 failed)" in proc.stdout
    rows = [json.loads(p.read_text()) for p in sorted((store / "results").glob("*.json"))]
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert {r["env_id"] for r in rows} == {"RLBasics/GridWorld-v0", "RLBasics/RecyclingRobot-v0"}
    # the same rows a local run of the same configs gives: Ray only moved them
    from baselines.sweep import run_one

    local = run_one(rows[0]["config"])
    for key in ("normalized_score", "value_error_max", "policy_agreement", "curve"):
        assert local[key] == rows[0][key]
    again = _sweep(file, store, address, env)
    assert again.returncode == 0, again.stderr[-3000:]
    assert "4 runs: 4 finished before, 0 run now" in again.stdout


def test_an_unreachable_ray_address_fails_fast(tmp_path):
    file = tmp_path / "ray.toml"
    file.write_text(SWEEP)
    port = _free_port()  # closed again: nothing listens there
    start = time.monotonic()
    proc = _sweep(file, tmp_path / "store", f"ray://127.0.0.1:{port}")
    assert proc.returncode != 0
    assert time.monotonic() - start < 30  # the interpreter's start included
    assert f"cannot reach the Ray cluster at 'ray://127.0.0.1:{port}'" in proc.stderr
    assert "Connection refused" in proc.stderr
    proc = _sweep(file, tmp_path / "store", "ray://")
    assert "--address must be ray://HOST[:PORT], HOST:PORT, auto or local" in proc.stderr
    assert not (tmp_path / "store").exists()  # checked before the store is touched
