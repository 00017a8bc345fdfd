"""`scenevggt convert rosbag BAG -o OUT.mcap` and `scenevggt convert rosbag BAG --list`."""

from __future__ import annotations

import argparse

HELP = "ROS 1 .bag or ROS 2 bag (sqlite3 / mcap) -> MCAP; defaults fit the TUM RGB-D bags; --list shows topics"
OUTPUT_OPTIONAL = True  # `--list` needs no -o; run() insists on it otherwise


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from converters.rosbag.topic_map import TopicMap

    d = TopicMap()
    parser.add_argument("source", metavar="BAG", help="a ROS 1 .bag file, or a ROS 2 bag folder / .db3 / .mcap")
    parser.add_argument("--list", action="store_true", help="print the bag's topics, types and counts, then exit")
    parser.add_argument("--color-topic", help=f"sensor_msgs/Image or CompressedImage (default {d.color})")
    parser.add_argument("--depth-topic", help=f"sensor_msgs/Image, 32FC1 metres or 16UC1 mm (default {d.depth})")
    parser.add_argument("--camera-info-topic", help=f"colour sensor_msgs/CameraInfo (default {d.camera_info})")
    parser.add_argument("--depth-camera-info-topic",
                        help=f"depth sensor_msgs/CameraInfo (default {d.depth_camera_info}; absent: the colour one)")
    parser.add_argument("--imu-topic", help=f"sensor_msgs/Imu (default {d.imu})")
    parser.add_argument("--tf-topic", action="append",
                        help=f"tf topic(s) to read (repeatable; default {' and '.join(d.tf)})")
    parser.add_argument("--gt-parent", help=f"ground-truth parent frame in tf (default {d.gt_parent})")
    parser.add_argument("--gt-child", help=f"ground-truth child (body) frame in tf (default {d.gt_child})")
    parser.add_argument("--camera-frame",
                        help="the colour camera's optical frame in tf (default: the images' header.frame_id)")
    parser.add_argument("--gt-camera-offset", choices=["auto", "tf", "none"], default="auto",
                        help="carry the ground truth from the child frame to the camera frame: tf = through the "
                             "bag's fixed tf chain (error if missing), none = store child pose unchanged, auto "
                             "(default) = tf when the chain exists, else unchanged with a warning")


def run(args: argparse.Namespace) -> int:
    from converters.rosbag.bag import format_topic_table, open_bag, topics_of
    from converters.rosbag.convert import convert_rosbag
    from converters.rosbag.topic_map import TopicMap
    from data_schemas.errors import InputError

    if args.list:
        with open_bag(args.source) as reader:
            print(format_topic_table(topics_of(reader)))
        return 0
    if not args.output:
        raise InputError("-o/--output is required (only --list runs without it)")
    chosen = {"color": args.color_topic, "depth": args.depth_topic, "camera_info": args.camera_info_topic,
              "depth_camera_info": args.depth_camera_info_topic, "imu": args.imu_topic,
              "tf": tuple(args.tf_topic) if args.tf_topic else None, "gt_parent": args.gt_parent,
              "gt_child": args.gt_child, "camera_frame": args.camera_frame}
    explicit = {k: v for k, v in chosen.items() if v is not None}
    topics = TopicMap(**explicit, explicit=frozenset(explicit))
    report = convert_rosbag(args.source, args.output, topics=topics, gt_camera_offset=args.gt_camera_offset,
                            force=args.force, compression=args.compression, verify=not args.no_verify)
    print(report.text())
    return 0
