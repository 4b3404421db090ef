"""Atomic output folders: a run writes into a temporary folder inside its `--out` folder,
and only a run that finished moves its files into place. An interrupted or failed run
leaves the previous run's files as they were; a finished one leaves exactly its own files
(files the previous run wrote and this one did not are removed, as listed in the folder's
`.egm-run.json`). Inputs and outputs are checked before any work starts: the folder must be
writable, and no output may replace an input.

    with AtomicOutput("out/slam", inputs=[log], outputs=["map.yaml", ...], command="slam") as tmp:
        ...write into tmp...
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import stat
import tempfile
from collections.abc import Iterable
from pathlib import Path

MANIFEST = ".egm-run.json"
PARTIAL_PREFIX = ".egm-partial-"


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_input(path: str | Path, what: str = "input", kind: str = "file") -> Path:
    """An input that exists and can be read (`kind`: "file", "dir" or "any"); a clear
    OSError/ValueError naming `what` otherwise (missing, a symlink loop, a directory where
    a file is expected, unreadable)."""
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        if p.is_symlink():
            raise FileNotFoundError(f"{what} {p}: a dangling symbolic link") from None
        raise FileNotFoundError(f"{what} {p}: no such file or directory") from None
    except OSError as e:  # ELOOP, EACCES on a parent, ENAMETOOLONG ...
        raise OSError(f"{what} {p}: {e.strerror or e}") from None
    is_dir = os.path.isdir(p)
    if kind == "file" and is_dir:
        raise IsADirectoryError(f"{what} {p}: is a directory, expected a file")
    if kind == "dir" and not is_dir:
        raise NotADirectoryError(f"{what} {p}: is not a directory")
    if not is_dir and not os.access(p, os.R_OK):
        raise PermissionError(f"{what} {p}: not readable")
    if kind == "file" and stat.S_ISREG(st.st_mode) and st.st_size == 0:
        raise ValueError(f"{what} {p}: the file is empty")
    return p


@contextlib.contextmanager
def replacing(path: str | Path):
    """One file written whole or not at all: yields a temporary path beside `path` (same
    folder, so the rename is atomic) to write to by any means (np.savez, savefig, open);
    when the block ends without an error the file is synced and renamed over `path`,
    otherwise removed. A kill meanwhile leaves the old `path` as it was."""
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f"{PARTIAL_PREFIX}{path.name}.", dir=path.parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with tmp.open("rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_file(path: str | Path, data: str | bytes) -> Path:
    """Writes `data` (text as UTF-8) to `path` atomically (see `replacing`)."""
    with replacing(path) as tmp:
        if isinstance(data, str):
            tmp.write_text(data, encoding="utf-8")
        else:
            tmp.write_bytes(data)
    return Path(path)


class AtomicOutput:
    """A context manager yielding the temporary folder to write into (see the module)."""

    def __init__(
        self,
        out: str | Path,
        inputs: Iterable[str | Path] = (),
        outputs: Iterable[str] = (),
        command: str = "egm",
        owns_folder: bool = True,
    ) -> None:
        #: A run that owns its folder replaces the previous run's files as a whole; one that
        #: only adds files to a folder (an export, a figure) replaces just those.
        self.owns_folder = owns_folder
        self.out = Path(out)
        self.inputs = [Path(p) for p in inputs if p is not None]
        self.outputs = list(outputs)
        self.command = command
        self.tmp: Path | None = None
        self.check()

    def check(self) -> None:
        """Everything that can be known before the work: the folder is a folder (or can be
        made), no input is the folder or one of the declared outputs."""
        out = self.out
        if out.exists() and not out.is_dir():
            raise NotADirectoryError(f"--out {out}: exists and is not a directory")
        for p in self.inputs:
            if _same(p, out):
                raise ValueError(f"--out {out}: is an input ({p}); choose another folder")
            for name in self.outputs:
                if _same(p, out / name):
                    raise ValueError(
                        f"--out {out}: the output {name} would overwrite the input {p}"
                    )

    def __enter__(self) -> Path:
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise OSError(
                f"--out {self.out}: cannot create the folder ({e.strerror or e})"
            ) from None
        self._remove_stale_partials()
        try:
            self.tmp = Path(
                tempfile.mkdtemp(prefix=f"{PARTIAL_PREFIX}{os.getpid()}-", dir=self.out)
            )
        except OSError as e:
            raise OSError(f"--out {self.out}: not writable ({e.strerror or e})") from None
        return self.tmp

    def __exit__(self, exc_type, exc, tb) -> bool:
        assert self.tmp is not None
        if exc_type is not None:
            shutil.rmtree(self.tmp, ignore_errors=True)
            return False
        try:
            self.commit()
        finally:
            shutil.rmtree(self.tmp, ignore_errors=True)
        return False

    def _remove_stale_partials(self) -> None:
        """Temporary folders of runs that were killed (their process is gone)."""
        for d in self.out.glob(f"{PARTIAL_PREFIX}*"):
            pid = d.name[len(PARTIAL_PREFIX) :].split("-", 1)[0]
            if pid.isdigit() and _alive(int(pid)):
                continue
            shutil.rmtree(d, ignore_errors=True)

    def commit(self) -> list[Path]:
        """Moves the finished files into place (signals held back meanwhile)."""
        assert self.tmp is not None
        names = sorted(p.name for p in self.tmp.iterdir())
        for name in names:
            for p in self.inputs:
                if _same(p, self.out / name):
                    raise ValueError(f"{self.command}: the output {self.out / name} is an input")
        previous = _read_manifest(self.out) if self.owns_folder else set()
        held = _hold_signals()
        try:
            for name in names:
                src, dst = self.tmp / name, self.out / name
                if dst.is_dir() and not dst.is_symlink():
                    old = self.tmp / f".old-{name}"
                    os.replace(dst, old)
                os.replace(src, dst)
            for name in previous - set(names):
                stale = self.out / name
                if stale.is_dir() and not stale.is_symlink():
                    shutil.rmtree(stale, ignore_errors=True)
                elif stale.exists() or stale.is_symlink():
                    stale.unlink()
            if self.owns_folder:
                _write_manifest(self.out, names, self.command)
        finally:
            _release_signals(held)
        return [self.out / n for n in names]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read_manifest(out: Path) -> set[str]:
    try:
        names = json.loads((out / MANIFEST).read_text()).get("files", [])
    except (OSError, ValueError, AttributeError):
        return set()
    # Only plain names inside the folder: a damaged manifest must not delete elsewhere.
    return {n for n in names if isinstance(n, str) and n and "/" not in n and n not in (".", "..")}


def _write_manifest(out: Path, names: list[str], command: str) -> None:
    tmp = out / f"{MANIFEST}.part"
    tmp.write_text(json.dumps({"command": command, "files": names}, indent=1))
    os.replace(tmp, out / MANIFEST)


def _hold_signals():
    if not hasattr(signal, "pthread_sigmask"):  # pragma: no cover - not on Linux
        return None
    return signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})


def _release_signals(held) -> None:
    if held is not None:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)
