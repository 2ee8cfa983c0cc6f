"""Child processes waited on by their progress, not by a fixed deadline: a slower or busier machine only makes a
test take longer; a child fails the test when it dies before it is done or when it stops writing."""

from __future__ import annotations

import atexit
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

#: A child that changes nothing it is watched by (its output, its folders) for this long is stuck; a slow one is not.
STALL_S = 600.0
POLL_S = 0.1


def _activity(paths: Iterable[Path]) -> tuple[int, int, int]:
    """The file count, total size and newest mtime of the files at or under ``paths``: what a working child changes."""
    files = []
    for path in paths:
        if path.is_dir():
            files += [Path(folder, name) for folder, _, names in os.walk(path) for name in names]
        else:
            files.append(path)
    stats = []
    for file in files:
        with contextlib.suppress(FileNotFoundError):  # not there yet, or renamed away (atomic writes) since the walk
            stats.append(file.stat())
    return len(stats), sum(s.st_size for s in stats), max((s.st_mtime_ns for s in stats), default=0)


def wait_on_progress(
    process: subprocess.Popen, output: Path, watch: Sequence[Path] = (), until: Path | None = None
) -> None:
    """Wait until the file ``until`` exists (by default: until ``process`` has ended), however long that takes while
    the process lives and changes ``output`` (the file it writes its output to) or anything under ``watch``. Fails
    with the end of ``output``, the process killed, when it ends first or changes nothing for ``STALL_S``."""
    paths = (output, *watch)
    seen, since = _activity(paths), time.monotonic()
    try:
        while True:
            ended = process.poll() is not None
            if until.is_file() if until else ended:
                return
            assert not ended, (
                f"{process.args} ended (exit {process.returncode}) before {until} appeared:\n{_tail(output)}"
            )
            time.sleep(POLL_S)
            now = _activity(paths)
            if now != seen:
                seen, since = now, time.monotonic()
            assert time.monotonic() - since < STALL_S, (
                f"{process.args} wrote nothing for {STALL_S:.0f} s:\n{_tail(output)}"
            )
    except BaseException:
        process.kill()
        process.wait()
        raise


class ForkedChild:
    """A child forked by the zygote (tests/zygote.py), with the part of ``subprocess.Popen`` the tests use:
    ``args``, ``returncode``, ``poll``, ``wait``, ``kill``. Its status is the file it writes as it exits; a child
    gone without one was killed (``-SIGKILL``)."""

    def __init__(self, args: Sequence[str], pid: int, status: Path) -> None:
        self.args, self.pid, self.status, self.returncode = list(args), pid, status, None

    def poll(self) -> int | None:
        if self.returncode is None:
            written = self._written_status()
            if written is None and not _alive(self.pid):
                # read again: it may have written its status and exited between the read and the check
                written = self._written_status()
                if written is None:
                    written = -signal.SIGKILL  # killed before it could write one
            self.returncode = written
        return self.returncode

    def _written_status(self) -> int | None:
        text = self.status.read_text() if self.status.is_file() else ""
        return int(text) if text else None

    def wait(self) -> int:
        while self.poll() is None:
            time.sleep(POLL_S)
        while _alive(self.pid):  # its status is written; let it finish exiting
            time.sleep(POLL_S)
        return self.returncode

    def kill(self) -> None:
        with contextlib.suppress(ProcessLookupError):
            os.kill(self.pid, signal.SIGKILL)


def _alive(pid: int) -> bool:
    """Whether ``pid`` still runs (the zygote ignores SIGCHLD, so the kernel reaps its children at once)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


class Zygote:
    """One warm parent per test process (tests/zygote.py) that forks ``python -m beacon.<command>`` and
    ``python SCRIPT.py`` children with the heavy imports already done. Used only where a fork is indistinguishable
    from a fresh interpreter: the command is ``sys.executable -m beacon...`` or ``sys.executable SCRIPT.py``, with
    no Popen option but ``cwd``, and no change since the zygote started in a variable read at start-up (the child
    gets the rest of the environment as it is at the call)."""

    def __init__(self) -> None:
        self.environment = _environment()
        self.process = subprocess.Popen(
            [sys.executable, str(Path(__file__).with_name("zygote.py"))],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )
        atexit.register(self.close)

    def takes(self, command: Sequence[str], popen: dict) -> bool:
        module = len(command) >= 3 and command[1] == "-m" and command[2].startswith("beacon.")
        script = len(command) >= 2 and str(command[1]).endswith(".py")
        return (
            command[0] == sys.executable
            and (module or script)
            and set(popen) <= {"cwd"}
            and _environment() == self.environment
            and self.process.poll() is None
        )

    def start(self, command: Sequence[str], stdout: Path, stderr: Path, cwd: str | Path | None = None) -> ForkedChild:
        status = stdout.with_name(stdout.name + ".status")
        command = [str(part) for part in command]
        target = {"module": command[2]} if command[1] == "-m" else {"script": command[1]}
        request = {
            **target,
            "arguments": list(command[2 if "script" in target else 3 :]),
            "cwd": str(Path(cwd or os.getcwd()).resolve()),
            "env": dict(os.environ),
            "stdout": str(stdout),
            "stderr": str(stderr),
            "status": str(status),
        }
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        return ForkedChild(command, int(self.process.stdout.readline()), status)

    def close(self) -> None:
        if self.process.poll() is None:
            self.process.stdin.close()
            self.process.wait()
        self.process.stdout.close()


#: Variables read when the interpreter starts or a library is imported (thread pools, paths, the hub's offline
#: flags): a fork of the zygote would keep their old values, so a change in any of them needs a fresh interpreter.
#: Every other variable reaches the child as it is now (Lightning's seed_everything, for one, sets PL_GLOBAL_SEED
#: in the tests that train in-process).
STARTUP_VARIABLES = (
    *("PYTHON", "OMP_", "MKL_", "KMP_", "OPENBLAS_", "NUMEXPR_", "LD_", "CUDA_", "HF_", "TRANSFORMERS_", "TORCH"),
    "BEACON_TEST_ZYGOTE",
)


def _environment() -> dict[str, str]:
    """The part of the environment a fork could not change: the variables ``STARTUP_VARIABLES`` name."""
    return {k: v for k, v in os.environ.items() if k.startswith(STARTUP_VARIABLES)}


_ZYGOTE: list[Zygote] = []


def zygote() -> Zygote | None:
    """This test process's zygote, started on first use; None when ``BEACON_TEST_ZYGOTE=0`` turns forking off."""
    if not _ZYGOTE and os.environ.get("BEACON_TEST_ZYGOTE", "1") != "0":
        _ZYGOTE.append(Zygote())
    return _ZYGOTE[0] if _ZYGOTE else None


def start(command: Sequence[str], stdout: Path, stderr: Path, **popen) -> subprocess.Popen | ForkedChild:
    """Start ``command`` with its output into the files ``stdout`` and ``stderr`` (the same file is fine): forked
    by the zygote where it can be (see :class:`Zygote`), otherwise ``subprocess.Popen(command, **popen)``."""
    warm = zygote()
    if warm is not None and warm.takes(command, popen):
        stdout.touch()
        stderr.touch()
        return warm.start(command, stdout, stderr, **popen)
    with open(stdout, "ab") as out, open(stderr, "ab") as err:
        return subprocess.Popen(command, stdout=out, stderr=err, **popen)


def run(command: Sequence[str], watch: Sequence[Path] = (), **popen) -> subprocess.CompletedProcess:
    """``subprocess.run(command, capture_output=True, text=True, **popen)`` waited on by its progress: its stdout,
    its stderr and the files under ``watch`` (see ``wait_on_progress``)."""
    with tempfile.TemporaryDirectory() as folder:
        stdout, stderr = Path(folder, "stdout"), Path(folder, "stderr")
        process = start(command, stdout, stderr, **popen)
        wait_on_progress(process, stderr, (stdout, *watch))
        process.wait()
        return subprocess.CompletedProcess(command, process.returncode, stdout.read_text(), stderr.read_text())


def _tail(output: Path) -> str:
    return output.read_text(errors="replace")[-3000:]
