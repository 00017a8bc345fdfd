"""The output MCAP of a live run (or of its replay with skips): block results through the contract's
output encoders (`data_schemas.outputs`), written atomically like a replay's output."""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

from data_schemas import topics as T
from data_schemas.outputs import ObjectSceneEncoder, ViewerChannels, write_block_result
from data_schemas.writer import McapWriter


class BlockResultFile:
    """`write(result)` per BlockResult; the file appears at `path` only when closed cleanly."""

    def __init__(self, path: str | os.PathLike, metadata: dict[str, str], *, force: bool = False,
                 compression: str = "lz4", final_poses: Callable[[], Sequence[tuple[int, Any]]] | None = None) -> None:
        """`final_poses()`, called at a clean close: (time, T_world_camera) per frame for the final pose channel
        (the pipeline's `final_trajectory`)."""
        self.writer = McapWriter(path, metadata, metadata_name=T.REPLAY_METADATA, force=force,
                                 compression=compression)
        self.scene = ObjectSceneEncoder()
        self.viewer = ViewerChannels()  # frame tree, trajectories, accumulated map (no ground truth live)
        self.results = 0
        self.final_poses = final_poses

    def write(self, result) -> None:
        write_block_result(self.writer, result, self.scene, viewer=self.viewer)
        self.results += 1

    def close(self) -> None:
        final = self.final_poses() if self.final_poses is not None else ()
        for topic, message, t in self.viewer.final_messages(None, final_poses=final):
            self.writer.write(topic, message, t)
        self.writer.close()

    def abort(self) -> None:
        self.writer.abort()

    def __enter__(self) -> "BlockResultFile":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()  # with the final viewer messages
        else:
            self.writer.__exit__(exc_type, exc, tb)  # abort on an exception
