"""planner viz: the interactive 3D page on localhost."""

from __future__ import annotations

import argparse
import sys

from planner.cli._common import (
    HelpFormatter,
    add_robot_arguments,
    integer,
    path,
    robot_from_args,
)
from planner.cli.commands import command_help
from planner.errors import InputError

VIZ_HELP = command_help("viz")
VIZ_EPILOG = """\
examples:
  planner viz                         # the SO-101 on http://127.0.0.1:8080
  planner viz --robot koch --port 8090
  planner viz problems/fix_placement_usb_side_socket.toml

The page shows the arm (its collision geometry, one colour per link), the table, the arm
plane as a translucent sheet and a target gizmo: its origin is the tool point, its z axis
(the arrow) the approach. Drag it: the exact IK runs on every move and the arm follows;
the panel shows the verdict beside its own figures (those of 'planner check': the best
approach error with the tool point inside the position tolerance, the position error
there, the certified lower bound with it exactly on the target), then the arm shown with
its figures (the same numbers as 'planner ik' for the same input); the arrow turns green
(works), amber (marginal) or red (impossible). 'exact position' switches the arm between
'planner ik --exact-position' and the weighted trade-off; 'show map' overlays the
exact-position error of the current approach over the arm plane. With a problem FILE the
page shows its scene and targets (pick one in the panel), and 'fix' moves the workpiece,
the turntable or the LeKiwi base when the placement code is installed, and gives the new
pose in numbers.

Only the page itself may drive the server: a websocket must come from the page's own
origin (http://127.0.0.1:PORT, or localhost) and name it as Host, so that no other web
page the browser opens can move the arm, write the answer fields or click 'fix'. Opened
under another name (--host 0.0.0.0 and the machine's name, a proxy), allow that origin:
  planner viz --host 0.0.0.0 --allow-origin http://mybox.local:8080
Every message from a page is checked (shape, finite numbers, ranges; answer fields are
not writable); one that fails is dropped with a one-line reason in the log.

Needs the viz extra: pip install 'fiveaxis-planner[viz]'. Stop with Ctrl-C.

exit status: 130 stopped with Ctrl-C, 2 bad input (a port in use names a free one; a
problem file with errors gives the same line as 'planner check').
"""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "viz", help=VIZ_HELP, description=VIZ_HELP, epilog=VIZ_EPILOG, formatter_class=HelpFormatter
    )
    p.add_argument(
        "problem",
        nargs="?",
        type=path,
        default=None,
        metavar="FILE",
        help="a problem file (.toml) to show",
    )
    add_robot_arguments(p)
    p.add_argument(
        "--port", type=integer, default=8080, metavar="N", help="port to listen on (default 8080)"
    )
    p.add_argument(
        "--host",
        default="127.0.0.1",
        metavar="ADDR",
        help="address to listen on (default 127.0.0.1: this machine only; 0.0.0.0: every "
        "interface)",
    )
    p.add_argument(
        "--allow-origin",
        action="append",
        default=[],
        metavar="URL",
        help="also let pages of this origin (http://host:port) drive the page, e.g. when it "
        "is opened under the machine's name or through a proxy; repeat for several "
        "(default: only the page itself, at the address it listens on)",
    )
    p.set_defaults(run=run_viz)


def open_app(args: argparse.Namespace):
    """The running page for parsed arguments (bad input raises before anything listens)."""
    from planner.viz import VizApp
    from planner.viz.server import PortInUse, check_port, require_viser

    require_viser()
    problem = None
    if args.problem is not None:
        if args.robot is not None or args.urdf is not None:
            raise InputError("give either a problem FILE or --robot/--urdf, not both")
        from planner.problem import load_problem, resolve_targets, robot_for

        problem = load_problem(args.problem)
        robot = robot_for(problem)
        if getattr(args, "limits", None) is not None:
            from planner.lerobot import load_limits

            robot = load_limits(args.limits).apply(robot)
        resolve_targets(problem, robot)
    else:
        robot = robot_from_args(args)
    if not 0 <= args.port <= 65535:
        raise InputError(f"--port must be an integer from 0 to 65535, got {args.port}")
    if not args.host.strip():  # an unset shell variable: it listened on every interface
        raise InputError(
            "--host is empty, which would listen on every interface; give --host 127.0.0.1 "
            "(the default: this machine only) or --host 0.0.0.0 (every interface)"
        )
    try:
        check_port(args.host, args.port)
        return VizApp(
            robot, problem, host=args.host, port=args.port, allow_origins=tuple(args.allow_origin)
        )
    except PortInUse as exc:  # the library does not name the flag
        raise InputError(f"{exc}: pass --port {exc.free}") from None


def run_viz(args: argparse.Namespace) -> int:
    app = open_app(args)
    sys.stdout.write(f"planner viz: {app.robot.name} on {app.url} (Ctrl-C stops)\n")
    sys.stdout.flush()
    app.serve_forever()
    return 0
