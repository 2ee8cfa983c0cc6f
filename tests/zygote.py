"""A warm parent for the ``python -m beacon.<command>`` and ``python SCRIPT.py`` children of the test suite
(tests/processes.py starts one per pytest worker).

Every child of a test used to pay Python's start and the imports of torch, Lightning, transformers, timm and Hydra:
about as long as a smoke run's training. This process pays them once, before it has run any computation (no
thread pools yet), then reads requests as JSON lines on stdin and forks one child per request. The child is what
``python -m`` would be: its own working directory and environment, stdin from /dev/null, stdout and stderr into
the files named, the entry module (or the script) executed afresh as ``__main__`` and its atexit handlers run. It
writes its exit status to the request's ``status`` file as its last act; a child killed by a signal leaves none.
The reply to each request is the child's pid.
"""

from __future__ import annotations

import atexit
import json
import os
import runpy
import signal
import sys
import traceback
import warnings

# Everything a command imports before it runs; importing it here is what the children are spared.
import hydra  # noqa: F401
import lightning  # noqa: F401
import numpy
import timm  # noqa: F401
import torch  # noqa: F401
import transformers  # noqa: F401

import beacon.config
import beacon.lit.stages  # noqa: F401
from beacon.registry import load_all

load_all()


def _child(request: dict) -> int:
    """Become the command of ``request``; return its exit status."""
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)  # the child waits on its own children
    numpy.random.seed()  # fresh entropy, as a new interpreter has (the random module reseeds itself at a fork)
    os.chdir(request["cwd"])
    sys.path[0] = request["cwd"]  # as `python -m` puts it, not this script's folder
    os.environ.clear()
    os.environ.update(request["env"])
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    for fd, name in ((1, "stdout"), (2, "stderr")):
        target = os.open(request[name], os.O_WRONLY | os.O_CREAT | os.O_APPEND)
        os.dup2(target, fd)
        os.close(target)
    module, script = request.get("module"), request.get("script")
    if script:  # `python SCRIPT`: its folder first on the path
        sys.path[0] = os.path.dirname(os.path.abspath(script))
        sys.argv = [script, *request["arguments"]]
    else:
        # Executed afresh as __main__, as `python -m` does. A module the zygote imported stays imported, so that
        # the __main__ copy and the importable module are two, as in a fresh process once the module imports itself
        # (beacon.registry does), and runpy's warning about it says nothing a fresh process would say.
        warnings.filterwarnings(
            "ignore", message=".*found in sys.modules after import of package", category=RuntimeWarning
        )
        sys.argv = [module, *request["arguments"]]
    try:
        if script:
            runpy.run_path(script, run_name="__main__")
        else:
            runpy.run_module(module, run_name="__main__", alter_sys=True)
    except SystemExit as exit_:
        code = exit_.code
        if code is None or isinstance(code, int):
            return code or 0
        print(code, file=sys.stderr)
        return 1
    except BaseException:
        traceback.print_exc()
        return 1
    return 0


def _write_status(path: str, status: list[int]) -> None:
    """The child's exit status, its output flushed first. Registered before the command runs, it runs after every
    atexit handler the command registers."""
    sys.stdout.flush()
    sys.stderr.flush()
    with open(path, "w") as handle:
        handle.write(str(status[0]))


def main() -> None:
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # children are reaped by the kernel; their status is a file
    for line in sys.stdin:
        request = json.loads(line)
        sys.stdout.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            status = [1]
            atexit.register(_write_status, request["status"], status)
            try:
                status[0] = _child(request)
            except BaseException:
                traceback.print_exc()
            sys.exit(status[0])  # the interpreter's own exit: atexit handlers, then the status file
        print(pid, flush=True)


if __name__ == "__main__":
    main()
