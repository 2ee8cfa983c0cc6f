"""The tests' wait on a child process: ``run`` returns what ``subprocess.run`` would; a child that ends before it is
done, or stops writing, fails the wait with its output and is killed."""

from __future__ import annotations

import signal
import subprocess
import sys

import pytest

from tests import processes
from tests.conftest import REPO_ROOT


def _python(code: str, log) -> subprocess.Popen:
    with open(log, "wb") as handle:
        return subprocess.Popen([sys.executable, "-c", code], stdout=handle, stderr=subprocess.STDOUT)


def test_run_gives_the_exit_status_and_both_outputs() -> None:
    result = processes.run([sys.executable, "-c", "import sys; print('out'); print('err', file=sys.stderr); exit(3)"])
    assert (result.returncode, result.stdout, result.stderr) == (3, "out\n", "err\n")


def test_a_child_that_ends_before_the_file_appears_fails_with_its_output(tmp_path) -> None:
    process = _python("print('gave up'); raise SystemExit(3)", tmp_path / "log")
    with pytest.raises(AssertionError, match=r"ended \(exit 3\) before .*never appeared:\ngave up"):
        processes.wait_on_progress(process, tmp_path / "log", until=tmp_path / "never")


def test_a_child_that_stops_writing_is_killed_and_fails(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(processes, "STALL_S", 1.0)
    process = _python("import time; time.sleep(600)", tmp_path / "log")
    with pytest.raises(AssertionError, match="wrote nothing for 1 s"):
        processes.wait_on_progress(process, tmp_path / "log", [tmp_path], until=tmp_path / "never")
    assert process.returncode == -signal.SIGKILL


def test_a_forked_command_gives_what_a_fresh_interpreter_gives(tmp_path) -> None:
    probe = REPO_ROOT / "experiments" / "grounding" / "probe.py"
    for arguments, status, said in (
        (["-m", "beacon.registry", "json=true"], 2, "unrecognized arguments: json=true"),  # argparse's usage
        (["-m", "beacon.registry"], 0, "TorchScatterExtension"),  # a module that imports itself: one registry
        (["-m", "beacon.eval", "--cfg", "job", "split=train"], 0, "split: train"),
        ([str(probe), "--fusion", "xattn", "--match-scale", "8"], 2, "needs --fusion referent"),  # a script
    ):
        command = [sys.executable, *arguments]
        assert processes.zygote().takes(command, {"cwd": tmp_path})
        forked = processes.run(command, cwd=tmp_path)
        fresh = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path)
        assert (forked.returncode, forked.stdout, forked.stderr) == (fresh.returncode, fresh.stdout, fresh.stderr)
        assert fresh.returncode == status and said in fresh.stdout + fresh.stderr


def test_the_zygote_leaves_other_commands_and_other_environments_to_a_fresh_interpreter(monkeypatch) -> None:
    warm = processes.zygote()
    assert not warm.takes([sys.executable, "-c", "pass"], {})
    assert not warm.takes([sys.executable, "-m", "beacon.eval"], {"env": {}})
    monkeypatch.setenv("OMP_NUM_THREADS", "3")  # read when torch is imported: the zygote's would be stale
    assert not warm.takes([sys.executable, "-m", "beacon.eval"], {})


def test_a_forked_child_sees_the_environment_of_the_call(tmp_path, monkeypatch) -> None:
    script = tmp_path / "show.py"
    script.write_text("import os\nprint(os.environ['BEACON_SOMETHING'], os.environ.get('BEACON_GONE'))\n")
    monkeypatch.setenv("BEACON_SOMETHING", "set after the zygote started")
    monkeypatch.delenv("BEACON_GONE", raising=False)
    processes.zygote()
    monkeypatch.setenv("BEACON_SOMETHING", "changed since")
    assert processes.zygote().takes([sys.executable, str(script)], {})
    assert processes.run([sys.executable, str(script)]).stdout == "changed since None\n"


def test_a_forked_child_that_stops_writing_is_killed_and_fails(tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(processes, "STALL_S", 1.0)
    log = tmp_path / "log"
    log.touch()
    child = processes.zygote().start([sys.executable, "-m", "timeit", "import time; time.sleep(600)"], log, log)
    assert isinstance(child, processes.ForkedChild) and child.poll() is None
    with pytest.raises(AssertionError, match="wrote nothing for 1 s"):
        processes.wait_on_progress(child, log, [tmp_path], until=tmp_path / "never")
    assert child.wait() == -signal.SIGKILL
