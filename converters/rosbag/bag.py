"""Opening ROS 1 `.bag` files and ROS 2 bags (sqlite3 or mcap storage) with `rosbags`' AnyReader.

ROS 1 bags embed their message definitions (so `tf/tfMessage` works although Noetic's store lacks it);
ROS 2 bags fall back to the Humble type store for definitions they do not carry.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

from data_schemas.errors import InputError


@dataclass(frozen=True)
class TopicInfo:
    topic: str
    msgtype: str  # ROS 2 style, e.g. sensor_msgs/msg/Image
    count: int


def is_ros1(path: Path) -> bool:
    return path.is_file() and path.suffix == ".bag"


@contextmanager
def open_bag(path: str | Path) -> Iterator:
    """An open AnyReader; every failure to open becomes an InputError naming the bag."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    bag = Path(path)
    if not bag.exists():
        raise InputError(f"{bag}: no such file or folder")
    try:
        store = get_typestore(Stores.ROS1_NOETIC if is_ros1(bag) else Stores.ROS2_HUMBLE)
        reader = AnyReader([bag], default_typestore=store)
        reader.open()
    except Exception as exc:  # rosbags raises several unrelated types (AnyReaderError, ReaderError, OSError, ...)
        hint = ""
        if bag.is_dir() and not (bag / "metadata.yaml").is_file():
            hint = "; a ROS 2 bag is a folder with metadata.yaml"
        raise InputError(f"{bag}: not a readable ROS 1 bag or ROS 2 bag ({type(exc).__name__}: {exc}){hint}") from None
    try:
        yield _CheckedReader(reader, bag)
    finally:
        reader.close()


class _CheckedReader:
    """The AnyReader, with damage found while reading messages (a bit-flipped chunk, a bad record) raised as an
    InputError naming the bag instead of the library's own exception types."""

    def __init__(self, reader, bag: Path) -> None:
        self._reader = reader
        self._bag = bag

    def __getattr__(self, name: str):
        return getattr(self._reader, name)

    def messages(self, *args, **kwargs) -> Iterator:
        stream = self._reader.messages(*args, **kwargs)
        count = 0
        while True:
            try:
                item = next(stream)
            except StopIteration:
                return
            except Exception as exc:
                raise InputError(f"{self._bag}: damaged bag, unreadable after {count} messages "
                                 f"({type(exc).__name__}: {exc})") from None
            count += 1
            yield item

    def deserialize(self, raw: bytes, msgtype: str):
        try:
            return self._reader.deserialize(raw, msgtype)
        except Exception as exc:
            raise InputError(f"{self._bag}: a {msgtype} message does not decode "
                             f"({type(exc).__name__}: {exc})") from None


def topics_of(reader) -> list[TopicInfo]:
    """Every topic with its type and message count (connections of one topic summed)."""
    found: dict[tuple[str, str], int] = {}
    for conn in reader.connections:
        key = (conn.topic, conn.msgtype)
        found[key] = found.get(key, 0) + int(conn.msgcount)
    return [TopicInfo(t, m, c) for (t, m), c in sorted(found.items())]


def describe_topics(topics: list[TopicInfo]) -> str:
    return ", ".join(f"{t.topic} ({t.msgtype}, {t.count})" for t in topics) or "no topics"


def format_topic_table(topics: list[TopicInfo]) -> str:
    if not topics:
        return "(no topics)"
    width = max(len(t.topic) for t in topics)
    type_width = max(len(t.msgtype) for t in topics)
    return "\n".join(f"{t.topic:<{width}}  {t.msgtype:<{type_width}}  {t.count}" for t in topics)
