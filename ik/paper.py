"""The paper's IK examples as printed (Yin, Wang and Wei 2011), for tests and studies.

Printed numbers are rounded: the rotations to 3 or 4 decimals (so they are not orthonormal)
and the PUMA's x = 0.7353 to 0.732. The exact targets are FK of the stated joint angles.
"""

from __future__ import annotations

import numpy as np

#: Sec. 2.5, general 3R: theta = (60, 70, 80) deg; P_d and R_d = [d_1, d_2, d_3] as printed.
THREE_R_JOINTS_DEG = (60.0, 70.0, 80.0)
THREE_R_POSITION = (0.0084, 2.2992, 1.2962)
THREE_R_ROTATION = np.array([[-0.6863, -0.5636, 0.4598], [0.4415, -0.8251, -0.3525], [0.578, -0.0389, 0.815]]).T

#: Sec. 3.2, Example 2, PUMA 560: theta = (15, 25, 35, 45, 55, 65) deg; the pose as printed.
PUMA_JOINTS_DEG = (15.0, 25.0, 35.0, 45.0, 55.0, 65.0)
PUMA_POSITION = (0.732, 0.386, 0.682)
PUMA_ROTATION = np.array([[-0.727, 0.646, 0.233], [0.317, 0.014, 0.948], [0.610, 0.763, -0.215]]).T

#: Table 5: the eight solutions of Example 2 (deg), joint limits released.
TABLE_5_DEG = np.array(
    [
        [14.9981, 25.0043, 34.9991, 45.0663, 54.9701, 65.0246],
        [14.9943, 25.0045, 35.0040, -134.8443, -54.9786, -115.0963],
        [14.9991, -29.9968, 144.9999, 103.3375, 36.5176, -11.5898],
        [14.9989, -29.9990, 144.9972, -76.6554, -36.5255, 168.3681],
        [-142.5264, -149.4014, 34.3634, 130.9456, -15.9070, 148.1551],
        [-142.9029, -149.9997, 35.0004, -49.5765, 18.4455, -31.2045],
        [-142.9026, 155.0002, 145.0002, 20.0620, -44.5842, -93.8781],
        [-142.9034, 155.0008, 144.9990, -159.9225, 44.5867, 86.1114],
    ]
)
