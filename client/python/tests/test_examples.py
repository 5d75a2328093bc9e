"""The examples under client/python/examples run against a real server."""

import subprocess
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def run(server, script, *args):
    out = subprocess.run([sys.executable, str(EXAMPLES / script), "--addr", server.addr, *args],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return out.stdout


def test_check_pose(server):
    out = run(server, "check_pose.py")
    assert "frame 0: status 0 (inside)" in out
    assert "frame 1: status 1 (outside)" in out


def test_stream_frames(server):
    out = run(server, "stream_frames.py", "--batches", "3")
    assert "batch 3:" in out and "frames clamped in 3 batches" in out
