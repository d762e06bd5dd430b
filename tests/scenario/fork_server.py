"""A fork server for the fuzz test: import ``factory`` once, run each case in a forked child.

Started as ``python fork_server.py`` by ``tests/scenario/test_fuzz.py``. It reads one
JSON request per line on standard input, ``{"argv": [...], "cwd": DIR}``, and for
each one forks a child process that

- caps its address space at :data:`MEMORY_BYTES` (``RLIMIT_AS``),
- sends its standard output to ``/dev/null`` and its standard error to a file,
- runs the command line's ``main(argv)`` in ``cwd`` and exits with its return code
  (an exception that escapes ``main`` is printed with its traceback, exit 1).

The server kills a child still running after :data:`WALL_S` seconds and answers one
JSON line per request: ``{"rc": int | null, "signal": int | null, "timeout": bool,
"stderr": str, "wall_s": float}``. Forking costs milliseconds, a fresh interpreter
seconds (the imports), and each case still runs in a process of its own.
"""

from __future__ import annotations

import importlib
import json
import os
import signal
import sys
import tempfile
import time
from typing import Any

__all__ = ["MEMORY_BYTES", "WALL_S", "run_case", "serve"]

#: Address-space cap of a case, bytes.
MEMORY_BYTES = 2 * 1024**3
#: Wall-clock limit of a case, seconds.
WALL_S = 60.0


def _child(argv: list[str], cwd: str, err_fd: int) -> None:  # pragma: no cover - runs in the fork
    import resource
    import traceback

    code = 1
    try:
        resource.setrlimit(resource.RLIMIT_AS, (MEMORY_BYTES, MEMORY_BYTES))
        devnull = os.open(os.devnull, os.O_RDWR)
        os.dup2(devnull, 0)
        os.dup2(devnull, 1)
        os.dup2(err_fd, 2)
        os.chdir(cwd)
        from factory.cli import main

        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 2
        except BaseException:
            traceback.print_exc()
            code = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code)


def run_case(argv: list[str], cwd: str) -> dict[str, Any]:
    """Run ``main(argv)`` in a forked child in ``cwd``; its outcome."""
    with tempfile.TemporaryFile() as err:
        sys.stdout.flush()
        sys.stderr.flush()
        t0 = time.monotonic()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - the child
            _child(argv, cwd, err.fileno())
        timeout = False
        status = 0
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() - t0 > WALL_S:
                os.kill(pid, signal.SIGKILL)
                _, status = os.waitpid(pid, 0)
                timeout = True
                break
            time.sleep(0.002)
        wall = time.monotonic() - t0
        err.seek(0)
        text = err.read().decode("utf-8", "replace")
    return {
        "rc": os.WEXITSTATUS(status) if os.WIFEXITED(status) else None,
        "signal": os.WTERMSIG(status) if os.WIFSIGNALED(status) else None,
        "timeout": timeout,
        "stderr": text,
        "wall_s": wall,
    }


def serve() -> None:
    """Answer requests from standard input until it closes."""
    for module in ("factory.api", "factory.cli"):  # the imports every case needs, done once
        importlib.import_module(module)

    sys.stdout.write(json.dumps({"ready": True}) + "\n")
    sys.stdout.flush()
    for line in sys.stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        out = run_case(list(req["argv"]), str(req["cwd"]))
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()


if __name__ == "__main__":
    serve()
