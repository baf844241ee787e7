"""Pool workers exit with the process that started them (suctionkit.workers)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from suctionkit import workers

PARENT = textwrap.dedent(
    """
    import multiprocessing as mp
    import sys
    import time

    def child(protect):
        if protect:
            from suctionkit.workers import exit_with_parent
            assert exit_with_parent()
        print("ready", flush=True)
        time.sleep(120)

    if __name__ == "__main__":
        process = mp.get_context("spawn").Process(target=child, args=(sys.argv[1] == "1",))
        process.start()
        print(process.pid, flush=True)
        time.sleep(120)
    """
)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie awaiting its reaper is gone as far as work goes
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def _child_after_parent_killed(tmp_path, protect: bool) -> bool:
    script = tmp_path / "parent.py"
    script.write_text(PARENT)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    parent = subprocess.Popen(
        [sys.executable, str(script), "1" if protect else "0"], stdout=subprocess.PIPE, env=env
    )
    pid = int(parent.stdout.readline())
    assert parent.stdout.readline().strip() == b"ready"  # the child has made its request
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + (10.0 if protect else 2.0)
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    alive = _alive(pid)
    if alive:
        os.kill(pid, signal.SIGKILL)
    return alive


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux only")
def test_a_worker_exits_when_its_parent_is_killed(tmp_path):
    assert not _child_after_parent_killed(tmp_path, protect=True)
    # Without the request the orphan lives on: the test above is not passing by accident.
    assert _child_after_parent_killed(tmp_path, protect=False)


def test_both_pool_initializers_ask_to_exit_with_the_parent(monkeypatch):
    from evaluation import runner
    from suctionkit.dataset import generate

    calls = []
    monkeypatch.setattr(workers, "exit_with_parent", lambda: calls.append(True) or True)
    runner._init_worker(None)
    generate._init_worker()
    assert calls == [True, True]


def test_elsewhere_it_does_nothing(monkeypatch):
    monkeypatch.setattr(sys, "platform", "darwin")
    assert workers.exit_with_parent() is False
