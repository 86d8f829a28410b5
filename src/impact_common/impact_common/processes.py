"""Start the suite's executables as separate processes, the way ``ros2 run`` finds them.

``ros2 run PKG EXE`` runs ``<prefix of PKG>/lib/PKG/EXE``; ros2cli is not on PyPI, so this module
does the same lookup through the ament index and manages the process: start, wait for readiness
from the test or job, stop with SIGINT (then SIGTERM, SIGKILL), and never leave one running.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
from collections.abc import Mapping, Sequence
from pathlib import Path

from ament_index_python.packages import get_package_prefix


def executable_path(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>`` as ``ros2 run`` resolves it.

    Raises:
        FileNotFoundError: the package is not in the ament index or has no such executable.
    """
    path = Path(get_package_prefix(package), "lib", package, executable)
    if not os.access(path, os.X_OK):
        raise FileNotFoundError(f"no executable {executable!r} in package {package!r} ({path})")
    return path


#: util-linux's ``setpriv --pdeathsig TERM``, put before a process started from the main thread:
#: the kernel sends it SIGTERM when its parent dies, however it dies (``start_new_session``
#: keeps it out of the parent's process group, so nothing else would reach it; measured: a
#: test process that segfaulted left its realtime simulator running at 50 % of a core). The
#: signal goes when the *thread* that started the process ends, so one started from any other
#: thread (a study's worker) has none. Empty where ``setpriv`` is missing (not Linux).
_SETPRIV = shutil.which("setpriv")
PDEATHSIG: tuple[str, ...] = (_SETPRIV, "--pdeathsig", "TERM", "--") if _SETPRIV else ()


class NodeProcess:
    """One executable of the suite running as its own process.

    Args:
        package, executable: as for ``ros2 run``.
        ros_args: arguments after ``--ros-args`` (e.g. ``["-p", "mode:=lockstep"]``).
        args: the executable's own arguments, before ``--ros-args``.
        env: extra environment variables.
        log_path: file that receives stdout and stderr (inherit when None).
        wrapper: command put before the executable, which it must exec (e.g.
            ``["ip", "netns", "exec", "ns1"]`` to run the node in a network namespace).
    """

    def __init__(
        self,
        package: str,
        executable: str,
        ros_args: Sequence[str] = (),
        *,
        args: Sequence[str] = (),
        env: Mapping[str, str] | None = None,
        log_path: str | os.PathLike[str] | None = None,
        wrapper: Sequence[str] = (),
    ) -> None:
        self.package = package
        self.executable = executable
        self.command = [*wrapper, str(executable_path(package, executable)), *args]
        if ros_args:
            self.command += ["--ros-args", *ros_args]
        self._env = {**os.environ, **(env or {})}
        self._log_path = Path(log_path) if log_path else None
        self._log_file = None
        self.process: subprocess.Popen[bytes] | None = None

    def start(self) -> NodeProcess:
        """Start the process (a new session, so a Ctrl-C to the parent reaches it once; from
        the main thread, with the parent-death signal of :data:`PDEATHSIG`)."""
        if self._log_path:
            self._log_path.parent.mkdir(parents=True, exist_ok=True)
            self._log_file = open(self._log_path, "wb")  # noqa: SIM115 - closed in stop()
        main_thread = threading.current_thread() is threading.main_thread()
        self.process = subprocess.Popen(
            [*(PDEATHSIG if main_thread else ()), *self.command],
            env=self._env,
            stdout=self._log_file,
            stderr=subprocess.STDOUT if self._log_file else None,
            start_new_session=True,
        )
        return self

    @property
    def pid(self) -> int | None:
        """Process id, None before start."""
        return self.process.pid if self.process else None

    def running(self) -> bool:
        """True while the process is alive."""
        return self.process is not None and self.process.poll() is None

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL; return the exit code."""
        if self.process is None:
            return None
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if self.process.poll() is not None:
                break
            try:
                self.process.send_signal(sig)
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                continue
            except ProcessLookupError:
                break
        code = self.process.poll()
        if self._log_file:
            self._log_file.close()
            self._log_file = None
        return code

    def kill(self) -> None:
        """SIGKILL at once (a crash, for fault tests)."""
        if self.running():
            self.process.kill()
            self.process.wait()

    def __enter__(self) -> NodeProcess:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
