"""backend=dask gives the loky results, on a LocalCluster and on a separately started scheduler + workers, also
when a worker is killed mid-sweep; with every worker gone the sweep stops and keeps its chunks."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from spap.cli import EXIT_RUN_FAILED
from spap.episode.simulate import TIMING_COLUMNS
from spap.sweep.runner import run_sweep
from tests.conftest import (
    ROOT,
    SMOKE,
    assert_one_line_error,
    run_cli,
    run_process,
    typed,
    untracked,
    wait_for_chunks,
)

pytestmark = pytest.mark.sumo
BASE = [SMOKE, "planner=spap", "episodes=16", "seed=2", "backend.chunk_episodes=3"]


def _frame(*overrides: str) -> pd.DataFrame:
    return run_sweep(typed(overrides=[*BASE, *overrides])).drop(columns=list(TIMING_COLUMNS))


@pytest.fixture(scope="module")
def loky_result() -> pd.DataFrame:
    return _frame("n_jobs=1")


def test_dask_local_cluster_equals_loky(loky_result: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(_frame("backend=dask", "n_jobs=2"), loky_result, check_exact=True)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


@dataclass
class Cluster:
    """A scheduler and worker processes started by the dask CLI on 127.0.0.1, each in its own process group."""

    address: str
    scheduler: subprocess.Popen[bytes]
    workers: list[subprocess.Popen[bytes]]

    def kill_worker(self, index: int) -> None:
        """SIGKILL a worker's nanny and worker process: the machine it ran on is gone."""
        os.killpg(self.workers[index].pid, signal.SIGKILL)
        self.workers[index].wait(timeout=30)

    def stop(self) -> None:
        for process in [*self.workers, self.scheduler]:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGTERM)
                process.wait(timeout=30)


def _start_cluster(protocol: str = "tcp", tls: list[str] | None = None) -> Cluster:
    """``dask scheduler`` and two ``dask worker --nthreads 1`` on a free port of 127.0.0.1 (with ``tls``: the
    scheduler's and workers' ``--tls-*`` flags), each in its own process group; running when returned."""
    dask = str(Path(sys.executable).with_name("dask"))
    port = _free_port()
    address = f"{protocol}://127.0.0.1:{port}"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "start_new_session": True}
    flags = tls or []
    started = Cluster(
        address,
        subprocess.Popen(
            [
                dask,
                "scheduler",
                "--protocol",
                protocol,
                "--host",
                "127.0.0.1",
                "--port",
                str(port),
                "--no-dashboard",
                *flags,
            ],
            **quiet,
        ),
        [],
    )
    try:
        for _ in range(2):
            started.workers.append(
                subprocess.Popen(
                    [
                        dask,
                        "worker",
                        address,
                        "--nthreads",
                        "1",
                        "--no-dashboard",
                        "--host",
                        "127.0.0.1",
                        *flags,
                    ],
                    **quiet,
                )
            )
        from dask.distributed import Client
        from distributed.security import Security

        security = (
            Security(
                tls_ca_file=flags[1],
                tls_client_cert=flags[3],
                tls_client_key=flags[5],
                require_encryption=True,
            )
            if tls
            else None
        )
        deadline = time.monotonic() + 60
        with Client(address, timeout=30, security=security) as client:
            while len(client.scheduler_info()["workers"]) < 2:
                assert time.monotonic() < deadline, "dask workers did not start"
                time.sleep(0.2)
    except BaseException:
        started.stop()
        raise
    return started


@pytest.fixture
def cluster() -> Iterator[Cluster]:
    """A plain (tcp) scheduler and two workers, stopped afterwards."""
    started = _start_cluster()
    try:
        yield started
    finally:
        started.stop()


def make_certificates(folder: Path) -> dict[str, Path]:
    """A certificate authority and one certificate it signs for 127.0.0.1 (scheduler, workers and client
    share it here; a cluster gives each its own), as PEM files: ca, cert, key."""
    import datetime

    from cryptography import x509
    from cryptography.hazmat.primitives import hashes, serialization
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    now = datetime.datetime.now(datetime.timezone.utc)
    ca_key, key = ec.generate_private_key(ec.SECP256R1()), ec.generate_private_key(ec.SECP256R1())
    ca_name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "spap test CA")])
    ca = (
        x509.CertificateBuilder()
        .subject_name(ca_name)
        .issuer_name(ca_name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        .sign(ca_key, hashes.SHA256())
    )
    import ipaddress

    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, "127.0.0.1")]))
        .issuer_name(ca_name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=1))
        .add_extension(
            x509.SubjectAlternativeName([x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]),
            critical=False,
        )
        .sign(ca_key, hashes.SHA256())
    )
    paths = {name: folder / f"{name}.pem" for name in ("ca", "cert", "key")}
    paths["ca"].write_bytes(ca.public_bytes(serialization.Encoding.PEM))
    paths["cert"].write_bytes(cert.public_bytes(serialization.Encoding.PEM))
    paths["key"].write_bytes(
        key.private_bytes(
            serialization.Encoding.PEM,
            serialization.PrivateFormat.PKCS8,
            serialization.NoEncryption(),
        )
    )
    return paths


def test_a_sweep_on_a_tls_secured_cluster_equals_loky_and_a_client_without_certificates_is_refused(
    loky_result: pd.DataFrame, tmp_path: Path
) -> None:
    """docs/scale.md's safe recipe: scheduler and workers with --tls-*, the sweep with backend.tls_*."""
    pem = make_certificates(tmp_path)
    tls = [
        "--tls-ca-file",
        str(pem["ca"]),
        "--tls-cert",
        str(pem["cert"]),
        "--tls-key",
        str(pem["key"]),
    ]
    started = _start_cluster("tls", tls)
    try:
        keys = [
            "backend=dask",
            f"backend.address={started.address}",
            f"backend.tls_ca_file={pem['ca']}",
            f"backend.tls_cert_file={pem['cert']}",
            f"backend.tls_key_file={pem['key']}",
        ]
        pd.testing.assert_frame_equal(_frame(*keys), loky_result, check_exact=True)
        # a tls:// address without the client's certificate: one line naming the key
        result = run_cli(
            "pipelines.sweep",
            "planner=idm1",
            "episodes=5",
            "backend=dask",
            f"backend.address={started.address}",
            f"hydra.run.dir={tmp_path / 'refused'}",
        )
        assert_one_line_error(result, "backend.tls_ca_file", "a tls:// address needs")
    finally:
        started.stop()


def test_dask_on_a_separately_started_cluster_equals_loky(
    loky_result: pd.DataFrame, cluster: Cluster
) -> None:
    pd.testing.assert_frame_equal(
        _frame("backend=dask", f"backend.address={cluster.address}"), loky_result, check_exact=True
    )


LOSS = [SMOKE, "planner=spap", "episodes=30", "seed=2", "backend.chunk_episodes=3"]


def _start_sweep(run_dir: Path, *args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [
            sys.executable,
            "-m",
            "pipelines.sweep",
            *untracked("pipelines.sweep", tuple(args)),
            f"hydra.run.dir={run_dir}",
        ],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )


def test_a_worker_killed_mid_sweep_changes_no_result(cluster: Cluster, tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    process = _start_sweep(run_dir, *LOSS, "backend=dask", f"backend.address={cluster.address}")
    wait_for_chunks(process, run_dir, 2)
    cluster.kill_worker(0)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr.decode()[-3000:]
    # loky, in this process
    expected = run_sweep(typed(overrides=LOSS)).drop(columns=list(TIMING_COLUMNS))
    got = pd.read_parquet(run_dir / "episodes.parquet").drop(columns=list(TIMING_COLUMNS))
    pd.testing.assert_frame_equal(got, expected, check_exact=True)


def test_with_every_worker_gone_the_sweep_stops_and_keeps_its_chunks(
    cluster: Cluster, tmp_path: Path
) -> None:
    run_dir = tmp_path / "run"
    process = _start_sweep(
        run_dir,
        *LOSS,
        "backend=dask",
        f"backend.address={cluster.address}",
        "backend.no_worker_timeout_s=3",
    )
    wait_for_chunks(process, run_dir, 1)
    cluster.kill_worker(0)
    cluster.kill_worker(1)
    _, stderr = process.communicate(timeout=120)
    text = stderr.decode()
    errors = [line for line in text.splitlines() if line.startswith("error: ")]
    assert process.returncode == EXIT_RUN_FAILED and len(errors) == 1, text[-3000:]
    assert "no dask worker" in errors[0] and "backend.no_worker_timeout_s" in errors[0]
    assert "resume=true" in text and "Traceback" not in text
    assert (
        list((run_dir / "chunks").glob("episodes_*.parquet"))
        and not (run_dir / "episodes.parquet").exists()
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (
            ["backend=dask", "backend.address=tcp://127.0.0.1:1", "backend.connect_timeout_s=1"],
            "no dask scheduler answers",
        ),
        (["backend=dask", "backend.address=localhost"], "tcp://HOST:8786"),
        (["backend.address=tcp://127.0.0.1:8786"], "backend=dask"),
        (
            ["backend=dask", "backend.address=tcp://127.0.0.1:8786", "backend.tls_ca_file=ca.pem"],
            "only with a tls:// backend.address",
        ),
        (
            [
                "backend=dask",
                "backend.address=tls://127.0.0.1:8786",
                "backend.tls_ca_file=/nope/ca.pem",
                "backend.tls_cert_file=/nope/cert.pem",
                "backend.tls_key_file=/nope/key.pem",
            ],
            "an existing PEM file",
        ),
    ],
)
def test_bad_dask_settings_are_one_clear_line(
    args: list[str], message: str, tmp_path: Path
) -> None:
    out = tmp_path / "run"
    assert_one_line_error(
        run_cli("pipelines.sweep", "planner=idm1", "episodes=5", *args, f"hydra.run.dir={out}"),
        message,
    )
    assert not (out / "episodes.parquet").exists()


def test_a_task_that_keeps_killing_its_dask_worker_stops_the_sweep_with_one_line(
    tmp_path: Path,
) -> None:
    """dask gives up on a task whose workers all died (KilledWorker); the sweep runs its unfinished chunks
    again like loky's, then stops with one line, its finished chunks kept."""
    out = tmp_path / "run"
    result = run_process(
        "pipelines.sweep",
        SMOKE,
        "planner=idm1",
        "planner._target_=tests.faulty.FaultyPlanner",
        "episodes=12",
        "backend.chunk_episodes=2",
        "backend=dask",
        "on_failure=carry_on",
        f"hydra.run.dir={out}",
        env={
            "SPAP_TEST_KILL_MARKER": str(tmp_path),
            "SPAP_TEST_KILL_ALWAYS": "1",
            "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "0",
        },
    )  # give up at the first death
    errors = [line for line in result.stderr.splitlines() if line.startswith("error: ")]
    assert result.returncode == EXIT_RUN_FAILED and len(errors) == 1, result.stderr[-3000:]
    assert "died 3 times" in errors[0] and result.stderr.count("a worker process died") == 2
    assert "Traceback" not in result.stderr and not (out / "episodes.parquet").exists()
    assert list((out / "chunks").glob("episodes_*.parquet"))
