"""Coverage-guided fuzzing of the BVH reader with atheris (libFuzzer).

    python fuzz/fuzz_bvh.py WORK_DIR tests/corpus/bvh -max_total_time=600 -rss_limit_mb=1600 -timeout=5

The input bytes are decoded as the reader does (UTF-8 with a BOM stripped, else
Latin-1) and parsed in memory by :func:`mocapflow.io.bvh.parse_bvh`. A
:class:`~mocapflow.errors.FormatError` is a normal outcome; any other exception,
a hang (``-timeout``) or more than ``-rss_limit_mb`` of memory is a finding
(libFuzzer writes the input to ``crash-*``/``timeout-*``/``oom-*``, see
``-artifact_prefix``). New inputs go to the first corpus folder, so give a work
folder first and the seed corpus second.
"""

import sys
import warnings

import atheris

with atheris.instrument_imports(include=["mocapflow"]):
    from mocapflow.errors import FormatError
    from mocapflow.io import bvh


def decode(data: bytes) -> str:
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def TestOneInput(data: bytes) -> None:
    text = decode(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            bvh.parse_bvh(text, "<fuzz>")
        except FormatError as exc:
            if exc.line is None and exc.offset is None:
                raise AssertionError(f"FormatError without a line: {exc}") from None


def main() -> None:
    atheris.Setup(sys.argv, TestOneInput)
    atheris.Fuzz()


if __name__ == "__main__":
    main()
