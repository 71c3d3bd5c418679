"""``optframe ik``: solve a catalog robot's (or a URDF chain's) inverse kinematics from the
command line.

    optframe ik (ROBOT | --urdf FILE [--base LINK] [--tip LINK])
                (--pose X Y Z [--rot R11 ... R33 | --quat W X Y Z | --position-only]
                       | --from-joints T1 ... Tn [--position-only])
                [--all] [--method SPEC] [--release-limits] [--seed N] [--plot FILE.png]

Joint values are in degrees (``--radians`` to give them in radians; prismatic joints in
metres); ``--rot`` is the rotation matrix row by row (its columns are the paper's d_1, d_2, d_3).
Solutions print in degrees with their position error (m) and orientation error (rad). The exit
code is 0 on success, 1 when no solution was found, 2 on a usage error.
``optframe ik --list`` lists the robots. :func:`register` adds the command to ``optframe``
(entry point ``optframe.commands``); ``python -m optframe.ik.cli`` runs it alone.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .catalog import get_robot, list_robots
from .options import DEFAULT_OPTIONS, IKOptions
from .solve import IKResult, solve_ik
from .targets import make_target


def register(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``ik`` command to an argparse ``subparsers`` (``func`` returns the exit code)."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "ik",
        help="inverse kinematics of a catalog robot",
        description="Solve the inverse kinematics of a catalog robot; solutions print in degrees with their errors.",
    )
    add_arguments(p)
    p.set_defaults(func=run)
    return p


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("robot", nargs="?", help="catalog name (see --list), or none with --urdf")
    p.add_argument("--urdf", metavar="FILE", help="solve for the chain of a URDF file instead of a catalog robot")
    p.add_argument("--base", metavar="LINK", help="with --urdf: the chain's base link (default: the root link)")
    p.add_argument("--tip", metavar="LINK", help="with --urdf: the chain's tip link (default: the only leaf)")
    p.add_argument("--list", action="store_true", help="list the robots of the catalog and exit")
    p.add_argument(
        "--pose",
        type=float,
        nargs=3,
        metavar=("X", "Y", "Z"),
        help="target position (m); the target orientation is the identity unless --rot or --quat is "
        "given (or --position-only)",
    )
    rot = p.add_mutually_exclusive_group()
    rot.add_argument("--rot", type=float, nargs=9, metavar="R", help="target rotation R11 R12 ... R33 (row by row)")
    rot.add_argument(
        "--quat", type=float, nargs=4, metavar=("W", "X", "Y", "Z"), help="target rotation as a quaternion"
    )
    rot.add_argument(
        "--position-only",
        action="store_true",
        help="reach the target position with any orientation (the angle is still reported)",
    )
    p.add_argument("--from-joints", type=float, nargs="+", metavar="T", help="target = FK of these joint values")
    p.add_argument("--radians", action="store_true", help="--from-joints values are radians (default degrees)")
    p.add_argument("--all", action="store_true", help="find all distinct solutions")
    method = DEFAULT_OPTIONS.method
    p.add_argument("--method", default=method, help=f"'{method}' (default) or an optframe spec, e.g. 'em>lm'")
    p.add_argument("--release-limits", action="store_true", help="ignore revolute joint limits")
    p.add_argument("--seed", type=int, default=None, help="random seed (default: fresh entropy)")
    add_option_arguments(p)
    p.add_argument("--plot", metavar="FILE.png", help="draw the arm in each solution (matplotlib)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")


def add_option_arguments(p: argparse.ArgumentParser) -> None:
    """The numeric and objective options, with :class:`IKOptions`' defaults."""
    tol_pos, tol_rot = DEFAULT_OPTIONS.tol_pos, DEFAULT_OPTIONS.tol_rot
    p.add_argument(
        "--restarts", type=int, default=DEFAULT_OPTIONS.restarts, help="starts (auto) or chain runs (other methods)"
    )
    p.add_argument("--tol-pos", type=float, default=tol_pos, help=f"position tolerance in m (default {tol_pos:g})")
    p.add_argument("--tol-rot", type=float, default=tol_rot, help=f"orientation tolerance in rad (default {tol_rot:g})")
    p.add_argument(
        "--orientation",
        choices=["frame", "paper"],
        default=DEFAULT_OPTIONS.orientation,
        help="orientation term of the objective for non-default methods",
    )


def run(args: argparse.Namespace) -> int:
    if args.list:
        for row in list_robots():
            print(f"{row['name']:10s} {row['dof']} dof {row['joints']:8s} {row['convention']:8s} {row['title']}")
        return 0
    arm = _arm(args)
    if args.plot:
        _check_plot_path(args.plot)
    target = _target(args, arm)
    result = solve_ik(arm, target, seed=args.seed, options=options_of(args))
    assert isinstance(result, IKResult)  # (one Target in, one result out)
    print(json.dumps(result_to_dict(result), indent=1) if args.json else result)
    if args.plot:
        from .plot import plot_solutions

        plot_solutions(arm, result, args.plot)
        if not args.json:
            print(f"plot written to {args.plot}")
    return 0 if result.success else 1


def options_of(args: argparse.Namespace) -> IKOptions:
    """The :class:`IKOptions` of the command line (checked: a bad value is named)."""
    return IKOptions(
        method=args.method,
        tol_pos=args.tol_pos,
        tol_rot=args.tol_rot,
        restarts=args.restarts,
        all_solutions=args.all,
        release_limits=args.release_limits,
        orientation=args.orientation,
        position_only=args.position_only,
    )


def _check_plot_path(path: str) -> None:
    """Before solving: a plot goes to a file in an existing folder (matplotlib would write
    ``DIR.png`` beside a folder given by mistake).
    """
    p = Path(path)
    if p.is_dir():
        raise ValueError(f"--plot {path!r} is a directory; give a file such as {str(p / 'arm.png')!r}")
    if not p.parent.is_dir():
        raise ValueError(f"--plot {path!r}: the folder {str(p.parent)!r} does not exist")


def _arm(args: argparse.Namespace) -> Any:
    if args.urdf is not None:
        if args.robot:
            raise ValueError(f"give a catalog ROBOT or --urdf FILE, not both (got {args.robot!r} and {args.urdf!r})")
        from . import urdf_arm

        return urdf_arm(args.urdf, base=args.base, tip=args.tip)
    if args.base is not None or args.tip is not None:
        raise ValueError("--base and --tip go with --urdf FILE")
    if not args.robot:
        raise ValueError("give a ROBOT (see --list) or --urdf FILE")
    return get_robot(args.robot)


def _target(args: argparse.Namespace, arm: Any) -> Any:
    if (args.pose is None) == (args.from_joints is None):
        raise ValueError("give exactly one of --pose X Y Z or --from-joints T1 ... Tn")
    if args.from_joints is not None:
        if args.rot is not None or args.quat is not None:
            raise ValueError("--rot and --quat go with --pose")
        q = np.array(args.from_joints, dtype=float)
        if q.size != arm.n:
            raise ValueError(f"{arm.name} has {arm.n} joints; --from-joints got {q.size} values")
        if not args.radians:
            q = np.where(arm.revolute, np.radians(q), q)
        return make_target(joints=q, arm=arm)
    return make_target(position=args.pose, rotation=args.rot, quaternion=args.quat)


def result_to_dict(result: IKResult) -> dict[str, Any]:
    q_deg = result.q_deg  # None exactly when result.q is
    return {
        "robot": result.arm,
        "success": result.success,
        "message": result.message,
        "method": result.method,
        "time_s": result.time,
        "starts": result.starts,
        "q_deg": None if q_deg is None else q_deg.tolist(),
        "position_error_m": result.position_error,
        "rotation_error_rad": result.rotation_error,
        "inside_limits": result.inside_limits,
        "solutions": [
            {
                "q_deg": s.q_deg.tolist(),
                "position_error_m": s.position_error,
                "rotation_error_rad": s.rotation_error,
                "inside_limits": s.inside_limits,
                "within_arm_limits": s.within_arm_limits,
            }
            for s in result.solutions
        ],
    }


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m optframe.ik.cli``: the ``ik`` command on its own."""
    parser = argparse.ArgumentParser(prog="optframe ik", description="Inverse kinematics of a catalog robot.")
    add_arguments(parser)
    args = parser.parse_args(argv)
    try:
        return run(args)
    except (ValueError, TypeError) as exc:
        print(f"optframe ik: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
