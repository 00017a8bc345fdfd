"""Live sources -> MCAP, crash-safe.

- `source.open_source(SPEC)`: OpenCV capture (camera index, /dev/videoN, stream URL, video file),
  RealSense (`realsense[:SERIAL]`, optional pyrealsense2), synthetic RGB-D (`synthetic[:WxH]`).
- `recorder.record(source, RecordOptions)`: capture -> bounded queue -> encode + write on a worker
  thread; drops counted and listed; SIGINT / SIGTERM finish the file.
- `session.SessionWriter`: writes SESSION.mcap.partial, flushed every 0.5 s, renamed on a clean finish.
- `recover.recover(broken, fixed)`: every complete chunk of a truncated file into an indexed one.
- `live.run_live(source, pipeline, write_result, record=...)`: the pipeline on the stream (keep-newest
  skips, recorded in the session); `live.replay_with_skips(session, pipeline, write_result)` reproduces it.
"""
