"""Process-wide speed settings: nothing patched at import, applied explicitly, never a change of bytes."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SCRIPT = textwrap.dedent("""
    import sys, zlib
    import mcap.stream_reader as sr
    import mcap.writer as mw
    import converters, data_schemas.writer, recorders, scenevggt.cli, scenevggt.replay.runner
    assert mw.zlib is zlib and sr.zlib is zlib, "importing the toolkit patched mcap"
    from data_schemas.writer import McapWriter
    from data_schemas import topics as T

    def write(path):
        with McapWriter(path, {"source_format": "test", "sequence": "runtime"}) as w:
            for i in range(20):
                w.write(T.DIAGNOSTICS, {"i": i, "pad": "x" * 5000}, (i + 1) * 1_000_000)
        return open(path, "rb").read()

    out = sys.argv[1]
    plain = write(out + ".a.mcap")
    from scenevggt.runtime import apply_fast_io_settings
    settings = apply_fast_io_settings()
    assert apply_fast_io_settings() == settings  # idempotent
    fast = write(out + ".b.mcap")
    assert (mw.zlib is not zlib) == (sr.zlib is not zlib) == settings.fast_crc
    assert plain == fast, "the fast CRC changed the file's bytes"
    print(settings.fast_crc)
""")


def test_no_patch_at_import_and_same_bytes_after_applying(tmp_path):
    done = subprocess.run([sys.executable, "-c", SCRIPT, str(tmp_path / "w")], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "True"  # isal is a dependency, so the fast CRC is in use on every platform
