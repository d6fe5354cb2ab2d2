"""Errors that reach the user, and atomic output files.

A :class:`InputError` names the file and the place (line, column, channel or
time). The CLI prints it on one line and exits with code 2.
"""

from __future__ import annotations

import contextlib
import os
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
    ever left under the final name.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{final.name}.", suffix=".tmp", dir=final.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)  # mkstemp makes 0600; outputs get the usual mode
    try:
        yield tmp_path
        os.replace(tmp_path, final)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike) -> Iterator[Path]:
    """Yield a staging directory next to ``path``; move its contents into ``path`` on success.

    A directory output (a dataset: run files and the manifest that names them) is
    built whole in the staging directory, so a failure part-way leaves ``path`` as it
    was. On success the staging directory is renamed to ``path`` when ``path`` is
    absent or empty; otherwise each file is moved in, those in subdirectories first
    and the top-level ones (a manifest) last, so an index never names a file not yet
    in place. The staging directory is removed in every case.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(stage, 0o777 & ~umask)  # mkdtemp makes 0700; outputs get the usual mode
    try:
        yield stage
        _publish(stage, final)
    finally:
        if stage.exists():
            import shutil

            shutil.rmtree(stage, ignore_errors=True)


def _publish(stage: Path, final: Path) -> None:
    if not final.exists() or (final.is_dir() and not any(final.iterdir())):
        os.replace(stage, final)   # rename(2) replaces an empty directory
        return
    files = sorted((p for p in stage.rglob("*") if p.is_file()),
                   key=lambda p: (-len(p.relative_to(stage).parts), str(p)))
    for src in files:
        dest = final / src.relative_to(stage)
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(src, dest)


@contextlib.contextmanager
def staged_outputs() -> Iterator:
    """Several outputs of one command, all or none: ``stage(path)`` gives a temporary path next to
    ``path`` (a directory with ``directory=True``) to write instead; when the block completes, every
    one is moved into place, and when it fails, every one is removed (no output written before the
    failing one is left behind)."""
    staged: list[tuple[Path, Path, bool]] = []

    def stage(path, directory: bool = False) -> Path:
        final = Path(path)
        if final.is_dir() != directory and final.exists():
            raise InputError(final, "the output must be a directory" if directory else "the output is a directory")
        try:
            final.parent.mkdir(parents=True, exist_ok=True)
            if directory:
                tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", suffix=".partial", dir=final.parent))
            else:
                fd, name = tempfile.mkstemp(prefix=f".{final.stem}.partial-", suffix=final.suffix, dir=final.parent)
                os.close(fd)
                tmp = Path(name)
        except OSError as exc:
            raise InputError(final, f"cannot write the output here: {exc.strerror or exc}") from None
        staged.append((tmp, final, directory))
        return tmp

    try:
        yield stage
        umask = os.umask(0)
        os.umask(umask)
        for tmp, final, directory in staged:
            os.chmod(tmp, (0o777 if directory else 0o666) & ~umask)
            if directory:
                _publish(tmp, final)
            else:
                os.replace(tmp, final)
    finally:
        import shutil

        for tmp, _, directory in staged:
            if directory:
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                tmp.unlink(missing_ok=True)
