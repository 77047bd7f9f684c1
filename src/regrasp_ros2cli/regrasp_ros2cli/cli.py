"""`ros2`: the project's stand-in for ros2cli, where ros2cli is not installed.

The pinned PyPI wheels of ROS 2 Jazzy have no ros2cli. This command implements, with
ros2cli's syntax and output, the part of it this project's users need:

    ros2 run PKG EXE [ARGS] [--ros-args ...]
    ros2 service list|type|call        ros2 topic list|echo|hz|info
    ros2 param list|get|set|describe   ros2 interface show|list|package
    ros2 bag record|info|play

Where the real ros2cli is installed, scripts/setup.sh does not build this package.
"""
from __future__ import annotations

import argparse
import os
import shlex
import sys

from .messages import InterfaceError

STANDIN = "regrasp's stand-in for ros2cli (the real ros2cli is not installed in this environment)"
COMMANDS = {
    "run": "Run a package specific executable",
    "service": "Various service related sub-commands (list, type, call)",
    "topic": "Various topic related sub-commands (list, echo, hz, info)",
    "param": "Various param related sub-commands (list, get, set, describe)",
    "interface": "Show information about ROS interfaces (show, list, package)",
    "bag": "Various rosbag related sub-commands (record, info, play)",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        self.print_usage(sys.stderr)
        self.exit(2, f"{self.prog}: error: {message}\n")


def _unknown_command(name: str) -> int:
    print(f"ros2: '{name}' is not a command of {STANDIN}.\nIt has:", file=sys.stderr)
    for cmd, text in COMMANDS.items():
        print(f"  {cmd:<10} {text}", file=sys.stderr)
    return 2


def _spin_time(p):
    p.add_argument("--spin-time", type=float, default=0.5,
                   help="Spin time in seconds to wait for discovery (there is no daemon)")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="ros2", description=f"ros2 is an extensible command-line tool for ROS 2 -- here {STANDIN}.")
    sub = ap.add_subparsers(dest="command", metavar="Commands", parser_class=_Parser)

    run = sub.add_parser("run", help=COMMANDS["run"])
    run.add_argument("--prefix", help="Prefix command, which should go before the executable (e.g. 'gdb -ex run --args')")
    run.add_argument("package_name")
    run.add_argument("executable_name")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")

    srv = sub.add_parser("service", help=COMMANDS["service"]).add_subparsers(dest="verb", metavar="Commands",
                                                                             required=True, parser_class=_Parser)
    p = srv.add_parser("list", help="Output a list of available services")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("--include-hidden-services", action="store_true")
    _spin_time(p)
    p = srv.add_parser("type", help="Output a service's type")
    p.add_argument("service_name")
    _spin_time(p)
    p = srv.add_parser("call", help="Call a service")
    p.add_argument("service_name")
    p.add_argument("service_type")
    p.add_argument("values", nargs="?", default="{}", help="Values to fill the request with in YAML format")
    p.add_argument("--stdin", action="store_true", help="Read values from standard input")
    p.add_argument("-r", "--rate", type=float, metavar="N", help="Repeat the call at a specific rate in Hz")

    top = sub.add_parser("topic", help=COMMANDS["topic"]).add_subparsers(dest="verb", metavar="Commands",
                                                                         required=True, parser_class=_Parser)
    p = top.add_parser("list", help="Output a list of available topics")
    p.add_argument("-t", "--show-types", action="store_true")
    p.add_argument("-v", "--verbose", action="store_true")
    _spin_time(p)
    p = top.add_parser("info", help="Print information about a topic")
    p.add_argument("topic_name")
    p.add_argument("-v", "--verbose", action="store_true")
    _spin_time(p)
    p = top.add_parser("echo", help="Output messages from a topic")
    p.add_argument("topic_name")
    p.add_argument("message_type", nargs="?")
    p.add_argument("--once", action="store_true", help="Print the first message received and then exit")
    p.add_argument("--times", type=int, default=None, help="Print N messages and then exit")
    p.add_argument("--timeout", type=float, default=None, help="Give up (exit 1) after this many seconds")
    p.add_argument("--field", default="", help="Echo a selected field of a message ('a.b')")
    p.add_argument("--full-length", "-f", action="store_true", help="Output all elements for arrays and strings")
    p.add_argument("--truncate-length", "-l", type=int, default=128)
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    p.add_argument("--qos-depth", type=int, default=None)
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"])
    p.add_argument("--qos-durability", choices=["transient_local", "volatile"])
    _spin_time(p)
    p = top.add_parser("hz", help="Print the average publishing rate to screen")
    p.add_argument("topic_name")
    p.add_argument("--window", "-w", type=int, default=10000)
    _spin_time(p)

    par = sub.add_parser("param", help=COMMANDS["param"]).add_subparsers(dest="verb", metavar="Commands",
                                                                         required=True, parser_class=_Parser)
    for verb, extra in (("list", []), ("get", ["parameter_name"]), ("set", ["parameter_name", "value"]),
                        ("describe", [])):
        p = par.add_parser(verb)
        p.add_argument("node_name")
        for a in extra:
            p.add_argument(a)
        if verb == "describe":
            p.add_argument("parameter_names", nargs="+")
        if verb == "list":
            p.add_argument("--param-prefixes", default="")
        if verb == "get":
            p.add_argument("--hide-type", action="store_true")
        p.add_argument("--timeout", type=float, default=5.0, help="Wait for N seconds until the node is found")

    itf = sub.add_parser("interface", help=COMMANDS["interface"]).add_subparsers(
        dest="verb", metavar="Commands", required=True, parser_class=_Parser)
    p = itf.add_parser("show", help="Output the interface definition")
    p.add_argument("type")
    p.add_argument("--no-comments", action="store_true")
    itf.add_parser("list", help="List all interface types available")
    p = itf.add_parser("package", help="Output a list of available interface types within one package")
    p.add_argument("package")

    bag = sub.add_parser("bag", help=COMMANDS["bag"]).add_subparsers(dest="verb", metavar="Commands",
                                                                     required=True, parser_class=_Parser)
    p = bag.add_parser("record", help="Record ROS data to a bag")
    p.add_argument("topics", nargs="*", help="List of topics to record")
    p.add_argument("--topics", dest="topics_opt", nargs="+", help="List of topics to record")
    p.add_argument("-a", "--all", action="store_true", help="Record all topics")
    p.add_argument("-o", "--output", help="Destination of the bagfile to create")
    p.add_argument("-s", "--storage", default="mcap", choices=["mcap", "sqlite3"])
    p = bag.add_parser("info", help="Print information about a bag to the screen")
    p.add_argument("bag_path")
    p.add_argument("-s", "--storage", default="", help="ignored: the storage is read from the bag")
    p = bag.add_parser("play", help="Play back ROS data from a bag")
    p.add_argument("bag_path")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="Rate at which to play back messages")
    p.add_argument("--topics", nargs="+", help="Topics to replay, separated by space (default: all)")
    p.add_argument("-d", "--delay", type=float, default=0.0, help="Sleep duration before play (s)")
    p.add_argument("-l", "--loop", action="store_true", help="Enable loop playback when playing a bag file")
    p.add_argument("-m", "--remap", nargs="+", help="List of topics to be remapped: 'old:=new'")
    p.add_argument("-s", "--storage", default="", help="ignored: the storage is read from the bag")
    return ap


def run_executable(args) -> int:
    from .run import find_executable
    path = find_executable(args.package_name, args.executable_name)
    argv = list(args.argv)
    if argv[:1] == ["--"]:
        argv = argv[1:]
    cmd = (shlex.split(args.prefix) if args.prefix else []) + [path] + argv
    # exec: the node takes this process' place, so signals and the exit status are its own.
    os.execvp(cmd[0], cmd)
    return 1  # not reached


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and not argv[0].startswith("-") and argv[0] not in COMMANDS:
        return _unknown_command(argv[0])
    parser = build_parser()
    if not argv:
        parser.print_help()
        return 0
    args = parser.parse_args(argv)
    from .graph import CliError
    try:
        if args.command == "run":
            return run_executable(args)
        if args.command == "service":
            from .graph import service_main
            return service_main(args)
        if args.command == "topic":
            from .graph import topic_main
            return topic_main(args)
        if args.command == "param":
            from .graph import param_main
            return param_main(args)
        if args.command == "interface":
            from .interface import main as interface_main
            return interface_main(args)
        from .bag import main as bag_main
        return bag_main(args)
    except (CliError, InterfaceError) as exc:
        print(exc, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0


if __name__ == "__main__":
    sys.exit(main())
