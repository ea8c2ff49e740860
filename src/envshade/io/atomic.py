"""The one way envshade writes files: all or nothing, durable, errors naming the user's path.

One file (:func:`atomic_path`, :func:`write_bytes`, :func:`write_text`)
    The data goes to a temporary file ``.NAME.tmp-PID-XXXX.EXT`` in the target's folder; the
    caller's encoder writes it and must raise on its own error state (OpenImageIO's
    ``geterror``, PIL's exceptions). The file is then fsync'ed, renamed over the target and the
    folder fsync'ed. On any failure (ENOSPC, EFBIG, EACCES, an encoder error, a signal) the
    temporary file is removed, nothing is left at the target and the error names the target
    (never the temporary name): ``PATH: cannot write (No space left on device)``.
A group of files in one folder (:func:`atomic_paths`, the six ``faces`` of a cube)
    Every file is written and fsync'ed before the first rename; the renames follow back to
    back (a kill in that window of microseconds is the one way to mix two groups).
A set of files in its own folder (:func:`atomic_dir`: ``bake``, ``demo``)
    The set is staged in ``.DIR.tmp-PID-XXXX`` beside the folder, its manifest written last,
    and swapped in with one ``renameat2(RENAME_EXCHANGE)`` (Linux; elsewhere two renames)
    under an ``flock`` of the parent folder. Files of the folder that the old manifest does
    not list (the user's own) are carried over (hard links; sub-folders moved after the
    swap); files of the old set that the new one does not have are gone. A ``kill -9`` at any
    instant leaves the old complete set or the new one; two concurrent writers leave one set.

Temporary files and folders of killed processes (their PID no longer runs) are removed by the
next write to the same target. ``ENVSHADE_TEST_WRITE_PAUSE`` (seconds, tests only) sleeps
after each file and before a set is swapped in, so tests can kill a writer mid-set.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import shutil
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator, Sequence
from pathlib import Path

from ..errors import EnvshadeError

__all__ = [
    "Interrupted",
    "atomic_path",
    "atomic_paths",
    "atomic_dir",
    "check_set_folder",
    "write_bytes",
    "write_text",
    "write_error",
    "user_path_text",
]


class Interrupted(BaseException):  # noqa: N818 (not an error: a request to stop)
    """SIGINT/SIGTERM turned into an exception (by the CLI) so that ``finally`` blocks clean up.

    A BaseException, so that ``except Exception`` in library code does not swallow it.
    ``path``: the output that was being written when it arrived (set by the writers here).
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
        self.path: Path | None = None


#: Staging folder -> the folder the user named (so that messages name the user's path).
_STAGED: dict[str, str] = {}


def user_path_text(text: str, *tmp: Path) -> str:
    """``text`` with temporary paths replaced by the paths the user named."""
    for t in tmp:
        text = text.replace(str(t), str(_final_of(t)))
    for stage, final in sorted(_STAGED.items(), key=lambda kv: -len(kv[0])):
        text = text.replace(stage, final)
        text = text.replace(os.path.basename(stage), os.path.basename(final))
    return text


_TMP_RE = re.compile(r"^\.(?P<name>.+)\.tmp-(?P<pid>\d+)-[^.]+")


def _final_of(tmp: Path) -> Path:
    """The target of a temporary file ``.NAME.tmp-PID-XXXX.EXT`` (its folder mapped as well)."""
    m = _TMP_RE.match(tmp.name)
    return Path(user_path_text(str(tmp.parent))) / (m.group("name") if m else tmp.name)


def write_error(target: Path, exc: BaseException) -> EnvshadeError:
    """One-line EnvshadeError naming ``target`` (as the user named it) for a failed write."""
    shown = user_path_text(str(target))
    if isinstance(exc, OSError):
        reason = exc.strerror or str(exc)
    else:
        reason = user_path_text(" ".join(str(exc).split()))
    return EnvshadeError(f"{shown}: cannot write ({reason}); nothing was written")


def _pause() -> None:
    """Test hook: sleep ENVSHADE_TEST_WRITE_PAUSE seconds (so a test can kill a writer)."""
    delay = os.environ.get("ENVSHADE_TEST_WRITE_PAUSE")
    if delay:
        time.sleep(float(delay))


def _fsync(path: Path | str, directory: bool = False) -> None:
    """fsync a file (or a folder's entries); folders that cannot be opened are skipped."""
    if directory and sys.platform == "win32":
        return
    try:
        fd = os.open(path, os.O_RDONLY if directory else os.O_RDWR)
    except OSError:
        if not directory:
            raise
        return
    try:
        os.fsync(fd)
    except OSError as exc:
        if not directory or exc.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


def _default_mode(directory: bool = False) -> int:
    umask = os.umask(0)
    os.umask(umask)
    return (0o777 if directory else 0o666) & ~umask


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:
        return True  # exists, owned by someone else
    return True


def _sweep(folder: Path, name: str, target: Path | None = None) -> None:
    """Remove temporaries ``.NAME.tmp-PID-*`` of dead processes in ``folder``.

    A stale staging folder may hold the user's sub-folders (moved there after a swap that was
    then killed): they are moved back into ``target`` first.
    """
    prefix = f".{name}.tmp-"
    try:
        entries = [e for e in os.scandir(folder) if e.name.startswith(prefix)]
    except OSError:
        return
    for e in entries:
        m = _TMP_RE.match(e.name)
        if m is None or m.group("name") != name or _pid_alive(int(m.group("pid"))):
            continue
        with contextlib.suppress(OSError):
            if e.is_dir(follow_symlinks=False):
                if target is not None and target.is_dir():
                    for sub in os.scandir(e.path):
                        if sub.is_dir(follow_symlinks=False) and not (target / sub.name).exists():
                            os.rename(sub.path, target / sub.name)
                shutil.rmtree(e.path)
            else:
                os.unlink(e.path)


def _prepare(target: Path) -> None:
    """Create the target's folder; refuse a folder in the target's place."""
    if target.is_dir():
        raise EnvshadeError(f"{user_path_text(str(target))}: is a directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise write_error(target, exc) from None


@contextlib.contextmanager
def _failures_name(target: Path, *tmp: Path) -> Iterator[None]:
    """Turn failures into one-line errors naming ``target``; mark interruptions with it."""
    try:
        yield
    except Interrupted as exc:
        exc.path = exc.path or Path(user_path_text(str(target)))
        raise
    except EnvshadeError as exc:
        raise EnvshadeError(user_path_text(str(exc), *tmp)) from None
    except OSError as exc:
        raise write_error(target, exc) from None


def _new_temp(target: Path) -> Path:
    fd, tmp = tempfile.mkstemp(
        prefix=f".{target.name}.tmp-{os.getpid()}-", suffix=target.suffix, dir=target.parent
    )
    os.close(fd)
    return Path(tmp)


def _commit(tmp: Path, target: Path) -> None:
    _fsync(tmp)
    os.chmod(tmp, _default_mode())  # mkstemp makes 0600; give the usual file mode
    os.replace(tmp, target)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path with the target's extension; it becomes ``path`` on success.

    The encoder writing the temporary file must raise on failure. On any exception (or
    signal, see :class:`Interrupted`) the temporary file is removed, nothing is left at
    ``path`` and an OSError becomes ``EnvshadeError("PATH: cannot write (...)")``.
    """
    target = Path(path)
    _prepare(target)
    _sweep(target.parent, target.name)
    tmp: Path | None = None
    try:
        with _failures_name(target):
            tmp = _new_temp(target)
            with _failures_name(target, tmp):
                yield tmp
                _commit(tmp, target)
                _fsync(target.parent, directory=True)
        _pause()
    finally:
        if tmp is not None:
            with _no_signals(), contextlib.suppress(OSError):
                tmp.unlink()


@contextlib.contextmanager
def atomic_paths(paths: Sequence[str | os.PathLike[str]]) -> Iterator[list[Path]]:
    """Like :func:`atomic_path` for a group of files: all are written before any is renamed."""
    targets = [Path(p) for p in paths]
    tmps: list[Path] = []
    try:
        for t in targets:
            _prepare(t)
            _sweep(t.parent, t.name)
            with _failures_name(t):
                tmps.append(_new_temp(t))
        with _failures_name(targets[0], *tmps):
            yield list(tmps)
        for t, tmp in zip(targets, tmps, strict=True):
            with _failures_name(t, tmp):
                _fsync(tmp)
                os.chmod(tmp, _default_mode())
            _pause()
        with _no_signals():
            for t, tmp in zip(targets, tmps, strict=True):
                with _failures_name(t, tmp):
                    os.replace(tmp, t)
        for folder in {t.parent for t in targets}:
            _fsync(folder, directory=True)
    finally:
        with _no_signals():
            for tmp in tmps:
                with contextlib.suppress(OSError):
                    tmp.unlink()


def write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (see :func:`atomic_path`); returns the path."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    return write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def _no_signals() -> Iterator[None]:
    """Hold SIGINT/SIGTERM back during a few renames (they are delivered right after)."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not (
        threading.main_thread()
    ):
        yield
        return
    held = {signal.SIGINT, signal.SIGTERM}
    old = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


@contextlib.contextmanager
def _locked(folder: Path) -> Iterator[None]:
    """An exclusive ``flock`` of ``folder`` (no lock where fcntl is missing)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield
        return
    fd = os.open(folder, os.O_RDONLY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # releases the lock


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux renameat2); False where the system cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    r = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange)
    if r == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _set_names(folder: Path, manifest: str, generator: str = "envshade") -> set[str]:
    """Names of the set in ``folder``: its manifest and the files it lists, if the manifest's
    ``"generator"`` starts with ``generator`` (any other manifest is the user's file)."""
    try:
        doc = json.loads((folder / manifest).read_text())
        ours = isinstance(doc, dict) and str(doc.get("generator", "")).startswith(generator)
        files = doc.get("files", []) if ours else []
        listed = {str(f.get("path", "")) if isinstance(f, dict) else str(f) for f in files}
    except (OSError, ValueError, AttributeError):
        return set()
    return ({manifest} if ours else set()) | {p.split("/", 1)[0] for p in listed if p}


def _carry_over(old: Path, stage: Path, manifest: str) -> list[str]:
    """Link the user's files of ``old`` into ``stage``; returns the names to move after."""
    skip = _set_names(old, manifest) | set(os.listdir(stage))
    later = []
    for e in os.scandir(old):
        if e.name in skip:
            continue
        if e.is_symlink():
            os.symlink(os.readlink(e.path), stage / e.name)
        elif e.is_file(follow_symlinks=False):
            try:
                os.link(e.path, stage / e.name)
            except OSError:
                shutil.copy2(e.path, stage / e.name)
        else:
            later.append(e.name)
    return later


def _swap_in(stage: Path, target: Path, manifest: str) -> None:
    """Make ``stage`` the folder ``target`` (see the module docstring); ``stage`` is removed."""
    with _locked(target.parent):
        if not target.is_dir():
            os.chmod(stage, _default_mode(directory=True))
            with _no_signals():
                os.rename(stage, target)
                _fsync(target.parent, directory=True)
            return
        later = _carry_over(target, stage, manifest)
        os.chmod(stage, os.stat(target).st_mode & 0o7777)
        _fsync(stage, directory=True)
        with _no_signals():
            if _exchange(stage, target):
                old = stage
            else:  # two renames: a kill between them leaves both sets hidden
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-",
                                            dir=target.parent))  # fmt: skip
                os.rename(target, old)  # replaces the empty folder
                os.rename(stage, target)
            _fsync(target.parent, directory=True)
            for name in later:
                os.rename(old / name, target / name)
        shutil.rmtree(old, ignore_errors=True)


def check_set_folder(
    path: str | os.PathLike[str], generator: str, manifest: str = "manifest.json"
) -> Path:
    """Refuse a folder :func:`atomic_dir` may not replace (call it before long work);
    returns the real path of the folder (symlinks resolved)."""
    shown = Path(path)
    target = Path(os.path.realpath(shown))  # a symlinked folder: replace what it points to
    if target.exists() and not target.is_dir():
        raise EnvshadeError(f"{shown}: exists and is not a folder")
    if Path.cwd().resolve().is_relative_to(target):
        raise EnvshadeError(f"{shown}: is the current folder (or holds it); write into a new one")
    if (target / manifest).exists() and not _set_names(target, manifest, generator):
        raise EnvshadeError(
            f"{shown / manifest}: exists and was not written by {generator}; "
            "write into another folder"
        )
    return target


@contextlib.contextmanager
def atomic_dir(
    path: str | os.PathLike[str], generator: str, manifest: str = "manifest.json"
) -> Iterator[Path]:
    """Yield a staging folder; on success it replaces the folder ``path`` in one step.

    Write the set's files into the staging folder (with the writers of this package) and
    the ``manifest`` (a JSON object with ``"generator": generator`` and ``files``, a list of
    ``{"path": NAME}``) last. A folder whose manifest another program (or another envshade
    command) wrote is refused. Errors name ``path``, not the staging folder. See the module
    docstring for the guarantees.
    """
    shown = Path(path)
    target = check_set_folder(shown, generator, manifest)
    stage: Path | None = None
    try:
        with _failures_name(shown):
            target.parent.mkdir(parents=True, exist_ok=True)
            _sweep(target.parent, target.name, target)
            stage = Path(
                tempfile.mkdtemp(prefix=f".{target.name}.tmp-{os.getpid()}-", dir=target.parent)
            )
            _STAGED[str(stage)] = str(shown)
            yield stage
            _pause()
            _swap_in(stage, target, manifest)
    finally:
        if stage is not None:
            _STAGED.pop(str(stage), None)
            with _no_signals():
                shutil.rmtree(stage, ignore_errors=True)
