"""Support for the reliability tests: the server tests' helpers
(tests/server/jlserver.py, imported from there, not copied), process
figures from /proc, tmpfs mounts, an unprivileged server, and a place to
report the figures the tests measure.

Environment (set by ctest, see CMakeLists.txt), as for tests/server:
  JOINTLIMITS_SERVER_BIN, JOINTLIMITS_SOURCE_DIR, JOINTLIMITS_PROTOC,
  JOINTLIMITS_GRPC_PYTHON_PLUGIN
and, optionally:
  JOINTLIMITS_RELIABILITY_FIGURES  a file the figures are appended to (JSON
                                   lines); default: reliability-figures.jsonl
                                   in the working directory
"""

import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE_DIR = Path(os.environ.get("JOINTLIMITS_SOURCE_DIR", HERE.parents[1]))
sys.path.insert(0, str(SOURCE_DIR / "tests" / "server"))

import grpc  # noqa: E402

import jlserver  # noqa: E402,F401  (generates the stubs on import)
from jlserver import pb  # noqa: E402

NOBODY_UID = 65534
# Deadlines and waits are multiplied by this (scripts/sanitizers.sh sets it:
# a TSan server is 5-15 times slower).
TIMEOUT_SCALE = float(os.environ.get("JOINTLIMITS_TEST_TIMEOUT_SCALE", "1"))
NOBODY_GID = 65534


# -- figures --------------------------------------------------------------------

def report(test, **figures):
    """Prints `figures` (to the real stdout, past pytest's capture) and
    appends them as one JSON line to the figures file."""
    line = json.dumps({"test": test, **figures}, sort_keys=True)
    sys.__stdout__.write(f"\nFIGURES {line}\n")
    sys.__stdout__.flush()
    path = os.environ.get("JOINTLIMITS_RELIABILITY_FIGURES",
                          "reliability-figures.jsonl")
    with open(path, "a") as f:
        f.write(line + "\n")


# -- /proc ------------------------------------------------------------------------

def proc_status(pid):
    """/proc/PID/status as {key: value string}."""
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            out[key] = value.strip()
    return out


def rss_kib(pid):
    """Resident set size of `pid` in KiB (VmRSS)."""
    return int(proc_status(pid)["VmRSS"].split()[0])


def thread_count(pid):
    return int(proc_status(pid)["Threads"])


def fd_count(pid):
    return len(os.listdir(f"/proc/{pid}/fd"))


def sanitizer_of(pid):
    """'asan', 'tsan' or '' from the libraries mapped into `pid`."""
    with open(f"/proc/{pid}/maps") as f:
        maps = f.read()
    if "libasan" in maps:
        return "asan"
    if "libtsan" in maps:
        return "tsan"
    return ""


# -- the data directory's file system ---------------------------------------------

def _run(cmd):
    return subprocess.run(cmd, capture_output=True, text=True)


_can_mount = None


def can_mount():
    """Whether tmpfs can be mounted here (root with CAP_SYS_ADMIN: a VM or a
    privileged container). The answer is cached."""
    global _can_mount
    if _can_mount is None:
        _can_mount = False
        if os.geteuid() == 0 and shutil.which("mount"):
            d = tempfile.mkdtemp(prefix="jl-mount-probe-")
            try:
                if _run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs",
                         d]).returncode == 0:
                    _can_mount = True
                    _run(["umount", d])
            finally:
                os.rmdir(d)
    return _can_mount


def require_mount(pytest):
    if not can_mount():
        pytest.skip("needs root with CAP_SYS_ADMIN to mount a tmpfs (a VM, "
                    "or a container run with --privileged)")


@contextlib.contextmanager
def tmpfs(path, size):
    """A tmpfs of `size` (mount's syntax: 1m, 64k) mounted on `path`."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    r = _run(["mount", "-t", "tmpfs", "-o", f"size={size},mode=0755",
              "tmpfs", str(path)])
    assert r.returncode == 0, f"mount tmpfs on {path}: {r.stderr}"
    try:
        yield path
    finally:
        # Read-write again first, so that a lazy unmount never leaves a
        # read-only mount behind; then unmount even if a process is inside.
        _run(["mount", "-o", "remount,rw", str(path)])
        r = _run(["umount", str(path)])
        if r.returncode != 0:
            _run(["umount", "-l", str(path)])


def remount(path, mode):
    """mode: 'ro' or 'rw'."""
    r = _run(["mount", "-o", f"remount,{mode}", str(path)])
    assert r.returncode == 0, f"remount,{mode} {path}: {r.stderr}"


def set_immutable(path, on):
    """chattr +i / -i; False when not permitted (CAP_LINUX_IMMUTABLE) or not
    supported by the file system."""
    return _run(["chattr", "+i" if on else "-i", str(path)]).returncode == 0


def fill_file_system(path):
    """Writes `path` until the file system is full; returns bytes written."""
    written = 0
    chunk = b"\xa5" * 4096
    with open(path, "wb", buffering=0) as f:
        while True:
            try:
                n = f.write(chunk)
            except OSError as e:
                if e.errno == 28:  # ENOSPC
                    break
                raise
            written += n
            if n < len(chunk):
                continue
    return written


# -- an unprivileged server ---------------------------------------------------------

def can_drop_privileges():
    return (os.geteuid() == 0 and shutil.which("setpriv") is not None and
            _run(["setpriv", f"--reuid={NOBODY_UID}", f"--regid={NOBODY_GID}",
                  "--clear-groups", "true"]).returncode == 0)


class QuietServer(jlserver.ServerProcess):
    """jlserver's server, logging at `log_level` instead of debug (which
    logs every call: a load test would measure its logging)."""

    def __init__(self, data_dir, log_level="info", **kwargs):
        super().__init__(data_dir, **kwargs)
        self.log_level = log_level

    def command(self):
        cmd = super().command()
        if "--log-level" in cmd:
            cmd[cmd.index("--log-level") + 1] = self.log_level
        return cmd


class UnprivilegedServer(jlserver.ServerProcess):
    """The server run as nobody:nogroup (setpriv), so that file permissions
    bind it as they would a service account; root ignores them. `binary` must
    be reachable by nobody (see public_copy_of_server)."""

    def __init__(self, data_dir, binary, **kwargs):
        super().__init__(data_dir, **kwargs)
        self.binary = str(binary)

    def command(self):
        cmd = super().command()
        assert cmd[0] == jlserver.SERVER_BIN
        return ["setpriv", f"--reuid={NOBODY_UID}", f"--regid={NOBODY_GID}",
                "--clear-groups", "--", self.binary] + cmd[1:]


def public_dir(prefix):
    """A fresh directory under the system temp dir that anyone may enter (a
    build tree under /root is not reachable by nobody)."""
    d = Path(tempfile.mkdtemp(prefix=prefix))
    d.chmod(0o755)
    return d


def public_copy_of_server(directory):
    dst = Path(directory) / "jointlimits-server"
    shutil.copy2(jlserver.SERVER_BIN, dst)
    dst.chmod(0o755)
    return dst


# -- small gRPC helpers ---------------------------------------------------------------

def channel(address):
    """A channel of its own (no shared subchannel) to a plaintext server."""
    return grpc.insecure_channel(address, options=jlserver.CHANNEL_OPTIONS)


def list_sets(server, timeout=10):
    return {s.name: s for s in server.limit_sets().ListLimitSets(
        pb.ListLimitSetsRequest(), timeout=timeout).limit_sets}


def set_files(data_dir):
    """The names of the set files (not the lock, marker or temporary files)."""
    return sorted(p.name for p in Path(data_dir).iterdir()
                  if p.name.endswith(".json") and not p.name.startswith("."))


def temp_files(data_dir):
    return sorted(p.name for p in Path(data_dir).iterdir()
                  if ".tmp-" in p.name)


def snapshot_files(data_dir):
    """{file name: bytes} of every file but the lock."""
    return {p.name: p.read_bytes() for p in Path(data_dir).iterdir()
            if p.is_file() and p.name != ".lock"}


def wait_until(predicate, timeout=10.0, interval=0.01):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()
