"""``conductor console``: serve the operator console for one robot until Ctrl-C.

    conductor console mini_hubo --robot tcp/127.0.0.1:7448 --stream tcp/127.0.0.1:7447

prints ``http://127.0.0.1:8765/#key=…``: open it in a browser on this machine. The
key (the robot's teleop key file) travels in the URL fragment, which a browser
never sends to a server, and the page keeps it for its tab.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading

HELP = "serve the operator console (a web page on 127.0.0.1) for a teleoperated robot"
DESCRIPTION = ("Serve a web page on 127.0.0.1 with the robot's live state (ZMP, CoM, feet, tilt, loop health, from "
               "its state stream) and its teleop status, gait commands, stop and e-stop buttons. Commands need the "
               "robot's teleop key (--key-file), which the printed URL carries; watching does not. Runs until "
               "Ctrl-C or SIGTERM. See docs/teleop-and-streaming.md.")


def arguments(p: argparse.ArgumentParser) -> None:
    """The command's arguments."""
    p.add_argument("platform", nargs="?", default="mini_hubo", help="the robot's platform (default mini_hubo)")
    p.add_argument("--robot", action="append", metavar="ENDPOINT",
                   help="the robot's teleop endpoint, script.teleop.listen (default tcp/127.0.0.1:7448; repeatable)")
    p.add_argument("--stream", action="append", metavar="ENDPOINT",
                   help="the robot's state stream endpoint, stream.listen (default tcp/127.0.0.1:7447; repeatable)")
    p.add_argument("--port", type=int, default=8765, help="port on 127.0.0.1 (default 8765; 0: any free port)")
    p.add_argument("--key-file", help="the robot's teleop key (default: teleop.key in this user's run directory)")


def main(args: argparse.Namespace) -> int:
    """Serve until a stop signal; exit 0."""
    from conductor.console.server import Console
    from conductor.zenoh_config import check_endpoint
    from conductor_algorithms.teleop_auth import load_key

    robot = [check_endpoint(e, f"--robot[{i}]", False) for i, e in enumerate(args.robot or ["tcp/127.0.0.1:7448"])]
    stream = [check_endpoint(e, f"--stream[{i}]", False)
              for i, e in enumerate(args.stream or ["tcp/127.0.0.1:7447"])]
    key = load_key(args.key_file)
    done = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: done.set())
    with Console(args.platform, key, robot, stream, port=args.port) as console:
        print(f"conductor console: {console.url}#key={key.decode()}", flush=True)
        print("  (open it in a browser on this machine; Ctrl-C stops the console)", file=sys.stderr, flush=True)
        done.wait()
    return 0
