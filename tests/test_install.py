"""The README's install command is the one script CI runs, and it brings the Debian packages."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "install.sh"


def _readme_install_block() -> str:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Install", 1)[1]
    return re.search(r"```bash\n(.*?)```", section, re.S).group(1)


def test_the_readme_install_block_runs_the_script_that_ci_runs():
    assert "bash scripts/install.sh" in _readme_install_block()
    assert "bash scripts/install.sh" in (ROOT / ".ci" / "run").read_text()
    script = SCRIPT.read_text()
    assert "libusb-1.0-0" in script and "chromium" in script
    assert "apt-get install" in script
    assert "torch==2.13.0" in script


def _fake_bin(tmp_path: Path, uid: int, with_sudo: bool) -> Path:
    """A PATH holding only what the script needs: a dpkg that knows no package, an id that
    prints ``uid``, apt-get and sudo that log their arguments, and a python that logs too."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    log = tmp_path / "calls.log"
    fakes = {
        "dpkg": "exit 1",
        "id": f"echo {uid}",
        "apt-get": f'echo "apt-get $*" >> {log}',
        "python": f'echo "python $*" >> {log}',
    }
    if with_sudo:
        fakes["sudo"] = f'echo "sudo" >> {log}; "$@"'
    for name, body in fakes.items():
        path = bin_dir / name
        path.write_text(f"#!/bin/bash\n{body}\n")
        path.chmod(0o755)
    (bin_dir / "dirname").symlink_to(shutil.which("dirname"))
    return bin_dir


def _run(tmp_path, uid, with_sudo, **env):
    bin_dir = _fake_bin(tmp_path, uid, with_sudo)
    environment = {"PATH": str(bin_dir), "HOME": str(tmp_path), **env}
    return subprocess.run(
        [shutil.which("bash"), str(SCRIPT)], env=environment, capture_output=True, text=True
    )


@pytest.mark.skipif(shutil.which("dirname") is None, reason="needs coreutils' dirname")
def test_the_script_installs_missing_debian_packages_then_torch_then_the_package(tmp_path):
    result = _run(tmp_path, uid=0, with_sudo=False)
    assert result.returncode == 0, result.stderr
    calls = (tmp_path / "calls.log").read_text().splitlines()
    assert calls[0] == "apt-get update -qq"
    assert calls[1] == "apt-get install -y -qq libusb-1.0-0 chromium"
    assert calls[2] == "python -m pip install -q torch==2.13.0"
    assert calls[3] == "python -m pip install -q -e .[all,test]"


@pytest.mark.skipif(shutil.which("dirname") is None, reason="needs coreutils' dirname")
def test_without_root_the_script_uses_sudo_or_says_what_to_run(tmp_path):
    (tmp_path / "a").mkdir()
    with_sudo = _run(tmp_path / "a", uid=1000, with_sudo=True)
    assert with_sudo.returncode == 0, with_sudo.stderr
    assert (tmp_path / "a" / "calls.log").read_text().startswith("sudo\napt-get update")
    (tmp_path / "b").mkdir()
    refused = _run(tmp_path / "b", uid=1000, with_sudo=False)
    assert refused.returncode == 1
    assert "needs root" in refused.stderr and "apt-get install libusb-1.0-0" in refused.stderr
    assert "SUCTIONKIT_SKIP_APT=1" in refused.stderr
    assert not (tmp_path / "b" / "calls.log").exists()  # nothing installed half-way
    (tmp_path / "c").mkdir()
    skipped = _run(tmp_path / "c", uid=1000, with_sudo=False, SUCTIONKIT_SKIP_APT="1")
    assert skipped.returncode == 0, skipped.stderr
    assert (tmp_path / "c" / "calls.log").read_text().startswith("python -m pip")


def test_the_script_is_valid_bash():
    assert subprocess.run(["bash", "-n", str(SCRIPT)]).returncode == 0
    assert os.access(SCRIPT, os.X_OK)
