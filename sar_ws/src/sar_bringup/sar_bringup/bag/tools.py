"""`./sar bag info BAG` and `./sar bag repair IN OUT` (like ``ros2 bag info`` / ``reindex``).

``repair`` rewrites a bag whose recorder was killed (no summary, no footer, maybe a cut chunk)
into a finished bag with every message up to the last complete chunk, which ``mcap``,
``rosbags``, Foxglove and this project's tools all open. ``./sar run`` does it itself when its
recorder did not close the bag (the report's ``bag_check`` says so).
Exit 0 ok, 1 the bag is damaged (info), 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sar_bringup.bag.tool_session import bad_input


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    info = sub.add_parser("info", help="topics, message counts and whether the bag is intact")
    info.add_argument("bag", help="MCAP bag")
    repair = sub.add_parser("repair", help="rewrite a damaged bag up to its last complete "
                            "chunk")
    repair.add_argument("input", help="damaged MCAP bag (left unchanged)")
    repair.add_argument("output", help="repaired bag to write (must not exist)")
    repair.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"))


def _bad(text: str) -> int:
    return bad_input("bag", text)


def main(args: argparse.Namespace) -> int:
    from sar_common.bag import BagError, BagReader, bag_is_complete, repair_bag

    if args.action == "info":
        try:
            reader = BagReader(args.bag)
            complete = bag_is_complete(args.bag)
            topics, status = reader.topic_summary()
        except BagError as e:
            return _bad(str(e))
        if status is None:   # the summary served; the data section is intact by its CRCs
            status_line = "complete (summary and footer intact)"
        else:
            status_line = status.describe()
        print(json.dumps({"bag": str(args.bag), "complete": complete, "status": status_line,
                          "topics": {t: {"type": i.type, "messages": i.message_count}
                                     for t, i in sorted(topics.items())}}, indent=1))
        return 0 if complete else 1
    src, dst = Path(args.input), Path(args.output)
    if not src.is_file():
        return _bad(f"{src}: no such bag")
    if dst.exists():
        if dst.resolve() == src.resolve():
            return _bad(f"{dst} is the input: write the repaired bag to a new file")
        return _bad(f"{dst} exists already (will not overwrite)")
    if not dst.parent.is_dir():
        return _bad(f"directory {dst.parent} does not exist")
    try:
        status = repair_bag(src, dst, compression=args.compression)
    except BagError as e:
        return _bad(str(e))
    except OSError as e:
        return _bad(f"cannot write {dst}: {e.strerror or e}")
    print(f"sar bag: wrote {status.messages} messages to {dst} "
          f"({'the input was complete' if status.complete else status.reason})",
          file=sys.stderr)
    return 0
