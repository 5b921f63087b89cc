"""Coverage-guided fuzzing of the C3D reader (pre-checks + ezc3d) with atheris (libFuzzer).

    python fuzz/fuzz_c3d.py WORK_DIR tests/corpus/c3d -max_total_time=600 -rss_limit_mb=1600 -timeout=5

ezc3d reads only from a path, so each input is written to one temporary file
(in ``/dev/shm`` when it exists) and read with :func:`mocapflow.io.c3d.read_c3d`.
A :class:`~mocapflow.errors.FormatError` is a normal outcome; any other
exception, a segfault inside ezc3d (libFuzzer's signal handler reports it as a
crash), a hang or an over-allocation is a finding. The Python code of mocapflow
is instrumented for coverage; ezc3d's native code is not (it is found through
the Python branches it makes the pre-checks take, and by its crashes).
"""

import os
import sys
import tempfile
import warnings

import atheris

with atheris.instrument_imports(include=["mocapflow"]):
    from mocapflow.errors import FormatError
    from mocapflow.io import c3d

_DIR = "/dev/shm" if os.path.isdir("/dev/shm") and os.access("/dev/shm", os.W_OK) else None
_FD, PATH = tempfile.mkstemp(prefix="mocapflow-fuzz-", suffix=".c3d", dir=_DIR)
os.close(_FD)


def TestOneInput(data: bytes) -> None:
    with open(PATH, "wb") as fh:
        fh.write(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            c3d.read_c3d(PATH)
        except FormatError as exc:
            if exc.offset is None:
                raise AssertionError(f"FormatError without a byte offset: {exc}") from None


def main() -> None:
    import atexit

    atexit.register(lambda: os.path.exists(PATH) and os.unlink(PATH))
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
