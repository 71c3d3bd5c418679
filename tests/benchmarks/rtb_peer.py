"""The Robotics Toolbox (rtb, ``roboticstoolbox-python``, C++ ``ik_LM``) models of the catalog's
DH arms, for the speed benchmarks of the compiled IK engine (issue 13). Benchmark-only peer: in
the ``[bench]`` extra."""

from __future__ import annotations

import numpy as np

from optframe.ik import Arm

#: rtb's settings in the issue's measurements: 100 searches of 30 iterations, tolerance 1e-14
#: on its residual (so it stops on its own convergence, then is judged like ours).
RTB_OPTIONS = dict(ilimit=30, slimit=100, tol=1e-14)


def rtb_robot(arm: Arm):
    """An rtb ``DHRobot`` with the same DH rows, limits and tool; its FK is checked against ours."""
    import roboticstoolbox as rtb
    from spatialmath import SE3

    links = []
    for j in arm.joints:
        qlim = [j.lower, j.upper]
        if arm.convention == "standard":
            link = (
                rtb.RevoluteDH(d=j.d, a=j.a, alpha=j.alpha, offset=j.theta, qlim=qlim)
                if j.revolute
                else rtb.PrismaticDH(theta=j.theta, a=j.a, alpha=j.alpha, offset=j.d, qlim=qlim)
            )
        else:
            link = (
                rtb.RevoluteMDH(d=j.d, a=j.a, alpha=j.alpha, offset=j.theta, qlim=qlim)
                if j.revolute
                else rtb.PrismaticMDH(theta=j.theta, a=j.a, alpha=j.alpha, offset=j.d, qlim=qlim)
            )
        links.append(link)
    robot = rtb.DHRobot(links, name=arm.name, tool=SE3(arm.tool, check=False), base=SE3(arm.base, check=False))
    ets = robot.ets()
    Q = arm.random_configurations(np.random.default_rng(0), 5)
    for q, T in zip(Q, arm.fk(Q), strict=True):
        np.testing.assert_allclose(ets.fkine(q).A, T, atol=1e-10)  # the same arm, or no comparison
    return ets
