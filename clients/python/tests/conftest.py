"""Fixtures of the tumbler_dem tests: a real `demd serve` on a free loopback port, tiny jobs.

Run by ctest (`python_client`, clients/python/CMakeLists.txt) with PYTHONPATH on the build tree's
package and DEMD_PATH the demd binary; by hand:

    PYTHONPATH=build/clients/python/lib DEMD_PATH=build/server/demd \\
        /usr/bin/python3 -m pytest -p no:cacheprovider clients/python/tests
"""
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

import tumbler_dem

REPO = Path(__file__).resolve().parents[3]
DEMD = os.environ.get("DEMD_PATH", str(REPO / "build" / "server" / "demd"))

# Twelve trajectory seeds: more than ten, so that the datasets' names (0 .. 11) sort differently
# by name and by number.
SEEDS_X = [round(-0.06 + 0.01 * k, 3) for k in range(12)]


def tiny_spec(**changes):
    """A real job that ends in a second or two: ~160 particles of 8 mm at 60 rpm, a short window
    (tests/server/test_util.h TinySpec)."""
    spec = dict(fill=0.05, roughness=0.0, rpm=60, d=0.008, settle_time=0.05,
                warmup_revolutions=0.0, sample_revolutions=0.02, threads=1, name="tiny")
    spec.update(changes)
    return spec


# The job of the `finished` fixture; submitted again, it returns that job's result at once.
FINISHED_SPEC = tiny_spec(outputs=dict(trajectory_seeds_x=SEEDS_X))


class Demd:
    """`demd serve` as a child on 127.0.0.1: on `port`, or on a free port (0) read from
    --port-file."""

    def __init__(self, data_dir: Path, *extra_args: str, workers: int = 2, port: int = 0):
        if not os.access(DEMD, os.X_OK):
            raise RuntimeError(f"demd not found at {DEMD}: build it, or set DEMD_PATH")
        data_dir.mkdir(parents=True, exist_ok=True)
        port_file = data_dir / "port"
        port_file.unlink(missing_ok=True)
        self.log = data_dir / "demd.log"
        with open(self.log, "ab") as log:
            self.process = subprocess.Popen(
                [DEMD, "serve", "--data-dir", str(data_dir), "--workers", str(workers),
                 "--port-file", str(port_file), "--listen", f"127.0.0.1:{port}", *extra_args],
                stdout=log, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            text = port_file.read_text().strip() if port_file.exists() else ""
            if text.isdigit():
                self.port = int(text)
                self.address = f"127.0.0.1:{self.port}"
                return
            if self.process.poll() is not None:
                break
            time.sleep(0.02)
        self.stop()
        raise RuntimeError(f"demd did not start: {self.log.read_text()}")

    def stop(self) -> None:
        """SIGTERM (demd drains: running jobs are checkpointed) and wait."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()


@pytest.fixture(scope="session")
def demd(tmp_path_factory):
    server = Demd(tmp_path_factory.mktemp("demd"))
    yield server
    server.stop()


@pytest.fixture(scope="session")
def client(demd):
    with tumbler_dem.Client(demd.address, token="") as c:
        yield c


@pytest.fixture(scope="session")
def finished(client):
    """A tiny job with twelve trajectory seeds, watched live to its end: (job, events)."""
    job = client.submit(**FINISHED_SPEC)
    events = list(job.watch())
    return job.wait(timeout=120), events


@pytest.fixture(scope="session")
def result_file(finished, tmp_path_factory):
    job, _ = finished
    return job.fetch(tmp_path_factory.mktemp("fetch") / "result.h5")
