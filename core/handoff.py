"""A render's context handed to its worker processes through one shared file, not their pipes.

The context (scene, lights, and the light trees the parent already built for the automatic
method's pilot) is pickled once with its large arrays out of band (pickle protocol 5) and those
written to one file in memory (/dev/shm where it has room, else the temporary directory); each
worker maps the file copy-on-write and unpickles its arrays in place. Through the pipes the
Cornell box's 300K-light trees (149 MB) took 0.33 s per worker, one worker after the other —
about what building them costs each worker (0.86 s) — where the file is written once and mapped
by all. The parent removes the file once every worker has it mapped (`remove`), and at the next
render any file left by a parent that was killed (`sweep`). Where there is no room, or on a
system without this kind of file sharing (Windows), the payload goes through the pipes.
"""
from __future__ import annotations

import glob
import mmap
import os
import pickle
import tempfile

PREFIX = "manylights-"
MIN_BYTES = 1 << 20  # smaller payloads go through the pipes
ALIGN = 64


def _dirs():
    return [d for d in ("/dev/shm", tempfile.gettempdir()) if os.path.isdir(d)]


def write(kind: str, payload) -> tuple[bytes, str | None]:
    """The message that hands `payload` to a worker, and the file it refers to (None: the
    message holds everything)."""
    bufs = []
    blob = pickle.dumps((kind, payload), protocol=5, buffer_callback=bufs.append)
    raws = [b.raw() for b in bufs]
    total = sum(r.nbytes + ALIGN for r in raws)
    if os.name == "posix" and total >= MIN_BYTES:
        for d in _dirs():
            path = None
            try:
                st = os.statvfs(d)
                if st.f_bavail * st.f_frsize < 1.25 * total:
                    continue
                fd, path = tempfile.mkstemp(prefix=f"{PREFIX}{os.getpid()}-", dir=d)
                spans = []
                with os.fdopen(fd, "wb") as f:
                    at = 0
                    for r in raws:
                        pad = -at % ALIGN
                        f.write(bytes(pad))
                        at += pad
                        spans.append((at, r.nbytes))
                        f.write(r)
                        at += r.nbytes
                return pickle.dumps(("shared", path, spans, blob), protocol=5), path
            except OSError:  # no room after all, or no such file system: the next, or the pipes
                remove(path)
    return pickle.dumps((kind, payload), protocol=5), None


def read(msg):
    """(kind, payload) from a message of `write`, read off the pipe."""
    if msg[0] != "shared":
        return msg
    _, path, spans, blob = msg
    with open(path, "rb") as f:
        view = memoryview(mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_COPY))
    return pickle.loads(blob, buffers=[view[a:a + n] for a, n in spans])


def remove(path: str | None):
    if path:
        try:
            os.unlink(path)
        except OSError:
            pass


def sweep():
    """Remove the files of parents that are no longer running (killed before they could)."""
    for d in _dirs():
        for path in glob.glob(os.path.join(d, PREFIX + "*-*")):
            try:
                pid = int(os.path.basename(path)[len(PREFIX):].split("-")[0])
                os.kill(pid, 0)
            except ProcessLookupError:
                remove(path)
            except (ValueError, OSError):
                pass
