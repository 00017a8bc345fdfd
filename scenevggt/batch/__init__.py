"""Batch replay and regression over many recordings, on this machine (a process pool) or a Ray cluster.

The engines only schedule: each task calls the ordinary `replay` / regression code, so a batch output is the
same file a lone `scenevggt replay` would write (diagnostics aside).
"""
