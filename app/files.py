"""Output files: checked before the work, written atomically, with the modes the umask gives.

A reader or a killed run never sees a half-written file: data goes to a
temporary file in the same folder, then a rename. ``tempfile`` creates that
file with mode 0600; it is set to ``0o666 & ~umask`` before the rename, so a
written file has the mode any other tool would give it (0644 under umask 022).

relscene never creates a missing parent folder of an output: ``-o out/x.txt``
with no folder ``out`` is refused (a typo in a path should not silently grow a
tree). An output *folder* (export, batch) is created when its parent exists.
"""

from __future__ import annotations

import os
import stat
import tempfile

from relscene.relations.errors import OutputError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def file_mode() -> int:
    """The mode a newly created regular file gets under the current umask."""
    return 0o666 & ~_umask()


def _folder_ok(folder: str, path: str, option: str) -> None:
    if not os.path.exists(folder):
        raise OutputError(path, option, f"the folder '{folder}' does not exist (relscene does not create it)")
    if not os.path.isdir(folder):
        raise OutputError(path, option, f"'{folder}' is a file, not a folder")
    try:  # the one sure test (root passes os.access; /proc refuses new files anyway)
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".tmp-probe-")
    except OSError as exc:
        raise OutputError(path, option, f"cannot create a file in '{folder}' ({exc.strerror or exc})") from None
    os.close(fd)
    os.unlink(probe)


def check_output_file(path: str, option: str = "-o") -> None:
    """Refuse, before any work, an output file path that cannot be written (OutputError)."""
    path = os.fspath(path)
    if os.path.isdir(path):
        raise OutputError(path, option, "is a folder, expected a file name")
    _folder_ok(os.path.dirname(os.path.abspath(path)), path, option)


def check_output_folder(path: str, option: str = "-o") -> None:
    """Refuse, before any work, an output folder that is a file or whose parent is missing (OutputError)."""
    path = os.fspath(path)
    if os.path.exists(path):
        if not os.path.isdir(path):
            raise OutputError(path, option, "is a file, expected a folder")
        _folder_ok(path, path, option)
        return
    _folder_ok(os.path.dirname(os.path.abspath(path)), path, option)


def make_folder(path: str, option: str = "-o") -> None:
    """Create output folder path (its parent must exist); OutputError if that fails."""
    check_output_folder(path, option)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise OutputError(path, option, exc.strerror or str(exc)) from None


def write_all(folder: str, files: dict, option: str = "-o") -> None:
    """Write files (name -> text) into folder, in their order, each atomically (write_atomic).

    Every destination is checked first (check_output_file), so a path that cannot
    take its file (a folder in its place, a folder without write permission)
    stops the call before anything is written.
    """
    paths = {os.path.join(folder, name): text for name, text in files.items()}
    for path in paths:
        check_output_file(path, option)
    for path, text in paths.items():
        write_atomic(path, text, option)


def write_atomic(path: str, data: str | bytes, option: str = "-o") -> None:
    """Write data to path through a temporary file in the same folder and a rename.

    The folder must exist. The file gets mode 0o666 & ~umask. OS errors become
    OutputError (one line naming the path); nothing is left behind. A symbolic
    link is written through (its target replaced, the link kept); a device or a
    named pipe (/dev/stdout, a FIFO) is written into, as a shell's > would.
    """
    path = os.fspath(path)
    if os.path.isdir(path):
        raise OutputError(path, option, "is a folder, expected a file name")
    real = os.path.realpath(path)  # a symbolic link is written through, not replaced
    if os.path.exists(real) and not stat.S_ISREG(os.stat(real).st_mode):  # a device or a pipe: written into, as a shell would
        try:
            with open(real, "wb") as f:
                f.write(data.encode("utf-8") if isinstance(data, str) else data)
        except OSError as exc:
            raise OutputError(path, option, exc.strerror or str(exc)) from None
        return
    folder = os.path.dirname(real)
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".tmp-", suffix=os.path.basename(path))
    except OSError as exc:
        _folder_ok(folder, path, option)
        raise OutputError(path, option, exc.strerror or str(exc)) from None
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a written file gets the umask's modes
        with os.fdopen(fd, "wb") as f:
            f.write(data.encode("utf-8") if isinstance(data, str) else data)
            f.flush()
            os.fchmod(f.fileno(), file_mode())
            os.fsync(f.fileno())
        os.replace(tmp, real)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(path, option, exc.strerror or str(exc)) from None
        raise
