"""The `refground` console script: one thin parser per subcommand, errors as one line.

Each subcommand lives in its own module under `app/commands/` and exposes
`add_parser(subparsers)` (which sets `func` on its parser) so this file only wires them.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import unicodedata
from types import FrameType

# Subcommand modules, in the order `--help` lists them; each appears only once it works.
COMMANDS: list[str] = [
    "scene", "robot", "view", "data", "train", "ground", "eval", "bench", "dialog", "app",
    "transcribe",
]  # fmt: skip


# Each package's error type for bad input, by module: a module not loaded raised nothing.
_USER_ERRORS = (
    ("app.errors", "AppError"),
    ("sim.errors", "SimError"),
    ("grounding.errors", "GroundingError"),
    ("dialog.errors", "DialogError"),
)


def user_errors() -> tuple[type[Exception], ...]:
    """The error types that mean bad input: each package's own that is loaded, and the file
    system's. Nothing is imported here: `sim` loads pybullet (a third of a second, and a Ctrl-C
    during that must not be a traceback), and a one-line answer must not wait for it."""
    loaded = [getattr(sys.modules[m], name) for m, name in _USER_ERRORS if m in sys.modules]
    return (*loaded, OSError)


def one_line(exc: BaseException) -> str:
    """An error as one line: an OSError as "what: file", any other as its text, newlines and
    runs of spaces folded, control characters shown as codes."""
    if isinstance(exc, OSError) and exc.strerror:
        text = f"{exc.strerror}: {exc.filename}" if exc.filename else exc.strerror
    else:
        text = str(exc)
    # Never raw to the terminal: a control or format character left (an escape sequence's ESC in
    # a file name) is shown as its code, "\x1b".
    return "".join(
        ascii(ch)[1:-1] if unicodedata.category(ch) in ("Cc", "Cf") else ch
        for ch in " ".join(text.split())
    )


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad usage as one line and exit code 2 (its usual code)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"refground: error: {message}\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The parser with every subcommand, or with `only` that one (imports stay light: a
    subcommand's module loads torch or pybullet only when that subcommand is asked for)."""
    parser = _Parser(prog="refground", description=__doc__.splitlines()[0])
    subparsers = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS if only not in COMMANDS else [only]:
        importlib.import_module(f"app.commands.{name}").add_parser(subparsers)
    return parser


def _run(argv: list[str]) -> int:
    args = build_parser(argv[0] if argv else None).parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:
        raise
    except Exception as exc:
        if not isinstance(exc, user_errors()):
            raise
        print(f"refground: error: {one_line(exc)}", file=sys.stderr)
        return 2


# The methods of the import machinery that initialise a module.
_LOADING = ("create_module", "exec_module")
# Where a raised exception is not passed on as it is: a finaliser (`__del__`, run by the garbage
# collector anywhere) prints it and drops it; class creation wraps what `__set_name__` raises
# (a dataclass field's, say) in a RuntimeError.
_SWALLOWING = ("__del__", "__set_name__")


def _must_wait(frame: FrameType | None) -> bool:
    """Whether an exception raised at `frame` would go wrong: among its callers is a module's
    initialisation (compiled modules such as numpy's, open3d's fail with an ImportError there or
    hang, and torch's Python code run from its C++ initialisation, as torch.distributed's, ends
    the process by std::terminate), or a caller in `_SWALLOWING`."""
    while frame is not None:
        code = frame.f_code
        if code.co_name in _SWALLOWING:
            return True
        if code.co_name in _LOADING and code.co_filename.startswith("<frozen importlib"):
            return True
        frame = frame.f_back
    return False


def _interrupt(signum: int, frame: FrameType | None) -> None:
    """Ctrl-C as KeyboardInterrupt, raised where it cannot go wrong: otherwise it waits,
    looking again every 50 ms (SIGALRM comes back here; a timer thread could deadlock on a lock
    the interrupted code holds)."""
    if _must_wait(frame):
        signal.setitimer(signal.ITIMER_REAL, 0.05)
        return
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Runs one subcommand; bad input is one line on stderr and exit 2, Ctrl-C (at start-up too,
    held back while a module loads: `_interrupt`) one line and 130, a closed stdout
    (`| head`) a quiet 141 as if killed by SIGPIPE."""
    # Signals someone else handles stay theirs: an ignored Ctrl-C (a shell's background job,
    # nohup), or an alarm in use (pytest-timeout, when tests call main()).
    if (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGALRM)) != (
        signal.default_int_handler,
        signal.SIG_DFL,
    ):
        return _main(argv)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGALRM, _interrupt)
    try:
        return _main(argv)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.signal(signal.SIGINT, signal.default_int_handler)


def _main(argv: list[str] | None) -> int:
    try:
        try:
            code = _run(sys.argv[1:] if argv is None else argv)
        except SystemExit as exc:  # argparse: after --help (0) or a usage line (2)
            code = exc.code if isinstance(exc.code, int) else int(exc.code is not None)
        sys.stdout.flush()
        return code
    except KeyboardInterrupt:
        # A KeyboardInterrupt that left code run from a string (the `exec` inside dataclass and
        # namedtuple creation, say) marks it unhandled inside Python, which then ends by SIGINT
        # (-2) under `python -m` whatever we return; the next string run clears that mark.
        exec("", {})
        print("refground: interrupted.", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Python would report the unflushed rest at exit: send it nowhere instead.
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
            os.close(devnull)
        except (OSError, ValueError):  # stdout without a file descriptor (captured in tests)
            pass
        return 141


if __name__ == "__main__":
    sys.exit(main())
