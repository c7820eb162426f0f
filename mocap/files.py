"""Output files: written atomically, and never over an input unless asked."""

import os
import tempfile
from contextlib import contextmanager
from pathlib import Path


def check_not_input(path, inputs, overwrite=False):
    """Raise ``FileExistsError`` if ``path`` is one of ``inputs`` (paths) and not ``overwrite``."""
    path = Path(path)
    if overwrite or not path.exists():
        return
    for src in inputs:
        if src and Path(src).exists() and path.samefile(src):
            raise FileExistsError(f"{path}: refusing to overwrite the input file (ask for it explicitly to do so)")


@contextmanager
def atomic_path(path):
    """A temporary path beside ``path`` to write to; on success it replaces ``path`` (with the
    mode the umask gives new files), on error it is removed and ``path`` is untouched."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp" + path.suffix)
    os.close(fd)
    try:
        yield tmp
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write(path, write):
    """Call ``write(binary_file)`` on a temporary file beside ``path``, then rename it into place.

    Readers see the old file or the complete new one, never a partial one; on error the
    temporary file is removed and ``path`` is untouched.
    """
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())


def read_table(path):
    """The parsed contents of a ``.json`` file, or of TOML for any other suffix; ``ValueError``
    naming the file and where the syntax broke."""
    import json
    import tomllib

    path = Path(path)
    text = path.read_text(encoding="utf-8")
    try:
        return json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{path}: {e}") from None
