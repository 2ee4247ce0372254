"""Files the extension writes appear whole or not at all: each is written under a temporary name
in its own folder, synced, then renamed over the old one, so a failed write (disk full, a size
limit) leaves the old file as it was."""
import os
import shutil
import tempfile
from pathlib import Path


def _sync_dir(directory: Path):
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_text(path, text: str):
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _sync_dir(path.parent)


class Staging:
    """A temporary folder inside `directory` where a writer (an exporter that also writes side
    files, like OBJ's .mtl) puts its files; `commit()` syncs them and renames them into
    `directory`. Leaving the block without commit removes them."""

    def __init__(self, directory):
        self.directory = Path(directory)

    def __enter__(self):
        self.path = Path(tempfile.mkdtemp(prefix=".metahandles-", dir=self.directory))
        return self

    def commit(self) -> list[Path]:
        done = []
        for f in sorted(self.path.iterdir()):
            with open(f, "rb") as fh:
                os.fsync(fh.fileno())
            dest = self.directory / f.name
            os.replace(f, dest)
            done.append(dest)
        _sync_dir(self.directory)
        return done

    def __exit__(self, *exc):
        shutil.rmtree(self.path, ignore_errors=True)
