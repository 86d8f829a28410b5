"""The study's cluster (issue 36): a scheduler lost mid-study is one line with the rows kept and
the command that resumes it (run as printed, it completes the rest, each case once); a worker
pool lost likewise; a ``tls://`` scheduler and worker started by hand with certificates the test
makes give the rows of the study run locally; TLS settings that cannot work and a worker timeout
that is not positive are refused before anything starts; the progress bar ends its terminal line
before the report.

The oracle is the study run in this process, case after case, without Dask: every file a
cluster writes must equal its bytes. The clusters are ``dask scheduler`` / ``dask worker``
processes as a user starts them (the lost-pool test: an in-process one); the study is
test_study's 3 × 3 grid on the paper's arm.
"""

from __future__ import annotations

import contextlib
import io
import re
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from impact_bringup.study.case import StudySpec, run_case
from impact_bringup.study.cli import main as study_main
from impact_bringup.study.cli import parser, run_study, spec_from_args
from impact_bringup.study.cluster import tls_security
from impact_bringup.study.engine import StudyEngine, StudyRun
from impact_bringup.study.progress import ProgressBar
from impact_bringup.study.store import ResultStore
from impact_bringup.study.surface import plane_grid

PAPER = StudySpec(robot="paper_3r", starts=16)  # test_study's study
PAPER_GRID = plane_grid((2.0, 0.0), (-1.0, 0.0), (0.6, 0.1), (3, 3))
#: the same study as options of the command
ARGS = ["--robot", "paper_3r", "--starts", "16", "--center", "2", "0", "--normal", "-1", "0",
        "--size", "0.6", "0.1", "--grid", "3", "3"]  # fmt: skip
PROGRESS = re.compile(r"^\[[#-]+\] \d+/\d+ cases ")


@pytest.fixture(scope="module")
def local(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """``results.csv`` of the study run here, case after case, without a cluster."""
    assert spec_from_args(parser().parse_args(ARGS)) == PAPER
    store = ResultStore(tmp_path_factory.mktemp("local"), PAPER.columns(), {"key": PAPER.key()})
    for point in PAPER_GRID:
        store.add(run_case(PAPER, point))
    store.finish([p.case_id for p in PAPER_GRID])
    return store.path.read_bytes()


def _rows(text: str) -> dict[str, str]:
    """A results file's lines by case id (its first cell)."""
    return {line.split(",")[0]: line for line in text.splitlines()[1:]}


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _dask(*args: str) -> subprocess.Popen[bytes]:
    """``dask <args> --no-dashboard`` as a user starts it."""
    return subprocess.Popen(
        [sys.executable, "-m", "dask", *args, "--no-dashboard"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip


def _listening(port: int) -> None:
    """Wait until something accepts connections at ``port`` (a scheduler starting)."""
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline:
        with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), 1.0):
            return
        time.sleep(0.1)
    pytest.fail(f"no scheduler at port {port} within 60 s")


@contextlib.contextmanager
def _cluster(port: int, *tls: str, nanny: bool = True) -> Iterator[list[subprocess.Popen[bytes]]]:
    """A scheduler at ``port`` and one worker of one thread (``tls``: their TLS options)."""
    scheme = "tls" if tls else "tcp"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port),
                   *(("--protocol", "tls") if tls else ()), *tls)]  # fmt: skip
    procs.append(_dask("worker", f"{scheme}://127.0.0.1:{port}", "--nworkers", "1",
                       "--nthreads", "1", *(() if nanny else ("--no-nanny",)), *tls))  # fmt: skip
    try:
        _listening(port)
        yield procs
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


def test_a_lost_scheduler_is_one_line_and_its_command_resumes_the_study(
    local: bytes, tmp_path: Path
) -> None:
    """The scheduler SIGKILLed after the second row: exit 1, one line on stderr (beside the
    progress bar's) with the rows kept and the command; the rows kept are the oracle's; the
    command, run as printed against a new cluster at the address, computes only the rest and
    leaves the oracle's file, each case once."""
    port, out = _free_port(), tmp_path / "out"
    command = [sys.executable, "-m", "impact_bringup.study", *ARGS,
               "--address", f"tcp://127.0.0.1:{port}", "--out", str(out)]  # fmt: skip
    with _cluster(port) as procs:
        study = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                 text=True)  # fmt: skip
        results, deadline = out / "results.csv", time.monotonic() + 120.0
        while study.poll() is None and time.monotonic() < deadline:
            if results.exists() and len(results.read_text().splitlines()) >= 3:
                break
            time.sleep(0.02)
        procs[0].send_signal(signal.SIGKILL)  # the scheduler, after two rows
        stdout, stderr = study.communicate(timeout=120)
    kept = _rows(results.read_text())
    assert 2 <= len(kept) < len(PAPER_GRID), "the study ended before the scheduler was lost"
    assert study.returncode == 1
    assert "Traceback" not in stderr and stdout == ""
    *bar, report = stderr.strip().splitlines()
    assert all(PROGRESS.match(line) for line in bar), bar
    match = re.fullmatch(
        rf"error: lost the connection to the Dask scheduler at tcp://127\.0\.0\.1:{port}; "
        rf"(\d+)/9 rows kept in (\S+); resume \(the finished rows are skipped\) with a "
        rf"scheduler at tcp://127\.0\.0\.1:{port} again \(or another --address\): (cd .+)",
        report,
    )
    assert match, report
    assert int(match[1]) == len(kept) and Path(match[2]) == results.resolve()
    oracle = _rows(local.decode())
    assert all(kept[case] == oracle[case] for case in kept)  # the rows kept, unchanged

    with _cluster(port):
        resumed = subprocess.run(match[3], shell=True, capture_output=True, text=True,
                                 timeout=300, check=False)  # fmt: skip
    assert resumed.returncode == 0, resumed.stderr
    assert f"9/9 cases in {results} ({9 - len(kept)} computed now" in resumed.stdout
    assert results.read_bytes() == local  # each case once, the oracle's rows


def test_a_lost_worker_pool_ends_the_run_with_the_rows_kept(local: bytes, tmp_path: Path) -> None:
    """An in-process cluster's only worker closed after the second row: the run stops once
    there has been no worker for ``worker_timeout`` (Dask alone would wait for ever), says so,
    and keeps the rows written (the oracle's)."""
    from dask.distributed import LocalCluster

    cluster = LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                           dashboard_address=None)  # fmt: skip

    ran: list[tuple[ResultStore, StudyRun]] = []

    def close_the_pool(done: int, total: int) -> None:
        if done == 2:
            cluster.scale(0)

    def run(engine: StudyEngine) -> None:
        ran.append(run_study(PAPER, PAPER_GRID, tmp_path, engine=engine, quiet=True,
                             on_row=close_the_pool))  # fmt: skip

    with cluster, StudyEngine(cluster.scheduler_address, worker_timeout=0.5) as engine:
        runner = threading.Thread(target=run, args=(engine,))
        runner.start()
        runner.join(timeout=120)  # without the engine's watchdog, Dask would wait for ever
        assert ran, "the run still waits for a worker after 120 s"
    store, result = ran[0]
    assert result.lost == f"no Dask worker at {cluster.scheduler_address} for 0.5 s"
    assert 2 <= result.written < len(PAPER_GRID) and not result.failed
    kept, oracle = _rows(store.path.read_text()), _rows(local.decode())
    assert len(kept) == result.written and all(kept[c] == oracle[c] for c in kept)


@pytest.fixture(scope="module")
def certificates(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A self-signed CA and one certificate it signed for 127.0.0.1 and localhost (server and
    client use: the scheduler's, the worker's and the study's), made with the openssl command
    (the cryptography package is not in the lock)."""
    openssl = shutil.which("openssl")
    if openssl is None:
        pytest.skip("the TLS test makes its certificates with the openssl command: not found")
    folder = tmp_path_factory.mktemp("tls")
    (folder / "leaf.ext").write_text(
        "basicConstraints=CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\n"
        "extendedKeyUsage=serverAuth,clientAuth\nsubjectAltName=IP:127.0.0.1,DNS:localhost\n"
        "subjectKeyIdentifier=hash\nauthorityKeyIdentifier=keyid\n"
    )
    ec = ["-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes"]
    for cmd in (
        ["req", "-x509", *ec, "-keyout", "ca.key", "-out", "ca.pem", "-days", "2",
         "-subj", "/CN=impact study test CA", "-addext", "basicConstraints=critical,CA:TRUE",
         "-addext", "keyUsage=critical,keyCertSign,cRLSign"],
        ["req", "-new", *ec, "-keyout", "node.key", "-out", "node.csr", "-subj", "/CN=localhost"],
        ["x509", "-req", "-in", "node.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-set_serial",
         "2", "-days", "2", "-extfile", "leaf.ext", "-out", "node.pem"],
    ):  # fmt: skip
        subprocess.run([openssl, *cmd], cwd=folder, check=True, capture_output=True, timeout=60)
    return {name: folder / name for name in ("ca.pem", "node.pem", "node.key")}


def _tls_options(certs: dict[str, Path]) -> list[str]:
    return ["--tls-ca-file", str(certs["ca.pem"]), "--tls-cert", str(certs["node.pem"]),
            "--tls-key", str(certs["node.key"])]  # fmt: skip


def test_a_tls_cluster_started_by_hand_gives_the_local_rows(
    local: bytes, certificates: dict[str, Path], tmp_path: Path
) -> None:
    """``dask scheduler --protocol tls`` and a ``dask worker`` with the test's certificates, the
    command sent there with ``--tls-*``: the file of the study run locally, byte for byte."""
    port, out = _free_port(), tmp_path / "out"
    tls = _tls_options(certificates)
    with _cluster(port, *tls):
        code = study_main([*ARGS, "--address", f"tls://127.0.0.1:{port}", *tls, "--out", str(out)])
    assert code == 0
    assert (out / "results.csv").read_bytes() == local


def test_dask_tls_config_is_honoured_in_place_of_the_options(
    certificates: dict[str, Path],
) -> None:
    import dask.config

    config = {"distributed.comm.tls.ca-file": str(certificates["ca.pem"]),
              "distributed.comm.tls.client.cert": str(certificates["node.pem"]),
              "distributed.comm.tls.client.key": str(certificates["node.key"])}  # fmt: skip
    with dask.config.set(config):
        security = tls_security("tls://127.0.0.1:1")
    assert security.require_encryption
    assert security.tls_ca_file == str(certificates["ca.pem"])
    assert security.tls_client_cert == str(certificates["node.pem"])
    assert security.tls_client_key == str(certificates["node.key"])
    assert tls_security("tcp://127.0.0.1:1") is None and tls_security("") is None


@pytest.mark.parametrize(
    ("address", "options", "message"),
    [
        ("tls://127.0.0.1:1", [], "needs --tls-ca-file and --tls-cert"),
        ("tls://127.0.0.1:1", ["--tls-ca-file", "{ca}"], "needs --tls-cert"),
        ("tls://127.0.0.1:1", ["--tls-ca-file", "{ca}", "--tls-cert", "{missing}"],
         "--tls-cert .*missing.pem: no such file"),
        ("tls://127.0.0.1:1", ["--tls-ca-file", "{key}", "--tls-cert", "{cert}"],
         "--tls-ca-file .*node.key: not a CA certificate"),
        ("tls://127.0.0.1:1", ["--tls-ca-file", "{ca}", "--tls-cert", "{cert}",
                               "--tls-key", "{cakey}"], "do not load"),
        ("tcp://127.0.0.1:1", ["--tls-cert", "{cert}"], "--tls-cert need a tls:// --address"),
        ("", ["--tls-ca-file", "{ca}"], "need a tls:// --address .*local cluster"),
    ],
)  # fmt: skip
def test_tls_settings_that_cannot_work_are_refused_before_anything_starts(
    certificates: dict[str, Path],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    address: str,
    options: list[str],
    message: str,
) -> None:
    folder = certificates["ca.pem"].parent
    files = {"ca": certificates["ca.pem"], "cert": certificates["node.pem"],
             "key": certificates["node.key"], "cakey": folder / "ca.key",
             "missing": tmp_path / "missing.pem"}  # fmt: skip
    filled = [o.format(**files) for o in options]
    out = tmp_path / "out"
    code = study_main([*ARGS, *(["--address", address] if address else []), *filled,
                       "--out", str(out)])  # fmt: skip
    assert code == 2
    assert re.search(message, capsys.readouterr().err)
    assert not out.exists()  # no store, no cluster: nothing started


@pytest.mark.parametrize("value", ["0", "-1", "nan"])
def test_a_worker_timeout_that_is_not_positive_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    out = tmp_path / "out"
    assert study_main([*ARGS, "--worker-timeout", value, "--out", str(out)]) == 2
    assert "--worker-timeout must be > 0 s" in capsys.readouterr().err
    assert not out.exists()


def test_the_progress_bar_ends_its_terminal_line_when_a_study_stops_early() -> None:
    """On a terminal the bar redraws one line; a study that stops short of the total ends it,
    so the report that follows starts on a line of its own (and a finished bar adds nothing)."""

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Terminal()
    bar = ProgressBar(9, stream=stream)
    bar(2, 9)
    assert stream.getvalue().startswith("\r[") and not stream.getvalue().endswith("\n")
    bar.end()
    assert stream.getvalue().endswith("\n") and stream.getvalue().count("\n") == 1
    bar(9, 9)
    bar.end()
    assert stream.getvalue().count("\n") == 2  # the finished line's own, nothing more
