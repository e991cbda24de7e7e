"""Files written whole or not at all.

A file is written under a temporary name beside its target (the same folder, so the same filesystem) and
renamed onto it (``os.replace``, atomic on POSIX) only once complete; a failure (a full disk, Ctrl-C)
removes the temporary, so that a reader finds the old file or none, never a torn one that it might accept.

An ``OSError`` raised while writing names the target (a write on an open file, pyarrow's or
``torch.save``'s names no file, and the temporary's name would mean nothing to the user) and carries a note
that says it was raised writing (:func:`while_writing`): the command line reports "could not write" it.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def temporary_beside(path: Path) -> Path:
    """The temporary name :func:`replacing` writes ``path`` under: hidden, per process (two processes may
    write the same file), and ending in ``path``'s own suffix, by which imageio, matplotlib, numpy and
    PIL choose the format they write."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp{path.suffix}")


WRITING = "raised while writing the file"


def while_writing(err: OSError) -> bool:
    """Whether ``err`` was raised writing a file (through :func:`naming`), not reading one."""
    return WRITING in getattr(err, "__notes__", ())


@contextmanager
def naming(path: Path | str) -> Iterator[None]:
    """Mark an ``OSError`` raised in the block as raised writing ``path``, and give it ``path``'s name when
    it names no file (or only the temporary beside ``path``)."""
    path = Path(path)
    try:
        yield
    except OSError as err:
        if err.filename is None or err.filename == str(temporary_beside(path)):
            err.filename = str(path)
        if not while_writing(err):
            err.add_note(WRITING)
        raise


@contextmanager
def replacing(path: Path | str) -> Iterator[Path]:
    """A temporary path to write ``path``'s new content to; renamed onto ``path`` when the block ends,
    removed if it raises."""
    path = Path(path)
    tmp = temporary_beside(path)
    with naming(path):
        try:
            yield tmp
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(OSError):  # the error that brought us here is the one to report
                tmp.unlink(missing_ok=True)
            raise


def write_bytes(path: Path | str, data: bytes) -> None:
    """``data`` into ``path``, whole or not at all."""
    with replacing(path) as tmp:
        tmp.write_bytes(data)


def write_text(path: Path | str, text: str) -> None:
    """``text`` into ``path``, whole or not at all."""
    write_bytes(path, text.encode())


def ensure_folder(folder: Path) -> None:
    """Create ``folder`` and its parents; a file in the way is an error naming it (``mkdir`` says "File
    exists" of the file, which reads as if the folder were there)."""
    with naming(folder):
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except FileExistsError as err:
            raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR), err.filename) from None
