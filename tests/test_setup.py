"""The set-up script of `make demo` / `make test`."""

import os
import subprocess
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "system-deps.sh"


@pytest.mark.skipif(os.geteuid() != 0, reason="needs root to drop to another user")
def test_missing_package_without_root_prints_the_command_and_stops():
    env = {"PATH": "/usr/bin:/bin", "REVI_SYSTEM_PACKAGES": "revi-no-such-package"}
    out = subprocess.run(
        # The script comes on stdin: the checkout may not be readable by that user.
        ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups", "bash", "-s"],
        input=SCRIPT.read_text(),
        cwd="/",
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert out.returncode == 1
    assert "sudo apt-get install -y revi-no-such-package" in out.stderr


def test_installed_package_needs_nothing():
    env = {"PATH": "/usr/bin:/bin", "REVI_SYSTEM_PACKAGES": "bash"}
    out = subprocess.run(["bash", str(SCRIPT)], capture_output=True, text=True, env=env)
    assert out.returncode == 0 and out.stdout == "" and out.stderr == ""
