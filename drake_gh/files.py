"""Files a run reads and writes: atomic writers and the log reader.

Each file is written to a temporary name in its folder and renamed, so an
interrupted run never leaves a half-written file behind and an earlier run's
file stays intact until replaced.
"""

import os
import tempfile
import warnings
from pathlib import Path

import numpy as np

_UMASK = os.umask(0)
os.umask(_UMASK)


def atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_text(path: Path, text: str) -> None:
    def w(tmp):
        with open(tmp, "w") as f:
            f.write(text)
    atomic_write(Path(path), w)


def write_log_csv(path: Path, log: dict) -> None:
    names = list(log)
    table = np.column_stack([log[k] for k in names])

    def w(tmp):
        with open(tmp, "w") as f:
            f.write(",".join(names) + "\n")
            np.savetxt(f, table, delimiter=",", fmt="%.9g")
    atomic_write(Path(path), w)


def read_log_csv(path) -> dict:
    """A ``log.csv`` of ``write_log_csv`` as columns of floats; ValueError naming the file
    when it holds no samples."""
    with open(path) as fh:
        names = fh.readline().strip().split(",")
    if names == [""]:
        raise ValueError(f"{path}: empty log")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # numpy's "no data" warning
        data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    if data.shape[0] == 0:
        raise ValueError(f"{path}: no samples")
    return {n: data[:, i] for i, n in enumerate(names)}


