"""Errors that reach the user, and atomic output files.

A :class:`InputError` names the file and the place (line, column, channel or
time). The CLI prints it on one line and exits with code 2.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


class TrackreplayError(Exception):
    """Base class of the errors the CLI reports as a one-line message."""


class InputError(TrackreplayError):
    """Bad input: names the file and the place in it.

    Parameters
    ----------
    path : str or Path
        The offending file.
    message : str
        What is wrong.
    where : str, optional
        The place: ``"line 12, column 'yaw_rate[deg/s]'"``, ``"channel yaw_rate, t=1.230 s"``.
    """

    def __init__(self, path, message: str, where: str | None = None):
        self.path = str(path)
        self.where = where
        self.message = message
        place = f" ({where})" if where else ""
        super().__init__(f"{self.path}{place}: {message}")


def refuse_overwrite(source, output, message: str = "the output would overwrite the input file") -> None:
    """Raise :class:`InputError` (naming ``source``) when ``output`` is ``source`` itself: inputs are never
    replaced by what was made from them."""
    src, out = Path(source), Path(output)
    if out.exists() and src.exists() and out.resolve() == src.resolve():
        raise InputError(src, message)


class ConfigError(InputError):
    """A parameter file (vehicle, controller, maneuver) is invalid; names the key."""


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it into place on success.

    On any exception the temporary file is removed, so no partial output is
    ever left under the final name (one output of :func:`staged_outputs`).
    """
    with staged_outputs() as stage:
        yield stage(path)


def _made_parents(final: Path) -> list[Path]:
    """Create ``final``'s missing parents; return the ones made, deepest first (to undo on failure)."""
    made, p = [], final.parent
    while not p.exists():
        made.append(p)
        p = p.parent
    final.parent.mkdir(parents=True, exist_ok=True)
    return made


# The staging names :func:`staged_outputs` makes (``tempfile``'s 8 random characters): a directory
# inside the output directory, one beside it, a file beside its output.
_STAGING = re.compile(r"\.partial-[a-z0-9_]{8}|\..+\.[a-z0-9_]{8}\.partial|\..+\.partial-[a-z0-9_]{8}")


def is_staging(name: str) -> bool:
    """Whether the file or directory ``name`` is an output still being written (:func:`staged_outputs`;
    a reader listing a folder leaves it out)."""
    return _STAGING.fullmatch(name) is not None


def _stage_dir(final: Path) -> Path:
    """A staging directory for the directory output ``final``: inside it when it exists (its own
    filesystem, mode and owner; a mount point stays one), else beside it."""
    if final.exists():
        return Path(tempfile.mkdtemp(prefix=".partial-", dir=final))
    return Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))


def _publish(stage: Path, final: Path) -> None:
    """Move the staged directory's contents into ``final``: a rename when ``final`` does not exist;
    else file by file, those in subdirectories first and the top-level ones (an index) last."""
    if not final.exists():
        os.replace(stage, final)
        return
    files = sorted((p for p in stage.rglob("*") if p.is_file()),
                   key=lambda p: (-len(p.relative_to(stage).parts), str(p)))
    for src in files:
        dest = final / src.relative_to(stage)
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dest)


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a staging directory for the directory output ``path``; move its contents in on success.

    A directory output (a dataset: run files and the manifest that names them) is
    built whole in the staging directory, so a failure part-way leaves ``path`` as it
    was (parents made for it are removed again). The staging directory is inside
    ``path`` when it exists, beside it when not (:func:`_stage_dir`), so paths written
    relative to the dataset root must be made relative to ``path``, not to the stage.
    """
    with staged_outputs() as stage:
        yield stage(path, directory=True)


@contextlib.contextmanager
def staged_outputs() -> Iterator:
    """Several outputs of one command, all or none: ``stage(path)`` gives a temporary path next to
    ``path`` (a directory with ``directory=True``, see :func:`_stage_dir`) to write instead; when the
    block completes, every one is moved into place, and when it fails, every one is removed, and so
    are the parent directories made for them (no output written before the failing one is left)."""
    staged: list[tuple[Path, Path, bool]] = []
    made: list[Path] = []

    def stage(path, directory: bool = False) -> Path:
        final = Path(os.path.abspath(path))
        if final.exists() and final.is_dir() != directory:
            raise InputError(final, "the output must be a directory" if directory else "the output is a directory")
        try:
            made.extend(_made_parents(final))
            if directory:
                tmp = _stage_dir(final)
            else:
                # no real suffix: a reader globbing for ``*.mcap`` never takes a file still being written
                fd, name = tempfile.mkstemp(prefix=f".{final.name}.partial-", dir=final.parent)
                os.close(fd)
                tmp = Path(name)
        except OSError as exc:
            raise InputError(final, f"cannot write the output here: {exc.strerror or exc}") from None
        staged.append((tmp, final, directory))
        return tmp

    ok = False
    try:
        yield stage
        umask = os.umask(0)
        os.umask(umask)
        for tmp, final, directory in staged:
            if directory:
                if not final.exists():
                    os.chmod(tmp, 0o777 & ~umask)   # mkdtemp makes 0700; a new output gets the usual mode
                _publish(tmp, final)
            else:
                os.chmod(tmp, 0o666 & ~umask)
                os.replace(tmp, final)
        ok = True
    finally:
        for tmp, _, directory in staged:
            if directory:
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                tmp.unlink(missing_ok=True)
        if not ok:
            for p in sorted(set(made), key=lambda p: -len(p.parts)):
                with contextlib.suppress(OSError):
                    p.rmdir()   # only if still empty
