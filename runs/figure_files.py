"""Figures written as chainsim writes its own files: never through a link, whole or not at all.

A figure goes to a fresh file beside its name (created exclusively, so no link is followed), is
flushed, and is renamed over the name; a link, FIFO or directory at the name is refused with one
line. The plot scripts of runs/ (installed beside this file) save through save_figure.
"""
import os
import sys
import tempfile


def refuse(path, why):
    sys.exit(f"chainsim: error: {path}: {why}")


def save_figure(fig, path, **savefig_args):
    if os.path.islink(path):
        refuse(path, "is a symbolic link: chainsim never writes through one (remove it)")
    if os.path.lexists(path) and not os.path.isfile(path):
        refuse(path, "is not a regular file: chainsim writes only regular files")
    folder = os.path.dirname(path) or "."
    if not os.path.isdir(folder):
        refuse(path, f"{folder} is not a directory")
    fmt = os.path.splitext(path)[1].lstrip(".") or "png"
    fd, staging = tempfile.mkstemp(prefix=os.path.basename(path) + ".", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "wb") as f:
            fig.savefig(f, format=fmt, **savefig_args)
            f.flush()
            os.fsync(f.fileno())
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o666 & ~umask)  # mkstemp's 0600 would hide the figure from the group
        os.replace(staging, path)
    except BaseException:
        if os.path.lexists(staging):
            os.unlink(staging)
        raise
